"""Sampled controller (ZOH + latency) in the linear analysis, against the exact discretisation."""

import control as ct
import numpy as np
import pytest

from slung_ctrl import Gains, Vehicle
from slung_ctrl.verify.linear import tier_loops
from slung_ctrl.verify.sampled import ControllerTiming, actuator, hold_and_delay, pade

VEHICLE = Vehicle(quad_mass=0.5, load_mass=0.09, cable_length=1.0, quad_inertia=0.0023)
GAINS = Gains(quad_attitude=(3600.0, 84.0), load_attitude=(4.0, 0.8), load_position=(0.02, 0.12))
RTOL_FAST_RATE = 0.02  # the bar: 1 kHz, no delay, agrees with continuous within 2 %
TOL_PM_PADE_DEG = 0.5  # order-4 Pade vs exact ZOH discretisation below crossover


def test_pade_is_all_pass_and_matches_the_delay_phase():
    theta = 0.004
    num, den = pade(theta, 4)
    w = np.linspace(1.0, 200.0, 50)  # w theta <= 0.8
    H = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    np.testing.assert_allclose(np.abs(H), 1.0, rtol=1e-12)
    np.testing.assert_allclose(np.angle(H), -w * theta, atol=1e-8)


def test_hold_matches_the_exact_zoh_response():
    T = 0.002
    num, den = hold_and_delay(T, 0.0, 4)
    w = np.linspace(1.0, 0.5 * np.pi / T, 40)  # up to half the Nyquist frequency
    exact = (1 - np.exp(-1j * w * T)) / (1j * w * T)
    H = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    np.testing.assert_allclose(H, exact, atol=1e-5)  # [4/4] Pade error ~ (w T)^9
    assert np.polyval(num, 0.0) / np.polyval(den, 0.0) == pytest.approx(1.0)  # unit DC gain


def exact_attitude_pm(rate_hz, delay_samples):
    """PM of the attitude loop sampled exactly: ZOH of 1/s^2 under sampled PD, plus z^-d."""
    T = 1.0 / rate_hz
    kp, kd = GAINS.quad_attitude
    L = ct.sample_system(ct.tf([kd, kp], [1.0, 0.0, 0.0]), T, method="zoh")
    L = L * ct.tf([1.0], [1.0] + [0.0] * delay_samples, T) if delay_samples else L
    cl_poles = ct.poles(ct.feedback(L, 1))
    if np.any(np.abs(cl_poles) >= 1.0):
        return -np.inf
    _, pm, _, _, _, _ = ct.stability_margins(L)
    return float(pm)


@pytest.mark.parametrize("rate_hz,delay_s", [(500.0, 0.002), (1000.0, 0.003), (250.0, 0.004)])
def test_attitude_pm_matches_the_exact_discretisation(rate_hz, delay_s):
    timing = ControllerTiming(rate_hz=rate_hz, delay_s=delay_s)
    loops = tier_loops(VEHICLE, GAINS, split="paper", backend="numpy", actuator=actuator(timing))
    exact = exact_attitude_pm(rate_hz, round(delay_s * rate_hz))
    assert loops["quad_attitude"].analysis.pm_deg == pytest.approx(exact, abs=TOL_PM_PADE_DEG)


@pytest.mark.parametrize("split", ["paper", "mass_weighted"])
def test_fast_sampling_agrees_with_continuous(split):
    # At 1 kHz the outer tiers agree within 2 %. The attitude tier loses what the hold costs,
    # w_c T/2 = 92.6 rad/s x 0.5 ms = 2.65 deg of 65.2 (4 %): that is physics, and the exact
    # ZOH discretisation gives the same 62.52 deg; its gain margin becomes finite (35 dB).
    T = 1e-3
    cont = tier_loops(VEHICLE, GAINS, split=split, backend="numpy")
    fast = tier_loops(VEHICLE, GAINS, split=split, backend="numpy",
                      actuator=actuator(ControllerTiming(rate_hz=1.0 / T)))
    for name in cont:
        a, b = cont[name].analysis, fast[name].analysis
        assert b.stable
        if name == "quad_attitude":
            assert a.pm_deg - b.pm_deg == pytest.approx(np.degrees(a.wgc * T / 2), abs=0.1)
            assert b.pm_deg == pytest.approx(exact_attitude_pm(1.0 / T, 0), abs=TOL_PM_PADE_DEG)
        else:
            assert b.pm_deg == pytest.approx(a.pm_deg, rel=RTOL_FAST_RATE), name
            assert b.bandwidth == pytest.approx(a.bandwidth, rel=RTOL_FAST_RATE), name
            if np.isfinite(a.gm_db):
                assert b.gm_db == pytest.approx(a.gm_db, rel=RTOL_FAST_RATE), name
            else:  # a hold makes every gain margin finite; this one stays far out of reach
                assert b.gm_db > 60.0, name
            assert b.delay_margin == pytest.approx(a.delay_margin, rel=RTOL_FAST_RATE), name


def test_slow_sampling_with_latency_breaks_the_attitude_tier():
    # 100 Hz with 10 ms: the hold and latency cost ~ w_c (T/2 + tau) = 92.6 x 0.015 rad = 80 deg
    # of the attitude loop's 65 deg phase margin. The exact discretisation agrees: unstable.
    loops = tier_loops(VEHICLE, GAINS, split="paper", backend="numpy",
                       actuator=actuator(ControllerTiming(rate_hz=100.0, delay_s=0.010)))
    a = loops["quad_attitude"].analysis
    assert (not a.stable) or a.pm_deg < 0.0
    assert exact_attitude_pm(100.0, 1) == -np.inf
