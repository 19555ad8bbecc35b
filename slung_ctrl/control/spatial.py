"""A 3D geometric cascade for the load position (beyond the paper: its Sec. IV is planar only).

The three tiers of :mod:`slung_ctrl.control.cascade` lifted to SE(3) x TS^2, with the state
order of :mod:`slung_ctrl.models.spatial`
(x = [x_L, v_L, p, omega, R row-major, Omega], u = [f, M_1, M_2, M_3]). In the vertical plane
of :func:`slung_ctrl.models.spatial.from_planar` ((x, z) -> (y, z), roll about the 3D x axis)
each tier is *exactly* the planar one, so ``control3d`` returns the planar ``control``'s f and,
as M_1, its M (tested to 1e-9).

Tiers (inner to outer)
----------------------
1. Quadrotor attitude on SO(3) (Lee, Leok & McClamroch 2010, gains scaled by J)::

       M = -k_p^Q J e_R - k_d^Q J e_Omega + Omega x J Omega
           - J (hat(Omega) R^T R_c Omega_c - R^T R_c Omegadot_c)
       e_Omega = Omega - R^T R_c Omega_c

   With ``errors="chordal"`` e_R = vee(R_c^T R - R^T R_c) / 2 (Lee's form), which in the plane
   is sin(e_Q) e_1, so it equals (25) only to O(e_Q^3). With ``errors="geodesic"`` (default)
   e_R = vee(log(R_c^T R)), Lee's e_R rescaled by theta / sin(theta) (theta the angle of
   R_c^T R): in the plane it is e_Q e_1 and M_1 = J (-k_p^Q e_Q - k_d^Q edot_Q + phiddot_Q^d),
   exactly (25).
2. Load attitude on S^2. By (8) (on omega . p = 0, erratum M4), m_Q L omegadot = -p x f b3
   with b3 = R e3: only the part of b3 normal to p turns the cable. Asking for
   omegadot = (f / (m_Q L)) w with w normal to p gives b3 = p x w - sqrt(1 - |w|^2) p, so::

       w = Pi_p(-k_p^L e_p - k_d^L e_omega + (m_Q L / f) Pi_p omegadot^d),   Pi_p = I - p p^T
       b3_c = p x w - sqrt(1 - |w|^2) p            (|w| saturated to 1, flagged)

   e_p = theta n / |n| with n = p_d x p and theta = atan2(|n|, p_d . p) (geodesic; ``chordal``:
   e_p = n), e_omega = omega - Pi_p omega^d. In the plane w = v e_1 with v the asin argument
   of (29), and b3_c = R_x(phi_L + asin v) e3: this is (29) (the sign -sqrt picks the branch
   within pi/2 of the cable, as asin does). With the corrected (19) (erratum M2) it gives
   the load the angular acceleration (f / (m_Q L)) w, the 3D form of (47).
3. Load position, (35)-(38) in 3D::

       A = -k_p^x e_x - k_d^x e_v + m_L (xddot_L^d + g e3)                       (37)
       B = m_Q (xddot_Q^d + g e3)                          (38), first line (erratum P3-0)
       f = (A + B) . R e3                                                       (35)
       p_d = -A / |A|                                                           (36)

   ``split="mass_weighted"`` (erratum P3-5) moves the feedback by mass, as in the planar module.

The commanded attitude R_c = [b1_c b2_c b3_c] takes its heading from the planned yaw psi by
the construction of the flatness (the paper's ref. [9], :func:`slung_ctrl.flatness.spatial.attitude_jet`):
b2_c = b3_c x [cos psi, sin psi, 0] / |.|, b1_c = b2_c x b3_c.

Decisions (as in the planar module, erratum P2-8): every rate feedforward is the flat nominal:
omega^d, omegadot^d in tier 2, Omega_c = Omega^d, Omegadot_c = Omegadot^d in tier 1 (the exact
derivatives of b3_c would need fddot, which depends on M). On the nominal with zero error
``control3d`` returns exactly the flat input of :func:`slung_ctrl.flatness.spatial.flag`.
Optional actuator limits: f in [0, f_max] (before tier 2, which then uses the applied thrust),
|M|_2 <= M_max (the moment is scaled, keeping its direction).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ..errors import ConfigError, ShapeError
from ..flatness.spatial import SpatialFlag
from ..models import spatial as _m
from ..models.spatial import cross, dot, matvec, vehicle_arrays
from ..params import Gains, Vehicle
from .cascade import F_FLOOR, SPLITS, ActuatorLimits, as_column, check_gains, check_limits, thrust_split

__all__ = ["ERRORS", "Feedforward3D", "ControlDiagnostics3D", "attitude_command", "quad_attitude_tier3d",
           "load_attitude_tier3d", "load_position_tier3d", "control3d", "check_errors", "SPLITS"]

ERRORS = ("geodesic", "chordal")
#: below this |sin theta| the geodesic rescaling theta / sin(theta) is taken as its limit 1
_SMALL = 1e-12


def check_errors(errors: object) -> str:
    """The attitude-error form, checked to be one of :data:`ERRORS`.

    Parameters
    ----------
    errors : object
        ``"geodesic"`` (exactly the planar tiers in the plane) or ``"chordal"`` (Lee's form).

    Returns
    -------
    str
        ``errors`` unchanged.

    Raises
    ------
    ConfigError
        Any other value.
    """
    if errors not in ERRORS:
        raise ConfigError(f"`errors` must be one of {ERRORS}, got {errors!r}.")
    return errors  # type: ignore[return-value]


def _geodesic_scale(sin_part: np.ndarray, cos_part: np.ndarray) -> np.ndarray:
    """theta / sin(theta) with theta = atan2(|sin_part|, cos_part); 1 where sin(theta) ~ 0, theta ~ 0."""
    s = np.sqrt(dot(sin_part, sin_part))
    theta = np.arctan2(s, cos_part)
    return np.where(s > _SMALL, theta / np.maximum(s, _SMALL), 1.0)


# ------------------------------------------------------------------------------ records

@dataclass(frozen=True, slots=True, kw_only=True)
class Feedforward3D:
    """Nominal quantities the 3D cascade needs, at one or more times (leading shape ``(...)``).

    Attributes
    ----------
    x_l, v_l, a_l : (..., 3) arrays
        x_L^d, xdot_L^d, xddot_L^d [m, m/s, m/s^2].
    a_q : (..., 3) array
        xddot_Q^d [m/s^2], the flat nominal quadrotor acceleration of (38) (first line).
    p, omega, domega : (..., 3) arrays
        Nominal cable direction p^d, its angular velocity omega^d [rad/s] and omegadot^d [rad/s^2].
    R : (..., 3, 3) array
        Nominal attitude R^d.
    Omega, Omegadot : (..., 3) arrays
        Nominal body rate Omega^d [rad/s] and its derivative [rad/s^2].
    yaw : (...) array
        psi^d [rad], the heading of R_c.
    thrust : (...) array
        Nominal f [N].
    moment : (..., 3) array
        Nominal M [N m].
    state : (..., 24) array
        Nominal taut state.
    """

    x_l: np.ndarray
    v_l: np.ndarray
    a_l: np.ndarray
    a_q: np.ndarray
    p: np.ndarray
    omega: np.ndarray
    domega: np.ndarray
    R: np.ndarray
    Omega: np.ndarray
    Omegadot: np.ndarray
    yaw: np.ndarray
    thrust: np.ndarray
    moment: np.ndarray
    state: np.ndarray

    def __post_init__(self) -> None:
        batch = np.shape(self.thrust)
        want = {"x_l": (3,), "v_l": (3,), "a_l": (3,), "a_q": (3,), "p": (3,), "omega": (3,), "domega": (3,),
                "R": (3, 3), "Omega": (3,), "Omegadot": (3,), "yaw": (), "moment": (3,), "state": (_m.N_X,)}
        for name, core in want.items():
            shape = np.shape(getattr(self, name))
            if shape != batch + core:
                raise ShapeError(f"`Feedforward3D.{name}` must have shape {batch + core}, got {shape}.")

    @property
    def shape(self) -> tuple:
        """Leading (time/batch) shape."""
        return np.shape(self.thrust)

    @classmethod
    def from_flag(cls, flag: SpatialFlag) -> "Feedforward3D":
        """From a :class:`slung_ctrl.flatness.spatial.SpatialFlag`.

        Parameters
        ----------
        flag : SpatialFlag
            The flat flag of the nominal 3D load trajectory.

        Returns
        -------
        Feedforward3D
            With the flag's batch shape.

        Raises
        ------
        ConfigError
            ``flag`` is not a SpatialFlag.
        """
        if not isinstance(flag, SpatialFlag):
            raise ConfigError(f"`flag` must be a slung_ctrl.flatness.spatial.SpatialFlag, got {type(flag).__name__}.")
        return cls(x_l=flag.x_L[..., 0, :], v_l=flag.x_L[..., 1, :], a_l=flag.x_L[..., 2, :], a_q=flag.x_Q[..., 2, :],
                   p=flag.p[..., 0, :], omega=flag.omega[..., 0, :], domega=flag.omega[..., 1, :], R=flag.R,
                   Omega=flag.Omega, Omegadot=flag.Omegadot, yaw=flag.yaw[..., 0], thrust=flag.thrust[..., 0],
                   moment=flag.moment, state=flag.state)

    def take(self, index: Any, axis: int = 0) -> "Feedforward3D":
        """The record at ``index`` along a leading ``axis`` (e.g. one time sample).

        Parameters
        ----------
        index : int, slice or array
            Index into the leading axis ``axis``.
        axis : int
            Which leading axis (default 0).

        Returns
        -------
        Feedforward3D
            Every field indexed.
        """
        key = (slice(None),) * axis + (index,)
        return Feedforward3D(**{fl.name: np.asarray(getattr(self, fl.name))[key] for fl in fields(self)})


@dataclass(frozen=True, slots=True, kw_only=True)
class ControlDiagnostics3D:
    """Intermediate quantities of one 3D cascade evaluation (batch shape ``(...)``).

    Attributes
    ----------
    w_norm : (...) array
        |w| of tier 2 before saturation (the planar |v| of (29)); >= 1 violates (30).
    w_saturated, thrust_saturated, moment_saturated : (...) bool arrays
    b3_c : (..., 3) array
        Commanded thrust direction.
    R_c : (..., 3, 3) array
        Commanded attitude.
    p_d : (..., 3) array
        Commanded cable direction (36).
    thrust_cmd : (...) array
        f before the limits [N].
    moment_cmd : (..., 3) array
        M before the limits [N m].
    e_x, e_v : (..., 3) arrays
        Load position and velocity errors [m, m/s].
    e_p, e_omega : (..., 3) arrays
        Tier-2 errors [rad, rad/s] (normal to p).
    e_R, e_Omega : (..., 3) arrays
        Tier-1 errors [rad, rad/s] (body frame).
    A, B : (..., 3) arrays
        (37), (38) [N].
    """

    w_norm: np.ndarray
    w_saturated: np.ndarray
    thrust_saturated: np.ndarray
    moment_saturated: np.ndarray
    b3_c: np.ndarray
    R_c: np.ndarray
    p_d: np.ndarray
    thrust_cmd: np.ndarray
    moment_cmd: np.ndarray
    e_x: np.ndarray
    e_v: np.ndarray
    e_p: np.ndarray
    e_omega: np.ndarray
    e_R: np.ndarray
    e_Omega: np.ndarray
    A: np.ndarray
    B: np.ndarray


# -------------------------------------------------------------------------------- tiers

def attitude_command(b3_c: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """R_c = [b1_c b2_c b3_c] from a thrust direction and a heading (the flatness' yaw construction).

    Parameters
    ----------
    b3_c : (..., 3) array
        Unit thrust direction.
    yaw : (...) array
        psi [rad]; b1c = [cos psi, sin psi, 0].

    Returns
    -------
    (..., 3, 3) array
        Columns b1_c = b2_c x b3_c, b2_c = b3_c x b1c / |b3_c x b1c|, b3_c. Where b3_c is
        parallel to the heading (a 90 deg tilt towards it) the norm is floored, not NaN.
    """
    b3 = np.asarray(b3_c, dtype=float)
    psi = np.asarray(yaw, dtype=float)
    b1d = np.stack(np.broadcast_arrays(np.cos(psi), np.sin(psi), np.zeros_like(psi)), axis=-1)
    b2 = cross(b3, b1d)
    b2 = b2 / np.maximum(np.sqrt(dot(b2, b2)), _SMALL)[..., None]
    b1 = cross(b2, b3)
    return np.stack(np.broadcast_arrays(b1, b2, b3), axis=-1)


def quad_attitude_tier3d(R, Omega, R_c, Omega_c, Omegadot_c, gains_q, inertia, errors: str = "geodesic"):
    """Tier 1 on SO(3): the geometric law whose planar restriction is (25).

    Parameters
    ----------
    R, R_c : (..., 3, 3) arrays
        Attitude and commanded attitude (body to inertial).
    Omega : (..., 3) array
        Body rate [rad/s].
    Omega_c, Omegadot_c : (..., 3) arrays
        Feedforward body rate and acceleration of the command, in the commanded frame.
    gains_q : (k_p^Q, k_d^Q)
        [1/s^2, 1/s], scalars or (B,).
    inertia : (..., 3, 3) array
        J [kg m^2].
    errors : "geodesic" or "chordal"
        e_R = vee(log(R_c^T R)) or vee(R_c^T R - R^T R_c) / 2 (module docstring).

    Returns
    -------
    M, e_R, e_Omega : (..., 3) arrays
        [N m], [rad], [rad/s].
    """
    kp, kd = (as_column(k) for k in gains_q)
    R, Rc = np.asarray(R, dtype=float), np.asarray(R_c, dtype=float)
    Om = np.asarray(Omega, dtype=float)
    E = np.swapaxes(Rc, -1, -2) @ R
    e_R = 0.5 * np.stack([E[..., 2, 1] - E[..., 1, 2], E[..., 0, 2] - E[..., 2, 0], E[..., 1, 0] - E[..., 0, 1]],
                         axis=-1)
    if check_errors(errors) == "geodesic":
        # |e_R| = sin(theta), trace(E) = 1 + 2 cos(theta): rescale to the rotation vector theta n
        e_R = e_R * _geodesic_scale(e_R, 0.5 * (np.trace(E, axis1=-2, axis2=-1) - 1.0))[..., None]
    Et = np.swapaxes(E, -1, -2)                                          # R^T R_c
    Om_c = matvec(Et, np.asarray(Omega_c, dtype=float))
    e_Om = Om - Om_c
    J = np.asarray(inertia, dtype=float)
    JOm = matvec(J, Om)
    ff = cross(Om, Om_c) - matvec(Et, np.asarray(Omegadot_c, dtype=float))
    M = -kp * matvec(J, e_R) - kd * matvec(J, e_Om) + cross(Om, JOm) - matvec(J, ff)
    return M, e_R, e_Om


def load_attitude_tier3d(p, omega, p_d, omega_d, domega_d, thrust, gains_l, quad_mass, cable_length,
                         errors: str = "geodesic"):
    """Tier 2 on S^2: the commanded thrust direction whose planar restriction is (29).

    Parameters
    ----------
    p, omega : (..., 3) arrays
        Cable direction and its angular velocity [rad/s] (omega . p = 0).
    p_d : (..., 3) array
        Commanded cable direction (36).
    omega_d, domega_d : (..., 3) arrays
        Nominal omega^d and omegadot^d (feedforward, erratum P2-8).
    thrust : (...) array
        f [N], the thrust actually applied.
    gains_l : (k_p^L, k_d^L)
    quad_mass, cable_length : float or (...) arrays
        m_Q [kg], L [m].
    errors : "geodesic" or "chordal"

    Returns
    -------
    b3_c : (..., 3) array
        Commanded thrust direction, p x w - sqrt(1 - |w|^2) p.
    w_norm, saturated : (...) arrays
        |w| before saturation and |w| > 1.
    e_p, e_omega : (..., 3) arrays
    """
    kp, kd = (as_column(k) for k in gains_l)
    p = np.asarray(p, dtype=float)
    n = cross(np.asarray(p_d, dtype=float), p)
    e_p = n
    if check_errors(errors) == "geodesic":
        e_p = n * _geodesic_scale(n, dot(p_d, p))[..., None]
    proj = lambda a: a - dot(a, p)[..., None] * p  # noqa: E731  Pi_p: the tangent plane at p
    e_om = np.asarray(omega, dtype=float) - proj(np.asarray(omega_d, dtype=float))
    gain_ff = as_column(np.asarray(quad_mass) * np.asarray(cable_length)) / np.maximum(thrust, F_FLOOR)[..., None]
    w = proj(-kp * e_p - kd * e_om + gain_ff * proj(np.asarray(domega_d, dtype=float)))
    w_norm = np.sqrt(dot(w, w))
    saturated = w_norm > 1.0
    # |w| <= 1 as the planar asin argument is clipped to [-1, 1]
    w = w / np.maximum(w_norm, 1.0)[..., None]
    b3_c = cross(p, w) - np.sqrt(np.maximum(1.0 - dot(w, w), 0.0))[..., None] * p
    return b3_c, w_norm, saturated, e_p, e_om


def load_position_tier3d(x_l, v_l, b3, x_l_d, v_l_d, a_l_d, a_q_d, gains_x, vehicle: Vehicle, split: str):
    """Tier 3, (35)-(38) in 3D: thrust f and commanded cable direction p_d.

    Parameters
    ----------
    x_l, v_l : (..., 3) arrays
        Load position [m] and velocity [m/s].
    b3 : (..., 3) array
        Current thrust axis R e3 (for (35)).
    x_l_d, v_l_d, a_l_d, a_q_d : (..., 3) arrays
        Nominal load position, velocity, acceleration and quadrotor acceleration.
    gains_x : (k_p^x, k_d^x)
        [N/m, N s/m].
    vehicle : Vehicle
    split : "paper" or "mass_weighted"
        Where the feedback enters (erratum P3-5, as :func:`slung_ctrl.control.cascade.load_position_tier`).

    Returns
    -------
    f : (...) array
    p_d, A, B, e_x, e_v : (..., 3) arrays
    """
    e_x = np.asarray(x_l, dtype=float) - x_l_d
    e_v = np.asarray(v_l, dtype=float) - v_l_d
    A, B = thrust_split(e_x, e_v, a_l_d, a_q_d, gains_x, vehicle, split)
    f = dot(A + B, b3)                                                   # (35)
    p_d = -A / np.sqrt(dot(A, A))[..., None]                             # (36)
    return f, p_d, A, B, e_x, e_v


# ------------------------------------------------------------------------------ cascade

def control3d(x: np.ndarray, ff: Feedforward3D, gains: Gains, vehicle: Vehicle, *,
              limits: ActuatorLimits | None = None, split: str,
              errors: str = "geodesic") -> tuple[np.ndarray, ControlDiagnostics3D]:
    """The 3D cascade (load-position mode): u = [f, M_1, M_2, M_3] and diagnostics.

    Parameters
    ----------
    x : (..., 24) array
        Taut state, :mod:`slung_ctrl.models.spatial` order (for a slack cable its taut-chart
        equivalent, :func:`slung_ctrl.models.spatial.slack_to_taut`).
    ff : Feedforward3D
        Nominal quantities at the same times, leading shape broadcasting with ``x[..., 0]``.
    gains : Gains
        The planar gains: tier 1 (k_p^Q, k_d^Q) on all three body axes, tier 2 (k_p^L, k_d^L)
        on both cable angles, tier 3 (k_p^x, k_d^x) on all three load axes.
    vehicle : Vehicle
        The controller's model (m_Q, m_L, L, J, g); J = ``vehicle.inertia_matrix``.
    limits : ActuatorLimits, optional
        f in [0, thrust_max]; |M|_2 <= moment_max.
    split : "paper" or "mass_weighted"
    errors : "geodesic" or "chordal"
        Attitude errors of tiers 1 and 2 (module docstring); "geodesic" restricts to (25), (29)
        exactly.

    Returns
    -------
    u : (..., 4) array
    diagnostics : ControlDiagnostics3D
    """
    x = np.asarray(x, dtype=float)
    if x.ndim == 0 or x.shape[-1] != _m.N_X:
        raise ShapeError(f"`x` must have shape (..., {_m.N_X}), got {x.shape}.")
    if not isinstance(ff, Feedforward3D):
        raise ConfigError(f"`ff` must be a Feedforward3D, got {type(ff).__name__}.")
    if not isinstance(gains, Gains):
        check_gains(gains)  # raises; finite entries are checked once, by Gains itself
    check_limits(limits)
    check_errors(errors)
    mq, ml, l, g, J = vehicle_arrays(vehicle)
    R = x[..., _m.IR].reshape(x.shape[:-1] + (3, 3))
    p, om, Om = x[..., _m.IP], x[..., _m.IOMEGA_L], x[..., _m.IOMEGA_Q]
    f_cmd, p_d, A, B, e_x, e_v = load_position_tier3d(x[..., _m.IX_L], x[..., _m.IV_L], R[..., :, 2], ff.x_l, ff.v_l,
                                                      ff.a_l, ff.a_q, gains.load_position, vehicle, split)
    f = f_cmd
    thrust_sat = np.zeros(np.shape(f_cmd), dtype=bool)
    if limits is not None:
        f = np.clip(f_cmd, 0.0, limits.thrust_max)
        thrust_sat = f != f_cmd
    b3_c, w_norm, w_sat, e_p, e_om = load_attitude_tier3d(p, om, p_d, ff.omega, ff.domega, f, gains.load_attitude,
                                                          mq, l, errors)
    R_c = attitude_command(b3_c, ff.yaw)
    M_cmd, e_R, e_Om = quad_attitude_tier3d(R, Om, R_c, ff.Omega, ff.Omegadot, gains.quad_attitude, J, errors)
    M = M_cmd
    moment_sat = np.zeros(np.shape(M_cmd)[:-1], dtype=bool)
    if limits is not None:
        nM = np.sqrt(dot(M_cmd, M_cmd))
        moment_sat = nM > limits.moment_max
        M = M_cmd * np.minimum(1.0, limits.moment_max / np.maximum(nM, _SMALL))[..., None]
    shape = np.broadcast_shapes(np.shape(f), np.shape(M)[:-1])
    u = np.concatenate([np.broadcast_to(f, shape)[..., None], np.broadcast_to(M, shape + (3,))], axis=-1)
    diag = ControlDiagnostics3D(w_norm=w_norm, w_saturated=w_sat, thrust_saturated=thrust_sat,
                                moment_saturated=moment_sat, b3_c=b3_c, R_c=R_c, p_d=p_d, thrust_cmd=f_cmd,
                                moment_cmd=M_cmd, e_x=e_x, e_v=e_v, e_p=e_p, e_omega=e_om, e_R=e_R, e_Omega=e_Om,
                                A=A, B=B)
    return u, diag
