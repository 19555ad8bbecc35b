"""The 3D adapter of the hybrid planner (paper Sec. III, Definition 1), and the 3D plan.

:data:`SPATIAL` tells :func:`.planner.plan` what the 3D system is (beyond the paper, whose
Sec. III is planar): the model :mod:`slung_ctrl.models.spatial`, the flatness of
:mod:`slung_ctrl.flatness.spatial` with the yaw psi(t) as the extra flat output (Lemma 1,
Remark 2), and, in slack phases, the free-quadrotor flatness :func:`quad_flag`:
F = m_Q (xddot_Q + g e3) (14), b3 = F/|F|, b1 from the yaw, Omega, Omegadot from the jets,
M = J_Q Omegadot + Omega x J_Q Omega (16). Phase structure, switching conditions and checks are
the planar ones (:mod:`.planner`, :mod:`.feasibility`), with |M| the Euclidean norm of the body
moment. Conventions: (x, y, z), e3 = [0, 0, 1]; state orders of :mod:`slung_ctrl.models.spatial`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, ClassVar

import numpy as np

from ..errors import ConfigError, ShapeError, TrajectoryError
from ..flatness import jets
from ..flatness import spatial as flat3
from ..flatness.planar import SINGULAR_RTOL, raise_where
from ..flatness.spatial import SpatialFlag
from ..models import spatial as model
from ..params import Vehicle
from . import jets as hjets
from .feasibility import MAX_TILT, feasibility
from .obstacles import OBSTACLE_TYPES_3D, Window3D
from .phases import SlackPhase3D, TautPhase3D
from .records import FeasibilityReport, Geometry, PlanBase, PlanSample3D, SlackSample
from .planner import plan
from .simulate import compare_simulation, simulate_plan, spatial_model

__all__ = ["SPATIAL", "SpatialGeometry", "QuadFlag", "HybridPlan3D", "pivot_swing_3d", "quad_flag",
           "attitude_from_force", "plan_hybrid_3d", "feasibility_3d", "simulate_plan_3d", "compare_simulation_3d"]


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

    Returns
    -------
    QuadFlag
        F and f (derivatives 0..2), R, Rdot, Omega, Omegadot, M and [f, M].

    Raises
    ------
    FlatnessError
        |F| ~ 0 or b3 parallel to the heading [cos psi, sin psi, 0].
    """
    F = np.asarray(force, dtype=float)[..., :3, :]
    psi = np.asarray(yaw, dtype=float)[..., :3]
    raise_where(~(np.linalg.norm(F[..., 0, :], axis=-1) > SINGULAR_RTOL),
                 f"thrust |F| <= {SINGULAR_RTOL:g} N (zero thrust: R e3 undefined)", t)
    f = jets.norm(F)
    R, Omega, Omegadot, moment = flat3.attitude_jet(F, f, psi, inertia, t)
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
    t : (...) array, optional
        Times [s], only to name singular samples in errors.

    Returns
    -------
    QuadFlag
        With (14) F = m_Q (xddot_Q + g e3) and (16) M = J_Q Omegadot + Omega x J_Q Omega.
    """
    xq = jets.as_jet("x_q", x_q, rank=1, min_order=4, dim=3)
    psi = jets.as_jet("yaw", yaw, rank=0, min_order=2)
    F = hjets.quad_force_jet(xq[..., :5, :], vehicle)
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




#: The 3D pivot swing (a planning aid): :func:`.jets.pivot_swing_vector` with (3,) vectors.
pivot_swing_3d = hjets.pivot_swing_vector


# ------------------------------------------------------------------------------- the adapter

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
                raise ShapeError(f"`yaw(t)` must return finite (psi, psidot, psiddot) of shape {np.shape(t) + (3,)}, "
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



class SpatialGeometry(Geometry):
    """The 3D system for :func:`.planner.plan`: the maps of :class:`.records.Geometry`.

    Beyond the plane it carries the yaw jet psi (``check_yaw``), the attitude as R in SO(3) with
    body rate Omega, and J_Q as a scalar or a (3, 3) matrix.

    Attributes
    ----------
    dim, model, hybrid_model, taut_phase, slack_phase, obstacle_types, flag_type, sample_type, velocity_index, sample_fields, certify_clearances
        As in :class:`.records.Geometry`; :data:`SPATIAL` below gives their values.
    """

    # The protocol of :class:`.records.Geometry` documents the arguments and returns of these
    # maps; here each docstring says what changes in 3D: the yaw, R in SO(3), J_Q a matrix.

    def inertia_ok(self, vehicle: Vehicle) -> bool:
        """In 3D J_Q may be a scalar (isotropic) or a (3, 3) matrix, but not a batch."""
        return np.shape(vehicle.quad_inertia) in ((), (3, 3))

    def check_yaw(self, yaw: object) -> Callable:
        """None means psi = 0; a constant [rad] or a callable ``t -> (M, 3)`` is checked at each call."""
        return _check_yaw(0.0 if yaw is None else yaw)

    def check_window(self, obstacle: object, load_radius: float) -> None:
        """A :class:`.obstacles.Window3D` must be both wider and taller than the load's diameter."""
        if isinstance(obstacle, Window3D):
            w, h = obstacle.opening
            if not min(w, h) > 2.0 * load_radius:
                raise TrajectoryError(
                    f"the window opening (width right - left = {w:.6g} m, height top - bottom = {h:.6g} m) is not "
                    f"wider than the load (diameter 2 load_radius = {2 * load_radius:.6g} m): the load cannot pass "
                    "the window constraint.")

    def flag(self, x_l, vehicle, t, psi) -> SpatialFlag:
        """:func:`slung_ctrl.flatness.spatial.flag` of the load jet and the yaw jet ``psi``."""
        return flat3.flag(x_l, psi, vehicle, t=t)

    def assemble(self, x_l, x_q, p, tension, force, f, vehicle, t, psi) -> SpatialFlag:
        """The SpatialFlag from the release segment's jets; ``f`` is recomputed by :func:`attitude_from_force`."""
        return _spatial_flag_from_jets(x_l, psi, x_q, p, tension, force, vehicle, t)

    def slack_eval(self, phase, s, vehicle, t, psi) -> SlackSample:
        """Ballistic load (12) and the free quadrotor of :func:`quad_flag`, whose record is ``attitude``."""
        s = np.clip(s, 0.0, phase.traj.duration)
        x_q = phase.traj.flat(s)                                        # (M, 7, 3)
        q = quad_flag(x_q, psi, vehicle, t)
        x1, v1 = phase.load_start
        return SlackSample(hjets.ballistic_jet(x1, v1, s, vehicle.gravity, 2), x_q, q.thrust, q.moment, q)

    def pre_impact(self, x_l, v_l, x_q, force, vehicle, t, psi) -> np.ndarray:
        """The 3D slack state (24,): R and Omega from the force jet (three terms) and the yaw."""
        q = attitude_from_force(force[None, :3], psi, _inertia(vehicle), t)
        xs = np.empty(model.N_XS)
        xs[model.IS_X_L], xs[model.IS_V_L], xs[model.IS_X_Q], xs[model.IS_V_Q] = x_l, v_l, x_q[0], x_q[1]
        xs[model.IS_R], xs[model.IS_OMEGA_Q] = q.R[0].reshape(9), q.Omega[0]
        return xs

    def taut_fields(self, flag: SpatialFlag) -> dict:
        """p, R, Omega [rad/s], f [N] and M (3,) [N m] of the flag."""
        return {"p": flag.p[:, 0], "R": flag.R, "Omega": flag.Omega, "thrust": flag.thrust[:, 0],
                "moment": flag.moment}

    def slack_fields(self, sample: SlackSample) -> dict:
        """R, Omega, f and M of the sample's :class:`QuadFlag`; p stays NaN (no cable direction when slack)."""
        q = sample.attitude
        return {"R": q.R, "Omega": q.Omega, "thrust": q.thrust[:, 0], "moment": q.moment}

    def pack(self, kin, fields, psi) -> tuple:
        """The 3D slack state (M, 24), the input [f, M] (M, 4) and p, R, Omega, yaw for PlanSample3D."""
        x_L, v_L, _, x_Q, v_Q, _ = kin
        M = x_L.shape[0]
        xs = np.empty((M, model.N_XS))
        xs[:, model.IS_X_L], xs[:, model.IS_V_L] = x_L, v_L
        xs[:, model.IS_X_Q], xs[:, model.IS_V_Q] = x_Q, v_Q
        xs[:, model.IS_R], xs[:, model.IS_OMEGA_Q] = fields["R"].reshape(M, 9), fields["Omega"]
        u = np.concatenate([fields["thrust"][:, None], fields["moment"]], axis=-1)
        return xs, u, {"p": fields["p"], "R": fields["R"], "Omega": fields["Omega"], "yaw": psi}

    def positions(self, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x_L, x_Q) ``(..., 3)`` [m] of 3D slack states ``(..., 24)``."""
        return xs[..., model.IS_X_L], xs[..., model.IS_X_Q]

    @property
    def plan_type(self) -> type:
        """:class:`HybridPlan3D` (defined below, hence looked up at call time)."""
        return HybridPlan3D


#: The 3D geometry.
SPATIAL = SpatialGeometry(dim=3, model=model, hybrid_model=spatial_model(), obstacle_types=OBSTACLE_TYPES_3D,
                          taut_phase=TautPhase3D, slack_phase=SlackPhase3D, flag_type=SpatialFlag,
                          sample_type=PlanSample3D, velocity_index=(model.IS_V_L, model.IS_V_Q), certify_clearances=True,
                          sample_fields={"p": (3,), "R": (3, 3), "Omega": (3,), "thrust": (), "moment": (3,)})


@dataclass(frozen=True, slots=True)
class HybridPlan3D(PlanBase):
    """A planned 3D hybrid trajectory: the record of :class:`.records.PlanBase` plus the yaw.

    States of ``events`` are in the 3D slack coordinates (24,); ``sample(t)`` returns a
    :class:`.records.PlanSample3D`.

    Attributes
    ----------
    vehicle, phases, events, order, report, planning_time, obstacles, load_radius, quad_radius
        As in :class:`.records.PlanBase`.
    yaw : callable
        t (M,) -> psi jet (M, 3).
    """

    geometry: ClassVar[Geometry] = SPATIAL

    yaw: Callable = field(default=_constant_yaw(0.0), repr=False)

    def heading(self, t: np.ndarray) -> np.ndarray:
        """``yaw(t)``: (psi, psidot, psiddot) ``(M, 3)`` [rad, rad/s, rad/s^2]."""
        return self.yaw(t)


def plan_hybrid_3d(vehicle: Vehicle, start: object, phases: object, **options) -> HybridPlan3D:
    """Plan a taut/slack/taut... hybrid trajectory of the 3D system (Definition 1).

    :func:`.planner.plan` for this geometry; every argument after ``phases`` is keyword-only.

    Parameters
    ----------
    vehicle : Vehicle
        Scalar fields; J_Q a scalar (isotropic) or a 3x3 matrix.
    start : (3,)
        x_L(0) [m].
    phases : sequence
        TautPhase3D, SlackPhase3D, TautPhase3D, ...
    **options
        The keyword-only arguments of :func:`.planner.plan`, below.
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
        As :func:`.planar.plan_hybrid` (|M| is the Euclidean norm here).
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
    return plan(SPATIAL, vehicle, start, phases, **options)


