"""Compiled (numba) RK4 steps of the fused load-position kernel (internal, optional).

The physics is that of :class:`slung_ctrl.sim.kernel.FusedLoadPosition` (the cascade in
load-position mode, actuator limits optional, followed by the corrected taut dynamics), in
its operation order up to three rearrangements that shorten the dependency chain of an
evaluation (equal to rounding): e_L = atan2(A_0, A_1) + phi_L wrapped to [-pi, pi] (the
angle of A from the load direction, so the atan2 does not wait for sincos(phi_L)), v =
(v' - kdl phidot_L + cvd) - kpl e_L and phiddot_Q = (cM - kdQ phidot_Q) - kpQ e_Q (the terms
known early summed first). Evaluated per run with the state in locals (the Nystrom
arrangement of classical RK4, as in :mod:`slung_ctrl.sim.batch`); every step also evaluates
the first stage of the next one (accelerations, tension and saturation flags) at the new
state.

* :func:`_pass` / :func:`_pass_full` (shared stage constants, the hot path) advance the runs
  of a block, copied into block-local flat buffers, by one step, one vectorised pass per RK4
  stage; :func:`slung_ctrl.sim.kernel_span.span` runs them in the compiled time loop (with the
  statistics, divergence checks and records of the step starts), stopping every run at the
  first step start where some run's tension reaches 0 (the Python event path then takes over
  at exactly that step).
* :func:`step` / :func:`step_per_run` advance one step (per-run stage constants: a batched
  controller model or gains), :func:`accel_cols` evaluates the first stage of given runs.
* :func:`slack_step` is the classical RK4 step of slack runs (the event path's step).

Runs are independent, so ``prange`` over runs or blocks gives the same bits whatever the
thread count or block. No fastmath and no FMA contraction by the compiler: reassociation
would make a run's bits depend on whether it fell in a vectorised loop body or its remainder
(i.e. on the chunking), and the verify JSON has to be byte-identical across thread and worker
counts. Fused multiply-adds are written out (:func:`fma`, llvm.fma: the same single rounding
in the vector body and the scalar remainder) where the CPU has them.

Scalar libm (sin, cos, atan2, asin: ~130 ns per stage together) would bound this kernel at
numpy's speed, and libm calls stop LLVM from vectorising the loop over runs. So sin/cos,
atan2 and asin are written out here in branch-free IEEE arithmetic (Cephes' minimax
polynomials and rational functions, Cody-Waite reduction by pi/2): they are within a few ulp
of libm (``tests/sim/test_kernel_numba.py`` checks 1e-15 absolute) and are inlined, branch-free,
into the pass over the runs, which LLVM vectorises (AVX2: 4 runs at a time). The reduction
is exact for |angle| < 8e8 rad (the rate bound of the divergence check keeps angles far below
that). Most evaluations have small arguments (|phi| <= SMALL_ANGLE, A_1 > 0 and |A_0| <=
ATAN_SMALL A_1, i.e. the commanded load angle within atan(ATAN_SMALL) = 33 deg, |v| <=
ASIN_SMALL): each stage pass first evaluates those branches only
(no reduction, quadrant, octant or sqrt: about 30% less work), which give the full functions'
values bit for bit where they apply, and recomputes the other runs with the full functions;
a block where many runs fall outside takes the fused full pass (:func:`_pass_full`) a while.
The two kernels agree to rounding; ``tests/sim/test_kernel_numba.py`` holds their final
states equal to 1e-9 over 10 s. Speed: analysis/bench/bench_kernel.py (and the README).

Only imported when numba is installed (``simulate_batch(kernel=...)`` chooses); ``cache=True`` keeps the
compiled code on disk next to this file (``__pycache__``), so only the first call after an
install compiles.
"""

from __future__ import annotations

import math
import os

# numba's OpenMP threads spin between parallel regions by default (GNU OpenMP's active wait):
# with other processes on the cores an idle thread then burns a core and a region waits for a
# descheduled thread (2 threads measured 1.6x slower than 1, at twice the CPU); passive waits
# sleep (2 threads 1.36x faster than 1 at a load average of 6.5 on 2 cores, the same CPU).
# Must be set before the OpenMP runtime starts (numba's first parallel call); a user's value wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402
from numba import njit, prange  # noqa: E402

from ..control.cascade import F_FLOOR

__all__ = ["P_ROWS", "pack_params", "step", "step_per_run", "accel_cols", "slack_step", "sincos", "atan2",
           "asin"]

#: Rows of the per-run parameter table (``pack_params``).
P_ROWS = ("kp", "kd", "kpl", "kdl", "kpq", "kdq", "inv_mql", "mql", "neg_mql_m", "neg_g", "jc", "jp", "j_ratio",
          "fmax", "mmax")
_NP = len(P_ROWS)


def pack_params(fused, n: int) -> np.ndarray:
    """(15, n) table of the per-run constants of a :class:`FusedLoadPosition` ``fused``.

    Parameters
    ----------
    fused : FusedLoadPosition
        The numpy kernel whose per-run constants are packed.
    n : int
        Number of runs.

    Returns
    -------
    (15, n) array
        One row per name of ``P_ROWS``.
    """
    P = np.empty((_NP, n))
    for r, name in enumerate(P_ROWS):
        if name == "j_ratio":
            v = 1.0 if fused.j_ratio is None else fused.j_ratio
        else:
            v = getattr(fused, name)
        P[r] = np.broadcast_to(np.asarray(v, dtype=float), (n,))
    return P


_NB = dict(cache=True, error_model="numpy", nogil=True)   # nogil: a second Python thread runs beside it
# LLVM does not inline across numba's functions here, and a call left in a loop body stops
# the vectoriser: the math helpers and _accel are inlined in numba's IR (inline="always").
_INL = dict(cache=True, error_model="numpy", inline="always")
_BIG = dict(cache=True, error_model="numpy")
#: Runs per parallel work item of :func:`step`.
BLOCK = 256
#: Steps a block takes with the full functions only after a step where more than a quarter
#: of its runs were outside the small-argument ranges (then the fast pass is tried again).
_FULL_STEPS = 16

