"""The paper's three-tier planar cascade (Sec. IV, Fig. 2) as pure vectorised functions.

Conventions of :mod:`slung_ctrl.models.planar`: p = [sin phi_L, -cos phi_L],
R e3 = [-sin phi_Q, cos phi_Q], e3 = [0, 1], state
x = [x_L, z_L, phi_L, phi_Q, xdot_L, zdot_L, phidot_L, phidot_Q], input u = [f, M].

Tiers (inner to outer)
----------------------
1. Quadrotor attitude, Prop. 1, (25)::

       M = J_Q (-k_p^Q e_Q - k_d^Q edot_Q + phiddot_Q^d),   e_Q = phi_Q - phi_Q^d

   so that eddot_Q = -k_p^Q e_Q - k_d^Q edot_Q (26) exactly.
2. Load attitude, Prop. 2, (29)::

       phi_Q^c = phi_L + asin(v),   v = -k_p^L e_L - k_d^L edot_L + phiddot_L^d m_Q l / f

   With the corrected model (19) m_Q l phiddot_L = f sin(phi_Q - phi_L) (erratum M2) this
   gives, at phi_Q = phi_Q^c, eddot_L = (f / (m_Q l)) (-k_p^L e_L - k_d^L edot_L) (47).
   (With the printed (19), which lacks f, it would not.) Where |v| >= 1 (condition (30)
   violated) v is saturated to [-1, 1] and flagged, never NaN.
3. Load position, Prop. 3, (35)-(38)::

       A = -k_p^x e_x - k_d^x edot_x + m_L (xddot_L^d + g e3)                  (37)
       B = m_Q (xddot_Q^d + g e3)                                               (38), 1st line
       f = (A + B) . R e3                                                       (35)
       p_d = -A / |A|,  i.e. phi_L^d = atan2(-A_1, A_2)                          (36)

   xddot_Q^d is the flat nominal quadrotor acceleration. The printed second line of (38),
   m_L xddot_L^d - m_Q l pddot^d + m_Q g e3, has m_L where m_Q belongs (erratum P3-0): with
   it A + B is not the flat thrust vector on the nominal. (36) prints tan^-1(-A_1 / A_2),
   which loses the quadrant when A_2 < 0; atan2 is meant.

   ``split="mass_weighted"`` (erratum P3-5) distributes the feedback by mass instead,
   A = m_L (xddot_L^d + g e3) - (m_L/m)(k_p^x e_x + k_d^x e_v),
   B = m_Q (xddot_Q^d + g e3) - (m_Q/m)(k_p^x e_x + k_d^x e_v), with the same A + B and f.
   With the printed split the horizontal loop behaves like
   m_L e'' = -k_p^x e - k_d^x e' and the vertical one like m e'' = -k_p^x e - k_d^x e'; with
   the mass-weighted split both behave like m e'' = ... (tested on the linearisation).

Decisions the paper leaves open
-------------------------------
* **Derivatives of the commanded angles** (erratum P2-8). Exact derivatives of phi_L^d(A)
  and phi_Q^c would need fdot and fddot, and fddot depends on M itself, so they are not
  functions of the state. The cascade uses the flat nominal for every angle-rate
  feedforward: e_L = phi_L - phi_L^d(A) (the angle from (36)), edot_L = phidot_L - phidot_L^d
  (nominal), phiddot_L^d nominal in (29); e_Q = phi_Q - phi_Q^c, edot_Q = phidot_Q -
  phidot_Q^d (nominal), phiddot_Q^d nominal in (25). On the nominal trajectory with zero
  error this returns exactly the flat input (f, M) and phi_Q^c = phi_Q^d.
* e_L is wrapped to (-pi, pi]: phi_L^d from atan2 is defined modulo 2 pi. e_Q is not
  wrapped: phi_Q^c = phi_L + asin(v) is the continuous lift, within pi/2 of phi_L.
* (29) needs f > 0 (the paper's 0 < f/(m_Q l) <= alpha); the feedforward term divides by
  max(f, F_FLOOR) so that f = 0 (e.g. a saturated thrust) saturates v instead of giving NaN.
* Flight modes: "quad_attitude" (tier 1 with phi_Q^d(t) and an open-loop thrust),
  "load_attitude" (tiers 2 + 1 with phi_L^d(t) and an open-loop thrust; the tier-1
  feedforward is the nominal phi_Q^d = phi_L^d + asin(phiddot_L^d m_Q l / f) and its
  derivatives, from derivatives 0..4 of phi_L^d), "load_position" (the full cascade).
* Actuator limits (off by default): f in [0, f_max] (applied before tier 2, which then uses
  the applied thrust), |M| <= M_max; saturation is flagged.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ..errors import ConfigError, ShapeError
from ..models import planar as _model
from ..params import ControllerTiming, Gains, PlantRange, Vehicle

__all__ = [
    "MODES", "SPLITS", "F_FLOOR", "REQUIRED_ORDER", "ActuatorLimits", "Feedforward",
    "ControlDiagnostics", "Cascade", "quad_attitude_tier", "load_attitude_tier",
    "load_position_tier", "control", "nominal", "check_gains", "check_reference",
    "check_split", "check_limits", "wrap_angle",
]

MODES = ("load_position", "load_attitude", "quad_attitude")
SPLITS = ("paper", "mass_weighted")
#: [N] floor on f in the feedforward term phiddot_L^d m_Q l / f of (29).
F_FLOOR = 1e-9
#: Exact reference derivatives each flight mode needs: M needs x_L^(6) (Remark 2); the
#: attitude modes need phi^d, phidot^d, phiddot^d.
REQUIRED_ORDER = {"load_position": 6, "load_attitude": 2, "quad_attitude": 2}


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angle wrapped to [-pi, pi).

    Parameters
    ----------
    a : array_like
        Angles [rad].

    Returns
    -------
    ndarray
        The same angles in [-pi, pi) [rad].
    """
    return np.remainder(np.asarray(a, dtype=float) + np.pi, 2.0 * np.pi) - np.pi


