"""Truncated Taylor "jets": a quantity together with its time derivatives 0..K.

A jet stores derivatives, not Taylor coefficients, with the derivative order on a dedicated
axis placed just before the quantity's own axes:

* scalar jet: shape ``(..., K+1)``
* vector jet: shape ``(..., K+1, d)``
* matrix jet: shape ``(..., K+1, n, m)``

Sums, differences and multiplication by constants are plain numpy arithmetic (derivatives are
linear). Products use the Leibniz rule and the nonlinear functions use the usual recursions
obtained by differentiating an identity (``a * (1/a) = 1``, ``sqrt(a)^2 = a``,
``sin' = cos u'``, ``atan2' = (x y' - y x') / (x^2 + y^2)``), so every derivative is exact to
rounding and vectorised over the leading batch axes. No finite differences anywhere.

The order of a result is the smallest order of its operands; functions whose recursion needs
the next derivative of an operand (``atan2``, ``arcsin``) return the same order as the input.

These kernels do not check for singular points (division by zero, normalising a zero
vector): the flatness maps check their own singularities and raise ``FlatnessError``.
"""

from __future__ import annotations

from math import comb
from typing import Callable

import numpy as np

from ..errors import ConfigError, ShapeError

__all__ = [
    "as_jet", "constant", "variable", "order", "diff",
    "mul", "div", "scale", "dot", "cross", "cross2", "matmul", "matvec", "transpose",
    "reciprocal", "sqrt", "norm", "normalise", "sin_cos", "sin", "cos", "atan2", "arcsin",
]


def as_jet(name: str, a: object, *, rank: int, min_order: int, dim: int | tuple | None = None) -> np.ndarray:
    """Validate an array as a jet and return it as float64.

    Parameters
    ----------
    name : str
        Argument name used in the error message.
    a : array_like
        Candidate jet, shape ``(..., K+1, *core)`` with ``len(core) == rank``.
    rank : int
        0 for scalar, 1 for vector, 2 for matrix jets.
    min_order : int
        Smallest acceptable K.
    dim : int or tuple, optional
        Required core shape (``d`` for a vector jet).

    Returns
    -------
    ndarray
        ``a`` as a float64 array (same shape).

    Raises
    ------
    ShapeError
        On a wrong shape.
    ConfigError
        On non-numeric or non-finite entries.
    """
    try:
        arr = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"`{name}` must be a float array, got {type(a).__name__}.") from None
    core = () if dim is None else ((dim,) if isinstance(dim, int) else tuple(dim))
    want = f"(..., >= {min_order + 1}" + "".join(f", {c}" for c in core) + ")"
    if arr.ndim < rank + 1 or arr.shape[arr.ndim - rank - 1] < min_order + 1 or (
        core and arr.shape[arr.ndim - rank:] != core
    ):
        raise ShapeError(f"`{name}` must have shape {want} (derivatives 0..{min_order} on axis "
                          f"{-(rank + 1)}), got {arr.shape}.")
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise ConfigError(f"`{name}` must be finite, got {bad} NaN/inf entries.")
    return arr


def order(a: np.ndarray, rank: int = 0) -> int:
    """K, the highest derivative held by a jet of the given rank.

    Parameters
    ----------
    a : ndarray
        A jet.
    rank : int
        0 scalar, 1 vector, 2 matrix jet (default 0).

    Returns
    -------
    int
        K.
    """
    return a.shape[a.ndim - rank - 1] - 1


def constant(value: object, K: int) -> np.ndarray:
    """Jet of a time-constant quantity: ``value`` at order 0, zeros above.

    ``value`` of shape ``core`` gives a jet of shape ``(K+1, *core)``.

    Parameters
    ----------
    value : array_like, shape core
        The quantity.
    K : int
        Highest derivative order.

    Returns
    -------
    (K+1, *core) array
        The jet.
    """
    v = np.asarray(value, dtype=float)
    out = np.zeros((K + 1,) + v.shape)
    out[0] = v
    return out


def variable(t: object, K: int) -> np.ndarray:
    """Scalar jet of the identity map: ``[t, 1, 0, ..., 0]``, shape ``(..., K+1)``.

    Parameters
    ----------
    t : array_like
        Times [s], any shape.
    K : int
        Highest derivative order.

    Returns
    -------
    (..., K+1) array
        The scalar jet of t.
    """
    t = np.asarray(t, dtype=float)
    out = np.zeros(t.shape + (K + 1,))
    out[..., 0] = t
    if K >= 1:
        out[..., 1] = 1.0
    return out


def diff(a: np.ndarray, n: int = 1, *, rank: int = 0) -> np.ndarray:
    """Jet of the n-th time derivative: drops the first n orders (order K - n).

    Parameters
    ----------
    a : ndarray
        A jet of order K.
    n : int
        Number of derivatives to take (default 1).
    rank : int
        0 scalar, 1 vector, 2 matrix jet (default 0).

    Returns
    -------
    ndarray
        The jet of the n-th derivative, order K - n (a view).
    """
    idx = (Ellipsis, slice(n, None)) + (slice(None),) * rank
    return a[idx]


