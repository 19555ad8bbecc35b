"""3D differentially-flat hybrid trajectories with zero-tension phases (paper Sec. III, Definition 1).

The 3D counterpart of :mod:`.hybrid` (same phase structure taut -> slack -> taut ..., same
switching conditions, same checks), for the model of :mod:`slung_ctrl.models.spatial`:

* **taut** phases: flat outputs x_L (minimum-derivative piecewise polynomial (44), the planar
  planner's ``_solve``) and yaw psi(t) (given; constant by default); state and inputs from the 3D
  flatness (Lemma 1, Remark 2, :func:`slung_ctrl.flatness.spatial.flag`).
* **release** (guard S_1): xddot_L(t_1) = -g e3 with a chosen jerk x_L^(3)(t_1) != 0, which fixes
  p(t_1) = x_L^(3)/|x_L^(3)|. On the last segment p = b/|b| with b = a/(t - t_1)
  (:func:`.hybrid_phases.release_quotient`, dimension-generic), so no 0/0 is evaluated; the
  slack phase starts from the quadrotor state and the thrust-vector jet F = f R e3
  (:func:`.hybrid_phases.release_slack_jet`).
* **slack**: the flat outputs are the quadrotor position x_Q and psi (free-quadrotor flatness in
  3D, :func:`quad_flag`: F = m_Q (xddot_Q + g e3) (14), b3 = F/|F|, b1 from the yaw,
  Omega, Omegadot from the jets, M = J_Q Omegadot + Omega x J_Q Omega (16)); the load flies the
  ballistic arc fixed at the release; re-tension on the sphere |x_Q - x_L| = l.
* **catch** (guard S_2, reset Delta_2): :func:`slung_ctrl.models.spatial.impact` (inelastic,
  momentum conserved); the next taut phase starts from the post-impact flat jet
  (:func:`.hybrid_phases.catch_jet`, dimension-generic).

Obstacles (3D): :class:`Window3D` (a vertical wall, any horizontal orientation, with a
rectangular opening), :class:`Ceiling3D`, :class:`Ground3D`; clearances of the load sphere, the
quadrotor sphere and the taut-cable chord by :func:`.hybrid_obstacles.clearances`. The
feasibility report is the planar one (:func:`.hybrid.feasibility`) read through the 3D plan,
with |M| the Euclidean norm of the body moment.

Conventions: (x, y, z), e3 = [0, 0, 1]; state orders of :mod:`slung_ctrl.models.spatial`;
mode at a switching instant right-continuous (slack at t_1, taut at t_2).
"""

from __future__ import annotations

import dataclasses
import time as _time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..errors import ConfigError, TrajectoryError
from ..flatness import jets
from ..flatness import spatial as _flat3
from ..flatness.planar import SINGULAR_RTOL, _raise_where, _thrust_vector
from ..flatness.spatial import SpatialFlag
from ..models import spatial as _m3
from ..params import Vehicle
from . import hybrid_phases as _ph
from .hybrid import (CHECK_DT, MAX_TILT, SLACK, SLACK_MARGIN, SWITCH_WINDOW, TAUT,
                     TENSION_MARGIN_FRACTION, FeasibilityReport, HybridPlan, InputLimits, PlanEvent,
                     _Phase, _ph_check_b, _positive, _release_jets, feasibility)
from .hybrid import (Release, SlackPhase, TautPhase, _catch, _check_catch_common, _check_orders,
                     _solve_slack, _solve_taut)
from .hybrid import _check_phases as _check_phases_d
from .hybrid import _points as _points_d
from .hybrid import _vec as _vec_d
from .hybrid_obstacles import _finite, check_obstacles, clearances

__all__ = [
    "Release3D", "Catch3D", "TautPhase3D", "SlackPhase3D", "Window3D", "Ceiling3D", "Ground3D", "QuadFlag",
    "PlanSample3D", "HybridPlan3D", "pivot_swing_3d", "quad_flag", "attitude_from_force", "box_distance", "plan_hybrid_3d",
    "feasibility_3d", "simulate_plan_3d", "compare_simulation_3d",
]

DIM = 3
#: [-] |p . pdot| / max(1, |pdot|) above which a catch's cable rate is not perpendicular to p.
PERP_TOL = 1e-9


# ------------------------------------------------------------------------------- helpers

def _vec(name: str, value: object, *, allow_none: bool = False) -> np.ndarray | None:
    return _vec_d(name, value, allow_none=allow_none, dim=DIM)


def _points(name: str, value: object) -> np.ndarray:
    return _points_d(name, value, dim=DIM)


# ------------------------------------------------------------------------------- free-quadrotor flatness

@dataclass(frozen=True, slots=True)
class QuadFlag:
    """Free-quadrotor flat flag in 3D (slack mode, paper (13)-(16)); batch shape ``(...)`` first.

    Attributes
    ----------
    force : (..., 3, 3) array
        F = f R e3 = m_Q (xddot_Q + g e3) [N] and derivatives 0..2.
    thrust : (..., 3) array
        f = |F| [N] and derivatives 0..2.
    R, Rdot : (..., 3, 3) arrays
        Attitude [b1 b2 b3] (body to inertial) and its time derivative [1/s].
    Omega, Omegadot : (..., 3) arrays
        Body angular velocity [rad/s] (hat(Omega) = R^T Rdot) and acceleration [rad/s^2].
    moment : (..., 3) array
        M = J_Q Omegadot + Omega x J_Q Omega [N m] (16).
    input : (..., 4) array
        [f, M].
    """

    force: np.ndarray
    thrust: np.ndarray
    R: np.ndarray
    Rdot: np.ndarray
    Omega: np.ndarray
    Omegadot: np.ndarray
    moment: np.ndarray
    input: np.ndarray