# Cody-Waite pi/2 in three parts (Cephes DP1..DP3 doubled: q * PIO2_1 is exact for q < 2^29).
_PIO2_1, _PIO2_2, _PIO2_3 = 1.5707962512969970703125, 7.5497894158615963533e-08, 5.3903028581581190529e-15
_TWO_OVER_PI = 0.63661977236758134308
# Cephes sin.c / cos.c minimax coefficients on |z| <= pi/4
_S5, _S4, _S3 = 1.58962301576546568060e-10, -2.50507477628578072866e-8, 2.75573136213857245213e-6
_S2, _S1, _S0 = -1.98412698295895385996e-4, 8.33333333332211858878e-3, -1.66666666666666307295e-1
_C5, _C4, _C3 = -1.13585365213876817300e-11, 2.08757008419747316778e-9, -2.75573141792967388112e-7
_C2, _C1, _C0 = 2.48015872888517045348e-5, -1.38888888888730564116e-3, 4.16666666666665929218e-2
# Cephes atan.c rational approximation on |x| <= 0.66
_P0, _P1, _P2 = -8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1
_P3, _P4 = -1.228866684490136173410e2, -6.485021904942025371773e1
_Q0, _Q1, _Q2 = 2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2
_Q3, _Q4 = 4.853903996359136964868e2, 1.945506571482613964425e2
# Cephes asin.c: P/Q on |x| <= 0.625, R/S (here T) on 1 - |x|
_A0, _A1, _A2 = 4.253011369004428248960e-3, -6.019598008014123785661e-1, 5.444622390564711410273e0
_A3, _A4, _A5 = -1.626247967210700244449e1, 1.956261983317594739197e1, -8.198089802484824371615e0
_B0, _B1, _B2 = -1.474091372988853791896e1, 7.049610280856842141659e1, -1.471791292232726029859e2
_B3, _B4 = 1.395105614657485689735e2, -4.918853881490881290097e1
_R0, _R1, _R2 = 2.967721961301243206100e-3, -5.634242780008963776856e-1, 6.968710824104713396794e0
_R3, _R4 = -2.556901049652824852289e1, 2.853665548261061424989e1
_T0, _T1, _T2 = -2.194779531642920639778e1, 1.470656354026814941758e2, -3.838770957603691357202e2
_T3 = 3.424398657913078477438e2
_MOREBITS = 6.123233995736765886130e-17    # pi/2 - fl(pi/2)
_PIO4 = 7.85398163397448309616e-1
_PIO2 = 1.57079632679489661923
_PI = 3.14159265358979323846
_TWO_PI = 6.28318530717958647692


def _host_has_fma() -> bool:
    """Whether the CPU numba compiles for has fused multiply-add (x86 FMA3, or AArch64/POWER)."""
    try:
        import llvmlite.binding as ll
        feats = ll.get_host_cpu_features()
    except (ImportError, AttributeError, RuntimeError, OSError):   # no feature list: the portable path
        return False
    return bool(feats.get("fma", False) or feats.get("neon", False) or feats.get("vsx", False))


#: Whether :func:`fma` is the hardware fused multiply-add (else a * b + c, two roundings).
HAS_FMA = _host_has_fma()

if HAS_FMA:
    from llvmlite import ir as _ir
    from numba.core import cgutils as _cgutils, types as _types
    from numba.core.extending import intrinsic as _intrinsic

    @_intrinsic
    def _fma_intr(typingctx, a, b, c):
        sig = _types.float64(_types.float64, _types.float64, _types.float64)

        def codegen(context, builder, signature, args):
            d = _ir.DoubleType()
            fn = _cgutils.get_or_insert_function(builder.module, _ir.FunctionType(d, [d, d, d]), "llvm.fma.f64")
            return builder.call(fn, args)
        return sig, codegen

    @njit(**_INL)
    def fma(a, b, c):
        """a * b + c with one rounding (llvm.fma: one vfmadd instruction, vectorised)."""
        return _fma_intr(float(a), float(b), float(c))
else:
    @njit(**_INL)
    def fma(a, b, c):
        """a * b + c (no fused multiply-add on this CPU: two roundings)."""
        return a * b + c


@njit(**_INL)
def _sc_poly(z):
    """(sin z, cos z) on |z| <= pi/4 (Cephes' minimax polynomials).

    The polynomials, here and in :func:`_atan_poly` and :func:`_asin_small`, are evaluated
    by Estrin's scheme (pairs, then powers z^2, z^4), not Horner's: a shorter dependency
    chain (3 instead of 5 dependent fused multiply-adds for degree 5) at one more
    multiplication; the terms do not cancel on these ranges, the values stay within the
    1e-15 of libm that the tests hold.
    """
    zz = z * z
    z2 = zz * zz
    z4 = z2 * z2
    ps = fma(z4, fma(_S5, zz, _S4), fma(z2, fma(_S3, zz, _S2), fma(_S1, zz, _S0)))
    pc = fma(z4, fma(_C5, zz, _C4), fma(z2, fma(_C3, zz, _C2), fma(_C1, zz, _C0)))
    return fma(z * zz, ps, z), fma(z2, pc, fma(-0.5, zz, 1.0))


@njit(**_INL)
def sincos(x):
    """(sin x, cos x), within a few ulp of libm for |x| < 8e8 (NaN in, NaN out).

    The quadrant is a float (np.floor: vroundpd); math.floor's int64 would be converted lane
    by lane (no packed double -> int64 conversion in AVX2). For |x| <= SMALL_ANGLE the
    quadrant is 0 and the reduction exact (z = x): the value is ``_sc_poly(x)``, bit for bit.
    """
    q = np.floor(fma(x, _TWO_OVER_PI, 0.5))
    z = fma(q, -_PIO2_3, fma(q, -_PIO2_2, fma(q, -_PIO2_1, x)))
    s, c = _sc_poly(z)
    m = fma(np.floor(q * 0.25), -4.0, q)      # quadrant 0..3
    odd = (m == 1.0) | (m == 3.0)
    sn = c if odd else s
    cs = s if odd else c
    sn = -sn if m >= 2.0 else sn
    cs = -cs if (m == 1.0) | (m == 2.0) else cs
    return sn, cs


#: |x| up to which sincos(x) is _sc_poly(x) (quadrant 0: x 2/pi + 1/2 < 1 with margin).
SMALL_ANGLE = 0.78
#: atan2(y, x) with x > 0 and |y| <= ATAN_SMALL x is _atan_poly(|y| / x) with the sign of y.
ATAN_SMALL = 0.66
#: asin(v) with |v| <= ASIN_SMALL is the first rational function of asin, no sqrt.
ASIN_SMALL = 0.625


@njit(**_INL)
def _atan_poly(xr):
    """atan xr for |xr| <= 0.66 (Cephes atan.c's rational function)."""
    z = xr * xr
    z2 = z * z
    p = fma(z2, fma(z2, _P0, fma(_P1, z, _P2)), fma(_P3, z, _P4))
    qq = fma(z2 * z2, z + _Q0, fma(z2, fma(_Q1, z, _Q2), fma(_Q3, z, _Q4)))
    return fma(xr * z, p / qq, xr)


