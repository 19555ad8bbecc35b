"""Plan records of the hybrid planner and their evaluation, for both dimensions.

* :class:`SolvedPhase`: one solved phase, its flat-output polynomial (x_L taut, x_Q slack) and,
  ending in a release, b = a / (t - t_1) on the last segment (no 0/0 at the switch, see
  :mod:`.jets`); :class:`PlanEvent`, :class:`PlanCheck`, :class:`FeasibilityReport`;
  :class:`PlanSample` (planar) and :class:`PlanSample3D` (3D), a plan on a time grid.
* :class:`Geometry`: what a dimension supplies (model module, state packing, the flatness maps
  and the attitude from the thrust vector); :mod:`.planar` and :mod:`.spatial` are its two
  adapters.
* :class:`PlanBase`: the plan record both ``HybridPlan`` and ``HybridPlan3D`` extend. Its
  ``sample`` walks the phases once and asks the geometry only for what differs: the flag of a
  taut phase (through b on a release segment), the free-quadrotor flag of a slack phase, and
  how to pack them.

Mode at a switching instant: right-continuous (slack at t_1, taut at t_2, post-impact).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import ModuleType
from typing import Any, Callable, ClassVar

import numpy as np

from ..errors import TrajectoryError
from ..flatness import jets
from ..flatness.planar import thrust_vector
from ..params import Vehicle
from ..trajectory.polynomial import PiecewisePolynomial
from . import jets as hjets
from .phases import SLACK, TAUT
from .simulate import Event, HybridModel

__all__ = ["PlanEvent", "PlanCheck", "FeasibilityReport", "SampleBase", "PlanSample", "PlanSample3D", "SolvedPhase", "SlackSample",
           "Geometry", "PlanBase", "release_jets", "phase_flag", "stitch_flags"]


# ------------------------------------------------------------------------------- records

@dataclass(frozen=True, slots=True)
class PlanEvent(Event):
    """A planned mode switch: the simulator's :class:`.simulate.Event` (t, kind,
    state_before, state_after in slack coordinates, impulse mu s [N s], energy_lost [J], both 0
    at a release) plus what the plan knows of it.

    Attributes
    ----------
    t, kind, state_before, state_after, impulse, energy_lost
        As in :class:`.simulate.Event`; ``kind`` is ``"slack"`` (release) or ``"taut"`` (catch).
    impact_speed : float
        Separation rate s just before the jerk [m/s] (0 at a release).
    tension_after : float
        T just after the switch [N] (0 at a release).
    """

    impact_speed: float = 0.0
    tension_after: float = 0.0


@dataclass(frozen=True, slots=True)
class PlanCheck:
    """One feasibility check: ``value`` compared with ``threshold`` (``ok`` is the verdict).

    Attributes
    ----------
    name : str
        What is checked (``"tension margin"``, ``"thrust max"``, ``"<obstacle> <body>"``, ...).
    ok : bool
        The verdict: ``value >= threshold`` (``value <= threshold`` when ``upper``; some
        checks, e.g. ``tension positive``, require strict inequality).
    value : float
        The worst value found on the check grid, in ``unit``.
    threshold : float
        The bound, in ``unit``.
    unit : str
        Unit of ``value`` and ``threshold`` (``"N"``, ``"m"``, ...).
    t : float
        Time of the worst value [s] (NaN when not tied to one time).
    detail : str
        A sentence for the report.
    upper : bool
        ``threshold`` is an upper bound (default: a lower bound).
    """

    name: str
    ok: bool
    value: float
    threshold: float
    unit: str
    t: float = float("nan")
    detail: str = ""
    upper: bool = False

    @property
    def margin(self) -> float:
        """Signed distance to the threshold in the feasible direction (>= 0 when satisfied)."""
        return self.threshold - self.value if self.upper else self.value - self.threshold

    def as_dict(self) -> dict:
        """The check as JSON-ready data.

        Returns
        -------
        dict
            ``name``, ``ok``, ``value``, ``threshold``, ``unit``, ``t``, ``bound`` (``"upper"`` /
            ``"lower"``) and ``detail``; a non-finite number as ``None`` (NaN) or ``"inf"`` / ``"-inf"``.
        """
        return {"name": self.name, "ok": bool(self.ok), "value": _jsonable(self.value),
                "threshold": _jsonable(self.threshold), "unit": self.unit, "t": _jsonable(self.t),
                "bound": "upper" if self.upper else "lower", "detail": self.detail}


def _jsonable(v: float):
    v = float(v)
    return v if np.isfinite(v) else (None if np.isnan(v) else ("inf" if v > 0 else "-inf"))


@dataclass(frozen=True, slots=True)
class FeasibilityReport:
    """Feasibility of a plan on a dense grid: checks and the figures the issue asks for.

    Attributes
    ----------
    checks : tuple of PlanCheck
    ok : bool
        All checks pass.
    slack_intervals : tuple of (t_1, t_2)
    min_tension : float
        Smallest tension outside the switching windows [N].
    thrust_range, moment_range : (float, float)
        [N], [N m].
    impact_speeds, impulses, energy_lost : tuple of float
        Per catch: s [m/s], mu s [N s], mu s^2 / 2 [J].
    grid_dt : float
        Spacing of the check grid [s].
    """

    checks: tuple
    ok: bool
    slack_intervals: tuple
    min_tension: float
    thrust_range: tuple
    moment_range: tuple
    impact_speeds: tuple
    impulses: tuple
    energy_lost: tuple
    grid_dt: float

    def failed(self) -> tuple:
        """The checks that fail.

        Returns
        -------
        tuple of PlanCheck
            The checks with ``ok`` false, in report order.
        """
        return tuple(c for c in self.checks if not c.ok)

    def as_dict(self) -> dict:
        """The report as JSON-ready data.

        Returns
        -------
        dict
            ``ok``, ``checks`` (each :meth:`PlanCheck.as_dict`), ``slack_intervals`` and
            ``slack_durations`` [s], ``min_tension_N``, ``thrust_range_N``, ``moment_range_Nm``,
            ``impact_speeds_mps``, ``impulses_Ns``, ``energy_lost_J``, ``grid_dt_s``.
        """
        return {"ok": bool(self.ok), "checks": [c.as_dict() for c in self.checks],
                "slack_intervals": [list(map(float, iv)) for iv in self.slack_intervals],
                "slack_durations": [float(b - a) for a, b in self.slack_intervals],
                "min_tension_N": float(self.min_tension), "thrust_range_N": list(map(float, self.thrust_range)),
                "moment_range_Nm": list(map(float, self.moment_range)),
                "impact_speeds_mps": list(map(float, self.impact_speeds)),
                "impulses_Ns": list(map(float, self.impulses)), "energy_lost_J": list(map(float, self.energy_lost)),
                "grid_dt_s": float(self.grid_dt)}


@dataclass(frozen=True, slots=True, kw_only=True)
class SampleBase:
    """A plan evaluated at times t (leading shape (M,)): what both dimensions record.

    Attributes
    ----------
    t : (M,) array
    mode : (M,) array of str
        "taut" / "slack" (right-continuous at the switches).
    xs : (M, n_xs) array
        State in slack coordinates, in the model's order.
    state : (M, n_x) array
        Taut-chart state (NaN in slack phases).
    x_L, v_L, a_L, x_Q, v_Q, a_Q : (M, d) arrays
        Load and quadrotor position [m], velocity [m/s], acceleration [m/s^2].
    tension, thrust : (M,) arrays
        T [N] (0 in slack), f [N].
    moment : (M,) or (M, 3) array
        M [N m].
    input : (M, n_u) array
        [f, M].
    flags : tuple of (index array, flag)
        The taut-phase flags (for feedforward), with the sample indices they cover.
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
    tension: np.ndarray
    thrust: np.ndarray
    moment: np.ndarray
    input: np.ndarray
    flags: tuple = ()


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanSample(SampleBase):
    """A planar plan on a time grid (:class:`SampleBase`, d = 2, xs (M, 10), state (M, 8), M (M,)).

    Attributes
    ----------
    t, mode, xs, state, x_L, v_L, a_L, x_Q, v_Q, a_Q, tension, thrust, moment, input, flags
        As in :class:`SampleBase`.
    phi_L : (M, 3) array
        phi_L and derivatives 0..2 (NaN in slack phases).
    phi_Q : (M, 3) array
        phi_Q and derivatives 0..2.
    """

    phi_L: np.ndarray
    phi_Q: np.ndarray

    @property
    def tilt(self) -> np.ndarray:
        """(M,) angle of the thrust axis R e3 from e3 [rad]: |phi_Q| wrapped to [0, pi]."""
        return np.abs(np.angle(np.exp(1j * self.phi_Q[:, 0])))

    @property
    def moment_size(self) -> np.ndarray:
        """(M,) the moment as the limits read it [N m]: M itself in the plane (signed)."""
        return self.moment


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanSample3D(SampleBase):
    """A 3D plan on a time grid (:class:`SampleBase`, d = 3, xs and state (M, 24), M (M, 3)).

    Attributes
    ----------
    t, mode, xs, state, x_L, v_L, a_L, x_Q, v_Q, a_Q, tension, thrust, moment, input, flags
        As in :class:`SampleBase`.
    p : (M, 3) array
        Cable direction (NaN in slack phases).
    R : (M, 3, 3) array
        Quadrotor attitude, R in SO(3).
    Omega : (M, 3) array
        [rad/s].
    yaw : (M, 3) array
        psi and derivatives 0..2.
    """

    p: np.ndarray
    R: np.ndarray
    Omega: np.ndarray
    yaw: np.ndarray

    @property
    def tilt(self) -> np.ndarray:
        """(M,) angle of the thrust axis b3 = R e3 from e3 [rad]."""
        return np.arccos(np.clip(self.R[:, 2, 2], -1.0, 1.0))

    @property
    def moment_size(self) -> np.ndarray:
        """(M,) |M| = ||M||_2 [N m], what the moment limit bounds in 3D."""
        return np.linalg.norm(self.moment, axis=-1)


