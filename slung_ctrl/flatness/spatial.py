"""3D differential flatness: (x_L, psi) -> state, input and tension (Lemma 1, Remark 2).

With a := xddot_L + g e3 (every derivative carried by :mod:`.jets`):

* (24): T p = -m_L a, so T = m_L |a| and p = -a / |a|              (derivatives 0..4)
* (1):  x_Q = x_L - L p                                            (derivatives 0..4)
* (22)+(24): F := f R e3 = m_Q (xddot_Q + g e3) + m_L a; f = |F|    (derivatives 0..2)
* yaw construction (the quadrotor flatness of the paper's ref. [9]): b3 = F / |F|,
  b1c = [cos psi, sin psi, 0], b2 = b3 x b1c / |b3 x b1c|, b1 = b2 x b3, R = [b1 b2 b3]
* (9):  hat(Omega) = R^T Rdot; Omegadot = vee(R^T Rddot - hat(Omega)^2) (the jet derivative
  of R^T Rdot, since Rdot^T Rdot = -hat(Omega)^2)
* (23): M = J_Q Omegadot + Omega x J_Q Omega, which needs x_L^(6) (Remark 2).

State (``N_X = 24``), the order of :mod:`slung_ctrl.models.spatial`::

    x = [x_L (3), v_L (3), p (3), omega (3), R (9, row-major), Omega (3)],  omega = p x pdot

Input ``u = [f, M (3)]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ShapeError
from ..models.spatial import N_U, N_X
from ..params import Vehicle
from . import jets
from .planar import (FLAT_ORDER, SINGULAR_RTOL, accel_plus_gravity, batch_shape, check_min_tension,
                     check_times, raise_where, tension_and_direction, thrust_vector)

__all__ = ["SpatialFlag", "attitude_jet", "flag", "state_and_input", "FLAT_ORDER", "SINGULAR_RTOL"]


@dataclass(frozen=True, slots=True, kw_only=True)
class SpatialFlag:
    """Flat flag of the 3D system: the flat outputs and everything they determine.

    Batch shape ``(...)`` first; the axis after it, where present, is the derivative order.

    Attributes
    ----------
    x_L : (..., 7, 3) array
        Load position [m] and derivatives 0..6 (flat output).
    yaw : (..., 3) array
        Yaw psi [rad] and derivatives 0..2 (flat output).
    x_Q : (..., 5, 3) array
        Quadrotor position x_Q = x_L - L p (1) and derivatives 0..4.
    p : (..., 5, 3) array
        Cable unit vector from quadrotor to load and derivatives 0..4.
    omega : (..., 4, 3) array
        Load angular velocity omega = p x pdot [rad/s] and derivatives 0..3.
    tension : (..., 5) array
        Cable tension T [N] and derivatives 0..4.
    thrust : (..., 3) array
        Thrust magnitude f [N] and derivatives 0..2.
    force : (..., 3, 3) array
        Thrust vector F = f R e3 [N] and derivatives 0..2.
    R : (..., 3, 3) array
        Attitude, body to inertial, columns [b1 b2 b3].
    Omega : (..., 3) array
        Body angular velocity [rad/s], hat(Omega) = R^T Rdot.
    Omegadot : (..., 3) array
        Body angular acceleration [rad/s^2].
    moment : (..., 3) array
        M = J_Q Omegadot + Omega x J_Q Omega [N m], eq. (23).
    state : (..., 24) array
        [x_L, v_L, p, omega, R row-major, Omega].
    input : (..., 4) array
        [f, M].
    state_dot : (..., 24) array
        Exact time derivative of ``state`` along the flat trajectory (next derivative of each
        jet); equals ``models.spatial.rhs(state, input)``.
    """

    x_L: np.ndarray
    yaw: np.ndarray
    x_Q: np.ndarray
    p: np.ndarray
    omega: np.ndarray
    tension: np.ndarray
    thrust: np.ndarray
    force: np.ndarray
    R: np.ndarray
    Omega: np.ndarray
    Omegadot: np.ndarray
    moment: np.ndarray
    state: np.ndarray
    input: np.ndarray
    state_dot: np.ndarray

    def __post_init__(self) -> None:
        batch = np.shape(self.moment)[:-1]
        want = {"x_L": (7, 3), "yaw": (3,), "x_Q": (5, 3), "p": (5, 3), "omega": (4, 3),
                "tension": (5,), "thrust": (3,), "force": (3, 3), "R": (3, 3), "Omega": (3,),
                "Omegadot": (3,), "moment": (3,), "state": (N_X,), "input": (N_U,),
                "state_dot": (N_X,)}
        for name, core in want.items():
            shape = np.shape(getattr(self, name))
            if shape != batch + core:
                raise ShapeError(f"SpatialFlag.{name} must have shape {batch + core}, got {shape}.")


def _vee(W: np.ndarray) -> np.ndarray:
    # Skew part only: R^T Rdot is skew up to rounding.
    return 0.5 * np.stack([W[..., 2, 1] - W[..., 1, 2], W[..., 0, 2] - W[..., 2, 0],
                           W[..., 1, 0] - W[..., 0, 1]], axis=-1)


def attitude_jet(force: np.ndarray, f: np.ndarray, psi: np.ndarray, inertia: np.ndarray,
                 t: np.ndarray | None = None) -> tuple:
    """Attitude jet, body rate, its derivative and moment from the thrust-vector and yaw jets.

    The yaw construction of the quadrotor flatness (the paper's ref. [9]): b3 = F/|F|,
    b1c = [cos psi, sin psi, 0], b2 = b3 x b1c / |b3 x b1c|, b1 = b2 x b3, R = [b1 b2 b3];
    hat(Omega) = R^T Rdot (9) and M = J_Q Omegadot + Omega x J_Q Omega (16)/(23). Shared by the
    taut flag below and the free-quadrotor flag of the slack phase.

    Parameters
    ----------
    force : (..., 3, 3) array
        F = f R e3 [N] and its first two derivatives.
    f : (..., 3) array
        |F| [N] and its first two derivatives.
    psi : (..., 3) array
        Yaw [rad] and its first two derivatives.
    inertia : (..., 3, 3) array
        J_Q [kg m^2].
    t : (...) array, optional
        Sample times, only to name singular samples in errors.

    Returns
    -------
    R : (..., 3, 3, 3) array
        R, Rdot, Rddot (index -3 the derivative order; columns b1, b2, b3).
    Omega, Omegadot, moment : (..., 3) arrays
        [rad/s], [rad/s^2], [N m].
    """
    b3 = jets.scale(jets.reciprocal(f), force)                       # (..., 3, 3)
    s, c = jets.sin_cos(psi)
    b1c = np.stack([c, s, np.zeros_like(c)], axis=-1)
    b2_raw = jets.cross(b3, b1c)
    raise_where(~(np.linalg.norm(b2_raw[..., 0, :], axis=-1) > SINGULAR_RTOL),
                 f"yaw construction singular: |b3 x b1c| <= {SINGULAR_RTOL:g} (thrust axis b3 "
                 "parallel to the heading [cos psi, sin psi, 0])", t)
    b2 = jets.normalise(b2_raw)
    b1 = jets.cross(b2, b3)
    R = np.stack([b1, b2, b3], axis=-1)                              # (..., 3, 3, 3): columns
    W = jets.matmul(jets.transpose(R[..., :2, :, :]), jets.diff(R, rank=2))  # hat(Omega) jet, order 1
    Om = _vee(W)                                                     # (..., 2, 3)
    Omega, Omegadot = Om[..., 0, :], Om[..., 1, :]
    J = np.asarray(inertia, dtype=float)
    JOm = np.einsum("...ij,...j->...i", J, Omega)
    moment = np.einsum("...ij,...j->...i", J, Omegadot) + np.cross(Omega, JOm)  # (23)
    return R, Omega, Omegadot, moment


def flag(flat: np.ndarray, yaw: np.ndarray, vehicle: Vehicle, *, t: np.ndarray | None = None,
         min_tension: float = 0.0) -> SpatialFlag:
    """Flat outputs (x_L, psi) and derivatives -> full 3D flag (Lemma 1, Remark 2).

    Parameters
    ----------
    flat : (..., K+1, 3) array, K >= 6
        Load position [m] and its time derivatives 0..K; only 0..6 are used.
    yaw : (..., J+1) array, J >= 2
        Yaw psi [rad] and its derivatives 0..J; only 0..2 are used. The batch shape must
        broadcast with that of ``flat``.
    vehicle : Vehicle
        J_Q is ``vehicle.inertia_matrix`` (a batched scalar ``(B,)`` inertia is isotropic per
        sample); other fields may be ``(B,)`` arrays broadcasting against the batch.
    t : (...) array, optional
        Sample times [s], used only to name the offending samples in errors.
    min_tension : float
        Reject samples whose tension falls to or below this value [N] (default 0).

    Returns
    -------
    SpatialFlag

    Raises
    ------
    ShapeError
        ``flat``, ``yaw`` or ``t`` of the wrong shape.
    ConfigError
        Malformed ``min_tension``.
    FlatnessError
        T <= max(1e-9 m_L g, min_tension) (load in free fall: p undefined), |F| ~ 0 (zero
        thrust), or |b3 x b1c| <= 1e-9 (thrust axis along the yaw heading: R undefined).
    """
    x_l = jets.as_jet("flat", flat, rank=1, min_order=FLAT_ORDER, dim=3)[..., :FLAT_ORDER + 1, :]
    psi = jets.as_jet("yaw", yaw, rank=0, min_order=2)[..., :3]
    min_tension = check_min_tension(min_tension)
    try:
        outputs_batch = np.broadcast_shapes(x_l.shape[:-2], psi.shape[:-1])
    except ValueError:
        raise ShapeError(f"the batch shapes of `flat` {x_l.shape[:-2]} and `yaw` {psi.shape[:-1]} "
                          "must broadcast.") from None
    batch = batch_shape(outputs_batch, vehicle)
    t = check_times(t, batch)
    J = vehicle.quad_inertia
    # J_Q as (..., 3, 3); a batched scalar inertia (B,) is isotropic per sample.
    J = J[:, None, None] * np.eye(3) if isinstance(J, np.ndarray) and J.ndim == 1 else vehicle.inertia_matrix
    x_l = np.broadcast_to(x_l, batch + x_l.shape[-2:])
    psi = np.broadcast_to(psi, batch + psi.shape[-1:])

    a = accel_plus_gravity(x_l, vehicle.gravity)                   # (..., 5, 3)
    tension, p = tension_and_direction(a, vehicle, min_tension, t)  # (..., 5), (..., 5, 3)
    x_q, force, f = thrust_vector(x_l, p, a, vehicle, t)           # (..., 5, 3), (..., 3, 3)

    R, Omega, Omegadot, moment = attitude_jet(force, f, psi, J, t)
    omega = jets.cross(p[..., :4, :], jets.diff(p, rank=1))         # (..., 4, 3)

    R0 = R[..., 0, :, :]
    state = np.concatenate([x_l[..., 0, :], x_l[..., 1, :], p[..., 0, :], omega[..., 0, :],
                            R0.reshape(R0.shape[:-2] + (9,)), Omega], axis=-1)
    R1 = R[..., 1, :, :]
    state_dot = np.concatenate([x_l[..., 1, :], x_l[..., 2, :], p[..., 1, :], omega[..., 1, :],
                                R1.reshape(R1.shape[:-2] + (9,)), Omegadot], axis=-1)
    u = np.concatenate([f[..., :1], moment], axis=-1)
    b = lambda arr, core: np.broadcast_to(arr, batch + core).copy()  # noqa: E731
    return SpatialFlag(x_L=b(x_l, (7, 3)), yaw=b(psi, (3,)), x_Q=b(x_q, (5, 3)), p=b(p, (5, 3)),
                       omega=b(omega, (4, 3)), tension=b(tension, (5,)), thrust=b(f, (3,)),
                       force=b(force, (3, 3)), R=b(R0, (3, 3)), Omega=b(Omega, (3,)),
                       Omegadot=b(Omegadot, (3,)), moment=b(moment, (3,)), state=b(state, (N_X,)),
                       input=b(u, (N_U,)), state_dot=b(state_dot, (N_X,)))


def state_and_input(flat: np.ndarray, yaw: np.ndarray, vehicle: Vehicle, t: np.ndarray | None = None, *,
                    min_tension: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Flat outputs -> (state x (..., 24), input u = [f, M] (..., 4)); see :func:`flag`.

    Parameters
    ----------
    flat : (..., K+1, 3) array, K >= 6
        Load position x_L [m] and its time derivatives 0..K.
    yaw : (..., J+1) array, J >= 2
        Yaw psi [rad] and its derivatives.
    vehicle : Vehicle
        The plant.
    t : (...) array, optional
        Sample times [s], used only in error messages.
    min_tension : float
        Smallest accepted tension T [N] (default 0).

    Returns
    -------
    x : (..., 24) array
        Taut state in the order of :mod:`slung_ctrl.models.spatial`.
    u : (..., 4) array
        Input [f, M_1, M_2, M_3] ([N], [N m]).

    Raises
    ------
    ConfigError, FlatnessError
        As :func:`flag`.
    """
    fl = flag(flat, yaw, vehicle, t=t, min_tension=min_tension)
    return fl.state, fl.input