def as_column(v: Any) -> Any:
    """A scalar or (B,) vehicle/gain field, broadcastable against (..., 2).

    Parameters
    ----------
    v : float or array_like
        A vehicle or gain field: a scalar, or an array ``(B,)`` for a Monte Carlo batch.

    Returns
    -------
    float or np.ndarray
        A Python float for a scalar; otherwise the array with a trailing axis, ``(B, 1)``, so
        that it multiplies a batch of vectors ``(B, 2)``.
    """
    a = np.asarray(v, dtype=float)
    return float(a) if a.ndim == 0 else a[..., None]


# ------------------------------------------------------------------------------ records

@dataclass(frozen=True, slots=True, kw_only=True)
class ActuatorLimits:
    """Optional actuator limits: f in [0, thrust_max] [N], |M| <= moment_max [N m].

    Attributes
    ----------
    thrust_max : float
        f_max [N] (> 0; inf: no limit).
    moment_max : float
        M_max [N m] (> 0; inf: no limit).
    """

    thrust_max: float = np.inf
    moment_max: float = np.inf

    def __post_init__(self) -> None:
        for name in ("thrust_max", "moment_max"):
            v = getattr(self, name)
            try:
                fv = float(v)
            except (TypeError, ValueError):
                raise ConfigError(f"`limits.{name}` must be a number > 0, got {v!r}.") from None
            if not fv > 0.0:  # also rejects NaN; +inf means no limit
                raise ConfigError(f"`limits.{name}` must be > 0 (inf for no limit), got {v!r}.")
            object.__setattr__(self, name, fv)


