"""Planar quadrotor with a cable-suspended load (paper Sec. II-C, eqs. (17)-(20), corrected).

Conventions (paper (17)): the plane is (x, z) with e3 = [0, 1]; p = [sin phi_L, -cos phi_L]
is the unit vector from the quadrotor to the load; R e3 = [-sin phi_Q, cos phi_Q];
x_Q = x_L - l p (eq. (1)). This is the (y, z) plane of the 3D model with roll about the
3D x axis, so that ``spatial`` restricted to that plane equals this module.

Taut state (``N_X = 8``)::

    x = [x_L, z_L, phi_L, phi_Q, xdot_L, zdot_L, phidot_L, phidot_Q]

Slack state (``N_XS = 10``; the load is in free fall, paper (11)-(16))::

    xs = [x_L, z_L, x_Q, z_Q, phi_Q, xdot_L, zdot_L, xdot_Q, zdot_Q, phidot_Q]

Input ``u = [f, M]``: thrust [N] and moment [N m]. All functions take arrays with any
leading batch shape; vehicle fields may be arrays that broadcast against it.
"""

from __future__ import annotations

import numpy as np

from ..errors import ShapeError
from ..params import Vehicle
from .cable import check_restitution, impulse

__all__ = [
    "N_X", "N_U", "N_XS",
    "XL", "ZL", "PHI_L", "PHI_Q", "VXL", "VZL", "DPHI_L", "DPHI_Q",
    "S_XL", "S_ZL", "S_XQ", "S_ZQ", "S_PHI_Q", "S_VXL", "S_VZL", "S_VXQ", "S_VZQ", "S_DPHI_Q",
    "rhs", "tension", "rhs_slack", "quad_position", "quad_velocity", "cable_direction",
    "energy", "energy_slack", "input_power", "input_power_slack",
    "taut_to_slack", "slack_to_taut", "cable_gap", "separation_rate", "impact",
]

N_X, N_U, N_XS = 8, 2, 10
XL, ZL, PHI_L, PHI_Q, VXL, VZL, DPHI_L, DPHI_Q = range(N_X)
S_XL, S_ZL, S_XQ, S_ZQ, S_PHI_Q, S_VXL, S_VZL, S_VXQ, S_VZQ, S_DPHI_Q = range(N_XS)


def _check_last(name: str, a: np.ndarray, n: int) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.ndim == 0 or a.shape[-1] != n:
        raise ShapeError(f"`{name}` must have shape (..., {n}), got {a.shape}.")
    return a