def _inertia(vehicle: Vehicle) -> np.ndarray:
    return vehicle.inertia_matrix


def attitude_from_force(force: np.ndarray, yaw: np.ndarray, inertia: np.ndarray,
                        t: np.ndarray | None = None) -> QuadFlag:
    """Attitude, body rates and moment from the thrust-vector jet F and the yaw jet.

    The yaw construction of :mod:`slung_ctrl.flatness.spatial` (the quadrotor flatness of the
    paper's ref. [9]): b3 = F/|F|, b1c = [cos psi, sin psi, 0], b2 = b3 x b1c / |b3 x b1c|,
    b1 = b2 x b3, R = [b1 b2 b3]; hat(Omega) = R^T Rdot and Omegadot = vee(d/dt(R^T Rdot)) (9);
    M = J Omegadot + Omega x J Omega (10)/(16). Exact jets, no finite differences.

    Parameters
    ----------
    force : (..., K+1, 3) array, K >= 2
        F = f R e3 [N] and derivatives 0..K (only 0..2 used).
    yaw : (..., J+1) array, J >= 2
        psi [rad] and derivatives (only 0..2 used).
    inertia : (3, 3) array
        J_Q [kg m^2].
    t : (...) array, optional
        Times [s], only to name singular samples in errors.

    Raises
    ------
    FlatnessError
        |F| ~ 0 or b3 parallel to the heading [cos psi, sin psi, 0].
    """
    F = np.asarray(force, dtype=float)[..., :3, :]
    psi = np.asarray(yaw, dtype=float)[..., :3]
    _raise_where(~(np.linalg.norm(F[..., 0, :], axis=-1) > SINGULAR_RTOL),
                 f"thrust |F| <= {SINGULAR_RTOL:g} N (zero thrust: R e3 undefined)", t)
    f = jets.norm(F)
    R, Omega, Omegadot, moment = _flat3.attitude_jet(F, f, psi, inertia, t)
    u = np.concatenate([f[..., :1], moment], axis=-1)
    return QuadFlag(F, f, R[..., 0, :, :], R[..., 1, :, :], Omega, Omegadot, moment, u)


def quad_flag(x_q: np.ndarray, yaw: np.ndarray, vehicle: Vehicle, t: np.ndarray | None = None) -> QuadFlag:
    """Free-quadrotor flatness in 3D (slack mode): flat outputs (x_Q, psi) -> attitude and inputs.

    Parameters
    ----------
    x_q : (..., K+1, 3) array, K >= 4
        Quadrotor position [m] and derivatives 0..K.
    yaw : (..., J+1) array, J >= 2
        psi [rad] and derivatives; batch broadcasting with ``x_q``'s.
    vehicle : Vehicle
        Scalar fields; J_Q = ``vehicle.inertia_matrix``.

    Returns
    -------
    QuadFlag
        With (14) F = m_Q (xddot_Q + g e3) and (16) M = J_Q Omegadot + Omega x J_Q Omega.
    """
    xq = jets.as_jet("x_q", x_q, rank=1, min_order=4, dim=3)
    psi = jets.as_jet("yaw", yaw, rank=0, min_order=2)
    F = _ph.quad_force_jet(xq[..., :5, :], vehicle)
    batch = np.broadcast_shapes(F.shape[:-2], psi.shape[:-1])
    F = np.broadcast_to(F, batch + F.shape[-2:])
    psi = np.broadcast_to(psi[..., :3], batch + (3,))
    return attitude_from_force(F, psi, _inertia(vehicle), t)


def _spatial_flag_from_jets(x_l, psi, x_q, p, tension, force, vehicle, t) -> SpatialFlag:
    """SpatialFlag from jets (the release-segment route: p = b/|b| instead of -a/|a|)."""
    att = attitude_from_force(force, psi, _inertia(vehicle), t)
    omega = jets.cross(p[..., :4, :], jets.diff(p, rank=1))
    R0, R1 = att.R, att.Rdot
    sh = R0.shape[:-2] + (9,)
    state = np.concatenate([x_l[..., 0, :], x_l[..., 1, :], p[..., 0, :], omega[..., 0, :], R0.reshape(sh),
                            att.Omega], axis=-1)
    state_dot = np.concatenate([x_l[..., 1, :], x_l[..., 2, :], p[..., 1, :], omega[..., 1, :], R1.reshape(sh),
                                att.Omegadot], axis=-1)
    return SpatialFlag(x_L=x_l[..., :7, :], yaw=psi[..., :3], x_Q=x_q[..., :5, :], p=p[..., :5, :],
                       omega=omega[..., :4, :], tension=tension[..., :5], thrust=att.thrust[..., :3],
                       force=force[..., :3, :], R=R0, Omega=att.Omega, Omegadot=att.Omegadot, moment=att.moment,
                       state=state, input=att.input, state_dot=state_dot)


# ------------------------------------------------------------------------------- planning aid

#: The 3D pivot swing (a planning aid): :func:`.hybrid_phases.pivot_swing_vector` with (3,) vectors.
pivot_swing_3d = _ph.pivot_swing_vector


# ------------------------------------------------------------------------------- obstacles