@dataclass(frozen=True, slots=True, kw_only=True)
class Feedforward:
    """Nominal quantities the cascade needs, at one or more times (leading shape ``(...)``).

    Attributes
    ----------
    mode : str
        Flight mode, one of :data:`MODES`.
    x_l, v_l, a_l : (..., 2) arrays
        x_L^d, xdot_L^d, xddot_L^d [m, m/s, m/s^2] (zeros in the attitude modes).
    a_q : (..., 2) array
        xddot_Q^d [m/s^2], the flat nominal quadrotor acceleration of (38).
    phi_l : (..., 3) array
        phi_L^d and derivatives 0..2 [rad, rad/s, rad/s^2] (nominal).
    phi_q : (..., 3) array
        phi_Q^d and derivatives 0..2 (nominal).
    thrust, moment : (...) arrays
        Nominal f [N] and M [N m].
    state : (..., 8) array
        Nominal taut state; NaN where a flight mode does not define it.
    """

    mode: str
    x_l: np.ndarray
    v_l: np.ndarray
    a_l: np.ndarray
    a_q: np.ndarray
    phi_l: np.ndarray
    phi_q: np.ndarray
    thrust: np.ndarray
    moment: np.ndarray
    state: np.ndarray

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ConfigError(f"`Feedforward.mode` must be one of {MODES}, got {self.mode!r}.")

    @property
    def shape(self) -> tuple:
        """Leading (time/batch) shape."""
        return np.shape(self.thrust)

    @classmethod
    def from_flag(cls, flag: Any) -> "Feedforward":
        """From a :class:`slung_ctrl.flatness.planar.PlanarFlag` (load-position mode).

        Parameters
        ----------
        flag : PlanarFlag
            The flat flag of the nominal load trajectory.

        Returns
        -------
        Feedforward
            ``mode == "load_position"``, with the flag's batch shape.
        """
        return cls(mode="load_position", x_l=flag.x_L[..., 0, :], v_l=flag.x_L[..., 1, :],
                   a_l=flag.x_L[..., 2, :], a_q=flag.x_Q[..., 2, :], phi_l=flag.phi_L[..., :3],
                   phi_q=flag.phi_Q[..., :3], thrust=flag.thrust[..., 0], moment=flag.moment,
                   state=flag.state)

    def take(self, index: Any, axis: int = 0) -> "Feedforward":
        """The record at ``index`` along a leading ``axis`` (e.g. one time sample).

        Parameters
        ----------
        index : int, slice or array
            Index into the leading axis ``axis``.
        axis : int
            Which leading axis (default 0).

        Returns
        -------
        Feedforward
            Every array field indexed; ``mode`` unchanged.
        """
        key = (slice(None),) * axis + (index,)
        kw = {}
        for fl in fields(self):
            v = getattr(self, fl.name)
            kw[fl.name] = v if fl.name == "mode" else np.asarray(v)[key]
        return Feedforward(**kw)


@dataclass(frozen=True, slots=True, kw_only=True)
class ControlDiagnostics:
    """Intermediate quantities of one cascade evaluation (batch shape ``(...)``).

    Attributes
    ----------
    asin_arg : (...) array
        v of (29) before saturation; |v| >= 1 violates (30).
    asin_saturated, thrust_saturated, moment_saturated : (...) bool arrays
    phi_q_c : (...) array
        Commanded quadrotor angle phi_Q^c [rad] (phi_Q^d in quad-attitude mode).
    phi_l_d : (...) array
        Commanded load angle phi_L^d [rad] ((36), or the reference in load-attitude mode).
    thrust_cmd, moment_cmd : (...) arrays
        f and M before the actuator limits.
    e_x, e_v : (..., 2) arrays
        Load position and velocity errors [m, m/s] (zero in the attitude modes).
    e_l, edot_l, e_q, edot_q : (...) arrays
        Attitude errors of tiers 2 and 1 [rad, rad/s] (e_l zero in quad-attitude mode).
    A, B : (..., 2) arrays
        (37), (38) [N] (zero in the attitude modes).
    """

    asin_arg: np.ndarray
    asin_saturated: np.ndarray
    thrust_saturated: np.ndarray
    moment_saturated: np.ndarray
    phi_q_c: np.ndarray
    phi_l_d: np.ndarray
    thrust_cmd: np.ndarray
    moment_cmd: np.ndarray
    e_x: np.ndarray
    e_v: np.ndarray
    e_l: np.ndarray
    edot_l: np.ndarray
    e_q: np.ndarray
    edot_q: np.ndarray
    A: np.ndarray
    B: np.ndarray


# ------------------------------------------------------------------------------- checks

def check_gains(gains: object) -> Gains:
    """A :class:`slung_ctrl.Gains` with finite entries, else ConfigError.

    Parameters
    ----------
    gains : object
        Candidate gains.

    Returns
    -------
    Gains
        ``gains`` unchanged.

    Raises
    ------
    ConfigError
        Not a Gains, or a non-finite k_p / k_d.
    """
    if not isinstance(gains, Gains):
        raise ConfigError(f"`gains` must be a slung_ctrl.Gains, got {type(gains).__name__}.")
    for name in ("quad_attitude", "load_attitude", "load_position"):
        for sym, k in zip(("kp", "kd"), getattr(gains, name)):
            if not np.all(np.isfinite(np.asarray(k, dtype=float))):
                raise ConfigError(f"`gains.{name}.{sym}` must be finite, got {k!r}.")
    return gains