# ------------------------------------------------------------------------------- feasibility, simulation

def _check_plan(plan: object) -> None:
    if not isinstance(plan, HybridPlan3D):
        raise ConfigError(f"`plan` must be a HybridPlan3D, got {type(plan).__name__}.")


def feasibility_3d(plan: HybridPlan3D, *, max_tilt: float = MAX_TILT, **kwargs) -> FeasibilityReport:
    """Dense-grid feasibility of a 3D plan: the checks of :func:`.feasibility.feasibility`.

    Keyword arguments as there (tension_margin, switch_window, slack_margin, limits,
    check_dt); the 3D sample supplies |M| = ||M||_2 for the moment limit and the angle of
    b3 = R e3 from e3 for ``tilt max`` (default 80 deg: beyond 90 deg the quadrotor flips and the
    yaw construction is singular where b3 is horizontal along the heading). The grid: uniform
    ``check_dt`` (default 1 ms) plus every knot and switch time.

    Parameters
    ----------
    plan : HybridPlan3D
        The plan.
    max_tilt : float or None, optional
        [rad] largest angle of b3 from e3 (default ``MAX_TILT``, 80 deg); None: no tilt check.
    **kwargs
        ``tension_margin``, ``switch_window``, ``slack_margin``, ``limits``, ``check_dt`` of
        :func:`.feasibility.feasibility`.

    Returns
    -------
    FeasibilityReport
        The checks and figures of the plan.

    Raises
    ------
    ConfigError
        ``plan`` is not a :class:`HybridPlan3D`.
    """
    _check_plan(plan)
    return feasibility(plan, max_tilt=max_tilt, **kwargs)  # type: ignore[arg-type]



