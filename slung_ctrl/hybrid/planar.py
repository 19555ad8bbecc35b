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
    dim, model, hybrid_model, taut_phase, slack_phase, obstacle_types, flag_type, sample_type
        As in :class:`.records.Geometry`; :data:`PLANAR` sets 2, :mod:`slung_ctrl.models.planar`,
        :func:`.simulate.planar_model`, :class:`.phases.TautPhase`, :class:`.phases.SlackPhase`,
        the planar obstacles, :class:`~slung_ctrl.flatness.planar.PlanarFlag` and
        :class:`.records.PlanSample`.
    velocity_index, sample_fields, certify_clearances
        As in :class:`.records.Geometry`; :data:`PLANAR` sets the (v_xL, v_zL), (v_xQ, v_zQ)
        slack-state indices, ``phi_L`` (3,), ``phi_Q`` (3,), ``thrust`` (), ``moment`` () and
        False.
    """

    @property
    def plan_type(self) -> type:
        """:class:`HybridPlan`, the record :func:`.planner.plan` returns for this geometry."""
        return HybridPlan

    def inertia_ok(self, vehicle: Vehicle) -> bool:
        """Whether the planar inertia J_Q is a scalar (no Monte Carlo batch).

        Parameters
        ----------
        vehicle : Vehicle
            Parameters.

        Returns
        -------
        bool
            ``vehicle.planar_inertia`` is 0-dimensional.
        """
        return np.ndim(vehicle.planar_inertia) == 0

    def check_yaw(self, yaw: object) -> None:
        """Refuse a yaw: the planar model has none.

        Parameters
        ----------
        yaw : object
            The planner's ``yaw`` argument; must be None.

        Raises
        ------
        ConfigError
            ``yaw`` is not None.
        """
        if yaw is not None:
            raise ConfigError(f"`yaw` applies to the 3D planner (plan_hybrid_3d) only, got yaw={yaw!r}.")

    def check_window(self, o: object, load_radius: float) -> None:
        """TrajectoryError when a window opening (top - bottom) is not wider than the load.

        Parameters
        ----------
        o : object
            One of the plan's obstacles; only a :class:`.obstacles.Window` is checked.
        load_radius : float
            Radius of the load [m].

        Raises
        ------
        TrajectoryError
            ``o.opening <= 2 load_radius``.
        """
        if isinstance(o, Window) and not o.opening > 2.0 * load_radius:
            raise TrajectoryError(
                f"the window opening top - bottom = {o.opening:.6g} m is not wider than the load (diameter "
                f"2 load_radius = {2 * load_radius:.6g} m): the load cannot pass the window constraint.")

    def flag(self, x_l, vehicle, t, psi) -> PlanarFlag:
        """:func:`slung_ctrl.flatness.planar.flag` of a load jet.

        Parameters
        ----------
        x_l : np.ndarray
            Load position jet x_L, ``(M, K+1, 2)`` [m, m/s, ...], K >= 6.
        vehicle : Vehicle
            Parameters.
        t : np.ndarray
            Absolute times ``(M,)`` [s], for error messages.
        psi : None
            Unused (no yaw in the plane).

        Returns
        -------
        PlanarFlag
            The flag of the batch ``(M,)``.
        """
        return flat.flag(x_l, vehicle, t=t)

    def assemble(self, x_l, x_q, p, tension, force, f, vehicle, t, psi) -> PlanarFlag:
        """PlanarFlag from jets, as :func:`slung_ctrl.flatness.planar.flag` assembles it.

        phi_L = atan2(p_x, -p_z), phi_Q = atan2(-F_x, F_z), M = J_Q phiddot_Q (20).

        Parameters
        ----------
        x_l : np.ndarray
            Load position jet ``(M, >=7, 2)`` [m].
        x_q : np.ndarray
            Quadrotor position jet ``(M, >=5, 2)`` [m].
        p : np.ndarray
            Cable direction jet ``(M, >=5, 2)`` (quadrotor to load).
        tension : np.ndarray
            Tension jet T ``(M, >=5)`` [N].
        force : np.ndarray
            Thrust-vector jet F = f R e3 ``(M, >=3, 2)`` [N].
        f : np.ndarray
            Thrust jet f = |F| ``(M, >=3)`` [N].
        vehicle : Vehicle
            Parameters (J_Q = ``planar_inertia``).
        t : np.ndarray
            Absolute times ``(M,)`` [s] (unused here).
        psi : None
            Unused (no yaw in the plane).

        Returns
        -------
        PlanarFlag
            The flag of the batch ``(M,)``, jets cut to the orders ``PlanarFlag`` holds.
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
        """A slack phase at local times s: ballistic load (12), free quadrotor (16).

        Parameters
        ----------
        phase : SolvedPhase
            A solved slack phase (``traj`` is x_Q, ``load_start`` the load at the release).
        s : np.ndarray
            Local times ``(M,)`` [s], clamped into the phase.
        vehicle : Vehicle
            Parameters.
        t : np.ndarray
            Absolute times ``(M,)`` [s] (unused here).
        psi : None
            Unused (no yaw in the plane).

        Returns
        -------
        SlackSample
            Load jet ``(M, 3, 2)``, quadrotor jet ``(M, 7, 2)``, f and its derivatives, M, and the
            phi_Q jet as ``attitude``.
        """
        s = np.clip(s, 0.0, phase.traj.duration)
        x_q = phase.traj.flat(s)                                        # (M, 7, 2)
        _, f, phi, M = hjets.planar_quad_flag(x_q, vehicle)
        x1, v1 = phase.load_start
        return SlackSample(hjets.ballistic_jet(x1, v1, s, vehicle.gravity, 2), x_q, f, M, phi)

    def pre_impact(self, x_l, v_l, x_q, force, vehicle, t, psi) -> np.ndarray:
        """The slack state (10,) just before the jerk, phi_Q from the thrust-vector jet.

        Parameters
        ----------
        x_l, v_l : np.ndarray
            Load position [m] and velocity [m/s] at the catch, ``(2,)``.
        x_q : np.ndarray
            Quadrotor position jet at the catch, ``(>=2, 2)`` [m, m/s, ...].
        force : np.ndarray
            Thrust-vector jet F at the catch, ``(>=2, 2)`` [N, N/s].
        vehicle : Vehicle
            Parameters (unused here).
        t : np.ndarray
            Time of the catch [s] (unused here).
        psi : None
            Unused (no yaw in the plane).

        Returns
        -------
        np.ndarray
            Slack state ``(10,)`` in the order of :mod:`slung_ctrl.models.planar`.
        """
        phi_q = jets.atan2(-force[None, :2, 0], force[None, :2, 1])[0]
        pre = np.empty(model.N_XS)
        pre[_XL], pre[_XQ], pre[model.S_PHI_Q] = x_l, x_q[0], phi_q[0]
        pre[_VL], pre[_VQ], pre[model.S_DPHI_Q] = v_l, x_q[1], phi_q[1]
        return pre

    def taut_fields(self, fl: PlanarFlag) -> dict:
        """``sample_fields`` of a taut flag: phi_L, phi_Q (derivatives 0..2), f, M.

        Parameters
        ----------
        fl : PlanarFlag
            Flag of a batch ``(M,)``.

        Returns
        -------
        dict of str to np.ndarray
            ``phi_L`` (M, 3), ``phi_Q`` (M, 3) [rad, rad/s, rad/s^2], ``thrust`` (M,) [N],
            ``moment`` (M,) [N m].
        """
        return {"phi_L": fl.phi_L[:, :3], "phi_Q": fl.phi_Q[:, :3], "thrust": fl.thrust[:, 0], "moment": fl.moment}

    def slack_fields(self, e: SlackSample) -> dict:
        """``sample_fields`` of a slack sample: phi_Q (derivatives 0..2), f, M (phi_L is left NaN).

        Parameters
        ----------
        e : SlackSample
            A slack phase at a batch ``(M,)``.

        Returns
        -------
        dict of str to np.ndarray
            ``phi_Q`` (M, 3), ``thrust`` (M,) [N], ``moment`` (M,) [N m].
        """
        return {"phi_Q": e.attitude[:, :3], "thrust": e.thrust[:, 0], "moment": e.moment}

    def pack(self, kin, fields, psi) -> tuple:
        """(xs, input, extra sample fields) from the kinematics [x_L, v_L, a_L, x_Q, v_Q, a_Q].

        Parameters
        ----------
        kin : list of np.ndarray
            ``[x_L, v_L, a_L, x_Q, v_Q, a_Q]``, each ``(M, 2)``.
        fields : dict of str to np.ndarray
            ``phi_L``, ``phi_Q``, ``thrust``, ``moment`` of every sample.
        psi : None
            Unused (no yaw in the plane).

        Returns
        -------
        xs : np.ndarray
            Slack state ``(M, 10)``.
        input : np.ndarray
            ``[f, M]``, ``(M, 2)``.
        extra : dict
            ``phi_L`` and ``phi_Q`` for :class:`.records.PlanSample`.
        """
        x_L, v_L, _, x_Q, v_Q, _ = kin
        phi_Q = fields["phi_Q"]
        xs = np.empty((x_L.shape[0], model.N_XS))
        xs[:, _XL], xs[:, _XQ], xs[:, model.S_PHI_Q] = x_L, x_Q, phi_Q[:, 0]
        xs[:, _VL], xs[:, _VQ], xs[:, model.S_DPHI_Q] = v_L, v_Q, phi_Q[:, 1]
        return xs, np.stack([fields["thrust"], fields["moment"]], axis=-1), {"phi_L": fields["phi_L"], "phi_Q": phi_Q}

    def positions(self, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x_L, x_Q) of slack states (..., 10).

        Parameters
        ----------
        xs : np.ndarray
            Slack states ``(..., 10)``.

        Returns
        -------
        x_l, x_q : np.ndarray
            Load and quadrotor positions ``(..., 2)`` [m].
        """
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