def box_distance(points: np.ndarray, lo, hi) -> np.ndarray:
    """Signed distance [m] from points (..., d) to the box prod_i [lo_i, hi_i] (bounds may be inf).

    Exact: Euclidean outside, minus the penetration depth inside; the d-dimensional form of
    :func:`.hybrid_obstacles.rectangle_distance`.
    """
    P = np.asarray(points, dtype=float)
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    with np.errstate(invalid="ignore"):
        q = np.maximum(lo - P, P - hi)
    outside = np.sqrt(np.sum(np.maximum(q, 0.0) ** 2, axis=-1))
    return outside + np.minimum(np.max(q, axis=-1), 0.0)


@dataclass(frozen=True, slots=True, kw_only=True)
class Window3D:
    """A vertical wall with a rectangular opening, in any horizontal orientation.

    Wall frame: origin o = (x_0, y_0, 0), normal n = [cos a, sin a, 0] (a = ``normal_angle``),
    lateral axis u = [-sin a, cos a, 0]. The wall is the slab 0 <= (x - o) . n <= thickness,
    except the opening left < (x - o) . u < right, bottom < z < top.

    Parameters
    ----------
    origin : (2,)
        (x_0, y_0) of the wall's near face [m].
    normal_angle : float
        a [rad], the direction of the wall normal from the x axis (0: wall across the x axis).
    left, right : float
        Lateral edges of the opening [m] (-inf / +inf allowed: a horizontal slot).
    bottom, top : float
        Lower and upper edges of the opening [m].
    thickness : float
        [m], >= 0.
    """

    origin: tuple
    normal_angle: float
    bottom: float
    top: float
    left: float = -np.inf
    right: float = np.inf
    thickness: float = 0.05

    name = "window"

    def __post_init__(self) -> None:
        try:
            o = np.array(self.origin, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(f"`window.origin` must be a pair (x_0, y_0) in m, got {self.origin!r}.") from None
        if o.shape != (2,) or not np.all(np.isfinite(o)):
            raise ConfigError(f"`window.origin` must be a finite pair (x_0, y_0) in m, got {self.origin!r}.")
        object.__setattr__(self, "origin", (float(o[0]), float(o[1])))
        for name in ("normal_angle", "bottom", "top", "thickness"):
            object.__setattr__(self, name, _finite(f"window.{name}", getattr(self, name)))
        for name in ("left", "right"):
            object.__setattr__(self, name, _finite(f"window.{name}", getattr(self, name), allow_inf=True))
        if not self.top > self.bottom:
            raise ConfigError(f"`window.top` must exceed `window.bottom` = {self.bottom!r} m, got {self.top!r} m.")
        if not self.right > self.left:
            raise ConfigError(f"`window.right` must exceed `window.left` = {self.left!r} m, got {self.right!r} m.")
        if self.thickness < 0.0:
            raise ConfigError(f"`window.thickness` must be >= 0 m, got {self.thickness!r}.")

    @property
    def normal(self) -> np.ndarray:
        """n = [cos a, sin a, 0]."""
        return np.array([np.cos(self.normal_angle), np.sin(self.normal_angle), 0.0])

    @property
    def lateral(self) -> np.ndarray:
        """u = [-sin a, cos a, 0]."""
        return np.array([-np.sin(self.normal_angle), np.cos(self.normal_angle), 0.0])

    @property
    def opening(self) -> tuple[float, float]:
        """(width right - left, height top - bottom) [m]."""
        return self.right - self.left, self.top - self.bottom

    def to_wall(self, points: np.ndarray) -> np.ndarray:
        """Wall-frame coordinates (s, u, z) of points (..., 3): s along n, u along the wall."""
        P = np.asarray(points, dtype=float)
        d = P[..., :2] - np.asarray(self.origin)
        c, s = np.cos(self.normal_angle), np.sin(self.normal_angle)
        return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1], P[..., 2]], axis=-1)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """[m] to the wall: the union of four slab pieces around the opening (below, above, left, right)."""
        W = self.to_wall(points)
        th, inf = self.thickness, np.inf
        pieces = [((0.0, -inf, -inf), (th, inf, self.bottom)), ((0.0, -inf, self.top), (th, inf, inf)),
                  ((0.0, -inf, -inf), (th, self.left, inf)), ((0.0, self.right, -inf), (th, inf, inf))]
        return np.min(np.stack([box_distance(W, lo, hi) for lo, hi in pieces]), axis=0)

    def as_dict(self) -> dict:
        return {"origin": list(self.origin), "normal_angle": self.normal_angle, "left": self.left,
                "right": self.right, "bottom": self.bottom, "top": self.top, "thickness": self.thickness}


@dataclass(frozen=True, slots=True, kw_only=True)
class Ceiling3D:
    """The half-space z >= height [m]."""

    height: float
    name = "ceiling"

    def __post_init__(self) -> None:
        object.__setattr__(self, "height", _finite("ceiling.height", self.height))

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        return self.height - np.asarray(points, dtype=float)[..., 2]

    def as_dict(self) -> dict:
        return {"height": self.height}


@dataclass(frozen=True, slots=True, kw_only=True)
class Ground3D:
    """The half-space z <= height [m] (the floor)."""

    height: float = 0.0
    name = "ground"

    def __post_init__(self) -> None:
        object.__setattr__(self, "height", _finite("ground.height", self.height))

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(points, dtype=float)[..., 2] - self.height

    def as_dict(self) -> dict:
        return {"height": self.height}


_OBSTACLES = (Window3D, Ceiling3D, Ground3D)


def _check_obstacles(obstacles: object) -> tuple:
    return check_obstacles(obstacles, _OBSTACLES)


# ------------------------------------------------------------------------------- phase specs

