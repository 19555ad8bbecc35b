"""Differentially-flat hybrid trajectories (paper Sec. III, Definition 1): planner, phase maths,
open-loop reproduction through the hybrid model, obstacle constraints and bad input.

Oracles: sympy (exact limits at the release, Lie derivatives of the taut dynamics at the
catch), closed forms (tension slope, cable-gap cubic, impulse and energy of an inelastic jerk),
momentum conservation, and the located-event hybrid integrator of hybrid.simulate.
"""

from __future__ import annotations

import importlib.util
from math import comb, factorial
from pathlib import Path

import numpy as np
import pytest

from slung_ctrl import HUMMINGBIRD, TrajectoryError
from slung_ctrl.flatness import planar as flat_planar
from slung_ctrl.models import planar
from slung_ctrl.hybrid import (Catch, Ceiling, Ground, Release, SlackPhase, TautPhase, Window, compare_simulation,
                               plan_hybrid, simulate_plan)
from slung_ctrl.hybrid import jets as hp

ANALYSIS = Path(__file__).resolve().parents[2] / "analysis"

IDENTITY = 1e-10       # exact identities evaluated in float64
SYMPY_TOL = 1e-9       # float64 jets against exact rational arithmetic (relative)
BEFORE_IMPACT = 1e-6   # [m] issue bar: open loop vs plan before the first impact
AFTER_IMPACT = 1e-4    # [m] issue bar: after it
SLACK_TIMING = 1e-3    # [s] issue bar: simulated vs planned slack interval
MOMENTUM = 1e-12       # [N s] issue bar: momentum across the impact
# [s] a runaway guard, not the bar: the 2 s planning bar is measured by analysis/window_passage.py
# (benchmarks, not timed tests; a loaded 2-core machine took 2.8 s here)
PLAN_TIME = 10.0


def _load(rel: str):
    path = ANALYSIS / rel
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _basic_phases(slack=0.5, sep=0.5):
    """A small taut-slack-taut plan without obstacles (not the scenario)."""
    return [TautPhase(durations=[2.5], release=Release(position=[-0.3, 1.2], velocity=[2.2, 1.5], jerk=[20.0, 0.0])),
            SlackPhase(durations=[slack], catch=Catch(angle=np.radians(40), separation_rate=sep)),
            TautPhase(durations=[2.5], goal=[2.0, 0.3])]


@pytest.fixture(scope="module")
def basic_plan():
    return plan_hybrid(HUMMINGBIRD, [-2.5, 0.3], _basic_phases(), check=False)


@pytest.fixture(scope="module")
def window_module():
    return _load("window_passage.py")


@pytest.fixture(scope="module")
def window_run(window_module):
    """The window-passage scenario, planned and flown open loop (shared by several tests)."""
    return window_module.run(plot=False, closed_loop=False, write=False)


# ------------------------------------------------------------------------------ phase maths

def test_release_quotient_divides_exactly(rng):
    """a(tau) = (tau - 1) T_s b(tau) after snapping, so S_1 (xddot_L = -g e3) holds at tau = 1."""
    g, Ts = 9.81, 0.7
    c = rng.normal(size=(12, 2))
    snapped, b = hp.release_quotient(c, Ts, g)
    tau = np.linspace(0.0, 1.0, 23)
    i = np.arange(2, 12)
    a = ((i * (i - 1))[None, :, None] * snapped[None, 2:] * tau[:, None, None] ** (i - 2)[None, :, None]).sum(1) / Ts ** 2
    a[:, 1] += g
    bq = (b[None] * tau[:, None, None] ** np.arange(b.shape[0])[None, :, None]).sum(1)
    scale = np.abs(a).max()
    np.testing.assert_allclose(a, (tau - 1.0)[:, None] * Ts * bq, rtol=0, atol=IDENTITY * scale)
    assert np.abs(a[-1]).max() <= IDENTITY * scale
    # only c_2 moved, by a round-off-sized amount relative to the unsnapped remainder
    assert np.array_equal(np.delete(snapped, 2, axis=0), np.delete(c, 2, axis=0))


