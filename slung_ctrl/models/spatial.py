"""3D quadrotor with a cable-suspended load (paper Sec. II-A/B, eqs. (5)-(16), corrected).

Conventions: e3 = [0, 0, 1] points up; p in S^2 is the unit vector from the quadrotor to the
load; x_Q = x_L - L p (eq. (1)); R in SO(3) maps body to inertial axes and the thrust acts
along R e3; Omega is the body angular velocity; J = ``vehicle.inertia_matrix``.

Taut state (``N_X = 24``, on SE(3) x TS^2)::

    x = [x_L (3), v_L (3), p (3), omega (3), R (9, row-major), Omega (3)]

with ``omega . p = 0`` (erratum M4). Slack state (``N_XS = 24``, on SE(3) x R^3)::

    xs = [x_L (3), v_L (3), x_Q (3), v_Q (3), R (9, row-major), Omega (3)]

Input ``u = [f, M_1, M_2, M_3]``: thrust [N] and body moment [N m] (``N_U = 4``).

Taut dynamics (5)-(10)::

    xdot_L = v_L                                                           (5)
    (m_Q + m_L)(vdot_L + g e3) = (p . f R e3 - m_Q L (pdot . pdot)) p      (6)
    pdot = omega x p                                                       (7)
    m_Q L omegadot = -p x f R e3          (valid on omega . p = 0, M4)     (8)
    Rdot = R hat(Omega)                                                    (9)
    J Omegadot + Omega x J Omega = M                                       (10)

Slack dynamics (11)-(16): the load falls freely, m_L(vdot_L + g e3) = 0, and the quadrotor
obeys m_Q(vdot_Q + g e3) = f R e3 with (15)-(16) as (9)-(10).

The planar model :mod:`slung_ctrl.models.planar` is this model restricted to the (y, z)
plane with roll about the 3D x axis (:func:`from_planar`, :func:`to_planar`).

All functions take arrays with any leading batch shape ``(..., n)``; vehicle fields may be
``(B,)`` arrays that broadcast against it.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..errors import ConfigError, ShapeError
from ..params import Vehicle
from .cable import check_restitution, impulse
from .integrators import rk4_step
from . import planar

__all__ = [
    "N_X", "N_U", "N_XS",
    "IX_L", "IV_L", "IP", "IOMEGA_L", "IR", "IOMEGA_Q",
    "IS_X_L", "IS_V_L", "IS_X_Q", "IS_V_Q", "IS_R", "IS_OMEGA_Q",
    "hat", "project_rotation",
    "rhs", "tension", "rhs_slack", "quad_position", "quad_velocity",
    "energy", "energy_slack", "input_power", "input_power_slack",
    "taut_to_slack", "slack_to_taut", "cable_gap", "separation_rate", "impact",
    "project", "project_slack", "step", "step_slack", "integrate", "integrate_slack",
    "from_planar", "to_planar", "from_planar_slack", "to_planar_slack",
    "from_planar_input", "to_planar_input",
]

N_X, N_U, N_XS = 24, 4, 24

# Taut state slices.
IX_L = slice(0, 3)
IV_L = slice(3, 6)
IP = slice(6, 9)
IOMEGA_L = slice(9, 12)
IR = slice(12, 21)
IOMEGA_Q = slice(21, 24)

# Slack state slices.
IS_X_L = slice(0, 3)
IS_V_L = slice(3, 6)
IS_X_Q = slice(6, 9)
IS_V_Q = slice(9, 12)
IS_R = slice(12, 21)
IS_OMEGA_Q = slice(21, 24)

_NS_TOL = 1e-3  # max |R^T R - I| below which project_rotation uses Newton-Schulz

UFn = Callable[[object, np.ndarray], np.ndarray]


# --------------------------------------------------------------------------- input checks

def _check_last(name: str, a: object, n: int) -> np.ndarray:
    try:
        arr = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(f"`{name}` must be a float array of shape (..., {n}), got {type(a).__name__}.") from None
    if arr.ndim == 0 or arr.shape[-1] != n:
        raise ShapeError(f"`{name}` must have shape (..., {n}), got {arr.shape}.")
    return arr


def vehicle_arrays(vehicle: object) -> tuple:
    """(m_Q, m_L, L, g, J) as arrays; J has shape (..., 3, 3).

    Parameters
    ----------
    vehicle : Vehicle
        Parameters; any field may be batched ``(B,)``, and a batched scalar inertia ``(B,)``
        becomes an isotropic ``(B, 3, 3)``.

    Returns
    -------
    m_q, m_l, length, g : np.ndarray
        Quadrotor mass m_Q [kg], load mass m_L [kg], cable length L [m], gravity g [m/s^2],
        each of shape ``()`` or ``(B,)``.
    J : np.ndarray
        Quadrotor inertia [kg m^2], shape ``(3, 3)`` or ``(B, 3, 3)``.

    Raises
    ------
    ConfigError
        ``vehicle`` is not a :class:`~slung_ctrl.params.Vehicle`.
    """
    if not isinstance(vehicle, Vehicle):
        raise ConfigError(f"`vehicle` must be a slung_ctrl.Vehicle, got {type(vehicle).__name__}.")
    J = vehicle.quad_inertia
    if isinstance(J, np.ndarray) and J.ndim == 1:
        # A batched scalar inertia (B,) is isotropic per sample: (B, 3, 3).
        J = J[:, None, None] * np.eye(3)
    else:
        J = vehicle.inertia_matrix
    return (np.asarray(vehicle.quad_mass), np.asarray(vehicle.load_mass),
            np.asarray(vehicle.cable_length), np.asarray(vehicle.gravity), J)


def _broadcast(vehicle_parts: tuple, *named: tuple) -> tuple:
    """Broadcast state/input arrays and vehicle fields to one batch shape (ShapeError if not)."""
    shapes = [a.shape[:-1] for _, a in named] + [np.shape(v) for v in vehicle_parts[:4]]
    shapes.append(vehicle_parts[4].shape[:-2])
    try:
        batch = np.broadcast_shapes(*shapes)
    except ValueError:
        desc = ", ".join(f"`{n}` {a.shape}" for n, a in named)
        raise ShapeError(
            f"batch shapes must broadcast: got {desc} and vehicle parameter shapes "
            f"{[np.shape(v) for v in vehicle_parts[:4]]}."
        ) from None
    return batch, tuple(np.broadcast_to(a, batch + a.shape[-1:]) for _, a in named)


# --------------------------------------------------------------------------- SO(3) helpers

def hat(v: np.ndarray) -> np.ndarray:
    """Hat map R^3 -> so(3), hat(a) b = a x b; shape (..., 3) -> (..., 3, 3).

    Parameters
    ----------
    v : (..., 3) array
        The vector a.

    Returns
    -------
    (..., 3, 3) array
        The skew-symmetric matrix hat(a).
    """
    v = _check_last("v", v, 3)
    z = np.zeros_like(v[..., 0])
    a, b, c = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([z, -c, b, c, z, -a, -b, a, z], axis=-1).reshape(v.shape[:-1] + (3, 3))


def project_rotation(R: np.ndarray) -> np.ndarray:
    """Nearest rotation (Frobenius norm) to each R, shape (..., 3, 3), with det = +1.

    Polar decomposition by SVD, R = U S V^T -> U diag(1, 1, det(U V^T)) V^T; the sign flip
    sits on the smallest singular value, so a reflection maps to the closest rotation. Inputs
    already within 1e-3 of SO(3) (every integrator step) take a Newton-Schulz fast path with
    the same limit.

    Parameters
    ----------
    R : (..., 3, 3) array
        Matrices to project.

    Returns
    -------
    (..., 3, 3) array
        The nearest rotations.

    Raises
    ------
    ConfigError
        ``R`` is not of shape (..., 3, 3).
    """
    R = np.asarray(R, dtype=float)
    if R.ndim < 2 or R.shape[-2:] != (3, 3):
        raise ShapeError(f"`R` must have shape (..., 3, 3), got {R.shape}.")
    err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(initial=0.0)
    if err < _NS_TOL and np.all(np.linalg.det(R) > 0.0):
        # Fast path after an integrator step: the Newton-Schulz iteration
        # R <- R (3 I - R^T R) / 2 converges quadratically to the same polar factor
        # (error e -> ~0.75 e^2: 1e-3 -> 1e-6 -> 1e-12 -> 1e-16), ~10x cheaper than SVD.
        for _ in range(3):
            R = 0.5 * R @ (3.0 * np.eye(3) - np.swapaxes(R, -1, -2) @ R)
        return R
    U, _, Vt = np.linalg.svd(R)
    d = np.sign(np.linalg.det(U @ Vt))
    U = U.copy()
    U[..., :, 2] *= d[..., None]
    return U @ Vt


def _rot(x: np.ndarray, sl: slice) -> np.ndarray:
    return x[..., sl].reshape(x.shape[:-1] + (3, 3))


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (np.cross has ~40 us of overhead per call).

    Parameters
    ----------
    a, b : np.ndarray
        Vectors, shape ``(..., 3)``; the batch axes broadcast.

    Returns
    -------
    np.ndarray
        a x b, shape ``(..., 3)``.
    """
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a . b over the last axis.

    Parameters
    ----------
    a, b : np.ndarray
        Vectors, shape ``(..., n)``; the batch axes broadcast.

    Returns
    -------
    np.ndarray
        a . b, shape ``(...)``.
    """
    return np.sum(a * b, axis=-1)


def matvec(A: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A v over the last axes: (..., n, m) times (..., m).

    Parameters
    ----------
    A : np.ndarray
        Matrices, shape ``(..., n, m)``.
    v : np.ndarray
        Vectors, shape ``(..., m)``; the batch axes broadcast with ``A``'s.

    Returns
    -------
    np.ndarray
        A v, shape ``(..., n)``.
    """
    return (A @ v[..., None])[..., 0]