@njit(**_INL)
def atan2(y, x):
    """atan2(y, x) within ~1 ulp of libm (NaN in, NaN out; atan2(0, 0) = 0).

    The ratio r = min/max of |x|, |y| is reduced by (r - 1) / (r + 1) above ATAN_SMALL, formed
    as (num - den) / (num + den) (one division instead of two).
    """
    ax, ay = abs(x), abs(y)
    swap = ay > ax
    num = ax if swap else ay
    den = ay if swap else ax
    den = den if den != 0.0 else 1.0
    big = num > ATAN_SMALL * den
    r = _atan_poly((num - den if big else num) / (num + den if big else den))
    r = (_PIO4 + (r + 0.5 * _MOREBITS)) if big else r
    r = (_PIO2 - r + _MOREBITS) if swap else r
    r = (_PI - r + 2.0 * _MOREBITS) if x < 0.0 else r
    return -r if y < 0.0 else r


@njit(**_INL)
def _asin_small(a):
    """asin a for 0 <= a <= ASIN_SMALL: a + a u P(u) / Q(u), u = a^2 (Cephes asin.c)."""
    u = a * a
    u2 = u * u
    u4 = u2 * u2
    n = fma(u4, fma(_A0, u, _A1), fma(u2, fma(_A2, u, _A3), fma(_A4, u, _A5)))
    d = fma(u4, u + _B0, fma(u2, fma(_B1, u, _B2), fma(_B3, u, _B4)))
    return fma(a * u, n / d, a)


@njit(**_INL)
def asin(v):
    """asin v for |v| <= 1 (Cephes asin.c: rational on |v| <= 0.625, else via sqrt(2 (1 - |v|))).

    Branch-free: both branches are evaluated and one is selected, the small one by
    ``_asin_small`` itself (its bits for |v| <= ASIN_SMALL).
    """
    a = abs(v)
    big = a > ASIN_SMALL
    u = 1.0 - a
    n = fma(fma(fma(fma(_R0, u, _R1), u, _R2), u, _R3), u, _R4)
    d = fma(fma(fma(u + _T0, u, _T1), u, _T2), u, _T3)
    p = u * n / d
    s = math.sqrt(u + u)
    zb = ((_PIO4 - s) - fma(s, p, -_MOREBITS)) + _PIO4
    z = zb if big else _asin_small(a)
    return -z if v < 0.0 else z


@njit(**_INL)
def _accel(i, q0, q1, q2, q3, v0, v1, v2, v3, cS0, cS1, cA0, cA1, cv, cvd, cM, P, lim):
    """Accelerations, tp, sat_v, sat_f of run i (the operations of FusedLoadPosition.accel)."""
    return _accel_p(q0, q1, q2, q3, v0, v1, v2, v3, cS0, cS1, cA0, cA1, cv, cvd, cM,
                    (P[0, i], P[1, i], P[2, i], P[3, i], P[4, i], P[5, i], P[6, i], P[7, i], P[8, i], P[9, i],
                     P[10, i], P[11, i], P[12, i], P[13, i], P[14, i]), lim)


@njit(**_INL)
def _accel_p(q0, q1, q2, q3, v0, v1, v2, v3, cS0, cS1, cA0, cA1, cv, cvd, cM, prm, lim):
    """:func:`_accel` with the run's parameters (a tuple in the order of P_ROWS) as values."""
    a0, a1, a2, a3, tp, sv, sf, _ = _accel_g(q0, q1, q2, q3, v0, v1, v2, v3, cS0, cS1, cA0, cA1, cv, cvd, cM,
                                             prm, lim, False)
    return a0, a1, a2, a3, tp, sv, sf


@njit(**_NB)
def _accel_call(q0, q1, q2, q3, v0, v1, v2, v3, cS0, cS1, cA0, cA1, cv, cvd, cM, prm, lim):
    """:func:`_accel_p` as a called (not inlined) function: the scalar fix-ups of
    :func:`_stage` and :func:`_pass` (inlining the full functions at every fix-up site
    multiplies numba's compile time)."""
    return _accel_p(q0, q1, q2, q3, v0, v1, v2, v3, cS0, cS1, cA0, cA1, cv, cvd, cM, prm, lim)


@njit(**_INL)
def _accel_g(q0, q1, q2, q3, v0, v1, v2, v3, cS0, cS1, cA0, cA1, cv, cvd, cM, prm, lim, fast):
    """:func:`_accel_p`, and ok. With ``fast`` (a constant: compiled away) the functions take
    their small-argument branches only (no range reduction, quadrants, octants or sqrt):
    where ok (every argument in its small range) the values are those of the full functions
    bit for bit, elsewhere they are wrong and the caller recomputes the run with fast=False.
    (:func:`_acc1` then :func:`_acc2`: the stage passes run them in two loops.)
    """
    a0, a1, a2, tpm, vv, d32, pre, satf, ok = _acc1(q0, q1, q2, q3, v0, v1, v2, v3, cS0, cS1, cA0, cA1, cv, cvd,
                                                   cM, prm, lim, fast)
    aq, satv, satf2, ok2 = _acc2(vv, d32, pre, prm, lim, fast)
    return a0, a1, a2, aq, tpm, satv, satf | satf2, ok & ok2


@njit(**_INL)
def _acc1(q0, q1, q2, q3, v0, v1, v2, v3, cS0, cS1, cA0, cA1, cv, cvd, cM, prm, lim, fast):
    """The first part of :func:`_accel_g`: a0, a1, a2, tp, the asin argument vv, q3 - q2,
    cM - kdq v3, the thrust's saturation and ok (so far)."""
    kp, kd, kpl, kdl, kpq, kdq, inv_mql, mql, neg_mql_m, neg_g, jc, jp, jr, fmax, mmax = prm
    if fast:
        sL, cL = _sc_poly(q2)
        sQ, cQ = _sc_poly(q3)
    else:
        sL, cL = sincos(q2)
        sQ, cQ = sincos(q3)
    S0 = cS0 - fma(q0, kp, v0 * kd)
    S1 = cS1 - fma(q1, kp, v1 * kd)
    A0 = S0 + cA0
    A1 = S1 + cA1
    F = fma(S1, cQ, -(S0 * sQ))
    satf = False
    if lim:
        satf = (F < 0.0) | (F > fmax)
        F = 0.0 if F < 0.0 else F                # NaN passes, as np.clip
        F = fmax if F > fmax else F
    # e_L = atan2(ey, ex) with (ex, ey) the vector (A1, A0) rotated by phi_L, i.e.
    # atan2(A0, A1) + phi_L wrapped to [-pi, pi]: the atan2 does not wait for sincos(phi_L)
    if fast:
        ay = abs(A0)
        ok = (abs(q2) <= SMALL_ANGLE) & (abs(q3) <= SMALL_ANGLE) & (A1 > 0.0) & (ay <= ATAN_SMALL * A1)
        r = _atan_poly(ay / A1)
        el = (-r if A0 < 0.0 else r) + q2        # |el| < pi: no wrap
    else:
        ok = True
        el = atan2(A0, A1) + q2
        el = el - _TWO_PI if el > _PI else el
        el = el + _TWO_PI if el < -_PI else el
    Ff = F_FLOOR if F < F_FLOOR else F
    vv = fma(el, -kpl, fma(v2, -kdl, cv / Ff) + cvd)
    sd = fma(sQ, cL, -(cQ * sL))
    cd = fma(cQ, cL, sQ * sL)
    Fm = F * inv_mql
    a2 = Fm * sd
    TP = fma(Fm, cd, v2 * v2)
    ap = TP * neg_mql_m
    return ap * sL, neg_g - ap * cL, a2, TP * mql, vv, q3 - q2, cM - v3 * kdq, satf, ok