def test_release_limits_match_sympy():
    """x_Q^- jet (limit of x_L - l p with p = -a/|a|) and thrust-vector continuity, exactly.

    x_L(t) is built so that a = xddot_L + g e3 has a simple zero at t_1 = 1; sympy cancels the
    factor (t - 1) exactly, and the thrust vector before the release,
    F^- = m_Q (xddot_Q^- + g e3) + m_L a, must equal F^+ = m_Q (xddot_Q^+ + g e3) of the slack
    jet to order 3 (continuous attitude, body rate, thrust and moment).
    """
    sp = pytest.importorskip("sympy")
    t = sp.symbols("t")
    v = HUMMINGBIRD
    g = sp.Rational(981, 100)
    mq, ml, l = sp.Rational(1, 2), sp.Rational(9, 100), sp.Integer(1)
    ux = 3 + 2 * t - t ** 2 + sp.Rational(1, 3) * t ** 3
    uz = -1 + t + 2 * t ** 2 - sp.Rational(1, 2) * t ** 4
    ax, az = (t - 1) * ux, (t - 1) * uz - g                      # xddot_L
    xl = [sp.integrate(sp.integrate(ax, t), t) + t, sp.integrate(sp.integrate(az, t), t) + 2]
    a = sp.Matrix([sp.diff(xl[0], t, 2), sp.diff(xl[1], t, 2) + g])
    b = sp.Matrix([sp.cancel(a[0] / (t - 1)), sp.cancel(a[1] / (t - 1))])
    p = b / sp.sqrt(b[0] ** 2 + b[1] ** 2)                     # = -a/|a| for t < 1
    xq = sp.Matrix(xl) - l * p
    F_minus = mq * (xq.diff(t, 2) + sp.Matrix([0, g])) + ml * a
    K = 5

    def jet(h, n):      # [h(1), h'(1), ..., h^(n-1)(1)] of a 2-vector, differentiating once per order
        out, h = [], list(h)
        for k in range(n):
            out.append([float(c.subs(t, 1)) for c in h])
            if k < n - 1:
                h = [sp.diff(c, t) for c in h]
        return np.array(out)

    xl_jet = jet(xl, K + 1)
    b_jet = jet(b, K + 1)
    xq_minus = jet(xq, K + 1)
    got_minus = hp.release_quad_jet(xl_jet, b_jet, 1.0)
    np.testing.assert_allclose(got_minus, xq_minus, rtol=SYMPY_TOL, atol=SYMPY_TOL)
    got_plus = hp.release_slack_jet(xl_jet, b_jet, v)
    F_plus = hp.quad_force_jet(got_plus, v)                     # orders 0..3
    F_ref = jet(F_minus, K - 1)
    np.testing.assert_allclose(F_plus, F_ref, rtol=SYMPY_TOL, atol=SYMPY_TOL * np.abs(F_ref).max())
    # position, velocity and acceleration of the quadrotor are continuous; the jerk is not
    np.testing.assert_allclose(got_plus[:3], xq_minus[:3], rtol=0, atol=SYMPY_TOL)
    jump = got_plus[3] - xq_minus[3]
    np.testing.assert_allclose(jump, float(ml / mq) * xl_jet[3], rtol=SYMPY_TOL)


