"""3D hybrid trajectories (paper Sec. III, Definition 1, with the 3D model (5)-(16)).

Oracles: the planar planner (a 3D plan restricted to a vertical plane must equal it), the 3D
model's own right-hand sides (free-quadrotor flatness against ``rhs_slack``), central finite
differences of the flat jets, the located-event 3D hybrid integrator (open loop), momentum
conservation and closed-form distances to the 3D window.
"""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from slung_ctrl import HUMMINGBIRD, ConfigError, TrajectoryError, Vehicle
from slung_ctrl.flatness import spatial as flat3
from slung_ctrl.models import spatial
from slung_ctrl import hybrid as h2
from slung_ctrl import hybrid as h3
from slung_ctrl.hybrid import Window
from slung_ctrl.hybrid.spatial import attitude_from_force, pivot_swing_3d, quad_flag

ANALYSIS = Path(__file__).resolve().parents[2] / "analysis"

IDENTITY = 1e-10        # exact identities in float64
EQUIV = 1e-9            # [m, N, s] 3D plan in a vertical plane vs the planar plan
FD_TOL = 1e-6           # central differences (h = 1e-5 s) against exact jets, relative
BEFORE_IMPACT = 1e-6    # [m] issue bar: open loop vs plan before the first impact
AFTER_IMPACT = 1e-4     # [m] issue bar: after it
SLACK_TIMING = 1e-3     # [s] issue bar
MOMENTUM = 1e-12        # [N s] issue bar
SIM_DT = 1e-3           # [s] open-loop step (the planar checks use 0.5 ms; 1 ms already meets the bars)
BETA = np.radians(35.0)  # heading of the out-of-plane plan from the x axis


def _load(rel: str):
    path = ANALYSIS / rel
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def planar_scenario():
    """The planar window passage (analysis/window_passage.py): its phases, options and plan."""
    wp = _load("window_passage.py")
    ph1 = wp.swing_phase()
    kw = dict(start_derivatives=[[wp.SWING["v0"], 0.0]] + [[0.0, 0.0]] * 4, obstacles=wp.OBSTACLES,
              load_radius=wp.LOAD_RADIUS, quad_radius=wp.QUAD_RADIUS, limits=wp.LIMITS,
              release_continuity=wp.RELEASE_CONTINUITY)
    prov = h2.plan_hybrid(wp.VEHICLE, ph1["start"],
                          wp._phases(ph1, wp.SLACK, h2.TautPhase(durations=[3.0], goal=(wp.RECOVERY["goal_x"], 1.0))),
                          check=False, **kw)
    last, rates = wp.recovery_phase(prov, wp.RECOVERY)
    phases = wp._phases(ph1, wp.SLACK, last, rates)
    plan = h2.plan_hybrid(wp.VEHICLE, ph1["start"], phases, **kw)
    return {"wp": wp, "start": ph1["start"], "phases": phases, "kw": kw, "plan": plan}


def _embed(a, beta):
    """Planar (x, z) -> 3D: x along the heading d = [cos beta, sin beta, 0], z up."""
    if a is None:
        return None
    a = np.asarray(a, dtype=float)
    d = np.array([np.cos(beta), np.sin(beta), 0.0])
    return a[..., :1] * d + a[..., 1:2] * np.array([0.0, 0.0, 1.0])


def _embed_scenario(sc, beta):
    """The planar specs and obstacles in the vertical plane of heading beta (3D types)."""
    E = lambda a: _embed(a, beta)  # noqa: E731
    out = []
    for s in sc["phases"]:
        if isinstance(s, h2.TautPhase):
            r = s.release
            rel = None if r is None else h3.Release3D(position=E(r.position), velocity=E(r.velocity), jerk=E(r.jerk),
                                                      snap=E(r.snap), crackle=E(r.crackle))
            out.append(h3.TautPhase3D(durations=s.durations, via=E(s.via), release=rel, goal=E(s.goal),
                                      goal_derivatives=E(s.goal_derivatives)))
        else:
            c, phi = s.catch, s.catch.angle
            # planar p = [sin phi, -cos phi], pdot = phidot [cos phi, sin phi]
            out.append(h3.SlackPhase3D(durations=s.durations, via=E(s.via), catch=h3.Catch3D(
                direction=E([np.sin(phi), -np.cos(phi)]), separation_rate=c.separation_rate,
                cable_rate=c.swing_rate * E([np.cos(phi), np.sin(phi)]), quad_derivatives=E(c.quad_derivatives),
                tension_rates=c.tension_rates)))
    wp = sc["wp"]
    W = wp.WINDOW
    obs = [h3.Window3D(origin=(W.wall_x * np.cos(beta), W.wall_x * np.sin(beta)), normal_angle=beta, bottom=W.bottom,
                       top=W.top, thickness=W.thickness),
           h3.Ceiling3D(height=wp.CEILING.height), h3.Ground3D(height=0.0)]
    kw = dict(sc["kw"], start_derivatives=E(np.array(sc["kw"]["start_derivatives"])), obstacles=obs)
    return E(sc["start"]), out, kw


