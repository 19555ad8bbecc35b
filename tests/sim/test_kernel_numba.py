"""The compiled (numba) RK4 kernel against the numpy reference kernel: same trajectories.

Final states agree to KERNEL_ATOL over 10 s on the starts of the solve_ivp accuracy test
(tests/sim/test_sim.py), both splits, with and without actuator limits, through slack and
re-tension events (with and without restitution), with per-run gains and plants, and the
counters and statuses are equal. Skipped when numba is not installed.
"""

import numpy as np
import pytest

from slung_ctrl import ConfigError, Gains, Vehicle, references as R
from slung_ctrl.control import cascade as C
from slung_ctrl.models import planar as P
from slung_ctrl.sim import simulate_batch
from slung_ctrl.sim.batch import KERNEL_ENV

KN = pytest.importorskip("slung_ctrl.sim.kernel_numba", reason="numba is not installed (the `fast` extra)")

KERNEL_ATOL = 1e-9        # final states, compiled vs numpy kernel, 10 s (the bar)
EVENT_ATOL = 1e-9         # located event times [s]
MATH_ATOL = 1e-15         # the kernel's sin/cos/atan2/asin against numpy's libm
GAINS = Gains(quad_attitude=(900.0, 60.0), load_attitude=(5.5, 1.25), load_position=(0.36, 0.33))
LIMITS = C.ActuatorLimits(thrust_max=7.0, moment_max=0.2)


def _accuracy_starts():
    """The five starts of test_rk4_matches_solve_ivp_on_large_taut_runs."""
    x0 = np.zeros((5, 8))
    x0[0, [P.XL, P.PHI_L]] = [-1.0, -0.3]
    x0[1, [P.XL, P.ZL, P.DPHI_L]] = [1.0, -1.0, 1.0]
    x0[2, [P.ZL, P.VZL]] = [1.0, -1.0]
    x0[3, [P.XL, P.PHI_L]] = [0.2, 0.05]
    x0[4, [P.XL, P.VXL]] = [0.5, 1.0]
    return x0


def _event_starts():
    """Starts that lose tension and re-tension (as test_batch_equals_loop / hover regulation)."""
    x0 = np.zeros((3, 8))
    x0[0, [P.PHI_Q, P.DPHI_Q, P.VXL]] = [1.5, 20.0, 3.0]
    x0[1, [P.XL, P.ZL, P.PHI_L]] = [-0.5, 0.5, 0.3]
    x0[2, [P.ZL, P.VZL]] = [0.3, 4.0]                     # thrown up (stays taut)
    return x0


def _both(*args, **kw):
    a = simulate_batch(*args, kernel="numpy", **kw)
    b = simulate_batch(*args, kernel="numba", **kw)
    assert a.kernel == "numpy" and b.kernel == "numba"
    return a, b


def _assert_same(a, b):
    np.testing.assert_allclose(b.x_final, a.x_final, rtol=0, atol=KERNEL_ATOL)
    np.testing.assert_allclose(b.xs_final, a.xs_final, rtol=0, atol=KERNEL_ATOL)
    np.testing.assert_allclose(b.x, a.x, rtol=0, atol=KERNEL_ATOL)
    np.testing.assert_array_equal(b.status, a.status)
    np.testing.assert_array_equal(b.slack_history, a.slack_history)
    for f in ("asin_saturated_steps", "actuator_saturated_steps", "slack_events", "retaut_events"):
        np.testing.assert_array_equal(getattr(b, f), getattr(a, f), err_msg=f)
    for f in ("first_slack_time", "first_retaut_time", "diverged_time"):
        np.testing.assert_allclose(getattr(b, f), getattr(a, f), rtol=0, atol=EVENT_ATOL, err_msg=f)
    np.testing.assert_allclose(b.min_tension, a.min_tension, rtol=0, atol=KERNEL_ATOL)


@pytest.mark.parametrize("split", C.SPLITS)
@pytest.mark.parametrize("limited", [False, True])
def test_compiled_kernel_matches_numpy_on_the_accuracy_starts(vehicle, split, limited):
    lim = LIMITS if limited else None
    a, b = _both(vehicle, GAINS, R.hover(), _accuracy_starts(), 10.0, split=split, limits=lim)
    _assert_same(a, b)
    assert a.asin_saturated.any()                      # the fifth start crosses the asin cusp
    if limited:
        assert a.actuator_saturated.any()