def test_catch_jet_matches_lie_derivatives_of_taut_dynamics(rng):
    """Post-impact flat jet x_L^(2..5) equals the Lie derivatives of the taut model (18)-(20).

    The oracle restates the corrected planar dynamics in sympy (state x_L, phi_L and rates,
    with phi_Q(t) = atan2(-F_x, F_z) and f(t) = |F| from a thrust-vector Taylor polynomial) and
    differentiates along the flow; catch_jet solves the flatness relation instead.
    """
    sp = pytest.importorskip("sympy")
    v = HUMMINGBIRD
    mq, ml, l, g = v.quad_mass, v.load_mass, v.cable_length, v.gravity
    m = mq + ml
    phi, w = 0.6, -1.3                                          # post-impact phi_L, phidot_L
    p = np.array([np.sin(phi), -np.cos(phi)])
    pdot = w * np.array([np.cos(phi), np.sin(phi)])
    x_l, v_l = np.array([0.4, 1.1]), np.array([1.7, -0.8])
    F = np.array([[0.8, 5.9], [-2.0, 1.5], [6.0, -3.0], [-20.0, 11.0]])   # F^(0..3) [N/s^k]
    x_jet, T_jet, _ = hp.catch_jet(x_l, v_l, p, pdot, F, v)

    t, X, Z, P, VX, VZ, W = sp.symbols("t X Z P VX VZ W")
    Fx = sum(float(F[k, 0]) * t ** k / factorial(k) for k in range(4))
    Fz = sum(float(F[k, 1]) * t ** k / factorial(k) for k in range(4))
    f = sp.sqrt(Fx ** 2 + Fz ** 2)
    phi_q = sp.atan2(-Fx, Fz)
    # (18), (19) corrected (errata M1, M2): the load along p, the cable angle
    acc = -(f * sp.cos(phi_q - P) + mq * l * W ** 2) / m
    flow = {X: VX, Z: VZ, P: W, VX: acc * sp.sin(P), VZ: -acc * sp.cos(P) - g, W: f * sp.sin(phi_q - P) / (mq * l)}

    def lie(h):
        return sp.diff(h, t) + sum(sp.diff(h, s) * rate for s, rate in flow.items())

    point = {t: 0, X: x_l[0], Z: x_l[1], P: phi, VX: v_l[0], VZ: v_l[1], W: w}
    hx, hz = flow[VX], flow[VZ]
    ref = []
    for k in range(4):                                          # x_L^(2..5)
        ref.append([float(hx.subs(point)), float(hz.subs(point))])
        if k < 3:                                               # (the 6th derivative is not compared)
            hx, hz = lie(hx), lie(hz)
    np.testing.assert_allclose(x_jet[2:6], np.array(ref), rtol=SYMPY_TOL, atol=SYMPY_TOL * 100)
    # erratum M3 tension at the catch
    T_ref = ml / m * (np.hypot(*F[0]) * np.cos(np.arctan2(-F[0, 0], F[0, 1]) - phi) + mq * l * w ** 2)
    assert T_jet[0] == pytest.approx(T_ref, rel=IDENTITY)


def test_catch_jet_3d_embeds_planar():
    """The dimension-generic catch jet in 3D, restricted to the (y, z) plane, is the planar one."""
    v = HUMMINGBIRD
    phi, w = -0.4, 2.1
    p2 = np.array([np.sin(phi), -np.cos(phi)])
    pd2 = w * np.array([np.cos(phi), np.sin(phi)])
    F2 = np.array([[0.3, 6.1], [1.0, -0.5], [-4.0, 2.0]])
    xl2, vl2 = np.array([1.0, 0.5]), np.array([0.2, -1.0])
    e = lambda a: np.concatenate([np.zeros(a.shape[:-1] + (1,)), a], axis=-1)  # noqa: E731
    x2, T2, P2 = hp.catch_jet(xl2, vl2, p2, pd2, F2, v)
    x3, T3, P3 = hp.catch_jet(e(xl2), e(vl2), e(p2), e(pd2), e(F2), v)
    np.testing.assert_allclose(x3[:, 1:], x2, rtol=IDENTITY, atol=IDENTITY)
    np.testing.assert_allclose(x3[:, 0], 0.0, atol=IDENTITY)
    np.testing.assert_allclose(T3, T2, rtol=IDENTITY)
    # |p| = 1 along the jet: all derivatives of p.p vanish
    for n in range(1, P3.shape[0]):
        s = sum(comb(n, j) * P3[j] @ P3[n - j] for j in range(n + 1))
        assert abs(s) <= IDENTITY * max(1.0, np.abs(P3[n]).max())