@dataclass(frozen=True, slots=True, kw_only=True)
class Release3D(Release):
    """End of a taut phase on S_1 (tension zero): the load's jet at t_1 (as :class:`.hybrid.Release`).

    Parameters
    ----------
    position, velocity : (3,)
        x_L(t_1) [m], xdot_L(t_1) [m/s]: they fix the ballistic arc.
    jerk : (3,)
        x_L^(3)(t_1) [m/s^3], |jerk| >= MIN_RELEASE_JERK: p(t_1) = jerk/|jerk|, T ~ m_L |jerk| (t_1 - t).
    snap, crackle : (3,), optional
        x_L^(4), x_L^(5) at t_1; None leaves them free. The acceleration is fixed by S_1: -g e3.
    """

    _DIM = 3


@dataclass(frozen=True, slots=True, kw_only=True)
class Catch3D:
    """Re-tension at the end of a slack phase (guard S_2).

    Parameters
    ----------
    direction : (3,)
        p at re-tension (quadrotor to load), normalised here; x_Q(t_2) = x_L(t_2) - l p.
    separation_rate : float
        s = p . (v_L - v_Q) > 0 just before the jerk [m/s]; impulse mu s, energy lost mu s^2 / 2.
    cable_rate : (3,)
        pdot through the impact [1/s], perpendicular to p (the tangential relative velocity
        l pdot is unchanged by the impulse). Planar: swing_rate [cos phi_L, sin phi_L].
    quad_derivatives : (k - 2, 3) array, optional
        x_Q^(2..k-1)(t_2^-) (NaN rows free); default xddot_Q = (m_L/m_Q) g e3, x_Q^(3) = 0, rest free.
    tension_rates : array, optional
        T^(j) after the catch beyond the orders F fixes (default 0), as :func:`.hybrid_phases.catch_jet`.
    """

    direction: np.ndarray
    separation_rate: float
    cable_rate: np.ndarray = (0.0, 0.0, 0.0)
    quad_derivatives: np.ndarray | None = None
    tension_rates: np.ndarray | None = None

    def __post_init__(self) -> None:
        d = _vec("catch.direction", self.direction)
        nd = float(np.linalg.norm(d))
        if not nd > 1e-12:
            raise ConfigError(f"`catch.direction` must be a nonzero 3-vector, got {d.tolist()!r}.")
        d = d / nd
        d.setflags(write=False)
        object.__setattr__(self, "direction", d)
        _check_catch_common(self, DIM)
        w = _vec("catch.cable_rate", self.cable_rate)
        if abs(float(w @ d)) > PERP_TOL * max(1.0, float(np.linalg.norm(w))):
            raise ConfigError(f"`catch.cable_rate` must be perpendicular to `catch.direction` (|p| = 1), got "
                              f"p . pdot = {float(w @ d):.3g} 1/s.")
        object.__setattr__(self, "cable_rate", w)

    @property
    def tangential_rate(self) -> np.ndarray:
        """pdot through the impact [1/s] (the cable rate)."""
        return self.cable_rate


@dataclass(frozen=True, slots=True, kw_only=True)
class TautPhase3D(TautPhase):
    """A taut phase: the load (flat output x_L) through via points (as :class:`.hybrid.TautPhase`).

    Parameters
    ----------
    durations : (N,) array
        Segment durations [s].
    via : (N - 1, 3) array, optional
        Load positions at the interior knots [m].
    release : Release3D, optional
        The phase ends on S_1 (required unless last).
    goal : (3,), optional
        End position of the last phase [m].
    goal_derivatives : (k - 1, 3) array, optional
        x_L^(1..k-1) at the goal; default rest.
    """

    _DIM = 3
    _RELEASE = Release3D


@dataclass(frozen=True, slots=True, kw_only=True)
class SlackPhase3D(SlackPhase):
    """A zero-tension phase: the quadrotor (flat output x_Q) flies while the load is ballistic.

    Parameters
    ----------
    durations : (N,) array
        Segment durations [s] of the quadrotor path.
    catch : Catch3D
    via : (N - 1, 3) array, optional
        Quadrotor positions at the interior knots [m].
    """

    _DIM = 3
    _CATCH = Catch3D


# ------------------------------------------------------------------------------- records

@dataclass(frozen=True, slots=True)
class PlanSample3D:
    """A 3D plan evaluated at times t (leading shape (M,)).

    Attributes
    ----------
    t : (M,) array
    mode : (M,) array of str
        "taut" / "slack" (right-continuous at the switches).
    xs : (M, 24) array
        Slack-coordinate state, :mod:`slung_ctrl.models.spatial` order.
    state : (M, 24) array
        Taut-chart state (NaN in slack phases).
    x_L, v_L, a_L, x_Q, v_Q, a_Q : (M, 3) arrays
        [m], [m/s], [m/s^2].
    p : (M, 3) array
        Cable direction (NaN in slack phases).
    R : (M, 3, 3) array
    Omega : (M, 3) array
        [rad/s].
    yaw : (M, 3) array
        psi and derivatives 0..2.
    tension, thrust : (M,) arrays
        T [N] (0 in slack), f [N].
    moment : (M, 3) array
        M [N m].
    input : (M, 4) array
        [f, M].
    flags : tuple of (index array, SpatialFlag)
        The taut-phase flags with the sample indices they cover.
    """

    t: np.ndarray
    mode: np.ndarray
    xs: np.ndarray
    state: np.ndarray
    x_L: np.ndarray
    v_L: np.ndarray
    a_L: np.ndarray
    x_Q: np.ndarray
    v_Q: np.ndarray
    a_Q: np.ndarray
    p: np.ndarray
    R: np.ndarray
    Omega: np.ndarray
    yaw: np.ndarray
    tension: np.ndarray
    thrust: np.ndarray
    moment: np.ndarray
    input: np.ndarray
    flags: tuple = ()

    @property
    def tilt(self) -> np.ndarray:
        """(M,) angle of the thrust axis b3 = R e3 from e3 [rad]."""
        return np.arccos(np.clip(self.R[:, 2, 2], -1.0, 1.0))

    @property
    def moment_size(self) -> np.ndarray:
        """(M,) |M| = ||M||_2 [N m], what the moment limit bounds in 3D."""
        return np.linalg.norm(self.moment, axis=-1)