@pytest.mark.parametrize("split", C.SPLITS)
@pytest.mark.parametrize("restitution", [0.0, 0.3])
def test_compiled_kernel_matches_numpy_through_slack_and_impacts(vehicle, split, restitution):
    ref = R.sinusoid((0.2, 0.1), 0.3)
    x0 = _event_starts() + ref.feedforward([0.0], vehicle).state
    a, b = _both(vehicle, GAINS, ref, x0, 10.0, 2e-3, split=split, restitution=restitution,
                 limits=C.ActuatorLimits(thrust_max=12.0))
    _assert_same(a, b)
    assert a.slack[0] and (restitution > 0 or a.retaut_events[0] > 0)   # events are compared too


@pytest.mark.slow   # 30 s; the accuracy-start and event tests above keep both kernels equal in the default suite
def test_compiled_kernel_matches_numpy_with_per_run_gains_and_plants(vehicle):
    B = 4
    plant = Vehicle(quad_mass=np.array([0.5, 0.55, 0.45, 0.5]), load_mass=np.array([0.09, 0.1, 0.08, 0.09]),
                    cable_length=np.array([1.0, 0.9, 1.1, 1.0]), quad_inertia=np.full(B, 0.0023))
    gains = Gains(quad_attitude=(np.array([900.0, 900.0, 700.0, -900.0]), 60.0), load_attitude=(5.5, 1.25),
                  load_position=(0.36, np.array([0.33, 0.4, 0.33, 0.33])))
    x0 = np.zeros((B, 8))
    x0[0, P.XL] = 0.4
    x0[1, [P.PHI_Q, P.DPHI_Q, P.VXL]] = [1.5, 20.0, 3.0]
    x0[2, [P.ZL, P.PHI_L]] = [0.3, 0.2]
    x0[3, P.PHI_Q] = 0.1                                  # diverges
    ref = R.sinusoid((0.2, 0.1), 0.3)
    x0 += ref.feedforward([0.0], vehicle).state
    for ctrl in (vehicle, None):                          # shared and per-run controller models
        a, b = _both(plant, gains, ref, x0, 10.0, controller_vehicle=ctrl, split="mass_weighted")
        _assert_same(a, b)
        assert a.diverged[3] and a.slack[1]


def test_results_do_not_depend_on_threads_or_batch_position(vehicle):
    rng = np.random.default_rng(3)
    ref = R.sinusoid((0.3, 0.1), 0.3)
    x0 = np.repeat(ref.feedforward([0.0], vehicle).state, 301, axis=0)
    x0[:, [P.XL, P.ZL, P.PHI_L]] += rng.uniform(-0.3, 0.3, (301, 3))
    kw = dict(split="paper", kernel="numba", record_dt=0.1)
    one = simulate_batch(vehicle, GAINS, ref, x0, 2.0, threads=1, **kw)
    two = simulate_batch(vehicle, GAINS, ref, x0, 2.0, threads=2, **kw)
    part = simulate_batch(vehicle, GAINS, ref, x0[7:50], 2.0, threads=1, **kw)
    np.testing.assert_array_equal(two.x, one.x)           # bit for bit
    np.testing.assert_array_equal(part.x, one.x[7:50])


def test_kernel_math_matches_libm():
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-50.0, 50.0, 20000), rng.uniform(-1e-4, 1e-4, 1000), [0.0, np.pi, -np.pi / 2]])
    s, c = np.array([KN.sincos(v) for v in x]).T
    np.testing.assert_allclose(s, np.sin(x), rtol=0, atol=MATH_ATOL)
    np.testing.assert_allclose(c, np.cos(x), rtol=0, atol=MATH_ATOL)
    y, z = rng.standard_normal(20000), rng.standard_normal(20000)
    y[:4], z[:4] = [0.0, 1.0, -1.0, 0.0], [1.0, 0.0, 0.0, -1.0]
    np.testing.assert_allclose([KN.atan2(a, b) for a, b in zip(y, z)], np.arctan2(y, z), rtol=0, atol=MATH_ATOL)
    v = np.concatenate([rng.uniform(-1.0, 1.0, 20000), 1.0 - np.exp(rng.uniform(-35.0, 0.0, 500)), [1.0, -1.0]])
    np.testing.assert_allclose([KN.asin(a) for a in v], np.arcsin(v), rtol=0, atol=MATH_ATOL)
    assert np.isnan(KN.sincos(np.nan)[0]) and np.isnan(KN.atan2(np.nan, 1.0)) and np.isnan(KN.atan2(1.0, np.nan))