def _leibniz(a: np.ndarray, b: np.ndarray, op: Callable, ra: int, rb: int, rout: int) -> np.ndarray:
    # (a * b)^(n) = sum_k C(n, k) a^(k) * b^(n-k), with * any bilinear op on one order slice.
    A = np.moveaxis(a, a.ndim - ra - 1, 0)
    B = np.moveaxis(b, b.ndim - rb - 1, 0)
    K = min(len(A), len(B)) - 1
    terms = []
    for n in range(K + 1):
        s = op(A[0], B[n])
        for k in range(1, n + 1):
            s = s + comb(n, k) * op(A[k], B[n - k])
        terms.append(s)
    return np.stack(terms, axis=terms[0].ndim - rout)


def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Product of two scalar jets (Leibniz rule).

    Parameters
    ----------
    a, b : (..., K+1) array
        Scalar jets (batch shapes broadcast).

    Returns
    -------
    (..., K+1) array
        The product, of the smaller order.
    """
    return _leibniz(a, b, np.multiply, 0, 0, 0)


def scale(s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Scalar jet ``s`` (..., K+1) times vector jet ``v`` (..., K+1, d).

    Parameters
    ----------
    s : (..., K+1) array
        Scalar jet.
    v : (..., K+1, d) array
        Vector jet.

    Returns
    -------
    (..., K+1, d) array
        The product s v.
    """
    return _leibniz(s, v, lambda x, y: x[..., None] * y, 0, 1, 1)


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Inner product of two vector jets, a scalar jet.

    Parameters
    ----------
    a, b : (..., K+1, d) array
        Vector jets.

    Returns
    -------
    (..., K+1) array
        a . b.
    """
    return _leibniz(a, b, lambda x, y: np.sum(x * y, axis=-1), 1, 1, 0)


def _cross3(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.stack([x[..., 1] * y[..., 2] - x[..., 2] * y[..., 1],
                     x[..., 2] * y[..., 0] - x[..., 0] * y[..., 2],
                     x[..., 0] * y[..., 1] - x[..., 1] * y[..., 0]], axis=-1)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vector jets.

    Parameters
    ----------
    a, b : (..., K+1, 3) array
        3-vector jets.

    Returns
    -------
    (..., K+1, 3) array
        a x b.
    """
    return _leibniz(a, b, _cross3, 1, 1, 1)


def cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Planar cross product ``a_x b_y - a_y b_x`` of two 2-vector jets, a scalar jet.

    Parameters
    ----------
    a, b : (..., K+1, 2) array
        2-vector jets.

    Returns
    -------
    (..., K+1) array
        a_x b_y - a_y b_x.
    """
    return _leibniz(a, b, lambda x, y: x[..., 0] * y[..., 1] - x[..., 1] * y[..., 0], 1, 1, 0)


def matmul(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Product of two matrix jets (..., K+1, n, m) @ (..., K+1, m, k).

    Parameters
    ----------
    A : (..., K+1, n, m) array
        Matrix jet.
    B : (..., K+1, m, k) array
        Matrix jet.

    Returns
    -------
    (..., K+1, n, k) array
        A B.
    """
    return _leibniz(A, B, np.matmul, 2, 2, 2)


