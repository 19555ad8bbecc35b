"""Shell certificate of the region of attraction: the scalar nonlinear V-dot bounded directly.

The LDI certificate of :mod:`.roa` proves V-dot <= -2 lambda V on {V <= c_in} (V = e^T P e,
its own level c_in = 1) but is capped at millimetres, because it bounds terms that are
quadratic in e by linear gains over the whole box. This module keeps the same P and proves
the decrease on the shell {c_in <= V <= c} for a much larger c, by branch and bound over
cells, so quadratic terms keep their size:

1. Coordinates. The generalised eigenvectors T of (Q, P), Q = -(A^T P + P A + 2 lambda P)
   with A the hover Jacobian, give e = T z with e^T P e = |z|^2 and e^T Q e = sum q_i z_i^2
   (both up to rounding; the deviations of T^T P T from I and of T^T Q T from diag(q) are
   bounded by midpoint-radius interval matrix products and enter as margins delta, eta).
2. The identity W(e) := V-dot + 2 lambda V = -e^T Q e + 2 e^T P g(e), g(e) = f(e) - A e, holds
   exactly for any matrix A (A only makes g small: g = O(|e|^2) at hover). On a cell (a box
   in z) the first term is bounded above exactly by -sum q_i min z_i^2 + eta max |z|^2
   (separable), and the second, h = 2 z^T G(z) with G = T^T P g(Tz), by interval arithmetic
   (:mod:`.interval`, outward rounding) in mean-value form: G(z) in G(z0) + J_G(cell)(z - z0),
   with G(z0) a point enclosure at the cell centre and J_G the interval Jacobian over the
   cell (forward-mode interval derivatives through :func:`.closed_loop.hover_closed_loop`,
   the one expression of the closed loop, over centred jets :class:`CDual`: every node's
   value range is intersected with its own mean-value form, which keeps the correlations of
   e = T z that the interval hull of a cell loses; the gradients are midpoint-radius pairs
   with the exact hull of each product, see the rounding note at :func:`_gadd`). The mean-value
   form keeps the enclosure of
   h O(|z|^2 r) wide, so cells may be a sizeable fraction of their distance to 0. A second
   bound (:func:`_joint_form`) takes the first-order terms of h and of the quadratic part
   together per coordinate (they cancel partly where the nonlinearity erodes the linear decay)
   with the exact maximum of a_j d_j - q_j d_j^2 over the cell; the smaller bound counts (it
   cut the cells of the example's proofs by 2.7x).
   The saturated asin of (29) enters with its derivative 1/sqrt(1 - v^2); a cell on which
   |v| may reach 1 is undecided (the certificate stays where (30) holds).
3. On each cell the model's assumptions are checked as in :func:`.roa.box_assumptions`:
   tension T > 0, A_2 > 0, f_min < f < f_max, |M| < M_max. The inner set's come from the LDI box.
4. Branch and bound. Cells start as the bounding box [-sqrt(c), sqrt(c)]^8 of the outer
   level; cells that miss the shell are dropped, proved ones kept, the others split in half
   along the coordinate whose first-order term contributes most. A cell that is still
   undecided below a minimum relative size, or any cell left when the budget runs out, lowers
   the level to the smallest |z|^2 it reaches (the shell below that is covered by proved
   cells), never a pass beyond what was proved. The budget counts evaluated cells
   (:class:`Work`), not seconds, so the level is the same on any machine and at any load.
   The x-reflection S (:func:`mirror_matrix`; e_x, e_L, e_Q and their rates flip) maps the hover
   closed loop onto itself. When S P S = P (an SDP's P up to rounding, set exactly), T is built
   per block of flipped and kept coordinates, so S acts on z as a sign flip of some of its
   coordinates; the cells then cover only the half z_j >= 0 of the shell for one flipped
   coordinate j, and every point of the other half is the reflection of a point of this one,
   with the same V, V-dot and assumptions (half the cells).
5. Re-check (:func:`recheck`): the proof is the cell tree (per bisection round: which cells
   are claimed proved, the split axis of the others). The re-check replays the tree from the
   root box with the shell recomputed from the claimed levels and margins, so every point of
   the shell lies in a claimed cell (the replayed cells partition the root box at every round
   and none may be left at the end; with the reflection, the cells inside z_j <= 0 are left
   out of the tree, after the re-check has verified S P S = P, S A S = A, hover and that j is a
   flipped column of T, all exactly), re-evaluates every claimed cell with fresh enclosures and
   re-proves the inner set; it needs no search and no solver.

6. Nested proofs. The LDI certificate's P is the best P for the LDI's small box, not for a large
   set: on hummingbird-certified.yaml's gains no proof with it gets past 0.35 x the 0.1 box (its
   sampled reach is 0.57). :func:`certify_region` then chooses a P_2 for the larger set on
   samples of the true closed loop (:func:`shape_nested`) and proves its shell from an inner
   level c_in at which {V_2 <= c_in} lies inside a first proof's set {V_1 <= c_1}
   (:func:`nested_check`: P_2 / c_in - P_1 / c_1 >= 0 with a margin over the rounding). A state
   of {V_2 <= c} then converges: V_2 decays on the shell until it is in {V_2 <= c_in}, inside
   {V_1 <= c_1}, whose own proof keeps it there and makes V_1 decay at the rate. The re-check
   re-checks the first proof whole as well (``inner_cert``).

7. Axis segments (:mod:`.segment`). Along the load angle no ellipsoid reaches much beyond the
   set (the sampled reach of any quadratic V stays below 0.15 rad on e_L; the loop recovers
   from 0.95 rad), so :func:`certify_region` adds, with the work left, segments {s e_k : |s| <= a}
   whose states provably enter the set (validated integration, re-checked from their stored tube
   radii by :func:`recheck`): the certified region is the union (``axis_sets``,
   :meth:`ShellCertificate.union_axis_extent`).

The inner set: the LDI certificate's {V <= 1} (re-checked from its multipliers,
:func:`inner_check_ldi`), a first proof's set (nested, ``inner_cert``), or for any other P the
fixed-P interval LDI (:func:`ldi_inner`, an SDP in the multipliers only, or :func:`inner_check`
without multipliers).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..params import Gains, Vehicle
from . import interval as iv
from .closed_loop import HOVER, Nominal, hover_closed_loop, hover_quantities
from .linear import hover_state_matrix
from .roa import CLARABEL_SETTINGS

__all__ = ["ShellCertificate", "Work", "certify_shell", "recheck", "shell_coordinates", "cell_bounds", "DERIVATIVE_OPS"]

EPS = np.finfo(float).eps
MIN_REL_HALFWIDTH = 1.0 / 64.0  # a cell below this half-width (relative to the root box) is not split further
INNER_REFINE = 1.0              # near the inner set the smallest half-width is relative to |z| instead
PROVE_MARGIN = 0.0              # W upper bound must be < -PROVE_MARGIN * |z|^2_min (strict)
LEVEL_SAFETY = 1.0 - 1e-9       # the certified level is this factor below the proved one
INNER_REL_MARGIN = 1e-8         # inner LDI margin relative to the matrices' norms (rounding ~1e-15)
CHUNK = 8192                    # cells per vectorised batch (12 % more cells per CPU-second than 4096)
#: the error coordinates that the x-reflection (x_L -> -x_L, phi -> -phi) flips: e_x, e_L, e_Q
#: and their rates; e_z and edot_z stay (see :func:`mirror_matrix`)
MIRROR_ODD = (0, 2, 3, 4, 6, 7)
MIRROR_EVEN = (1, 5)
MIRROR_REL_TOL = 1e-12          # P's reflection-odd entries up to this (relative) are set to 0
#: The search's budget is work, not time: ``budget`` seconds with ``workers`` processes buy
#: ``budget x workers x CELLS_PER_SECOND`` evaluated cells, so the level it reaches depends on
#: the inputs alone, not on the machine's speed or load (same file, same level). Calibrated on
#: the 2-core machine, quiet, 2 workers (2026-12-18, midpoint-radius jets and the reflection:
#: 96,600 and 121,800 cells a second in searches of hummingbird-certified.yaml's gains, 0.3 and
#: 0.45 x the 0.1 box, 0.88 and 1.55 million cells).
CELLS_PER_SECOND = 50_000
#: A search on a much slower machine stops at this multiple of its budget's seconds; the level
#: it reaches then depends on timing, and the detail says so.
WALL_CAP = 2.0
#: Nested proofs (:func:`nested_check`): a proof's inner set inside another proof's set. The
#: containment P / c_in - P_1 / c_1 >= 0 must hold with this margin relative to the matrices'
#: norms (the rounding of forming it and of the eigenvalues is below 1e-13 of them), the inner
#: level is chosen this factor below the largest one, and a proof nests at most NEST_DEPTH others.
NEST_MARGIN = 1e-9
NEST_SAFETY = 1.0 - 1e-6
NEST_DEPTH = 2


def _scale(i: iv.Interval, k: float) -> iv.Interval:
    """[lo, hi] x k for a float k (two products instead of four), rounded outward."""
    if k == 0.0:        # (0 x inf is 0 in an interval product)
        z = np.zeros(np.shape(i.lo))
        return iv.Interval(z, z)
    a, b = (i.lo * k, i.hi * k) if k > 0.0 else (i.hi * k, i.lo * k)
    return iv.Interval._new(iv.round_down(a), iv.round_up(b))


_TINY = np.finfo(float).tiny    # smallest normal: covers an underflow's absolute error (< 2^-1074)


# -- midpoint-radius gradients. A gradient enclosure is a pair (m, r) of float arrays, the set
# m +- r (r >= 0). Each operation below returns a pair that contains the exact real result of
# the operation on every member of its arguments' sets, whatever the rounding (round to nearest,
# u = EPS / 2 the unit roundoff, eta = 2^-1075 an underflow's absolute error, TINY >> eta):
# - a sum m1 + m2: the computed midpoint m~ is off by at most u |m1 + m2| <= EPS |m~| / 2 (a sum
#   does not underflow); the radius (2 EPS |m~| + r1 + r2) (1 + 4 EPS), each of its four steps
#   rounded by at most a factor (1 - u), stays above r1 + r2 + EPS |m~|;
# - a product (gm +- gr) x (vm +- vr) of a gradient by a value's enclosure: its exact hull is
#   mid = gm vm + sign(gm vm) mu, rad = |gm| vr + gr |vm| + gr vr - mu with
#   mu = min(|gm| vr, gr |vm|, gr vr) (both enclosures away from 0: mu = gr vr; one of them about
#   0: rad = gr vr + max(|gm| vr, gr |vm|); the same as the four products of the inf-sup form,
#   so no enclosure is wider than that form's). The computed midpoint is off by at most
#   EPS (|gm| |vm| + mu) (1 + u) + 3 eta <= EPS |gm| (|vm| + vr) (1 + u) + 3 eta (mu <= |gm| vr);
#   the radius is computed as |gm| a + gr b - mu + TINY with a = (vr + EPS (|vm| + vr)) c + TINY,
#   b = (|vm| + vr) c + TINY and c = 1 + 16 EPS: since mu is at most half of X = |gm| a + gr b,
#   the at most eight roundings (each a factor 1 +- u) cost at most 9 u X, less than the 32 u X
#   that c adds, so it bounds the exact radius plus the midpoint's error.
# One such operation is 6-11 passes over the (N, 8) arrays instead of the 20 of an inf-sup
# product (four products, six min/max, two outward roundings, a NaN test). A NaN (an undefined
# operation on some cell) propagates to that cell's bound (numpy's min/max propagate NaN), so
# the cell comes out undecided.

def _mr(i: iv.Interval):
    """(mid, rad) of an interval with [lo, hi] inside [mid - rad, mid + rad]: mid = fl((lo + hi) / 2)
    lies in [lo, hi] (rounding is monotone and 2 lo, 2 hi are floats), fl(hi - mid) is off by at
    most u of itself, so max(hi - mid, mid - lo) (1 + 2 EPS) + TINY bounds both distances."""
    lo, hi = np.asarray(i.lo, float), np.asarray(i.hi, float)
    m = 0.5 * (lo + hi)
    return m, np.maximum(hi - m, m - lo) * (1.0 + 2.0 * EPS) + _TINY


def _gadd(m1, r1, m2, r2, sub: bool = False):
    """(m1 +- r1) + (m2 +- r2), or minus when ``sub`` (see the rounding note above); each radius
    broadcasts to its midpoint's shape."""
    m = m1 - m2 if sub else m1 + m2
    r = np.abs(m)
    r *= 2.0 * EPS
    r += r1
    r += r2
    r *= 1.0 + 4.0 * EPS
    r += _TINY
    return m, r


def _gmul(gm, gr, vm, vr):
    """(gm +- gr) x (vm +- vr): the gradient pair (n, ...) (gradient index first), the value pair
    (...) broadcast over it; the exact hull of the product in midpoint-radius form (see the
    rounding note above)."""
    if np.ndim(gr) and np.shape(gr) != np.shape(gm):     # (the in-place steps need gm's shape to hold gr's)
        gm = np.broadcast_to(gm, np.broadcast_shapes(np.shape(gm), np.shape(gr)))
    avm = np.abs(vm)
    c = 1.0 + 16.0 * EPS
    a = (vr + EPS * (avm + vr)) * c + _TINY
    m = gm * vm
    agm = np.abs(gm)
    r = agm * a
    if not np.ndim(gr) and gr == 0.0:       # a point gradient: mu = 0
        r += _TINY
        return m, r
    mu = gr * np.minimum(avm, vr)
    np.minimum(mu, agm * vr, out=mu)                   # mu = min(|gm| vr, gr |vm|, gr vr)
    r += gr * ((avm + vr) * c + _TINY)
    r -= mu
    m += np.copysign(mu, m)
    r += _TINY
    return m, r


def _gscale(gm, gr, k: float):
    """(gm +- gr) x the float k: the product above with vm = k, vr = 0 (so mu = 0):
    mid fl(gm k), radius |gm| EPS |k| c + gr |k| c + TINY."""
    ak = abs(k) * (1.0 + 16.0 * EPS)
    m = gm * k
    r = np.abs(gm)
    r *= EPS * ak
    r = r + gr * ak
    r += _TINY
    return m, r


def _gmul_iv(gm, gr, i: iv.Interval):
    """(gm +- gr) x the interval ``i`` (broadcast over the gradient's leading axis)."""
    vm, vr = _mr(i)
    return _gmul(gm, gr, vm, vr)