def check_reference(reference: object) -> Any:
    """A reference with a known ``mode`` and enough exact derivatives for it, else ConfigError.

    Parameters
    ----------
    reference : object
        Candidate reference (a :mod:`slung_ctrl.references` object).

    Returns
    -------
    object
        ``reference`` unchanged.

    Raises
    ------
    ConfigError
        ``mode`` not in :data:`MODES`, or ``max_order`` below what the mode needs
        (``REQUIRED_ORDER``).
    """
    mode = getattr(reference, "mode", None)
    if mode not in MODES:
        raise ConfigError(f"`reference` must be a slung_ctrl.references object with mode in {MODES}, "
                          f"got {type(reference).__name__}.")
    need = REQUIRED_ORDER[mode]
    have = getattr(reference, "max_order", None)
    if not isinstance(have, (int, np.integer)) or have < need:
        raise ConfigError(f"`reference` must supply {need} exact derivatives for the {mode} mode "
                          f"(the moment needs x_L^({need}) in that mode), got max_order={have!r}.")
    return reference


def check_split(split: object) -> str:
    """The tier-3 split, checked to be one of :data:`SPLITS`.

    Parameters
    ----------
    split : object
        ``"paper"`` or ``"mass_weighted"``.

    Returns
    -------
    str
        ``split`` unchanged.

    Raises
    ------
    ConfigError
        Any other value.
    """
    if split not in SPLITS:
        raise ConfigError(f"`split` must be one of {SPLITS}, got {split!r}.")
    return split  # type: ignore[return-value]


def check_limits(limits: object) -> ActuatorLimits | None:
    """The actuator limits, checked to be None or an :class:`ActuatorLimits`.

    Parameters
    ----------
    limits : object
        Candidate limits.

    Returns
    -------
    ActuatorLimits or None
        ``limits`` unchanged.

    Raises
    ------
    ConfigError
        Any other type.
    """
    if limits is None or isinstance(limits, ActuatorLimits):
        return limits
    raise ConfigError(f"`limits` must be None or an ActuatorLimits, got {type(limits).__name__}.")


# -------------------------------------------------------------------------------- tiers

def quad_attitude_tier(phi_q, dphi_q, phi_q_d, dphi_q_d, ddphi_q_d, gains_q, inertia):
    """Tier 1, Prop. 1, (25): M = J_Q (-k_p^Q e_Q - k_d^Q edot_Q + phiddot_Q^d).

    Parameters
    ----------
    phi_q, dphi_q : (...) arrays
        phi_Q [rad], phidot_Q [rad/s].
    phi_q_d, dphi_q_d, ddphi_q_d : (...) arrays
        Commanded angle and the feedforward rate and acceleration.
    gains_q : (k_p^Q, k_d^Q)
        [1/s^2, 1/s].
    inertia : float or (...) array
        J_Q [kg m^2].

    Returns
    -------
    M, e_Q, edot_Q : (...) arrays
    """
    kp, kd = gains_q
    e = np.asarray(phi_q, dtype=float) - phi_q_d
    edot = np.asarray(dphi_q, dtype=float) - dphi_q_d
    M = inertia * (-kp * e - kd * edot + ddphi_q_d)
    return M, e, edot


def load_attitude_tier(phi_l, dphi_l, phi_l_d, dphi_l_d, ddphi_l_d, thrust, gains_l, quad_mass, cable_length):
    """Tier 2, Prop. 2, (29): phi_Q^c = phi_L + asin(v), v saturated to [-1, 1].

    Parameters
    ----------
    phi_l, dphi_l : (...) arrays
        phi_L [rad], phidot_L [rad/s].
    phi_l_d, dphi_l_d, ddphi_l_d : (...) arrays
        Commanded load angle and the feedforward rate and acceleration.
    thrust : (...) array
        f [N], the thrust actually applied.
    gains_l : (k_p^L, k_d^L)
    quad_mass, cable_length : float or (...) arrays
        m_Q [kg], l [m].

    Returns
    -------
    phi_q_c, v, saturated, e_L, edot_L : (...) arrays
        v is the asin argument before saturation; ``saturated`` is |v| > 1.
    """
    kp, kd = gains_l
    e = wrap_angle(np.asarray(phi_l, dtype=float) - phi_l_d)  # phi_L^d is defined modulo 2 pi
    edot = np.asarray(dphi_l, dtype=float) - dphi_l_d
    v = -kp * e - kd * edot + ddphi_l_d * quad_mass * cable_length / np.maximum(thrust, F_FLOOR)
    saturated = np.abs(v) > 1.0
    phi_q_c = phi_l + np.arcsin(np.clip(v, -1.0, 1.0))
    return phi_q_c, v, saturated, e, edot


