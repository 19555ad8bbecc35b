"""Interval arithmetic with outward rounding, and forward-mode derivatives over intervals.

Used to enclose the Jacobian of the nonlinear closed loop over a box of error states: by the
mean-value theorem in integral form, F(x) - F(0) = (int_0^1 J(s x) ds) x, and the integral
lies in the interval hull of J over any convex box containing 0 and x. That turns the
nonlinear error dynamics into a linear differential inclusion with rigorous entry bounds.

Rounding: every arithmetic result x is widened outward by a relative 2 eps |x| plus the
smallest normal number (:func:`round_up`, :func:`round_down`), at least one ulp of x, which covers the
half-ulp error of a round-to-nearest operation (and underflow); results of transcendental
functions are widened by 2 n eps |x| with n = 4 (libm's sin/cos/asin/atan are accurate to about
one ulp, not correctly rounded), so each computed interval contains the exact real range. (A
multiply and a max per element: about ten times cheaper than ``np.nextafter``.)
Arrays of intervals broadcast like numpy arrays (one box per element).
"""

from __future__ import annotations

import numpy as np

__all__ = ["Interval", "IDual", "sin", "cos", "asin", "atan", "sqrt", "sat", "variables"]

_INF = np.inf


_EPS = np.finfo(float).eps
_TINY = np.finfo(float).tiny    # smallest normal: covers the absolute error of an underflow


def round_down(x, n=1):
    """A float <= every real within n ulps of x (x a rounded result, n >= 1).

    For x > 0: fl(x (1 - 2 n eps)) <= x - 2 n eps x + ulp(x)/2 <= x - n ulp(x), since
    eps x / 2 < ulp(x) <= eps x in the normal range; symmetrically for x < 0 (the min picks the
    factor that moves x down); the subtracted smallest normal covers subnormals and 0. +-inf
    stay +-inf (never NaN).

    Parameters
    ----------
    x : float or np.ndarray
        Lower bound(s), each a rounded floating-point result.
    n : int, optional
        How many units in the last place the true value may lie away (default 1).

    Returns
    -------
    float or np.ndarray
        A lower bound of every real within ``n`` ulps of ``x`` (same shape).
    """
    c = 2.0 * n * _EPS
    x = np.asarray(x, dtype=float)
    y = x * (1.0 - c)
    if isinstance(y, np.ndarray) and y.ndim:
        np.minimum(y, x * (1.0 + c), out=y)
        y -= _TINY
        return y
    return np.minimum(y, x * (1.0 + c)) - _TINY


def round_up(x, n=1):
    """A float >= every real within n ulps of x (see :func:`round_down`).

    Parameters
    ----------
    x : float or np.ndarray
        Upper bound(s), each a rounded floating-point result.
    n : int, optional
        How many units in the last place the true value may lie away (default 1).

    Returns
    -------
    float or np.ndarray
        An upper bound of every real within ``n`` ulps of ``x`` (same shape).
    """
    c = 2.0 * n * _EPS
    x = np.asarray(x, dtype=float)
    y = x * (1.0 + c)
    if isinstance(y, np.ndarray) and y.ndim:
        np.maximum(y, x * (1.0 - c), out=y)
        y += _TINY
        return y
    return np.maximum(y, x * (1.0 - c)) + _TINY


def _defers(o) -> bool:
    """Whether a binary operation with ``o`` belongs to ``o`` (a jet: :class:`IDual`, or another
    jet type with a higher ``__array_priority__``, e.g. the shell certificate's centred jets)."""
    return isinstance(o, IDual) or getattr(o, "__array_priority__", 0) > Interval.__array_priority__