class CDual:
    """A centred interval jet over a cell z0 +- r: the value enclosure ``v``, the gradient
    enclosure with respect to z over the cell in midpoint-radius form ``gm`` +- ``gr`` (n, ...),
    and a point enclosure ``c`` of the value at z0. After every operation ``v`` is intersected
    with its mean-value form c + g [-r, r], so the correlations between the coordinates of
    e = T z (which the interval hull of e loses) are kept at every node; ``g`` then uses the
    tighter ranges.

    Parameters
    ----------
    v : Interval
        Value enclosure over the cell, shape (...).
    gm, gr : arrays (n, ...)
        Gradient enclosure with respect to z: the set gm +- gr (gr >= 0); the gradient index
        leads, so that a value (...) broadcasts over the contiguous cell axis (numpy's inner
        loops then run over the cells, not over 8 entries: 1.7-2x faster per operation).
    c : Interval
        Enclosure of the value at the centre z0.
    r : (n, ...) array
        The cell's half-widths (index first, as the gradient).
    bad : bool array or None
        Cells of the batch on which the jet is not an enclosure (an operation was undefined
        there: asin of |v| >= 1, a division by an interval about 0); None: none. Such cells come
        out undecided.
    """

    __slots__ = ("v", "gm", "gr", "c", "r", "bad")
    __array_priority__ = 1002

    def __init__(self, v, gm, gr, c, r, bad=None):
        # sum_k (|gm_k| + gr_k) r_k: the fused sum's rounding (8 terms, gamma_8 < 5 EPS) and the
        # rounded |gm| + gr (u) are covered by the factor 1 + 16 EPS and round_up
        mag = np.abs(gm) + gr
        spread = iv.round_up(np.einsum("k...,k...->...", mag, r) * (1 + 16 * EPS))
        lo = np.maximum(v.lo, iv.round_down(c.lo - spread))
        hi = np.minimum(v.hi, iv.round_up(c.hi + spread))
        self.v, self.gm, self.gr, self.c, self.r = iv.Interval._new(lo, np.maximum(lo, hi)), gm, gr, c, r
        #: cells (mask over the batch, or None) on which this jet is not an enclosure (an
        #: operation was undefined there: asin of |v| >= 1, a division by an interval about 0);
        #: their values are placeholders and the cells come out undecided
        self.bad = bad

    @property
    def g(self) -> iv.Interval:
        """The gradient enclosure as an interval [gm - gr, gm + gr], rounded outward.
        """
        lo, hi = iv.round_down(self.gm - self.gr), iv.round_up(self.gm + self.gr)
        return iv.Interval(np.moveaxis(lo, 0, -1), np.moveaxis(hi, 0, -1))

    @classmethod
    def _raw(cls, v, gm, gr, c, r, bad):
        """A jet as it is (no intersection with its mean-value form): for results that are as
        tight as that form already (a constant added, a scaling by a float)."""
        out = object.__new__(cls)
        out.v, out.gm, out.gr, out.c, out.r, out.bad = v, gm, gr, c, r, bad
        return out

    def _lift(self, o) -> "CDual":
        if isinstance(o, CDual):
            return o
        o = iv.Interval.of(o)
        z = np.zeros(np.shape(self.gm))
        return CDual(o, z, z, o, self.r)

    def _bad(self, o=None):
        b, ob = self.bad, None if o is None else o.bad
        return ob if b is None else (b if ob is None else b | ob)

    def _chain(self, v, c, dv) -> "CDual":
        return CDual(v, *_gmul_iv(self.gm, self.gr, dv), c, self.r, self.bad)

    def masked(self, bad) -> "CDual":
        """This jet with the cells ``bad`` replaced by 0 (and marked), so that an operation
        undefined there can go on for the other cells of the batch.

        Parameters
        ----------
        bad : bool array
            Mask over the batch (broadcast to the value's shape) of the cells to replace.

        Returns
        -------
        CDual
            The jet with value, gradient and centre value 0 on ``bad``, and ``bad`` added to its mask.
        """
        bad = np.broadcast_to(bad, self.v.lo.shape)
        z = lambda i, m: iv.Interval(np.where(m, 0.0, i.lo), np.where(m, 0.0, i.hi))  # noqa: E731
        out = CDual(z(self.v, bad), np.where(bad, 0.0, self.gm), np.where(bad, 0.0, self.gr),
                    z(self.c, bad), self.r)
        out.bad = bad.copy() if self.bad is None else (self.bad | bad)
        return out

    def __add__(self, o):
        if not isinstance(o, CDual):      # a constant: the gradient is unchanged
            o = iv.Interval.of(o)
            return CDual._raw(self.v + o, self.gm, self.gr, self.c + o, self.r, self.bad)
        return CDual(self.v + o.v, *_gadd(self.gm, self.gr, o.gm, o.gr), self.c + o.c, self.r, self._bad(o))

    __radd__ = __add__

    def __neg__(self):
        return CDual._raw(-self.v, -self.gm, self.gr, -self.c, self.r, self.bad)

    def __sub__(self, o):
        if not isinstance(o, CDual):
            o = iv.Interval.of(o)
            return CDual._raw(self.v - o, self.gm, self.gr, self.c - o, self.r, self.bad)
        return CDual(self.v - o.v, *_gadd(self.gm, self.gr, o.gm, o.gr, sub=True), self.c - o.c, self.r, self._bad(o))

    def __rsub__(self, o):
        return (-self) + o

    def __mul__(self, o):
        if not isinstance(o, CDual):
            if isinstance(o, (float, int, np.floating)) and not isinstance(o, bool):
                # a float constant: every part scaled as an interval product would
                k = float(o)
                return CDual._raw(_scale(self.v, k), *_gscale(self.gm, self.gr, k), _scale(self.c, k), self.r,
                                  self.bad)
            o = iv.Interval.of(o)         # an interval constant: zero gradient
            return CDual(self.v * o, *_gmul_iv(self.gm, self.gr, o), self.c * o, self.r, self.bad)
        a = _gmul_iv(self.gm, self.gr, o.v)
        b = _gmul_iv(o.gm, o.gr, self.v)
        return CDual(self.v * o.v, *_gadd(*a, *b), self.c * o.c, self.r, self._bad(o))

    __rmul__ = __mul__

    def __truediv__(self, o):
        o = self._lift(o)
        zero = (o.v.lo <= 0.0) & (o.v.hi >= 0.0)
        if np.any(zero):
            ov = iv.Interval(np.where(zero, 1.0, o.v.lo), np.where(zero, 1.0, o.v.hi))
            oc = iv.Interval(np.where(zero, 1.0, o.c.lo), np.where(zero, 1.0, o.c.hi))
            o = CDual(ov, np.where(zero, 0.0, o.gm), np.where(zero, 0.0, o.gr), oc, o.r,
                      zero if o.bad is None else (o.bad | zero))
        q = self.v / o.v
        # (g - q o.g) / o.v
        num = _gadd(self.gm, self.gr, *_gmul_iv(o.gm, o.gr, q), sub=True)
        return CDual(q, *_gmul_iv(*num, o.v.reciprocal()), self.c / o.c, self.r, self._bad(o))

    def __rtruediv__(self, o):
        return self._lift(o) / self

    def square(self):
        """The CDual of x^2.

        Returns
        -------
        CDual
            Value squared, gradient 2 v g and centre value squared (same mask).
        """
        return CDual(self.v.square(), *_gmul_iv(self.gm, self.gr, _scale(self.v, 2.0)), self.c.square(), self.r,
                     self.bad)

    def __pow__(self, k):
        if k != 2:
            raise NotImplementedError("only squares")
        return self.square()


class _CenteredOps:
    """Namespace of the closed loop over :class:`CDual` (and plain intervals)."""

    @staticmethod
    def sin(a):
        if isinstance(a, CDual):
            return a._chain(iv.sin(a.v), iv.sin(a.c), iv.cos(a.v))
        return iv.sin(a)

    @staticmethod
    def cos(a):
        if isinstance(a, CDual):
            return a._chain(iv.cos(a.v), iv.cos(a.c), -iv.sin(a.v))
        return iv.cos(a)

    @staticmethod
    def atan(a):
        if isinstance(a, CDual):
            return a._chain(iv.atan(a.v), iv.atan(a.c), 1.0 / (1.0 + a.v.square()))
        return iv.atan(a)

    @staticmethod
    def asin_sat(v, v0=0.0):
        vr = v.v if isinstance(v, CDual) else iv.Interval.of(v)
        out = (vr.lo <= -1.0) | (vr.hi >= 1.0)
        if isinstance(v, CDual):
            if np.any(out):      # those cells undecided (the certificate stays where (30) holds)
                v = v.masked(out)
            return v._chain(iv.asin(v.v), iv.asin(v.c), 1.0 / iv.sqrt(1.0 - v.v.square()))
        if np.any(out):
            raise _Undecided("the asin argument of (29) may reach +-1")
        return iv.asin(vr)


class _DerivOps:
    """Interval namespace with derivative-based asin: asin(sat(v)) = asin(v) where |v| < 1."""

    sin, cos, atan = staticmethod(iv.sin), staticmethod(iv.cos), staticmethod(iv.atan)

    @staticmethod
    def asin_sat(v, v0=0.0):
        """asin(v) where |v| < 1 over the whole enclosure.

        Parameters
        ----------
        v : Interval or IDual
            The asin argument of (29).
        v0 : float
            Unused (the signature of the other namespaces).

        Returns
        -------
        Interval or IDual
            asin(v).

        Raises
        ------
        _Undecided
            The enclosure of v reaches +-1 (the cell cannot be decided).
        """
        vr = v.v if isinstance(v, iv.IDual) else v
        if np.any((vr.lo <= -1.0) | (vr.hi >= 1.0)):
            raise _Undecided("the asin argument of (29) may reach +-1")
        return iv.asin(v)


DERIVATIVE_OPS = _DerivOps


class _Undecided(Exception):
    pass


@dataclass(frozen=True, slots=True)
class ShellCertificate:
    """A certified set {e^T P e <= level} on which V-dot <= -2 rate V, or why not.

    status: "certified" (level > inner_level, the shell proved and re-checked), "not_certified"
    (nothing proved beyond the inner set) or "inconclusive".
    cells: counts {proved, split, undecided, dropped}; cell_data: the proved cells as
    (z-centre, half-widths) arrays, in the coordinates ``T`` (e = T z), for the re-check.

    Attributes
    ----------
    status : str
        ``"certified"``, ``"not_certified"`` or ``"inconclusive"``.
    method : str
        ``"shell"``.
    P : (8, 8) array or None
        V = e^T P e.
    level : float
        The certified outer level.
    inner_level : float
        The level of the inner set, proved by an LDI.
    rate : float
        Decay rate lambda [1/s].
    T : (8, 8) array or None
        The shell coordinates e = T z.
    cells : dict
        Counts {proved, split, undecided, dropped}.
    rounds : tuple
        Per round of the branch and bound: (proved mask, split axes), the cell tree.
    root : float
        Half-width of the root box of the tree (z coordinates).
    layers : tuple
        The proof layer by layer, ``(lo, hi, root, rounds)`` per shell lo <= V <= hi (see
        :meth:`tree`); empty when the proof is one tree (``rounds`` and ``root``).
    inner_tau, inner_box : tuple of arrays, array or None
        Multipliers and box of the inner LDI certificate (None: proved by :func:`inner_check`).
    inner_cert : ShellCertificate or None
        A nested proof (:func:`nested_check`): the inner set {e^T P e <= inner_level} lies inside
        this certificate's own set {e^T P_1 e <= level_1}, which it proves a region of attraction
        (V_1 decays at ``rate`` there, its own inner set by the LDI); None when the inner set is
        proved by an LDI for this P.
    margins : dict
        The coordinate margins (delta, eta) and related numbers; ``mirror_axis`` (an int) when
        the proof covers the half z_j >= 0 of the shell and claims the rest by the x-reflection
        (:func:`mirror_matrix`).
    assumptions : dict
        The model's assumptions over the set.
    proof_time : float
        Wall-clock time of the search [s].
    detail : str
        Why it is (not) certified.
    axis_sets : tuple of AxisSegment
        Axis segments (:mod:`.segment`): states on one axis that enter this set, proved by
        validated integration; the certified region is the union of the set and its segments
        (:meth:`union_axis_extent`). Empty for a nested inner proof.
    """

    status: str
    method: str = "shell"
    P: np.ndarray | None = None
    level: float = 0.0
    inner_level: float = 1.0
    rate: float = 0.0
    T: np.ndarray | None = None
    cells: dict = field(default_factory=dict)
    rounds: tuple = ()
    root: float = 0.0
    layers: tuple = ()
    inner_tau: tuple | None = None
    inner_box: np.ndarray | None = None
    margins: dict = field(default_factory=dict)
    assumptions: dict = field(default_factory=dict)
    proof_time: float = 0.0
    detail: str = ""
    inner_cert: "ShellCertificate | None" = None
    axis_sets: tuple = ()

    @property
    def certified(self) -> bool:
        """True when ``status == "certified"``.
        """
        return self.status == "certified"

    def tree(self) -> list:
        """The proof's layers [(lo, hi, root, rounds)]: V-levels lo < hi, the root box half-width
        and the cell tree of the shell lo <= V <= hi; consecutive layers meet (lo of one is hi of
        the one before), the first starts at ``inner_level`` and the last ends at ``level``. A
        proof of one layer may be stored the older way (``rounds`` and ``root`` only).

        Returns
        -------
        list of (float, float, float, tuple)
            ``(lo, hi, root, rounds)`` per layer; empty when nothing beyond the inner set was proved.
        """
        if self.layers:
            return [tuple(x) for x in self.layers]
        return [(self.inner_level, self.level, self.root, self.rounds)] if self.rounds else []

    def region_factor(self, vertices: np.ndarray) -> float:
        """Largest t with t x every vertex inside {e^T P e <= level}.

        Parameters
        ----------
        vertices : (k, 8) array
            Region vertices (:func:`.roa.region_vertices`).

        Returns
        -------
        float
            t (inf when every vertex is 0).
        """
        vmax = vertex_level(self.P, vertices)
        return float(np.sqrt(self.level / vmax)) if vmax > 0 else np.inf

    def axis_extent(self) -> np.ndarray:
        """Largest |e_k| on each axis alone inside the set (others zero).

        Returns
        -------
        (8,) array
            sqrt(level / P_kk).
        """
        return np.sqrt(self.level / np.diag(self.P))

    def union_axis_extent(self) -> np.ndarray:
        """Largest |e_k| on each axis alone inside the certified region: the set's own
        (:meth:`axis_extent`) or an axis segment's (:attr:`axis_sets`), whichever is larger.

        Returns
        -------
        (8,) array
            The union's extent per axis.
        """
        ext = self.axis_extent().copy()
        for a in self.axis_sets:
            ext[a.axis] = max(ext[a.axis], a.extent)
        return ext

    def to_dict(self) -> dict:
        """JSON-able record holding everything :func:`recheck` needs (the proof): P, the levels,
        the rate, T, the inner LDI multipliers and box, and the cell tree (per round: the proved
        mask as packed bits in hex and the split axes as hex bytes).

        Returns
        -------
        dict
            The proof, JSON-ready (``from_dict`` reads it back).
        """
        def pack(rounds):
            return [{"n": int(len(m)), "proved": np.packbits(m.astype(np.uint8)).tobytes().hex(),
                     "axes": np.asarray(a, np.uint8).tobytes().hex()} for m, a in rounds]

        layers = [{"lo": float(lo), "hi": float(hi), "root": float(root), "rounds": pack(rd)}
                  for lo, hi, root, rd in self.tree()]
        return {"method": self.method, "status": self.status, "P": np.asarray(self.P).tolist(),
                "level": float(self.level), "inner_level": float(self.inner_level), "rate": float(self.rate),
                "T": None if self.T is None else np.asarray(self.T).tolist(), "cells": dict(self.cells),
                "inner": None if self.inner_tau is None else {"tau": [np.asarray(t).tolist() for t in self.inner_tau],
                                                              "box": np.asarray(self.inner_box).tolist()},
                "layers": layers, "margins": dict(self.margins), "proof_time": float(self.proof_time),
                "detail": self.detail, "inner_cert": None if self.inner_cert is None else self.inner_cert.to_dict(),
                "axis_sets": [a.to_dict() for a in self.axis_sets]}

    @staticmethod
    def from_dict(d: dict, _depth: int = 0) -> "ShellCertificate":
        """Inverse of :meth:`to_dict` (a proof read back, to be re-checked before it counts).

        Parameters
        ----------
        d : dict
            A record of :meth:`to_dict`.
        _depth : int
            How deep this record is nested in another's ``inner_cert`` (internal: beyond
            ``NEST_DEPTH`` a ValueError, so a hostile file's recursion is bounded).

        Returns
        -------
        ShellCertificate
            The certificate (not yet re-checked).
        """
        def unpack(rds):
            rounds = []
            for rd in rds:
                n = int(rd["n"])
                m = np.unpackbits(np.frombuffer(bytes.fromhex(rd["proved"]), np.uint8))[:n].astype(bool)
                rounds.append((m, np.frombuffer(bytes.fromhex(rd["axes"]), np.uint8).copy()))
            return tuple(rounds)

        rounds = unpack(d.get("rounds", []))
        layers = tuple((float(x["lo"]), float(x["hi"]), float(x["root"]), unpack(x["rounds"])) for x in d.get("layers", []))
        inner = d.get("inner")
        nested = d.get("inner_cert")
        if nested is not None and _depth >= NEST_DEPTH:     # a hostile file's recursion is bounded
            raise ValueError(f"proofs nested deeper than {NEST_DEPTH}")
        from .segment import SEGMENT_MAX, AxisSegment

        axis_sets = d.get("axis_sets") or []
        if not isinstance(axis_sets, list) or len(axis_sets) > SEGMENT_MAX or (axis_sets and _depth > 0):
            raise ValueError(f"axis_sets must be a list of at most {SEGMENT_MAX} segments, on the outer proof only")
        return ShellCertificate(d["status"], method=d.get("method", "shell"), P=np.asarray(d["P"], float),
                                level=float(d["level"]), inner_level=float(d["inner_level"]), rate=float(d["rate"]),
                                T=None if d.get("T") is None else np.asarray(d["T"], float), cells=dict(d.get("cells", {})),
                                rounds=rounds, root=float(d.get("root", 0.0)), layers=layers,
                                inner_tau=None if inner is None else tuple(np.asarray(t, float) for t in inner["tau"]),
                                inner_box=None if inner is None else np.asarray(inner["box"], float),
                                margins=dict(d.get("margins", {})), proof_time=float(d.get("proof_time", 0.0)),
                                detail=d.get("detail", ""),
                                inner_cert=None if nested is None else ShellCertificate.from_dict(nested, _depth + 1),
                                axis_sets=tuple(AxisSegment.from_dict(a) for a in axis_sets))

    def projection_extent(self) -> np.ndarray:
        """Largest |e_k| anywhere in the set: sqrt(level (P^-1)_kk).

        Returns
        -------
        (8,) array
            Half-widths of the set's projection on each axis.
        """
        return np.sqrt(self.level * np.diag(np.linalg.inv(self.P)))