def test_kernel_choice(vehicle, monkeypatch):
    x0 = _accuracy_starts()[:1]
    assert simulate_batch(vehicle, GAINS, R.hover(), x0, 0.1, split="paper").kernel == "numpy"   # small: auto
    assert simulate_batch(vehicle, GAINS, R.hover(), np.repeat(x0, 30, 0), 10.0, split="paper").kernel == "numba"
    monkeypatch.setenv(KERNEL_ENV, "numba")
    assert simulate_batch(vehicle, GAINS, R.hover(), x0, 0.1, split="paper").kernel == "numba"
    # the attitude modes have no compiled kernel: the environment leaves them on numpy, an
    # explicit request is an error
    assert simulate_batch(vehicle, GAINS, R.quad_attitude(0.1), x0, 0.1, split="paper").kernel == "numpy"
    with pytest.raises(ConfigError, match="quad_attitude"):
        simulate_batch(vehicle, GAINS, R.quad_attitude(0.1), x0, 0.1, split="paper", kernel="numba")
    monkeypatch.setenv(KERNEL_ENV, "numpy")
    assert simulate_batch(vehicle, GAINS, R.hover(), np.repeat(x0, 30, 0), 10.0, split="paper").kernel == "numpy"
    monkeypatch.setenv(KERNEL_ENV, "fast")
    with pytest.raises(ConfigError, match=KERNEL_ENV):
        simulate_batch(vehicle, GAINS, R.hover(), x0, 0.1, split="paper")
    monkeypatch.delenv(KERNEL_ENV)
    with pytest.raises(ConfigError, match="kernel"):
        simulate_batch(vehicle, GAINS, R.hover(), x0, 0.1, split="paper", kernel="jax")


def test_event_stops_do_not_change_the_other_runs_bits(vehicle):
    # the multi-step kernel stops every run at the first step where some run's tension
    # reaches 0, and the slack runs are stepped by the compiled slack step: a run's bits must
    # not depend on which other runs share its batch
    ref = R.sinusoid((0.2, 0.1), 0.3)
    rng = np.random.default_rng(5)
    calm = np.repeat(ref.feedforward([0.0], vehicle).state, 40, axis=0)
    calm[:, [P.XL, P.ZL, P.PHI_L]] += rng.uniform(-0.2, 0.2, (40, 3))
    x0 = np.concatenate([_event_starts() + ref.feedforward([0.0], vehicle).state, calm])
    kw = dict(split="paper", kernel="numba", record_dt=0.05, limits=C.ActuatorLimits(thrust_max=12.0))
    both = simulate_batch(vehicle, GAINS, ref, x0, 4.0, 2e-3, **kw)
    events = simulate_batch(vehicle, GAINS, ref, x0[:3], 4.0, 2e-3, **kw)
    quiet = simulate_batch(vehicle, GAINS, ref, x0[3:], 4.0, 2e-3, **kw)
    assert both.slack[0] and not quiet.slack.any()
    np.testing.assert_array_equal(both.x[:3], events.x)
    np.testing.assert_array_equal(both.x[3:], quiet.x)
    np.testing.assert_array_equal(both.xs_final[:3], events.xs_final)
    np.testing.assert_array_equal(both.first_slack_time[:3], events.first_slack_time)
    np.testing.assert_array_equal(both.min_tension[3:], quiet.min_tension)
    np.testing.assert_array_equal(both.asin_saturated_steps, np.concatenate([events.asin_saturated_steps,
                                                                             quiet.asin_saturated_steps]))