class Interval:
    """Closed interval [lo, hi] (arrays broadcast elementwise).

    Parameters
    ----------
    lo : array_like
        Lower ends.
    hi : array_like, optional
        Upper ends (default ``lo``: a point interval); must satisfy lo <= hi.

    Raises
    ------
    ValueError
        ``lo > hi`` anywhere.
    """

    __slots__ = ("lo", "hi")
    __array_priority__ = 1000

    def __init__(self, lo, hi=None):
        lo = np.asarray(lo, dtype=float)
        if hi is None:
            hi = lo
        else:
            hi = np.asarray(hi, dtype=float)
            if (lo > hi).any():   # the method, not np.any: this runs ~30,000 times per certificate
                raise ValueError("interval with lo > hi")
        self.lo, self.hi = lo, hi

    # -- helpers
    @classmethod
    def _new(cls, lo, hi) -> "Interval":
        """An interval from ends that an operation below computed, so lo <= hi holds already (or
        a NaN marks an undefined result): no check, no conversion beyond numpy's own."""
        out = object.__new__(cls)
        out.lo = lo if isinstance(lo, np.ndarray) else np.asarray(lo, dtype=float)
        out.hi = hi if isinstance(hi, np.ndarray) else np.asarray(hi, dtype=float)
        return out

    @staticmethod
    def of(x) -> "Interval":
        """An interval as it is, anything else as the point interval [x, x].

        Parameters
        ----------
        x : Interval or array_like
            The value.

        Returns
        -------
        Interval
            ``x`` as an interval.
        """
        return x if isinstance(x, Interval) else Interval(x, x)

    @property
    def mid(self):
        """Midpoint (lo + hi) / 2.
        """
        return 0.5 * (self.lo + self.hi)

    @property
    def rad(self):
        """Radius (hi - lo) / 2, rounded up.
        """
        return round_up(0.5 * (self.hi - self.lo))

    def contains(self, x) -> np.ndarray:
        """Whether x lies in the interval, elementwise.

        Parameters
        ----------
        x : array_like
            Points.

        Returns
        -------
        bool ndarray
            lo <= x <= hi.
        """
        return (self.lo <= x) & (x <= self.hi)

    def __getitem__(self, k) -> "Interval":
        return Interval(self.lo[k], self.hi[k])

    def __repr__(self) -> str:
        return f"Interval({self.lo!r}, {self.hi!r})"

    # -- arithmetic
    def __add__(self, o):
        if _defers(o):
            return NotImplemented
        o = Interval.of(o)
        return Interval._new(round_down(self.lo + o.lo), round_up(self.hi + o.hi))

    __radd__ = __add__

    def __neg__(self):
        return Interval._new(-self.hi, -self.lo)

    def __sub__(self, o):
        if _defers(o):
            return NotImplemented
        o = Interval.of(o)
        return Interval._new(round_down(self.lo - o.hi), round_up(self.hi - o.lo))

    def __rsub__(self, o):
        if _defers(o):
            return NotImplemented
        return Interval.of(o) - self

    def __mul__(self, o):
        if _defers(o):
            return NotImplemented
        o = Interval.of(o)
        a, b, c, d = self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi
        lo = np.minimum(np.minimum(a, b), np.minimum(c, d))
        hi = np.maximum(np.maximum(a, b), np.maximum(c, d))
        chk = lo.sum() + hi.sum()                     # NaN if some product is NaN (or inf - inf)
        if chk != chk and (np.isnan(lo).any() or np.isnan(hi).any()):   # 0 * inf in an interval product is 0
            p = np.stack(np.broadcast_arrays(a, b, c, d))
            p = np.where(np.isnan(p), 0.0, p)
            lo, hi = p.min(axis=0), p.max(axis=0)
        return Interval._new(round_down(lo), round_up(hi))

    __rmul__ = __mul__

    def reciprocal(self):
        """The enclosure of 1 / x over the interval.

        Returns
        -------
        Interval
            [1/hi, 1/lo], rounded outward.

        Raises
        ------
        ZeroDivisionError
            The interval contains 0.
        """
        if np.any((self.lo <= 0.0) & (self.hi >= 0.0)):
            raise ZeroDivisionError("interval division by an interval containing 0")
        return Interval._new(round_down(1.0 / self.hi), round_up(1.0 / self.lo))

    def __truediv__(self, o):
        if _defers(o):
            return NotImplemented
        return self * Interval.of(o).reciprocal()

    def __rtruediv__(self, o):
        if _defers(o):
            return NotImplemented
        return Interval.of(o) * self.reciprocal()

    def square(self):
        """The enclosure of x^2 over the interval (0 at the bottom when it contains 0).

        Returns
        -------
        Interval
            The range of x^2, rounded outward.
        """
        a, b = np.abs(self.lo), np.abs(self.hi)
        lo = np.where((self.lo <= 0) & (self.hi >= 0), 0.0, round_down(np.minimum(a, b) ** 2))
        return Interval._new(lo, round_up(np.maximum(a, b) ** 2))

    def __pow__(self, k):
        if k != 2:
            raise NotImplementedError("only squares")
        return self.square()

    def hull(self, o) -> "Interval":
        """The smallest interval containing both intervals.

        Parameters
        ----------
        o : Interval or array_like
            The other interval (or points).

        Returns
        -------
        Interval
            [min(lo, o.lo), max(hi, o.hi)].
        """
        o = Interval.of(o)
        return Interval(np.minimum(self.lo, o.lo), np.maximum(self.hi, o.hi))


