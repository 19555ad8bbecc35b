"""Planar differential flatness: load position x_L -> state, input and tension (Lemma 1).

Conventions of :mod:`slung_ctrl.models.planar` (paper (17)): the plane is (x, z) with
e3 = [0, 1], p = [sin phi_L, -cos phi_L], R e3 = [-sin phi_Q, cos phi_Q], x_Q = x_L - l p (1).

The map, with a := xddot_L + g e3 (every derivative carried by :mod:`.jets`):

* (24): T p = -m_L a, so T = m_L |a| and p = -a / |a|            (derivatives 0..4)
* (1):  x_Q = x_L - l p                                          (derivatives 0..4)
* (22)+(24): F := f R e3 = m_Q (xddot_Q + g e3) + m_L a; f = |F|  (derivatives 0..2)
* phi_L = atan2(p_x, -p_z), phi_Q = atan2(-F_x, F_z)
* (20): M = J_Q phiddot_Q, which needs x_L^(6) (Remark 2).

Angles are returned in (-pi, pi]; their derivatives do not depend on the branch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, FlatnessError, ShapeError
from ..models import planar as _model
from ..params import Vehicle
from . import jets

__all__ = ["PlanarFlag", "flag", "state_and_input", "FLAT_ORDER", "SINGULAR_RTOL"]

#: Number of load-position derivatives the map needs (0..6): M needs x_L^(6) (Remark 2).
FLAT_ORDER = 6
#: Relative threshold for the singular points: T <= SINGULAR_RTOL m_L g (load in free fall)
#: and |F| <= SINGULAR_RTOL (m_Q + m_L) g (zero thrust) are rejected.
SINGULAR_RTOL = 1e-9
_MAX_LISTED = 5


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanarFlag:
    """Flat flag of the planar system: the flat output and everything it determines.

    Batch shape ``(...)`` first; the axis after it, where present, is the derivative order.

    Attributes
    ----------
    x_L : (..., 7, 2) array
        Load position [m] and its derivatives 0..6 (the flat output).
    x_Q : (..., 5, 2) array
        Quadrotor position x_Q = x_L - l p (1) and derivatives 0..4.
    p : (..., 5, 2) array
        Cable unit vector from quadrotor to load and derivatives 0..4.
    phi_L : (..., 5) array
        Load angle [rad], p = [sin phi_L, -cos phi_L], derivatives 0..4.
    phi_Q : (..., 3) array
        Quadrotor roll [rad], R e3 = [-sin phi_Q, cos phi_Q], derivatives 0..2.
    tension : (..., 5) array
        Cable tension T [N] and derivatives 0..4.
    thrust : (..., 3) array
        Thrust magnitude f [N] and derivatives 0..2.
    force : (..., 3, 2) array
        Thrust vector F = f R e3 [N] and derivatives 0..2.
    moment : (...) array
        Moment M = J_Q phiddot_Q [N m], eq. (20).
    state : (..., 8) array
        Taut state in the order of :mod:`slung_ctrl.models.planar`.
    input : (..., 2) array
        Input u = [f, M].
    state_dot : (..., 8) array
        Exact time derivative of ``state`` along the flat trajectory (the next derivative of
        each jet); equals ``models.planar.rhs(state, input)``.
    """

    x_L: np.ndarray
    x_Q: np.ndarray
    p: np.ndarray
    phi_L: np.ndarray
    phi_Q: np.ndarray
    tension: np.ndarray
    thrust: np.ndarray
    force: np.ndarray
    moment: np.ndarray
    state: np.ndarray
    input: np.ndarray
    state_dot: np.ndarray

    def __post_init__(self) -> None:
        batch = np.shape(self.moment)
        want = {"x_L": (7, 2), "x_Q": (5, 2), "p": (5, 2), "phi_L": (5,), "phi_Q": (3,),
                "tension": (5,), "thrust": (3,), "force": (3, 2), "moment": (),
                "state": (_model.N_X,), "input": (_model.N_U,), "state_dot": (_model.N_X,)}
        for name, core in want.items():
            shape = np.shape(getattr(self, name))
            if shape != batch + core:
                raise ShapeError(f"PlanarFlag.{name} must have shape {batch + core}, got {shape}.")


# ----------------------------------------------------------------------------- helpers
# Shared with flatness.spatial.

def _param(value: object, rank: int) -> np.ndarray | float:
    """A vehicle field broadcastable against a jet of the given rank (batch-first)."""
    v = np.asarray(value, dtype=float)
    return float(v) if v.ndim == 0 else v.reshape(v.shape + (1,) * (rank + 1))


def batch_shape(flat_batch: tuple, vehicle: Vehicle) -> tuple:
    """Batch shape of the result: the flat output's, broadcast with batched vehicle fields.

    Parameters
    ----------
    flat_batch : tuple of int
        Batch shape of the flat output (its shape without the derivative and space axes).
    vehicle : Vehicle
        Parameters; ``quad_mass``, ``load_mass``, ``cable_length``, ``gravity`` and
        ``planar_inertia`` may be arrays ``(B,)``.

    Returns
    -------
    tuple of int
        The broadcast batch shape.

    Raises
    ------
    ConfigError
        The shapes do not broadcast.
    """
    fields = ("quad_mass", "load_mass", "cable_length", "gravity")
    try:
        return np.broadcast_shapes(flat_batch, np.shape(vehicle.planar_inertia),
                                   *(np.shape(getattr(vehicle, n)) for n in fields))
    except ValueError:
        raise ShapeError(f"the batch shape of `flat` {flat_batch} does not broadcast with the "
                          "batched vehicle fields.") from None


def check_times(t: object, batch: tuple) -> np.ndarray | None:
    """``t`` as float times broadcastable to ``batch`` (only to name singular samples), or None.

    Parameters
    ----------
    t : array_like or None
        Sample times [s], used only in error messages.
    batch : tuple of int
        Batch shape of the result.

    Returns
    -------
    np.ndarray or None
        ``t`` broadcast to ``batch`` (a read-only view), or ``None`` when ``t`` is ``None``.

    Raises
    ------
    ConfigError
        ``t`` does not broadcast to ``batch``.
    """
    if t is None:
        return None
    try:
        return np.broadcast_to(np.asarray(t, dtype=float), batch)
    except ValueError:
        raise ShapeError(f"`t` must broadcast to the batch shape {batch}, got shape {np.shape(t)}.") from None


def check_min_tension(min_tension: object) -> float:
    """``min_tension`` [N] as a finite float >= 0; ConfigError otherwise.

    Parameters
    ----------
    min_tension : object
        Smallest cable tension T [N] accepted as taut.

    Returns
    -------
    float
        ``min_tension`` as a float.

    Raises
    ------
    ConfigError
        ``min_tension`` is not a number, is negative, NaN or infinite.
    """
    try:
        mt = float(min_tension)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"`min_tension` must be a number >= 0 N, got {min_tension!r}.") from None
    if not mt >= 0.0 or not np.isfinite(mt):
        raise ConfigError(f"`min_tension` must be a finite number >= 0 N, got {min_tension!r}.")
    return mt


def raise_where(bad: np.ndarray, what: str, t: np.ndarray | None) -> None:
    """Raise FlatnessError if any sample of the boolean batch mask ``bad`` is set.

    Parameters
    ----------
    bad : np.ndarray of bool
        Batch mask of singular samples.
    what : str
        What is singular, the start of the message.
    t : np.ndarray or None
        Sample times [s] broadcastable with ``bad``; when given, the message lists the times of
        the first offending samples too.

    Raises
    ------
    FlatnessError
        Some entry of ``bad`` is true; the message names how many samples and the first batch
        indices (and times).
    """
    bad = np.asarray(bad) if t is None else np.broadcast_to(bad, np.broadcast_shapes(np.shape(bad), t.shape))
    if not np.any(bad):
        return
    idx = np.argwhere(bad)
    first = [tuple(int(i) for i in row) for row in idx[:_MAX_LISTED]]
    more = ", ..." if len(idx) > _MAX_LISTED else ""
    where = ", ".join(str(i) for i in first) + more
    msg = f"{what} at {len(idx)} of {bad.size} samples; first batch indices: {where}"
    if t is not None:
        times = np.broadcast_to(t, bad.shape)[tuple(idx[:_MAX_LISTED].T)]
        msg += " (t = " + ", ".join(f"{ti:.6g}" for ti in times) + more + " s)"
    raise FlatnessError(msg + ".")


def tension_and_direction(a: np.ndarray, vehicle: Vehicle, min_tension: float, t) -> tuple:
    """(24): T p = -m_L a with a = xddot_L + g e3 a vector jet; returns (T, p).

    Parameters
    ----------
    a : np.ndarray
        Vector jet of a = xddot_L + g e3, shape ``(..., K+1, d)`` (d = 2 or 3) [m/s^2 and its
        derivatives].
    vehicle : Vehicle
        Parameters; m_L = ``load_mass`` and g = ``gravity`` are used.
    min_tension : float
        Smallest tension [N] accepted; below it (or below ``SINGULAR_RTOL`` m_L g) is singular.
    t : np.ndarray or None
        Sample times [s] for the error message.

    Returns
    -------
    tension : np.ndarray
        Scalar jet of T = m_L |a| [N], shape ``(..., K+1)``.
    p : np.ndarray
        Vector jet of the cable unit vector p = -a / |a| from quadrotor to load,
        shape ``(..., K+1, d)``.

    Raises
    ------
    FlatnessError
        T is at or below the threshold at some sample (load near free fall).
    """
    ml, g = vehicle.load_mass, vehicle.gravity
    threshold = np.maximum(SINGULAR_RTOL * np.asarray(ml) * g, min_tension)
    # Check the value before the jet recursions divide by |a|.
    raise_where(~(np.asarray(ml) * np.linalg.norm(a[..., 0, :], axis=-1) > threshold),
                 f"cable tension T = m_L |xddot_L + g e3| <= {np.max(threshold):.3g} N "
                 "(load near free fall: p undefined, or below `min_tension`)", t)
    n = jets.norm(a)
    tension = _param(ml, 0) * n
    p = -jets.scale(jets.reciprocal(n), a)
    return tension, p


def thrust_vector(x_l: np.ndarray, p: np.ndarray, a: np.ndarray, vehicle: Vehicle, t) -> tuple:
    """(1), (22)+(24): x_Q jet and F = f R e3 = m_Q (xddot_Q + g e3) + m_L a; returns (x_Q, F, f).

    Parameters
    ----------
    x_l : np.ndarray
        Vector jet of the load position x_L [m], shape ``(..., K_L+1, d)``.
    p : np.ndarray
        Vector jet of the cable unit vector p (quadrotor to load), shape ``(..., K+1, d)``.
    a : np.ndarray
        Vector jet of a = xddot_L + g e3, shape ``(..., K+1, d)``.
    vehicle : Vehicle
        Parameters; m_Q, m_L, l and g are used.
    t : np.ndarray or None
        Sample times [s] for the error message.

    Returns
    -------
    x_q : np.ndarray
        Vector jet of x_Q = x_L - l p [m], shape ``(..., K+1, d)`` with K = order of ``p``.
    force : np.ndarray
        Vector jet of the thrust vector F = f R e3 [N], shape ``(..., K-1, d)``.
    f : np.ndarray
        Scalar jet of the thrust magnitude f = |F| [N], shape ``(..., K-1)``.

    Raises
    ------
    FlatnessError
        |F| is at or below ``SINGULAR_RTOL`` (m_Q + m_L) g at some sample (attitude undefined).
    """
    mq, ml, l, g = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length, vehicle.gravity
    K = jets.order(p, 1)
    x_q = x_l[..., :K + 1, :] - _param(l, 1) * p
    ge3 = np.zeros(x_l.shape[-1])
    ge3[-1] = g
    # F = m_Q (xddot_Q + g e3) - T p, with -T p = m_L a from (24).
    force = _param(mq, 1) * (jets.diff(x_q, 2, rank=1) + jets.constant(ge3, K - 2)) \
        + _param(ml, 1) * a[..., :K - 1, :]
    threshold = SINGULAR_RTOL * np.asarray(mq + ml) * g
    raise_where(~(np.linalg.norm(force[..., 0, :], axis=-1) > threshold),
                 f"thrust |F| = |m_Q (xddot_Q + g e3) + m_L (xddot_L + g e3)| <= {np.max(threshold):.3g} N "
                 "(zero thrust: R e3 undefined)", t)
    return x_q, force, jets.norm(force)


def accel_plus_gravity(x_l: np.ndarray, g: float) -> np.ndarray:
    """a = xddot_L + g e3 as a vector jet of order K - 2.

    Parameters
    ----------
    x_l : np.ndarray
        Vector jet of the load position x_L [m], shape ``(..., K+1, d)``, K >= 2; the last
        space axis is vertical (e3).
    g : float
        Gravity [m/s^2].

    Returns
    -------
    np.ndarray
        Vector jet of a [m/s^2 and its derivatives], shape ``(..., K-1, d)``.
    """
    a = jets.diff(x_l, 2, rank=1).copy()
    a[..., 0, -1] += g
    return a


# ------------------------------------------------------------------------------- public

def flag(flat: np.ndarray, vehicle: Vehicle, *, t: np.ndarray | None = None,
         min_tension: float = 0.0) -> PlanarFlag:
    """Flat output x_L and derivatives -> full planar flag (Lemma 1, Remark 2).

    Parameters
    ----------
    flat : (..., K+1, 2) array, K >= 6
        Load position [x_L, z_L] [m] and its time derivatives 0..K; only 0..6 are used.
    vehicle : Vehicle
        Fields may be ``(B,)`` arrays broadcasting against the batch shape.
    t : (...) array, optional
        Sample times [s], used only to name the offending samples in errors.
    min_tension : float
        Reject samples whose tension falls to or below this value [N] (default 0: only the
        free-fall singularity T ~ 0 is rejected).

    Returns
    -------
    PlanarFlag

    Raises
    ------
    ShapeError
        ``flat`` or ``t`` of the wrong shape.
    ConfigError
        Malformed ``min_tension``.
    FlatnessError
        T <= max(1e-9 m_L g, min_tension) (load in free fall, xddot_L = -g e3: p undefined),
        or |F| ~ 0 (zero thrust); the message counts the samples and names the first ones.
    """
    x_l = jets.as_jet("flat", flat, rank=1, min_order=FLAT_ORDER, dim=2)[..., :FLAT_ORDER + 1, :]
    min_tension = check_min_tension(min_tension)
    batch = batch_shape(x_l.shape[:-2], vehicle)
    t = check_times(t, batch)
    x_l = np.broadcast_to(x_l, batch + x_l.shape[-2:])
    a = accel_plus_gravity(x_l, vehicle.gravity)                     # (..., 5, 2)
    tension, p = tension_and_direction(a, vehicle, min_tension, t)    # (..., 5), (..., 5, 2)
    x_q, force, f = thrust_vector(x_l, p, a, vehicle, t)             # (..., 5, 2), (..., 3, 2)
    phi_l = jets.atan2(p[..., 0], -p[..., 1])                          # (..., 5)
    phi_q = jets.atan2(-force[..., 0], force[..., 1])                  # (..., 3)
    moment = np.asarray(vehicle.planar_inertia) * phi_q[..., 2]        # (20)

    shape = np.broadcast_shapes(batch, np.shape(moment))
    state = np.stack([x_l[..., 0, 0], x_l[..., 0, 1], phi_l[..., 0], phi_q[..., 0],
                      x_l[..., 1, 0], x_l[..., 1, 1], phi_l[..., 1], phi_q[..., 1]], axis=-1)
    state_dot = np.stack([x_l[..., 1, 0], x_l[..., 1, 1], phi_l[..., 1], phi_q[..., 1],
                          x_l[..., 2, 0], x_l[..., 2, 1], phi_l[..., 2], phi_q[..., 2]], axis=-1)
    u = np.stack([f[..., 0], moment], axis=-1)
    b = lambda arr, core: np.broadcast_to(arr, shape + core).copy()  # noqa: E731
    return PlanarFlag(x_L=b(x_l, (7, 2)), x_Q=b(x_q, (5, 2)), p=b(p, (5, 2)), phi_L=b(phi_l, (5,)),
                      phi_Q=b(phi_q, (3,)), tension=b(tension, (5,)), thrust=b(f, (3,)),
                      force=b(force, (3, 2)), moment=b(moment, ()), state=b(state, (8,)),
                      input=b(u, (2,)), state_dot=b(state_dot, (8,)))


def state_and_input(flat: np.ndarray, vehicle: Vehicle, t: np.ndarray | None = None, *,
                    min_tension: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Flat output -> (taut state x (..., 8), input u = [f, M] (..., 2)).

    See :func:`flag` for the arguments and errors; ``x`` is in the order of
    :mod:`slung_ctrl.models.planar`: [x_L, z_L, phi_L, phi_Q, xdot_L, zdot_L, phidot_L, phidot_Q].

    Parameters
    ----------
    flat : (..., K+1, 2) array, K >= 6
        Load position [x_L, z_L] [m] and its time derivatives 0..K.
    vehicle : Vehicle
        The plant (fields may be (B,) arrays).
    t : (...) array, optional
        Sample times [s], used only in error messages.
    min_tension : float
        Smallest accepted tension T [N] (default 0).

    Returns
    -------
    x : (..., 8) array
        Taut state.
    u : (..., 2) array
        Input [f, M] ([N], [N m]).

    Raises
    ------
    ConfigError, FlatnessError
        As :func:`flag`.
    """
    fl = flag(flat, vehicle, t=t, min_tension=min_tension)
    return fl.state, fl.input