def rhs(x: np.ndarray, u: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Taut-cable dynamics xdot = F(x, u), paper (18)-(20) corrected.

    (18) corrected (erratum M1): (m_Q + m_L)(vdot_L + g e3) = -(f cos(phi_Q - phi_L) + m_Q l phidot_L^2) p
    (19) corrected (erratum M2): m_Q l phiddot_L = f sin(phi_Q - phi_L)
    (20):                        J_Q phiddot_Q = M

    Parameters
    ----------
    x : (..., 8) array
        Taut state.
    u : (..., 2) array
        Input [f, M].
    vehicle : Vehicle

    Returns
    -------
    (..., 8) array
        Time derivative of the state.
    """
    x = _check_last("x", x, N_X)
    u = _check_last("u", u, N_U)
    mq, ml, l, g = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length, vehicle.gravity
    J = vehicle.planar_inertia
    # Work on component planes (n, *batch) so every ufunc writes contiguous memory; the
    # result is returned as a (..., 8) view. This halves the memory traffic of the batch.
    xt, ut = np.moveaxis(x, -1, 0), np.moveaxis(u, -1, 0)
    phi_l, phi_q, dphi_l = xt[PHI_L], xt[PHI_Q], xt[DPHI_L]
    f, M = ut[0], ut[1]
    d = phi_q - phi_l
    # (18): acceleration along p; p.(f R e3) = -f cos(phi_Q - phi_L), hence the minus sign.
    a_p = f * np.cos(d)
    a_p += (mq * l) * dphi_l * dphi_l
    a_p *= -1.0 / (mq + ml)
    out = np.empty((N_X,) + np.broadcast_shapes(x.shape[:-1], u.shape[:-1]))
    out[XL:PHI_Q + 1] = xt[VXL:DPHI_Q + 1]
    np.multiply(a_p, np.sin(phi_l), out=out[VXL, ...])
    np.multiply(a_p, np.cos(phi_l), out=out[VZL, ...])
    np.negative(out[VZL], out=out[VZL, ...])
    out[VZL, ...] -= g
    np.multiply(f, np.sin(d), out=out[DPHI_L, ...])
    out[DPHI_L, ...] /= mq * l
    np.divide(M, J, out=out[DPHI_Q, ...])
    return np.moveaxis(out, 0, -1)


def tension(x: np.ndarray, u: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Cable tension T [N] of the taut model (not printed in the paper; erratum M3).

    T = m_L / (m_Q + m_L) * (f cos(phi_Q - phi_L) + m_Q l phidot_L^2), from (22)-(24).

    Parameters
    ----------
    x : (..., 8) array
        Taut state.
    u : (..., 2) array
        Input [f, M] ([N], [N m]).
    vehicle : Vehicle
        m_Q, m_L [kg], l [m]; fields may broadcast against the batch.

    Returns
    -------
    (...) array
        T [N]; negative values mean the taut model's tension would be compressive (the cable
        goes slack).
    """
    x = _check_last("x", x, N_X)
    u = _check_last("u", u, N_U)
    mq, ml, l = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length
    dphi_l = x[..., DPHI_L]
    return ml / (mq + ml) * (u[..., 0] * np.cos(x[..., PHI_Q] - x[..., PHI_L]) + mq * l * dphi_l * dphi_l)


def cable_direction(phi_l: np.ndarray) -> np.ndarray:
    """p = [sin phi_L, -cos phi_L], shape (..., 2) (paper (17)).

    Parameters
    ----------
    phi_l : (...) array
        Load angle phi_L [rad].

    Returns
    -------
    (..., 2) array
        The unit vector p from the quadrotor to the load.
    """
    phi_l = np.asarray(phi_l, dtype=float)
    return np.stack([np.sin(phi_l), -np.cos(phi_l)], axis=-1)


def quad_position(x: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """x_Q = x_L - l p (paper (1)), shape (..., 2).

    Parameters
    ----------
    x : (..., 8) array
        Taut state.
    vehicle : Vehicle
        Supplies l [m].

    Returns
    -------
    (..., 2) array
        x_Q [m].
    """
    x = _check_last("x", x, N_X)
    l = np.asarray(vehicle.cable_length)[..., None]
    return x[..., XL:ZL + 1] - l * cable_direction(x[..., PHI_L])


def quad_velocity(x: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """v_Q = v_L - l pdot with pdot = phidot_L [cos phi_L, sin phi_L], shape (..., 2).

    Parameters
    ----------
    x : (..., 8) array
        Taut state.
    vehicle : Vehicle
        Supplies l [m].

    Returns
    -------
    (..., 2) array
        v_Q [m/s].
    """
    x = _check_last("x", x, N_X)
    l = np.asarray(vehicle.cable_length)
    w = l * x[..., DPHI_L]
    phi = x[..., PHI_L]
    return np.stack([x[..., VXL] - w * np.cos(phi), x[..., VZL] - w * np.sin(phi)], axis=-1)


def energy(x: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Total mechanical energy T + U of the taut system, paper (2)-(3) [J].

    Parameters
    ----------
    x : (..., 8) array
        Taut state.
    vehicle : Vehicle
        m_Q, m_L [kg], l [m], planar J_Q [kg m^2], g [m/s^2].

    Returns
    -------
    (...) array
        Kinetic plus potential energy [J] (zero potential at z = 0).
    """
    x = _check_last("x", x, N_X)
    mq, ml, g = vehicle.quad_mass, vehicle.load_mass, vehicle.gravity
    vq = quad_velocity(x, vehicle)
    zq = quad_position(x, vehicle)[..., 1]
    kin = 0.5 * ml * (x[..., VXL] ** 2 + x[..., VZL] ** 2) + 0.5 * mq * np.sum(vq * vq, axis=-1)
    kin = kin + 0.5 * vehicle.planar_inertia * x[..., DPHI_Q] ** 2
    return kin + g * (ml * x[..., ZL] + mq * zq)


def input_power(x: np.ndarray, u: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Power of the inputs, f (R e3 . v_Q) + M phidot_Q [W]; equals d(energy)/dt.

    Parameters
    ----------
    x : (..., 8) array
        Taut state.
    u : (..., 2) array
        Input [f, M] ([N], [N m]).
    vehicle : Vehicle
        Supplies l [m].

    Returns
    -------
    (...) array
        Power [W].
    """
    x = _check_last("x", x, N_X)
    u = _check_last("u", u, N_U)
    vq = quad_velocity(x, vehicle)
    phi_q = x[..., PHI_Q]
    return u[..., 0] * (-np.sin(phi_q) * vq[..., 0] + np.cos(phi_q) * vq[..., 1]) + u[..., 1] * x[..., DPHI_Q]


# --------------------------------------------------------------------------- slack mode

def rhs_slack(xs: np.ndarray, u: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Zero-tension dynamics, paper (11)-(16) in the plane: load in free fall, free quadrotor.

    Parameters
    ----------
    xs : (..., 10) array
        Slack state.
    u : (..., 2) array
        Input [f, M] ([N], [N m]).
    vehicle : Vehicle
        m_Q [kg], planar J_Q [kg m^2], g [m/s^2].

    Returns
    -------
    (..., 10) array
        Time derivative of the slack state.
    """
    xs = _check_last("xs", xs, N_XS)
    u = _check_last("u", u, N_U)
    mq, g, J = vehicle.quad_mass, vehicle.gravity, vehicle.planar_inertia
    f, M = u[..., 0], u[..., 1]
    phi_q = xs[..., S_PHI_Q]
    out = np.empty(np.broadcast_shapes(xs.shape, u.shape[:-1] + (N_XS,)))
    out[..., S_XL:S_PHI_Q + 1] = xs[..., S_VXL:S_DPHI_Q + 1]
    out[..., S_VXL] = 0.0
    out[..., S_VZL] = -g
    out[..., S_VXQ] = -f * np.sin(phi_q) / mq
    out[..., S_VZQ] = f * np.cos(phi_q) / mq - g
    out[..., S_DPHI_Q] = M / J
    return out


def energy_slack(xs: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Total mechanical energy in the slack mode [J].

    Parameters
    ----------
    xs : (..., 10) array
        Slack state.
    vehicle : Vehicle
        m_Q, m_L [kg], planar J_Q [kg m^2], g [m/s^2].

    Returns
    -------
    (...) array
        Kinetic plus potential energy [J].
    """
    xs = _check_last("xs", xs, N_XS)
    mq, ml, g = vehicle.quad_mass, vehicle.load_mass, vehicle.gravity
    kin = 0.5 * ml * (xs[..., S_VXL] ** 2 + xs[..., S_VZL] ** 2)
    kin = kin + 0.5 * mq * (xs[..., S_VXQ] ** 2 + xs[..., S_VZQ] ** 2)
    kin = kin + 0.5 * vehicle.planar_inertia * xs[..., S_DPHI_Q] ** 2
    return kin + g * (ml * xs[..., S_ZL] + mq * xs[..., S_ZQ])


def input_power_slack(xs: np.ndarray, u: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Input power in the slack mode, f (R e3 . v_Q) + M phidot_Q [W].

    Parameters
    ----------
    xs : (..., 10) array
        Slack state.
    u : (..., 2) array
        Input [f, M] ([N], [N m]).
    vehicle : Vehicle
        Unused (kept for the signature shared with :func:`input_power`).

    Returns
    -------
    (...) array
        Power [W].
    """
    xs = _check_last("xs", xs, N_XS)
    u = _check_last("u", u, N_U)
    phi_q = xs[..., S_PHI_Q]
    return u[..., 0] * (-np.sin(phi_q) * xs[..., S_VXQ] + np.cos(phi_q) * xs[..., S_VZQ]) + u[..., 1] * xs[..., S_DPHI_Q]


def taut_to_slack(x: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Transition map Delta_1 (taut -> slack): a change of coordinates, no jump in velocity.

    Parameters
    ----------
    x : (..., 8) array
        Taut state.
    vehicle : Vehicle
        Supplies l [m].

    Returns
    -------
    (..., 10) array
        The same configuration and velocities in slack coordinates.
    """
    x = _check_last("x", x, N_X)
    xq, vq = quad_position(x, vehicle), quad_velocity(x, vehicle)
    xs = np.empty(x.shape[:-1] + (N_XS,))
    xs[..., S_XL], xs[..., S_ZL] = x[..., XL], x[..., ZL]
    xs[..., S_XQ], xs[..., S_ZQ] = xq[..., 0], xq[..., 1]
    xs[..., S_PHI_Q] = x[..., PHI_Q]
    xs[..., S_VXL], xs[..., S_VZL] = x[..., VXL], x[..., VZL]
    xs[..., S_VXQ], xs[..., S_VZQ] = vq[..., 0], vq[..., 1]
    xs[..., S_DPHI_Q] = x[..., DPHI_Q]
    return xs


def _relative(xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r = xs[..., [S_XL, S_ZL]] - xs[..., [S_XQ, S_ZQ]]
    v = xs[..., [S_VXL, S_VZL]] - xs[..., [S_VXQ, S_VZQ]]
    return r, v


def cable_gap(xs: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """|x_L - x_Q| - l [m]: the slack -> taut guard (zero at re-tension).

    Parameters
    ----------
    xs : (..., 10) array
        Slack state.
    vehicle : Vehicle
        Supplies l [m].

    Returns
    -------
    (...) array
        The gap [m]; negative while slack.
    """
    xs = _check_last("xs", xs, N_XS)
    r, _ = _relative(xs)
    return np.sqrt(np.sum(r * r, axis=-1)) - vehicle.cable_length


def separation_rate(xs: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """d/dt |x_L - x_Q| [m/s]: positive while the load moves away from the quadrotor.

    Parameters
    ----------
    xs : (..., 10) array
        Slack state (x_L != x_Q).
    vehicle : Vehicle
        Unused (kept for the guard signature).

    Returns
    -------
    (...) array
        The rate [m/s].
    """
    xs = _check_last("xs", xs, N_XS)
    r, v = _relative(xs)
    return np.sum(r * v, axis=-1) / np.sqrt(np.sum(r * r, axis=-1))


def impact(xs: np.ndarray, vehicle: Vehicle, restitution: float = 0.0) -> np.ndarray:
    """Cable-jerk impulse at re-tension (slack state in, slack state out), :mod:`.cable`.

    Total linear momentum is conserved exactly; the separation rate s > 0 becomes -e s and the
    kinetic energy drops by (1 - e^2) mu s^2 / 2, mu = m_Q m_L / (m_Q + m_L).

    Parameters
    ----------
    xs : (..., 10) array
        Slack state at the guard |x_L - x_Q| = l.
    vehicle : Vehicle
        m_Q, m_L [kg].
    restitution : float
        Coefficient of restitution e in [0, 1]; 0 (default) is a perfectly inelastic jerk
        after which the cable stays taut.

    Returns
    -------
    (..., 10) array
        The slack state with the velocities after the impulse.

    Raises
    ------
    ConfigError
        ``restitution`` outside [0, 1] or ``xs`` of the wrong shape.
    """
    xs = _check_last("xs", xs, N_XS)
    e = check_restitution(restitution)
    r, v = _relative(xs)
    dv_l, dv_q = impulse(r, v, vehicle.quad_mass, vehicle.load_mass, e)
    out = xs.copy()
    out[..., [S_VXL, S_VZL]] += dv_l
    out[..., [S_VXQ, S_VZQ]] += dv_q
    return out


def slack_to_taut(xs: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Coordinates of a slack state on the sphere |x_L - x_Q| = l in the taut chart.

    phi_L = atan2(n_x, -n_z) and phidot_L = (n x (v_L - v_Q)) / l use only the velocity
    component normal to the cable (so v_Q = v_L - l pdot is reproduced exactly when that is
    all there is); apply :func:`impact` first so the radial one is zero.

    Parameters
    ----------
    xs : (..., 10) array
        Slack state on (or near) the sphere |x_L - x_Q| = l.
    vehicle : Vehicle
        Supplies l [m].

    Returns
    -------
    (..., 8) array
        Taut state.
    """
    xs = _check_last("xs", xs, N_XS)
    r, v = _relative(xs)
    rn = np.sqrt(np.sum(r * r, axis=-1))
    x = np.empty(xs.shape[:-1] + (N_X,))
    x[..., XL], x[..., ZL] = xs[..., S_XL], xs[..., S_ZL]
    x[..., PHI_L] = np.arctan2(r[..., 0], -r[..., 1])
    x[..., PHI_Q] = xs[..., S_PHI_Q]
    x[..., VXL], x[..., VZL] = xs[..., S_VXL], xs[..., S_VZL]
    # 2-D cross product n x v_rel is the angular rate times the radius (pdot = phidot_L [cos, sin]).
    x[..., DPHI_L] = (r[..., 0] * v[..., 1] - r[..., 1] * v[..., 0]) / (rn * vehicle.cable_length)
    x[..., DPHI_Q] = xs[..., S_DPHI_Q]
    return x