def _wavy_yaw(t):
    """psi(t) = beta + 0.4 + 0.3 sin(0.8 t) and its derivatives: attitude off the swing plane."""
    t = np.asarray(t, dtype=float)
    return np.stack([BETA + 0.4 + 0.3 * np.sin(0.8 * t), 0.24 * np.cos(0.8 * t), -0.192 * np.sin(0.8 * t)], axis=-1)


@pytest.fixture(scope="module")
def oblique(planar_scenario):
    """Out-of-plane plan: the scenario at 35 deg to the x axis, yaw varying, checked (feasible)."""
    x0, phases, kw = _embed_scenario(planar_scenario, BETA)
    plan = h3.plan_hybrid_3d(HUMMINGBIRD, x0, phases, yaw=_wavy_yaw, **kw)
    return plan


@pytest.fixture(scope="module")
def oblique_run(oblique):
    sim = h3.simulate_plan_3d(oblique, SIM_DT)
    return sim, h3.compare_simulation_3d(oblique, sim)


# ------------------------------------------------------------------------------ free-quadrotor flatness

def _poly_jets(coef, t, K):
    """Derivatives 0..K of sum_i coef[i] t^i at times t: (M, K+1, ...) (exact)."""
    n = coef.shape[0]
    out = []
    for k in range(K + 1):
        c = np.array([np.prod(np.arange(i, i - k, -1)) if i >= k else 0.0 for i in range(n)])
        out.append(sum(c[i] * coef[i] * (t ** max(i - k, 0))[(...,) + (None,) * (coef.ndim - 1)]
                       for i in range(n) if i >= k))
    return np.stack(out, axis=1)


@pytest.fixture(scope="module")
def aniso() -> Vehicle:
    J = np.array([[2.3e-3, 1e-4, 0.0], [1e-4, 2.6e-3, -5e-5], [0.0, -5e-5, 4.1e-3]])
    return dataclasses.replace(HUMMINGBIRD, quad_inertia=J)


def test_quad_flag_reproduces_rhs_slack(rng, aniso):
    """Inputs from the free-quadrotor flatness make rhs_slack (11)-(16) return the flat
    derivatives: vdot_Q = xddot_Q, Rdot = jet R', Omegadot = jet Omega' (anisotropic J)."""
    B = 16
    xq = rng.normal(scale=0.5, size=(B, 7, 3))
    xq[:, 2, 2] += 1.0                                    # keep the thrust away from zero
    yaw = rng.normal(size=(B, 3))
    q = quad_flag(xq, yaw, aniso)
    xs = np.zeros((B, spatial.N_XS))
    xs[:, spatial.IS_X_Q], xs[:, spatial.IS_V_Q] = xq[:, 0], xq[:, 1]
    xs[:, spatial.IS_R], xs[:, spatial.IS_OMEGA_Q] = q.R.reshape(B, 9), q.Omega
    d = spatial.rhs_slack(xs, q.input, aniso)
    np.testing.assert_allclose(d[:, spatial.IS_V_Q], xq[:, 2], rtol=0, atol=IDENTITY * 10)
    np.testing.assert_allclose(d[:, spatial.IS_R], q.Rdot.reshape(B, 9), rtol=0, atol=IDENTITY * 100)
    np.testing.assert_allclose(d[:, spatial.IS_OMEGA_Q], q.Omegadot, rtol=0, atol=IDENTITY * 1e3)
    # R in SO(3); b1 in the vertical plane of the heading (b2 . b1c = 0 with b1c = [cos psi, sin psi, 0])
    np.testing.assert_allclose(np.swapaxes(q.R, -1, -2) @ q.R, np.broadcast_to(np.eye(3), (B, 3, 3)), atol=IDENTITY)
    np.testing.assert_allclose(np.linalg.det(q.R), 1.0, rtol=IDENTITY)
    b1c = np.stack([np.cos(yaw[:, 0]), np.sin(yaw[:, 0]), np.zeros(B)], axis=-1)
    np.testing.assert_allclose(np.sum(q.R[:, :, 1] * b1c, axis=-1), 0.0, atol=IDENTITY)
    # batch equals loop
    loop = np.stack([quad_flag(xq[i], yaw[i], aniso).moment for i in range(B)])
    np.testing.assert_allclose(q.moment, loop, rtol=0, atol=IDENTITY)