@dataclass(frozen=True, slots=True)
class SolvedPhase:
    """A solved phase: times, flat-output polynomial and the release/ballistic data.

    Attributes
    ----------
    kind : "taut" or "slack"
    t_start, t_end : float
        Absolute times [s].
    traj : PiecewisePolynomial
        x_L (taut) or x_Q (slack) in local time [0, duration].
    release_b : PiecewisePolynomial or None
        b = a / (t - t_1) on the last segment of a taut phase that ends in a release.
    load_start : (x_L, v_L) or None
        The load at the release (slack: the ballistic arc (12)).
    """

    kind: str
    t_start: float
    t_end: float
    traj: PiecewisePolynomial
    release_b: PiecewisePolynomial | None = None
    load_start: tuple | None = None

    @property
    def duration(self) -> float:
        """t_end - t_start [s]."""
        return self.t_end - self.t_start


@dataclass(frozen=True, slots=True)
class SlackSample:
    """A slack phase at local times (M,): the jets a sample needs, from the geometry.

    Attributes
    ----------
    x_l, x_q : (M, K+1, d) arrays
        Load (ballistic) and quadrotor jets.
    thrust : (M, J) array, J >= 3
        f and derivatives 0..J-1 [N] (planar J = 5, 3D J = 3).
    moment : (M,) or (M, 3) array
        M [N m].
    attitude : object
        The geometry's own attitude record (planar phi_Q jet, 3D :class:`.spatial.QuadFlag`).
    """

    x_l: np.ndarray
    x_q: np.ndarray
    thrust: np.ndarray
    moment: np.ndarray
    attitude: Any