def _constant_yaw(psi: float) -> Callable:
    def yaw(t):
        out = np.zeros(np.shape(t) + (3,))
        out[..., 0] = psi
        return out
    return yaw


def _check_yaw(yaw: object) -> Callable:
    if callable(yaw):
        def checked(t, _f=yaw):
            y = np.asarray(_f(np.asarray(t, dtype=float)), dtype=float)
            if y.shape != np.shape(t) + (3,) or not np.all(np.isfinite(y)):
                raise ConfigError(f"`yaw(t)` must return finite (psi, psidot, psiddot) of shape {np.shape(t) + (3,)}, "
                                  f"got shape {y.shape}.")
            return y
        return checked
    try:
        v = float(yaw)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"`yaw` must be a number in rad or a callable t -> (M, 3) jet, got {yaw!r}.") from None
    if not np.isfinite(v):
        raise ConfigError(f"`yaw` must be finite, got {yaw!r}.")
    return _constant_yaw(v)


def _taut_flag3(phase: _Phase, s: np.ndarray, vehicle: Vehicle, t_abs: np.ndarray, psi: np.ndarray) -> SpatialFlag:
    """3D flag of a taut phase at local times s (M,); through b = a/(t - t_1) on a release segment."""
    tr = phase.traj
    s = np.clip(s, 0.0, tr.duration)
    if phase.release_b is None:
        return _flat3.flag(tr.flat(s), psi, vehicle, t=t_abs)
    on_rel = s >= tr.knots[-2]
    parts = {}
    if np.any(~on_rel):
        parts[False] = _flat3.flag(tr.flat(s[~on_rel]), psi[~on_rel], vehicle, t=t_abs[~on_rel])
    if np.any(on_rel):
        x_l, b, p, a, tension = _release_jets(phase, s[on_rel], 4, vehicle)
        _ph_check_b(b, t_abs[on_rel])
        x_q, force, _ = _thrust_vector(x_l, p, a, vehicle, t_abs[on_rel])
        parts[True] = _spatial_flag_from_jets(x_l, psi[on_rel], x_q, p, tension, force, vehicle, t_abs[on_rel])
    if len(parts) == 1:
        return next(iter(parts.values()))
    out = {}
    for name in SpatialFlag.__dataclass_fields__:
        arrs = {k: getattr(v, name) for k, v in parts.items()}
        full = np.empty((s.size,) + arrs[True].shape[1:])
        full[on_rel] = arrs[True]
        full[~on_rel] = arrs[False]
        out[name] = full
    return SpatialFlag(**out)


def _slack_eval3(phase: _Phase, s: np.ndarray, vehicle: Vehicle, t_abs: np.ndarray, psi: np.ndarray) -> dict:
    s = np.clip(s, 0.0, phase.traj.duration)
    x_q = phase.traj.flat(s)                                        # (M, 7, 3)
    q = quad_flag(x_q, psi, vehicle, t_abs)
    x1, v1 = phase.load_start
    x_l = _ph.ballistic_jet(x1, v1, s, vehicle.gravity, 2)
    return {"x_q": x_q, "quad": q, "x_l": x_l}


