"""Batched closed-loop simulator: accuracy against solve_ivp and the single-run hybrid
integrator, the fused kernel against the readable cascade, convergence and its failure when
the time scales are not separated, batch == loop, outcomes as status values, input checks."""

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from slung_ctrl import ConfigError, Gains, ShapeError, Vehicle, references as R
from slung_ctrl.control import cascade as C
from slung_ctrl.hybrid import simulate as hybrid
from slung_ctrl.models import planar as P
from slung_ctrl.sim import Status, kernel as K, simulate, simulate_batch
from slung_ctrl.sim.batch import DEFAULT_DT

IVP_RTOL, IVP_ATOL = 1e-10, 1e-12
FINAL_ATOL = 1e-6          # RK4 at DEFAULT_DT vs solve_ivp, final state after 10 s
SATURATED_ATOL = 1e-4      # same, for runs that enter asin saturation (sqrt cusp of asin at |v| = 1)
KERNEL_RTOL = 1e-12        # fused in-place kernel vs cascade.control + planar.rhs
HYBRID_ATOL = 1e-9         # batched event location vs hybrid.simulate (Brent), same RK4 grid
LOOP_ATOL = 1e-12          # batch vs loop of single runs

GAINS = Gains(quad_attitude=(900.0, 60.0), load_attitude=(5.5, 1.25), load_position=(0.36, 0.33))


def _ivp_final(vehicle, gains, ff, x0, horizon):
    """Final states of the readable closed loop by DOP853 (constant feedforward: hover)."""
    def f(t, y):
        x = y.reshape(-1, 8)
        u, _ = C.control(x, ff, gains, vehicle, split="paper")
        return P.rhs(x, u, vehicle).ravel()

    sol = solve_ivp(f, (0.0, horizon), x0.ravel(), method="DOP853", rtol=IVP_RTOL, atol=IVP_ATOL)
    assert sol.success
    return sol.y[:, -1].reshape(-1, 8)


def test_rk4_matches_solve_ivp_on_large_taut_runs(vehicle):
    x0 = np.zeros((5, 8))
    x0[0, [P.XL, P.PHI_L]] = [-1.0, -0.3]                            # 1 m off, load leaning
    x0[1, [P.XL, P.ZL, P.DPHI_L]] = [1.0, -1.0, 1.0]                 # 1.4 m off, swinging
    x0[2, [P.ZL, P.VZL]] = [1.0, -1.0]                               # 1 m high, falling
    x0[3, [P.XL, P.PHI_L]] = [0.2, 0.05]
    x0[4, [P.XL, P.VXL]] = [0.5, 1.0]                                # enters asin saturation
    ff = C.nominal(R.hover(), [0.0], vehicle).take(0)
    res = simulate_batch(vehicle, GAINS, R.hover(), x0, 10.0, split="paper")
    assert res.dt == DEFAULT_DT and not res.slack.any()
    want = _ivp_final(vehicle, GAINS, ff, x0, 10.0)
    err = np.max(np.abs(res.x_final - want), axis=1)
    smooth = res.asin_saturated_steps == 0
    assert smooth.tolist() == [True, True, True, True, False]
    assert np.all(err[smooth] < FINAL_ATOL), err
    assert np.all(err[~smooth] < SATURATED_ATOL), err


@pytest.mark.slow
def test_rk4_matches_solve_ivp_on_a_sinusoid(vehicle):
    ref = R.sinusoid((0.3, 0.1), 0.3)
    x0 = np.repeat(ref.feedforward([0.0], vehicle).state, 3, axis=0)
    x0[0, P.XL] += 0.3
    x0[1, P.ZL] += 1.0
    x0[2, [P.XL, P.PHI_L]] += [-1.0, -0.3]

    def f(t, y):
        x = y.reshape(-1, 8)
        u, _ = C.control(x, C.nominal(ref, [t], vehicle).take(0), GAINS, vehicle, split="paper")
        return P.rhs(x, u, vehicle).ravel()

    sol = solve_ivp(f, (0.0, 10.0), x0.ravel(), method="DOP853", rtol=IVP_RTOL, atol=IVP_ATOL)
    res = simulate_batch(vehicle, GAINS, ref, x0, 10.0, split="paper")
    err = np.max(np.abs(res.x_final - sol.y[:, -1].reshape(-1, 8)), axis=1)
    tol = np.where(res.asin_saturated_steps == 0, FINAL_ATOL, SATURATED_ATOL)
    assert np.all(err < tol), err