def _isin(x, lo, hi):
    return Interval._new(round_down(lo, 4), round_up(hi, 4))


def sin(a):
    """Range of sin over a: the end values, or +-1 where a contains pi/2 + k pi.

    Parameters
    ----------
    a : Interval, IDual or array_like
        The argument [rad].

    Returns
    -------
    Interval or IDual
        An enclosure of sin over ``a`` (with the chain rule for an IDual).
    """
    if isinstance(a, IDual):
        return a._chain(sin(a.v), cos(a.v))
    a = Interval.of(a)
    s0, s1 = np.sin(a.lo), np.sin(a.hi)
    lo, hi = np.minimum(s0, s1), np.maximum(s0, s1)
    lo, hi = round_down(lo, 4), round_up(hi, 4)
    has_max = np.floor((a.hi - np.pi / 2) / (2 * np.pi)) >= np.ceil((a.lo - np.pi / 2) / (2 * np.pi))
    has_min = np.floor((a.hi + np.pi / 2) / (2 * np.pi)) >= np.ceil((a.lo + np.pi / 2) / (2 * np.pi))
    wide = (a.hi - a.lo) >= 2 * np.pi
    hi = np.where(has_max | wide, 1.0, np.minimum(hi, 1.0))
    lo = np.where(has_min | wide, -1.0, np.maximum(lo, -1.0))
    return Interval._new(lo, hi)


def cos(a):
    """Range of cos over a, as ``sin(a + pi/2)`` widened by a few ulps.

    Parameters
    ----------
    a : Interval, IDual or array_like
        The argument [rad].

    Returns
    -------
    Interval or IDual
        An enclosure of cos over ``a``.
    """
    if isinstance(a, IDual):
        return a._chain(cos(a.v), -sin(a.v))
    a = Interval.of(a)
    # cos(x) = sin(x + pi/2). np.pi / 2 is off by ~6e-17 and the sum is rounded: widen by an
    # absolute margin of a few ulps of |x| + pi/2, since x + pi/2 itself may be tiny
    d_lo = 4 * np.finfo(float).eps * (np.abs(a.lo) + np.pi / 2)
    d_hi = 4 * np.finfo(float).eps * (np.abs(a.hi) + np.pi / 2)
    return sin(Interval._new(a.lo + np.pi / 2 - d_lo, a.hi + np.pi / 2 + d_hi))


def asin(a):
    """Range of arcsin over a (monotone: the end values, rounded outward).

    Parameters
    ----------
    a : Interval, IDual or array_like
        The argument, inside [-1, 1].

    Returns
    -------
    Interval or IDual
        An enclosure of arcsin over ``a`` [rad].

    Raises
    ------
    ValueError
        ``a`` reaches outside [-1, 1].
    """
    if isinstance(a, IDual):
        return a._chain(asin(a.v), 1.0 / sqrt(1.0 - a.v.square()))
    a = Interval.of(a)
    if np.any((a.lo < -1.0) | (a.hi > 1.0)):
        raise ValueError("asin of an interval outside [-1, 1]")
    return Interval._new(np.maximum(round_down(np.arcsin(a.lo), 4), -np.pi / 2), np.minimum(round_up(np.arcsin(a.hi), 4), np.pi / 2))


def atan(a):
    """Range of arctan over a (monotone: the end values, rounded outward).

    Parameters
    ----------
    a : Interval, IDual or array_like
        The argument.

    Returns
    -------
    Interval or IDual
        An enclosure of arctan over ``a`` [rad].
    """
    if isinstance(a, IDual):
        return a._chain(atan(a.v), 1.0 / (1.0 + a.v.square()))
    a = Interval.of(a)
    return Interval._new(round_down(np.arctan(a.lo), 4), round_up(np.arctan(a.hi), 4))