@njit(**_INL)
def _acc2(vv, d32, pre, prm, lim, fast):
    """The second part of :func:`_accel_g`: a3, the asin saturation, the moment's, ok."""
    kp, kd, kpl, kdl, kpq, kdq, inv_mql, mql, neg_mql_m, neg_g, jc, jp, jr, fmax, mmax = prm
    vc = -1.0 if vv < -1.0 else vv
    vc = 1.0 if vc > 1.0 else vc
    satv = vv != vc                              # NaN counts as saturated, as np.not_equal
    if fast:
        avc = abs(vc)
        ok = avc <= ASIN_SMALL
        z = _asin_small(avc)
        eq = d32 - (-z if vc < 0.0 else z)
    else:
        ok = True
        eq = d32 - asin(vc)
    aq = fma(eq, -kpq, pre)
    satf = False
    if lim:
        M = aq * jc
        satf = abs(M) > mmax
        M = -mmax if M < -mmax else M
        M = mmax if M > mmax else M
        aq = M / jp
    else:
        aq = aq * jr
    return aq, satv, satf, ok


@njit(**_BIG)
def _block(lo, hi, W, Wn, K2, K3, K4, P, h, lim, m0, m1, m2, m3, m4, m5, m6, e0, e1, e2, e3, e4, e5, e6):
    """RK4 step of runs [lo, hi) with the mid (m*) and end (e*) stage constants.

    W, Wn are (15, n): rows 0-7 the state, 8-11 the first-stage accelerations a1, 12 tp, 13
    and 14 sat_v and sat_f as 0.0 / 1.0; K2, K3, K4 (4, n) hold a2, a3, a4. One pass over the
    runs per stage, each with one output array (few run-time alias checks, no calls left in
    the body) and unsigned indices (numba's wraparound of negative indices would make the
    addresses non-affine): loops LLVM's loop vectoriser takes (AVX2: 4 runs at a time).
    """
    hh = 0.5 * h
    h4 = 0.25 * h * h
    h2 = 0.5 * h * h
    h6 = h * h / 6.0
    hs = h / 6.0
    for k in range(hi - lo):                     # a2 at (Q + h/2 V, V + h/2 a1)
        i = np.uint64(lo + k)                   # unsigned (see the docstring)
        a0, a1, a2, a3, _, _, _ = _accel(
            i, W[4, i] * hh + W[0, i], W[5, i] * hh + W[1, i], W[6, i] * hh + W[2, i], W[7, i] * hh + W[3, i],
            W[8, i] * hh + W[4, i], W[9, i] * hh + W[5, i], W[10, i] * hh + W[6, i], W[11, i] * hh + W[7, i],
            m0, m1, m2, m3, m4, m5, m6, P, lim)
        K2[0, i], K2[1, i], K2[2, i], K2[3, i] = a0, a1, a2, a3
    for k in range(hi - lo):                     # a3 at (Q + h/2 V + h^2/4 a1, V + h/2 a2)
        i = np.uint64(lo + k)                   # unsigned (see the docstring)
        a0, a1, a2, a3, _, _, _ = _accel(
            i, (W[4, i] * hh + W[0, i]) + W[8, i] * h4, (W[5, i] * hh + W[1, i]) + W[9, i] * h4,
            (W[6, i] * hh + W[2, i]) + W[10, i] * h4, (W[7, i] * hh + W[3, i]) + W[11, i] * h4,
            K2[0, i] * hh + W[4, i], K2[1, i] * hh + W[5, i], K2[2, i] * hh + W[6, i], K2[3, i] * hh + W[7, i],
            m0, m1, m2, m3, m4, m5, m6, P, lim)
        K3[0, i], K3[1, i], K3[2, i], K3[3, i] = a0, a1, a2, a3
    for k in range(hi - lo):                     # a4 at (Q + h V + h^2/2 a2, V + h a3)
        i = np.uint64(lo + k)                   # unsigned (see the docstring)
        a0, a1, a2, a3, _, _, _ = _accel(
            i, K2[0, i] * h2 + (W[4, i] * h + W[0, i]), K2[1, i] * h2 + (W[5, i] * h + W[1, i]),
            K2[2, i] * h2 + (W[6, i] * h + W[2, i]), K2[3, i] * h2 + (W[7, i] * h + W[3, i]),
            K3[0, i] * h + W[4, i], K3[1, i] * h + W[5, i], K3[2, i] * h + W[6, i], K3[3, i] * h + W[7, i],
            e0, e1, e2, e3, e4, e5, e6, P, lim)
        K4[0, i], K4[1, i], K4[2, i], K4[3, i] = a0, a1, a2, a3
    for k in range(hi - lo):                     # the update, then a1 of the next step
        i = np.uint64(lo + k)                   # unsigned (see the docstring)
        t0 = W[8, i] + K2[0, i] + K3[0, i]
        t1 = W[9, i] + K2[1, i] + K3[1, i]
        t2 = W[10, i] + K2[2, i] + K3[2, i]
        t3 = W[11, i] + K2[3, i] + K3[3, i]
        q0 = t0 * h6 + (W[4, i] * h + W[0, i])
        q1 = t1 * h6 + (W[5, i] * h + W[1, i])
        q2 = t2 * h6 + (W[6, i] * h + W[2, i])
        q3 = t3 * h6 + (W[7, i] * h + W[3, i])
        v0 = ((K2[0, i] + K3[0, i]) + t0 + K4[0, i]) * hs + W[4, i]
        v1 = ((K2[1, i] + K3[1, i]) + t1 + K4[1, i]) * hs + W[5, i]
        v2 = ((K2[2, i] + K3[2, i]) + t2 + K4[2, i]) * hs + W[6, i]
        v3 = ((K2[3, i] + K3[3, i]) + t3 + K4[3, i]) * hs + W[7, i]
        a0, a1, a2, a3, t, sv, sf = _accel(i, q0, q1, q2, q3, v0, v1, v2, v3, e0, e1, e2, e3, e4, e5, e6, P, lim)
        Wn[0, i], Wn[1, i], Wn[2, i], Wn[3, i] = q0, q1, q2, q3
        Wn[4, i], Wn[5, i], Wn[6, i], Wn[7, i] = v0, v1, v2, v3
        Wn[8, i], Wn[9, i], Wn[10, i], Wn[11, i] = a0, a1, a2, a3
        Wn[12, i] = t
        Wn[13, i] = 1.0 if sv else 0.0
        Wn[14, i] = 1.0 if sf else 0.0