def _attitude_rates(R: np.ndarray, Om: np.ndarray, M: np.ndarray, J: np.ndarray) -> tuple:
    """(9)/(15) Rdot = R hat(Omega), flattened; (10)/(16) Omegadot = J^-1 (M - Omega x J Omega)."""
    Rdot = (R @ hat(Om)).reshape(R.shape[:-2] + (9,))
    Omdot = matvec(np.linalg.inv(J), M - cross(Om, matvec(J, Om)))
    return Rdot, Omdot


# --------------------------------------------------------------------------- taut mode

def rhs(x: np.ndarray, u: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Taut-cable dynamics xdot = F(x, u), paper (5)-(10).

    Parameters
    ----------
    x : (..., 24) array
        Taut state ``[x_L, v_L, p, omega, R (row-major), Omega]`` [m, m/s, -, rad/s, -, rad/s].
    u : (..., 4) array
        Input ``[f, M]`` [N, N m].
    vehicle : Vehicle
        Fields may be ``(B,)`` arrays broadcasting against the batch.

    Returns
    -------
    (..., 24) array
        Time derivative of the state.

    Notes
    -----
    (8) as printed, m_Q L omegadot = -p x f R e3, is exact only on omega . p = 0 (erratum M4):
    differentiating omega = p x pdot gives omegadot = p x pddot, and Newton-Euler (22)-(24)
    give m_Q L p x pddot = -p x f R e3. Off that set the printed form moves p wrongly. We add
    (omega . p)(omega x p), which is zero on omega . p = 0, keeps omega . p constant
    (d/dt(omega . p) = omegadot . p + omega . pdot = 0) and makes the normal part
    omega - (omega . p) p obey the Newton-Euler law for any omega, so RK4 stages that
    leave the constraint set still move p correctly.
    """
    x = _check_last("x", x, N_X)
    u = _check_last("u", u, N_U)
    mq, ml, l, g, J = vehicle_arrays(vehicle)
    batch, (x, u) = _broadcast((mq, ml, l, g, J), ("x", x), ("u", u))
    p, w, Om = x[..., IP], x[..., IOMEGA_L], x[..., IOMEGA_Q]
    R = _rot(x, IR)
    fRe3 = u[..., 0, None] * R[..., :, 2]
    pdot = cross(w, p)                                                     # (7)
    # (6): the load accelerates along p only (the cable force and the p-part of the thrust).
    a_p = (dot(p, fRe3) - mq * l * dot(pdot, pdot)) / (mq + ml)
    out = np.empty(batch + (N_X,))
    out[..., IX_L] = x[..., IV_L]                                             # (5)
    out[..., IV_L] = a_p[..., None] * p
    out[..., IV_L.stop - 1] -= g
    out[..., IP] = pdot
    # (8) with the erratum-M4 term that vanishes on omega . p = 0 (see Notes).
    out[..., IOMEGA_L] = (-cross(p, fRe3) / (mq * l)[..., None]
                          + dot(w, p)[..., None] * pdot)
    out[..., IR], out[..., IOMEGA_Q] = _attitude_rates(R, Om, u[..., 1:], J)  # (9), (10)
    return out


def tension(x: np.ndarray, u: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Cable tension T [N] of the taut model, shape (...,) (not printed in the paper; erratum M3).

    T = m_L / (m_Q + m_L) * (-p . f R e3 + m_Q L |pdot|^2), from (22)-(24): (24) gives
    m_L(vdot_L + g e3) = -T p, and (6) gives the p-component of vdot_L + g e3.

    Parameters
    ----------
    x : (..., 24) array
        Taut state.
    u : (..., 4) array
        Input [f, M_1, M_2, M_3] ([N], [N m]).
    vehicle : Vehicle
        m_Q, m_L [kg], L [m]; fields may be (B,) arrays.

    Returns
    -------
    (...) array
        T [N]; negative values mean the taut model would need a compressive cable force.
    """
    x = _check_last("x", x, N_X)
    u = _check_last("u", u, N_U)
    mq, ml, l, g, J = vehicle_arrays(vehicle)
    _, (x, u) = _broadcast((mq, ml, l, g, J), ("x", x), ("u", u))
    p = x[..., IP]
    pdot = cross(x[..., IOMEGA_L], p)
    fRe3 = u[..., 0, None] * _rot(x, IR)[..., :, 2]
    return ml / (mq + ml) * (-dot(p, fRe3) + mq * l * dot(pdot, pdot))


def quad_position(x: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """x_Q = x_L - L p (paper (1)) [m], shape (..., 3).

    Parameters
    ----------
    x : (..., 24) array
        Taut state.
    vehicle : Vehicle
        Supplies L [m].

    Returns
    -------
    (..., 3) array
        x_Q [m].
    """
    x = _check_last("x", x, N_X)
    parts = vehicle_arrays(vehicle)
    _, (x,) = _broadcast(parts, ("x", x))
    return x[..., IX_L] - parts[2][..., None] * x[..., IP]


def quad_velocity(x: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """v_Q = v_L - L pdot with pdot = omega x p (derivative of (1), (7)) [m/s], shape (..., 3).

    Parameters
    ----------
    x : (..., 24) array
        Taut state.
    vehicle : Vehicle
        Supplies L [m].

    Returns
    -------
    (..., 3) array
        v_Q [m/s].
    """
    x = _check_last("x", x, N_X)
    parts = vehicle_arrays(vehicle)
    _, (x,) = _broadcast(parts, ("x", x))
    return x[..., IV_L] - parts[2][..., None] * cross(x[..., IOMEGA_L], x[..., IP])


def _rot_energy(Om: np.ndarray, J: np.ndarray) -> np.ndarray:
    return 0.5 * dot(Om, matvec(J, Om))


def energy(x: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Total mechanical energy T + U of the taut system, paper (2)-(3) [J], shape (...,).

    Parameters
    ----------
    x : (..., 24) array
        Taut state.
    vehicle : Vehicle
        m_Q, m_L [kg], L [m], g [m/s^2], J [kg m^2].

    Returns
    -------
    (...) array
        Kinetic plus potential energy [J] (zero potential at z = 0).
    """
    x = _check_last("x", x, N_X)
    mq, ml, l, g, J = vehicle_arrays(vehicle)
    vq = quad_velocity(x, vehicle)
    zq = quad_position(x, vehicle)[..., 2]
    vl = x[..., IV_L]
    kin = 0.5 * ml * dot(vl, vl) + 0.5 * mq * dot(vq, vq) + _rot_energy(x[..., IOMEGA_Q], J)
    return kin + g * (ml * x[..., IX_L.stop - 1] + mq * zq)


def input_power(x: np.ndarray, u: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Power of the inputs, f (R e3 . v_Q) + M . Omega [W]; equals d(energy)/dt along (5)-(10).

    The cable force does no net work: T p . (v_Q - v_L) = -T L p . pdot = 0.

    Parameters
    ----------
    x : (..., 24) array
        Taut state.
    u : (..., 4) array
        Input [f, M_1, M_2, M_3] ([N], [N m]).
    vehicle : Vehicle
        Supplies L [m].

    Returns
    -------
    (...) array
        Power [W].
    """
    x = _check_last("x", x, N_X)
    u = _check_last("u", u, N_U)
    vq = quad_velocity(x, vehicle)
    return u[..., 0] * dot(_rot(x, IR)[..., :, 2], vq) + dot(u[..., 1:], x[..., IOMEGA_Q])


# --------------------------------------------------------------------------- slack mode

def rhs_slack(xs: np.ndarray, u: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Zero-tension dynamics, paper (11)-(16): load in free fall, free quadrotor.

    Parameters
    ----------
    xs : (..., 24) array
        Slack state ``[x_L, v_L, x_Q, v_Q, R (row-major), Omega]``.
    u : (..., 4) array
        Input ``[f, M]`` [N, N m].
    vehicle : Vehicle

    Returns
    -------
    (..., 24) array
    """
    xs = _check_last("xs", xs, N_XS)
    u = _check_last("u", u, N_U)
    mq, ml, l, g, J = vehicle_arrays(vehicle)
    batch, (xs, u) = _broadcast((mq, ml, l, g, J), ("xs", xs), ("u", u))
    R = _rot(xs, IS_R)
    out = np.empty(batch + (N_XS,))
    out[..., IS_X_L] = xs[..., IS_V_L]                                       # (11)
    out[..., IS_V_L] = 0.0                                                    # (12)
    out[..., IS_V_L.stop - 1] = -g
    out[..., IS_X_Q] = xs[..., IS_V_Q]                                       # (13)
    out[..., IS_V_Q] = u[..., 0, None] * R[..., :, 2] / mq[..., None]        # (14)
    out[..., IS_V_Q.stop - 1] -= g
    out[..., IS_R], out[..., IS_OMEGA_Q] = _attitude_rates(R, xs[..., IS_OMEGA_Q], u[..., 1:], J)
    return out


def energy_slack(xs: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Total mechanical energy in the slack mode [J], shape (...,).

    Parameters
    ----------
    xs : (..., 24) array
        Slack state.
    vehicle : Vehicle
        m_Q, m_L [kg], g [m/s^2], J [kg m^2].

    Returns
    -------
    (...) array
        Kinetic plus potential energy [J].
    """
    xs = _check_last("xs", xs, N_XS)
    mq, ml, l, g, J = vehicle_arrays(vehicle)
    vl, vq = xs[..., IS_V_L], xs[..., IS_V_Q]
    kin = 0.5 * ml * dot(vl, vl) + 0.5 * mq * dot(vq, vq) + _rot_energy(xs[..., IS_OMEGA_Q], J)
    return kin + g * (ml * xs[..., IS_X_L.stop - 1] + mq * xs[..., IS_X_Q.stop - 1])


def input_power_slack(xs: np.ndarray, u: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Input power in the slack mode, f (R e3 . v_Q) + M . Omega [W].

    Parameters
    ----------
    xs : (..., 24) array
        Slack state.
    u : (..., 4) array
        Input [f, M_1, M_2, M_3] ([N], [N m]).
    vehicle : Vehicle
        Unused (kept for the signature shared with :func:`input_power`).

    Returns
    -------
    (...) array
        Power [W].
    """
    xs = _check_last("xs", xs, N_XS)
    u = _check_last("u", u, N_U)
    return (u[..., 0] * dot(_rot(xs, IS_R)[..., :, 2], xs[..., IS_V_Q])
            + dot(u[..., 1:], xs[..., IS_OMEGA_Q]))


# --------------------------------------------------------------------------- mode transitions

def taut_to_slack(x: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Transition map Delta_1 (taut -> slack): a change of coordinates, no jump in velocity.

    Parameters
    ----------
    x : (..., 24) array
        Taut state.
    vehicle : Vehicle
        Supplies L [m].

    Returns
    -------
    (..., 24) array
        The slack state with the same positions, velocities and attitude.
    """
    x = _check_last("x", x, N_X)
    xq, vq = quad_position(x, vehicle), quad_velocity(x, vehicle)
    batch = np.broadcast_shapes(x.shape[:-1], xq.shape[:-1])
    xs = np.empty(batch + (N_XS,))
    xs[..., IS_X_L], xs[..., IS_V_L] = x[..., IX_L], x[..., IV_L]
    xs[..., IS_X_Q], xs[..., IS_V_Q] = xq, vq
    xs[..., IS_R], xs[..., IS_OMEGA_Q] = x[..., IR], x[..., IOMEGA_Q]
    return xs


def _relative(xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return xs[..., IS_X_L] - xs[..., IS_X_Q], xs[..., IS_V_L] - xs[..., IS_V_Q]


def slack_to_taut(xs: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Coordinates of a slack state in the taut chart (map used by Delta_2 after :func:`impact`).

    p = r / |r| with r = x_L - x_Q, and omega = p x (v_L - v_Q) / L, so that
    pdot = omega x p = (v_L - v_Q)_normal / L and the taut v_Q = v_L - L pdot reproduces the
    slack v_Q up to its radial component, which :func:`impact` with e = 0 has removed.
    x_L, v_L, R and Omega are copied; the taut x_Q = x_L - L p equals the slack one on the
    guard |r| = L. Undefined (NaN) at r = 0.

    Parameters
    ----------
    xs : (..., 24) array
        Slack state, on the guard |x_L - x_Q| = L after :func:`impact`.
    vehicle : Vehicle
        Supplies L [m].

    Returns
    -------
    (..., 24) array
        Taut state.
    """
    xs = _check_last("xs", xs, N_XS)
    parts = vehicle_arrays(vehicle)
    _, (xs,) = _broadcast(parts, ("xs", xs))
    l = parts[2]
    r, v = _relative(xs)
    p = r / np.sqrt(dot(r, r))[..., None]
    w = cross(p, v) / l[..., None]
    batch = np.broadcast_shapes(xs.shape[:-1], w.shape[:-1])
    x = np.empty(batch + (N_X,))
    x[..., IX_L], x[..., IV_L] = xs[..., IS_X_L], xs[..., IS_V_L]
    x[..., IP], x[..., IOMEGA_L] = p, w
    x[..., IR], x[..., IOMEGA_Q] = xs[..., IS_R], xs[..., IS_OMEGA_Q]
    return x


def cable_gap(xs: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """|x_L - x_Q| - L [m]: the slack -> taut guard (zero at re-tension), shape (...,).

    Parameters
    ----------
    xs : (..., 24) array
        Slack state.
    vehicle : Vehicle
        Supplies L [m].

    Returns
    -------
    (...) array
        The gap [m]; negative while slack.
    """
    xs = _check_last("xs", xs, N_XS)
    parts = vehicle_arrays(vehicle)
    _, (xs,) = _broadcast(parts, ("xs", xs))
    r, _ = _relative(xs)
    return np.sqrt(dot(r, r)) - parts[2]


def separation_rate(xs: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """s = d/dt |x_L - x_Q| [m/s]: positive while the load moves away from the quadrotor.

    ``vehicle`` is only type-checked (kept for the same signature as the other guards).

    Parameters
    ----------
    xs : (..., 24) array
        Slack state (x_L != x_Q).
    vehicle : Vehicle
        Only type-checked.

    Returns
    -------
    (...) array
        s [m/s].
    """
    xs = _check_last("xs", xs, N_XS)
    vehicle_arrays(vehicle)
    r, v = _relative(xs)
    return dot(r, v) / np.sqrt(dot(r, r))


def impact(xs: np.ndarray, vehicle: Vehicle, restitution: float = 0.0) -> np.ndarray:
    """Cable-jerk impulse at re-tension (slack state in, slack state out); as planar.impact.

    An impulse J_imp along n = (x_L - x_Q)/|x_L - x_Q| acts on the load (-J_imp n) and on the
    quadrotor (+J_imp n), so total linear momentum is conserved exactly. With separation rate
    s = n . (v_L - v_Q) > 0 the post-impact rate is -e s, giving J_imp = (1 + e) mu s with
    mu = m_Q m_L / (m_Q + m_L); kinetic energy drops by (1 - e^2) mu s^2 / 2 >= 0. No impulse
    while approaching (s <= 0). Attitude and body rates are unchanged.

    Parameters
    ----------
    xs : (..., 24) array
        Slack state at the guard.
    vehicle : Vehicle
    restitution : float
        Coefficient of restitution e in [0, 1]; 0 (default) is a perfectly inelastic jerk after
        which the cable stays taut.

    Returns
    -------
    (..., 24) array
        Post-impact slack state.
    """
    xs = _check_last("xs", xs, N_XS)
    e = check_restitution(restitution)
    mq, ml, l, g, J = vehicle_arrays(vehicle)
    batch, (xs,) = _broadcast((mq, ml, l, g, J), ("xs", xs))
    r, v = _relative(xs)
    dv_l, dv_q = impulse(r, v, mq, ml, e)
    out = np.array(xs, dtype=float)
    out[..., IS_V_L] += dv_l
    out[..., IS_V_Q] += dv_q
    return out


# --------------------------------------------------------------------------- projection, stepping

def project(x: np.ndarray) -> np.ndarray:
    """Project a taut state onto the constraint set: |p| = 1, omega . p = 0, R in SO(3).

    omega loses its component along p, which leaves pdot = omega x p unchanged; R goes to its
    nearest rotation (:func:`project_rotation`). Other entries are copied.

    Parameters
    ----------
    x : (..., 24) array
        Taut state, possibly off the constraint set after an integrator step.

    Returns
    -------
    (..., 24) array
        The projected state.
    """
    x = _check_last("x", x, N_X)
    out = np.array(x, dtype=float)
    p = x[..., IP] / np.sqrt(dot(x[..., IP], x[..., IP]))[..., None]
    w = x[..., IOMEGA_L]
    out[..., IP] = p
    out[..., IOMEGA_L] = w - dot(w, p)[..., None] * p
    out[..., IR] = project_rotation(_rot(x, IR)).reshape(x.shape[:-1] + (9,))
    return out


def project_slack(xs: np.ndarray) -> np.ndarray:
    """Project the attitude of a slack state onto SO(3); other entries are copied.

    Parameters
    ----------
    xs : (..., 24) array
        Slack state.

    Returns
    -------
    (..., 24) array
        The state with R replaced by its nearest rotation.
    """
    xs = _check_last("xs", xs, N_XS)
    out = np.array(xs, dtype=float)
    out[..., IS_R] = project_rotation(_rot(xs, IS_R)).reshape(xs.shape[:-1] + (9,))
    return out


def _rk4(f: Callable, proj: Callable, x: np.ndarray, u_fn: UFn, t, h, vehicle: Vehicle) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    h = np.asarray(h, dtype=float)
    fx = lambda tt, xx: f(xx, u_fn(tt, xx), vehicle)  # noqa: E731
    return proj(rk4_step(fx, x, t, h, h[..., None]))


def step(x: np.ndarray, u_fn: UFn, t: float, h: float, vehicle: Vehicle) -> np.ndarray:
    """One classical RK4 step of the taut model (5)-(10), followed by :func:`project`.

    Parameters
    ----------
    x : (..., 24) array
        Taut state at time t.
    u_fn : callable
        ``u_fn(t, x) -> (..., 4)`` input; called at the four RK4 stage times and stage states,
        so a time-varying feedforward is sampled exactly and feedback sees the stage state.
    t, h : float or array broadcasting against the batch
        Time and step size [s].
    vehicle : Vehicle

    Returns
    -------
    (..., 24) array
        Projected state at t + h.
    """
    x = _check_last("x", x, N_X)
    return _rk4(rhs, project, x, u_fn, t, h, vehicle)


def step_slack(xs: np.ndarray, u_fn: UFn, t: float, h: float, vehicle: Vehicle) -> np.ndarray:
    """One RK4 step of the slack model (11)-(16), followed by :func:`project_slack`.

    Parameters
    ----------
    xs : (..., 24) array
        Slack state at time t.
    u_fn : callable
        ``u_fn(t, xs) -> (..., 4)`` input, called at the four RK4 stage times and states.
    t, h : float or array broadcasting against the batch
        Time and step size [s].
    vehicle : Vehicle
        The plant.

    Returns
    -------
    (..., 24) array
        Projected slack state at t + h.
    """
    xs = _check_last("xs", xs, N_XS)
    return _rk4(rhs_slack, project_slack, xs, u_fn, t, h, vehicle)


def _integrate(stepper: Callable, name: str, n: int, x0, u_fn: UFn, t_grid, vehicle) -> np.ndarray:
    x = _check_last(name, x0, n)
    t = np.asarray(t_grid, dtype=float)
    if t.ndim != 1 or t.size < 1 or not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0.0):
        raise ConfigError(f"`t_grid` must be a finite, strictly increasing 1-D array, got {t_grid!r}.")
    out = [np.array(x, dtype=float)]
    for k in range(t.size - 1):  # loop over time only; the batch is vectorised
        out.append(stepper(out[-1], u_fn, t[k], t[k + 1] - t[k], vehicle))
    batch = np.broadcast_shapes(*(o.shape for o in out))
    return np.stack([np.broadcast_to(o, batch) for o in out], axis=-2)


def integrate(x0: np.ndarray, u_fn: UFn, t_grid: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Taut states at every time of ``t_grid`` by :func:`step` with h = grid spacing.

    Parameters
    ----------
    x0 : (..., 24) array
        Initial taut state at ``t_grid[0]`` (returned unprojected as the first sample).
    u_fn : callable
        ``u_fn(t, x) -> (..., 4)``.
    t_grid : (T,) array
        Strictly increasing times [s].
    vehicle : Vehicle

    Returns
    -------
    (..., T, 24) array
    """
    return _integrate(step, "x0", N_X, x0, u_fn, t_grid, vehicle)


def integrate_slack(xs0: np.ndarray, u_fn: UFn, t_grid: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Slack states at every time of ``t_grid`` by :func:`step_slack`; shape (..., T, 24).

    Parameters
    ----------
    xs0 : (..., 24) array
        Initial slack state at ``t_grid[0]``.
    u_fn : callable
        ``u_fn(t, xs) -> (..., 4)``.
    t_grid : (T,) array
        Strictly increasing times [s].
    vehicle : Vehicle
        The plant.

    Returns
    -------
    (..., T, 24) array
        The slack trajectory.
    """
    return _integrate(step_slack, "xs0", N_XS, xs0, u_fn, t_grid, vehicle)


# --------------------------------------------------------------------------- planar embedding

def _rot_x(phi: np.ndarray) -> np.ndarray:
    """Rx(phi), row-major flattened, shape (..., 9); Rx e3 = [0, -sin phi, cos phi] (paper (17))."""
    c, s = np.cos(phi), np.sin(phi)
    z, o = np.zeros_like(phi), np.ones_like(phi)
    return np.stack([o, z, z, z, c, -s, z, s, c], axis=-1)


def _e1(a: np.ndarray) -> np.ndarray:
    z = np.zeros_like(a)
    return np.stack([a, z, z], axis=-1)


def _yz(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack([np.zeros_like(a), a, b], axis=-1)


def from_planar(x_planar: np.ndarray, vehicle: Vehicle | None = None) -> np.ndarray:
    """Embed a planar taut state (planar.py order) in the 3D taut chart; shape (..., 8) -> (..., 24).

    Plane (x, z) -> 3D (y, z); p = (0, sin phi_L, -cos phi_L); omega = phidot_L e1;
    R = Rx(phi_Q); Omega = phidot_Q e1. ``vehicle`` is unused (accepted for symmetry).

    Parameters
    ----------
    x_planar : (..., 8) array
        Planar taut state.
    vehicle : Vehicle, optional
        Unused.

    Returns
    -------
    (..., 24) array
        The 3D taut state.
    """
    xp = _check_last("x_planar", x_planar, planar.N_X)
    x = np.empty(xp.shape[:-1] + (N_X,))
    x[..., IX_L] = _yz(xp[..., planar.XL], xp[..., planar.ZL])
    x[..., IV_L] = _yz(xp[..., planar.VXL], xp[..., planar.VZL])
    phi_l = xp[..., planar.PHI_L]
    x[..., IP] = _yz(np.sin(phi_l), -np.cos(phi_l))
    x[..., IOMEGA_L] = _e1(xp[..., planar.DPHI_L])
    x[..., IR] = _rot_x(xp[..., planar.PHI_Q])
    x[..., IOMEGA_Q] = _e1(xp[..., planar.DPHI_Q])
    return x


def to_planar(x3d: np.ndarray) -> np.ndarray:
    """Planar taut state of a 3D state in the (y, z) plane; out-of-plane parts are dropped.

    phi_L = atan2(p_y, -p_z), phi_Q = atan2(R_32, R_22) (angles in (-pi, pi]);
    phidot_L = omega_x, phidot_Q = Omega_x. Inverse of :func:`from_planar` on planar states.

    Parameters
    ----------
    x3d : (..., 24) array
        3D taut state.

    Returns
    -------
    (..., 8) array
        Planar taut state.
    """
    x = _check_last("x3d", x3d, N_X)
    xp = np.empty(x.shape[:-1] + (planar.N_X,))
    xp[..., planar.XL], xp[..., planar.ZL] = x[..., 1], x[..., 2]
    xp[..., planar.VXL], xp[..., planar.VZL] = x[..., IV_L.start + 1], x[..., IV_L.start + 2]
    xp[..., planar.PHI_L] = np.arctan2(x[..., IP.start + 1], -x[..., IP.start + 2])
    xp[..., planar.PHI_Q] = np.arctan2(x[..., IR.start + 7], x[..., IR.start + 4])
    xp[..., planar.DPHI_L] = x[..., IOMEGA_L.start]
    xp[..., planar.DPHI_Q] = x[..., IOMEGA_Q.start]
    return xp


def from_planar_slack(xs_planar: np.ndarray, vehicle: Vehicle | None = None) -> np.ndarray:
    """Embed a planar slack state in the 3D slack chart; shape (..., 10) -> (..., 24).

    Parameters
    ----------
    xs_planar : (..., 10) array
        Planar slack state.
    vehicle : Vehicle, optional
        Unused (accepted for symmetry with :func:`from_planar`).

    Returns
    -------
    (..., 24) array
        The 3D slack state.
    """
    xp = _check_last("xs_planar", xs_planar, planar.N_XS)
    xs = np.empty(xp.shape[:-1] + (N_XS,))
    xs[..., IS_X_L] = _yz(xp[..., planar.S_XL], xp[..., planar.S_ZL])
    xs[..., IS_V_L] = _yz(xp[..., planar.S_VXL], xp[..., planar.S_VZL])
    xs[..., IS_X_Q] = _yz(xp[..., planar.S_XQ], xp[..., planar.S_ZQ])
    xs[..., IS_V_Q] = _yz(xp[..., planar.S_VXQ], xp[..., planar.S_VZQ])
    xs[..., IS_R] = _rot_x(xp[..., planar.S_PHI_Q])
    xs[..., IS_OMEGA_Q] = _e1(xp[..., planar.S_DPHI_Q])
    return xs


def to_planar_slack(xs3d: np.ndarray) -> np.ndarray:
    """Planar slack state of a 3D slack state in the (y, z) plane; shape (..., 24) -> (..., 10).

    Parameters
    ----------
    xs3d : (..., 24) array
        3D slack state.

    Returns
    -------
    (..., 10) array
        Planar slack state; out-of-plane parts are dropped.
    """
    xs = _check_last("xs3d", xs3d, N_XS)
    xp = np.empty(xs.shape[:-1] + (planar.N_XS,))
    for (iy, iz), sl in (((planar.S_XL, planar.S_ZL), IS_X_L), ((planar.S_VXL, planar.S_VZL), IS_V_L),
                         ((planar.S_XQ, planar.S_ZQ), IS_X_Q), ((planar.S_VXQ, planar.S_VZQ), IS_V_Q)):
        xp[..., iy], xp[..., iz] = xs[..., sl.start + 1], xs[..., sl.start + 2]
    xp[..., planar.S_PHI_Q] = np.arctan2(xs[..., IS_R.start + 7], xs[..., IS_R.start + 4])
    xp[..., planar.S_DPHI_Q] = xs[..., IS_OMEGA_Q.start]
    return xp


def from_planar_input(u_planar: np.ndarray) -> np.ndarray:
    """Planar input [f, M] -> 3D input [f, M, 0, 0] (roll moment about the 3D x axis).

    Parameters
    ----------
    u_planar : (..., 2) array
        Planar input [f, M] ([N], [N m]).

    Returns
    -------
    (..., 4) array
        3D input.
    """
    up = _check_last("u_planar", u_planar, planar.N_U)
    u = np.zeros(up.shape[:-1] + (N_U,))
    u[..., :2] = up
    return u


def to_planar_input(u3d: np.ndarray) -> np.ndarray:
    """3D input [f, M1, M2, M3] -> planar input [f, M1].

    Parameters
    ----------
    u3d : (..., 4) array
        3D input [f, M_1, M_2, M_3].

    Returns
    -------
    (..., 2) array
        Planar input [f, M_1].
    """
    u = _check_last("u3d", u3d, N_U)
    return np.array(u[..., :2], dtype=float)
