"""Input checks and the evaluation front-end shared by the trajectory bases.

Conventions used by every trajectory in this package
----------------------------------------------------
* Waypoints ``(N + 1, d)`` [m] are hit at the knot times ``t_0 = 0 < t_1 < ... < t_N = T``
  with segment durations ``durations = diff(knots)`` ``(N,)`` [s].
* ``traj(t, k)`` is the k-th time derivative [m / s^k], shape ``t.shape + (d,)``.
* Times outside ``[0, T]`` raise :class:`~slung_ctrl.errors.TrajectoryError` unless
  ``clamp=True``, in which case ``t`` is clamped to ``[0, T]`` (the end state is held, with
  every derivative evaluated at the end point: a held rest-to-rest trajectory has zero
  derivatives beyond its ends). Round-off of a few ulp beyond the ends is always clamped.
* At an interior knot the value is the right limit (the later segment), so derivatives that
  are not continuous there are right-continuous.
"""

from __future__ import annotations

import numbers

import numpy as np

from ..errors import ConfigError, TrajectoryError

# The flat flag of the load: derivatives 0..6 of x_L (paper Remark 2: M needs the 6th).
N_FLAT = 7
# Highest cost order accepted: degree 2k - 1 = 15 monomials on [0, 1] still solve to ~1e-10;
# beyond that the tau-monomial basis loses digits fast.
MAX_ORDER = 8
# Times this far (relative to T) beyond [0, T] are round-off and clamped silently.
_T_ROUNDOFF = 1e-12