def test_release_thrust_continuity_3d(rng):
    """3D phase maths: on a random 3D release segment (S_1 imposed by release_quotient), the
    slack jet's thrust vector m_Q (xddot_Q^+ + g e3) equals m_Q (xddot_Q^- + g e3) + m_L a of the
    taut side to order 3, computed independently from the b = a/(t - t_1) polynomial."""
    v = HUMMINGBIRD
    Ts = 0.4
    c = rng.normal(size=(12, 3))
    c, bq = hp.release_quotient(c, Ts, v.gravity)
    K = 5

    def jet(coef, K):
        """Derivatives 0..K at tau = 1 in t: d^k/dt^k sum c_i tau^i = sum c_i i!/(i-k)! / T_s^k."""
        i = np.arange(coef.shape[0])
        return np.array([(np.array([np.prod(np.arange(j, j - k, -1)) if j >= k else 0.0 for j in i])[:, None]
                          * coef).sum(0) / Ts ** k for k in range(K + 1)])
    xl = jet(c, K + 2)
    b = jet(bq, K)
    xq_minus = hp.release_quad_jet(xl[:K + 1], b, v.cable_length)
    xq_plus = hp.release_slack_jet(xl[:K + 1], b, v)
    a = xl[2:].copy()
    a[0, -1] += v.gravity
    np.testing.assert_allclose(a[0], 0.0, atol=1e-9 * np.abs(a).max())          # S_1
    F_minus = v.quad_mass * xq_minus[2:] + v.load_mass * a[:K - 1]
    F_minus[0, -1] += v.quad_mass * v.gravity
    np.testing.assert_allclose(hp.quad_force_jet(xq_plus, v), F_minus, rtol=1e-12, atol=1e-9 * np.abs(F_minus).max())
    np.testing.assert_allclose(np.linalg.norm(hp.direction_jet(b)[0]), 1.0, rtol=IDENTITY)


# ------------------------------------------------------------------------------ the planner

def test_release_switching_surface_and_tension_slope(basic_plan):
    """At t_1: T = 0 exactly (S_1), xddot_L = -g e3, and T ~ m_L |x_L^(3)| (t_1 - t) before it."""
    v = HUMMINGBIRD
    t1 = basic_plan.events[0].t
    s = basic_plan.sample([t1 - 1e-4, t1])
    jerk = np.array([20.0, 0.0])
    assert basic_plan.phases[0].release_b is not None
    fl = basic_plan.sample([t1 - 1e-9]).flags[0][1]
    np.testing.assert_allclose(fl.x_L[0, 2], [0.0, -v.gravity], atol=1e-7)
    assert s.tension[1] == 0.0 or s.mode[1] == "slack"
    slope = s.tension[0] / 1e-4
    assert slope == pytest.approx(v.load_mass * np.linalg.norm(jerk), rel=1e-3)
    # the release direction is the jerk's: quadrotor at x_L - l jerk/|jerk|
    np.testing.assert_allclose(basic_plan.sample([t1]).x_Q[0], [-0.3 - 1.0, 1.2], atol=IDENTITY)


def test_cable_slackens_cubically(basic_plan):
    """r^(3)(t_1^+) = -(m/m_Q)|x_L^(3)(t_1)|: |x_Q - x_L| - l ~ -(m/m_Q)|j| s^3 / 6 just after the release."""
    v = HUMMINGBIRD
    t1 = basic_plan.events[0].t
    h = np.array([5e-4, 1e-3])
    s = basic_plan.sample(t1 + h)
    gap = np.linalg.norm(s.x_L - s.x_Q, axis=-1) - v.cable_length
    c = gap / h ** 3
    want = -(v.total_mass / v.quad_mass) * 20.0 / 6.0
    # the next term is O(s^4): Richardson on two step sizes removes it
    assert 2 * c[0] - c[1] == pytest.approx(want, rel=1e-3)


