"""Outward rounding of verify.interval: the relative widening of round_up/round_down encloses the exact
result of every rounded float operation (checked in exact rational arithmetic), also for
subnormals, zeros and infinities."""

from fractions import Fraction

import numpy as np

from slung_ctrl.verify import interval as iv


def _exact(op, a, b):
    fa, fb = Fraction(float(a)), Fraction(float(b))
    return {"+": fa + fb, "-": fa - fb, "*": fa * fb, "/": fa / fb}[op]


def test_up_down_enclose_exact_results(rng):
    scales = 10.0 ** rng.uniform(-310, 300, 4000)
    a = rng.standard_normal(4000) * scales
    b = rng.standard_normal(4000) * scales[::-1]
    for op, fn in (("+", np.add), ("-", np.subtract), ("*", np.multiply), ("/", np.divide)):
        with np.errstate(all="ignore"):
            x = fn(a, b)
        lo, hi = iv.round_down(x), iv.round_up(x)
        for k in range(len(x)):
            if not np.isfinite(x[k]):
                continue
            ex = _exact(op, a[k], b[k])
            assert Fraction(float(lo[k])) <= ex <= Fraction(float(hi[k])), (op, a[k], b[k])
    # every widening moves by at least one ulp, and infinities stay (no NaN)
    x = np.array([0.0, 5e-324, -5e-324, 1.0, -1.0, 1e308, np.inf, -np.inf])
    up, down = iv.round_up(x), iv.round_down(x)
    fin = np.isfinite(x)
    assert np.all(up[fin] >= np.nextafter(x[fin], np.inf)) and np.all(down[fin] <= np.nextafter(x[fin], -np.inf))
    assert np.array_equal(up[~fin], x[~fin]) and np.array_equal(down[~fin], x[~fin])
    # n ulps for transcendental results
    y = rng.uniform(-4, 4, 1000)
    z = y.copy()
    for _ in range(4):
        z = np.nextafter(z, np.inf)
    assert np.all(iv.round_up(y, 4) >= z)


def test_interval_product_encloses_all_sign_cases(rng):
    lo = rng.uniform(-2, 2, (500, 2))
    A = iv.Interval(lo.min(axis=1), lo.max(axis=1))
    lo = rng.uniform(-2, 2, (500, 2))
    B = iv.Interval(lo.min(axis=1), lo.max(axis=1))
    C = A * B
    t = rng.uniform(0, 1, (500, 50))
    s = rng.uniform(0, 1, (500, 50))
    prod = (A.lo[:, None] + t * (A.hi - A.lo)[:, None]) * (B.lo[:, None] + s * (B.hi - B.lo)[:, None])
    assert np.all(prod >= C.lo[:, None]) and np.all(prod <= C.hi[:, None])
    with np.errstate(invalid="ignore"):
        Z = iv.Interval(np.zeros(1), np.zeros(1)) * iv.Interval(np.array([1.0]), np.array([np.inf]))
    assert -1e-300 < Z.lo[0] <= 0.0 <= Z.hi[0] < 1e-300
