"""Hybrid taut/slack simulation (paper Sec. II-B, Definition 1): guards, resets, event times."""

import numpy as np
import pytest
from scipy.optimize import brentq

from slung_ctrl import ConfigError, ShapeError
from slung_ctrl.hybrid import simulate as hybrid
from slung_ctrl.models import planar

EVENT_TOL = 1e-10  # [s]


def test_tension_loss_located_at_known_time(vehicle):
    """Hanging at rest with thrust ramped down, f = f0 (1 - t/tau): T = m_L/m f hits 0 at tau."""
    f0, tau = vehicle.hover_thrust, 0.537
    u_fn = lambda t, x, mode: np.array([f0 * (1.0 - t / tau), 0.0])  # noqa: E731
    run = hybrid.simulate_hybrid(vehicle, np.zeros(8), u_fn, np.linspace(0.0, 1.0, 101))
    assert [e.kind for e in run.events] == ["slack"]
    assert abs(run.events[0].t - tau) < EVENT_TOL
    assert run.mode[53] == "taut" and run.mode[54] == "slack"
    # after the switch the load falls freely: z_L(t) = z_L(tau) + v(tau)(t - tau) - g (t - tau)^2 / 2
    m, g = vehicle.total_mass, vehicle.gravity
    z_tau = f0 / m * (tau**2 / 2 - tau**2 / (6)) - g * tau**2 / 2  # integral of (f/m - g) twice
    v_tau = f0 / m * (tau - tau / 2) - g * tau
    dt = run.t[-1] - tau
    assert abs(run.xs[-1, planar.S_ZL] - (z_tau + v_tau * dt - g * dt**2 / 2)) < 1e-9


def _gap_closed_form(vehicle, xl0, vl0, t):
    g = vehicle.gravity
    xl = xl0 + vl0 * t + np.array([0.0, -0.5 * g]) * t**2
    return np.hypot(xl[0], xl[1]) - vehicle.cable_length  # quadrotor held at the origin


def test_retension_time_momentum_and_reset(vehicle):
    """A ballistic load and a hovering quadrotor: the cable tightens when |x_L - x_Q| = l."""
    mq, ml = vehicle.quad_mass, vehicle.load_mass
    xl0, vl0 = np.array([0.3, -0.5]), np.array([1.0, 0.5])
    xs0 = np.zeros(planar.N_XS)
    xs0[[planar.S_XL, planar.S_ZL]] = xl0
    xs0[[planar.S_VXL, planar.S_VZL]] = vl0
    hover_q = np.array([mq * vehicle.gravity, 0.0])
    u_fn = lambda t, x, mode: hover_q if mode == "slack" else np.array([vehicle.hover_thrust, 0.0])  # noqa: E731
    run = hybrid.simulate_hybrid(vehicle, xs0, u_fn, np.linspace(0.0, 1.5, 151), mode0="slack")
    t_star = brentq(lambda t: _gap_closed_form(vehicle, xl0, vl0, t), 0.01, 1.5, xtol=1e-15)
    ev = run.events[0]
    assert ev.kind == "taut"
    assert abs(ev.t - t_star) < EVENT_TOL
    before = ev.state_before
    after = planar.taut_to_slack(ev.state_after, vehicle)
    mom = lambda s: ml * s[[5, 6]] + mq * s[[7, 8]]  # noqa: E731
    np.testing.assert_allclose(mom(after), mom(before), rtol=0, atol=1e-12)
    assert ev.energy_lost > 0.0
    np.testing.assert_allclose(planar.energy_slack(before, vehicle) - planar.energy_slack(after, vehicle),
                               ev.energy_lost, rtol=1e-12)
    assert abs(planar.separation_rate(after, vehicle)) < 1e-12
    # the ballistic phase is exact for RK4 (polynomial of degree 2 in t)
    k = 10
    np.testing.assert_allclose(run.xs[k, [0, 1]], xl0 + vl0 * run.t[k] + [0, -0.5 * vehicle.gravity * run.t[k] ** 2],
                               atol=1e-13)


def test_slack_intervals_and_restitution(vehicle):
    xs0 = np.zeros(planar.N_XS)
    xs0[[planar.S_XL, planar.S_ZL]] = [0.0, -0.9]
    xs0[[planar.S_VXL, planar.S_VZL]] = [0.0, -2.0]
    hover_q = np.array([vehicle.quad_mass * vehicle.gravity, 0.0])
    u_fn = lambda t, x, mode: hover_q  # noqa: E731
    run = hybrid.simulate_hybrid(vehicle, xs0, u_fn, np.linspace(0.0, 0.2, 21), mode0="slack", restitution=0.5)
    kinds = [e.kind for e in run.events]
    assert kinds[0] == "bounce"
    assert run.mode[-1] == "slack"
    with pytest.raises(ConfigError, match="t_grid"):
        hybrid.simulate_hybrid(vehicle, np.zeros(8), u_fn, np.array([0.0, 0.0]))
    with pytest.raises(ShapeError, match="x0"):
        hybrid.simulate_hybrid(vehicle, np.zeros(9), u_fn, np.linspace(0, 1, 3))


def test_spatial_hybrid_matches_planar_embedding(vehicle):
    """The same swing-and-slack scenario in the plane and embedded in 3D: same events, same paths."""
    from slung_ctrl.models import spatial

    x0 = np.array([0.0, 0.0, 1.2, 0.0, 0.0, 0.0, 3.0, 0.0])  # a fast swing that goes slack near the top

    def u_planar(t, x, mode):
        return np.array([0.8 * vehicle.hover_thrust, 0.0])

    def u_spatial(t, x, mode):
        return spatial.from_planar_input(u_planar(t, x, mode))

    grid = np.linspace(0.0, 1.5, 301)
    run_p = hybrid.simulate_hybrid(vehicle, x0, u_planar, grid)
    run_s = hybrid.simulate_hybrid(vehicle, spatial.from_planar(x0, vehicle), u_spatial, grid,
                                   model=hybrid.spatial_model())
    kinds = [e.kind for e in run_p.events]
    assert kinds[:2] == ["slack", "taut"]  # the scenario exercises both guards
    assert [e.kind for e in run_s.events] == kinds
    # the 3D integrator projects onto the constraint manifold after each step, the planar one
    # needs none: the two discretisations agree to rounding, amplified by each impact
    for ep, es in zip(run_p.events[:2], run_s.events[:2]):
        assert abs(ep.t - es.t) < 1e-9
    for ep, es in zip(run_p.events, run_s.events):
        assert abs(ep.t - es.t) < 1e-7
    np.testing.assert_allclose(spatial.to_planar_slack(run_s.xs), run_p.xs, atol=1e-7)
    # momentum across each re-tension, in 3D
    ml, mq = vehicle.load_mass, vehicle.quad_mass
    for ev in run_s.events:
        if ev.kind == "taut":
            after = spatial.taut_to_slack(ev.state_after, vehicle)
            mom = lambda s: ml * s[spatial.IS_V_L] + mq * s[spatial.IS_V_Q]  # noqa: E731
            np.testing.assert_allclose(mom(after), mom(ev.state_before), atol=1e-12)