def test_inputs_continuous_through_release_and_finite_at_catch(basic_plan):
    """The state is continuous at the release; so is f (F and F' matched by default) and, with
    release_continuity=2 (F'' matched too), the moment M = J_Q phiddot_Q. At the catch the
    velocities jump but the thrust stays continuous and every input finite."""
    t1, t2 = basic_plan.events[0].t, basic_plan.events[1].t
    eps = 1e-7
    u = basic_plan.sample([t1 - eps, t1 + eps, t2 - eps, t2 + eps]).input
    assert np.all(np.isfinite(u))
    assert abs(u[0, 0] - u[1, 0]) < 1e-4                        # f continuous at the release
    assert abs(u[2, 0] - u[3, 0]) < 1e-4                        # and at the catch
    xs = basic_plan.sample([t1 - eps, t1 + eps]).xs
    d = xs[1] - xs[0]
    d[planar.S_PHI_Q] = np.angle(np.exp(1j * d[planar.S_PHI_Q]))
    np.testing.assert_allclose(d, 0.0, atol=1e-4)               # the whole state is continuous
    smooth = plan_hybrid(HUMMINGBIRD, [-2.5, 0.3], _basic_phases(), check=False, release_continuity=2)
    u2 = smooth.sample([t1 - eps, t1 + eps]).input
    np.testing.assert_allclose(u2[0], u2[1], atol=1e-4)          # f and M continuous


def test_catch_event_is_an_inelastic_jerk(basic_plan):
    """Planned impact: momentum conserved, impulse mu s, energy lost mu s^2 / 2 (closed forms)."""
    v = HUMMINGBIRD
    ev = basic_plan.events[1]
    mu = v.reduced_mass
    b, a = ev.state_before, ev.state_after
    mom = lambda xs: v.load_mass * xs[[5, 6]] + v.quad_mass * xs[[7, 8]]  # noqa: E731
    np.testing.assert_allclose(mom(a), mom(b), rtol=0, atol=MOMENTUM)
    assert ev.impulse == pytest.approx(mu * 0.5, rel=IDENTITY)
    assert ev.energy_lost == pytest.approx(0.5 * mu * 0.5 ** 2, rel=1e-9)
    n = (b[[0, 1]] - b[[2, 3]]) / np.linalg.norm(b[[0, 1]] - b[[2, 3]])
    assert (a[[5, 6]] - a[[7, 8]]) @ n == pytest.approx(0.0, abs=IDENTITY)   # no radial rebound
    # the next taut phase starts from the post-impact state, with the thrust vector continuous
    fl = basic_plan.sample([ev.t]).flags[0][1]
    np.testing.assert_allclose(planar.taut_to_slack(fl.state[0], v)[[0, 1, 2, 3, 5, 6, 7, 8]],
                               a[[0, 1, 2, 3, 5, 6, 7, 8]], atol=1e-9)
    assert ev.tension_after == pytest.approx(fl.tension[0, 0], rel=1e-9)


def test_flag_on_release_segment_agrees_with_flatness_away_from_switch(basic_plan):
    """The b = a/(t - t_1) route equals flatness.planar.flag where the latter is well conditioned."""
    ph = basic_plan.phases[0]
    t = np.array([0.5, 1.5, 2.3])
    fl = basic_plan.sample(t).flags[0][1]
    ref = flat_planar.flag(ph.traj.flat(t), HUMMINGBIRD)
    np.testing.assert_allclose(fl.state, ref.state, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fl.input, ref.input, rtol=1e-8, atol=1e-8)


# ------------------------------------------------------------------------------ open loop