@pytest.mark.parametrize("split", C.SPLITS)
@pytest.mark.parametrize("limited", [False, True])
def test_fused_kernel_matches_readable_path(rng, split, limited):
    n = 64
    plant = Vehicle(quad_mass=rng.uniform(0.4, 0.6, n), load_mass=rng.uniform(0.05, 0.12, n),
                    cable_length=rng.uniform(0.8, 1.2, n), quad_inertia=rng.uniform(0.002, 0.003, n))
    ctrl = Vehicle(quad_mass=0.5, load_mass=0.09, cable_length=1.0, quad_inertia=0.0025)
    gains = Gains(quad_attitude=(rng.uniform(500, 1000, n), 60.0), load_attitude=(5.5, rng.uniform(1, 2, n)),
                  load_position=(0.36, 0.33))
    limits = C.ActuatorLimits(thrust_max=7.0, moment_max=0.2) if limited else None
    x = np.zeros((n, 8))
    x[:, :2] = rng.normal(0, 0.5, (n, 2))
    x[:, 2] = rng.uniform(-1.2, 1.2, n)
    x[:, 3] = x[:, 2] + rng.uniform(-1.2, 1.2, n)
    x[:, 4:] = rng.normal(0, 1.0, (n, 4))
    ff = C.nominal(R.sinusoid((0.4, 0.2), 0.4), [0.83], ctrl).take(0)
    u, d = C.control(x, ff, gains, ctrl, limits=limits, split=split)
    want = P.rhs(x, u, plant)[:, 4:]
    kern = K.FusedLoadPosition(n, plant, ctrl, gains, limits)
    out = np.empty((4, n))
    diag = type("D", (), {})()
    diag.tp, diag.sat_v, diag.sat_f = np.empty(n), np.zeros(n, bool), np.zeros(n, bool)
    consts = K.pack_constants(K.stage_constants(ff, gains, ctrl, split))
    kern.accel(np.ascontiguousarray(x[:, :4].T), np.ascontiguousarray(x[:, 4:].T), consts, out, diag)
    np.testing.assert_allclose(out.T, want, rtol=KERNEL_RTOL, atol=KERNEL_RTOL * np.abs(want).max())
    np.testing.assert_array_equal(diag.sat_v, d.asin_saturated)
    assert d.asin_saturated.any()
    if limited:
        np.testing.assert_array_equal(diag.sat_f, d.thrust_saturated | d.moment_saturated)
    T = P.tension(x, u, plant)
    np.testing.assert_allclose(diag.tp * plant.load_mass / plant.total_mass, T, rtol=1e-12, atol=1e-12)


def test_hover_regulation_converges(vehicle):
    x0 = np.zeros((3, 8))
    x0[0, [P.XL, P.PHI_L]] = [0.5, 0.3]
    x0[1, [P.ZL, P.PHI_L]] = [0.5, -0.3]
    x0[2, [P.XL, P.ZL, P.PHI_L]] = [-0.5, 0.5, 0.3]
    res = simulate_batch(vehicle, GAINS, R.hover(), x0, 25.0, 2e-3, split="paper")
    assert res.converged.all() and not res.diverged.any()
    # the third start saturates tier 2 (v -> -1 commands phi_Q - phi_L = -pi/2: no tension),
    # loses tension briefly and still converges
    assert res.slack.tolist() == [False, False, True] and res.asin_saturated[2]
    assert np.all(res.error[:, -1] < 0.01 * 0.5)                    # 1 % of the initial error
    # the slowest mode is the vertical one, m e'' + k_d e' + k_p e = 0: decay k_d / (2 m)
    np.testing.assert_allclose(res.decay_rate[:2], 0.33 / (2 * vehicle.total_mass), rtol=0.1)
    assert res.decay_rate[2] > 0.2


def test_inner_loop_slower_than_middle_loop_fails(vehicle):
    """Time-scale separation violated: tier 1 at ~3-5 rad/s under a tier 2 at ~8 rad/s."""
    gains = Gains(quad_attitude=(np.array([25.0, 9.0]), np.array([10.0, 6.0])), load_attitude=(5.5, 1.25),
                  load_position=(0.36, 0.33))
    x0 = np.zeros((2, 8))
    x0[:, [P.XL, P.PHI_L]] = [0.5, 0.3]
    res = simulate_batch(vehicle, gains, R.hover(), x0, 6.0, 2e-3, split="paper")
    assert not res.converged.any()
    assert np.all(res.slack | res.diverged)
    assert np.all(res.error.max(axis=1) > 2.0)                       # metres away