def thrust_split(e_x, e_v, a_l_d, a_q_d, gains_x, vehicle: Vehicle, split: str):
    """A and B of (37)-(38), planar or 3D (the last axis is vertical; its size is the dimension).

    ``split="paper"``: A = -k_p^x e_x - k_d^x e_v + m_L (xddot_L^d + g e3) (37),
    B = m_Q (xddot_Q^d + g e3) (first line of (38), erratum P3-0); ``"mass_weighted"``: the
    feedback shared by mass, erratum P3-5. Returns (A, B), each (..., d).

    Parameters
    ----------
    e_x, e_v : (..., d) arrays
        Load position and velocity errors e_x [m], e_xdot [m/s].
    a_l_d, a_q_d : (..., d) arrays
        Nominal load and quadrotor accelerations xddot_L^d, xddot_Q^d [m/s^2].
    gains_x : (kp, kd)
        k_p^x [N/m], k_d^x [N s/m] (scalars or (B,) arrays).
    vehicle : Vehicle
        m_Q, m_L [kg], g [m/s^2].
    split : str
        ``"paper"`` or ``"mass_weighted"``.

    Returns
    -------
    A, B : (..., d) arrays
        The two force terms [N]; f = (A + B) . R e3 (35).
    """
    kp, kd = (as_column(k) for k in gains_x)
    mq, ml = as_column(vehicle.quad_mass), as_column(vehicle.load_mass)
    d = np.shape(e_x)[-1]
    g = np.asarray(vehicle.gravity, dtype=float)
    ge3 = np.stack(np.broadcast_arrays(*([0.0] * (d - 1)), g), axis=-1)
    fb = kp * e_x + kd * e_v
    if check_split(split) == "paper":
        A = -fb + ml * (a_l_d + ge3)                                      # (37)
        B = mq * (a_q_d + ge3)                                            # (38), first line
        B = np.broadcast_to(B, np.broadcast_shapes(B.shape, A.shape))
    else:
        m = mq + ml
        A = ml * (a_l_d + ge3) - (ml / m) * fb                            # P3-5
        B = mq * (a_q_d + ge3) - (mq / m) * fb
    return A, B


def load_position_tier(x_l, v_l, phi_q, x_l_d, v_l_d, a_l_d, a_q_d, gains_x, vehicle: Vehicle, split: str):
    """Tier 3, Prop. 3, (35)-(38): thrust f and commanded load angle phi_L^d.

    Parameters
    ----------
    x_l, v_l : (..., 2) arrays
        Load position [m] and velocity [m/s].
    phi_q : (...) array
        phi_Q [rad] (for R e3 in (35)).
    x_l_d, v_l_d, a_l_d : (..., 2) arrays
        Nominal load position, velocity, acceleration.
    a_q_d : (..., 2) array
        Nominal quadrotor acceleration xddot_Q^d (first line of (38), erratum P3-0).
    gains_x : (k_p^x, k_d^x)
        [N/m, N s/m].
    vehicle : Vehicle
    split : "paper" or "mass_weighted"
        Where the feedback enters (see the module docstring, erratum P3-5).

    Returns
    -------
    f, phi_l_d : (...) arrays
    A, B, e_x, e_v : (..., 2) arrays
    """
    e_x = np.asarray(x_l, dtype=float) - x_l_d
    e_v = np.asarray(v_l, dtype=float) - v_l_d
    A, B = thrust_split(e_x, e_v, a_l_d, a_q_d, gains_x, vehicle, split)
    S = A + B
    f = -S[..., 0] * np.sin(phi_q) + S[..., 1] * np.cos(phi_q)            # (35): (A+B).R e3
    phi_l_d = np.arctan2(-A[..., 0], A[..., 1])                           # (36): p_d = -A/|A|
    return f, phi_l_d, A, B, e_x, e_v


# ------------------------------------------------------------------------------ cascade