@njit(parallel=True, **_NB)
def step(W, Wn, K, C, jm, je, P, h, lim):
    """One RK4 step of every run: W (15, n) -> Wn (15, n) (layout in :func:`_block`); K is a
    (3, 4, n) scratch array.

    C is the (stages, 7, 1) table of stage constants [cS0, cS1, cA0, cA1, cv, cvd, cM] shared
    by the runs, jm and je the mid and end stage rows. (Per-run constants: :func:`step_per_run`.)
    """
    n = W.shape[1]
    nblk = (n + BLOCK - 1) // BLOCK
    m0, m1, m2, m3, m4, m5, m6 = C[jm, 0, 0], C[jm, 1, 0], C[jm, 2, 0], C[jm, 3, 0], C[jm, 4, 0], C[jm, 5, 0], \
        C[jm, 6, 0]
    e0, e1, e2, e3, e4, e5, e6 = C[je, 0, 0], C[je, 1, 0], C[je, 2, 0], C[je, 3, 0], C[je, 4, 0], C[je, 5, 0], \
        C[je, 6, 0]
    K2, K3, K4 = K[0], K[1], K[2]
    for b in prange(nblk):
        _block(b * BLOCK, min(n, (b + 1) * BLOCK), W, Wn, K2, K3, K4, P, h, lim,
               m0, m1, m2, m3, m4, m5, m6, e0, e1, e2, e3, e4, e5, e6)


@njit(**_NB)
def step_per_run(W, Wn, K, C, jm, je, P, h, lim):
    """:func:`step` with per-run stage constants C (stages, 7, n) (serial, scalar)."""
    n = W.shape[1]
    K2, K3, K4 = K[0], K[1], K[2]
    for i in range(n):
        _block(i, i + 1, W, Wn, K2, K3, K4, P, h, lim,
               C[jm, 0, i], C[jm, 1, i], C[jm, 2, i], C[jm, 3, i], C[jm, 4, i], C[jm, 5, i], C[jm, 6, i],
               C[je, 0, i], C[je, 1, i], C[je, 2, i], C[je, 3, i], C[je, 4, i], C[je, 5, i], C[je, 6, i])


@njit(**_NB)
def accel_cols(W, C, j, P, lim, cols):
    """First stage at the state W[0:8] into W[8:15] (layout in :func:`_rk4`), runs ``cols`` only."""
    per_run = C.shape[2] > 1
    for k in range(cols.size):
        i = np.int64(cols[k])
        ci = i if per_run else np.int64(0)
        a0, a1, a2, a3, t, sv, sf = _accel(i, W[0, i], W[1, i], W[2, i], W[3, i], W[4, i], W[5, i], W[6, i],
                                           W[7, i], C[j, 0, ci], C[j, 1, ci], C[j, 2, ci], C[j, 3, ci], C[j, 4, ci],
                                           C[j, 5, ci], C[j, 6, ci], P, lim)
        W[8, i], W[9, i], W[10, i], W[11, i] = a0, a1, a2, a3
        W[12, i] = t
        W[13, i] = 1.0 if sv else 0.0
        W[14, i] = 1.0 if sf else 0.0




@njit(**_INL)
def _prm(PL, k):
    """The parameters of run k of a block-local table PL (P_ROWS order)."""
    B = BLOCK
    return (PL[k], PL[B + k], PL[2 * B + k], PL[3 * B + k], PL[4 * B + k], PL[5 * B + k], PL[6 * B + k],
            PL[7 * B + k], PL[8 * B + k], PL[9 * B + k], PL[10 * B + k], PL[11 * B + k], PL[12 * B + k],
            PL[13 * B + k], PL[14 * B + k])


@njit(**_INL)
def _failed(OK, m, IDX):
    """The runs k < m whose small-argument pass failed (OK[k] == 0.0) into IDX[:n], in order; n."""
    n = 0
    for k in range(m):
        if OK[k] == 0.0:
            IDX[n] = k
            n += 1
    return n


@njit(**_INL)
def _stage_in(j, L, K, k, h):
    """The state (q, v) at which stage j (2, 3, 4) of run k is evaluated (Nystrom RK4: a2 at
    (Q + h/2 V, V + h/2 a1), a3 at (Q + h/2 V + h^2/4 a1, V + h/2 a2), a4 at
    (Q + h V + h^2/2 a2, V + h a3)); a1 in L rows 8-11, a2 and a3 in K rows 0-3 and 4-7."""
    B = BLOCK
    hh = 0.5 * h
    if j == 2:
        return (L[4 * B + k] * hh + L[k], L[5 * B + k] * hh + L[B + k], L[6 * B + k] * hh + L[2 * B + k],
                L[7 * B + k] * hh + L[3 * B + k], L[8 * B + k] * hh + L[4 * B + k],
                L[9 * B + k] * hh + L[5 * B + k], L[10 * B + k] * hh + L[6 * B + k],
                L[11 * B + k] * hh + L[7 * B + k])
    if j == 3:
        h4 = 0.25 * h * h
        return ((L[4 * B + k] * hh + L[k]) + L[8 * B + k] * h4, (L[5 * B + k] * hh + L[B + k]) + L[9 * B + k] * h4,
                (L[6 * B + k] * hh + L[2 * B + k]) + L[10 * B + k] * h4,
                (L[7 * B + k] * hh + L[3 * B + k]) + L[11 * B + k] * h4,
                K[k] * hh + L[4 * B + k], K[B + k] * hh + L[5 * B + k], K[2 * B + k] * hh + L[6 * B + k],
                K[3 * B + k] * hh + L[7 * B + k])
    h2 = 0.5 * h * h
    return (K[k] * h2 + (L[4 * B + k] * h + L[k]), K[B + k] * h2 + (L[5 * B + k] * h + L[B + k]),
            K[2 * B + k] * h2 + (L[6 * B + k] * h + L[2 * B + k]),
            K[3 * B + k] * h2 + (L[7 * B + k] * h + L[3 * B + k]),
            K[4 * B + k] * h + L[4 * B + k], K[5 * B + k] * h + L[5 * B + k], K[6 * B + k] * h + L[6 * B + k],
            K[7 * B + k] * h + L[7 * B + k])