def simulate_plan_3d(plan: HybridPlan3D, dt: float = 1e-3, *, restitution: float = 0.0):
    """Fly the plan's feedforward inputs open loop through the 3D hybrid model.

    :func:`.simulate.simulate_plan` (RK4 on a uniform grid of step <= ``dt`` [s] with
    ``model=spatial_model()``, events located by Brent's method) for a :class:`HybridPlan3D`.

    Parameters
    ----------
    plan : HybridPlan3D
        The plan.
    dt : float, optional
        Largest RK4 step [s].
    restitution : float, optional
        Coefficient of restitution of the cable jerk, in [0, 1].

    Returns
    -------
    HybridTrajectory
        States in the 3D slack coordinates (24,).

    Raises
    ------
    ConfigError
        ``plan`` is not a :class:`HybridPlan3D`, or ``dt`` is not > 0.
    """
    _check_plan(plan)
    return simulate_plan(plan, dt, restitution=restitution)


def compare_simulation_3d(plan: HybridPlan3D, sim) -> dict:
    """Plan-versus-simulation figures of merit of a 3D run: :func:`.simulate.compare_simulation`,
    with the certified clearances ``sim_clearances_certified_m`` and ``sim_grid_dt_s``.

    Parameters
    ----------
    plan : HybridPlan3D
        The plan.
    sim : HybridTrajectory
        A run of the 3D model (e.g. :func:`simulate_plan_3d`).

    Returns
    -------
    dict
        As :func:`.simulate.compare_simulation`.
    """
    return compare_simulation(plan, sim)