def control(x: np.ndarray, ff: Feedforward, gains: Gains, vehicle: Vehicle, *,
            limits: ActuatorLimits | None = None, split: str) -> tuple[np.ndarray, ControlDiagnostics]:
    """The cascade of Fig. 2 in the flight mode of ``ff``: u = [f, M] and diagnostics.

    Parameters
    ----------
    x : (..., 8) array
        Taut state (for a slack cable: its taut-chart equivalent, phi_L from the cable
        direction, :func:`slung_ctrl.models.planar.slack_to_taut`).
    ff : Feedforward
        Nominal quantities at the same times, leading shape broadcasting with ``x[..., 0]``.
    gains : Gains
    vehicle : Vehicle
        The controller's model (m_Q, m_L, l, J_Q, g).
    limits : ActuatorLimits, optional
    split : "paper" or "mass_weighted"
        Required: the tier-3 law (no default, so no caller silently picks one; a
        :class:`Cascade` carries it).

    Returns
    -------
    u : (..., 2) array
        [f, M] after the actuator limits.
    diagnostics : ControlDiagnostics
    """
    x = np.asarray(x, dtype=float)
    if x.ndim == 0 or x.shape[-1] != _model.N_X:
        raise ShapeError(f"`x` must have shape (..., {_model.N_X}), got {x.shape}.")
    mode = ff.mode
    phi_l, phi_q = x[..., _model.PHI_L], x[..., _model.PHI_Q]
    dphi_l, dphi_q = x[..., _model.DPHI_L], x[..., _model.DPHI_Q]
    zeros2 = np.zeros(np.broadcast_shapes(phi_l.shape, np.shape(ff.thrust)) + (2,))
    if mode == "load_position":
        f_cmd, phi_l_d, A, B, e_x, e_v = load_position_tier(
            x[..., _model.XL:_model.ZL + 1], x[..., _model.VXL:_model.VZL + 1], phi_q,
            ff.x_l, ff.v_l, ff.a_l, ff.a_q, gains.load_position, vehicle, split)
    else:
        f_cmd = np.broadcast_to(np.asarray(ff.thrust, dtype=float), zeros2.shape[:-1])
        phi_l_d = ff.phi_l[..., 0]
        A = B = e_x = e_v = zeros2
    f = f_cmd
    thrust_sat = np.zeros(np.shape(f_cmd), dtype=bool)
    if limits is not None:
        f = np.clip(f_cmd, 0.0, limits.thrust_max)
        thrust_sat = f != f_cmd
    if mode == "quad_attitude":
        phi_q_c = np.broadcast_to(ff.phi_q[..., 0], zeros2.shape[:-1])
        v = np.zeros(zeros2.shape[:-1])
        asin_sat = np.zeros(v.shape, dtype=bool)
        e_l = edot_l = v
    else:
        phi_q_c, v, asin_sat, e_l, edot_l = load_attitude_tier(
            phi_l, dphi_l, phi_l_d, ff.phi_l[..., 1], ff.phi_l[..., 2], f, gains.load_attitude,
            vehicle.quad_mass, vehicle.cable_length)
    M_cmd, e_q, edot_q = quad_attitude_tier(phi_q, dphi_q, phi_q_c, ff.phi_q[..., 1], ff.phi_q[..., 2],
                                            gains.quad_attitude, vehicle.planar_inertia)
    M = M_cmd
    moment_sat = np.zeros(np.shape(M_cmd), dtype=bool)
    if limits is not None:
        M = np.clip(M_cmd, -limits.moment_max, limits.moment_max)
        moment_sat = M != M_cmd
    shape = np.broadcast_shapes(np.shape(f), np.shape(M))
    u = np.stack([np.broadcast_to(f, shape), np.broadcast_to(M, shape)], axis=-1)
    diag = ControlDiagnostics(asin_arg=v, asin_saturated=asin_sat, thrust_saturated=thrust_sat,
                              moment_saturated=moment_sat, phi_q_c=phi_q_c, phi_l_d=phi_l_d,
                              thrust_cmd=f_cmd, moment_cmd=M_cmd, e_x=e_x, e_v=e_v, e_l=e_l,
                              edot_l=edot_l, e_q=e_q, edot_q=edot_q, A=A, B=B)
    return u, diag


def _is_batched(vehicle: Vehicle) -> bool:
    return any(np.ndim(getattr(vehicle, n)) > 0 for n in
               ("quad_mass", "load_mass", "cable_length", "gravity")) or np.ndim(vehicle.planar_inertia) > 0