@njit(**_INL)
def _stage(j, m, L, K, PL, OK, IDX, h, lim, c0, c1, c2, c3, c4, c5, c6):
    """Stage j (2, 3, 4) of the m runs of a block into K rows 4 (j - 2) .. 4 (j - 2) + 3.

    Two vectorised passes with the small-argument functions (``_acc1``, then ``_acc2``: the
    operations of ``_accel_g(fast=True)``), then the runs where they do not apply again with
    the full ones (scalar, over those runs only), so
    every run gets the full functions' bits. True when they were more than a quarter of the
    block.
    """
    B = BLOCK
    o = 4 * (j - 2) * B
    for k in range(m):                           # part 1 (a0, a1, a2; vv, q3 - q2, pre into K rows 12-14)
        x0, x1, x2, x3, y0, y1, y2, y3 = _stage_in(j, L, K, k, h)
        a0, a1, a2, _, vv, d32, pre, _, ok = _acc1(x0, x1, x2, x3, y0, y1, y2, y3, c0, c1, c2, c3, c4, c5, c6,
                                                   _prm(PL, k), lim, True)
        K[o + k], K[o + B + k], K[o + 2 * B + k] = a0, a1, a2
        K[12 * B + k], K[13 * B + k], K[14 * B + k] = vv, d32, pre
        OK[k] = 1.0 if ok else 0.0
    nbad = 0
    for k in range(m):                           # part 2 (a3)
        aq, _, _, ok = _acc2(K[12 * B + k], K[13 * B + k], K[14 * B + k], _prm(PL, k), lim, True)
        K[o + 3 * B + k] = aq
        ok = ok & (OK[k] != 0.0)
        OK[k] = 1.0 if ok else 0.0
        nbad += np.int64(0 if ok else 1)
    if nbad == 0:
        return False
    n = _failed(OK, m, IDX)
    for i in range(n):
        k = IDX[i]
        x0, x1, x2, x3, y0, y1, y2, y3 = _stage_in(j, L, K, k, h)
        a0, a1, a2, a3, _, _, _ = _accel_call(x0, x1, x2, x3, y0, y1, y2, y3, c0, c1, c2, c3, c4, c5, c6,
                                              _prm(PL, k), lim)
        K[o + k], K[o + B + k], K[o + 2 * B + k], K[o + 3 * B + k] = a0, a1, a2, a3
    return 4 * nbad > m


@njit(**_INL)
def _put_first(Ln, k, a0, a1, a2, a3, tp, sv, sf):
    B = BLOCK
    Ln[8 * B + k], Ln[9 * B + k], Ln[10 * B + k], Ln[11 * B + k] = a0, a1, a2, a3
    Ln[12 * B + k] = tp
    Ln[13 * B + k] = 1.0 if sv else 0.0
    Ln[14 * B + k] = 1.0 if sf else 0.0


@njit(**_BIG)
def _pass(m, L, Ln, PL, K, OK, IDX, h, lim, m0, m1, m2, m3, m4, m5, m6, e0, e1, e2, e3, e4, e5, e6):
    """One RK4 step of the m <= BLOCK runs of a block: L -> Ln (the operations of
    :func:`_block`, so the same bits): the three stages (:func:`_stage`), then the update and
    the first stage at the new state.

    L, Ln and PL are block-local flat arrays, row r of run k at r * BLOCK + k (the layout of
    :func:`_block` rows, and P_ROWS for PL): with a compile-time row stride LLVM sees each
    array as one contiguous group, needs few run-time alias checks and vectorises the loops
    (with the rows of (15, n) arrays, whose stride is a run-time value, it gives up). K
    (15 BLOCK: rows 0-11 a2, a3, a4, rows 12-14 the values :func:`_acc1` hands to :func:`_acc2`),
    OK (BLOCK, 1.0 / 0.0: float, not bool, so that the vectorised passes read and write it
    in ymm lanes instead of byte by byte) and IDX (BLOCK, int) are scratch. Two passes per stage (:func:`_acc1`,
    then :func:`_acc2`): a loop body with one long dependency chain in it (sincos, atan, the
    divisions, asin) is latency-bound, the out-of-order window (~224 instructions on Zen 2,
    about one iteration) overlapping little of the next run's; shorter chains in shorter
    bodies overlap (two passes: 1.12-1.16x over one, measured with the four evaluations of a
    step in four passes, which in turn beat one pass with the whole step in it).

    Each evaluation first takes the small-argument functions (:func:`_stage`). Returns True
    when some evaluation found more than a quarter of the block outside the small ranges
    (the caller then steps with :func:`_pass_full` a while).
    """
    h6 = h * h / 6.0
    hs = h / 6.0
    B = BLOCK
    full = _stage(2, m, L, K, PL, OK, IDX, h, lim, m0, m1, m2, m3, m4, m5, m6)
    full |= _stage(3, m, L, K, PL, OK, IDX, h, lim, m0, m1, m2, m3, m4, m5, m6)
    full |= _stage(4, m, L, K, PL, OK, IDX, h, lim, e0, e1, e2, e3, e4, e5, e6)
    for k in range(m):                           # the update, then a1 of the next step
        x0, x1, x2, x3 = L[k], L[B + k], L[2 * B + k], L[3 * B + k]
        w0, w1, w2, w3 = L[4 * B + k], L[5 * B + k], L[6 * B + k], L[7 * B + k]
        b0, b1, b2, b3 = K[k], K[B + k], K[2 * B + k], K[3 * B + k]
        c0, c1, c2, c3 = K[4 * B + k], K[5 * B + k], K[6 * B + k], K[7 * B + k]
        t0 = L[8 * B + k] + b0 + c0
        t1 = L[9 * B + k] + b1 + c1
        t2 = L[10 * B + k] + b2 + c2
        t3 = L[11 * B + k] + b3 + c3
        q0 = t0 * h6 + (w0 * h + x0)
        q1 = t1 * h6 + (w1 * h + x1)
        q2 = t2 * h6 + (w2 * h + x2)
        q3 = t3 * h6 + (w3 * h + x3)
        v0 = ((b0 + c0) + t0 + K[8 * B + k]) * hs + w0
        v1 = ((b1 + c1) + t1 + K[9 * B + k]) * hs + w1
        v2 = ((b2 + c2) + t2 + K[10 * B + k]) * hs + w2
        v3 = ((b3 + c3) + t3 + K[11 * B + k]) * hs + w3
        Ln[k], Ln[B + k], Ln[2 * B + k], Ln[3 * B + k] = q0, q1, q2, q3
        Ln[4 * B + k], Ln[5 * B + k], Ln[6 * B + k], Ln[7 * B + k] = v0, v1, v2, v3
        n0, n1, n2, tp, vv, d32, pre, sf, ok = _acc1(q0, q1, q2, q3, v0, v1, v2, v3, e0, e1, e2, e3, e4, e5, e6,
                                                     _prm(PL, k), lim, True)
        Ln[8 * B + k], Ln[9 * B + k], Ln[10 * B + k], Ln[12 * B + k] = n0, n1, n2, tp
        Ln[14 * B + k] = 1.0 if sf else 0.0
        K[12 * B + k], K[13 * B + k], K[14 * B + k] = vv, d32, pre
        OK[k] = 1.0 if ok else 0.0
    nbad = 0
    for k in range(m):                           # part 2 of the first stage (a3, the flags)
        aq, sv, sf, ok = _acc2(K[12 * B + k], K[13 * B + k], K[14 * B + k], _prm(PL, k), lim, True)
        Ln[11 * B + k] = aq
        Ln[13 * B + k] = 1.0 if sv else 0.0
        if lim:
            Ln[14 * B + k] = 1.0 if sf | (Ln[14 * B + k] != 0.0) else 0.0
        ok = ok & (OK[k] != 0.0)
        OK[k] = 1.0 if ok else 0.0
        nbad += np.int64(0 if ok else 1)
    if nbad == 0:
        return full
    n = _failed(OK, m, IDX)
    for i in range(n):
        k = IDX[i]
        n0, n1, n2, n3, tp, sv, sf = _accel_call(Ln[k], Ln[B + k], Ln[2 * B + k], Ln[3 * B + k], Ln[4 * B + k],
                                                 Ln[5 * B + k], Ln[6 * B + k], Ln[7 * B + k],
                                                 e0, e1, e2, e3, e4, e5, e6, _prm(PL, k), lim)
        _put_first(Ln, k, n0, n1, n2, n3, tp, sv, sf)
    return full or 4 * nbad > m