def check_int(name: str, value: object, lo: int, hi: int | None = None) -> int:
    """An integer in [lo, hi], else ConfigError naming the argument."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ConfigError(f"`{name}` must be an integer, got {value!r}.")
    v = int(value)
    if v < lo or (hi is not None and v > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ConfigError(f"`{name}` must be an integer {rng}, got {value!r}.")
    return v


def check_order(order: object) -> int:
    """The cost order k of (44): an integer in [1, MAX_ORDER]."""
    return check_int("order", order, 1, MAX_ORDER)


def check_waypoints_durations(waypoints: object, durations: object) -> tuple[np.ndarray, np.ndarray]:
    """Waypoints as ``(N + 1, d)`` and durations as ``(N,)``, both finite, durations > 0.

    A 1-D ``waypoints`` of shape ``(N + 1,)`` is one axis, ``d = 1``. A scalar ``durations``
    is accepted for a single segment.
    """
    try:
        W = np.array(waypoints, dtype=float)
    except (TypeError, ValueError):
        raise TrajectoryError(f"`waypoints` must be a numeric array of shape (N + 1, d), got {waypoints!r}.") from None
    if W.ndim == 1:
        W = W[:, None]
    if W.ndim != 2 or W.shape[0] < 2 or W.shape[1] < 1:
        raise TrajectoryError(f"`waypoints` must have shape (N + 1, d) with N >= 1 and d >= 1, got shape {W.shape}.")
    if not np.all(np.isfinite(W)):
        bad = np.argwhere(~np.isfinite(W))[0]
        raise TrajectoryError(f"`waypoints` must be finite, got {float(W[tuple(bad)])!r} at index {tuple(int(i) for i in bad)}.")
    try:
        T = np.array(durations, dtype=float)
    except (TypeError, ValueError):
        raise TrajectoryError(f"`durations` must be a numeric array of shape (N,), got {durations!r}.") from None
    n = W.shape[0] - 1
    if T.ndim == 0 and n == 1:
        T = T[None]
    if T.shape != (n,):
        raise TrajectoryError(
            f"`durations` must have shape ({n},), one per segment between the {n + 1} waypoints, got shape {T.shape}."
        )
    if not np.all(np.isfinite(T)) or not np.all(T > 0.0):
        i = int(np.argmax(~(np.isfinite(T) & (T > 0.0))))
        raise TrajectoryError(f"`durations` must be finite and > 0 s, got {float(T[i])!r} for segment {i}.")
    # Knot times must stay strictly increasing after summation.
    if np.any(np.diff(np.concatenate([[0.0], np.cumsum(T)])) <= 0.0):
        raise TrajectoryError("`durations` are too small relative to the total time: knot times must increase.")
    return W, T


def check_boundary(name: str, value: object, k: int, d: int) -> np.ndarray:
    """Boundary derivatives 1..k-1 as ``(k - 1, d)``; zeros (rest) when None.

    A row that is entirely NaN leaves that derivative free (natural boundary condition).
    """
    if value is None:
        return np.zeros((k - 1, d))
    try:
        v = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise TrajectoryError(f"`{name}` must be a numeric array of shape ({k - 1}, {d}), got {value!r}.") from None
    if d == 1 and v.shape == (k - 1,):
        v = v[:, None]
    if v.shape != (k - 1, d):
        raise TrajectoryError(
            f"`{name}` must have shape ({k - 1}, {d}) (derivatives 1..{k - 1} of each axis), got shape {v.shape}."
        )
    nan = np.isnan(v)
    if np.any(nan.any(axis=1) & ~nan.all(axis=1)):
        raise TrajectoryError(f"`{name}` may leave a derivative free (NaN) only for all axes at once, got {v.tolist()!r}.")
    if np.any(np.isinf(v)):
        raise TrajectoryError(f"`{name}` must be finite or NaN (free), got {v.tolist()!r}.")
    return v


def check_interior(value: object, n_waypoints: int, k: int, d: int) -> dict[tuple[int, int], np.ndarray]:
    """Fixed derivatives at interior waypoints: ``{(waypoint index, order): (d,) values}``.

    Indices are 1..N-1 (interior waypoints), orders 1..k-1.
    """
    if value is None:
        return {}
    if not hasattr(value, "items"):
        raise TrajectoryError(
            f"`interior_derivatives` must be a mapping {{(waypoint, order): values}}, got {value!r}."
        )
    out: dict[tuple[int, int], np.ndarray] = {}
    for key, val in value.items():
        try:
            j, r = key
        except (TypeError, ValueError):
            raise TrajectoryError(f"`interior_derivatives` keys must be (waypoint, order) pairs, got {key!r}.") from None
        if isinstance(j, bool) or not isinstance(j, numbers.Integral) or not 1 <= j <= n_waypoints - 2:
            raise TrajectoryError(
                f"`interior_derivatives` waypoint index must be an interior index in [1, {n_waypoints - 2}], got {j!r}."
            )
        if isinstance(r, bool) or not isinstance(r, numbers.Integral) or not 1 <= r <= k - 1:
            raise TrajectoryError(
                f"`interior_derivatives` order must be in [1, {k - 1}] for order={k}, got {r!r} at waypoint {j}."
            )
        v = np.array(val, dtype=float).reshape(-1)
        if v.shape != (d,) or not np.all(np.isfinite(v)):
            raise TrajectoryError(
                f"`interior_derivatives[{(int(j), int(r))}]` must be {d} finite values, got {val!r}."
            )
        out[(int(j), int(r))] = v
    return out


def falling(n: int, r_max: int) -> np.ndarray:
    """``F[r, i] = i! / (i - r)!`` (0 for i < r), ``(r_max + 1, n + 1)``: d^r tau^i = F[r, i] tau^(i-r)."""
    F = np.zeros((r_max + 1, n + 1))
    i = np.arange(n + 1, dtype=float)
    F[0] = 1.0
    for r in range(1, r_max + 1):
        F[r] = F[r - 1] * (i - (r - 1))
    # For i < r the product has passed through the factor (i - i) = 0 and stays 0.
    return F


def check_deriv(k: object) -> int:
    return check_int("k", k, 0)


class Evaluable:
    """Mixin: ``__call__`` and ``flat`` over ``derivatives(t_flat, orders) -> (M, len(orders), d)``.

    Subclasses provide ``durations``, ``knots``, ``dim`` and ``derivatives``.
    """

    __slots__ = ()

    @property
    def duration(self) -> float:
        """T [s], the total duration ``sum(durations)``."""
        return float(self.knots[-1])

    def _set_cost(self, axis_cost: np.ndarray) -> None:
        """Freeze the per-axis cost (44) and its sum; an overflow is an error, not inf."""
        if not np.all(np.isfinite(axis_cost)):
            raise TrajectoryError("the cost (44) overflows float64 for these coefficients; rescale positions or time.")
        axis_cost.setflags(write=False)
        object.__setattr__(self, "axis_cost", axis_cost)
        object.__setattr__(self, "cost", float(axis_cost.sum()))

    def _times(self, t: object, clamp: bool) -> tuple[np.ndarray, tuple]:
        try:
            tt = np.asarray(t, dtype=float)
        except (TypeError, ValueError):
            raise TrajectoryError(f"`t` must be numeric times in s, got {t!r}.") from None
        if not np.all(np.isfinite(tt)):
            raise TrajectoryError(f"`t` must be finite, got {float(tt[~np.isfinite(tt)].ravel()[0])!r}.")
        T = self.duration
        if not clamp:
            tol = _T_ROUNDOFF * T
            bad = (tt < -tol) | (tt > T + tol)
            if np.any(bad):
                raise TrajectoryError(
                    f"`t` must lie in [0, {T!r}] s (the trajectory duration), got {float(tt[bad].ravel()[0])!r}; "
                    "pass clamp=True to hold the end states."
                )
        return np.clip(tt, 0.0, T), tt.shape

    def __call__(self, t: object, k: int = 0, *, clamp: bool = False) -> np.ndarray:
        """k-th time derivative at times t.

        Parameters
        ----------
        t : float or array (...)
            Times [s] in [0, T] (see ``clamp``).
        k : int
            Derivative order >= 0; orders above the basis degree return zeros.
        clamp : bool
            Clamp t to [0, T] instead of raising outside it.

        Returns
        -------
        (..., d) array
            d^k x / dt^k [m / s^k]; ``(d,)`` for scalar t.
        """
        r = check_deriv(k)
        tt, shape = self._times(t, clamp)
        out = self.derivatives(tt.reshape(-1), (r,))[:, 0, :]
        return out.reshape(shape + (self.dim,))

    def flat(self, t: object, *, clamp: bool = False) -> np.ndarray:
        """Flat flag: derivatives 0..6 of the load position, ``(..., 7, d)`` [m / s^j].

        This is the input of the flatness maps (paper Sec. III; Remark 2: the moment M needs
        the 6th derivative of x_L).
        """
        tt, shape = self._times(t, clamp)
        out = self.derivatives(tt.reshape(-1), tuple(range(N_FLAT)))
        return out.reshape(shape + (N_FLAT, self.dim))