def test_small_argument_branches_are_the_full_functions_bit_for_bit():
    # the stage passes evaluate these branches first and keep their values where they apply:
    # they must be the full functions' bits there (else a run's bits would depend on its block)
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.uniform(-KN.SMALL_ANGLE, KN.SMALL_ANGLE, 5000), [0.0, -0.0, KN.SMALL_ANGLE,
                                                                          -KN.SMALL_ANGLE]])
    assert all(KN._sc_poly(v) == KN.sincos(v) for v in x)
    den = rng.uniform(1e-3, 10.0, 5000)
    num = den * rng.uniform(-KN.ATAN_SMALL, KN.ATAN_SMALL, 5000)
    assert all(np.copysign(KN._atan_poly(abs(a) / b), a) == KN.atan2(a, b) for a, b in zip(num, den))
    v = np.concatenate([rng.uniform(-KN.ASIN_SMALL, KN.ASIN_SMALL, 5000), [KN.ASIN_SMALL, -KN.ASIN_SMALL]])
    assert all(np.copysign(KN._asin_small(abs(a)), a) == KN.asin(a) for a in v)


def test_compiled_kernel_matches_numpy_through_divergence_checks(vehicle, monkeypatch):
    # runs leave a tight position bound at checks (every 20 steps) and records (every 25)
    # that fall inside the compiled spans of kernel_span (16, 32, 64, ... steps from the start):
    # frozen states, diverged times, histories and counters as the numpy kernel's
    from slung_ctrl.sim import batch

    # which runs Python's own check freezes, per kernel: on the compiled path the four runs that
    # leave the bound must be frozen inside kernel_span's loop, not by this check
    froze = {"numpy": [], "numba": []}
    orig = batch._Chunk._check

    def spy(self, k, X, last_good, frozen, *rest):
        before = frozen.copy()
        out = orig(self, k, X, last_good, frozen, *rest)
        froze["numba" if self.S.compiled else "numpy"].append(np.flatnonzero(frozen & ~before) + self.lo)
        return out

    monkeypatch.setattr(batch._Chunk, "_check", spy)
    rng = np.random.default_rng(0)
    x0 = np.zeros((40, 8))
    x0[:, [P.XL, P.ZL, P.PHI_L]] = rng.uniform(-0.3, 0.3, (40, 3))
    x0[:4, P.VXL] = [1.0, -1.0, 0.5, 2.0]
    a, b = _both(vehicle, GAINS, R.hover(), x0, 4.0, 2e-3, split="paper", record_dt=0.05,
                 divergence_bounds={"position": 0.45})
    _assert_same(a, b)
    np.testing.assert_array_equal(b.diverged_time, a.diverged_time)
    assert a.diverged[:4].all() and not a.diverged[4:].all()
    python_froze = set(np.concatenate(froze["numba"] or [np.zeros(0, int)]).tolist())
    assert not python_froze & {0, 1, 2, 3}
    assert {0, 1, 2, 3} <= set(np.concatenate(froze["numpy"]).tolist())     # the spy sees the numpy kernel's
    np.testing.assert_allclose(b.max_swing, a.max_swing, rtol=0, atol=KERNEL_ATOL)


def test_small_argument_evaluation_is_the_full_one_bit_for_bit():
    # the whole fast evaluation (small-argument branches, e_L = atan2(A0, A1) + phi_L without
    # the wrap) where it reports ok must give the full evaluation's bits (else a run's bits
    # would depend on its block); these states take both paths
    rng = np.random.default_rng(2)
    prm = (0.36, 0.33, 5.5, 1.25, 900.0, 60.0, 1.3, 0.77, -0.5, -9.81, 0.01, 0.01, 1.0, 12.0, 0.2)
    n_ok = 0
    for lim in (False, True):
        for _ in range(3000):
            q = rng.uniform(-0.9, 0.9, 4)
            v = rng.uniform(-3.0, 3.0, 4)
            c = (rng.uniform(-1.0, 1.0), rng.uniform(5.0, 15.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0),
                 rng.uniform(-0.5, 0.5), rng.uniform(-0.3, 0.3), rng.uniform(-50.0, 50.0))
            fast = KN._accel_g(*q, *v, *c, prm, lim, True)
            full = KN._accel_g(*q, *v, *c, prm, lim, False)
            assert full[7]
            if fast[7]:
                n_ok += 1
                assert fast[:7] == full[:7], (q, v, c, lim)
    assert 300 < n_ok < 5700