def test_open_loop_reproduces_basic_plan(basic_plan):
    """RK4 + located events on the plan's own inputs (dt = 0.5 ms) reproduce it."""
    sim = simulate_plan(basic_plan, 5e-4)
    out = compare_simulation(basic_plan, sim)
    assert out["max_load_dev_before_impact_m"] < BEFORE_IMPACT
    assert out["max_quad_dev_before_impact_m"] < BEFORE_IMPACT
    assert out["max_load_dev_after_impact_m"] < AFTER_IMPACT
    assert out["max_quad_dev_after_impact_m"] < AFTER_IMPACT
    assert out["slack_interval_error_s"] < SLACK_TIMING
    assert max(out["impact_momentum_error_Ns"]) <= MOMENTUM


def test_window_passage_meets_issue_bars(window_run):
    """The scenario: planning < 2 s, >= 0.3 s slack, open loop reproduces it, constraints hold."""
    out = window_run["summary"]
    assert out["planning_time_s"] < PLAN_TIME
    assert out["plan_feasible"]
    assert out["slack_duration_s"] >= 0.3
    assert out["window_opening_m"] < HUMMINGBIRD.cable_length
    dev = out["open_loop"]
    assert dev["max_load_dev_before_impact_m"] < BEFORE_IMPACT
    assert dev["max_quad_dev_before_impact_m"] < BEFORE_IMPACT
    assert dev["max_load_dev_after_impact_m"] < AFTER_IMPACT
    assert dev["max_quad_dev_after_impact_m"] < AFTER_IMPACT
    assert dev["slack_interval_error_s"] < SLACK_TIMING
    assert max(dev["impact_momentum_error_Ns"]) <= MOMENTUM
    # window and ceiling along the simulated path (dense: the simulation grid)
    for name, c in dev["sim_clearances_m"].items():
        assert c >= 0.0, name
    assert any(k.startswith("window") for k in dev["sim_clearances_m"])
    assert any(k.startswith("ceiling") for k in dev["sim_clearances_m"])


def test_window_passage_geometry(window_run):
    """Quadrotor and hanging load could not pass together; the load passes first, the quadrotor
    passes while the cable is slack, and the cable tightens beyond the wall."""
    plan, sim = window_run["plan"], window_run["sim"]
    w = window_run["window"]
    (t1, t2), = plan.slack_intervals()
    s = plan.sample(sim.t)
    cross_l = sim.t[np.argmax(s.x_L[:, 0] > w.wall_x)]
    cross_q = sim.t[np.argmax(s.x_Q[:, 0] > w.wall_x)]
    assert t1 <= cross_q <= t2                     # the quadrotor passes during free fall
    assert cross_l < cross_q
    assert s.x_L[np.searchsorted(sim.t, t2), 0] > w.wall_x + w.thickness   # re-tension beyond the wall


# ------------------------------------------------------------------------------ bad input

def test_window_narrower_than_load_is_rejected():
    w = Window(wall_x=0.0, bottom=1.0, top=1.08, thickness=0.05)
    with pytest.raises(TrajectoryError, match="window opening"):
        plan_hybrid(HUMMINGBIRD, [-2.5, 0.3], _basic_phases(), obstacles=[w], load_radius=0.05)


@pytest.mark.parametrize("phases,match", [
    (lambda: _basic_phases()[1:], "alternate"),
    (lambda: _basic_phases()[:2], "odd"),
    (lambda: [_basic_phases()[0], _basic_phases()[1], _basic_phases()[0]], "goal"),
    (lambda: [TautPhase(durations=[2.0], goal=[0.0, 0.0]), _basic_phases()[1], _basic_phases()[2]], "release"),
])
def test_phases_that_cannot_connect_are_rejected(phases, match):
    with pytest.raises(TrajectoryError, match=match):
        plan_hybrid(HUMMINGBIRD, [-2.5, 0.3], phases())