@dataclass(frozen=True, slots=True)
class HybridPlan3D:
    """A planned 3D hybrid trajectory: phases, switching events, yaw and the feasibility report.

    The services of :class:`.hybrid.HybridPlan` (``duration``, ``switch_times``,
    ``slack_intervals``, ``phase_index``, ``input_at``, ``input_function``) are the planar
    class's own functions (they only use ``sample`` and ``_input_in``, defined here in 3D).

    Attributes
    ----------
    vehicle : Vehicle
    phases : tuple of :class:`.hybrid._Phase`
        Solved phases (x_L polynomial in taut phases, x_Q in slack ones; coefficients (N, n+1, 3)).
    events : tuple of PlanEvent
        States in the 3D slack coordinates (24,).
    order : int
    report : FeasibilityReport or None
    planning_time : float
        [s].
    obstacles : tuple
    load_radius, quad_radius : float
        [m].
    yaw : callable
        t (M,) -> psi jet (M, 3).
    """

    vehicle: Vehicle
    phases: tuple
    events: tuple
    order: int
    report: FeasibilityReport | None = None
    planning_time: float = float("nan")
    obstacles: tuple = ()
    load_radius: float = 0.05
    quad_radius: float = 0.1
    yaw: Callable = field(default=_constant_yaw(0.0), repr=False)
    _knots: np.ndarray = field(default=None, repr=False)

    def __post_init__(self) -> None:
        k = np.array([ph.t_start for ph in self.phases] + [self.phases[-1].t_end])
        k.setflags(write=False)
        object.__setattr__(self, "_knots", k)

    # Shared with the planar plan: they use only phases/events/_knots, sample and _input_in.
    duration = HybridPlan.duration
    switch_times = HybridPlan.switch_times
    slack_intervals = HybridPlan.slack_intervals
    phase_index = HybridPlan.phase_index
    _times = HybridPlan._times
    input_at = HybridPlan.input_at
    input_function = HybridPlan.input_function

    def initial_state(self) -> np.ndarray:
        """Taut state (24,) at t = 0."""
        return self.sample(np.array([0.0])).state[0]

    def sample(self, t: object) -> PlanSample3D:
        """Evaluate the plan at times t (M,) [s]: states, inputs, tension (vectorised per phase)."""
        t = self._times(t)
        M = t.size
        idx = self.phase_index(t)
        v = self.vehicle
        psi = self.yaw(t)
        nan3 = lambda: np.full((M, 3), np.nan)  # noqa: E731
        x_L, v_L, a_L, x_Q, v_Q, a_Q, p, Om, mom = (nan3() for _ in range(9))
        R = np.full((M, 3, 3), np.nan)
        tension, thrust = np.zeros(M), np.zeros(M)
        state = np.full((M, _m3.N_X), np.nan)
        mode = np.empty(M, dtype=object)
        flags = []
        for i, ph in enumerate(self.phases):
            sel = np.flatnonzero(idx == i)
            if sel.size == 0:
                continue
            s = t[sel] - ph.t_start
            mode[sel] = ph.kind
            if ph.kind == TAUT:
                fl = _taut_flag3(ph, s, v, t[sel], psi[sel])
                flags.append((sel, fl))
                x_L[sel], v_L[sel], a_L[sel] = fl.x_L[:, 0], fl.x_L[:, 1], fl.x_L[:, 2]
                x_Q[sel], v_Q[sel], a_Q[sel] = fl.x_Q[:, 0], fl.x_Q[:, 1], fl.x_Q[:, 2]
                p[sel], R[sel], Om[sel], mom[sel] = fl.p[:, 0], fl.R, fl.Omega, fl.moment
                tension[sel], thrust[sel] = fl.tension[:, 0], fl.thrust[:, 0]
                state[sel] = fl.state
            else:
                e = _slack_eval3(ph, s, v, t[sel], psi[sel])
                q = e["quad"]
                x_L[sel], v_L[sel], a_L[sel] = e["x_l"][:, 0], e["x_l"][:, 1], e["x_l"][:, 2]
                x_Q[sel], v_Q[sel], a_Q[sel] = e["x_q"][:, 0], e["x_q"][:, 1], e["x_q"][:, 2]
                R[sel], Om[sel], mom[sel], thrust[sel] = q.R, q.Omega, q.moment, q.thrust[:, 0]
        xs = np.empty((M, _m3.N_XS))
        xs[:, _m3.IS_X_L], xs[:, _m3.IS_V_L] = x_L, v_L
        xs[:, _m3.IS_X_Q], xs[:, _m3.IS_V_Q] = x_Q, v_Q
        xs[:, _m3.IS_R], xs[:, _m3.IS_OMEGA_Q] = R.reshape(M, 9), Om
        u = np.concatenate([thrust[:, None], mom], axis=-1)
        return PlanSample3D(t, mode.astype(str), xs, state, x_L, v_L, a_L, x_Q, v_Q, a_Q, p, R, Om, psi,
                            tension, thrust, mom, u, tuple(flags))

    def _input_in(self, i: int, t: float) -> np.ndarray:
        """Input [f, M1, M2, M3] of phase i at time t (clamped into the phase), exact."""
        ph = self.phases[i]
        s = np.array([float(np.clip(t - ph.t_start, 0.0, ph.duration))])
        tt = np.array([t])
        psi = self.yaw(tt)
        if ph.kind == TAUT:
            return _taut_flag3(ph, s, self.vehicle, tt, psi).input[0]
        return _slack_eval3(ph, s, self.vehicle, tt, psi)["quad"].input[0]


# ------------------------------------------------------------------------------- planning

def _check_vehicle(vehicle: object) -> Vehicle:
    if not isinstance(vehicle, Vehicle):
        raise ConfigError(f"`vehicle` must be a slung_ctrl.Vehicle, got {type(vehicle).__name__}.")
    for name in ("quad_mass", "load_mass", "cable_length", "gravity"):
        if np.ndim(getattr(vehicle, name)) != 0:
            raise ConfigError(f"`vehicle.{name}` must be a scalar for planning, got shape {np.shape(getattr(vehicle, name))}.")
    if np.shape(vehicle.quad_inertia) not in ((), (3, 3)):
        raise ConfigError("`vehicle.quad_inertia` must be a scalar or a 3x3 matrix for planning, not a batch.")
    return vehicle


def _check_phases(phases: object) -> tuple:
    return _check_phases_d(phases, TautPhase3D, SlackPhase3D)


def _slack_state(x_l, v_l, x_q, v_q, q: QuadFlag, i: int = 0) -> np.ndarray:
    xs = np.empty(_m3.N_XS)
    xs[_m3.IS_X_L], xs[_m3.IS_V_L], xs[_m3.IS_X_Q], xs[_m3.IS_V_Q] = x_l, v_l, x_q, v_q
    xs[_m3.IS_R], xs[_m3.IS_OMEGA_Q] = q.R[i].reshape(9), q.Omega[i]
    return xs