@njit(**_BIG)
def _pass_full(m, L, Ln, PL, h, lim, m0, m1, m2, m3, m4, m5, m6, e0, e1, e2, e3, e4, e5, e6):
    """:func:`_pass` with the full functions only, in one pass over the runs with the whole
    step in registers (the three stages, the update and the first stage at the new state):
    for blocks with many runs outside the small-argument ranges, where it is faster than one
    pass per stage (the same operations, so the same bits).
    """
    hh = 0.5 * h
    h4 = 0.25 * h * h
    h2 = 0.5 * h * h
    h6 = h * h / 6.0
    hs = h / 6.0
    B = BLOCK
    for k in range(m):
        kp, kd, kpl, kdl, kpq, kdq = PL[k], PL[B + k], PL[2 * B + k], PL[3 * B + k], PL[4 * B + k], PL[5 * B + k]
        imql, mql, nmm, ng, jc = PL[6 * B + k], PL[7 * B + k], PL[8 * B + k], PL[9 * B + k], PL[10 * B + k]
        jp, jr, fmax, mmax = PL[11 * B + k], PL[12 * B + k], PL[13 * B + k], PL[14 * B + k]
        prm = (kp, kd, kpl, kdl, kpq, kdq, imql, mql, nmm, ng, jc, jp, jr, fmax, mmax)
        x0, x1, x2, x3 = L[k], L[B + k], L[2 * B + k], L[3 * B + k]
        w0, w1, w2, w3 = L[4 * B + k], L[5 * B + k], L[6 * B + k], L[7 * B + k]
        a10, a11, a12, a13 = L[8 * B + k], L[9 * B + k], L[10 * B + k], L[11 * B + k]
        b0, b1, b2, b3, _, _, _ = _accel_p(
            w0 * hh + x0, w1 * hh + x1, w2 * hh + x2, w3 * hh + x3,
            a10 * hh + w0, a11 * hh + w1, a12 * hh + w2, a13 * hh + w3, m0, m1, m2, m3, m4, m5, m6, prm, lim)
        c0, c1, c2, c3, _, _, _ = _accel_p(
            (w0 * hh + x0) + a10 * h4, (w1 * hh + x1) + a11 * h4, (w2 * hh + x2) + a12 * h4,
            (w3 * hh + x3) + a13 * h4, b0 * hh + w0, b1 * hh + w1, b2 * hh + w2, b3 * hh + w3,
            m0, m1, m2, m3, m4, m5, m6, prm, lim)
        d0, d1, d2, d3, _, _, _ = _accel_p(
            b0 * h2 + (w0 * h + x0), b1 * h2 + (w1 * h + x1), b2 * h2 + (w2 * h + x2), b3 * h2 + (w3 * h + x3),
            c0 * h + w0, c1 * h + w1, c2 * h + w2, c3 * h + w3, e0, e1, e2, e3, e4, e5, e6, prm, lim)
        t0 = a10 + b0 + c0
        t1 = a11 + b1 + c1
        t2 = a12 + b2 + c2
        t3 = a13 + b3 + c3
        q0 = t0 * h6 + (w0 * h + x0)
        q1 = t1 * h6 + (w1 * h + x1)
        q2 = t2 * h6 + (w2 * h + x2)
        q3 = t3 * h6 + (w3 * h + x3)
        v0 = ((b0 + c0) + t0 + d0) * hs + w0
        v1 = ((b1 + c1) + t1 + d1) * hs + w1
        v2 = ((b2 + c2) + t2 + d2) * hs + w2
        v3 = ((b3 + c3) + t3 + d3) * hs + w3
        n0, n1, n2, n3, tp, sv, sf = _accel_p(q0, q1, q2, q3, v0, v1, v2, v3, e0, e1, e2, e3, e4, e5, e6,
                                              prm, lim)
        Ln[k], Ln[B + k], Ln[2 * B + k], Ln[3 * B + k] = q0, q1, q2, q3
        Ln[4 * B + k], Ln[5 * B + k], Ln[6 * B + k], Ln[7 * B + k] = v0, v1, v2, v3
        Ln[8 * B + k], Ln[9 * B + k], Ln[10 * B + k], Ln[11 * B + k] = n0, n1, n2, n3
        Ln[12 * B + k] = tp
        Ln[13 * B + k] = 1.0 if sv else 0.0
        Ln[14 * B + k] = 1.0 if sf else 0.0


