"""The sampled controller in the simulator (#12 part 3): commands from the state at t_k, applied
delay_s late and held; step chosen so samples and applications are step boundaries."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from slung_ctrl import ConfigError, Gains, Vehicle, config, references as R
from slung_ctrl.control import cascade as C
from slung_ctrl.models import planar as P
from slung_ctrl.params import ControllerTiming
from slung_ctrl.sim import simulate, simulate_batch, simulate_loop
from slung_ctrl.verify import checks

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "fail-mass-error.yaml"  # the old certified gains (paper split)
HELD_ATOL = 1e-8   # RK4 at 1 ms with a constant input on each step vs DOP853 per hold interval
GAINS = Gains(quad_attitude=(900.0, 60.0), load_attitude=(5.5, 1.25), load_position=(0.36, 0.33))


@pytest.fixture
def vehicle():
    return Vehicle(quad_mass=0.5, load_mass=0.09, cable_length=1.0, quad_inertia=0.0023)


def test_held_input_matches_a_piecewise_constant_oracle(vehicle):
    """200 Hz, one period of latency: on [kT, (k+1)T] the input is the command computed from
    x((k-1)T) (the nominal input for k = 0); DOP853 per interval is the oracle."""
    timing = ControllerTiming(rate_hz=200.0, delay_s=0.005)
    x0 = np.zeros(8)
    x0[[P.PHI_Q, P.PHI_L, P.XL]] = [0.05, -0.03, 0.1]
    horizon = 0.5
    res = simulate(vehicle, GAINS, R.hover(), x0, horizon, 1e-3, split="paper", timing=timing)
    assert res.dt == pytest.approx(1e-3)
    ff = C.nominal(R.hover(), [0.0], vehicle).take(0)
    u = np.array([float(ff.thrust), float(ff.moment)])
    x, T = x0.copy(), timing.period
    for k in range(int(round(horizon / T))):
        u_next, _ = C.control(x, ff, GAINS, vehicle, split="paper")   # sampled at kT, applied at (k+1)T
        sol = solve_ivp(lambda t, y, u=u: P.rhs(y, u, vehicle), (k * T, (k + 1) * T), x, method="DOP853",
                        rtol=1e-12, atol=1e-14)
        x, u = sol.y[:, -1], np.asarray(u_next, float)
    np.testing.assert_allclose(res.x_final, x, rtol=0, atol=HELD_ATOL)
    # and not the continuous loop's trajectory (the hold and latency do change it)
    cont = simulate(vehicle, GAINS, R.hover(), x0, horizon, 1e-3, split="paper")
    assert np.abs(cont.x_final - x).max() > 1e3 * HELD_ATOL


def test_step_is_refined_to_put_samples_and_latency_on_steps(vehicle):
    x0 = np.zeros((1, 8))
    r = simulate_batch(vehicle, GAINS, R.hover(), x0, 0.1, 1e-3, split="paper",
                       timing=ControllerTiming(rate_hz=500.0, delay_s=0.0015))
    assert r.dt == pytest.approx(5e-4)            # 2 ms / 4: the 1.5 ms latency is 3 steps
    r = simulate_batch(vehicle, GAINS, R.hover(), x0, 0.1, 3e-3, split="paper",
                       timing=ControllerTiming(rate_hz=300.0, delay_s=0.0))
    assert r.dt == pytest.approx(1 / 300.0 / 2)   # period / ceil(period / dt)
    with pytest.raises(ConfigError, match="timing"):
        simulate_batch(vehicle, GAINS, R.hover(), x0, 0.1, 1e-3, split="paper", timing=(500.0, 0.003))


def test_slack_events_work_with_the_held_input(vehicle):
    """The over-rotation of tests/sim/test_sim.py's event test, at 1 kHz: the cable goes slack and
    re-tensions, located with the held input, and the run stays finite."""
    x0 = np.zeros(8)
    x0[[P.PHI_Q, P.DPHI_Q, P.VXL]] = [1.5, 20.0, 3.0]
    cont = simulate(vehicle, GAINS, R.hover(), x0, 0.6, 1e-3, split="paper")
    res = simulate(vehicle, GAINS, R.hover(), x0, 0.6, 1e-3, split="paper",
                   timing=ControllerTiming(rate_hz=1000.0))
    assert res.slack_events >= 1 and res.retaut_events >= 1
    assert abs(res.first_slack_time - cont.first_slack_time) < 2e-3
    assert np.all(np.isfinite(res.xs_final)) and res.min_tension == 0.0


def _loop(controller: str | None):
    text = EXAMPLE.read_text() + (f"controller: {controller}\n" if controller else "")
    return checks.build_closed_loop(config.loads(text, "hummingbird-certified.yaml"))


def test_100hz_10ms_oscillates_or_diverges_while_the_continuous_loop_converges():
    """The linear stage fails this controller's attitude tier (tests/verify/test_gate_loopshape.py);
    the sampled simulator agrees: from a 0.01 rad attitude error the run does not decay."""
    x0 = np.zeros((1, 8))
    x0[0, P.PHI_Q] = 0.01
    cont = simulate_loop(_loop(None), x0, 2.0, 1e-3)
    assert cont.converged[0] and np.abs(cont.x[0, -20:, P.PHI_Q]).max() < 1e-3
    loop = _loop("{rate_hz: 100, delay_s: 0.010}")
    assert loop.timing == ControllerTiming(rate_hz=100.0, delay_s=0.01)
    res = simulate_loop(loop, x0, 2.0, 1e-3)
    x = res.x[0]
    if not res.diverged[0]:
        # oscillation with non-decaying amplitude: the last 0.2 s swing at least as much as the first
        assert np.abs(x[-20:, P.PHI_Q]).max() >= np.abs(x[:20, P.PHI_Q]).max()
    assert not res.converged[0]


def test_simulate_loop_takes_the_spec_timing():
    loop = _loop("{rate_hz: 250, delay_s: 0.004}")
    x0 = np.zeros((1, 8))
    x0[0, P.PHI_L] = 0.02
    a = simulate_loop(loop, x0, 0.3, 1e-3)
    b = simulate_batch(loop.vehicle, loop.gains, loop.reference, x0, 0.3, 1e-3, limits=loop.limits,
                       split=loop.split, timing=loop.timing)
    np.testing.assert_array_equal(a.x, b.x)
    c = simulate_loop(dataclasses.replace(loop, timing=None), x0, 0.3, 1e-3)
    assert np.abs(c.x_final - a.x_final).max() > 1e-6
    with pytest.raises(ConfigError, match="timing"):
        simulate_loop(loop, x0, 0.3, 1e-3, timing=None)


def test_1khz_zero_delay_simulation_agrees_with_the_continuous_loop():
    """Same verdict as the linear stage: at 1 kHz the runs converge like the continuous ones and
    the trajectories differ by a few percent of the initial error (the hold's T/2 of phase)."""
    x0 = np.zeros((2, 8))
    x0[0, P.PHI_Q], x0[1, P.XL] = 0.01, 0.001
    cont = simulate_loop(_loop(None), x0, 2.0, 1e-3)
    samp = simulate_loop(_loop("{rate_hz: 1000, delay_s: 0}"), x0, 2.0, 1e-3)
    np.testing.assert_array_equal(cont.converged, samp.converged)
    for i, j in ((0, P.PHI_Q), (1, P.XL)):
        dev = np.abs(cont.x[i, :, j] - samp.x[i, :, j]).max()
        assert dev < 0.05 * abs(x0[i, j]), (i, dev)