def nominal(reference: Any, t: object, vehicle: Vehicle, *, elementwise: bool = False) -> Feedforward:
    """Nominal feedforward of a reference at times t.

    Parameters
    ----------
    reference : a :mod:`slung_ctrl.references` object
    t : (T,) array
        Times [s].
    vehicle : Vehicle
        The controller's model; with ``(B,)`` fields the result has leading shape (T, B).
    elementwise : bool
        With a batched vehicle, pair time i with vehicle i instead (T == B); shape (T,).

    Returns
    -------
    Feedforward
        Leading shape (T,) (or (T, B) for a batched vehicle).

    Raises
    ------
    FlatnessError
        Where the reference's nominal cable tension would be <= 0 (load-position mode).
    """
    from ..references import as_times

    check_reference(reference)
    tt = as_times(t)
    batched = _is_batched(vehicle) and not elementwise
    if reference.mode == "load_position":
        from ..flatness import planar as _flatness

        flat = reference.flat(tt)
        times = tt
        if batched:
            flat, times = flat[:, None], tt[:, None]
        return Feedforward.from_flag(_flatness.flag(flat, vehicle, t=times))

    ang = reference.angle(tt)                                          # (T, 5)
    f = np.asarray(reference.thrust_value(vehicle), dtype=float)
    if batched:
        ang = ang[:, None, :]
    shape = np.broadcast_shapes(ang.shape[:-1], f.shape, np.shape(vehicle.quad_mass),
                                np.shape(vehicle.cable_length), np.shape(vehicle.planar_inertia))
    ang = np.broadcast_to(ang, shape + (ang.shape[-1],))
    f = np.broadcast_to(f, shape)
    zeros2 = np.zeros(shape + (2,))
    state = np.full(shape + (_model.N_X,), np.nan)
    if reference.mode == "quad_attitude":
        phi_q = ang[..., :3]
        phi_l = np.zeros(shape + (3,))
        state[..., _model.PHI_Q], state[..., _model.DPHI_Q] = phi_q[..., 0], phi_q[..., 1]
    else:
        from ..flatness import jets

        # Nominal quad angle for the tier-1 feedforward: phi_Q = phi_L^d + asin(w),
        # w = phiddot_L^d m_Q l / f (f constant), as a jet of order 2 from phi_L^d derivs 2..4.
        w = ang[..., 2:5] * (np.asarray(vehicle.quad_mass) * vehicle.cable_length / f)[..., None]
        if np.any(np.abs(w[..., 0]) >= 1.0):
            raise ConfigError("`reference` (load attitude) needs |phiddot_L^d| m_Q l / f < 1 for a feasible "
                              f"quadrotor angle, got up to {np.max(np.abs(w[..., 0])):.3g}; lower its "
                              "amplitude or frequency.")
        phi_l = ang[..., :3]
        phi_q = phi_l + jets.arcsin(w)
        state[..., _model.PHI_L], state[..., _model.DPHI_L] = phi_l[..., 0], phi_l[..., 1]
        state[..., _model.PHI_Q], state[..., _model.DPHI_Q] = phi_q[..., 0], phi_q[..., 1]
    moment = np.asarray(vehicle.planar_inertia) * phi_q[..., 2]
    return Feedforward(mode=reference.mode, x_l=zeros2, v_l=zeros2, a_l=zeros2, a_q=zeros2,
                       phi_l=np.ascontiguousarray(phi_l), phi_q=np.ascontiguousarray(phi_q),
                       thrust=np.ascontiguousarray(f), moment=moment, state=state)