# -- rigorous matrix products (midpoint-radius, rounding bounded by gamma_n |A||B|)

def vertex_level(P: np.ndarray, vertices: np.ndarray) -> float:
    """The largest V = v^T P v over the region's vertices: the level of the smallest set
    {e^T P e <= c} that holds them (t x the vertices lie in {V <= c} iff t^2 x it <= c).

    Parameters
    ----------
    P : (8, 8) array
        V = e^T P e.
    vertices : (k, 8) array
        The region's vertices (:func:`.roa.region_vertices`).

    Returns
    -------
    float
        max_k v_k^T P v_k.
    """
    return float(np.max(np.einsum("ki,ij,kj->k", vertices, P, vertices)))


def _gamma(n: int) -> float:
    return 2.0 * (n + 2) * EPS


def _imatmul(A, Ar, B, Br):
    """Enclosure (mid, rad) of the product of [A +- Ar] and [B +- Br] (float matrices)."""
    n = A.shape[-1]
    C = A @ B
    aA, aB = np.abs(A), np.abs(B)
    R = aA @ Br + Ar @ aB + Ar @ Br + _gamma(n) * (aA @ aB + np.abs(C)) + 1e-300
    return C, R * (1.0 + 4 * n * EPS)


def mirror_matrix() -> np.ndarray:
    """S = diag(+-1), the x-reflection of the error state (e_x, e_L, e_Q and their rates flip).

    At hover the closed loop is equivariant, f(S e) = S f(e), for both splits: in (35)-(38) and
    (29), (25) the horizontal feedback A_1, B_1, phi_L^d, v, asin(sat(v)), d = phi_Q - phi_L and
    the moment are odd in the flipped coordinates, A_2, B_2, f, cos d, the tension and
    phidot_L^2 even, so the rows of x, phi_L, phi_Q are odd and the vertical row even
    (``tests/verify/test_shell.py`` checks it on the simulator's model). Hence when S P S = P,
    V and V-dot + 2 lambda V take the same value at e and S e, and the model's assumptions
    (tension, A_2, thrust, |moment|) hold at both or neither.

    Returns
    -------
    (8, 8) array
        S.
    """
    s = np.ones(8)
    s[list(MIRROR_ODD)] = -1.0
    return np.diag(s)


def _mirror_invariant(P: np.ndarray) -> bool:
    """S P S == P exactly (P's entries coupling flipped and kept coordinates are 0)."""
    return bool(np.all(P[np.ix_(MIRROR_EVEN, MIRROR_ODD)] == 0.0) and np.all(P[np.ix_(MIRROR_ODD, MIRROR_EVEN)] == 0.0))


def _mirror_axis(T: np.ndarray):
    """An odd column of T when every column of T is odd or even under S with exact zeros (then
    T S_z = S T exactly for S_z = diag(+-1), the sign flipping the odd columns); else None."""
    odd = np.all(T[list(MIRROR_EVEN), :] == 0.0, axis=0)
    even = np.all(T[list(MIRROR_ODD), :] == 0.0, axis=0)
    if not np.all(odd | even) or not odd.any():
        return None
    return int(np.flatnonzero(odd)[0])


def shell_coordinates(P: np.ndarray, A: np.ndarray, rate: float, T: np.ndarray | None = None,
                      mirror: bool = False) -> dict:
    """T, q and the margins delta (|z^T (T^T P T - I) z| <= delta |z|^2) and eta
    (z^T T^T Q T z >= sum q_i z_i^2 - eta |z|^2), and M = T^T P with its error radius.

    T: the generalised eigenvectors of (Q, P) when None; a given T (a re-check) is used as it
    is, with q the diagonal of T^T Q T and every deviation in delta and eta.

    Parameters
    ----------
    P : (8, 8) array
        V = e^T P e.
    A : (8, 8) array
        The linearisation (:func:`.linear.hover_state_matrix`).
    rate : float
        Decay rate lambda [1/s] (V-dot <= -2 lambda V).
    T : (8, 8) array, optional
        Given coordinates (a re-check); None: computed.
    mirror : bool
        Compute T block by block over the reflection's flipped and kept coordinates
        (:func:`mirror_matrix`; P and A must not couple them), so that each column of T is odd or
        even under S with exact zeros (default False).

    Returns
    -------
    dict
        ``T``, ``q``, ``delta``, ``eta``, ``M`` and its radius ``Mr``, ``AT`` and ``ATr``, ``A``.
    """
    from scipy.linalg import eigh

    P = 0.5 * (P + P.T)
    Q = -(A.T @ P + P @ A + 2.0 * rate * P)
    Q = 0.5 * (Q + Q.T)
    if T is None and mirror:
        T, q, col = np.zeros((8, 8)), np.zeros(8), 0
        for block in (MIRROR_ODD, MIRROR_EVEN):
            b = list(block)
            qb, Tb = eigh(Q[np.ix_(b, b)], P[np.ix_(b, b)])
            T[np.ix_(b, range(col, col + len(b)))] = Tb
            q[col:col + len(b)] = qb
            col += len(b)
    elif T is None:
        q, T = eigh(Q, P)
    else:
        T = np.asarray(T, float)
        q = np.diag(T.T @ Q @ T).copy()
    Z = np.zeros_like(P)
    # Q's own rounding: Q = -(A^T P + P A + 2 lam P) computed in floats
    AtP, AtPr = _imatmul(A.T, Z, P, Z)
    Qexact = -(AtP + AtP.T + 2.0 * rate * P)
    Qr = 2.0 * AtPr + _gamma(4) * (2.0 * np.abs(AtP) + 2.0 * rate * np.abs(P))
    # T^T P T and T^T Q T with radii
    PT, PTr = _imatmul(P, Z, T, Z)
    TPT, TPTr = _imatmul(T.T, Z, PT, PTr)
    QT, QTr = _imatmul(Qexact, Qr, T, Z)
    TQT, TQTr = _imatmul(T.T, Z, QT, QTr)
    dP = np.abs(TPT - np.eye(8)) + TPTr
    dQ = np.abs(TQT - np.diag(q)) + TQTr
    delta = float(np.sqrt(np.sum(dP ** 2))) * (1 + 1e-10) + 1e-300
    eta = float(np.sqrt(np.sum(dQ ** 2))) * (1 + 1e-10) + 1e-300
    M, Mr = _imatmul(T.T, Z, P, Z)
    AT, ATr = _imatmul(A, Z, T, Z)
    return {"T": T, "q": q, "delta": delta, "eta": eta, "M": M, "Mr": Mr, "AT": AT, "ATr": ATr, "A": A}


MM_ROWS = 2048      # rows per float product of :func:`blocked_matmul`


def blocked_matmul(x, B):
    """x @ B for x (N, k) and a small B (k, m), in blocks of MM_ROWS rows: OpenBLAS hands a gemm
    with m n k >= 4 x 65536 to its threads (4096 cells x 8 x 8 is just that), whose start-up and
    spinning cost 10-50x the product itself at this size, and more on a loaded machine.

    Parameters
    ----------
    x : (N, k) array
        The rows (cells, boxes or states).
    B : (k, m) array
        The small matrix.

    Returns
    -------
    (N, m) array
        x @ B (each block's product is numpy's, so the same bits as one product of that block).
    """
    n = x.shape[0]
    if n <= MM_ROWS:
        return x @ B
    return np.concatenate([x[i:i + MM_ROWS] @ B for i in range(0, n, MM_ROWS)])


def _ivec_matmul(M, Mr, x: iv.Interval):
    """[M +- Mr] @ x for x an interval array (..., n): returns (..., m) interval."""
    xm, xr = x.mid, x.rad
    c = blocked_matmul(xm, M.T)
    r = blocked_matmul(np.abs(xm), (Mr + _gamma(M.shape[1]) * np.abs(M)).T) + blocked_matmul(xr, (np.abs(M) + Mr).T)
    r = (r + np.abs(c) * 4 * EPS + 1e-300) * (1.0 + 1e-12)
    return iv.Interval(c - r, c + r)


def _sq_min(lo, hi):
    # min of x^2 over [lo, hi]: 0 when it holds 0, else the square of the end nearer 0 (the same
    # floats as min(lo^2, hi^2) there: rounding is monotone)
    m = np.maximum(np.maximum(lo, -hi), 0.0)
    return m * m


def cell_bounds(z0: np.ndarray, r: np.ndarray, coords: dict, vehicle: Vehicle, gains: Gains, *, split: str,
                ref: Nominal = HOVER, thrust_max=None, thrust_min=None, moment_max=None) -> dict:
    """Upper bound of W = V-dot + 2 lambda V on each cell z0 +- r (arrays (N, 8)), with the
    per-coordinate contributions of its first-order terms (for choosing split directions)
    and whether the model's assumptions hold on the cell. NaN bound: undecided (e.g. |v| >= 1).

    Parameters
    ----------
    z0, r : (N, 8) arrays
        Cell centres and half-widths in z coordinates.
    coords : dict
        :func:`shell_coordinates`.
    vehicle : Vehicle
        The plant and controller model.
    gains : Gains
        The cascade's gains.
    split : str
        ``"paper"`` or ``"mass_weighted"`` tier-3 law.
    ref : Nominal
        The nominal (default ``HOVER``).
    thrust_max, thrust_min : float, optional
        Thrust limits [N] the model's assumptions must respect.
    moment_max : float, optional
        Moment limit [N m].

    Returns
    -------
    dict
        ``W`` (N,) upper bounds (NaN: undecided), ``contrib`` (N, 8) first-order contributions,
        ``assume`` (N,) whether the assumptions hold; ``W`` is the smaller of ``W_separate``
        (the quadratic part and h bounded apart) and ``W_joint`` (:func:`_joint_form`).
    """
    N = z0.shape[0]
    T, q, eta = coords["T"], coords["q"], coords["eta"]
    # e = T z: the centre e0 (rounding padded) and the cell's hull
    e0 = blocked_matmul(z0, T.T)
    pad = _gamma(8) * blocked_matmul(np.abs(z0), np.abs(T).T) + 1e-300
    erad = blocked_matmul(r, np.abs(T).T) * (1 + 16 * EPS) + pad
    try:
        # interval derivative over the cell (gradients with respect to z): de_k/dz = T[k] exactly,
        # shared by the cells (shape (1, 8), radius 0) until a product makes them per cell
        rT = np.ascontiguousarray(r.T)
        xs = [CDual(iv.Interval(e0[:, k] - erad[:, k], e0[:, k] + erad[:, k]), T[k][:, None], 0.0,
                    iv.Interval(e0[:, k] - pad[:, k], e0[:, k] + pad[:, k]), rT) for k in range(8)]
        qs = hover_quantities(xs, vehicle, gains, _CenteredOps, split, ref)
        rows = hover_closed_loop(xs, vehicle, gains, _CenteredOps, split, ref, quantities=qs)
        bad = np.zeros(N, bool)
        for v in [*rows, *(getattr(qs, name) for name in qs.__dataclass_fields__)]:
            if isinstance(v, CDual) and v.bad is not None:
                bad |= np.broadcast_to(v.bad, (N,))
        qs = qs.map(lambda v: v.v if isinstance(v, CDual) else v)
    except (_Undecided, ZeroDivisionError, ValueError):
        return _cell_bounds_split(z0, r, coords, vehicle, gains, split=split, ref=ref, thrust_max=thrust_max,
                                  thrust_min=thrust_min, moment_max=moment_max)

    def stack(vals):
        vals = [v if isinstance(v, iv.Interval) else iv.Interval.of(v) for v in vals]
        return iv.Interval(np.stack([np.broadcast_to(v.lo, (N,)) for v in vals], axis=1),
                           np.stack([np.broadcast_to(v.hi, (N,)) for v in vals], axis=1))

    fval = stack([rw.v for rw in rows])            # (N, 8)
    fc = stack([rw.c for rw in rows])
    # the Jacobian of f transposed, (col j, row i, N) = d f_i / d z_j, midpoint-radius (the cells
    # last, so that the products and sums below run over them in numpy's inner loops)
    fjm, fjr = _stack_jacobian_t(rows, N)
    # g = f - A e over the cell (value), at the centre, and its z-Jacobian J_f - A T
    A, AT, ATr = coords["A"], coords["AT"], coords["ATr"]
    ecell = iv.Interval(e0 - erad, e0 + erad)
    ecen = iv.Interval(e0 - pad, e0 + pad)
    Z8 = np.zeros((8, 8))
    gval = fval - _ivec_matmul(A, Z8, ecell)
    gc = fc - _ivec_matmul(A, Z8, ecen)
    gjm, gjr = _gadd(fjm, fjr, AT.T[:, :, None], ATr.T[:, :, None], sub=True)     # J_g^T (j, k, N)
    M, Mr = coords["M"], coords["Mr"]
    G_direct = _ivec_matmul(M, Mr, gval)
    Gc = _ivec_matmul(M, Mr, gc)
    # J_G = M J_g, transposed: (col j, row i, N)
    JGm, JGr = _mr_matmul(M, Mr, gjm, gjr)
    JGabs = np.abs(JGm)
    JGabs += JGr                                                   # |dG_i/dz_j| (j, i, N)
    rT, z0T = np.ascontiguousarray(r.T), np.ascontiguousarray(z0.T)
    az0T = np.abs(z0T)
    # G over the cell, mean-value form: Gc + J_G (z - z0), |z - z0| <= r
    spread = np.einsum("jin,jn->ni", JGabs, rT) * (1 + 16 * EPS)
    G_mv = iv.Interval(iv.round_down(Gc.lo - spread), iv.round_up(Gc.hi + spread))
    G = iv.Interval(np.maximum(G_mv.lo, G_direct.lo), np.minimum(G_mv.hi, G_direct.hi))
    zc = iv.Interval(z0 - r, z0 + r)
    hsum = (zc * G)
    h_direct = 2.0 * np.sum(hsum.hi, axis=1)
    # centred form: h = 2 z0.Gc + 2 d.Gc + 2 z0^T J d + 2 d^T J d with d in [-r, r], J in J_G
    z0i = iv.Interval(z0)
    h0 = (z0i * Gc).hi.sum(axis=1)
    Gcabs = np.maximum(np.abs(Gc.lo), np.abs(Gc.hi))
    # (z0^T J)_j = sum_i J_ij z0_i over J in JGm +- JGr: the midpoint's sum plus sum_i JGr_ij |z0_i|,
    # exactly the inf-sup range; the sums' rounding (gamma_8 of the sum of the terms' sizes,
    # zJ_size) and the radius's own are padded
    az0 = np.abs(z0)
    zJ_size = np.einsum("jin,in->nj", JGabs, az0T)
    zJm = np.einsum("jin,in->nj", JGm, z0T)
    zJr = (np.einsum("jin,in->nj", JGr, az0T) + _gamma(8) * zJ_size) * (1 + _gamma(8)) + 1e-300
    zJ_lo, zJ_hi = iv.round_down(zJm - zJr), iv.round_up(zJm + zJr)
    zJabs = np.maximum(-zJ_lo, zJ_hi)
    h_cent = 2.0 * (h0 + np.sum(r * Gcabs, axis=1) + np.sum(r * zJabs, axis=1)
                    + np.einsum("jn,jin,in->n", rT, JGabs, rT))
    # the sums above are rounded to nearest: pad each by 32 eps times the sum of its terms' sizes
    pad_direct = 2.0 * np.sum(np.maximum(np.abs(hsum.lo), np.abs(hsum.hi)), axis=1)
    pad_cent = 2.0 * np.sum(az0 * Gcabs, axis=1) + (h_cent - 2.0 * h0)   # h_cent - 2 h0 >= 0
    h_ub = np.minimum(h_direct + 32 * EPS * pad_direct, h_cent + 32 * EPS * np.abs(pad_cent)) + 1e-300
    if not ref.is_hover:
        # a moving reference: the nominal quantities are independent intervals, so the forms
        # above do not vanish at z = 0 (dependency); G(0) = 0 for every value of them, so
        # G(z) = (int_0^1 J_G(s z) ds) z lies in J_G(hull(0, cell)) z
        h0b, bad0 = _origin_form(z0, r, coords, vehicle, gains, split, ref)
        h_ub = np.where(bad0, h_ub, np.minimum(h_ub, h0b))
    zlo, zhi = z0 - r, z0 + r
    sqmin = _sq_min(zlo, zhi) * (1 - 4 * EPS)
    sqmax = np.maximum(zlo * zlo, zhi * zhi) * (1 + 4 * EPS)
    # -q_i z_i^2 is largest at the smallest z_i^2 when q_i >= 0, at the largest when q_i < 0
    qsq = np.where(q[None, :] >= 0, q[None, :] * sqmin, q[None, :] * sqmax)
    quad_ub = -np.sum(qsq, axis=1) + eta * np.sum(sqmax, axis=1)
    quad_ub = quad_ub + 32 * EPS * (np.sum(np.abs(qsq), axis=1) + eta * np.sum(sqmax, axis=1))
    out_W = quad_ub + h_ub
    out_W = out_W + 4 * EPS * (np.abs(quad_ub) + np.abs(h_ub))
    W_sep = out_W
    # the same coefficient as w^T J_g with w = M^T z0 (G(z) = M g(z0) + M J_g d, J_g with rows
    # in the interval Jacobian of g): M's mixing of J_g's rows is then not hulled first.
    # (w^T J_g)_j = sum_k w_k J_g[k, j] with w in wm +- wr and J_g in gjm +- gjr: within
    # sum_k wm_k gjm_kj +- sum_k (gjr_kj (|wm_k| + wr_k) + |gjm_kj| wr_k), plus the rounding of
    # the midpoint's sum, gamma_8 sum_k |wm_k| |gjm_kj|
    wm = blocked_matmul(z0, M)
    wr = blocked_matmul(az0, Mr + _gamma(8) * np.abs(M)) * (1 + 16 * EPS) + 1e-300
    wmT, wrT = np.ascontiguousarray(wm.T), np.ascontiguousarray(wr.T)
    awmT = np.abs(wmT)
    wJm = np.einsum("jkn,kn->nj", gjm, wmT)
    wJr = np.einsum("jkn,kn->nj", gjr, awmT + wrT) + np.einsum("jkn,kn->nj", np.abs(gjm), wrT + _gamma(8) * awmT)
    wJr = wJr * (1 + _gamma(8)) + 1e-300
    zJ_lo = np.maximum(zJ_lo, iv.round_down(wJm - wJr))
    zJ_hi = np.minimum(zJ_hi, iv.round_up(wJm + wJr))
    W_joint, _ = _joint_form(z0, r, rT, q, eta, Gc, zJ_lo, zJ_hi, JGm, JGr, zJ_size, sqmax)
    out_W = np.minimum(out_W, W_joint)
    # split score: first-order terms of the bound per coordinate
    Gabs = np.maximum(np.abs(G.lo), np.abs(G.hi))
    # (measured on the 0.1 x proof of hummingbird-certified.yaml, 60.7k cells with this score:
    # the joint form's own terms r_j (A_j + 2 sum_i |J_ji| r_i) 6.6x more cells; without the
    # |G| term 19x; without the q term 1.9x; with r_j^2 in place of r_j 1.4x; |G| weighted 2x or
    # the q term weighted 0.5x or 1x within 8 %)
    contrib = r * (2.0 * Gabs + 2.0 * (zJ_size + np.einsum("jin,in->nj", JGabs, rT)) + 2.0 * np.abs(q)[None, :] * az0)
    ok_assume = assumptions_ok(qs, [x.v for x in xs], vehicle, gains, thrust_max, thrust_min, moment_max, ref)
    out_W = np.where(bad, np.nan, out_W)
    ok_assume &= ~bad
    contrib = np.where(bad[:, None], r, contrib)
    return {"W": out_W, "contrib": contrib, "assume": ok_assume,
            "W_separate": np.where(bad, np.nan, W_sep), "W_joint": np.where(bad, np.nan, W_joint)}