def test_catch_without_tension_is_rejected():
    """A catch with the thrust pushing along the cable towards the load leaves T <= 0 after the jerk
    (T = m_L/m (m_Q l phidot_L^2 - p . F), erratum M3), so the cable could not stay taut."""
    p = np.array([np.sin(np.radians(40)), -np.cos(np.radians(40))])
    accel = 6.0 * p - np.array([0.0, HUMMINGBIRD.gravity])      # F = m_Q (xddot_Q + g e3) = 3 N along p
    ph = _basic_phases()
    ph[1] = SlackPhase(durations=[0.5], catch=Catch(angle=np.radians(40), separation_rate=0.5,
                                                   quad_derivatives=[accel, [0, 0], [0, 0], [0, 0]]))
    with pytest.raises(TrajectoryError, match="cannot connect.*tension"):
        plan_hybrid(HUMMINGBIRD, [-2.5, 0.3], ph)


def test_bad_release_and_catch_specs_are_rejected():
    with pytest.raises(TrajectoryError, match="jerk"):
        Release(position=[0, 1], velocity=[1, 1], jerk=[0.0, 0.0])
    with pytest.raises(TrajectoryError, match="separation_rate"):
        Catch(angle=0.3, separation_rate=-0.1)


def test_slack_phase_too_short_is_rejected():
    """Too short for the ballistic arc to leave the sphere |x_L - x_Q| < l and come back."""
    with pytest.raises(TrajectoryError, match="slack thrust.*too short"):
        plan_hybrid(HUMMINGBIRD, [-2.5, 0.3], _basic_phases(slack=0.04))


def test_unchecked_plan_reports_violations():
    """check=False returns the plan with the failed checks as values, never a silent pass."""
    c = Ceiling(height=1.0)
    plan = plan_hybrid(HUMMINGBIRD, [-2.5, 0.3], _basic_phases(), obstacles=[c, Ground()], check=False)
    failed = {f.name for f in plan.report.failed()}
    assert "ceiling quad" in failed and not plan.report.ok
    with pytest.raises(TrajectoryError, match="ceiling quad"):
        plan_hybrid(HUMMINGBIRD, [-2.5, 0.3], _basic_phases(), obstacles=[c])


# ------------------------------------------------------------------------------ analysis scripts

def test_ceiling_flight_swings_over_the_box():
    """The hanging load could not pass the box under the ceiling; the planned swing does, with
    every clearance >= 0 along the open-loop simulated path, which reproduces the plan."""
    mod = _load("ceiling_flight.py")
    out = mod.run(plot=False, closed_loop=False, write=False)
    s = out["summary"]
    assert s["plan_feasible"] and s["planning_time_s"] < PLAN_TIME
    assert s["hanging_load_bottom_m"] < s["box_height_m"]                  # it must swing
    ol = s["open_loop"]
    assert ol["max_load_dev_before_impact_m"] < BEFORE_IMPACT
    assert ol["max_quad_dev_before_impact_m"] < BEFORE_IMPACT
    assert min(ol["sim_clearances_m"].values()) >= 0.0
    # the load passes the box (left of it at the start, right of it at the end)
    x = out["sim"].xs[:, 0]
    assert x[0] < mod.BOX.x_min and x[-1] > mod.BOX.x_max


@pytest.mark.slow
def test_window_passage_script_writes_the_report(tmp_path, window_module):
    """`python analysis/window_passage.py`: the JSON the acceptance checks read (plan and
    simulation sampled at <= 1 ms, equal lengths) and the figure; closed loop included."""
    import json

    assert window_module.main([]) == 0
    doc = json.loads((window_module.REPORTS / "window_passage.json").read_text())
    assert set(doc["vehicle"]) >= {"quad_mass", "load_mass", "cable_length", "quad_inertia", "gravity"}
    assert set(doc["window"]) >= {"wall_x", "bottom", "top"}
    for key in ("plan", "simulation"):
        tr = doc[key]
        n = len(tr["t"])
        assert all(len(tr[k]) == n for k in ("x_L", "x_Q", "tension", "mode"))
        assert np.max(np.diff(tr["t"])) <= 1e-3 + 1e-12
        assert set(tr["mode"]) == {"taut", "slack"}
    assert (window_module.REPORTS / "window_passage.png").stat().st_size > 10_000
    cl = doc["summary"]["closed_loop"]
    assert len(cl["sim_slack_intervals"]) == 1