# ------------------------------------------------------------------------------- the geometry protocol

@dataclass(frozen=True, slots=True, kw_only=True)
class Geometry:
    """What the planner, the plan and the checks need of one dimension (planar or 3D).

    The descriptors are fields; the maps are methods the two adapters (:class:`.planar.PlanarGeometry`,
    :class:`.spatial.SpatialGeometry`) implement.

    Attributes
    ----------
    dim : int
        2 (x, z) or 3 (x, y, z); the vertical axis is the last.
    model : module
        :mod:`slung_ctrl.models.planar` or ``.spatial``: ``N_X``, ``taut_to_slack``, ``impact``,
        ``slack_to_taut``, ``energy_slack``.
    hybrid_model : HybridModel
        The same model for :func:`.simulate.simulate_hybrid`.
    taut_phase, slack_phase : type
        The phase specs the planner accepts.
    obstacle_types : tuple of type
    flag_type, sample_type : type
        The taut flag record (``PlanarFlag`` / ``SpatialFlag``) and the sample record.
    velocity_index : (index, index)
        Where v_L and v_Q sit in a slack state.
    sample_fields : dict
        Per-sample fields beyond the kinematics and the tension, name -> trailing shape.
    certify_clearances : bool
        :func:`.simulate.compare_simulation` adds the grid-certified clearances.
    """

    dim: int
    model: ModuleType
    hybrid_model: HybridModel
    taut_phase: type
    slack_phase: type
    obstacle_types: tuple
    flag_type: type
    sample_type: type
    velocity_index: tuple
    sample_fields: dict
    certify_clearances: bool

    @property
    def plan_type(self) -> type:
        """The plan record :func:`.planner.plan` returns."""
        raise NotImplementedError

    def inertia_ok(self, vehicle: Vehicle) -> bool:
        """Whether J_Q has a shape this model plans with (no Monte Carlo batch).

        Parameters
        ----------
        vehicle : Vehicle
            Parameters.

        Returns
        -------
        bool
            True when the quadrotor inertia is unbatched (a scalar in the plane; a scalar or a
            (3, 3) matrix in 3D).
        """
        raise NotImplementedError

    def check_yaw(self, yaw: object) -> Callable | None:
        """The yaw as a checked jet function t (M,) -> (M, 3), or None in the plane.

        Parameters
        ----------
        yaw : object
            The planner's ``yaw`` argument (3D: None, a constant angle [rad] or a callable).

        Returns
        -------
        callable or None
            ``psi(t) -> (M, 3)``, the yaw and its derivatives 0..2 [rad, rad/s, rad/s^2]; None in
            the plane.

        Raises
        ------
        ConfigError
            ``yaw`` is given where it does not apply or is not a valid yaw.
        """
        raise NotImplementedError

    def check_window(self, obstacle: object, load_radius: float) -> None:
        """TrajectoryError when a window opening is not wider than the load.

        Parameters
        ----------
        obstacle : object
            One of the plan's obstacles; only windows are checked.
        load_radius : float
            Radius of the load [m].

        Raises
        ------
        TrajectoryError
            The window opening is not wider than 2 ``load_radius`` (in 3D: its width or its height).
        """
        raise NotImplementedError

    def flag(self, x_l: np.ndarray, vehicle: Vehicle, t: np.ndarray, psi: np.ndarray | None):
        """The model's flatness flag from the load jet (and the yaw jet in 3D).

        Parameters
        ----------
        x_l : np.ndarray
            Load position jet x_L and its derivatives, ``(M, K+1, d)`` [m, m/s, ...].
        vehicle : Vehicle
            Parameters.
        t : np.ndarray
            Absolute times ``(M,)`` [s], for error messages.
        psi : np.ndarray or None
            Yaw jet ``(M, 3)`` in 3D, None in the plane.

        Returns
        -------
        PlanarFlag or SpatialFlag
            The flag of the batch ``(M,)`` (``flag_type``).
        """
        raise NotImplementedError

    def assemble(self, x_l, x_q, p, tension, force, f, vehicle: Vehicle, t: np.ndarray, psi):
        """The flag from the release segment's jets (p = b/|b|, no 0/0 at t_1).

        Parameters
        ----------
        x_l : np.ndarray
            Load position jet ``(M, K+1, d)`` [m].
        x_q : np.ndarray
            Quadrotor position jet ``(M, K'+1, d)`` [m].
        p : np.ndarray
            Cable direction jet ``(M, K'+1, d)``.
        tension : np.ndarray
            Tension jet T ``(M, K'+1)`` [N].
        force : np.ndarray
            Thrust-vector jet F = f R e3 ``(M, K'-1, d)`` [N].
        f : np.ndarray
            Thrust jet f = |F| ``(M, K'-1)`` [N].
        vehicle : Vehicle
            Parameters.
        t : np.ndarray
            Absolute times ``(M,)`` [s], for error messages.
        psi : np.ndarray or None
            Yaw jet ``(M, 3)`` in 3D, None in the plane.

        Returns
        -------
        PlanarFlag or SpatialFlag
            The flag of the batch ``(M,)``.
        """
        raise NotImplementedError

    def slack_eval(self, phase: SolvedPhase, s: np.ndarray, vehicle: Vehicle, t: np.ndarray, psi) -> SlackSample:
        """A slack phase at local times s: ballistic load, free quadrotor.

        Parameters
        ----------
        phase : SolvedPhase
            A solved slack phase (``traj`` is x_Q, ``load_start`` the load at the release).
        s : np.ndarray
            Local times in the phase ``(M,)`` [s].
        vehicle : Vehicle
            Parameters.
        t : np.ndarray
            Absolute times ``(M,)`` [s], for error messages.
        psi : np.ndarray or None
            Yaw jet ``(M, 3)`` in 3D, None in the plane.

        Returns
        -------
        SlackSample
            The load and quadrotor jets, thrust, moment and attitude at the samples.
        """
        raise NotImplementedError

    def pre_impact(self, x_l, v_l, x_q, force, vehicle: Vehicle, t: np.ndarray, psi) -> np.ndarray:
        """The slack state just before a catch, the attitude from the thrust-vector jet ``force``.

        Parameters
        ----------
        x_l, v_l : np.ndarray
            Load position [m] and velocity [m/s] at the catch, ``(d,)``.
        x_q : np.ndarray
            Quadrotor position jet at the catch, ``(K+1, d)`` [m, m/s, ...].
        force : np.ndarray
            Thrust-vector jet F = f R e3 at the catch, ``(K'+1, d)`` [N, N/s, ...].
        vehicle : Vehicle
            Parameters.
        t : np.ndarray
            Time of the catch ``(1,)`` [s], for error messages.
        psi : np.ndarray or None
            Yaw jet ``(1, 3)`` in 3D, None in the plane.

        Returns
        -------
        np.ndarray
            Slack state ``(n_xs,)`` in the model's order.
        """
        raise NotImplementedError

    def taut_fields(self, flag) -> dict:
        """``sample_fields`` of a taut flag.

        Parameters
        ----------
        flag : PlanarFlag or SpatialFlag
            Flag of a batch of samples ``(M,)``.

        Returns
        -------
        dict of str to np.ndarray
            One entry per name of ``sample_fields``, leading axis M.
        """
        raise NotImplementedError

    def slack_fields(self, sample: SlackSample) -> dict:
        """``sample_fields`` of a slack sample.

        Parameters
        ----------
        sample : SlackSample
            A slack phase at a batch of samples ``(M,)``.

        Returns
        -------
        dict of str to np.ndarray
            One entry per name of ``sample_fields``, leading axis M (NaN where undefined in slack).
        """
        raise NotImplementedError

    def pack(self, kin: list, fields: dict, psi) -> tuple:
        """(xs, input, extra sample fields) from the kinematics [x_L, v_L, a_L, x_Q, v_Q, a_Q].

        Parameters
        ----------
        kin : list of np.ndarray
            ``[x_L, v_L, a_L, x_Q, v_Q, a_Q]``, each ``(M, d)``.
        fields : dict of str to np.ndarray
            The filled ``sample_fields`` (``thrust``, ``moment`` and the geometry's own).
        psi : np.ndarray or None
            Yaw jet ``(M, 3)`` in 3D, None in the plane.

        Returns
        -------
        xs : np.ndarray
            Slack state ``(M, n_xs)``.
        input : np.ndarray
            Input [f, M] ``(M, n_u)``.
        extra : dict
            Keyword arguments for ``sample_type`` beyond the common fields.
        """
        raise NotImplementedError

    def positions(self, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The load and quadrotor positions of slack states.

        Parameters
        ----------
        xs : np.ndarray
            Slack states ``(..., n_xs)`` in the model's order.

        Returns
        -------
        x_l, x_q : np.ndarray
            Load and quadrotor positions ``(..., d)`` [m].
        """
        raise NotImplementedError


# ------------------------------------------------------------------------------- evaluation

def take(psi: np.ndarray | None, sel) -> np.ndarray | None:
    """``psi[sel]`` for a yaw jet, None for the planar plan (no yaw).

    Parameters
    ----------
    psi : np.ndarray or None
        Yaw jet ``(M, 3)``, or None.
    sel : index or mask
        Which samples.

    Returns
    -------
    np.ndarray or None
        ``psi[sel]``, or None.
    """
    return None if psi is None else psi[sel]


def release_jets(phase: SolvedPhase, s: np.ndarray, K: int, vehicle: Vehicle) -> tuple:
    """On the release segment: x_L (..., 7, d), b, p, a (..., K+1, d) and T (..., K+1) jets at local times s.

    Parameters
    ----------
    phase : SolvedPhase
        A taut phase that ends in a release (``release_b`` set).
    s : np.ndarray
        Local times in the phase ``(M,)`` [s], clamped to the last segment.
    K : int
        Jet order of b, p, a and T.
    vehicle : Vehicle
        Parameters (m_L).

    Returns
    -------
    x_l : np.ndarray
        Load position jet x_L ``(M, 7, d)`` [m].
    b : np.ndarray
        Jet of b = a / (t - t_1) ``(M, K+1, d)``.
    p : np.ndarray
        Cable direction jet p = b / |b| ``(M, K+1, d)``.
    a : np.ndarray
        Jet of a = xddot_L + g e3 = (t - t_1) b ``(M, K+1, d)`` [m/s^2].
    tension : np.ndarray
        Tension jet T = m_L (t_1 - t) |b| ``(M, K+1)`` [N].
    """
    tr = phase.traj
    seg0 = float(tr.knots[-2])
    Ts = float(tr.durations[-1])
    u = np.clip(s - seg0, 0.0, Ts)
    x_l = tr.flat(s, clamp=True)
    b = phase.release_b.derivatives(u, tuple(range(K + 1)))
    lin = jets.variable(u - Ts, K)                    # t - t_1 as a jet
    a = jets.scale(lin, b)                            # a = (t - t_1) b
    p = hjets.direction_jet(b)                        # p = -a/|a| = b/|b| for t < t_1
    tension = vehicle.load_mass * jets.mul(-lin, jets.norm(b))   # T = m_L |a| = m_L (t_1 - t)|b|
    return x_l, b, p, a, tension


def check_release_b(b: np.ndarray, t: np.ndarray) -> None:
    """TrajectoryError where b = 0 before a release: T = m_L (t_1 - t)|b| would have a double zero.

    Parameters
    ----------
    b : np.ndarray
        Jet of b = a / (t - t_1), ``(M, K+1, d)``.
    t : np.ndarray
        Absolute times ``(M,)`` [s], for the message.

    Raises
    ------
    TrajectoryError
        |b| = 0 (or NaN) at some sample; the message names the first such time.
    """
    nb = np.linalg.norm(b[..., 0, :], axis=-1)
    if np.any(~(nb > 0.0)):
        i = int(np.argmax(~(nb > 0.0)))
        raise TrajectoryError(f"the tension T = m_L (t_1 - t)|b| has a double zero before the release: b = 0 at "
                              f"t = {float(t[i]):.6g} s (the cable direction is undefined there).")


def stitch_flags(parts: list, n: int, flag_type: type):
    """One flag record of batch (n,) from ``(index, flag)`` parts that cover it.

    Parameters
    ----------
    parts : list of (index, flag)
        Sample indices (integer array or mask) and the flag evaluated there; together they cover
        ``0..n-1``.
    n : int
        Size of the full batch.
    flag_type : type
        The flag dataclass (``PlanarFlag`` / ``SpatialFlag``).

    Returns
    -------
    PlanarFlag or SpatialFlag
        The flag of the whole batch ``(n,)`` (the single part itself when there is only one).
    """
    if len(parts) == 1:
        return parts[0][1]
    out = {}
    for name in flag_type.__dataclass_fields__:
        ref = getattr(parts[0][1], name)
        full = np.empty((n,) + ref.shape[1:])
        for sel, fl in parts:
            full[sel] = getattr(fl, name)
        out[name] = full
    return flag_type(**out)


def phase_flag(geo: Geometry, phase: SolvedPhase, s: np.ndarray, vehicle: Vehicle, t_abs: np.ndarray, psi):
    """Flag of a taut phase at local times s (M,), through b = a/(t - t_1) on a release segment.

    Parameters
    ----------
    geo : Geometry
        The plan's geometry.
    phase : SolvedPhase
        A solved taut phase.
    s : np.ndarray
        Local times in the phase ``(M,)`` [s], clamped into it.
    vehicle : Vehicle
        Parameters.
    t_abs : np.ndarray
        Absolute times ``(M,)`` [s], for error messages.
    psi : np.ndarray or None
        Yaw jet ``(M, 3)`` in 3D, None in the plane.

    Returns
    -------
    PlanarFlag or SpatialFlag
        The flag of the batch ``(M,)``.

    Raises
    ------
    TrajectoryError
        b = 0 on the release segment (:func:`check_release_b`).
    FlatnessError
        The flatness map is singular at a sample.
    """
    tr = phase.traj
    s = np.clip(s, 0.0, tr.duration)
    if phase.release_b is None:
        return geo.flag(tr.flat(s), vehicle, t_abs, psi)
    on_rel = s >= tr.knots[-2]
    parts = []
    if np.any(~on_rel):
        parts.append((~on_rel, geo.flag(tr.flat(s[~on_rel]), vehicle, t_abs[~on_rel], take(psi, ~on_rel))))
    if np.any(on_rel):
        x_l, b, p, a, tension = release_jets(phase, s[on_rel], 4, vehicle)
        check_release_b(b, t_abs[on_rel])
        x_q, force, f = thrust_vector(x_l, p, a, vehicle, t_abs[on_rel])
        parts.append((on_rel, geo.assemble(x_l, x_q, p, tension, force, f, vehicle, t_abs[on_rel],
                                           take(psi, on_rel))))
    return stitch_flags(parts, s.size, geo.flag_type)


# ------------------------------------------------------------------------------- the plan

@dataclass(frozen=True, slots=True)
class PlanBase:
    """A planned hybrid trajectory: phases, switching events and the feasibility report.

    Subclasses set ``geometry`` (:class:`Geometry`); ``HybridPlan3D`` adds the yaw.

    Attributes
    ----------
    vehicle : Vehicle
    phases : tuple of SolvedPhase
        Solved phases in time order (kind "taut" / "slack", absolute start and end times).
    events : tuple of PlanEvent
        States in the model's slack coordinates.
    order : int
        k of (44) in every phase.
    report : FeasibilityReport or None
    planning_time : float
        Wall-clock time of the planner [s] (solves and checks).
    obstacles : tuple
    load_radius, quad_radius : float
        [m], the bodies' radii used by the obstacle checks.
    """

    geometry: ClassVar[Geometry]

    vehicle: Vehicle
    phases: tuple
    events: tuple
    order: int
    report: FeasibilityReport | None = None
    planning_time: float = float("nan")
    obstacles: tuple = ()
    load_radius: float = 0.05
    quad_radius: float = 0.1
    _knots: np.ndarray = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        k = np.array([ph.t_start for ph in self.phases] + [self.phases[-1].t_end])
        k.setflags(write=False)
        object.__setattr__(self, "_knots", k)

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return float(self.phases[-1].t_end)

    @property
    def switch_times(self) -> np.ndarray:
        """Times of the mode switches [s]."""
        return np.array([e.t for e in self.events])

    def slack_intervals(self) -> list[tuple[float, float]]:
        """(t_1, t_2) of each planned zero-tension phase.

        Returns
        -------
        list of (float, float)
            Start and end [s] of each slack phase.
        """
        return [(ph.t_start, ph.t_end) for ph in self.phases if ph.kind == SLACK]

    def phase_index(self, t: np.ndarray) -> np.ndarray:
        """Index of the phase active at each time (right-continuous at the switches).

        Parameters
        ----------
        t : np.ndarray
            Times [s].

        Returns
        -------
        np.ndarray of int
            Phase index per time, clamped to ``0..len(phases)-1``.
        """
        return np.clip(np.searchsorted(self._knots, t, side="right") - 1, 0, len(self.phases) - 1)

    def heading(self, t: np.ndarray) -> np.ndarray | None:
        """The yaw jet (M, 3) at times t; None in the plane.

        Parameters
        ----------
        t : np.ndarray
            Times ``(M,)`` [s].

        Returns
        -------
        np.ndarray or None
            None for a planar plan (``HybridPlan3D`` overrides this).
        """
        return None

    def initial_state(self) -> np.ndarray:
        """Taut state (the model's N_X,) at t = 0.

        Returns
        -------
        np.ndarray
            Taut-chart state ``(N_X,)``, the start of :func:`.simulate.simulate_plan`.
        """
        return self.sample(np.array([0.0])).state[0]

    def _times(self, t: object) -> np.ndarray:
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        tol = 1e-12 * max(1.0, self.duration)
        if tt.ndim != 1 or not np.all(np.isfinite(tt)) or np.any(tt < -tol) or np.any(tt > self.duration + tol):
            raise TrajectoryError(f"`t` must be finite times in [0, {self.duration!r}] s, got {t!r}.")
        return np.clip(tt, 0.0, self.duration)

    def sample(self, t: object):
        """Evaluate the plan at times t (M,) [s]: every state, input and the tension (vectorised per phase).

        Parameters
        ----------
        t : array_like
            Times in ``[0, duration]`` [s] (a scalar or ``(M,)``; round-off outside is clamped).

        Returns
        -------
        PlanSample or PlanSample3D
            The geometry's ``sample_type`` at the M times.

        Raises
        ------
        TrajectoryError
            A time is not finite or lies outside ``[0, duration]``.
        """
        t = self._times(t)
        M, geo, v = t.size, self.geometry, self.vehicle
        idx = self.phase_index(t)
        psi = self.heading(t)
        kin = [np.full((M, geo.dim), np.nan) for _ in range(6)]      # x_L, v_L, a_L, x_Q, v_Q, a_Q
        fields = {name: np.full((M,) + shape, np.nan) for name, shape in geo.sample_fields.items()}
        tension = np.zeros(M)
        state = np.full((M, geo.model.N_X), np.nan)
        mode = np.empty(M, dtype=object)
        flags = []
        for i, ph in enumerate(self.phases):
            sel = np.flatnonzero(idx == i)
            if sel.size == 0:
                continue
            s = t[sel] - ph.t_start
            mode[sel] = ph.kind
            if ph.kind == TAUT:
                fl = phase_flag(geo, ph, s, v, t[sel], take(psi, sel))
                flags.append((sel, fl))
                x_l, x_q, part = fl.x_L, fl.x_Q, geo.taut_fields(fl)
                tension[sel], state[sel] = fl.tension[:, 0], fl.state
            else:
                e = geo.slack_eval(ph, s, v, t[sel], take(psi, sel))
                x_l, x_q, part = e.x_l, e.x_q, geo.slack_fields(e)
            for j in range(3):
                kin[j][sel], kin[3 + j][sel] = x_l[:, j], x_q[:, j]
            for name, val in part.items():
                fields[name][sel] = val
        xs, u, extra = geo.pack(kin, fields, psi)
        return geo.sample_type(t=t, mode=mode.astype(str), xs=xs, state=state, x_L=kin[0], v_L=kin[1], a_L=kin[2],
                               x_Q=kin[3], v_Q=kin[4], a_Q=kin[5], tension=tension, thrust=fields["thrust"],
                               moment=fields["moment"], input=u, flags=tuple(flags), **extra)

    def taut_flag(self, t: object):
        """Flatness flag (M,) of the nearest taut phase at each time, clamped into that phase.

        Inside a slack phase the previous taut phase's end (first half) or the next one's start
        (second half) is used: the feedforward a taut-cable controller needs when the simulated
        switch differs from the planned one.

        Parameters
        ----------
        t : array_like
            Times in ``[0, duration]`` [s].

        Returns
        -------
        PlanarFlag or SpatialFlag
            The flag of the batch ``(M,)``.

        Raises
        ------
        TrajectoryError
            A time is not finite or lies outside ``[0, duration]``.
        """
        t = self._times(t)
        idx = self.phase_index(t)
        psi = self.heading(t)
        for i, ph in enumerate(self.phases):
            if ph.kind == SLACK:
                sel = idx == i
                first = sel & (t - ph.t_start <= ph.t_end - t)
                idx = np.where(first, i - 1, np.where(sel, i + 1, idx))
        parts = []
        for i in np.unique(idx):
            ph = self.phases[int(i)]
            sel = np.flatnonzero(idx == i)
            s = np.clip(t[sel] - ph.t_start, 0.0, ph.duration)
            parts.append((sel, phase_flag(self.geometry, ph, s, self.vehicle, t[sel], take(psi, sel))))
        return stitch_flags(parts, t.size, self.geometry.flag_type)

    # ---------------------------------------------------------------- inputs for simulation

    def _input_in(self, i: int, t: float) -> np.ndarray:
        """Input [f, M] of phase i at time t (clamped to the phase), exact."""
        ph = self.phases[i]
        s = np.array([float(np.clip(t - ph.t_start, 0.0, ph.duration))])
        tt = np.array([t])
        psi = self.heading(tt)
        if ph.kind == TAUT:
            return phase_flag(self.geometry, ph, s, self.vehicle, tt, psi).input[0]
        e = self.geometry.slack_eval(ph, s, self.vehicle, tt, psi)
        return np.append(e.thrust[0, 0], e.moment[0])

    def input_at(self, t: float, mode: str | None = None) -> np.ndarray:
        """Feedforward input [f, M] at time t; with ``mode`` the nearest phase of that mode.

        A simulation's switch times differ from the plan's by round-off (~1e-9 s): in that
        sliver the phase of the simulated mode is used, evaluated at its end (its inputs are
        continuous there), so the input switches exactly at the simulated event.

        Parameters
        ----------
        t : float
            Time [s].
        mode : {"taut", "slack"}, optional
            The simulated mode; None uses the planned phase at ``t``.

        Returns
        -------
        np.ndarray
            ``[f, M]``: thrust [N] and moment [N m] (one component in the plane, three in 3D).
        """
        i = int(self.phase_index(np.array([t]))[0])
        if mode is not None and self.phases[i].kind != mode:
            ph = self.phases[i]
            # nearest phase of the requested mode: the previous one if closer to its end
            j = i - 1 if (t - ph.t_start) <= (ph.t_end - t) and i > 0 else i + 1
            if not 0 <= j < len(self.phases):
                j = i - 1 if i > 0 else i + 1
            i = j
        return self._input_in(i, t)

    def input_function(self, t_grid: np.ndarray | None = None):
        """``u_fn(t, x, mode)`` for :func:`.simulate.simulate_hybrid`.

        The inputs at every RK4 stage time of ``t_grid`` (t_i, t_i + h/2, t_i + h with
        h = t_{i+1} - t_i, computed exactly as the integrator does) are evaluated in one
        vectorised pass and cached; other times (event location) are evaluated exactly.

        Parameters
        ----------
        t_grid : np.ndarray, optional
            The integrator's grid [s]; None caches nothing.

        Returns
        -------
        callable
            ``u_fn(t, x, mode) -> [f, M]``; ``x`` is ignored (feedforward).
        """
        cache: dict[float, tuple[str, np.ndarray]] = {}
        if t_grid is not None:
            tg = np.asarray(t_grid, dtype=float)
            keys = []
            for i in range(tg.size - 1):
                t0, t1 = float(tg[i]), float(tg[i + 1])
                h = t1 - t0
                keys += [t0, t0 + 0.5 * h, t0 + h, t1]
            keys = np.unique(np.clip(np.array(keys), 0.0, self.duration))
            smp = self.sample(keys)
            for k, md, u in zip(keys.tolist(), smp.mode.tolist(), smp.input):
                cache[k] = (md, u)

        def u_fn(t, x, mode):
            hit = cache.get(float(t))
            if hit is not None and hit[0] == mode:
                return hit[1]
            return self.input_at(float(t), mode)

        return u_fn