def _stack_jacobian_t(rows, N):
    """The rows' gradients stacked as the transposed Jacobian (col j, row i, N), midpoint and radius."""
    gm = np.empty((8, len(rows), N))
    gr = np.empty((8, len(rows), N))
    for i, rw in enumerate(rows):
        if isinstance(rw, CDual):
            gm[:, i, :], gr[:, i, :] = rw.gm, rw.gr
        else:       # a constant row
            gm[:, i, :], gr[:, i, :] = 0.0, 0.0
    return gm, gr


def _mr_matmul(M, Mr, xm, xr):
    """[M +- Mr] applied to the midpoint-radius vectors xm +- xr along their middle axis
    (j, n, N) -> (j, m, N): out[j, i] = sum_k M[i, k] x[j, k]. Real bound: M xm +- ((|M| + Mr) xr
    + Mr |xm|); the midpoint's rounding is at most gamma_n |M| |xm| (for any order of the sum),
    the radius's own rounding is covered by the factor 1 + 1e-12 (as :func:`_ivec_matmul`).
    (einsum runs over the contiguous cell axis; a matmul would be a gemm that OpenBLAS hands to
    its threads at this size, see :func:`blocked_matmul`.)"""
    n = M.shape[1]
    aM = np.abs(M)
    c = np.einsum("ik,jkn->jin", M, xm)
    rad = np.einsum("ik,jkn->jin", Mr + _gamma(n) * aM, np.abs(xm))
    rad += np.einsum("ik,jkn->jin", aM + Mr, xr)
    rad += np.abs(c) * (4 * EPS)
    rad += 1e-300
    rad *= 1.0 + 1e-12
    return c, rad


def _joint_form(z0, r, rT, q, eta, Gc, zJ_lo, zJ_hi, JGm, JGr, zJ_size, sqmax):
    """Upper bound of W on the cells z0 +- r with the first-order terms of h and of the quadratic
    part taken together per coordinate (they partly cancel where the nonlinearity erodes the
    linear decay, which the separate bounds of :func:`cell_bounds` lose).

    With z = z0 + d, |d_j| <= r_j, and G(z) = G(z0) + J d (J in the cell's interval Jacobian
    JGm +- JGr, transposed: (col j, row i, N); rT = r transposed (8, N)):
    W <= -sum q_j z_j^2 + eta |z|^2 + 2 z^T G(z)
       = [2 z0^T G(z0) - sum q_j z0_j^2] + sum_j (a_j d_j - q_j d_j^2) + 2 d^T J d + eta |z|^2,
    a_j = 2 G_j(z0) + 2 (z0^T J)_j - 2 q_j z0_j in an interval [alo, ahi]. Each term of the sum
    is at most g_j(A_j), A_j = max(|alo|, |ahi|) (g convex and even in a): A^2 / (4 q') when
    q' > 0 and A <= 2 q' r, else A r - q' r^2. The second-order term goes in two parts:
    2 d^T J d = 2 sum_j J_jj d_j^2 + 2 sum_{i<j} (J_ij + J_ji) d_i d_j; the diagonal joins the
    quadratic, q'_j = q_j - 2 max J_jj (rounded down: g decreases in q), and the pairs are at
    most sum_{i != j} |J_ij + J_ji| r_i r_j (the symmetric sums, which cancel where J's
    antisymmetric part is large; over the midpoint-radius box of J the largest |J_ij + J_ji| is
    |JGm_ij + JGm_ji| + JGr_ij + JGr_ji). Both are never above the plain 2 r^T |J| r. The caller
    passes (z0^T J)_j intersected with (w^T J_g)_j, w = M^T z0 (the same coefficient when the
    mean value is taken per row of g: G(z) = M g(z0) + M J_g d), which does not hull M J_g
    first, and zJ_size = sum_i |J_ji| |z0_i| (the size of those sums, for their rounding)."""
    jd_hi = np.diagonal(JGm, axis1=0, axis2=1) + np.diagonal(JGr, axis1=0, axis2=1)   # (N, 8): max J_jj
    qd = q[None, :] - 2.0 * jd_hi                                               # q'
    qd = qd - 4 * EPS * (np.abs(qd) + 2.0 * np.abs(jd_hi)) - 1e-300
    S = JGm + np.swapaxes(JGm, 0, 1)
    np.abs(S, out=S)
    S += JGr
    S += np.swapaxes(JGr, 0, 1)
    S *= 1 + 4 * EPS
    S += 1e-300
    idx = np.arange(8)
    S[idx, idx, :] = 0.0
    two_q_z0 = 2.0 * q[None, :] * z0
    alo = 2.0 * Gc.lo + 2.0 * zJ_lo - two_q_z0
    ahi = 2.0 * Gc.hi + 2.0 * zJ_hi - two_q_z0
    # zJ's sums were rounded: their error is relative to sum_i |J_ij| |z0_i|, not to the sum
    size = 2.0 * (np.abs(Gc.lo) + np.abs(Gc.hi) + np.abs(zJ_lo) + np.abs(zJ_hi) + 2.0 * zJ_size) + np.abs(two_q_z0)
    A = np.maximum(np.abs(alo), np.abs(ahi)) + 16 * EPS * size + 1e-300      # rounded sums padded
    qq = qd
    inner = (qq > 0) & (A <= 2.0 * qq * r)
    g = np.where(inner, A * A / (4.0 * np.where(qq > 0, qq, 1.0)), A * r - qq * r * r)
    g = g + 8 * EPS * (A * r + np.abs(qq) * r * r)                           # each g_j's rounding
    const = 2.0 * np.sum(z0 * Gc.mid, axis=1) + 2.0 * np.sum(np.abs(z0) * Gc.rad, axis=1) - np.sum(q[None, :] * z0 * z0, axis=1)
    const_size = 2.0 * np.sum(np.abs(z0) * (np.abs(Gc.lo) + np.abs(Gc.hi)), axis=1) + np.sum(np.abs(q)[None, :] * z0 * z0, axis=1)
    second = np.einsum("jn,jin,in->n", rT, S, rT)
    out = const + np.sum(g, axis=1) + second + eta * np.sum(sqmax, axis=1)
    size = const_size + np.sum(np.abs(g), axis=1) + second + eta * np.sum(sqmax, axis=1)
    return out + 64 * EPS * size + 1e-300, A


def _origin_form(z0, r, coords, vehicle, gains, split, ref):
    """Upper bound of h = 2 z^T G(z) on the cells from G(z) in J_G(hull(0, cell)) z (the mean-value
    form about z = 0, where G vanishes for every value of the interval nominal quantities), and
    the cells where the jets over the hull are undefined (their bound is not used)."""
    N = z0.shape[0]
    T = coords["T"]
    lo, hi = np.minimum(z0 - r, 0.0), np.maximum(z0 + r, 0.0)
    zh, rh = 0.5 * (lo + hi), iv.round_up(0.5 * (hi - lo))
    e0 = blocked_matmul(zh, T.T)
    pad = _gamma(8) * blocked_matmul(np.abs(zh), np.abs(T).T) + 1e-300
    erad = blocked_matmul(rh, np.abs(T).T) * (1 + 16 * EPS) + pad
    try:
        rhT = np.ascontiguousarray(rh.T)
        xs = [CDual(iv.Interval(e0[:, k] - erad[:, k], e0[:, k] + erad[:, k]), T[k][:, None], 0.0,
                    iv.Interval(e0[:, k] - pad[:, k], e0[:, k] + pad[:, k]), rhT) for k in range(8)]
        rows = hover_closed_loop(xs, vehicle, gains, _CenteredOps, split, ref)
    except (_Undecided, ZeroDivisionError, ValueError):
        return np.full(N, np.inf), np.ones(N, bool)
    bad = np.zeros(N, bool)
    for v in rows:
        if isinstance(v, CDual) and v.bad is not None:
            bad |= np.broadcast_to(v.bad, (N,))
    fjm, fjr = _stack_jacobian_t(rows, N)
    gjm, gjr = _gadd(fjm, fjr, coords["AT"].T[:, :, None], coords["ATr"].T[:, :, None], sub=True)   # J_g = J_f - A T
    JGm, JGr = _mr_matmul(coords["M"], coords["Mr"], gjm, gjr)                      # (col j, row i, N)
    JGm, JGr = np.moveaxis(JGm, -1, 0), np.moveaxis(JGr, -1, 0)                     # (N, col j, row i)
    JG = iv.Interval(iv.round_down(JGm - JGr), iv.round_up(JGm + JGr))
    zc = iv.Interval(z0 - r, z0 + r)
    zz = iv.Interval(zc.lo[:, :, None], zc.hi[:, :, None]) * iv.Interval(zc.lo[:, None, :], zc.hi[:, None, :])  # z_j z_i
    terms = (zz * JG).hi                                                           # (N, j, i): z_j J_ij z_i
    h = 2.0 * np.sum(terms, axis=(1, 2))
    h = h + 2.0 * 64 * EPS * np.sum(np.abs(terms), axis=(1, 2)) + 1e-300
    return np.where(bad, np.inf, h), bad


def assumptions_ok(qs, xs, vehicle: Vehicle, gains: Gains, thrust_max=None, thrust_min=None, moment_max=None,
                   ref: Nominal = HOVER) -> np.ndarray:
    """Whether the model's assumptions hold on boxes, from interval controller internals: tension
    and A_2 positive, thrust strictly inside its limits (above 0 without a lower one), |M| below
    ``moment_max``; the one criterion of the cells and of :mod:`.segment`'s tubes.

    Parameters
    ----------
    qs : HoverQuantities
        :func:`.closed_loop.hover_quantities` over the boxes (intervals).
    xs : sequence of 8 Interval
        The boxes' error states.
    vehicle : Vehicle
        The plant and controller model.
    gains : Gains
        The cascade's gains.
    thrust_max, thrust_min : float, optional
        Thrust limits [N].
    moment_max : float, optional
        Moment limit [N m].
    ref : Nominal
        The nominal (default ``HOVER``).

    Returns
    -------
    array of bool
        Per box.
    """
    kpQ, kdQ = gains.quad_attitude
    ok = (np.asarray(qs.tension.lo) > 0.0) & (np.asarray(qs.A2.lo) > 0.0)
    ok &= np.asarray(qs.f.lo) > (thrust_min or 0.0)
    if thrust_max is not None:
        ok &= np.asarray(qs.f.hi) < thrust_max
    if moment_max is not None:
        M = vehicle.planar_inertia * (-kpQ * (qs.d - qs.w) - kdQ * xs[7] + ref.ddphq)
        ok &= np.maximum(np.abs(M.lo), np.abs(M.hi)) < moment_max
    return np.broadcast_to(ok, np.shape(xs[0].lo)).copy()


def _cell_bounds_split(z0, r, coords, vehicle, gains, **kw):
    """A batch raised (some cell has |v| >= 1 or A_2 / f straddling 0): evaluate the cells one
    by one in halves of the batch so that only the offending cells come out undecided."""
    N = z0.shape[0]
    if N == 1:
        return {"W": np.array([np.nan]), "contrib": np.maximum(r, 0.0), "assume": np.array([False]),
                "W_separate": np.array([np.nan]), "W_joint": np.array([np.nan])}
    h = N // 2
    a = cell_bounds(z0[:h], r[:h], coords, vehicle, gains, **kw)
    b = cell_bounds(z0[h:], r[h:], coords, vehicle, gains, **kw)
    return {k: np.concatenate([a[k], b[k]]) for k in a}


def _evaluate_chunk(args):
    z0, r, coords, vehicle, gains, kw = args
    return cell_bounds(z0, r, coords, vehicle, gains, **kw)


def _evaluate(z0, r, coords, vehicle, gains, kw, pool=None):
    if not len(z0):
        return {"W": np.zeros(0), "contrib": np.zeros((0, 8)), "assume": np.zeros(0, bool),
                "W_separate": np.zeros(0), "W_joint": np.zeros(0)}
    if pool is not None and len(z0) > CHUNK:
        parts = list(pool.map(_evaluate_chunk, [(z0[i:i + CHUNK], r[i:i + CHUNK], coords, vehicle, gains, kw)
                                                for i in range(0, len(z0), CHUNK)]))
        return {k: np.concatenate([o[k] for o in parts]) for k in parts[0]}
    outs = [cell_bounds(z0[i:i + CHUNK], r[i:i + CHUNK], coords, vehicle, gains, **kw) for i in range(0, len(z0), CHUNK)]
    return {k: np.concatenate([o[k] for o in outs]) for k in outs[0]}


def _proved(W, assume, m2) -> np.ndarray:
    """The proof's criterion on a cell, for the search and the re-check alike: a finite upper
    bound W < -PROVE_MARGIN |z|^2_min (``m2``) and the model's assumptions hold."""
    return np.isfinite(W) & (W < -PROVE_MARGIN * m2) & assume