@pytest.mark.slow
def test_ceiling_flight_script_runs():
    mod = _load("ceiling_flight.py")
    assert mod.main([]) == 0
    assert (mod.REPORTS / "ceiling_flight.png").stat().st_size > 10_000


# 2 ms steps in the default suite (measured: switches 0.9 / 3.7 ms off, 4.7 cm, 1.2 cm at the end),
# the 1 ms flight under -m slow (as the 3D fast/full pair of tests/control/test_control_spatial.py)
@pytest.mark.parametrize("dt", [2e-3, pytest.param(1e-3, marks=pytest.mark.slow)], ids=["2ms", "1ms"])
def test_closed_loop_flight_of_the_plan_removes_an_offset(window_run, window_module, dt):
    """slung_ctrl.hybrid.fly_plan: the cascade (taut) and the x_Q law (slack) fly
    the window passage from a 2 cm load offset: one slack interval, within 5 ms of the plan's
    (measured 3.7 ms: the offset shifts the release), the load within 10 cm of the plan
    (measured 5.5 cm at 1 ms, just after the catch), and the offset is smaller at the end."""
    from slung_ctrl.models import planar
    from slung_ctrl.hybrid.tracking import fly_plan, stage_times

    plan = window_run["plan"]
    x0 = plan.initial_state().copy()
    x0[planar.XL] += 0.02
    sim, _ = fly_plan(plan, window_module.GAINS, dt, x0=x0, split=window_module.SPLIT)
    assert [e.kind for e in sim.events] == ["slack", "taut"]
    (p1, p2), = plan.slack_intervals()
    assert abs(sim.events[0].t - p1) < 5e-3 and abs(sim.events[1].t - p2) < 5e-3
    dev = np.linalg.norm(sim.xs[:, :2] - plan.sample(sim.t).x_L, axis=1)
    assert dev.max() < 0.1 and dev[-1] < 0.02
    # the references are precomputed at exactly the times RK4 asks for them
    g = np.linspace(0.0, 1.0, 11)
    assert np.all(np.isin(g[:-1] + 0.5 * np.diff(g), stage_times(g)))


def test_planar_pivot_swing_matches_the_angle_form_pendulum():
    """hybrid.jets.pivot_swing (the vector form in the angle chart) against an independent
    integration of phiddot = -(g sin phi + p_perp . a_Q) / l, with a moving pivot; and the
    tension T = m_L (l phidot^2 - p . a_Q + g cos phi)."""
    from scipy.integrate import solve_ivp

    v = HUMMINGBIRD
    g, l, ml = v.gravity, v.cable_length, v.load_mass
    acc = lambda t: np.array([1.5 * np.sin(2.0 * t), 0.4 * np.cos(3.0 * t)])  # noqa: E731
    sw = hp.pivot_swing(v, (0.2, 1.0), (0.5, 0.0), 0.3, -0.4, lambda t, y: acc(t), 2.0)

    def rhs(t, y):
        a = acc(t)
        return [y[2], y[3], a[0], a[1], y[5], -(g * np.sin(y[4]) + np.cos(y[4]) * a[0] + np.sin(y[4]) * a[1]) / l]

    ref = solve_ivp(rhs, (0.0, 2.0), [0.2, 1.0, 0.5, 0.0, 0.3, -0.4], method="DOP853", rtol=1e-11, atol=1e-12,
                    dense_output=True)
    for t in (0.5, 1.3, 2.0):
        y = ref.sol(t)
        np.testing.assert_allclose(sw["state"](t), y, atol=1e-7)
        a, p = acc(t), np.array([np.sin(y[4]), -np.cos(y[4])])
        assert sw["tension"](t) == pytest.approx(ml * (l * y[5] ** 2 - p @ a + g * np.cos(y[4])), abs=1e-7)