def test_quad_flag_rates_match_finite_differences(rng, aniso):
    """Omega and Omegadot of the exact jets equal central differences of R and Omega along a
    polynomial x_Q(t), psi(t) (an oracle independent of the jet recursions)."""
    cq = rng.normal(scale=0.4, size=(7, 3))
    cq[0] = [0.2, -0.1, 1.0]
    cy = rng.normal(scale=0.5, size=7)
    t0, h = 0.3, 1e-5
    t = np.array([t0 - h, t0, t0 + h])
    q = quad_flag(_poly_jets(cq, t, 6), _poly_jets(cy, t, 2), aniso)
    Rdot_fd = (q.R[2] - q.R[0]) / (2 * h)
    Om_hat = q.R[1].T @ Rdot_fd
    Om_fd = np.array([Om_hat[2, 1], Om_hat[0, 2], Om_hat[1, 0]])
    np.testing.assert_allclose(Om_fd, q.Omega[1], rtol=FD_TOL, atol=FD_TOL * np.abs(q.Omega[1]).max())
    Omd_fd = (q.Omega[2] - q.Omega[0]) / (2 * h)
    np.testing.assert_allclose(Omd_fd, q.Omegadot[1], rtol=FD_TOL, atol=FD_TOL * np.abs(q.Omegadot[1]).max())


def test_attitude_from_force_agrees_with_spatial_flatness(rng):
    """On a taut trajectory the thrust vector F of flatness.spatial.flag, fed to
    attitude_from_force, gives that flag's R, Omega and M (one yaw construction)."""
    xl = rng.normal(scale=0.3, size=(8, 7, 3))
    yaw = rng.normal(size=(8, 3))
    fl = flat3.flag(xl, yaw, HUMMINGBIRD)
    att = attitude_from_force(fl.force, yaw, HUMMINGBIRD.inertia_matrix)
    np.testing.assert_allclose(att.R, fl.R, atol=IDENTITY)
    np.testing.assert_allclose(att.Omega, fl.Omega, atol=IDENTITY)
    np.testing.assert_allclose(att.moment, fl.moment, atol=IDENTITY)


# ------------------------------------------------------------------------------ planar equivalence

@pytest.mark.parametrize("beta", [0.0, BETA], ids=["x-z plane", "plane at 35 deg"])
def test_vertical_plane_plan_equals_planar_plan(planar_scenario, beta):
    """A 3D plan in a vertical plane (yaw 0) is the planar plan of the same spec: x_L, x_Q, T,
    f and the switch times agree to 1e-9, the out-of-plane components vanish (beta = 0: the
    x-z plane itself; beta = 35 deg: rotated about e3, the plan is equivariant)."""
    p2 = planar_scenario["plan"]
    x0, phases, kw = _embed_scenario(planar_scenario, beta)
    p3 = h3.plan_hybrid_3d(HUMMINGBIRD, x0, phases, yaw=0.0, check=False, **kw)
    np.testing.assert_allclose(p3.switch_times, p2.switch_times, rtol=0, atol=EQUIV)
    assert [e.kind for e in p3.events] == [e.kind for e in p2.events]
    t = np.linspace(0.0, p2.duration, 2501)
    s2, s3 = p2.sample(t), p3.sample(t)
    assert np.array_equal(s2.mode, s3.mode)
    np.testing.assert_allclose(s3.x_L, _embed(s2.x_L, beta), rtol=0, atol=EQUIV)
    np.testing.assert_allclose(s3.x_Q, _embed(s2.x_Q, beta), rtol=0, atol=EQUIV)
    np.testing.assert_allclose(s3.tension, s2.tension, rtol=0, atol=EQUIV)
    np.testing.assert_allclose(s3.thrust, s2.thrust, rtol=0, atol=EQUIV)
    # the impact: same impulse and energy lost
    for e2, e3 in zip(p2.events, p3.events):
        assert e3.impulse == pytest.approx(e2.impulse, abs=EQUIV)
        assert e3.energy_lost == pytest.approx(e2.energy_lost, abs=EQUIV)
    # thrust axis in the plane, at the planar angle: R e3 = [-sin phi_Q] d + [cos phi_Q] e3
    np.testing.assert_allclose(s3.R[:, :, 2], _embed(np.stack([-np.sin(s2.phi_Q[:, 0]), np.cos(s2.phi_Q[:, 0])], -1), beta),
                               atol=EQUIV)
    assert p3.report.ok == p2.report.ok