def _failed_chunk(args) -> int:
    """The cells of a chunk whose fresh enclosure does not prove W < 0 or the assumptions."""
    z0, r, coords, vehicle, gains, kw = args
    ev = cell_bounds(z0, r, coords, vehicle, gains, **kw)
    _, m2 = _meets(z0, r, 0.0, np.inf)
    return int((~_proved(ev["W"], ev["assume"], m2)).sum())


class _Claims:
    """The re-check's claimed cells, evaluated while the trees are replayed: chunks of CHUNK cells
    go to the pool as they come (the replay of a large tree is seconds of one process that the
    workers would otherwise wait for), per proof (its coordinates); :meth:`failed` waits."""

    def __init__(self, vehicle, gains, kw, pool):
        self.vehicle, self.gains, self.kw, self.pool = vehicle, gains, kw, pool
        self.jobs, self.count, self.buf = [], {}, {}

    def add(self, key, coords, z0, r):
        zs, rs, _ = self.buf.setdefault(key, ([], [], coords))
        zs.append(z0)
        rs.append(r)
        self.count[key] = self.count.get(key, 0) + len(z0)
        if sum(map(len, zs)) >= CHUNK:
            self._submit(key, final=False)

    def _submit(self, key, final):
        zs, rs, coords = self.buf[key]
        z, r = np.concatenate(zs), np.concatenate(rs)
        k = len(z) if final else len(z) - len(z) % CHUNK
        for i in range(0, k, CHUNK):
            args = (z[i:i + CHUNK], r[i:i + CHUNK], coords, self.vehicle, self.gains, self.kw)
            self.jobs.append((key, self.pool.submit(_failed_chunk, args) if self.pool is not None
                              else _failed_chunk(args)))
        self.buf[key] = ([z[k:]], [r[k:]], coords)

    def failed(self) -> dict:
        """Cells that fail, per proof key (waits for every chunk)."""
        for key in self.buf:
            self._submit(key, final=True)
        out = dict.fromkeys(self.count, 0)
        for key, job in self.jobs:
            out[key] += job if isinstance(job, int) else job.result()
        return out


def _meets(z0, r, lo2, hi2):
    """Whether the cells z0 +- r meet the shell lo2 <= |z|^2 <= hi2 (exact min/max of |z|^2 on a box)."""
    lo, hi = z0 - r, z0 + r
    m2 = np.sum(_sq_min(lo, hi), axis=1) * (1 - 32 * EPS)    # rounded sums: bounds padded outward
    M = np.maximum(np.abs(lo), np.abs(hi))
    M2 = np.sum(M * M, axis=1) * (1 + 32 * EPS)
    return (m2 < hi2) & (M2 > lo2), m2


def _split(z0, r, j):
    idx = np.arange(len(z0))
    rn = r.copy()
    rn[idx, j] *= 0.5
    za, zb = z0.copy(), z0.copy()
    za[idx, j] -= rn[idx, j]
    zb[idx, j] += rn[idx, j]
    return np.concatenate([za, zb]), np.concatenate([rn, rn])


@dataclass
class Work:
    """The shell search's budget: evaluated cells (deterministic), with a wall-clock cap.

    Parameters
    ----------
    cells : int
        Cells that may be evaluated.
    deadline : float
        ``time.perf_counter()`` at which the search stops whatever its cells (the cap).
    used : int
        Cells evaluated so far.
    capped : bool
        Whether the cap stopped the search.
    """

    cells: int
    deadline: float
    used: int = 0
    capped: bool = False

    @classmethod
    def of(cls, seconds: float, workers: int = 1) -> "Work":
        """The work of a budget of ``seconds`` for ``workers`` processes (``CELLS_PER_SECOND``
        each), capped at ``WALL_CAP`` x ``seconds``.

        Parameters
        ----------
        seconds : float
            The budget [s] on the calibration machine.
        workers : int
            Processes evaluating the cells.

        Returns
        -------
        Work
            Its cells, and a deadline ``WALL_CAP x seconds`` from now.
        """
        seconds = max(seconds, 0.0)
        return cls(int(seconds * max(workers, 1) * CELLS_PER_SECOND), time.perf_counter() + WALL_CAP * seconds)

    def out(self) -> str:
        """Why the search must stop.

        Returns
        -------
        str
            "budget" (the cells are spent), "wall-clock cap", or "" while work is left.
        """
        if self.used >= self.cells:
            return "budget"
        if time.perf_counter() > self.deadline:
            self.capped = True
            return "wall-clock cap"
        return ""

    def fraction(self) -> float:
        """The fraction of the cells spent.

        Returns
        -------
        float
            In [0, 1].
        """
        return min(1.0, self.used / max(self.cells, 1))


def _mirror_keep(z0, r, axis):
    """The cells not inside z_axis <= 0 (those are covered by their reflections: see
    :func:`certify_shell`); all when ``axis`` is None. Dyadic cells: z0 + r is exact."""
    if axis is None:
        return np.ones(len(z0), bool)
    return z0[:, axis] + r[:, axis] > 0.0


def _prove_layer(a2, b2, coords, vehicle, gains, kw, work, max_cells, pool=None, tick=None, mirror_axis=None):
    """Branch and bound on the z-shell a2 <= |z|^2 <= b2 from the root box [-sqrt(b2), sqrt(b2)]^8.

    Returns the |z|^2 bound reached (b2 if the whole layer is proved), the per-cell decisions
    (key -> -1 proved, j >= 0 split along j; cells beyond the reached bound are absent or
    undecided) and counts."""
    R = _root(b2)
    z0, r = np.zeros((1, 8)), np.full((1, 8), R)
    cur = b2
    decisions = {}
    counts = {"proved": 0, "split": 0, "undecided": 0, "dropped": 0}
    why = ""
    while len(z0):
        keep, m2 = _meets(z0, r, a2, cur)
        keep &= _mirror_keep(z0, r, mirror_axis)
        counts["dropped"] += int((~keep).sum())
        z0, r, m2 = z0[keep], r[keep], m2[keep]
        if not len(z0):
            break
        stop = work.out()
        if stop or len(z0) > max_cells:
            why = stop or "cell limit"
            counts["undecided"] += len(z0)
            cur = min(cur, float(m2.min()))
            break
        # innermost cells first: when the budget ends within a round, the level reached is the
        # smallest |z|^2 of a cell left, so the cells near the inner set must come first
        order = np.argsort(m2, kind="stable")
        z0, r, m2 = z0[order], r[order], m2[order]
        # in slices, so that the budget is kept within one slice's time
        step = CHUNK * 8
        parts = []
        for i in range(0, len(z0), step):
            if parts and work.out():
                break
            parts.append(_evaluate(z0[i:i + step], r[i:i + step], coords, vehicle, gains, kw, pool))
            work.used += len(parts[-1]["W"])
            if tick is not None:
                tick()
        ev = {k: np.concatenate([o[k] for o in parts]) for k in parts[0]}
        n_ev = len(ev["W"])
        W, ok = ev["W"], ev["assume"]
        good = np.zeros(len(z0), bool)
        good[:n_ev] = _proved(W, ok, m2[:n_ev])
        if n_ev < len(z0):
            # out of budget within the round: keep what was proved, and every other cell of the
            # round (and so its children, whose |z| is no smaller) lies beyond the lowered level
            decisions.update(dict.fromkeys(_keys(z0[good], r[good]), -1))
            counts["proved"] += int(good.sum())
            counts["undecided"] += int((~good).sum())
            cur = min(cur, float(m2[~good].min()))
            why = work.out() or "budget"
            break
        # the smallest half-width: MIN_REL_HALFWIDTH of the root box, finer near the inner set
        M2 = np.sum(np.maximum((z0 - r) ** 2, (z0 + r) ** 2), axis=1)
        min_rc = MIN_REL_HALFWIDTH * np.minimum(R, INNER_REFINE * np.sqrt(M2))
        small = ~good & (r.max(axis=1) <= min_rc)
        if small.any():
            cur = min(cur, float(m2[small].min()))
            why = why or "a cell at the minimum size could not be proved"
            counts["undecided"] += int(small.sum())
        decisions.update(dict.fromkeys(_keys(z0[good], r[good]), -1))
        counts["proved"] += int(good.sum())
        rest = ~good & ~small
        z0, r, contrib = z0[rest], r[rest], ev["contrib"][rest]
        contrib = np.where(np.isfinite(contrib), contrib, r)
        j = np.argmax(np.where(r > min_rc[rest][:, None] * 0.999, contrib, -1.0), axis=1)
        decisions.update(zip(_keys(z0, r), j.tolist()))
        counts["split"] += len(z0)
        z0, r = _split(z0, r, j)
    return cur, decisions, counts, why


def _keys(z0, r) -> list:
    """One key per cell, the bytes of its centre and half-widths (z0 row then r row)."""
    zr = np.ascontiguousarray(np.concatenate([z0, r], axis=1), dtype=float)
    return zr.view(np.dtype((np.void, zr.shape[1] * zr.itemsize))).ravel().tolist()


def _root(b2: float) -> float:
    """Half-width of the root box for the shell |z|^2 <= b2: sqrt(b2) rounded safely up."""
    return float(np.sqrt(b2) * (1.0 + 1e-12))


def _replay(a2, b2, decisions, R, mirror_axis=None):
    """The tree from the root box [-R, R]^8 at the final bound b2 (<= R^2), from the search's
    per-cell decisions: per round (proved mask over the cells that meet the shell, split axes
    of the others)."""
    z0, r = np.zeros((1, 8)), np.full((1, 8), R)
    rounds = []
    while len(z0):
        keep, _ = _meets(z0, r, a2, b2)
        keep &= _mirror_keep(z0, r, mirror_axis)
        z0, r = z0[keep], r[keep]
        if not len(z0):
            break
        d = np.array([decisions.get(k, -2) for k in _keys(z0, r)], int)
        if np.any(d == -2):
            raise RuntimeError("shell replay: a cell inside the reached level has no decision")
        prov = d == -1
        rounds.append((prov, d[~prov].astype(np.uint8)))
        z0, r = _split(z0[~prov], r[~prov], d[~prov])
    return rounds


def inner_check(P: np.ndarray, level: float, rate: float, vehicle: Vehicle, gains: Gains, *, split: str,
                ref: Nominal = HOVER, thrust_max=None, thrust_min=None, moment_max=None, T=None) -> dict:
    """V-dot <= -2 rate V on {e^T P e <= level} for a given P, by the interval LDI of :mod:`.roa`
    on the set's bounding box b (no SDP): for every sector vertex (Ac, R),
    lambda_max(Ac^T P + P Ac + 2 rate P) + lambda_max(|P| R + R^T |P|) < 0, since
    2 e^T P dA e <= 2 |e|^T |P| R |e| for |dA| <= R. Plus the model's assumptions on b.

    Parameters
    ----------
    P : (8, 8) array
        V = e^T P e.
    level : float
        The level of the set {e^T P e <= level}.
    rate : float
        Decay rate lambda [1/s] (V-dot <= -2 lambda V).
    vehicle : Vehicle
        The plant and controller model.
    gains : Gains
        The cascade's gains.
    split : str
        ``"paper"`` or ``"mass_weighted"`` tier-3 law.
    ref : Nominal
        The nominal (default ``HOVER``).
    thrust_max, thrust_min : float, optional
        Thrust limits [N] the model's assumptions must respect.
    moment_max : float, optional
        Moment limit [N m].
    T : (8, 8) array, optional
        Shell coordinates (default from :func:`shell_coordinates`).

    Returns
    -------
    dict
        ``level``, ``box``, ``assumptions_ok``, ``margin`` and ``ok`` (``why`` when the LDI
        cannot be formed).
    """
    from . import roa

    P = 0.5 * (P + P.T)
    b = np.sqrt(level * np.diag(np.linalg.inv(P))) * (1.0 + 1e-9)
    out = {"level": float(level), "box": b.tolist()}
    assume = roa.box_assumptions(b, vehicle, gains, thrust_max=thrust_max, thrust_min=thrust_min,
                                 moment_max=moment_max, split=split, ref=ref)
    out["assumptions_ok"] = bool(assume["ok"])
    try:
        ldi = roa.interval_jacobian(b, vehicle, gains, split, ref)
    except (ZeroDivisionError, ValueError) as exc:
        out.update(ok=False, why=str(exc), margin=-np.inf)
        return out
    margin = np.inf
    # in the coordinates e = T z of the shell (V = |z|^2 there): 2 e^T P dA e = 2 z^T (T^T P dA T) z
    # and |T^T P dA T| <= |T^T P| R |T| (entrywise, padded for rounding)
    T = shell_coordinates(P, hover_state_matrix(vehicle, gains, split), rate)["T"] if T is None else T
    TP = np.abs(T.T @ P) * (1 + 1e-12)
    aT = np.abs(T)
    for Ac, R in ldi:
        S = T.T @ (Ac.T @ P + P @ Ac + 2.0 * rate * P) @ T
        S = 0.5 * (S + S.T)
        D = TP @ (R * (1 + 1e-12)) @ aT
        D = D + D.T
        top = np.linalg.eigvalsh(S).max() + np.linalg.eigvalsh(D).max()
        scale = np.linalg.norm(S, 2) + np.linalg.norm(D, 2) + np.linalg.norm(T.T @ P @ T, 2)
        margin = min(margin, float(-top / max(scale, 1e-300)))
    out["margin"] = margin
    out["ok"] = bool(margin > INNER_REL_MARGIN and assume["ok"])
    return out


def inner_check_ldi(P: np.ndarray, level: float, rate: float, tau, box, vehicle: Vehicle, gains: Gains, *,
                    split: str, ref: Nominal = HOVER, thrust_max=None, thrust_min=None,
                    moment_max=None) -> dict:
    """The inner set proved by an LDI certificate of :mod:`.roa` (its multipliers ``tau`` and
    box ``box``): its numpy re-check (:func:`.roa.recheck`) on the fresh interval LDI of the box,
    with {e^T (P / level) e <= 1} inside the box, plus the model's assumptions on the box.

    Parameters
    ----------
    P : (8, 8) array
        V = e^T P e.
    level : float
        The inner level.
    rate : float
        Decay rate lambda [1/s] (V-dot <= -2 lambda V).
    tau : sequence of arrays
        The LDI certificate's multipliers.
    box : (8,) array
        Its box half-widths.
    vehicle : Vehicle
        The plant and controller model.
    gains : Gains
        The cascade's gains.
    split : str
        ``"paper"`` or ``"mass_weighted"`` tier-3 law.
    ref : Nominal
        The nominal (default ``HOVER``).
    thrust_max, thrust_min : float, optional
        Thrust limits [N] the model's assumptions must respect.
    moment_max : float, optional
        Moment limit [N m].

    Returns
    -------
    dict
        ``ok``, ``margin`` (and ``kind``, ``level``, ``box``; ``why`` on failure).
    """
    from . import roa

    b = np.asarray(box, float)
    Pz = (np.asarray(P, float) / level) * b[None, :] * b[:, None]
    try:
        ldi_z = roa.scale_ldi(roa.interval_jacobian(b, vehicle, gains, split, ref), b)
    except (ZeroDivisionError, ValueError) as exc:
        return {"ok": False, "why": str(exc), "margin": -np.inf}
    chk = roa.recheck(Pz, [np.asarray(t, float) for t in tau], ldi_z, rate, np.ones(8), np.zeros((1, 8)), 1.0)
    assume = roa.box_assumptions(b, vehicle, gains, thrust_max=thrust_max, thrust_min=thrust_min,
                                 moment_max=moment_max, split=split, ref=ref)
    return {"ok": bool(chk["ok"] and assume["ok"]), "margin": chk["lmi_margin"], "kind": "ldi",
            "level": float(level), "box": b.tolist()}


def _inner_proved(P, c_in, rate, vehicle, gains, *, inner_tau=None, inner_box=None, inner_cert=None, T=None,
                  **kw) -> dict:
    """The inner set {e^T P e <= c_in} proved, one way for the search and the re-check: inside a
    nested proof's set, certified at a rate no lower (:func:`nested_check`; the re-check has
    re-checked that proof whole first), else by the LDI's multipliers (:func:`inner_check_ldi`),
    else by :func:`inner_check`. The record has ``why`` when it is not ok."""
    if inner_cert is not None:
        if not (inner_cert.certified and inner_cert.rate >= rate):
            return {"ok": False, "margin": -np.inf,
                    "why": "its nested inner proof is not certified at this rate"}
        rec = nested_check(P, c_in, inner_cert.P, inner_cert.level)
        return rec if rec["ok"] else {**rec, "why": "the inner set is not inside its nested proof's set"}
    if not c_in > 0:
        rec = {"ok": False, "margin": -np.inf}
    elif inner_tau is not None:
        rec = inner_check_ldi(P, c_in, rate, inner_tau, inner_box, vehicle, gains, **kw)
    else:
        rec = inner_check(P, c_in, rate, vehicle, gains, T=T, **kw)
    return rec if rec["ok"] else {**rec, "why": "the inner set is not proved: the interval LDI with this P fails "
                                                "(the linearisation does not decay at the rate in V's metric)"}