def test_events_match_the_single_run_hybrid_integrator(vehicle):
    """Tension lost by over-rotating the quadrotor, then a cable jerk: times and states as hybrid.simulate."""
    x0 = np.zeros(8)
    x0[[P.PHI_Q, P.DPHI_Q, P.VXL]] = [1.5, 20.0, 3.0]
    horizon, dt = 0.6, 1e-3
    res = simulate(vehicle, GAINS, R.hover(), x0, horizon, dt, record_dt=dt, split="paper")
    ff = C.nominal(R.hover(), [0.0], vehicle).take(0)

    def u_fn(t, x, mode):
        xt = P.slack_to_taut(x, vehicle) if mode == "slack" else x
        return C.control(xt, ff, GAINS, vehicle, split="paper")[0]

    ref = hybrid.simulate_hybrid(vehicle, x0, u_fn, np.linspace(0.0, horizon, int(round(horizon / dt)) + 1))
    kinds = [e.kind for e in ref.events]
    assert kinds == ["slack", "taut"] and res.slack_events == 1 and res.retaut_events == 1
    assert abs(res.first_slack_time - ref.events[0].t) < HYBRID_ATOL
    assert abs(res.first_retaut_time - ref.events[1].t) < HYBRID_ATOL
    np.testing.assert_allclose(res.xs_final, ref.xs[-1], rtol=0, atol=HYBRID_ATOL)
    np.testing.assert_array_equal(res.slack_history, ref.mode == "slack")
    # the slack samples report the taut chart: phi_L from the cable direction
    i = int(np.argmax(res.slack_history))
    r = ref.xs[i, [P.S_XL, P.S_ZL]] - ref.xs[i, [P.S_XQ, P.S_ZQ]]
    np.testing.assert_allclose(res.x[i, P.PHI_L], np.arctan2(r[0], -r[1]), atol=1e-12)
    assert res.min_tension == 0.0 and res.slack


def test_batch_equals_loop(vehicle):
    B = 4
    plant = Vehicle(quad_mass=np.array([0.5, 0.55, 0.45, 0.5]), load_mass=np.array([0.09, 0.1, 0.08, 0.09]),
                    cable_length=np.array([1.0, 0.9, 1.1, 1.0]), quad_inertia=np.full(B, 0.0023))
    gains = Gains(quad_attitude=(np.array([900.0, 900.0, 700.0, -900.0]), 60.0), load_attitude=(5.5, 1.25),
                  load_position=(0.36, np.array([0.33, 0.4, 0.33, 0.33])))
    x0 = np.zeros((B, 8))
    x0[0, P.XL] = 0.4
    x0[1, [P.PHI_Q, P.DPHI_Q, P.VXL]] = [1.5, 20.0, 3.0]              # goes slack and back
    x0[2, [P.ZL, P.PHI_L]] = [0.3, 0.2]
    x0[3, P.PHI_Q] = 0.1                                              # negative k_p^Q: diverges
    kw = dict(controller_vehicle=vehicle, record_dt=0.05)
    ref = R.sinusoid((0.2, 0.1), 0.3)
    x0 += ref.feedforward([0.0], vehicle).state
    res = simulate_batch(plant, gains, ref, x0, 1.5, **kw, split="paper")
    assert res.slack[1] and res.diverged[3] and not res.diverged[:3].any()
    for i in range(B):
        vi = Vehicle(quad_mass=plant.quad_mass[i], load_mass=plant.load_mass[i],
                     cable_length=plant.cable_length[i], quad_inertia=plant.quad_inertia[i])
        gi = Gains(quad_attitude=(gains.quad_attitude[0][i], 60.0), load_attitude=(5.5, 1.25),
                   load_position=(0.36, gains.load_position[1][i]))
        one = simulate(vi, gi, ref, x0[i], 1.5, **kw, split="paper")
        np.testing.assert_allclose(one.x, res.x[i], rtol=0, atol=LOOP_ATOL)
        assert one.status == res.status[i] and one.slack_events == res.slack_events[i]
        np.testing.assert_allclose(one.first_slack_time, res.first_slack_time[i], atol=LOOP_ATOL)