def plan_hybrid_3d(
    vehicle: Vehicle,
    start: object,
    phases: object,
    *,
    yaw: float | Callable = 0.0,
    order: int = 6,
    start_derivatives: object = None,
    obstacles: object = (),
    load_radius: float = 0.05,
    quad_radius: float = 0.1,
    tension_margin: float | None = None,
    switch_window: float = SWITCH_WINDOW,
    slack_margin: float = SLACK_MARGIN,
    limits: InputLimits | None = None,
    check_dt: float = CHECK_DT,
    check: bool = True,
    release_continuity: int = 1,
    max_tilt: float = MAX_TILT,
) -> HybridPlan3D:
    """Plan a taut/slack/taut... hybrid trajectory of the 3D system (Definition 1).

    Parameters
    ----------
    vehicle : Vehicle
        Scalar fields; J_Q a scalar (isotropic) or a 3x3 matrix.
    start : (3,)
        x_L(0) [m].
    phases : sequence
        TautPhase3D, SlackPhase3D, TautPhase3D, ...
    yaw : float or callable
        psi [rad] (constant) or ``yaw(t) -> (M, 3)`` (psi, psidot, psiddot) on the whole plan.
    order : int
        k of (44): 6 (default), 7 or 8.
    start_derivatives : (k - 1, 3), optional
        x_L^(1..k-1)(0); default rest.
    obstacles : sequence of Window3D / Ceiling3D / Ground3D
    load_radius, quad_radius : float
        [m] radii of the load and quadrotor spheres.
    tension_margin, switch_window, slack_margin, limits, check_dt, check, release_continuity
        As :func:`slung_ctrl.trajectory.hybrid.plan_hybrid` (|M| is the Euclidean norm here).
    max_tilt : float
        [rad] largest angle of the thrust axis from vertical (:func:`feasibility_3d`).

    Returns
    -------
    HybridPlan3D

    Raises
    ------
    TrajectoryError
        Phases that cannot connect, a window opening not wider (or not taller) than the load,
        no tension after an impact, or (``check=True``) any failed feasibility check, named.
    ConfigError
        Malformed arguments.
    """
    t_wall = _time.perf_counter()
    vehicle = _check_vehicle(vehicle)
    k, release_continuity, jet_in = _check_orders(order, release_continuity, start_derivatives, DIM)
    yaw_fn = _check_yaw(yaw)
    x0 = _vec("start", start)
    specs = _check_phases(phases)
    obstacles = _check_obstacles(obstacles)
    load_radius = _positive("load_radius", load_radius, strict=False)
    quad_radius = _positive("quad_radius", quad_radius, strict=False)
    for o in obstacles:
        if isinstance(o, Window3D):
            w, h = o.opening
            if not min(w, h) > 2.0 * load_radius:
                raise TrajectoryError(
                    f"the window opening (width right - left = {w:.6g} m, height top - bottom = {h:.6g} m) is not "
                    f"wider than the load (diameter 2 load_radius = {2 * load_radius:.6g} m): the load cannot pass "
                    "the window constraint.")
    ml, g = vehicle.load_mass, vehicle.gravity
    pos_in = x0
    t0 = 0.0
    solved: list[_Phase] = []
    events: list[PlanEvent] = []
    release_state = None
    for i, spec in enumerate(specs):
        where = f"phases[{i}] ({'taut' if i % 2 == 0 else 'slack'})"
        if isinstance(spec, TautPhase3D):
            ph, xl_end, b_end = _solve_taut(spec, pos_in, jet_in, k, t0, g, where)
            solved.append(ph)
            if xl_end is None:
                break
            t1 = ph.t_end
            # x_Q jet at t_1^+: state and thrust vector continuous, x_Q^(j>=3) jumps (release_slack_jet).
            xq_end = _ph.release_slack_jet(xl_end, b_end, vehicle)
            fl1 = _taut_flag3(ph, np.array([ph.duration]), vehicle, np.array([t1]), yaw_fn(np.array([t1])))
            xs_rel = _m3.taut_to_slack(fl1.state[0], vehicle)
            events.append(PlanEvent(t1, SLACK, xs_rel.copy(), xs_rel.copy()))
            release_state = (xl_end[0].copy(), xl_end[1].copy(), xq_end)
            t0 = t1
        else:
            c = spec.catch
            ph, xl2, vl2, xq_end, end = _solve_slack(spec, release_state, k, vehicle, t0, release_continuity, where)
            solved.append(ph)
            t2 = ph.t_end
            F = _ph.quad_force_jet(xq_end, vehicle)                                    # (k - 2, 3)
            q = attitude_from_force(F[None, :3], yaw_fn(np.array([t2])), _inertia(vehicle), np.array([t2]))
            pre = _slack_state(xl2, vl2, xq_end[0], xq_end[1], q)
            x_jet, ev = _catch(where, c, pre, t2, xl2, F, end, k, vehicle, _m3, _m3.IS_V_L, _m3.IS_V_Q)
            events.append(ev)
            pos_in = xl2
            jet_in = x_jet[1:k]
            t0 = t2
    plan = HybridPlan3D(vehicle, tuple(solved), tuple(events), k, None, float("nan"), obstacles, load_radius,
                        quad_radius, yaw_fn)
    if tension_margin is None:
        tension_margin = TENSION_MARGIN_FRACTION * ml * g
    report = feasibility_3d(plan, tension_margin=tension_margin, switch_window=switch_window,
                            slack_margin=slack_margin, limits=limits, check_dt=check_dt, max_tilt=max_tilt)
    plan = dataclasses.replace(plan, report=report, planning_time=_time.perf_counter() - t_wall)
    if check and not report.ok:
        msgs = "; ".join(f"{c.name}: {c.detail}" for c in report.failed())
        raise TrajectoryError(f"the hybrid plan violates {len(report.failed())} constraint(s): {msgs}.")
    return plan


# ------------------------------------------------------------------------------- feasibility, simulation