# ------------------------------------------------------------------------------ out of plane, open loop

def test_oblique_plan_is_feasible_and_three_dimensional(oblique):
    """The checked out-of-plane plan: all checks pass (tension, slack length, limits, tilt,
    window / ceiling / ground), >= 0.3 s of zero tension, and the attitude is not a planar one."""
    assert oblique.report.ok, [c.detail for c in oblique.report.failed()]
    (t1, t2), = oblique.slack_intervals()
    assert t2 - t1 >= 0.3
    s = oblique.sample(np.linspace(0.0, oblique.duration, 801))
    assert np.abs(s.x_L[:, 1]).max() > 1.0                      # the path leaves the x-z plane
    assert np.abs(s.Omega[:, 2]).max() > 0.1                    # yaw rate: the attitude is 3D
    # the release-segment route (p = b/|b|) equals flatness.spatial.flag where the latter is regular
    ph = oblique.phases[0]
    tt = np.array([0.5, ph.t_end - 0.1])
    fl = oblique.sample(tt).flags[0][1]
    ref = flat3.flag(ph.traj.flat(tt), _wavy_yaw(tt), HUMMINGBIRD)
    np.testing.assert_allclose(fl.state, ref.state, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fl.input, ref.input, rtol=1e-8, atol=1e-8)


def test_oblique_open_loop_meets_issue_bars(oblique, oblique_run):
    """The plan's feedforward flown through the 3D hybrid model (RK4 1 ms, Brent events)."""
    sim, out = oblique_run
    assert out["max_load_dev_before_impact_m"] < BEFORE_IMPACT
    assert out["max_quad_dev_before_impact_m"] < BEFORE_IMPACT
    assert out["max_load_dev_after_impact_m"] < AFTER_IMPACT
    assert out["max_quad_dev_after_impact_m"] < AFTER_IMPACT
    assert len(out["sim_slack_intervals"]) == 1
    assert out["slack_interval_error_s"] < SLACK_TIMING
    assert len(out["impact_momentum_error_Ns"]) == 1
    assert max(out["impact_momentum_error_Ns"]) <= MOMENTUM
    # window and ceiling along the simulated path (1 ms grid), with the between-sample bound
    for name in ("window load", "window quad", "window cable", "ceiling quad", "ground load"):
        assert out["sim_clearances_certified_m"][name] >= 0.0, name
    # the simulated quadrotor really crosses the wall through the opening during the slack phase
    w = oblique.obstacles[0]
    s_l = w.to_wall(sim.xs[:, spatial.IS_X_L])[:, 0]
    s_q = w.to_wall(sim.xs[:, spatial.IS_X_Q])[:, 0]
    (t1, t2), = out["sim_slack_intervals"]
    cross_q = sim.t[np.argmax(s_q > 0.0)]
    assert s_l[0] < 0.0 < s_l[-1] and t1 < cross_q < t2


def test_planned_impact_conserves_momentum(oblique):
    ev = [e for e in oblique.events if e.kind == "taut"][0]
    v = HUMMINGBIRD
    mom = lambda xs: v.load_mass * xs[spatial.IS_V_L] + v.quad_mass * xs[spatial.IS_V_Q]  # noqa: E731
    np.testing.assert_allclose(mom(ev.state_after), mom(ev.state_before), rtol=0, atol=MOMENTUM)
    assert ev.impulse == pytest.approx(v.reduced_mass * ev.impact_speed, rel=IDENTITY)
    assert ev.energy_lost == pytest.approx(0.5 * v.reduced_mass * ev.impact_speed ** 2, rel=1e-9)
    r = ev.state_after[spatial.IS_X_L] - ev.state_after[spatial.IS_X_Q]
    assert np.linalg.norm(r) == pytest.approx(v.cable_length, abs=IDENTITY)
    assert (ev.state_after[spatial.IS_V_L] - ev.state_after[spatial.IS_V_Q]) @ r == pytest.approx(0.0, abs=IDENTITY)