def nested_level(P: np.ndarray, P1: np.ndarray, level1: float) -> float:
    """The inner level of a nested proof: the largest c such that {e^T P e <= c} lies inside
    {e^T P_1 e <= level_1}, c = 1 / lambda_max(L^-1 (P_1 / level_1) L^-T) with P = L L^T, times
    ``NEST_SAFETY`` (or its 10th, ..., 10^5th power, the first that :func:`nested_check` accepts:
    its margin is relative to the norms, so an ill-conditioned P needs more room).

    Parameters
    ----------
    P : (8, 8) array
        The outer proof's V = e^T P e (positive definite).
    P1 : (8, 8) array
        The inner proof's V_1 = e^T P_1 e.
    level1 : float
        The inner proof's certified level.

    Returns
    -------
    float
        c, to be proved by :func:`nested_check`.
    """
    Li = np.linalg.inv(np.linalg.cholesky(P))
    M = Li @ (np.asarray(P1, float) / level1) @ Li.T
    c = 1.0 / float(np.linalg.eigvalsh(0.5 * (M + M.T)).max())
    # the check's margin is relative to the norms, so an ill-conditioned P needs more room
    for k in range(6):
        if nested_check(P, c * NEST_SAFETY ** (10 ** k), P1, level1)["ok"]:
            break
    return float(c * NEST_SAFETY ** (10 ** k))


def nested_check(P: np.ndarray, level: float, P1: np.ndarray, level1: float) -> dict:
    """Whether {e^T P e <= level} lies inside {e^T P_1 e <= level_1}: it does iff
    P / level - P_1 / level_1 >= 0, checked as its smallest eigenvalue >= ``NEST_MARGIN`` x
    (|P| / level + |P_1| / level_1) (spectral norms). The rounding of forming the difference
    (entrywise 3u of that scale) and of the symmetric eigensolver (backward stable, p(8) u of
    it) stays below 1e-13 of the scale, so a margin of 1e-9 makes the float test a proof.

    Parameters
    ----------
    P, P1 : (8, 8) arrays
        The two quadratic forms.
    level, level1 : float
        Their levels.

    Returns
    -------
    dict
        ``ok`` and ``margin`` (the smallest eigenvalue over the scale).
    """
    P, P1 = np.asarray(P, float), np.asarray(P1, float)
    if not (level > 0.0 and level1 > 0.0 and P.shape == P1.shape == (8, 8)
            and np.all(np.isfinite(P)) and np.all(np.isfinite(P1))):
        return {"ok": False, "margin": -np.inf}
    M = P / level - P1 / level1
    scale = float(np.linalg.norm(P, 2) / level + np.linalg.norm(P1, 2) / level1)
    margin = float(np.linalg.eigvalsh(0.5 * (M + M.T)).min()) / scale
    return {"ok": bool(margin >= NEST_MARGIN), "margin": margin, "kind": "nested"}


def inner_level(P: np.ndarray, rate: float, vehicle: Vehicle, gains: Gains, **kw) -> float:
    """Largest level (bisection on a log scale) that :func:`inner_check` proves; 0 if none.

    Parameters
    ----------
    P : (8, 8) array
        V = e^T P e.
    rate : float
        Decay rate lambda [1/s] (V-dot <= -2 lambda V).
    vehicle : Vehicle
        The plant and controller model.
    gains : Gains
        The cascade's gains.
    **kw
        ``split``, ``ref`` and the limits, as :func:`inner_check`.

    Returns
    -------
    float
        The level (0 when not even a tiny set is proved).
    """
    scale = 1.0 / float(np.max(np.diag(np.linalg.inv(P))))   # level whose set has a unit box
    lo, hi = 1e-16 * scale, 1e-16 * scale
    if not inner_check(P, lo, rate, vehicle, gains, **kw)["ok"]:
        return 0.0
    while inner_check(P, hi * 16.0, rate, vehicle, gains, **kw)["ok"] and hi < 1e6 * scale:
        hi *= 16.0
    lo, hi = hi, hi * 16.0
    for _ in range(12):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if inner_check(P, mid, rate, vehicle, gains, **kw)["ok"] else (lo, mid)
    return float(lo)


def certify_shell(P: np.ndarray, level: float, rate: float, vehicle: Vehicle, gains: Gains, *,
                  split: str, thrust_max=None, thrust_min=None, moment_max=None, ref: Nominal = HOVER,
                  inner: float | None = None, inner_tau=None, inner_box=None, budget: float = 180.0,
                  max_cells: int = 1_000_000, workers: int = 1, progress=None, layers=None,
                  work: Work | None = None, mirror: bool = True, inner_cert=None) -> ShellCertificate:
    """Branch and bound of the module docstring on the shell {inner <= V <= level}.

    Parameters
    ----------
    P : (8, 8) array
        V = e^T P e (state order of :data:`.roa.STATE_NAMES`).
    level : float
        The largest outer level to try; the certified level is at most this.
    rate : float
        Decay rate lambda [1/s] (V-dot <= -2 lambda V).
    vehicle : Vehicle
        The plant and controller model.
    gains : Gains
        The cascade's gains.
    split : str
        ``"paper"`` or ``"mass_weighted"`` tier-3 law.
    thrust_max, thrust_min : float, optional
        Thrust limits [N] the model's assumptions must respect.
    moment_max : float, optional
        Moment limit [N m].
    ref : Nominal
        The nominal (default ``HOVER``).
    inner : float, optional
        The inner level, proved by :func:`inner_check`; by default the largest one it proves.
        With ``inner_tau`` and ``inner_box`` (an LDI certificate of :mod:`.roa` for this P, whose
        set is {e^T P e <= inner}) it is proved by that certificate's re-check instead.
    inner_tau, inner_box : optional
        The LDI certificate's multipliers and box.
    budget : float
        Budget [s] of the search, as work (:meth:`Work.of`: ``CELLS_PER_SECOND`` cells a second,
        so the level is the same on any machine); what is undecided when it runs out lowers
        the level.
    max_cells : int
        Largest number of active cells per round (memory); beyond it the level is lowered.
    workers : int
        Processes evaluating the cells (1: in this process).
    progress : callable, optional
        ``progress(stage, fraction)`` (e.g. :class:`.output.ProgressBar`), called as the search
        goes with the fraction of the budget spent.
    layers : sequence of float, optional
        Intermediate levels (below ``level``): the shell is proved layer by layer, each a tree of
        its own, so that a budget that runs out keeps every layer proved so far.
    work : Work, optional
        The budget shared with other searches (:func:`search_levels`); default
        ``Work.of(budget, workers)``.
    mirror : bool
        Use the x-reflection (:func:`mirror_matrix`) where it applies: at hover, with P's
        entries coupling flipped and kept coordinates at most ``MIRROR_REL_TOL`` of P's largest
        (they are then set to 0, and the certificate's P is that one). Only the half z_j >= 0 of
        the shell is then covered by cells, for a flipped coordinate j of z; the other half is its
        reflection (default True; it halves the cells).
    inner_cert : ShellCertificate, optional
        A certified proof (for another P_1, at a rate >= ``rate``) whose set contains the inner
        set: a nested proof (:func:`nested_check`). ``inner`` is then by default the largest
        level it contains (:func:`nested_level`); ``inner_tau`` is not used.

    Returns
    -------
    ShellCertificate
        Certified at the largest level proved (and re-checked), or why not.
    """
    t0 = time.perf_counter()
    work = Work.of(budget, workers) if work is None else work
    P = 0.5 * (np.asarray(P, float) + np.asarray(P, float).T)
    kw = dict(split=split, ref=ref, thrust_max=thrust_max, thrust_min=thrust_min, moment_max=moment_max)
    A = hover_state_matrix(vehicle, gains, split)
    odd, even = list(MIRROR_ODD), list(MIRROR_EVEN)
    mirror = bool(mirror and ref.is_hover and np.all(A[np.ix_(odd, even)] == 0.0) and np.all(A[np.ix_(even, odd)] == 0.0)
                  and np.max(np.abs(P[np.ix_(odd, even)])) <= MIRROR_REL_TOL * np.max(np.abs(P)))
    if mirror:      # an SDP's P couples them by rounding only
        P = P.copy()
        P[np.ix_(odd, even)] = 0.0
        P[np.ix_(even, odd)] = 0.0
    if np.linalg.eigvalsh(P).min() <= 0.0:
        return ShellCertificate("not_certified", P=P, rate=rate, detail="P is not positive definite")
    if inner_cert is not None:      # nested: the inner set inside another proof's set
        c_in = nested_level(P, inner_cert.P, inner_cert.level) if inner is None else float(inner)
        inner_tau = inner_box = None
    else:
        c_in = inner_level(P, rate, vehicle, gains, **kw) if inner is None else float(inner)
    inner_rec = _inner_proved(P, c_in, rate, vehicle, gains, inner_tau=inner_tau, inner_box=inner_box,
                              inner_cert=inner_cert, **kw)
    if not inner_rec["ok"]:
        return ShellCertificate("not_certified", P=P, rate=rate, proof_time=time.perf_counter() - t0,
                                detail=f"no inner set: {inner_rec['why']}")
    coords = shell_coordinates(P, A, rate, mirror=mirror)
    mirror_axis = _mirror_axis(coords["T"]) if mirror else None
    delta = coords["delta"]
    tops = sorted({float(c) for c in (layers or ()) if c_in < c < level} | {float(level)})
    pool = process_pool(workers)
    counts = {"proved": 0, "split": 0, "undecided": 0, "dropped": 0}
    done, lo, why = [], c_in, ""
    tick = None if progress is None else (lambda: progress("roa: shell proof", work.fraction()))
    try:
        for hi in tops:
            a2, b2 = lo / (1.0 + delta), hi / (1.0 - delta)
            cur, dec, cnt, why = _prove_layer(a2, b2, coords, vehicle, gains, kw, work, max_cells, pool, tick,
                                              mirror_axis)
            for k in counts:
                counts[k] += cnt[k]
            reached = hi if cur >= b2 else cur * (1.0 - delta) * LEVEL_SAFETY
            if reached > lo:
                done.append((lo, reached, _root(b2), tuple(_replay(a2, reached / (1.0 - delta), dec, _root(b2),
                                                                   mirror_axis))))
                lo = reached
            if reached < hi:
                break
    finally:
        if pool is not None:
            pool.shutdown()
    reached = lo
    elapsed = time.perf_counter() - t0
    if reached <= c_in:
        return ShellCertificate("not_certified", P=P, level=c_in, inner_level=c_in, rate=rate, T=coords["T"],
                                cells=counts, proof_time=elapsed,
                                detail=f"the shell proof reached no level beyond the inner set ({why})")
    detail = (f"V-dot bounded by branch and bound on the shell {c_in:.4g} <= V <= {reached:.4g} "
              f"({len(done)} layer{'s' if len(done) > 1 else ''}, {counts['proved']} cells proved, {counts['split']} splits")
    detail += f"; level lowered: {why})" if reached < level and why else ")"
    if work.capped:
        detail += (f"; stopped by the wall-clock cap ({WALL_CAP:g} x the budget) before its work budget "
                   f"was spent, so this level depends on the machine's speed")
    return ShellCertificate("certified", P=P, level=float(reached), inner_level=float(c_in), rate=float(rate),
                            T=coords["T"], cells=counts, rounds=(), root=float(done[-1][2]), layers=tuple(done),
                            inner_tau=None if inner_tau is None else tuple(np.asarray(t, float) for t in inner_tau),
                            inner_box=None if inner_box is None else np.asarray(inner_box, float),
                            margins={"delta": delta, "eta": coords["eta"], "q_min": float(coords["q"].min()),
                                     **({} if mirror_axis is None else {"mirror_axis": mirror_axis}),
                                     "inner_margin": inner_rec["margin"]},
                            proof_time=elapsed, detail=detail, inner_cert=inner_cert)


def recheck(cert: ShellCertificate, vehicle: Vehicle, gains: Gains, *, split: str, ref: Nominal = HOVER,
            thrust_max=None, thrust_min=None, moment_max=None, P: np.ndarray | None = None,
            level: float | None = None, workers: int = 1) -> dict:
    """Re-verify a shell proof independently of the search that produced it.

    The inner set is re-proved (:func:`inner_check`; for a nested proof, its inner proof is
    re-checked whole and the containment verified, :func:`nested_check`); the coordinates'
    margins are recomputed from P and the stored T; the dyadic tree is replayed from the stored per-round decisions
    with the shell recomputed from the levels (so every point of the shell lies in a cell the
    proof claims; a proof that claims the reflection, ``margins["mirror_axis"]``, covers the
    half z_j >= 0 and the symmetry is verified exactly first), and every claimed cell is
    re-evaluated with fresh enclosures (while the trees are replayed). ``P`` and
    ``level`` override the certificate's (to test that a wrong claim is rejected); ``workers``
    processes evaluate the cells. The axis segments (``cert.axis_sets``) are proved again from
    their stored tube radii (:meth:`.segment.AxisSegment.recheck`), into the set re-checked here.
    ``ok`` only if everything holds.

    Parameters
    ----------
    cert : ShellCertificate
        The proof.
    vehicle : Vehicle
        The plant and controller model.
    gains : Gains
        The cascade's gains.
    split : str
        ``"paper"`` or ``"mass_weighted"`` tier-3 law.
    ref : Nominal
        The nominal (default ``HOVER``).
    thrust_max, thrust_min : float, optional
        Thrust limits [N] the model's assumptions must respect.
    moment_max : float, optional
        Moment limit [N m].
    P : (8, 8) array, optional
        Overrides ``cert.P``.
    level : float, optional
        Overrides ``cert.level``.
    workers : int
        Processes evaluating the cells (default 1).

    Returns
    -------
    dict
        ``ok``, ``why`` (when not ok) and the counts and times of the re-check.
    """
    pool = process_pool(workers)
    try:
        t0 = time.perf_counter()
        # the axis segments, each into the set re-checked below (the claimed P and level); first,
        # on their own: overlapping their serial part with the cells' workers cost more than it saved
        Ps = cert.P if P is None else 0.5 * (np.asarray(P, float) + np.asarray(P, float).T)
        ls = cert.level if level is None else float(level)
        boxes, seg_why = 0, ""
        for a in cert.axis_sets:
            rec = a.recheck(Ps, ls, vehicle, gains, pool=pool, split=split, ref=ref, thrust_max=thrust_max,
                            thrust_min=thrust_min, moment_max=moment_max)
            boxes += rec.get("boxes", 0)
            if not rec["ok"]:
                seg_why = (f"its axis segment on axis {a.axis} (|e| <= {a.extent:.4g}) fails the re-check "
                           f"({rec['why']})")
                break
        claims = _Claims(vehicle, gains, dict(split=split, ref=ref, thrust_max=thrust_max, thrust_min=thrust_min,
                                              moment_max=moment_max), pool)
        out = _recheck(cert, vehicle, gains, split, ref, thrust_max, thrust_min, moment_max, P, level, claims)
        if not out["ok"]:
            return out
        failed = claims.failed()
        if failed[0]:
            return {"ok": False, "why": f"{failed[0]} claimed cells fail the fresh enclosure"}
        if any(failed.values()):
            return {"ok": False, "why": f"its nested inner proof fails the re-check ({sum(failed.values())} claimed "
                                        f"cells fail the fresh enclosure)"}
        if seg_why:
            return {"ok": False, "why": seg_why}
        out.update(cells=sum(claims.count.values()), segment_boxes=int(boxes), time=time.perf_counter() - t0)
        return out
    finally:
        if pool is not None:
            pool.shutdown()


def process_pool(workers: int):
    """A fork pool of ``workers`` processes for the cells (and :mod:`.segment`'s boxes).

    Parameters
    ----------
    workers : int
        Processes.

    Returns
    -------
    ProcessPoolExecutor or None
        None with one worker, or inside a daemonic process (which may not start children).
    """
    import multiprocessing as mp

    # a daemonic process (a Dask worker by default) may not start children: cells in-process
    if workers <= 1 or mp.current_process().daemon:
        return None
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(workers, mp_context=mp.get_context("fork"))