@dataclass(frozen=True, slots=True, kw_only=True)
class Cascade:
    """The closed-loop spec: the one record of the controller that is verified.

    It binds the gains, the controller's vehicle model, the tier-3 split, the actuator limits
    and the reference. Build it once (for a gains file:
    :func:`slung_ctrl.verify.checks.build_closed_loop`) and pass it to everything that
    evaluates the loop (linear analysis, conditions, certificates, Monte Carlo, synthesis,
    report figures), so no consumer can pick a different model variant. No field has a
    default.

    Parameters
    ----------
    gains : Gains
    vehicle : Vehicle
        The controller's model.
    reference : a :mod:`slung_ctrl.references` object
        Its ``mode`` selects the flight mode.
    split : "paper" or "mass_weighted"
        The tier-3 law of (37)-(38) (erratum P3-5).
    thrust_max, thrust_min, moment_max : float or None
        Actuator limits [N], [N], [N m] as the gains file gives them (None: none). The
        simulated controller clips f to [0, thrust_max] and |M| to moment_max
        (:attr:`limits`); ``thrust_min`` is a floor the certificate must prove, not a clip.
    timing : ControllerTiming or None
        The sampled controller (rate, latency; the whole cascade is one discrete controller whose
        commands are held) or None for the continuous-time controller.
    plant : PlantRange or None
        The box of true plants the loop must hold for (the controller keeps ``vehicle``); None:
        the plant is ``vehicle`` exactly.
    """

    gains: Gains
    vehicle: Vehicle
    reference: Any
    split: str
    thrust_max: float | None
    thrust_min: float | None
    moment_max: float | None
    timing: ControllerTiming | None
    plant: PlantRange | None

    def __post_init__(self) -> None:
        if self.timing is not None and not isinstance(self.timing, ControllerTiming):
            raise ConfigError(f"`timing` must be a slung_ctrl.params.ControllerTiming or None, got "
                              f"{type(self.timing).__name__}.")
        if self.plant is not None and not isinstance(self.plant, PlantRange):
            raise ConfigError(f"`plant` must be a slung_ctrl.params.PlantRange or None, got {type(self.plant).__name__}.")
        check_gains(self.gains)
        check_reference(self.reference)
        check_split(self.split)
        if not isinstance(self.vehicle, Vehicle):
            raise ConfigError(f"`vehicle` must be a slung_ctrl.Vehicle, got {type(self.vehicle).__name__}.")
        for name, positive in (("thrust_max", True), ("thrust_min", False), ("moment_max", True)):
            v = getattr(self, name)
            if v is None:
                continue
            try:
                fv = float(v)
            except (TypeError, ValueError):
                raise ConfigError(f"`{name}` must be a number or None, got {v!r}.") from None
            if not (fv > 0.0 if positive else fv >= 0.0) or np.isnan(fv):
                raise ConfigError(f"`{name}` must be {'> 0' if positive else '>= 0'} or None, got {v!r}.")
            object.__setattr__(self, name, fv)
        if self.thrust_max is not None and self.thrust_min is not None and self.thrust_min >= self.thrust_max:
            raise ConfigError(f"`thrust_min` must be < `thrust_max`, got {self.thrust_min} >= {self.thrust_max}.")

    @property
    def mode(self) -> str:
        """The flight mode, ``reference.mode``.
        """
        return self.reference.mode

    @property
    def limits(self) -> ActuatorLimits | None:
        """The limits the simulated controller applies: f in [0, thrust_max], |M| <= moment_max
        (None when the vehicle has neither)."""
        if self.thrust_max is None and self.moment_max is None:
            return None
        return ActuatorLimits(thrust_max=np.inf if self.thrust_max is None else self.thrust_max,
                              moment_max=np.inf if self.moment_max is None else self.moment_max)

    def with_gains(self, gains: Gains) -> "Cascade":
        """The same loop with other gains (synthesis).

        Parameters
        ----------
        gains : Gains
            The new gains.

        Returns
        -------
        Cascade
            A copy with ``gains`` replaced.
        """
        from dataclasses import replace

        return replace(self, gains=gains)

    def nominal(self, t: object) -> Feedforward:
        """Feedforward at times t (T,).

        Parameters
        ----------
        t : array_like, shape (T,)
            Times [s].

        Returns
        -------
        Feedforward
            :func:`nominal` of this loop's reference on its vehicle.
        """
        return nominal(self.reference, t, self.vehicle)

    def control(self, x: np.ndarray, ff: Feedforward) -> tuple[np.ndarray, ControlDiagnostics]:
        """:func:`control` with this loop's gains, vehicle, limits and split.

        Parameters
        ----------
        x : (..., 8) array
            Taut planar state.
        ff : Feedforward
            The nominal at the matching times.

        Returns
        -------
        u : (..., 2) array
            [f, M] ([N], [N m]).
        diagnostics : ControlDiagnostics
            Intermediate quantities.
        """
        return control(x, ff, self.gains, self.vehicle, limits=self.limits, split=self.split)

    def update(self, t: float, x: np.ndarray) -> tuple[np.ndarray, ControlDiagnostics]:
        """Command u = [f, M] (..., 2) for state(s) x (..., 8) at one time t [s].

        Parameters
        ----------
        t : float
            Time [s].
        x : (..., 8) array
            Taut planar state.

        Returns
        -------
        u : (..., 2) array
            [f, M] ([N], [N m]).
        diagnostics : ControlDiagnostics
            Intermediate quantities.
        """
        ff = self.nominal(np.array([float(t)])).take(0)
        return self.control(x, ff)