@njit(**_INL)
def _u_p(q0, q1, q2, q3, v0, v1, v2, v3, cS0, cS1, cA0, cA1, cv, cvd, cM, prm, lim):
    """The cascade's input (f, M) at the taut-chart state (the operations of :func:`_accel_p`
    up to the moment, with M = J_c phiddot_Q^cmd clipped by the limits)."""
    kp, kd, kpl, kdl, kpq, kdq, inv_mql, mql, neg_mql_m, neg_g, jc, jp, jr, fmax, mmax = prm
    sL, cL = sincos(q2)
    sQ, cQ = sincos(q3)
    S0 = cS0 - (q0 * kp + v0 * kd)
    S1 = cS1 - (q1 * kp + v1 * kd)
    A0 = S0 + cA0
    A1 = S1 + cA1
    F = S1 * cQ - S0 * sQ
    if lim:
        F = 0.0 if F < 0.0 else F
        F = fmax if F > fmax else F
    el = atan2(sL * A1 + cL * A0, cL * A1 - sL * A0)
    Ff = F_FLOOR if F < F_FLOOR else F
    vv = cv / Ff - el * kpl
    vv = vv - v2 * kdl
    vv = vv + cvd
    vc = -1.0 if vv < -1.0 else vv
    vc = 1.0 if vc > 1.0 else vc
    eq = (q3 - q2) - asin(vc)
    M = (cM - (eq * kpq + v3 * kdq)) * jc
    if lim:
        M = -mmax if M < -mmax else M
        M = mmax if M > mmax else M
    return F, M, sQ, cQ


@njit(**_INL)
def _slack_f(s, c, prm, lim, mq, l, g, J):
    """d/dt of the slack state s (10-tuple, the order of ``planar.N_XS``) under the cascade
    evaluated on its taut chart (``planar.slack_to_taut``, then ``planar.rhs_slack``)."""
    r0 = s[0] - s[2]
    r1 = s[1] - s[3]
    w0 = s[5] - s[7]
    w1 = s[6] - s[8]
    rn = math.sqrt(r0 * r0 + r1 * r1)
    phl = atan2(r0, -r1)
    dphl = (r0 * w1 - r1 * w0) / (rn * l)
    F, M, sQ, cQ = _u_p(s[0], s[1], phl, s[4], s[5], s[6], dphl, s[9], c[0], c[1], c[2], c[3], c[4], c[5], c[6],
                        prm, lim)
    return (s[5], s[6], s[7], s[8], s[9], 0.0, -g, -F * sQ / mq, F * cQ / mq - g, M / J)


@njit(**_NB)
def slack_step(XS, hv, C3, cols, P, SP, lim, OUT, G):
    """One classical RK4 step (the arrangement of ``_Chunk._step_mode``) of slack runs.

    XS (m, 10) slack states of the chunk columns ``cols`` (m,), hv (m,) step lengths, C3
    (3, 7, m) the stage constants at t, t + h/2 and t + h; P the (15, n) parameter table, SP
    (4, n) the plant's m_Q, l, g, J_Q. Writes the new states into OUT (m, 10) and the cable
    gaps |x_L - x_Q| - l at the start and the end into G (m, 2).
    """
    for k in range(XS.shape[0]):
        i = np.int64(cols[k])
        prm = (P[0, i], P[1, i], P[2, i], P[3, i], P[4, i], P[5, i], P[6, i], P[7, i], P[8, i], P[9, i],
               P[10, i], P[11, i], P[12, i], P[13, i], P[14, i])
        mq, l, g, J = SP[0, i], SP[1, i], SP[2, i], SP[3, i]
        h = hv[k]
        hh = 0.5 * h
        c1 = (C3[0, 0, k], C3[0, 1, k], C3[0, 2, k], C3[0, 3, k], C3[0, 4, k], C3[0, 5, k], C3[0, 6, k])
        c2 = (C3[1, 0, k], C3[1, 1, k], C3[1, 2, k], C3[1, 3, k], C3[1, 4, k], C3[1, 5, k], C3[1, 6, k])
        c3 = (C3[2, 0, k], C3[2, 1, k], C3[2, 2, k], C3[2, 3, k], C3[2, 4, k], C3[2, 5, k], C3[2, 6, k])
        y = (XS[k, 0], XS[k, 1], XS[k, 2], XS[k, 3], XS[k, 4], XS[k, 5], XS[k, 6], XS[k, 7], XS[k, 8], XS[k, 9])
        k1 = _slack_f(y, c1, prm, lim, mq, l, g, J)
        y2 = (y[0] + hh * k1[0], y[1] + hh * k1[1], y[2] + hh * k1[2], y[3] + hh * k1[3], y[4] + hh * k1[4],
              y[5] + hh * k1[5], y[6] + hh * k1[6], y[7] + hh * k1[7], y[8] + hh * k1[8], y[9] + hh * k1[9])
        k2 = _slack_f(y2, c2, prm, lim, mq, l, g, J)
        y3 = (y[0] + hh * k2[0], y[1] + hh * k2[1], y[2] + hh * k2[2], y[3] + hh * k2[3], y[4] + hh * k2[4],
              y[5] + hh * k2[5], y[6] + hh * k2[6], y[7] + hh * k2[7], y[8] + hh * k2[8], y[9] + hh * k2[9])
        k3 = _slack_f(y3, c2, prm, lim, mq, l, g, J)
        y4 = (y[0] + h * k3[0], y[1] + h * k3[1], y[2] + h * k3[2], y[3] + h * k3[3], y[4] + h * k3[4],
              y[5] + h * k3[5], y[6] + h * k3[6], y[7] + h * k3[7], y[8] + h * k3[8], y[9] + h * k3[9])
        k4 = _slack_f(y4, c3, prm, lim, mq, l, g, J)
        h6 = h / 6.0
        for j in range(10):
            OUT[k, j] = y[j] + h6 * (((k1[j] + 2.0 * k2[j]) + 2.0 * k3[j]) + k4[j])
        r0, r1 = y[0] - y[2], y[1] - y[3]
        G[k, 0] = math.sqrt(r0 * r0 + r1 * r1) - l
        r0, r1 = OUT[k, 0] - OUT[k, 2], OUT[k, 1] - OUT[k, 3]
        G[k, 1] = math.sqrt(r0 * r0 + r1 * r1) - l


# The pieces the compiled time loop of :mod:`.kernel_span` is made of, by public names (the
# same dispatchers: their machine code and bits).
#: Steps a block takes with :func:`step_pass_full` after a step with many large arguments.
FULL_STEPS = _FULL_STEPS
step_pass = _pass
step_pass_full = _pass_full
accel_call = _accel_call
put_first = _put_first
block_params = _prm