def _recheck(cert, vehicle, gains, split, ref, thrust_max, thrust_min, moment_max, P, level, claims, depth=0) -> dict:
    """The structure of the proof (inner set, coordinates, reflection, the replayed trees); its
    claimed cells go to ``claims`` (key ``depth``), whose evaluation :func:`recheck` awaits."""
    P = cert.P if P is None else 0.5 * (np.asarray(P, float) + np.asarray(P, float).T)
    level = cert.level if level is None else float(level)
    kw = dict(split=split, ref=ref, thrust_max=thrust_max, thrust_min=thrust_min, moment_max=moment_max)
    out = {"ok": False, "why": ""}
    if cert.inner_cert is not None:
        # a nested proof: its inner set inside a proof of its own, re-checked first, whole
        sub = cert.inner_cert
        if depth >= NEST_DEPTH:
            out["why"] = f"the proof nests more than {NEST_DEPTH} proofs"
            return out
        sub_chk = _recheck(sub, vehicle, gains, split, ref, thrust_max, thrust_min, moment_max, None, None, claims,
                           depth + 1)
        if not sub_chk["ok"]:
            out["why"] = f"its nested inner proof fails the re-check ({sub_chk['why']})"
            return out
    inner_rec = _inner_proved(P, cert.inner_level, cert.rate, vehicle, gains, inner_tau=cert.inner_tau,
                              inner_box=cert.inner_box, inner_cert=cert.inner_cert, T=cert.T, **kw)
    if not inner_rec["ok"]:
        out["why"] = inner_rec["why"]
        return out
    A = hover_state_matrix(vehicle, gains, split)
    coords = shell_coordinates(P, A, cert.rate, T=cert.T)
    delta = coords["delta"]
    # the reflection claim (certify_shell's mirror): hover, S P S = P and S A S = A exactly, and
    # the claimed axis an odd column of T (every column odd or even with exact zeros)
    mirror_axis = cert.margins.get("mirror_axis")
    if mirror_axis is not None:
        odd, even = list(MIRROR_ODD), list(MIRROR_EVEN)
        if not (ref.is_hover and _mirror_invariant(P) and np.all(A[np.ix_(odd, even)] == 0.0)
                and np.all(A[np.ix_(even, odd)] == 0.0)):
            out["why"] = ("the reflection symmetry claimed by the proof does not hold (P or A couples flipped and "
                          "kept coordinates, or the reference is not hover)")
            return out
        mirror_axis = int(mirror_axis)
        odd_cols = np.all(np.asarray(cert.T)[even, :] == 0.0, axis=0)
        even_cols = np.all(np.asarray(cert.T)[odd, :] == 0.0, axis=0)
        if not (0 <= mirror_axis < 8 and np.all(odd_cols | even_cols) and odd_cols[mirror_axis]):
            out["why"] = "the proof's reflection axis is not a flipped coordinate of T"
            return out
    if not delta < 0.5:
        out["why"] = "T does not map the unit ball onto V's sets (delta >= 0.5)"
        return out
    tree = cert.tree()
    if not tree:
        out["why"] = "the proof has no cell tree"
        return out
    # the layers must chain from the inner level to the claimed level (the last layer is
    # replayed up to the claimed level, whatever it stored)
    if tree[0][0] != cert.inner_level or any(tree[k + 1][0] != tree[k][1] for k in range(len(tree) - 1)):
        out["why"] = "the layers of the proof do not chain from the inner level"
        return out
    # replay every layer's tree; the claimed cells are evaluated as they come (see _Claims)
    for k, (lo, hi, R, rounds) in enumerate(tree):
        hi = level if k == len(tree) - 1 else hi
        if not hi > lo:
            out["why"] = "a layer of the proof is empty or reversed"
            return out
        a2, b2 = lo / (1.0 + delta), hi / (1.0 - delta)
        R = float(R)
        if not R * R >= b2:
            out["why"] = "the root box of the cell tree does not contain the shell of the claimed level"
            return out
        z0, r = np.zeros((1, 8)), np.full((1, 8), R)
        for prov, axes in rounds:
            keep, _ = _meets(z0, r, a2, b2)
            keep &= _mirror_keep(z0, r, mirror_axis)
            z0, r = z0[keep], r[keep]
            if len(z0) != len(prov) or int((~prov).sum()) != len(axes):
                out["why"] = "the cell tree does not match the shell of the claimed level"
                return out
            claims.add(depth, coords, z0[prov], r[prov])
            z0, r = _split(z0[~prov], r[~prov], axes.astype(int))
        keep, _ = _meets(z0, r, a2, b2)
        keep &= _mirror_keep(z0, r, mirror_axis)
        if keep.any():
            out["why"] = f"{int(keep.sum())} cells of the shell are not covered by the proof"
            return out
    out.update(ok=True, delta=delta, eta=coords["eta"], inner_margin=inner_rec["margin"])
    return out


def ldi_inner(P: np.ndarray, rate: float, vehicle: Vehicle, gains: Gains, *, steps: int = 14, **kw) -> dict | None:
    """The largest inner level (bisection on a log scale) on which the interval LDI of
    :mod:`.roa` proves V-dot <= -2 rate V for this fixed P: an SDP in the multipliers tau only,
    re-checked by :func:`inner_check_ldi`. Returns {level, tau, box} or None.

    Parameters
    ----------
    P : (8, 8) array
        V = e^T P e.
    rate : float
        Decay rate lambda [1/s] (V-dot <= -2 lambda V).
    vehicle : Vehicle
        The plant and controller model.
    gains : Gains
        The cascade's gains.
    steps : int
        Bisection steps (default 14).
    **kw
        ``split``, ``ref`` and the limits.

    Returns
    -------
    dict or None
        ``level``, ``tau``, ``box`` of the largest proved level; None when none is.
    """
    import cvxpy as cp
    from . import roa

    P = 0.5 * (P + P.T)
    rows = list(roa.UNCERTAIN_ROWS)
    E = np.eye(8)[:, rows]

    def attempt(level):
        b = np.sqrt(level * np.diag(np.linalg.inv(P))) * (1.0 + 1e-6)
        if not roa.box_assumptions(b, vehicle, gains, **kw)["ok"]:
            return None
        try:
            ldi_z = roa.scale_ldi(roa.interval_jacobian(b, vehicle, gains, kw["split"],
                                                        kw.get("ref", HOVER)), b)
        except (ZeroDivisionError, ValueError):
            return None
        Pz = (P / level) * b[None, :] * b[:, None]
        taus, cons = [], []
        for Ac, R in ldi_z:
            tau = cp.Variable(len(rows), nonneg=True)
            rho = R.sum(axis=1)
            S = Ac.T @ Pz + Pz @ Ac + 2.0 * rate * Pz
            D = sum(tau[k] * np.diag(rho[i] * R[i]) for k, i in enumerate(rows))
            M = cp.bmat([[S + D, Pz @ E], [E.T @ Pz, -cp.diag(tau)]])
            scale = float(np.linalg.norm(S, 2))
            cons += [0.5 * (M + M.T) << -1e-6 * scale * np.eye(8 + len(rows)), tau >= 1e-9]
            taus.append(tau)
        prob = cp.Problem(cp.Minimize(0), cons)
        try:
            prob.solve(solver=cp.CLARABEL, **CLARABEL_SETTINGS)
        except cp.error.SolverError:
            return None
        if prob.status not in ("optimal", "optimal_inaccurate"):
            return None
        tau = [t.value.copy() for t in taus]
        chk = inner_check_ldi(P, level, rate, tau, b, vehicle, gains, **kw)
        return {"level": float(level), "tau": tau, "box": b} if chk["ok"] else None

    scale = 1.0 / float(np.max(np.diag(np.linalg.inv(P))))   # the level whose set has unit bounding box
    lo, hi = 1e-10 * scale, 1e-10 * scale
    best = attempt(lo)
    if best is None:
        return None
    while hi < scale:
        r = attempt(hi * 10.0)
        if r is None:
            break
        best, hi = r, hi * 10.0
    lo, hi = hi, hi * 10.0
    for _ in range(steps - 0):
        if hi / lo < 1.05:
            break
        mid = np.sqrt(lo * hi)
        r = attempt(mid)
        if r is None:
            hi = mid
        else:
            best, lo = r, mid
    return best


def search_levels(P: np.ndarray, levels, rate: float, vehicle: Vehicle, gains: Gains, *, budget: float = 180.0,
                  progress=None, layered: bool = False, attempts: list | None = None, **kw) -> ShellCertificate:
    """Shell proofs for increasing target ``levels`` while the budget lasts: the best certified
    one (the largest level), else the last attempt. Each attempt gets the budget that is left.
    ``progress(stage, fraction)``: the fraction of the whole budget spent.

    Parameters
    ----------
    P : (8, 8) array
        V = e^T P e.
    levels : iterable of float
        Target outer levels (tried in increasing order).
    rate : float
        Decay rate lambda [1/s] (V-dot <= -2 lambda V).
    vehicle : Vehicle
        The plant and controller model.
    gains : Gains
        The cascade's gains.
    budget : float
        Total budget [s] (default 180), as work shared by the attempts (:meth:`Work.of`).
    progress : callable, optional
        ``progress(stage, fraction)``, the fraction of the whole budget spent.
    layered : bool
        One proof layer by layer up the targets (:func:`certify_shell`'s ``layers``) instead of
        one tree per target, restarted (default False).
    attempts : list, optional
        Receives every certified attempt (one tree per target), in increasing order.
    **kw
        Options of :func:`certify_shell` (``split``, ``thrust_max``, ``inner_tau``, ``inner_cert``,
        ...); ``work``, a :class:`Work` to spend instead of ``budget``'s.

    Returns
    -------
    ShellCertificate
        The best certified attempt, else the last one (not certified when the budget allowed
        none); ``proof_time`` is the whole search.
    """
    t0 = time.perf_counter()
    work = kw.pop("work", None) or Work.of(budget, kw.get("workers", 1))      # one budget of cells for every attempt
    kw.update(progress=progress, work=work)
    best, last = None, None
    levels = sorted(levels)
    if layered and levels:
        # one proof, layer by layer up the targets: a budget that runs out keeps every layer
        # proved so far (and the last one's proved part). Measured on fail-mass-error.yaml's
        # gains in 180 s: 0.35 x the 0.1 box in 4 layers (542k cells) against 0.40 x (337k cells)
        # for one tree per target, restarted, so it is not the default
        cert = certify_shell(P, levels[-1], rate, vehicle, gains, budget=budget, layers=levels[:-1], **kw)
        import dataclasses

        return dataclasses.replace(cert, proof_time=time.perf_counter() - t0)
    for c in levels:
        if work.out():
            break
        cert = certify_shell(P, c, rate, vehicle, gains, **kw)
        last = cert
        if cert.certified and attempts is not None:
            attempts.append(cert)
        if cert.certified and (best is None or cert.level > best.level):
            best = cert
        if not cert.certified or cert.level < c:
            break
    out = best or last
    if out is None:     # no budget for a single attempt
        return ShellCertificate("not_certified", P=P, level=1.0, inner_level=1.0, rate=rate,
                                detail=f"no attempt: the budget ({budget:g} s) ran out before the first target")
    import dataclasses

    return dataclasses.replace(out, proof_time=time.perf_counter() - t0)


#: target factors of the required region tried by :func:`certify_region` (increasing)
REGION_FACTORS = (0.05, 0.07, 0.1, 0.125, 0.15, 0.175, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6, 0.7, 0.85, 1.0)


def certify_region(ldi, region, rate: float, vehicle: Vehicle, gains: Gains, *, split: str,
                   thrust_max=None, thrust_min=None, moment_max=None, ref: Nominal = HOVER, budget: float = 180.0,
                   workers: int = 2, factors=REGION_FACTORS, progress=None, nest: bool = True,
                   work: Work | None = None, segment_axes=None) -> ShellCertificate:
    """The shell certificate grown from an LDI certificate of :mod:`.roa` (``ldi``, certified):
    its P, its set {e^T P e <= 1} as the inner set (re-checked with its multipliers), and target
    levels at which ``factors`` x ``region`` (a :class:`slung_ctrl.params.Region`) fits, tried in
    increasing order within ``budget`` seconds. Only targets beyond the LDI's own are tried.

    With ``nest``, that first proof gets ``NEST_SHARE`` of the budget's work, and the rest goes
    to a nested proof: a P_2 chosen for the larger set on samples of the true closed loop
    (:func:`shape_nested`), whose shell starts inside the first proof's set (:func:`nested_check`).
    The LDI's P is the best P for the LDI's small box, not for a large set: on
    hummingbird-certified.yaml's gains its sampled reach is 0.57 x the 0.1 box, P_2's 0.81 x.
    The certificate with the larger region factor is returned.

    With the work that is left, axis segments (:func:`.segment.certify_segments`) extend the
    certified region along ``segment_axes`` beyond the set (at hover): the region is then the
    union of the set and its segments (``axis_sets``; on hummingbird-certified.yaml's gains the
    load angle's extent goes from 0.076 to 0.103 rad in 15 s). When the work is out, none.

    Parameters
    ----------
    ldi : RoaCertificate
        A certified LDI certificate.
    region : Region
        The required region.
    rate : float
        Decay rate lambda [1/s] (V-dot <= -2 lambda V).
    vehicle : Vehicle
        The plant and controller model.
    gains : Gains
        The cascade's gains.
    split : str
        ``"paper"`` or ``"mass_weighted"`` tier-3 law.
    thrust_max, thrust_min : float, optional
        Thrust limits [N] the model's assumptions must respect.
    moment_max : float, optional
        Moment limit [N m].
    ref : Nominal
        The nominal (default ``HOVER``).
    budget : float
        Budget [s] (default 180), as work (:meth:`Work.of`).
    workers : int
        Processes evaluating the cells (default 2).
    factors : sequence of float
        Region scale factors to target (default ``REGION_FACTORS``).
    progress : callable, optional
        ``progress(stage, fraction)``, passed to :func:`search_levels`.
    nest : bool
        Try a nested proof with a P chosen for the larger set (default True).
    work : Work, optional
        The cells to spend (default ``Work.of(budget, workers)``).
    segment_axes : iterable of int, optional
        The axes of the segments (default :data:`.segment.SEGMENT_AXES`; ``()``: none).

    Returns
    -------
    ShellCertificate
        From :func:`search_levels`, or not certified when the LDI already covers every target.
    """
    import dataclasses

    from .segment import SEGMENT_AXES, certify_segments

    t0 = time.perf_counter()
    work = Work.of(budget, workers) if work is None else work
    cert = _certify_main(ldi, region, rate, vehicle, gains, split=split, thrust_max=thrust_max,
                         thrust_min=thrust_min, moment_max=moment_max, ref=ref, budget=budget, workers=workers,
                         factors=factors, progress=progress, nest=nest, work=work)
    axes = SEGMENT_AXES if segment_axes is None else tuple(segment_axes)
    if not (cert.certified and axes and ref.is_hover) or work.out():
        return cert
    if progress is not None:
        progress("roa: axis segments", work.fraction())
    segs = certify_segments(cert, axes, vehicle, gains, split=split, ref=ref, thrust_max=thrust_max,
                            thrust_min=thrust_min, moment_max=moment_max, work=work, workers=workers)
    if not segs:
        return cert
    names = ("e_x", "e_z", "e_L", "e_Q", "edot_x", "edot_z", "edot_L", "edot_Q")
    return dataclasses.replace(cert, axis_sets=segs, proof_time=time.perf_counter() - t0,
                               detail=cert.detail + "; axis segments " + ", ".join(
                                   f"{names[a.axis]} to {a.extent:.4g} ({a.pieces * 2} pieces)" for a in segs))