def sqrt(a):
    """Range of the square root over a (monotone: the end values, rounded outward).

    Parameters
    ----------
    a : Interval, IDual or array_like
        The argument, >= 0.

    Returns
    -------
    Interval or IDual
        An enclosure of sqrt over ``a``.

    Raises
    ------
    ValueError
        ``a`` has negative values.
    """
    if isinstance(a, IDual):
        v = sqrt(a.v)
        return a._chain(v, 0.5 / v)
    a = Interval.of(a)
    if np.any(a.lo < 0.0):
        raise ValueError("sqrt of an interval with negative values")
    return Interval._new(round_down(np.sqrt(a.lo)), round_up(np.sqrt(a.hi)))


def sat(a, limit: float = 1.0):
    """Saturation to [-limit, limit]; its (Clarke) derivative lies in [0, 1].

    Parameters
    ----------
    a : Interval, IDual or array_like
        The argument.
    limit : float
        The saturation level (default 1).

    Returns
    -------
    Interval or IDual
        The clipped enclosure (derivative enclosure in [0, 1] for an IDual).
    """
    if isinstance(a, IDual):
        v = a.v
        inside = (v.lo > -limit) & (v.hi < limit)
        outside = (v.hi < -limit) | (v.lo > limit)
        d = Interval(np.where(inside, 1.0, 0.0), np.where(outside, 0.0, 1.0))
        return a._chain(sat(v, limit), d)
    a = Interval.of(a)
    return Interval(np.clip(a.lo, -limit, limit), np.clip(a.hi, -limit, limit))


class IDual:
    """A value enclosure ``v`` and gradient enclosure ``g`` (shape (..., n)) over a box.

    Parameters
    ----------
    v : Interval
        Value enclosure, shape (...).
    g : Interval
        Gradient enclosure, shape (..., n).
    """

    __slots__ = ("v", "g")
    __array_priority__ = 1001

    def __init__(self, v: Interval, g: Interval):
        self.v, self.g = v, g

    def _chain(self, v: Interval, dv: Interval) -> "IDual":
        return IDual(v, self.g * Interval(dv.lo[..., None], dv.hi[..., None]))

    @staticmethod
    def _lift(o, like: "IDual") -> "IDual":
        if _defers(o):
            return o
        o = Interval.of(o)
        z = np.zeros(like.g.lo.shape)
        return IDual(o, Interval(z, z))

    def __add__(self, o):
        o = IDual._lift(o, self)
        return IDual(self.v + o.v, self.g + o.g)

    __radd__ = __add__

    def __neg__(self):
        return IDual(-self.v, -self.g)

    def __sub__(self, o):
        o = IDual._lift(o, self)
        return IDual(self.v - o.v, self.g - o.g)

    def __rsub__(self, o):
        return IDual._lift(o, self) - self

    def __mul__(self, o):
        o = IDual._lift(o, self)
        ex = lambda i: Interval(i.lo[..., None], i.hi[..., None])  # noqa: E731
        return IDual(self.v * o.v, self.g * ex(o.v) + ex(self.v) * o.g)

    __rmul__ = __mul__

    def __truediv__(self, o):
        o = IDual._lift(o, self)
        q = self.v / o.v
        ex = lambda i: Interval(i.lo[..., None], i.hi[..., None])  # noqa: E731
        return IDual(q, (self.g - ex(q) * o.g) * ex(o.v.reciprocal()))

    def __rtruediv__(self, o):
        return IDual._lift(o, self) / self

    def square(self):
        """The IDual of x^2: value ``v.square()``, gradient 2 v g.

        Returns
        -------
        IDual
            The square.
        """
        ex = Interval(self.v.lo[..., None], self.v.hi[..., None])
        return IDual(self.v.square(), 2.0 * ex * self.g)

    def __pow__(self, k):
        if k != 2:
            raise NotImplementedError("only squares")
        return self.square()


def variables(lo, hi) -> list[IDual]:
    """Independent variables x_i in [lo_i, hi_i] with unit gradients, for a box (n,).

    Parameters
    ----------
    lo, hi : (n,) arrays
        The box.

    Returns
    -------
    list of IDual
        n variables; variable i has value [lo_i, hi_i] and gradient e_i.
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    n = lo.size
    out = []
    for i in range(n):
        e = np.zeros(n)
        e[i] = 1.0
        out.append(IDual(Interval(lo[i], hi[i]), Interval(e, e)))
    return out