def test_batch_with_per_run_controller_model_equals_loop(vehicle):
    """A batched plant with the default controller model (the same batched vehicle): per-run flatness."""
    plant = Vehicle(quad_mass=np.array([0.5, 0.55, 0.45]), load_mass=np.array([0.09, 0.1, 0.08]),
                    cable_length=np.array([1.0, 0.9, 1.1]), quad_inertia=np.array([0.0023, 0.0025, 0.002]))
    ref = R.sinusoid((0.2, 0.1), 0.3)
    x0 = np.zeros((3, 8))
    x0[0, P.XL] = 0.4
    x0[1, [P.PHI_Q, P.DPHI_Q, P.VXL]] = [1.5, 20.0, 3.0]
    x0[2, [P.ZL, P.PHI_L]] = [0.3, 0.2]
    x0 += ref.feedforward([0.0], vehicle).state
    res = simulate_batch(plant, GAINS, ref, x0, 1.0, record_dt=0.05, split="paper")
    assert res.x_ref.shape == (3, res.t.size, 8) and res.slack[1]
    for i in range(3):
        vi = Vehicle(quad_mass=plant.quad_mass[i], load_mass=plant.load_mass[i],
                     cable_length=plant.cable_length[i], quad_inertia=plant.quad_inertia[i])
        one = simulate(vi, GAINS, ref, x0[i], 1.0, record_dt=0.05, split="paper")
        np.testing.assert_allclose(one.x, res.x[i], rtol=0, atol=LOOP_ATOL)
        np.testing.assert_allclose(one.x_ref, res.x_ref[i], rtol=0, atol=LOOP_ATOL)
        assert one.status == res.status[i]


def test_quad_attitude_mode_is_eq26(vehicle):
    """Prop. 1 alone: e'' = -900 e - 60 e' is critically damped, e(t) = e0 (1 + 30 t) exp(-30 t)."""
    ref = R.quad_attitude(angle=0.2)
    res = simulate(vehicle, GAINS, ref, np.zeros(8), 0.6, 1e-3, record_dt=0.01, split="paper")
    e = res.x[:, P.PHI_Q] - 0.2
    want = -0.2 * (1.0 + 30.0 * res.t) * np.exp(-30.0 * res.t)
    np.testing.assert_allclose(e, want, rtol=0, atol=1e-8)
    assert res.converged and 20.0 < res.decay_rate < 31.0


def test_load_attitude_mode_tracks(vehicle):
    ref = R.load_attitude(angle=0.0, amplitude=0.2, frequency_hz=0.3)
    x0 = np.zeros(8)
    x0[P.PHI_L] = 0.1
    res = simulate(vehicle, GAINS, ref, x0, 4.0, 1e-3, split="paper")
    assert res.converged and res.error[-1] < 1e-3 and not res.asin_saturated


def test_divergence_is_a_status_not_an_exception(vehicle):
    gains = Gains(quad_attitude=(np.array([900.0, -900.0]), 60.0), load_attitude=(5.5, 1.25),
                  load_position=(0.36, 0.33))
    x0 = np.zeros((2, 8))
    x0[:, P.PHI_Q] = 0.05
    res = simulate_batch(vehicle, gains, R.hover(), x0, 3.0, 2e-3, split="paper")
    assert res.status[1] & Status.DIVERGED and not res.diverged[0] and res.converged[0]
    assert np.all(np.isfinite(res.x)) and 0.0 < res.diverged_time[1] < 3.0
    np.testing.assert_array_equal(res.x[1, -1], res.x_final[1])      # frozen


def test_actuator_saturation_is_flagged(vehicle):
    x0 = np.zeros(8)
    x0[P.ZL] = -0.5
    lim = C.ActuatorLimits(thrust_max=5.9)   # hover needs 5.79 N, the climb asks 5.97 N
    res = simulate(vehicle, GAINS, R.hover(), x0, 1.0, 2e-3, limits=lim, split="paper")
    assert res.actuator_saturated and res.actuator_saturated_steps > 0


def test_result_is_a_frozen_record(vehicle):
    res = simulate_batch(vehicle, GAINS, R.hover(), np.zeros((2, 8)), 0.1, 1e-3, record_dt=0.01, split="paper")
    assert res.t.shape == (11,) and res.x.shape == (2, 11, 8)
    assert res.converged.shape == (2,) and res.converged.dtype == bool and res.status.shape == (2,)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.t = None
    with pytest.raises(ValueError):
        res.x[0, 0, 0] = 1.0


@pytest.mark.parametrize("kw", [dict(x0=np.zeros(8)), dict(x0=np.zeros((2, 7)))])
def test_a_misshapen_state_is_a_shape_error(vehicle, kw):
    """An x0 of the wrong shape is the caller's programming error (ShapeError), not a config value."""
    args = dict(vehicle=vehicle, gains=GAINS, reference=R.hover(), x0=np.zeros((2, 8)), horizon=1.0, split="paper")
    args.update(kw)
    with pytest.raises(ShapeError, match="`x0`"):
        simulate_batch(**args)


