"""Disk margins and sensitivity peaks (verify.loopshape) against closed forms, sympy and python-control."""

import numpy as np
import pytest
import sympy as sp

from slung_ctrl import Gains, Vehicle
from slung_ctrl.verify.linear import tier_loops
from slung_ctrl.verify.loopshape import disk_margin, loop_shape, peak_gain

RTOL_CLOSED = 1e-9  # exact peak vs closed form
RTOL_CONTROL = 1e-9  # python-control on a grid that holds the exact worst frequency


def sympy_peak(expr_sq, x):
    """sup over x = w^2 >= 0 of a rational |.|^2 in x, by sympy's exact stationary points."""
    cands = [sp.Integer(0)] + [r for r in sp.solve(sp.diff(expr_sq, x), x) if r.is_real and r > 0]
    vals = [float(sp.sqrt(expr_sq.subs(x, c))) for c in cands]
    lim = sp.limit(expr_sq, x, sp.oo)
    vals.append(float(sp.sqrt(lim)))
    return max(vals)


@pytest.mark.parametrize("k,a", [(4.0, 1.0), (1.0, 3.0), (25.0, 2.0), (0.3, 0.2)])
def test_second_order_loop_matches_closed_forms(k, a):
    # L = k / (s (s + a)): T = k / (s^2 + a s + k) is the standard 2nd-order system, so
    # Mt = 1 / (2 zeta sqrt(1 - zeta^2)) for zeta < 1/sqrt(2), else 1 (at w = 0).
    num, den = [k], [1.0, a, 0.0]
    shape = loop_shape(num, den)
    zeta = a / (2.0 * np.sqrt(k))
    mt = 1.0 / (2 * zeta * np.sqrt(1 - zeta**2)) if zeta < 1 / np.sqrt(2) else 1.0
    assert shape.mt == pytest.approx(mt, rel=RTOL_CLOSED)
    # Ms and the balanced disk from sympy's exact stationary points of |S|^2 and |S - T|^2 / 4
    x = sp.symbols("x", nonnegative=True)
    K, A = sp.nsimplify(k), sp.nsimplify(a)
    den2 = (K - x) ** 2 + A**2 * x
    ms = sympy_peak(x * (x + A**2) / den2, x)
    half_st = sympy_peak(((x + K) ** 2 + A**2 * x) / (4 * den2), x)
    assert shape.ms == pytest.approx(ms, rel=RTOL_CLOSED)
    assert shape.disk.alpha == pytest.approx(1.0 / half_st, rel=RTOL_CLOSED)
    # the S-based disk (skew 1) has alpha = 1/Ms and phase margin 2 asin(1 / (2 Ms))
    dm1 = disk_margin(num, den, skew=1.0)
    assert dm1.alpha == pytest.approx(1.0 / ms, rel=RTOL_CLOSED)
    assert dm1.phase_deg == pytest.approx(np.degrees(2 * np.arcsin(0.5 / ms)), rel=RTOL_CLOSED)
    # a disk margin is never larger than the classical one: the disk's phase margin <= PM
    wc = np.sqrt((-a * a + np.sqrt(a**4 + 4 * k * k)) / 2)
    pm = np.degrees(np.arctan2(a, wc))
    assert shape.disk.phase_deg <= pm + 1e-9


def test_integrator_loop():
    # L = k/s: (S - T)/2 = (s - k) / (2 (s + k)) is all-pass of gain 1/2, so alpha = 2: the
    # gain may grow without bound or drop to 0, and the phase margin is 90 deg.
    dm = disk_margin([3.0], [1.0, 0.0])
    assert dm.alpha == pytest.approx(2.0, rel=RTOL_CLOSED)
    assert np.isinf(dm.gamma_max) and dm.gamma_min == pytest.approx(0.0, abs=1e-12)
    assert dm.phase_deg == pytest.approx(90.0)
    peak, w = peak_gain([1.0, 0.0], [1.0, 3.0])  # |S| of k/s rises to 1 at w -> inf
    assert peak == pytest.approx(1.0) and np.isinf(w)


@pytest.mark.parametrize("split", ["paper", "mass_weighted"])
def test_tier_disk_margins_equal_python_control(split):
    vehicle = Vehicle(quad_mass=0.5, load_mass=0.09, cable_length=1.0, quad_inertia=0.0023)
    gains = Gains(quad_attitude=(3600.0, 84.0), load_attitude=(4.0, 0.8), load_position=(0.02, 0.12))
    for name, loop in tier_loops(vehicle, gains, split=split, backend="numpy").items():
        ex = disk_margin(loop.L_num, loop.L_den)
        pc = disk_margin(loop.L_num, loop.L_den, backend="control")
        assert pc.alpha == pytest.approx(ex.alpha, rel=RTOL_CONTROL), name
        assert pc.gain_db == pytest.approx(ex.gain_db, rel=RTOL_CONTROL), name
        assert pc.phase_deg == pytest.approx(ex.phase_deg, rel=RTOL_CONTROL), name
        # on a plain grid python-control can only miss the peak: its alpha is never smaller
        import control as ct

        a_grid, _, _ = ct.disk_margins(ct.tf(loop.L_num, loop.L_den), np.logspace(-3, 5, 400))
        assert a_grid >= ex.alpha * (1 - 1e-12), name
