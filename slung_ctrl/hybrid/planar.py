"""The planar adapter of the hybrid planner (paper Sec. III, Definition 1), and the planar plan.

:data:`PLANAR` tells :func:`.planner.plan` what the planar system is: the model
:mod:`slung_ctrl.models.planar` (slack state packing, ``impact``), the flatness of
:mod:`slung_ctrl.flatness.planar` (taut phases) and of the free quadrotor (slack phases:
f R e3 = m_Q (xddot_Q + g e3), phi_Q = atan2(-F_x, F_z), M = J_Q phiddot_Q (16)).
Conventions: (x, z), e3 = [0, 1], times in s, positions in m; the plan is a frozen record whose
``sample(t)`` evaluates everything on a time grid and whose ``input_function`` feeds
:func:`.simulate.simulate_hybrid`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..errors import ConfigError, TrajectoryError
from ..flatness import jets
from ..flatness import planar as flat
from ..flatness.planar import PlanarFlag
from ..models import planar as model
from ..params import Vehicle
from . import jets as hjets
from .obstacles import OBSTACLE_TYPES, Window
from .phases import SlackPhase, TautPhase
from .records import Geometry, PlanBase, PlanSample, SlackSample
from .planner import plan
from .simulate import planar_model

__all__ = ["PLANAR", "PlanarGeometry", "HybridPlan", "plan_hybrid"]

_XL, _XQ = [model.S_XL, model.S_ZL], [model.S_XQ, model.S_ZQ]
_VL, _VQ = [model.S_VXL, model.S_VZL], [model.S_VXQ, model.S_VZQ]


class PlanarGeometry(Geometry):
    """The planar system for :func:`.planner.plan`: the maps of :class:`.records.Geometry`.

    Attributes
    ----------
    dim, model, hybrid_model, taut_phase, slack_phase, obstacle_types, flag_type, sample_type, velocity_index, sample_fields, certify_clearances
        As in :class:`.records.Geometry`; :data:`PLANAR` below gives their values.
    """

    @property
    def plan_type(self) -> type:
        """:class:`HybridPlan`, the record :func:`.planner.plan` returns for this geometry."""
        return HybridPlan

    # The maps below implement the protocol of :class:`.records.Geometry`, where their arguments
    # and returns are documented; each docstring says only what the plane makes of it.

    def inertia_ok(self, vehicle: Vehicle) -> bool:
        """In the plane J_Q must be a scalar (``vehicle.planar_inertia`` 0-dimensional)."""
        return np.ndim(vehicle.planar_inertia) == 0

    def check_yaw(self, yaw: object) -> None:
        """ConfigError unless ``yaw`` is None: the planar model has no yaw."""
        if yaw is not None:
            raise ConfigError(f"`yaw` applies to the 3D planner (plan_hybrid_3d) only, got yaw={yaw!r}.")

    def check_window(self, obstacle: object, load_radius: float) -> None:
        """A :class:`.obstacles.Window` must open (top - bottom) wider than the load's diameter."""
        if isinstance(obstacle, Window) and not obstacle.opening > 2.0 * load_radius:
            raise TrajectoryError(
                f"the window opening top - bottom = {obstacle.opening:.6g} m is not wider than the load "
                f"(diameter 2 load_radius = {2 * load_radius:.6g} m): the load cannot pass the window constraint.")

    def flag(self, x_l, vehicle, t, psi) -> PlanarFlag:
        """:func:`slung_ctrl.flatness.planar.flag` of the load jet (``psi`` is None)."""
        return flat.flag(x_l, vehicle, t=t)

    def assemble(self, x_l, x_q, p, tension, force, f, vehicle, t, psi) -> PlanarFlag:
        """The PlanarFlag as :func:`slung_ctrl.flatness.planar.flag` builds it, from the jets.

        phi_L = atan2(p_x, -p_z), phi_Q = atan2(-F_x, F_z), M = J_Q phiddot_Q (20); ``t`` and
        ``psi`` are unused in the plane.
        """
        phi_l = jets.atan2(p[..., 0], -p[..., 1])
        phi_q = jets.atan2(-force[..., 0], force[..., 1])
        moment = np.asarray(vehicle.planar_inertia) * phi_q[..., 2]           # (20)
        state = np.stack([x_l[..., 0, 0], x_l[..., 0, 1], phi_l[..., 0], phi_q[..., 0],
                          x_l[..., 1, 0], x_l[..., 1, 1], phi_l[..., 1], phi_q[..., 1]], axis=-1)
        state_dot = np.stack([x_l[..., 1, 0], x_l[..., 1, 1], phi_l[..., 1], phi_q[..., 1],
                              x_l[..., 2, 0], x_l[..., 2, 1], phi_l[..., 2], phi_q[..., 2]], axis=-1)
        u = np.stack([f[..., 0], moment], axis=-1)
        return PlanarFlag(x_L=x_l[..., :7, :], x_Q=x_q[..., :5, :], p=p[..., :5, :], phi_L=phi_l[..., :5],
                          phi_Q=phi_q[..., :3], tension=tension[..., :5], thrust=f[..., :3], force=force[..., :3, :],
                          moment=moment, state=state, input=u, state_dot=state_dot)

    def slack_eval(self, phase, s, vehicle, t, psi) -> SlackSample:
        """Ballistic load (12) and the free planar quadrotor (16); ``attitude`` is the phi_Q jet."""
        s = np.clip(s, 0.0, phase.traj.duration)
        x_q = phase.traj.flat(s)                                        # (M, 7, 2)
        _, f, phi, M = hjets.planar_quad_flag(x_q, vehicle)
        x1, v1 = phase.load_start
        return SlackSample(hjets.ballistic_jet(x1, v1, s, vehicle.gravity, 2), x_q, f, M, phi)

    def pre_impact(self, x_l, v_l, x_q, force, vehicle, t, psi) -> np.ndarray:
        """The planar slack state (10,): phi_Q and its rate from atan2(-F_x, F_z) of the force jet."""
        phi_q = jets.atan2(-force[None, :2, 0], force[None, :2, 1])[0]
        pre = np.empty(model.N_XS)
        pre[_XL], pre[_XQ], pre[model.S_PHI_Q] = x_l, x_q[0], phi_q[0]
        pre[_VL], pre[_VQ], pre[model.S_DPHI_Q] = v_l, x_q[1], phi_q[1]
        return pre

    def taut_fields(self, flag: PlanarFlag) -> dict:
        """phi_L and phi_Q with two derivatives, f and M of the flag."""
        return {"phi_L": flag.phi_L[:, :3], "phi_Q": flag.phi_Q[:, :3], "thrust": flag.thrust[:, 0],
                "moment": flag.moment}

    def slack_fields(self, sample: SlackSample) -> dict:
        """phi_Q with two derivatives, f and M; phi_L stays NaN (no cable angle when slack)."""
        return {"phi_Q": sample.attitude[:, :3], "thrust": sample.thrust[:, 0], "moment": sample.moment}

    def pack(self, kin, fields, psi) -> tuple:
        """The planar slack state (M, 10), the input [f, M] and phi_L, phi_Q for PlanSample."""
        x_L, v_L, _, x_Q, v_Q, _ = kin
        phi_Q = fields["phi_Q"]
        xs = np.empty((x_L.shape[0], model.N_XS))
        xs[:, _XL], xs[:, _XQ], xs[:, model.S_PHI_Q] = x_L, x_Q, phi_Q[:, 0]
        xs[:, _VL], xs[:, _VQ], xs[:, model.S_DPHI_Q] = v_L, v_Q, phi_Q[:, 1]
        return xs, np.stack([fields["thrust"], fields["moment"]], axis=-1), {"phi_L": fields["phi_L"], "phi_Q": phi_Q}

    def positions(self, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x_L, x_Q) ``(..., 2)`` [m] of planar slack states ``(..., 10)``."""
        return xs[..., _XL], xs[..., _XQ]


#: The planar geometry.
PLANAR = PlanarGeometry(dim=2, model=model, hybrid_model=planar_model(), taut_phase=TautPhase, slack_phase=SlackPhase,
                        obstacle_types=OBSTACLE_TYPES, flag_type=PlanarFlag, sample_type=PlanSample,
                        velocity_index=(_VL, _VQ), certify_clearances=False,
                        sample_fields={"phi_L": (3,), "phi_Q": (3,), "thrust": (), "moment": ()})


@dataclass(frozen=True, slots=True)
class HybridPlan(PlanBase):
    """A planned hybrid trajectory of the planar system (see :class:`.records.PlanBase`).

    ``sample(t)`` returns a :class:`.records.PlanSample`; ``taut_flag(t)`` the
    :class:`slung_ctrl.flatness.planar.PlanarFlag` of the nearest taut phase (the feedforward of
    :func:`.tracking.fly_plan`).

    Attributes
    ----------
    vehicle, phases, events, order, report, planning_time, obstacles, load_radius, quad_radius
        As in :class:`.records.PlanBase`.
    """

    geometry: ClassVar[Geometry] = PLANAR


def plan_hybrid(vehicle: Vehicle, start: object, phases: object, **options) -> HybridPlan:
    """Plan a taut/slack/taut... hybrid trajectory of the planar system (Definition 1).

    :func:`.planner.plan` for this geometry; every argument after ``phases`` is keyword-only.

    Parameters
    ----------
    vehicle : Vehicle
        Scalar fields (no Monte Carlo batch).
    start : (2,)
        Load position at t = 0 [m].
    phases : sequence
        TautPhase, SlackPhase, TautPhase, ...: every taut phase but the last ends in a
        ``release``, the last at a ``goal``; every slack phase ends in a ``catch``.
    **options
        The keyword-only arguments of :func:`.planner.plan`, below.
    order : int
        k of (44) for every phase, 6 (default), 7 or 8. Taut phases minimise the k-th
        derivative of x_L (k = 6: minimum snap of the quadrotor), slack phases that of x_Q. At a
        release x_Q is matched to order k - 1; after a catch x_L starts with its post-impact jet
        to order k - 1 (so f is C^(k-5) and M C^(k-7)... jumps by a finite amount at k = 6).
    start_derivatives : (k - 1, 2), optional
        x_L^(1..k-1) at t = 0; default rest.
    obstacles : sequence of Window / Ceiling / Ground / Box
        Checked for the load disk, the quadrotor disk and (taut phases) the cable chord.
    load_radius, quad_radius : float
        [m]. A Window whose opening is not wider than 2 ``load_radius`` is rejected.
    tension_margin : float, optional
        T_min [N] outside the switching windows; default 0.1 m_L g.
    switch_window : float
        [s] half-width of the windows after/before each switch where T only needs to be > 0.
    slack_margin : float
        [m] |x_Q - x_L| <= l - margin inside a slack phase (away from its ends by
        ``switch_window`` or a quarter of its duration).
    limits : InputLimits, optional
        Default: 0 < f <= THRUST_TO_WEIGHT (m_Q + m_L) g, no moment limit.
    check_dt : float
        [s] spacing of the dense check grid (the switch and knot times are added).
    check : bool
        Raise TrajectoryError if any check fails (default); otherwise return the plan with the
        failed checks in ``plan.report``.
    release_continuity : int
        Derivatives of the thrust vector F = f R e3 matched at a release, 1..k-3. 1 (default) is
        what the state needs (attitude and body rate continuous, so x_Q^(2), x_Q^(3) fixed);
        2 also makes M continuous, k - 3 makes f C^(k-3) and M C^(k-5) at the price of a more
        constrained slack phase.
    max_tilt : float or None
        [rad] largest |phi_Q| (default 80 deg; None: no tilt check), see :func:`feasibility`.

    Returns
    -------
    HybridPlan

    Raises
    ------
    TrajectoryError
        Phases that cannot connect (order, release/goal, zero release jerk, non-positive
        separation rate, no tension after the impact), a window narrower than the load, or
        (``check=True``) any failed feasibility check, named in the message.
    ConfigError
        Malformed arguments.
    """
    return plan(PLANAR, vehicle, start, phases, **options)