@pytest.mark.parametrize("kw, arg", [
    (dict(x0=np.full((1, 8), np.nan)), "x0"),
    (dict(horizon=0.0), "horizon"),
    (dict(horizon=-1.0), "horizon"),
    (dict(dt=np.nan), "dt"),
    (dict(gains=(1.0, 2.0)), "gains"),
    (dict(reference=R.from_trajectory(type("T", (), {"flat": lambda s, t: np.zeros((len(t), 7, 2)),
                                                     "duration": 1.0, "degree": 5})())), "reference"),
    (dict(vehicle=Vehicle(quad_mass=np.array([0.5, 0.6, 0.7]), load_mass=0.09, cable_length=1.0,
                          quad_inertia=0.0023)), "vehicle"),
    (dict(restitution=2.0), "restitution"),
    (dict(record_dt=0.0), "record_dt"),
    (dict(split="even"), "split"),
])
def test_bad_input_names_the_argument(vehicle, kw, arg):
    args = dict(vehicle=vehicle, gains=GAINS, reference=R.hover(), x0=np.zeros((2, 8)), horizon=1.0, split="paper")
    args.update(kw)
    with pytest.raises(ConfigError, match=f"`{arg}`"):
        simulate_batch(**args)


def test_non_finite_gains_are_rejected():
    with pytest.raises(ConfigError, match="quad_attitude"):
        Gains(quad_attitude=(np.inf, 1.0), load_attitude=(1.0, 1.0), load_position=(1.0, 1.0))


@pytest.mark.slow
def test_paper_figure_scripts(tmp_path, monkeypatch):
    """analysis/fig4_sinusoid.py and fig7_chirp.py run and keep their figures of merit."""
    import importlib.util
    import pathlib

    root = pathlib.Path(__file__).resolve().parents[2]
    monkeypatch.setenv("MPLBACKEND", "Agg")

    def load(name):
        spec = importlib.util.spec_from_file_location(name, root / "analysis" / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        mod.REPORTS = tmp_path
        return mod

    fig4 = load("fig4_sinusoid").main()
    assert fig4["paper"]["converged"][0] and all(fig4["mass_weighted"]["converged"])
    fig7 = load("fig7_chirp").main()
    for case in fig7.values():
        assert case["f_tracked_hz"] >= 0.49 and case["quad_ptp_reduction"] > 0.6
    assert (tmp_path / "fig9_quad_motion.png").exists()


def test_split_has_no_default(vehicle):
    """No silent model variant: the tier-3 split must be named (or come from a Cascade)."""
    with pytest.raises(TypeError, match="split"):
        simulate_batch(vehicle, GAINS, R.hover(), np.zeros((1, 8)), 0.1)
    with pytest.raises(TypeError, match="split"):
        C.control(np.zeros(8), C.nominal(R.hover(), [0.0], vehicle).take(0), GAINS, vehicle)


@pytest.mark.parametrize("split", C.SPLITS)
def test_simulate_loop_is_simulate_batch_of_the_spec(vehicle, split):
    """sim.simulate_loop runs the spec's gains, reference, split and limits, nothing else."""
    from slung_ctrl.sim import simulate_loop

    loop = C.Cascade(gains=GAINS, vehicle=vehicle, reference=R.hover(), split=split, thrust_max=5.9,
                     thrust_min=None, moment_max=0.05, timing=None, plant=None)
    x0 = np.zeros((2, 8))
    x0[:, P.ZL] = [-0.5, 0.2]
    x0[1, P.XL] = 0.3
    res = simulate_loop(loop, x0, 1.0, 2e-3, record_dt=0.01)
    want = simulate_batch(vehicle, GAINS, R.hover(), x0, 1.0, 2e-3, limits=loop.limits, split=split, record_dt=0.01)
    np.testing.assert_array_equal(res.x, want.x)
    assert res.actuator_saturated[0]                      # the limits were applied
    free = simulate_batch(vehicle, GAINS, R.hover(), x0, 1.0, 2e-3, split=split, record_dt=0.01)
    assert np.abs(free.x - res.x).max() > 1e-6
    with pytest.raises(ConfigError, match="`split`"):
        simulate_loop(loop, x0, 1.0, split="paper")