# ------------------------------------------------------------------------------ obstacles

def test_window3d_distances_closed_form():
    """Oblique wall (normal at 30 deg), opening u in (-0.4, 0.5), z in (1.5, 2.3)."""
    a = np.radians(30.0)
    w = h3.Window3D(origin=(1.0, 2.0), normal_angle=a, left=-0.4, right=0.5, bottom=1.5, top=2.3, thickness=0.1)
    n, u = w.normal, w.lateral
    o = np.array([1.0, 2.0, 0.0])
    P = np.array([o + 0.05 * n + 0.1 * u + [0, 0, 1.8],      # in the opening: edges 0.3 (bottom), 0.5, 0.5, 0.4 away
                  o - 0.7 * n + [0, 0, 0.5],                  # in front of the solid wall
                  o + 0.05 * n + [0, 0, 0.5],                 # inside the wall, 0.05 from both faces
                  o - 0.3 * n + 0.9 * u + [0, 0, 2.7]])       # in front, beyond the right edge and above the top
    want = [min(1.8 - 1.5, 2.3 - 1.8, 0.1 + 0.4, 0.5 - 0.1), 0.7, -0.05, 0.3]
    np.testing.assert_allclose(w.signed_distance(P), want, rtol=0, atol=IDENTITY)
    # with infinite lateral edges and a = 0, in the x-z plane: the planar window
    w3 = h3.Window3D(origin=(0.5, 0.0), normal_angle=0.0, bottom=1.5, top=2.3, thickness=0.05)
    w2 = Window(wall_x=0.5, bottom=1.5, top=2.3, thickness=0.05)
    rng = np.random.default_rng(1)
    q = rng.uniform([-1, 0], [2, 3], size=(200, 2))
    np.testing.assert_allclose(w3.signed_distance(_embed(q, 0.0)), w2.signed_distance(q), rtol=0, atol=IDENTITY)


# ------------------------------------------------------------------------------ bad input and checks

def test_window_narrower_than_load_is_rejected(planar_scenario):
    x0, phases, kw = _embed_scenario(planar_scenario, BETA)
    slot = h3.Window3D(origin=(0.0, 0.0), normal_angle=BETA, left=-0.04, right=0.04, bottom=1.5, top=2.3)
    with pytest.raises(TrajectoryError, match="window opening.*width"):
        h3.plan_hybrid_3d(HUMMINGBIRD, x0, phases, **dict(kw, obstacles=[slot], load_radius=0.05))


def test_phases_that_cannot_connect_are_rejected(planar_scenario):
    x0, phases, kw = _embed_scenario(planar_scenario, BETA)
    for bad, match in [(phases[1:], "alternate"), (phases[:2], "odd"), ([phases[0], phases[1], phases[0]], "goal"),
                       ([phases[2], phases[1], phases[2]], "cannot connect")]:
        with pytest.raises(TrajectoryError, match=match):
            h3.plan_hybrid_3d(HUMMINGBIRD, x0, bad, **kw)
    # a catch where the thrust pushes along the cable: no tension after the jerk
    c = phases[1].catch
    push = 40.0 * c.direction - np.array([0.0, 0.0, HUMMINGBIRD.gravity])
    ph = list(phases)
    ph[1] = dataclasses.replace(phases[1], catch=dataclasses.replace(c, quad_derivatives=[push] + [[0.0] * 3] * 3))
    with pytest.raises(TrajectoryError, match="cannot connect.*tension"):
        h3.plan_hybrid_3d(HUMMINGBIRD, x0, ph, **kw)


def test_slack_phase_too_short_is_rejected(planar_scenario):
    """Too short for the ballistic arc to leave the sphere |x_L - x_Q| < l and come back."""
    x0, phases, kw = _embed_scenario(planar_scenario, BETA)
    ph = list(phases)
    ph[1] = dataclasses.replace(phases[1], durations=[0.04])
    with pytest.raises(TrajectoryError, match="slack thrust.*too short"):
        h3.plan_hybrid_3d(HUMMINGBIRD, x0, ph, **kw)