def matvec(A: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Matrix jet (..., K+1, n, m) times vector jet (..., K+1, m).

    Parameters
    ----------
    A : (..., K+1, n, m) array
        Matrix jet.
    v : (..., K+1, m) array
        Vector jet.

    Returns
    -------
    (..., K+1, n) array
        A v.
    """
    return _leibniz(A, v, lambda x, y: np.einsum("...ij,...j->...i", x, y), 2, 1, 1)


def transpose(A: np.ndarray) -> np.ndarray:
    """Transpose of a matrix jet.

    Parameters
    ----------
    A : (..., K+1, n, m) array
        Matrix jet.

    Returns
    -------
    (..., K+1, m, n) array
        A^T (a view).
    """
    return np.swapaxes(A, -1, -2)


def reciprocal(a: np.ndarray) -> np.ndarray:
    """1 / a for a scalar jet, from a * b = 1: b_n = -(1/a_0) sum_{k>=1} C(n,k) a_k b_{n-k}.

    Parameters
    ----------
    a : (..., K+1) array
        Scalar jet with a_0 != 0 (not checked).

    Returns
    -------
    (..., K+1) array
        1 / a.
    """
    K = a.shape[-1] - 1
    b = np.empty_like(a)
    b[..., 0] = 1.0 / a[..., 0]
    for n in range(1, K + 1):
        s = a[..., n] * b[..., 0]
        for k in range(1, n):
            s = s + comb(n, k) * a[..., k] * b[..., n - k]
        b[..., n] = -s * b[..., 0]
    return b


def div(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a / b for scalar jets.

    Parameters
    ----------
    a, b : (..., K+1) array
        Scalar jets, b_0 != 0 (not checked).

    Returns
    -------
    (..., K+1) array
        a / b.
    """
    return mul(a, reciprocal(b))


def sqrt(a: np.ndarray) -> np.ndarray:
    """sqrt(a) for a scalar jet, from b^2 = a: 2 b_0 b_n = a_n - sum_{0<k<n} C(n,k) b_k b_{n-k}.

    Parameters
    ----------
    a : (..., K+1) array
        Scalar jet with a_0 > 0 (not checked).

    Returns
    -------
    (..., K+1) array
        sqrt(a).
    """
    K = a.shape[-1] - 1
    b = np.empty_like(a)
    b[..., 0] = np.sqrt(a[..., 0])
    inv2b0 = 0.5 / b[..., 0]
    for n in range(1, K + 1):
        s = a[..., n]
        for k in range(1, n):
            s = s - comb(n, k) * b[..., k] * b[..., n - k]
        b[..., n] = s * inv2b0
    return b


def norm(v: np.ndarray) -> np.ndarray:
    """Euclidean norm |v| of a vector jet, a scalar jet.

    Parameters
    ----------
    v : (..., K+1, d) array
        Vector jet, v_0 != 0 (not checked).

    Returns
    -------
    (..., K+1) array
        |v|.
    """
    return sqrt(dot(v, v))


def normalise(v: np.ndarray) -> np.ndarray:
    """v / |v| for a vector jet.

    Parameters
    ----------
    v : (..., K+1, d) array
        Vector jet, v_0 != 0 (not checked).

    Returns
    -------
    (..., K+1, d) array
        The unit-vector jet.
    """
    return scale(reciprocal(norm(v)), v)


def sin_cos(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(sin u, cos u) for a scalar jet, from s' = c u' and c' = -s u' (Leibniz on the products).

    Parameters
    ----------
    u : (..., K+1) array
        Scalar jet (an angle [rad]).

    Returns
    -------
    sin, cos : (..., K+1) arrays
        The jets of sin u and cos u.
    """
    K = u.shape[-1] - 1
    s = np.empty_like(u)
    c = np.empty_like(u)
    s[..., 0] = np.sin(u[..., 0])
    c[..., 0] = np.cos(u[..., 0])
    for n in range(1, K + 1):
        # s^(n) = (c u')^(n-1) = sum_k C(n-1, k) c^(k) u^(n-k)
        ss = c[..., 0] * u[..., n]
        cc = -s[..., 0] * u[..., n]
        for k in range(1, n):
            w = comb(n - 1, k)
            ss = ss + w * c[..., k] * u[..., n - k]
            cc = cc - w * s[..., k] * u[..., n - k]
        s[..., n] = ss
        c[..., n] = cc
    return s, c


def sin(u: np.ndarray) -> np.ndarray:
    """sin u for a scalar jet.

    Parameters
    ----------
    u : (..., K+1) array
        Scalar jet (an angle [rad]).

    Returns
    -------
    (..., K+1) array
        sin u.
    """
    return sin_cos(u)[0]


def cos(u: np.ndarray) -> np.ndarray:
    """cos u for a scalar jet.

    Parameters
    ----------
    u : (..., K+1) array
        Scalar jet (an angle [rad]).

    Returns
    -------
    (..., K+1) array
        cos u.
    """
    return sin_cos(u)[1]


def _with_rate(value0: np.ndarray, rate: np.ndarray) -> np.ndarray:
    # A jet whose order-0 entry is value0 and whose derivative is the jet `rate`.
    return np.concatenate([np.asarray(value0)[..., None], rate], axis=-1)


def atan2(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """atan2(y, x) for scalar jets; the value lies in (-pi, pi].

    The rate is theta' = (x y' - y x') / (x^2 + y^2), a jet of order K - 1; the result has
    order K like its operands.

    Parameters
    ----------
    y, x : (..., K+1) array
        Scalar jets, not both zero at order 0 (not checked); the higher order is truncated to the lower.

    Returns
    -------
    (..., K+1) array
        The angle [rad] and its derivatives.
    """
    if x.shape[-1] != y.shape[-1]:
        K = min(x.shape[-1], y.shape[-1])
        x, y = x[..., :K], y[..., :K]
    theta0 = np.arctan2(y[..., 0], x[..., 0])
    if x.shape[-1] == 1:
        return theta0[..., None]
    num = mul(x[..., :-1], diff(y)) - mul(y[..., :-1], diff(x))
    den = mul(x, x) + mul(y, y)
    return _with_rate(theta0, div(num, den[..., :-1]))


def arcsin(u: np.ndarray) -> np.ndarray:
    """arcsin u for a scalar jet with |u_0| < 1: the rate is u' / sqrt(1 - u^2).

    Parameters
    ----------
    u : (..., K+1) array
        Scalar jet with |u_0| < 1 (not checked).

    Returns
    -------
    (..., K+1) array
        arcsin u [rad] and its derivatives.
    """
    theta0 = np.arcsin(u[..., 0])
    if u.shape[-1] == 1:
        return theta0[..., None]
    one_minus = -mul(u, u)
    one_minus[..., 0] += 1.0
    return _with_rate(theta0, div(diff(u), sqrt(one_minus[..., :-1])))