def _certify_main(ldi, region, rate: float, vehicle: Vehicle, gains: Gains, *, split: str,
                  thrust_max=None, thrust_min=None, moment_max=None, ref: Nominal = HOVER, budget: float = 180.0,
                  workers: int = 2, factors=REGION_FACTORS, progress=None, nest: bool = True,
                  work: Work | None = None) -> ShellCertificate:
    """:func:`certify_region` without the axis segments (its parameters, result and search)."""
    import dataclasses

    from . import roa

    t0 = time.perf_counter()
    vert = roa.region_vertices(region)
    vmax = vertex_level(ldi.P, vert)
    levels = [f * f * vmax for f in factors if f * f * vmax > 1.0]
    if not levels:
        return ShellCertificate("not_certified", P=ldi.P, level=1.0, inner_level=1.0, rate=rate,
                                detail="the LDI certificate already covers every target")
    lim = dict(split=split, thrust_max=thrust_max, thrust_min=thrust_min, moment_max=moment_max, ref=ref)
    work = Work.of(budget, workers) if work is None else work
    first = Work(int(work.cells * (NEST_SHARE if nest else 1.0)), work.deadline)
    tried = []
    cert = search_levels(ldi.P, levels, rate, vehicle, gains, budget=budget, inner=1.0, inner_tau=ldi.tau,
                         inner_box=ldi.box_halfwidths, workers=workers, progress=progress, work=first, attempts=tried,
                         **lim)
    work.used += first.used
    work.capped = first.capped
    t1 = cert.region_factor(vert) if cert.certified else 0.0
    rest = sorted(f for f in factors if f > t1 * (1.0 + 1e-9))
    if not (nest and cert.certified and rest and not work.out()):
        return cert
    # the nested shell starts inside the smallest first proof that reaches NEST_FROM x the best:
    # its cells are the fewest to re-check, and the nested shell's extra thickness near its inner
    # set costs few cells (the linear decay dominates there)
    inner = min((a for a in tried if a.region_factor(vert) >= NEST_FROM * t1), key=lambda a: a.level)
    target = max(rest[0], min(rest[-1], NEST_STRETCH * t1))      # at least the next target
    shaped = shape_nested(inner, vert, target, rate, vehicle, gains, **lim)
    reach1 = sampled_factor(ldi.P, vert, rate, vehicle, gains, split=split, ref=ref, thrust_max=thrust_max)
    second = Work(work.cells - work.used, work.deadline)
    if shaped is not None and shaped[1] >= NEST_GAIN * reach1:
        P2 = shaped[0]
        vmax2 = vertex_level(P2, vert)
        cert2 = search_levels(P2, [f * f * vmax2 for f in rest if f <= target * (1.0 + 1e-9)], rate, vehicle, gains,
                              budget=budget, inner_cert=inner, workers=workers, progress=progress, work=second, **lim)
        why = "the nested proof reached no more"
    else:   # no P better for the large set than the LDI's: its search goes on with the rest
        cert2 = search_levels(ldi.P, [f * f * vmax for f in rest], rate, vehicle, gains, budget=budget, inner=1.0,
                              inner_tau=ldi.tau, inner_box=ldi.box_halfwidths, workers=workers, progress=progress,
                              work=second, **lim)
        why = (f"no nested P: its sampled reach {0.0 if shaped is None else shaped[1]:.3g} is not {NEST_GAIN:g} x "
               f"the LDI P's {reach1:.3g}; the LDI P's search went on and reached no more")
    work.used += second.used
    work.capped = first.capped or second.capped
    elapsed = time.perf_counter() - t0
    if cert2.certified and cert2.region_factor(vert) > t1:
        return dataclasses.replace(cert2, proof_time=elapsed)
    return dataclasses.replace(cert, proof_time=elapsed, detail=f"{cert.detail}; {why} ({cert2.detail})")


def region_fields(cert: ShellCertificate, region) -> dict:
    """The gate's ``region`` record fields of a shell certificate (P, level, rate, box and the
    shell's own: method, inner_level, cells, proof_time), for :func:`.checks.roa_checks_from`.
    A nested proof adds ``nested``: the first proof whose set contains the inner set (its P,
    level, region factor and cells); ``cells`` then counts both proofs' cells. ``axis_extent`` is
    the set's {e^T P e <= level} (each axis alone); with axis segments (``axis_sets``, one record
    per segment: axis name, extent, the set's own extent there, pieces, steps, entry time, boxes,
    proof time) ``union_axis_extent`` is the certified region's, the set's or a segment's where
    larger (what the probes and the conservatism start from).

    Parameters
    ----------
    cert : ShellCertificate
        The shell certificate.
    region : Region
        The required region.

    Returns
    -------
    dict
        ``method``, ``P``, ``level``, ``inner_level``, ``rate``, ``region_factor``, ``box``,
        ``cells``, ``proof_time``, ``axis_extent``, ``projection_extent``, ``detail``, ``nested``
        (None without a nested proof), ``axis_sets`` (a list) and ``union_axis_extent`` (None
        without segments).
    """
    from . import roa

    vert = roa.region_vertices(region)
    t = cert.region_factor(vert) if cert.certified else 0.0
    reg = region.as_dict()
    keys = ("proved", "split", "undecided")
    nested, cells = None, {k: int(cert.cells.get(k, 0)) for k in keys}
    ic = cert.inner_cert
    if ic is not None:
        nested = {"P": np.asarray(ic.P).tolist(), "level": float(ic.level), "inner_level": float(ic.inner_level),
                  "region_factor": float(ic.region_factor(vert)), "cells": {k: int(ic.cells.get(k, 0)) for k in keys}}
        cells = {k: cells[k] + nested["cells"][k] for k in keys}
    return {"method": "shell", "P": np.asarray(cert.P).tolist(), "level": float(cert.level),
            "inner_level": float(cert.inner_level), "rate": float(cert.rate), "region_factor": float(t),
            "box": {k: float(t * v) for k, v in reg.items()}, "cells": cells,
            "proof_time": float(cert.proof_time),
            "axis_extent": dict(zip(roa.STATE_NAMES, cert.axis_extent().tolist())),
            "union_axis_extent": (dict(zip(roa.STATE_NAMES, cert.union_axis_extent().tolist()))
                                  if cert.axis_sets else None),
            "projection_extent": dict(zip(roa.STATE_NAMES, cert.projection_extent().tolist())),
            "detail": cert.detail, "nested": nested,
            "axis_sets": [{"kind": "segment", "axis": roa.STATE_NAMES[a.axis], "extent": float(a.extent),
                           "set_extent": float(cert.axis_extent()[a.axis]), "pieces": int(2 * a.pieces),
                           "steps": int(len(a.tube)), "entry_time": float(a.margins.get("entry_time", np.nan)),
                           "boxes": int(a.margins.get("boxes", 0)), "proof_time": float(a.proof_time)}
                          for a in cert.axis_sets] or None}


# -- the sampled (optimistic) reach of a P: evidence for choosing P and a bound on what a proof
# with it can reach (issue 11, part 2), and the nested proof's P. A simulation-aided P (Topcu,
# Packard and Seiler: alternating an SDP on sampled and worst-found states with the sampling)
# raised this bound on hummingbird-certified.yaml's gains from 0.57 to 0.81 x the 0.1 box. Its
# own fixed-P inner set (ldi_inner) was 0.02 x and a shell from there reached nothing in 100 s;
# nested inside the LDI's {V_1 <= 1} (a radius ratio of 11) nothing in 90 s either. Nested
# inside the first shell proof's set instead (0.35 x), its shell spans a radius ratio of 2 and
# is proved (shape_nested, certify_region).

SHAPE_RAYS = 2000            # rays of the sampled level
SHAPE_RADII = 60             # radii per ray (geometric)
SHAPE_ROUNDS = 5             # SDP rounds of :func:`shape_nested`
SHAPE_SAMPLES = 6000         # sampled states per round
SHAPE_KEEP = 1000            # worst states kept for the next round
SHAPE_LINEAR_MARGIN = 0.05   # P_2's linear decay exceeds the rate by this [1/s] (cells near its inner set)
#: nested proofs (:func:`certify_region`): the first proof's share of the budget's work, the
#: multiple of its region factor the nested P is chosen for, where the nested shell starts (this
#: fraction of the inner proof's region factor), and the smallest inner proof used (this fraction
#: of the first proof's best region factor)
NEST_SHARE = 0.4
NEST_STRETCH = 1.63
NEST_INNER = 0.85
NEST_FROM = 0.55
NEST_GAIN = 1.2     # a nested P is used when its sampled reach is this multiple of the LDI P's


def _sampled_field(E, vehicle, gains, split, ref, thrust_max):
    """(e-dot, whether the model's assumptions fail) at states E (n, 8), from the closed-loop
    expression in floats (sampled: evidence for choosing P, never a proof); the closed loop is
    evaluated once however many P are then scored on the states (:func:`_sampled_W`)."""
    from .closed_loop import NUMPY_OPS, hover_closed_loop_array

    F = hover_closed_loop_array(E, vehicle, gains, split, ref)
    q = hover_quantities([E[:, i] for i in range(8)], vehicle, gains, NUMPY_OPS, split, ref)
    bad = (np.abs(q.v) >= 0.98) | (q.tension <= 0) | (q.A2 <= 0)
    if thrust_max is not None:
        bad |= q.f >= thrust_max
    return F, bad


def _sampled_W(E, F, P, rate):
    """(V-dot + 2 rate V, V) at states E with e-dot F (:func:`_sampled_field`)."""
    V = np.einsum("ki,ij,kj->k", E, P, E)
    return 2.0 * np.einsum("ki,ij,kj->k", E, P, F) + 2.0 * rate * V, V


def sampled_factor(P, vertices, rate, vehicle, gains, *, split, ref: Nominal = HOVER, thrust_max=None,
                   rng=None, rays: int = SHAPE_RAYS, radii: int = SHAPE_RADII) -> float:
    """The largest t (sampled along random rays of V's metric, so optimistic: a bound for the
    proof, not a proof) such that V-dot < -2 rate V and the model's assumptions hold on the
    sublevel set of V that contains t x the region's vertices.

    Parameters
    ----------
    P : (8, 8) array
        V = e^T P e.
    vertices : (k, 8) array
        The region's vertices (error states).
    rate : float
        Decay rate lambda [1/s].
    vehicle : Vehicle
        The plant and controller model.
    gains : Gains
        The cascade's gains.
    split : str
        ``"paper"`` or ``"mass_weighted"`` tier-3 law.
    ref : Nominal
        The nominal (default ``HOVER``).
    thrust_max : float, optional
        Thrust limit [N] the assumptions must respect.
    rng : numpy.random.Generator, optional
        Source of the ray directions (default ``default_rng(0)``).
    rays : int
        Random ray directions (default ``SHAPE_RAYS``).
    radii : int
        Radii per ray, geometric from 0.01 to 2 x the region's level (default ``SHAPE_RADII``).

    Returns
    -------
    float
        t, capped at 2: the first radius on any ray where V-dot >= -2 lambda V or an assumption
        fails, over the region's largest vertex level.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    L = np.linalg.cholesky(0.5 * (P + P.T))
    U = rng.standard_normal((rays, 8))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    D = np.linalg.solve(L.T, U.T).T                     # V(D) = 1
    vmax = vertex_level(P, vertices)
    s = np.sqrt(vmax) * np.geomspace(0.01, 2.0, radii)
    first = np.full(rays, np.inf)
    for si in s:
        F, bad = _sampled_field(D * si, vehicle, gains, split, ref, thrust_max)
        W, V = _sampled_W(D * si, F, P, rate)
        first = np.where(np.isinf(first) & ((W >= 0) | bad), si, first)
    return float(min(first.min(), s[-1]) / np.sqrt(vmax))


def shape_nested(inner_cert: ShellCertificate, vertices, target: float, rate: float, vehicle: Vehicle,
                 gains: Gains, *, split: str, ref: Nominal = HOVER, thrust_max=None, thrust_min=None,
                 moment_max=None, rounds: int = SHAPE_ROUNDS, samples: int = SHAPE_SAMPLES) -> tuple | None:
    """A P_2 for a nested proof around ``inner_cert``'s set, chosen on samples of the true closed
    loop (simulation-aided, after Topcu, Packard and Seiler): alternately sample states in and
    just beyond the current set and solve the SDP (in states scaled by the set's extents)

        max gamma  s.t.  2 e_k^T P f(e_k) + 2 rate e_k^T P e_k <= -gamma V_old(e_k)  (sampled states)
                         e_k^T P e_k >= 1.02  (sampled states where the model's assumptions fail)
                         v^T P v <= 1  (target x vertices),   P >= rho P_1 / c_1,
                         A^T P + P A + 2 (rate + SHAPE_LINEAR_MARGIN) P <= 0,   S P S = P,

    with rho = (NEST_INNER t_1 / target)^2, so that the level rho of V_2 lies inside the inner
    proof's set {V_1 <= c_1} (region factor t_1) and its shell starts at NEST_INNER x t_1, and
    S the x-reflection (:func:`mirror_matrix`: the proof covers half the shell). Keeps the round
    whose sampled reach (:func:`sampled_factor`) is largest. Only a candidate: the shell proof
    decides. Deterministic (seeded samples).

    Parameters
    ----------
    inner_cert : ShellCertificate
        The certified proof whose set contains the nested one's inner set.
    vertices : (k, 8) array
        The region's vertices (error states).
    target : float
        The region factor the set {V_2 <= 1} is chosen for (> the inner proof's).
    rate : float
        Decay rate lambda [1/s].
    vehicle : Vehicle
        The plant and controller model.
    gains : Gains
        The cascade's gains.
    split : str
        ``"paper"`` or ``"mass_weighted"`` tier-3 law.
    ref : Nominal
        The nominal (hover: the reflection needs it; default ``HOVER``).
    thrust_max, thrust_min, moment_max : float, optional
        Limits (only ``thrust_max`` enters the sampled assumptions; the proof checks them all).
    rounds : int
        SDP rounds (default ``SHAPE_ROUNDS``).
    samples : int
        Sampled states per round (default ``SHAPE_SAMPLES``).

    Returns
    -------
    tuple or None
        (P_2, its sampled reach): P_2 scaled so that the target x vertices have V_2 <= 1, with
        S P_2 S = P_2 exactly; None when no round's SDP is solved.
    """
    import warnings

    import cvxpy as cp

    from .montecarlo import sample_ellipsoid

    rng = np.random.default_rng(0)
    vert = np.asarray(vertices, float)
    A = hover_state_matrix(vehicle, gains, split)
    odd, even = list(MIRROR_ODD), list(MIRROR_EVEN)
    P1 = np.asarray(inner_cert.P, float) / float(inner_cert.level)
    t1 = inner_cert.region_factor(vert)
    rho = (NEST_INNER * t1 / target) ** 2
    V0 = target * vert
    Pc = P1 / vertex_level(P1, V0)
    S = np.sqrt(np.diag(np.linalg.inv(Pc)))        # the scaling: unit extents of the first set
    Ay, VY, P1y = (A * S[None, :]) / S[:, None], V0 / S, P1 * S[:, None] * S[None, :]
    keep, best = np.zeros((0, 8)), (None, -np.inf)
    for _ in range(rounds):
        E = np.concatenate([sample_ellipsoid(Pc, samples // 2, rng),
                            sample_ellipsoid(Pc, samples // 2, rng, boundary=True)
                            * rng.uniform(1.0, 1.15, (samples // 2, 1)), keep])
        F, bad = _sampled_field(E, vehicle, gains, split, ref, thrust_max)
        V = np.einsum("ki,ij,kj->k", E, Pc, E)
        Y, FY = E / S, F / S
        Sk = np.einsum("ki,kj->kij", Y, FY)
        Cw = (Sk + np.swapaxes(Sk, 1, 2) + 2.0 * rate * np.einsum("ki,kj->kij", Y, Y)).reshape(len(E), 64)
        Py, g = cp.Variable((8, 8), symmetric=True), cp.Variable()
        vp = cp.vec(Py, order="F")
        cons = [Cw[~bad] @ vp <= -g * V[~bad], Py >> rho * P1y, Py[np.ix_(odd, even)] == 0,
                Ay.T @ Py + Py @ Ay + 2.0 * (rate + SHAPE_LINEAR_MARGIN) * Py << 0]
        if bad.any():
            cons.append(np.einsum("ki,kj->kij", Y, Y).reshape(len(E), 64)[bad] @ vp >= 1.02)
        cons += [cp.sum(cp.multiply(Py, np.outer(v, v))) <= 1.0 for v in VY]
        prob = cp.Problem(cp.Maximize(g), cons)
        try:
            with warnings.catch_warnings():     # "solution may be inaccurate": a candidate only
                warnings.simplefilter("ignore")
                prob.solve(solver=cp.CLARABEL, **CLARABEL_SETTINGS)
        except cp.error.SolverError:
            break
        if prob.status not in ("optimal", "optimal_inaccurate") or Py.value is None:
            break
        Pn = 0.5 * (Py.value + Py.value.T) / S[:, None] / S[None, :]
        Pn[np.ix_(odd, even)] = 0.0
        Pn[np.ix_(even, odd)] = 0.0
        if np.linalg.eigvalsh(Pn).min() <= 0.0:
            break
        Pc = Pn / vertex_level(Pn, V0)
        Wn, Vn = _sampled_W(E, F, Pc, rate)
        keep = E[np.argsort(Wn / Vn)[-SHAPE_KEEP:]]
        reach = sampled_factor(Pc, vert, rate, vehicle, gains, split=split, ref=ref, thrust_max=thrust_max)
        if reach > best[1]:
            best = (Pc, reach)
    return None if best[0] is None else best