def test_bad_specs_are_rejected():
    with pytest.raises(TrajectoryError, match="jerk"):
        h3.Release3D(position=[0, 0, 1], velocity=[1, 0, 1], jerk=[0.0, 0.0, 0.0])
    with pytest.raises(TrajectoryError, match="separation_rate"):
        h3.Catch3D(direction=[0, 0, -1], separation_rate=0.0)
    with pytest.raises(ConfigError, match="perpendicular"):
        h3.Catch3D(direction=[0, 0, -1], separation_rate=0.5, cable_rate=[0.0, 0.0, 1.0])
    with pytest.raises(ConfigError, match="3-vector"):
        h3.Release3D(position=[0, 1], velocity=[1, 0, 1], jerk=[1, 0, 0])
    with pytest.raises(ConfigError, match="right"):
        h3.Window3D(origin=(0, 0), normal_angle=0.0, left=0.5, right=0.1, bottom=1.0, top=2.0)


def test_flipping_plan_fails_the_tilt_check(planar_scenario):
    """A 3 s recovery makes the planned quadrotor flip (phi_Q -> pi): both reports name it
    (``tilt max``: |phi_Q| in the plane, the angle of R e3 from e3 in 3D)."""
    wp = planar_scenario["wp"]
    rec = dict(wp.RECOVERY, duration=3.0)
    sc = dict(planar_scenario)
    prov = h2.plan_hybrid(wp.VEHICLE, sc["start"], sc["phases"], check=False, **sc["kw"])
    last, rates = wp.recovery_phase(prov, rec)
    sc["phases"] = wp._phases(wp.swing_phase(), wp.SLACK, last, rates)
    p2 = h2.plan_hybrid(wp.VEHICLE, sc["start"], sc["phases"], check=False, **sc["kw"])
    assert np.abs(p2.sample(np.linspace(0, p2.duration, 2001)).phi_Q[:, 0]).max() > 3.0
    assert [c.name for c in p2.report.failed()] == ["tilt max"]
    x0, phases, kw = _embed_scenario(sc, BETA)
    with pytest.raises(TrajectoryError, match="tilt max"):
        h3.plan_hybrid_3d(HUMMINGBIRD, x0, phases, yaw=BETA + 0.5, **kw)


# ------------------------------------------------------------------------------ analysis script

@pytest.mark.slow
def test_window_passage_3d_script(tmp_path):
    mod = _load("window_passage_3d.py")
    out = mod.run(out_dir=tmp_path, plot=False)
    s = out["summary"]
    assert s["planning_time_s"] < 10.0 and s["plan_feasible"]  # runaway guard; the bar is the script's and s["slack_duration_s"] >= 0.3
    ol = s["open_loop"]
    assert ol["max_load_dev_before_impact_m"] < BEFORE_IMPACT and ol["max_quad_dev_after_impact_m"] < AFTER_IMPACT
    assert min(ol["sim_clearances_certified_m"].values()) >= 0.0
    import json
    doc = json.loads((tmp_path / "window_passage_3d.json").read_text())
    for key in ("plan", "simulation"):
        tr = doc[key]
        assert len(tr["t"]) == len(tr["x_L"]) == len(tr["x_Q"]) == len(tr["tension"]) == len(tr["mode"])
        assert len(tr["x_L"][0]) == 3 and max(np.diff(tr["t"])) <= 1e-3 + 1e-12


def test_pivot_swing_3d_is_a_spherical_pendulum():
    """Fixed pivot: |r| = l and the energy g z_L + |v_L|^2 / 2 are invariants (conical swing);
    at rest hanging the tension is m_L g."""
    v = HUMMINGBIRD
    p0 = np.array([np.sin(0.5), 0.0, -np.cos(0.5)])
    sw = pivot_swing_3d(v, np.zeros(3), np.zeros(3), p0, [0.0, 1.2, 0.0], lambda t, y: np.zeros(3), 2.0)
    t = np.linspace(0.0, 2.0, 41)
    r = np.array([sw["load"](s) for s in t])
    vl = np.array([sw["load_velocity"](s) for s in t])
    np.testing.assert_allclose(np.linalg.norm(r, axis=-1), v.cable_length, atol=1e-8)
    e = v.gravity * r[:, 2] + 0.5 * np.sum(vl * vl, axis=-1)
    np.testing.assert_allclose(e, e[0], atol=1e-8)
    rest = pivot_swing_3d(v, np.zeros(3), np.zeros(3), [0, 0, -1.0], np.zeros(3), lambda t, y: np.zeros(3), 0.5)
    assert rest["tension"](0.3) == pytest.approx(v.load_mass * v.gravity, rel=IDENTITY)