def feasibility_3d(plan: HybridPlan3D, *, max_tilt: float = MAX_TILT, **kwargs) -> FeasibilityReport:
    """Dense-grid feasibility of a 3D plan: the checks of :func:`.hybrid.feasibility`.

    Keyword arguments as there (tension_margin, switch_window, slack_margin, limits,
    check_dt); the 3D sample supplies |M| = ||M||_2 for the moment limit and the angle of
    b3 = R e3 from e3 for ``tilt max`` (default 80 deg: beyond 90 deg the quadrotor flips and the
    yaw construction is singular where b3 is horizontal along the heading). The grid: uniform
    ``check_dt`` (default 1 ms) plus every knot and switch time.
    """
    if not isinstance(plan, HybridPlan3D):
        raise ConfigError(f"`plan` must be a HybridPlan3D, got {type(plan).__name__}.")
    return feasibility(plan, max_tilt=max_tilt, **kwargs)  # type: ignore[arg-type]


def simulate_plan_3d(plan: HybridPlan3D, dt: float = 1e-3, *, restitution: float = 0.0):
    """Fly the plan's feedforward inputs open loop through the 3D hybrid model.

    :func:`slung_ctrl.models.hybrid.simulate_hybrid` with ``model=spatial_model()`` (RK4 on a
    uniform grid of step <= ``dt`` [s], events located by Brent's method), from the plan's initial
    taut state. Returns the HybridTrajectory (states in the 3D slack coordinates).
    """
    from ..models.hybrid import simulate_hybrid, spatial_model

    if not isinstance(plan, HybridPlan3D):
        raise ConfigError(f"`plan` must be a HybridPlan3D, got {type(plan).__name__}.")
    dt = _positive("dt", dt)
    n = max(1, int(np.ceil(plan.duration / dt - 1e-9)))          # uniform step <= dt
    t_grid = np.linspace(0.0, plan.duration, n + 1)
    return simulate_hybrid(plan.vehicle, plan.initial_state(), plan.input_function(t_grid), t_grid,
                           model=spatial_model(), restitution=restitution)


def compare_simulation_3d(plan: HybridPlan3D, sim) -> dict:
    """Plan-versus-simulation figures of merit for a 3D HybridTrajectory on its own grid.

    As :func:`.hybrid.compare_simulation`, plus ``sim_clearances_certified_m``: the clearance
    minus half the largest displacement between grid samples, a lower bound of the clearance
    along the whole continuous path (a signed distance is 1-Lipschitz; between samples each
    body stays within half a step's chord of one of them, up to O(dt^2) curvature).
    """
    v = plan.vehicle
    smp = plan.sample(sim.t)
    xl, xq = sim.xs[:, _m3.IS_X_L], sim.xs[:, _m3.IS_X_Q]
    dl = np.linalg.norm(xl - smp.x_L, axis=-1)
    dq = np.linalg.norm(xq - smp.x_Q, axis=-1)
    catches = [e.t for e in plan.events if e.kind == TAUT]
    t_imp = catches[0] if catches else np.inf
    before = sim.t < t_imp
    sim_iv, plan_iv = sim.slack_intervals(), plan.slack_intervals()
    iv_err = (float(np.max(np.abs(np.array(sim_iv) - np.array(plan_iv))))
              if len(sim_iv) == len(plan_iv) and sim_iv else float("inf"))
    mom = []
    for ev in sim.events:
        if ev.kind != TAUT:
            continue
        b = ev.state_before
        a = _m3.taut_to_slack(ev.state_after, v)
        pb = v.load_mass * b[_m3.IS_V_L] + v.quad_mass * b[_m3.IS_V_Q]
        pa = v.load_mass * a[_m3.IS_V_L] + v.quad_mass * a[_m3.IS_V_Q]
        mom.append(float(np.max(np.abs(pb - pa))))
    taut = sim.mode == TAUT
    step_l = np.max(np.linalg.norm(np.diff(xl, axis=0), axis=-1)) if xl.shape[0] > 1 else 0.0
    step_q = np.max(np.linalg.norm(np.diff(xq, axis=0), axis=-1)) if xq.shape[0] > 1 else 0.0
    clear, cert = {}, {}
    for o in plan.obstacles:
        for body, vals in clearances(o, xl, xq, taut, plan.load_radius, plan.quad_radius).items():
            finite = vals[np.isfinite(vals)]
            c = float(finite.min()) if finite.size else float("inf")
            clear[f"{o.name} {body}"] = c
            half = 0.5 * max(step_l, step_q) if body == "cable" else 0.5 * (step_l if body == "load" else step_q)
            cert[f"{o.name} {body}"] = c - half
    return {
        "max_load_dev_before_impact_m": float(dl[before].max()) if np.any(before) else 0.0,
        "max_quad_dev_before_impact_m": float(dq[before].max()) if np.any(before) else 0.0,
        "max_load_dev_after_impact_m": float(dl[~before].max()) if np.any(~before) else 0.0,
        "max_quad_dev_after_impact_m": float(dq[~before].max()) if np.any(~before) else 0.0,
        "plan_slack_intervals": [list(iv) for iv in plan_iv],
        "sim_slack_intervals": [list(iv) for iv in sim_iv],
        "slack_interval_error_s": iv_err,
        "impact_momentum_error_Ns": mom,
        "sim_clearances_m": clear,
        "sim_clearances_certified_m": cert,
        "sim_grid_dt_s": float(np.max(np.diff(sim.t))) if sim.t.size > 1 else 0.0,
        "sim_events": [(float(e.t), e.kind) for e in sim.events],
    }
