"""Differentially-flat hybrid trajectories with zero-tension phases (paper Sec. III, Definition 1).

A plan is a sequence of phases taut, slack, taut, ... (planar model, :mod:`slung_ctrl.models.planar`):

* **taut** phases: the flat output is the load position x_L, a minimum-derivative piecewise
  polynomial (44) (:func:`slung_ctrl.trajectory.minimum_derivative`, exact direct solve);
  inputs, state and tension from the planar flatness (Lemma 1). The tension is kept above a
  margin except near the switching instants (checked on a dense grid).
* **release** (guard S_1, taut -> slack): the end of a taut phase satisfies S_1 in flat outputs,
  xddot_L(t_1) = -g e3, with a chosen jerk x_L^(3)(t_1) != 0 that fixes the cable direction
  p(t_1) = x_L^(3)/|x_L^(3)| (the limit of p = -a/|a|, see :mod:`.hybrid_phases`). The
  slack phase starts from the quadrotor's position and velocity and from the thrust-vector jet
  F = f R e3 of the taut side to order k - 3 (x_Q itself is only C^2 there: its jerk jumps by
  (m_L/m_Q) x_L^(3)(t_1) as the cable force's rate vanishes), so attitude and body rate are
  continuous, f is C^(k-3) and M C^(k-5).
* **slack** phases: the flat output is the quadrotor position x_Q (free-quadrotor flatness,
  f R e3 = m_Q (xddot_Q + g e3), phi_Q = atan2(-F_x, F_z), M = J_Q phiddot_Q), a
  minimum-derivative polynomial from the release jet to a chosen re-tension point on the sphere
  |x_Q - x_L(t_2)| = l with a chosen pre-impact velocity; the load flies the ballistic arc fixed
  at the release. |x_Q - x_L| < l inside the phase is checked on the grid.
* **catch** (guard S_2, reset Delta_2): :func:`slung_ctrl.models.planar.impact` (inelastic)
  maps the pre-impact state to the post-impact one; both velocities jump (total momentum is
  conserved), so x_Q is only piecewise smooth there, while attitude, thrust vector F and F'
  stay continuous (finite inputs; M may jump by a finite amount at k = 6). The next taut
  phase starts from the post-impact flat jet (:func:`.hybrid_phases.catch_jet`).

Conventions: planar (x, z), e3 = [0, 1], times in s, positions in m. Phase specs are frozen
dataclasses; the plan is a frozen record whose ``sample(t)`` evaluates everything on a time
grid and whose ``input_function`` feeds :func:`slung_ctrl.models.hybrid.simulate_hybrid`.
Mode at a switching instant: right-continuous (slack at t_1, taut at t_2, post-impact).
"""

from __future__ import annotations

import numbers
import time as _time
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..errors import ConfigError, TrajectoryError
from ..flatness import jets
from ..flatness import planar as _flat
from ..flatness.planar import PlanarFlag, _thrust_vector
from ..models import planar as _model
from ..models.hybrid import Event
from ..params import Vehicle
from . import hybrid_phases as _ph
from .hybrid_obstacles import Box, Ceiling, Ground, Window, check_obstacles, clearances
from .polynomial import PiecewisePolynomial

__all__ = [
    "Release", "Catch", "TautPhase", "SlackPhase", "InputLimits", "PlanEvent", "PlanCheck",
    "FeasibilityReport", "PlanSample", "HybridPlan", "plan_hybrid", "feasibility", "simulate_plan",
    "compare_simulation", "Window", "Ceiling", "Ground", "Box", "TAUT", "SLACK",
]

TAUT, SLACK = "taut", "slack"
DIM = 2
#: [s] default spacing of the dense constraint-check grid.
CHECK_DT = 1e-3
#: [s] default half-width of the switching windows where the tension margin is not required.
SWITCH_WINDOW = 0.15
#: default tension margin as a fraction of the hanging-load tension m_L g.
TENSION_MARGIN_FRACTION = 0.1
#: [m] default cable slack margin: |x_Q - x_L| <= l - margin away from the slack phase's ends.
SLACK_MARGIN = 1e-3
#: [m] tolerance of |x_Q - x_L| <= l near the ends of a slack phase, where it is ~0 (round-off).
GAP_TOL = 1e-9
#: [m/s^3] smallest accepted release jerk |x_L^(3)(t_1)|: it sets p(t_1) and the slackening rate.
MIN_RELEASE_JERK = 1e-3
#: default thrust limit as a multiple of the hover thrust (m_Q + m_L) g (the issue tracker's
#: example gains file gives 15 N = 2.6 (m_Q + m_L) g for the Hummingbird-like vehicle).
THRUST_TO_WEIGHT = 3.0
#: [rad] default largest tilt of the thrust axis from vertical (feasibility ``tilt max``).
MAX_TILT = float(np.radians(80.0))
#: [N s] momentum conservation tolerance at a planned impact (re-checked on the states).
MOMENTUM_TOL = 1e-12
_ORDERS = (6, 7, 8)


# ------------------------------------------------------------------------------- helpers

_AXES = {2: ("a pair of numbers (x, z)", "a finite pair (x, z)"), 3: ("a 3-vector (x, y, z)", "a finite 3-vector (x, y, z)")}


def _vec(name: str, value: object, *, allow_none: bool = False, dim: int = DIM) -> np.ndarray | None:
    """A read-only (dim,) position-like vector; ConfigError naming ``name`` otherwise."""
    if value is None and allow_none:
        return None
    what, finite = _AXES[dim]
    try:
        v = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"`{name}` must be {what}, got {value!r}.") from None
    if v.shape != (dim,) or not np.all(np.isfinite(v)):
        raise ConfigError(f"`{name}` must be {finite}, got {value!r}.")
    v.setflags(write=False)
    return v


def _points(name: str, value: object, *, dim: int = DIM) -> np.ndarray:
    """A read-only (N, dim) array of points (one point may be given flat); ConfigError otherwise."""
    if value is None:
        return np.zeros((0, dim))
    try:
        v = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"`{name}` must be an (N, {dim}) array of points, got {value!r}.") from None
    if v.size == 0:
        return np.zeros((0, dim))
    if v.shape == (dim,):
        v = v[None]
    if v.ndim != 2 or v.shape[1] != dim or not np.all(np.isfinite(v)):
        raise ConfigError(f"`{name}` must be a finite (N, {dim}) array of points, got shape {v.shape}.")
    v.setflags(write=False)
    return v


def _durations(name: str, value: object) -> np.ndarray:
    try:
        v = np.atleast_1d(np.array(value, dtype=float))
    except (TypeError, ValueError):
        raise ConfigError(f"`{name}` must be positive durations in s, got {value!r}.") from None
    if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)) or not np.all(v > 0.0):
        raise TrajectoryError(f"`{name}` must be a non-empty list of finite durations > 0 s, got {value!r}.")
    v.setflags(write=False)
    return v


def _positive(name: str, value: object, *, strict: bool = True) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"`{name}` must be a number, got {value!r}.") from None
    if not np.isfinite(v) or (v <= 0.0 if strict else v < 0.0):
        raise ConfigError(f"`{name}` must be a finite number {'>' if strict else '>='} 0, got {value!r}.")
    return v


def _perp(p: np.ndarray) -> np.ndarray:
    """dp/dphi_L for p = [sin phi, -cos phi]: [cos phi, sin phi] = [-p_z, p_x]."""
    return np.stack([-p[..., 1], p[..., 0]], axis=-1)


# ------------------------------------------------------------------------------- phase specs

@dataclass(frozen=True, slots=True, kw_only=True)
class Release:
    """End of a taut phase on the switching surface S_1 (tension zero): the load's jet at t_1.

    Parameters
    ----------
    position : (2,)
        x_L(t_1) [m].
    velocity : (2,)
        xdot_L(t_1) [m/s]; with ``position`` it fixes the ballistic arc of the slack phase.
    jerk : (2,)
        x_L^(3)(t_1) [m/s^3], nonzero: p(t_1) = jerk / |jerk| (cable direction at the release)
        and the tension falls as m_L |jerk| (t_1 - t).
    snap, crackle : (2,), optional
        x_L^(4), x_L^(5) at t_1; None leaves them free (natural boundary conditions).

    The acceleration is not a parameter: S_1 fixes xddot_L(t_1) = -g e3.
    """

    _DIM: ClassVar[int] = 2             # (x, z); the 3D spec subclasses with 3

    position: np.ndarray
    velocity: np.ndarray
    jerk: np.ndarray
    snap: np.ndarray | None = None
    crackle: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("position", "velocity", "jerk"):
            object.__setattr__(self, name, _vec(f"release.{name}", getattr(self, name), dim=self._DIM))
        for name in ("snap", "crackle"):
            object.__setattr__(self, name, _vec(f"release.{name}", getattr(self, name), allow_none=True,
                                                dim=self._DIM))
        if not np.linalg.norm(self.jerk) >= MIN_RELEASE_JERK:
            raise TrajectoryError(
                f"`release.jerk` must have norm >= {MIN_RELEASE_JERK} m/s^3 (it fixes the cable direction "
                f"p = jerk/|jerk| where the tension reaches zero), got {self.jerk.tolist()!r}.")

    @property
    def direction(self) -> np.ndarray:
        """p(t_1) = x_L^(3)(t_1) / |x_L^(3)(t_1)|, the cable direction (quadrotor to load)."""
        return self.jerk / np.linalg.norm(self.jerk)


def _check_catch_common(catch, dim: int) -> None:
    """Validate (and freeze) the fields every catch spec has: separation_rate, quad_derivatives,
    tension_rates (planar :class:`Catch` and the 3D one alike)."""
    try:
        s = float(catch.separation_rate)
    except (TypeError, ValueError):
        raise ConfigError(f"`catch.separation_rate` must be a number in m/s, got {catch.separation_rate!r}.") from None
    if not (np.isfinite(s) and s > 0.0):
        raise TrajectoryError(
            f"`catch.separation_rate` must be > 0 m/s (the cable tightens only while the load moves away "
            f"from the quadrotor, guard S_2), got {catch.separation_rate!r}.")
    object.__setattr__(catch, "separation_rate", s)
    if catch.quad_derivatives is not None:
        q = np.array(catch.quad_derivatives, dtype=float)
        if q.ndim != 2 or q.shape[1] != dim or np.any(np.isinf(q)):
            raise ConfigError(f"`catch.quad_derivatives` must be a (k - 2, {dim}) array (NaN rows free), got "
                              f"{catch.quad_derivatives!r}.")
        q.setflags(write=False)
        object.__setattr__(catch, "quad_derivatives", q)
    if catch.tension_rates is not None:
        r = np.atleast_1d(np.array(catch.tension_rates, dtype=float))
        if r.ndim != 1 or not np.all(np.isfinite(r)):
            raise ConfigError(f"`catch.tension_rates` must be a finite 1-D array [N/s^k], got {catch.tension_rates!r}.")
        r.setflags(write=False)
        object.__setattr__(catch, "tension_rates", r)


@dataclass(frozen=True, slots=True, kw_only=True)
class Catch:
    """Re-tension at the end of a slack phase (guard S_2): where and how the cable tightens.

    Parameters
    ----------
    angle : float
        phi_L at re-tension [rad]: the cable direction p = [sin phi_L, -cos phi_L] (quadrotor to
        load); the quadrotor is placed at x_Q = x_L(t_2) - l p on the load's ballistic arc.
    separation_rate : float
        s = p . (v_L - v_Q) > 0 just before the jerk [m/s]: the impact speed. The inelastic
        impulse is mu s (mu = m_Q m_L / (m_Q + m_L)) and the energy lost mu s^2 / 2.
    swing_rate : float
        phidot_L through the impact [rad/s] (the tangential relative velocity is l phidot_L,
        unchanged by the impulse).
    quad_derivatives : (k - 2, 2) array, optional
        x_Q^(2..k-1)(t_2^-) of the slack phase; a row of NaN leaves that derivative free.
        Default: all free (natural boundary conditions of (44): the gentlest slack phase). E.g.
        xddot_Q = (m_L / m_Q) g e3 puts the thrust vector (m_Q + m_L) g e3 at the catch.
    """

    angle: float
    separation_rate: float
    swing_rate: float = 0.0
    quad_derivatives: np.ndarray | None = None
    tension_rates: np.ndarray | None = None

    def __post_init__(self) -> None:
        try:
            a, w = float(self.angle), float(self.swing_rate)
        except (TypeError, ValueError):
            raise ConfigError(f"`catch.angle` and `catch.swing_rate` must be numbers, got {self.angle!r}, "
                              f"{self.swing_rate!r}.") from None
        if not (np.isfinite(a) and np.isfinite(w)):
            raise ConfigError(f"`catch.angle` and `catch.swing_rate` must be finite, got {a!r}, {w!r}.")
        object.__setattr__(self, "angle", a)
        object.__setattr__(self, "swing_rate", w)
        _check_catch_common(self, DIM)

    @property
    def direction(self) -> np.ndarray:
        """p at re-tension, [sin phi_L, -cos phi_L]."""
        return np.array([np.sin(self.angle), -np.cos(self.angle)])

    @property
    def tangential_rate(self) -> np.ndarray:
        """pdot through the impact [1/s]: phidot_L dp/dphi_L = phidot_L [cos phi_L, sin phi_L]."""
        return self.swing_rate * _perp(self.direction)


@dataclass(frozen=True, slots=True, kw_only=True)
class TautPhase:
    """A taut phase: the load (flat output x_L) through via points.

    Parameters
    ----------
    durations : (N,) array
        Segment durations [s]; the phase lasts their sum.
    via : (N - 1, 2) array, optional
        Load positions hit at the interior knots [m].
    release : Release, optional
        The phase ends on S_1 and a slack phase follows (required unless this is the last phase).
    goal : (2,), optional
        End position of the last phase [m] (required there).
    goal_derivatives : (k - 1, 2) array, optional
        x_L^(1..k-1) at the goal; default zeros (rest).
    """

    _DIM: ClassVar[int] = 2
    _RELEASE: ClassVar[type] = Release

    durations: np.ndarray
    via: np.ndarray | None = None
    release: Release | None = None
    goal: np.ndarray | None = None
    goal_derivatives: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "durations", _durations("taut.durations", self.durations))
        object.__setattr__(self, "via", _points("taut.via", self.via, dim=self._DIM))
        object.__setattr__(self, "goal", _vec("taut.goal", self.goal, allow_none=True, dim=self._DIM))
        if self.via.shape[0] != self.durations.size - 1:
            raise TrajectoryError(f"a taut phase with {self.durations.size} segment durations needs "
                                  f"{self.durations.size - 1} via points, got {self.via.shape[0]}.")
        if self.release is not None and not (isinstance(self.release, self._RELEASE)
                                             and self.release._DIM == self._DIM):
            raise ConfigError(f"`taut.release` must be a {self._RELEASE.__name__}, got {type(self.release).__name__}.")
        if (self.release is None) == (self.goal is None):
            raise TrajectoryError("a taut phase must end either in a `release` (a slack phase follows) or at a "
                                  f"`goal` (the last phase), got release={self.release!r}, goal={self.goal!r}.")

    @property
    def duration(self) -> float:
        return float(self.durations.sum())


@dataclass(frozen=True, slots=True, kw_only=True)
class SlackPhase:
    """A zero-tension phase: the quadrotor (flat output x_Q) flies while the load is ballistic.

    Parameters
    ----------
    durations : (N,) array
        Segment durations [s] of the quadrotor path; the slack phase lasts their sum.
    catch : Catch
        How the cable tightens at the end.
    via : (N - 1, 2) array, optional
        Quadrotor positions hit at the interior knots [m].
    """

    _DIM: ClassVar[int] = 2
    _CATCH: ClassVar[type] = Catch

    durations: np.ndarray
    catch: Catch
    via: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "durations", _durations("slack.durations", self.durations))
        object.__setattr__(self, "via", _points("slack.via", self.via, dim=self._DIM))
        if not isinstance(self.catch, self._CATCH):
            raise ConfigError(f"`slack.catch` must be a {self._CATCH.__name__}, got {type(self.catch).__name__}.")
        if self.via.shape[0] != self.durations.size - 1:
            raise TrajectoryError(f"a slack phase with {self.durations.size} segment durations needs "
                                  f"{self.durations.size - 1} via points, got {self.via.shape[0]}.")

    @property
    def duration(self) -> float:
        return float(self.durations.sum())


@dataclass(frozen=True, slots=True, kw_only=True)
class InputLimits:
    """Actuator limits checked by the feasibility report: thrust in [thrust_min, thrust_max] [N],
    |M| <= moment_max [N m]; +inf for no limit."""

    thrust_min: float = 0.0
    thrust_max: float = np.inf
    moment_max: float = np.inf

    def __post_init__(self) -> None:
        for name in ("thrust_min", "thrust_max", "moment_max"):
            try:
                v = float(getattr(self, name))
            except (TypeError, ValueError):
                raise ConfigError(f"`limits.{name}` must be a number, got {getattr(self, name)!r}.") from None
            if np.isnan(v) or v < 0.0:
                raise ConfigError(f"`limits.{name}` must be >= 0 (inf for no limit), got {v!r}.")
            object.__setattr__(self, name, v)
        if not self.thrust_max > self.thrust_min:
            raise ConfigError(f"`limits.thrust_max` must exceed `limits.thrust_min` = {self.thrust_min!r} N, "
                              f"got {self.thrust_max!r}.")


# ------------------------------------------------------------------------------- records

@dataclass(frozen=True, slots=True)
class PlanEvent(Event):
    """A planned mode switch: the simulator's :class:`slung_ctrl.models.hybrid.Event` (t, kind,
    state_before, state_after in slack coordinates, impulse mu s [N s], energy_lost [J], both 0
    at a release) plus what the plan knows of it.

    Attributes
    ----------
    impact_speed : float
        Separation rate s just before the jerk [m/s] (0 at a release).
    tension_after : float
        T just after the switch [N] (0 at a release).
    """

    impact_speed: float = 0.0
    tension_after: float = 0.0


@dataclass(frozen=True, slots=True)
class PlanCheck:
    """One feasibility check: ``value`` compared with ``threshold`` (``ok`` is the verdict)."""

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
        return tuple(c for c in self.checks if not c.ok)

    def as_dict(self) -> dict:
        return {"ok": bool(self.ok), "checks": [c.as_dict() for c in self.checks],
                "slack_intervals": [list(map(float, iv)) for iv in self.slack_intervals],
                "slack_durations": [float(b - a) for a, b in self.slack_intervals],
                "min_tension_N": float(self.min_tension), "thrust_range_N": list(map(float, self.thrust_range)),
                "moment_range_Nm": list(map(float, self.moment_range)),
                "impact_speeds_mps": list(map(float, self.impact_speeds)),
                "impulses_Ns": list(map(float, self.impulses)), "energy_lost_J": list(map(float, self.energy_lost)),
                "grid_dt_s": float(self.grid_dt)}


@dataclass(frozen=True, slots=True)
class PlanSample:
    """A plan evaluated at times t (leading shape (M,)).

    Attributes
    ----------
    t : (M,) array
    mode : (M,) array of str
        "taut" / "slack" (right-continuous at the switches).
    xs : (M, 10) array
        State in slack coordinates, :mod:`slung_ctrl.models.planar` order.
    state : (M, 8) array
        Taut-chart state (NaN in slack phases).
    x_L, v_L, a_L : (M, 2) arrays
        Load position, velocity, acceleration.
    x_Q, v_Q, a_Q : (M, 2) arrays
        Quadrotor position, velocity, acceleration.
    phi_L : (M, 3) array
        phi_L and derivatives 0..2 (NaN in slack phases).
    phi_Q : (M, 3) array
        phi_Q and derivatives 0..2.
    tension, thrust, moment : (M,) arrays
        T [N] (0 in slack), f [N], M [N m].
    input : (M, 2) array
        [f, M].
    flags : tuple of (index array, PlanarFlag)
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
    phi_L: np.ndarray
    phi_Q: np.ndarray
    tension: np.ndarray
    thrust: np.ndarray
    moment: np.ndarray
    input: np.ndarray
    flags: tuple = ()

    @property
    def tilt(self) -> np.ndarray:
        """(M,) angle of the thrust axis R e3 from e3 [rad]: |phi_Q| wrapped to [0, pi]."""
        return np.abs(np.angle(np.exp(1j * self.phi_Q[:, 0])))

    @property
    def moment_size(self) -> np.ndarray:
        """(M,) the moment as the limits read it [N m]: M itself in the plane (signed)."""
        return self.moment


@dataclass(frozen=True, slots=True)
class _Phase:
    """A solved phase (internal): times, flat-output polynomial and the release/ballistic data."""

    kind: str
    t_start: float
    t_end: float
    traj: PiecewisePolynomial            # x_L (taut) or x_Q (slack), local time in [0, duration]
    release_b: PiecewisePolynomial | None = None   # b = a / (t - t_1) on the last segment (taut + release)
    load_start: tuple | None = None     # (x_L, v_L) at the release (slack: the ballistic arc)

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start


# ------------------------------------------------------------------------------- evaluation

def _assemble_flag(x_l, x_q, p, tension, force, f, vehicle) -> PlanarFlag:
    """PlanarFlag from jets, as :func:`slung_ctrl.flatness.planar.flag` assembles it."""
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


def _release_jets(phase: _Phase, s: np.ndarray, K: int, vehicle: Vehicle) -> tuple:
    """On the release segment: x_L (..., 7, 2), b, p, a (..., K+1, 2) and T (..., K+1) jets at local times s."""
    tr = phase.traj
    seg0 = float(tr.knots[-2])
    Ts = float(tr.durations[-1])
    u = np.clip(s - seg0, 0.0, Ts)
    x_l = tr.flat(s, clamp=True)
    b = phase.release_b._eval(u, tuple(range(K + 1)))
    lin = jets.variable(u - Ts, K)                    # t - t_1 as a jet
    a = jets.scale(lin, b)                            # a = (t - t_1) b
    p = _ph.direction_jet(b)                          # p = -a/|a| = b/|b| for t < t_1
    tension = vehicle.load_mass * jets.mul(-lin, jets.norm(b))   # T = m_L |a| = m_L (t_1 - t)|b|
    return x_l, b, p, a, tension


def _taut_flag(phase: _Phase, s: np.ndarray, vehicle: Vehicle, t_abs: np.ndarray) -> PlanarFlag:
    """Planar flag of a taut phase at local times s (M,), through b = a/(t - t_1) on a release segment."""
    tr = phase.traj
    s = np.clip(s, 0.0, tr.duration)
    if phase.release_b is None:
        return _flat.flag(tr.flat(s), vehicle, t=t_abs)
    on_rel = s >= tr.knots[-2]
    parts = {}
    if np.any(~on_rel):
        parts[False] = _flat.flag(tr.flat(s[~on_rel]), vehicle, t=t_abs[~on_rel])
    if np.any(on_rel):
        x_l, b, p, a, tension = _release_jets(phase, s[on_rel], 4, vehicle)
        _ph_check_b(b, t_abs[on_rel])
        x_q, force, f = _thrust_vector(x_l, p, a, vehicle, t_abs[on_rel])
        parts[True] = _assemble_flag(x_l, x_q, p, tension, force, f, vehicle)
    if len(parts) == 1:
        return next(iter(parts.values()))
    out = {}
    for name in PlanarFlag.__dataclass_fields__:
        arrs = {k: getattr(v, name) for k, v in parts.items()}
        full = np.empty((s.size,) + arrs[True].shape[1:])
        full[on_rel] = arrs[True]
        full[~on_rel] = arrs[False]
        out[name] = full
    return PlanarFlag(**out)


def _ph_check_b(b: np.ndarray, t: np.ndarray) -> None:
    nb = np.linalg.norm(b[..., 0, :], axis=-1)
    if np.any(~(nb > 0.0)):
        i = int(np.argmax(~(nb > 0.0)))
        raise TrajectoryError(f"the tension T = m_L (t_1 - t)|b| has a double zero before the release: b = 0 at "
                              f"t = {float(t[i]):.6g} s (the cable direction is undefined there).")


def _slack_eval(phase: _Phase, s: np.ndarray, vehicle: Vehicle) -> dict:
    s = np.clip(s, 0.0, phase.traj.duration)
    x_q = phase.traj.flat(s)                                        # (M, 7, 2)
    F, f, phi, M = _ph.planar_quad_flag(x_q, vehicle)
    x1, v1 = phase.load_start
    x_l = _ph.ballistic_jet(x1, v1, s, vehicle.gravity, 2)
    return {"x_q": x_q, "force": F, "thrust": f, "phi_q": phi, "moment": M, "x_l": x_l}


# ------------------------------------------------------------------------------- the plan

@dataclass(frozen=True, slots=True)
class HybridPlan:
    """A planned hybrid trajectory (planar): phases, switching events and the feasibility report.

    Attributes
    ----------
    vehicle : Vehicle
    phases : tuple of _Phase
        Solved phases in time order (kind "taut" / "slack", absolute start and end times).
    events : tuple of PlanEvent
    order : int
        k of (44) in every phase.
    report : FeasibilityReport or None
    planning_time : float
        Wall-clock time of :func:`plan_hybrid` [s] (solves and checks).
    obstacles : tuple
    load_radius, quad_radius : float
        [m], the bodies' radii used by the obstacle checks.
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
    _knots: np.ndarray = field(default=None, repr=False)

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
        """(t_1, t_2) of each planned zero-tension phase."""
        return [(ph.t_start, ph.t_end) for ph in self.phases if ph.kind == SLACK]

    def phase_index(self, t: np.ndarray) -> np.ndarray:
        """Index of the phase active at each time (right-continuous at the switches)."""
        return np.clip(np.searchsorted(self._knots, t, side="right") - 1, 0, len(self.phases) - 1)

    def initial_state(self) -> np.ndarray:
        """Taut state (8,) at t = 0."""
        return self.sample(np.array([0.0])).state[0]

    def _times(self, t: object) -> np.ndarray:
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        tol = 1e-12 * max(1.0, self.duration)
        if tt.ndim != 1 or not np.all(np.isfinite(tt)) or np.any(tt < -tol) or np.any(tt > self.duration + tol):
            raise TrajectoryError(f"`t` must be finite times in [0, {self.duration!r}] s, got {t!r}.")
        return np.clip(tt, 0.0, self.duration)

    def sample(self, t: object) -> PlanSample:
        """Evaluate the plan at times t (M,) [s]: every state, input and the tension."""
        t = self._times(t)
        M = t.size
        idx = self.phase_index(t)
        v = self.vehicle
        nan2 = lambda: np.full((M, 2), np.nan)  # noqa: E731
        x_L, v_L, a_L, x_Q, v_Q, a_Q = (nan2() for _ in range(6))
        phi_L, phi_Q = np.full((M, 3), np.nan), np.full((M, 3), np.nan)
        tension, thrust, moment = np.zeros(M), np.zeros(M), np.zeros(M)
        state = np.full((M, _model.N_X), np.nan)
        mode = np.empty(M, dtype=object)
        flags = []
        for i, ph in enumerate(self.phases):
            sel = np.flatnonzero(idx == i)
            if sel.size == 0:
                continue
            s = t[sel] - ph.t_start
            mode[sel] = ph.kind
            if ph.kind == TAUT:
                fl = _taut_flag(ph, s, v, t[sel])
                flags.append((sel, fl))
                x_L[sel], v_L[sel], a_L[sel] = fl.x_L[:, 0], fl.x_L[:, 1], fl.x_L[:, 2]
                x_Q[sel], v_Q[sel], a_Q[sel] = fl.x_Q[:, 0], fl.x_Q[:, 1], fl.x_Q[:, 2]
                phi_L[sel], phi_Q[sel] = fl.phi_L[:, :3], fl.phi_Q[:, :3]
                tension[sel], thrust[sel], moment[sel] = fl.tension[:, 0], fl.thrust[:, 0], fl.moment
                state[sel] = fl.state
            else:
                e = _slack_eval(ph, s, v)
                x_L[sel], v_L[sel], a_L[sel] = e["x_l"][:, 0], e["x_l"][:, 1], e["x_l"][:, 2]
                x_Q[sel], v_Q[sel], a_Q[sel] = e["x_q"][:, 0], e["x_q"][:, 1], e["x_q"][:, 2]
                phi_Q[sel] = e["phi_q"][:, :3]
                thrust[sel], moment[sel] = e["thrust"][:, 0], e["moment"]
        xs = np.empty((M, _model.N_XS))
        xs[:, [_model.S_XL, _model.S_ZL]] = x_L
        xs[:, [_model.S_XQ, _model.S_ZQ]] = x_Q
        xs[:, _model.S_PHI_Q] = phi_Q[:, 0]
        xs[:, [_model.S_VXL, _model.S_VZL]] = v_L
        xs[:, [_model.S_VXQ, _model.S_VZQ]] = v_Q
        xs[:, _model.S_DPHI_Q] = phi_Q[:, 1]
        return PlanSample(t, mode.astype(str), xs, state, x_L, v_L, a_L, x_Q, v_Q, a_Q, phi_L, phi_Q,
                          tension, thrust, moment, np.stack([thrust, moment], axis=-1), tuple(flags))

    def taut_flag(self, t: object) -> PlanarFlag:
        """Flatness flag (M,) of the nearest taut phase at each time, clamped into that phase.

        Inside a slack phase the previous taut phase's end (first half) or the next one's start
        (second half) is used: the feedforward a taut-cable controller needs when the simulated
        switch differs from the planned one.
        """
        t = self._times(t)
        idx = self.phase_index(t)
        for i, ph in enumerate(self.phases):
            if ph.kind == SLACK:
                sel = idx == i
                first = sel & (t - ph.t_start <= ph.t_end - t)
                idx = np.where(first, i - 1, np.where(sel, i + 1, idx))
        parts, out = [], None
        for i in np.unique(idx):
            ph = self.phases[int(i)]
            sel = np.flatnonzero(idx == i)
            s = np.clip(t[sel] - ph.t_start, 0.0, ph.duration)
            parts.append((sel, _taut_flag(ph, s, self.vehicle, t[sel])))
        if len(parts) == 1:
            return parts[0][1]
        out = {}
        for name in PlanarFlag.__dataclass_fields__:
            ref = getattr(parts[0][1], name)
            full = np.empty((t.size,) + ref.shape[1:])
            for sel, fl in parts:
                full[sel] = getattr(fl, name)
            out[name] = full
        return PlanarFlag(**out)

    # ---------------------------------------------------------------- inputs for simulation

    def _input_in(self, i: int, t: float) -> np.ndarray:
        """Input [f, M] of phase i at time t (clamped to the phase), exact."""
        ph = self.phases[i]
        s = np.array([float(np.clip(t - ph.t_start, 0.0, ph.duration))])
        if ph.kind == TAUT:
            return _taut_flag(ph, s, self.vehicle, np.array([t])).input[0]
        e = _slack_eval(ph, s, self.vehicle)
        return np.array([e["thrust"][0, 0], e["moment"][0]])

    def input_at(self, t: float, mode: str | None = None) -> np.ndarray:
        """Feedforward input [f, M] at time t; with ``mode`` the nearest phase of that mode.

        A simulation's switch times differ from the plan's by round-off (~1e-9 s): in that
        sliver the phase of the simulated mode is used, evaluated at its end (its inputs are
        continuous there), so the input switches exactly at the simulated event.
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
        """``u_fn(t, x, mode)`` for :func:`slung_ctrl.models.hybrid.simulate_hybrid`.

        The inputs at every RK4 stage time of ``t_grid`` (t_i, t_i + h/2, t_i + h with
        h = t_{i+1} - t_i, computed exactly as the integrator does) are evaluated in one
        vectorised pass and cached; other times (event location) are evaluated exactly.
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


# ------------------------------------------------------------------------------- planning

def _check_vehicle(vehicle: object) -> Vehicle:
    if not isinstance(vehicle, Vehicle):
        raise ConfigError(f"`vehicle` must be a slung_ctrl.Vehicle, got {type(vehicle).__name__}.")
    for name in ("quad_mass", "load_mass", "cable_length", "gravity"):
        if np.ndim(getattr(vehicle, name)) != 0:
            raise ConfigError(f"`vehicle.{name}` must be a scalar for planning, got shape {np.shape(getattr(vehicle, name))}.")
    if np.ndim(vehicle.planar_inertia) != 0:
        raise ConfigError("`vehicle.quad_inertia` must be a scalar or a 3x3 matrix for planning, not a batch.")
    return vehicle


def _check_phases(phases: object, taut: type | None = None, slack: type | None = None) -> tuple:
    """The phase specs as a tuple, checked to alternate ``taut``, ``slack``, ..., ``taut`` (the
    planar TautPhase / SlackPhase by default; the 3D planner passes its own) and to connect."""
    taut, slack = taut or TautPhase, slack or SlackPhase
    try:
        ph = tuple(phases)  # type: ignore[arg-type]
    except TypeError:
        raise ConfigError(f"`phases` must be a sequence of {taut.__name__} / {slack.__name__}, got {phases!r}.") from None
    if len(ph) == 0 or len(ph) % 2 == 0:
        raise TrajectoryError(f"`phases` must alternate taut, slack, taut, ... and start and end taut (an odd "
                              f"count), got {len(ph)} phases.")
    for i, p in enumerate(ph):
        want = taut if i % 2 == 0 else slack
        if not (isinstance(p, want) and p._DIM == want._DIM):
            raise TrajectoryError(f"`phases[{i}]` must be a {want.__name__} (phases alternate taut, slack, taut, "
                                  f"...), got {type(p).__name__}: the phases cannot connect.")
        if want is taut:
            last = i == len(ph) - 1
            if last and p.release is not None:
                raise TrajectoryError(f"`phases[{i}]` is the last phase and must end at a `goal`, not a `release` "
                                      "(no slack phase follows).")
            if not last and p.release is None:
                raise TrajectoryError(f"`phases[{i}]` is followed by a slack phase and must end in a `release` "
                                      "(xddot_L = -g e3), got a `goal`: the phases cannot connect.")
    return ph


def _solve(waypoints, durations, k, start, end, where: str) -> PiecewisePolynomial:
    from . import minimum_derivative

    try:
        return minimum_derivative(waypoints, durations, order=k, method="direct",
                                  start_derivatives=start, end_derivatives=end)
    except TrajectoryError as exc:
        raise TrajectoryError(f"{where}: {exc}") from None


def _check_orders(order: object, release_continuity: object, start_derivatives: object, dim: int) -> tuple:
    """(k, release_continuity, x_L^(1..k-1) at t = 0) of a planner call, validated."""
    if isinstance(order, bool) or not isinstance(order, numbers.Integral) or int(order) not in _ORDERS:
        raise ConfigError(f"`order` must be one of {_ORDERS} (the moment needs x_L^(6)), got {order!r}.")
    k = int(order)
    if isinstance(release_continuity, bool) or not isinstance(release_continuity, numbers.Integral) \
            or not 1 <= int(release_continuity) <= k - 3:
        raise ConfigError(f"`release_continuity` must be an integer in [1, {k - 3}], got {release_continuity!r}.")
    if start_derivatives is None:
        return k, int(release_continuity), np.zeros((k - 1, dim))
    jet_in = np.array(start_derivatives, dtype=float)
    if jet_in.shape != (k - 1, dim) or not np.all(np.isfinite(jet_in)):
        raise ConfigError(f"`start_derivatives` must be a finite ({k - 1}, {dim}) array, got {start_derivatives!r}.")
    return k, int(release_continuity), jet_in


def _solve_taut(spec, pos_in: np.ndarray, jet_in: np.ndarray, k: int, t0: float, g: float, where: str) -> tuple:
    """Solve a taut phase (planar or 3D spec): x_L from ``pos_in`` with the jet ``jet_in``.

    A phase ending in a release meets S_1 exactly: xddot_L(t_1) = -g e3 with the chosen jerk,
    and its last segment is snapped so that a(t_1) = 0 with b = a / (t - t_1) kept as a
    polynomial (no 0/0 at the release). Returns ``(phase, xl_end, b_end)``: the x_L and b jets
    to order k - 1 at t_1 (None for the last phase, which ends at its goal).
    """
    dim = spec._DIM
    ge3 = g * np.eye(dim)[-1]
    if spec.release is not None:
        r = spec.release
        end = np.full((k - 1, dim), np.nan)
        end[0], end[1], end[2] = r.velocity, -ge3, r.jerk
        if r.snap is not None:
            end[3] = r.snap
        if r.crackle is not None:
            end[4] = r.crackle
        target = r.position
    else:
        end = None if spec.goal_derivatives is None else np.array(spec.goal_derivatives, dtype=float)
        target = spec.goal
    W = np.vstack([pos_in[None], spec.via, target[None]])
    tr = _solve(W, spec.durations, k, jet_in, end, where)
    t1 = t0 + tr.duration
    if spec.release is None:
        return _Phase(TAUT, t0, t1, tr), None, None
    C = np.array(tr.coeffs)
    C[-1], bq = _ph.release_quotient(C[-1], float(tr.durations[-1]), g)
    tr = PiecewisePolynomial(coeffs=C, durations=tr.durations, order=k, method=tr.method)
    bpoly = PiecewisePolynomial(coeffs=bq[None], durations=tr.durations[-1:], order=1, method="release")
    xl_end = tr._eval(np.array([tr.duration]), tuple(range(k)))[0]                 # (k, dim)
    b_end = bpoly._eval(np.array([float(tr.durations[-1])]), tuple(range(k)))[0]
    return _Phase(TAUT, t0, t1, tr, release_b=bpoly), xl_end, b_end


def _solve_slack(spec, release_state: tuple, k: int, vehicle: Vehicle, t0: float, release_continuity: int,
                 where: str) -> tuple:
    """Solve a slack phase (planar or 3D spec): x_Q from the release jet to the catch point.

    The load flies the ballistic arc from the release (x_L, v_L); at t_2 the quadrotor is on the
    sphere, x_Q = x_L - l p, with the pre-impact velocity the catch spec fixes (its separation
    rate along p, its tangential rate across it). The thrust-vector derivatives beyond
    ``release_continuity`` are left free at the release. Returns ``(phase, xl2, vl2, xq_end,
    end)``: the load at t_2^-, the x_Q jet to order k - 1 at t_2^-, and the end conditions.
    """
    dim = spec._DIM
    c = spec.catch
    mq, ml, l = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length
    ge3 = vehicle.gravity * np.eye(dim)[-1]
    x1, v1, xq_jet = release_state
    D = spec.duration
    t2 = t0 + D
    xl2 = x1 + v1 * D - 0.5 * ge3 * D * D                      # ballistic arc (12)
    vl2 = v1 - ge3 * D
    n = c.direction
    end = np.full((k - 1, dim), np.nan)
    end[0] = vl2 - (c.separation_rate * n + l * c.tangential_rate)
    if c.quad_derivatives is None:
        end[1] = (ml / mq) * ge3              # thrust vector (m_Q + m_L) g e3 at the catch
        end[2] = 0.0
    else:
        qd = c.quad_derivatives
        if qd.shape != (k - 2, dim):
            raise ConfigError(f"`{where}.catch.quad_derivatives` must have shape ({k - 2}, {dim}) for order "
                              f"{k}, got {qd.shape}.")
        end[1:] = qd
    W = np.vstack([xq_jet[0][None], spec.via, (xl2 - l * n)[None]])
    start = xq_jet[1:].copy()
    start[2 + release_continuity:] = np.nan      # thrust-vector derivatives left free
    tr = _solve(W, spec.durations, k, start, end, where)
    xq_end = tr._eval(np.array([tr.duration]), tuple(range(k)))[0]                 # (k, dim)
    return _Phase(SLACK, t0, t2, tr, load_start=(x1.copy(), v1.copy())), xl2, vl2, xq_end, end


def _catch_orders(end: np.ndarray, k: int, tension_rates) -> tuple:
    """Orders of the thrust-vector jet matched through a catch, and the tension rates beyond.

    F is matched to the order the slack phase fixed at its end (at least F, F': the state; for
    k > 6 also the orders x_L^(k-1) needs); beyond it the post-impact tension's derivatives are
    ``catch.tension_rates`` (default zero). Returns ``(n_F, rates)``.
    """
    known = end[1:]
    n_known = int(np.argmax(np.isnan(known[:, 0]))) if np.any(np.isnan(known[:, 0])) else known.shape[0]
    n_F = max(2, n_known, k - 4)
    need = max(0, k - 2 - n_F)
    rates = None if tension_rates is None else np.concatenate([tension_rates, np.zeros(need)])[:need]
    return n_F, rates


def _catch(where: str, catch, pre: np.ndarray, t2: float, xl2: np.ndarray, F: np.ndarray, end: np.ndarray, k: int,
           vehicle: Vehicle, model, iv_l, iv_q) -> tuple:
    """The catch at t_2 (planar or 3D): reset Delta_2 and the post-impact flat jet.

    ``pre`` is the slack state just before the jerk in the coordinates of ``model``
    (:mod:`slung_ctrl.models.planar` or ``.spatial``: its ``impact``, ``slack_to_taut``,
    ``taut_to_slack``, ``energy_slack``), ``iv_l`` / ``iv_q`` index the load and quadrotor
    velocities in it, ``F`` the thrust-vector jet at t_2^-. The inelastic impulse conserves the
    total momentum (re-checked to MOMENTUM_TOL) and the next taut phase starts from the load jet
    :func:`.hybrid_phases.catch_jet` builds on the post-impact state. Returns ``(x_jet, event)``.
    """
    mq, ml, l = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length
    post = model.impact(pre, vehicle)
    vl_post = post[iv_l]
    pdot = (vl_post - post[iv_q]) / l
    n_F, rates = _catch_orders(end, k, catch.tension_rates)
    x_jet, T_jet, _ = _ph.catch_jet(xl2, vl_post, catch.direction, pdot, F[:n_F], vehicle, order=k - 1,
                                    tension_rates=rates)
    if not T_jet[0] > 0.0:
        raise TrajectoryError(
            f"{where}: the phases cannot connect at the re-tension t = {t2:.6g} s: the tension just after the "
            f"impact would be T = {T_jet[0]:.6g} N <= 0 (m_L/m (m_Q l |pdot|^2 - p . F) <= 0, erratum M3), so the "
            "cable would not stay taut; raise the thrust along the cable (`catch.quad_derivatives`) or the "
            "cable's tangential rate.")
    mom = lambda xs: ml * xs[iv_l] + mq * xs[iv_q]  # noqa: E731
    if not np.max(np.abs(mom(pre) - mom(post))) <= MOMENTUM_TOL * max(1.0, float(np.abs(mom(pre)).max())):
        raise TrajectoryError(f"{where}: momentum not conserved by the impact to {MOMENTUM_TOL} N s.")
    lost = float(model.energy_slack(pre, vehicle) - model.energy_slack(post, vehicle))
    ev = PlanEvent(t2, TAUT, pre, model.taut_to_slack(model.slack_to_taut(post, vehicle), vehicle),
                   impulse=mq * ml / (mq + ml) * catch.separation_rate, energy_lost=lost,
                   impact_speed=catch.separation_rate, tension_after=float(T_jet[0]))
    return x_jet, ev


def plan_hybrid(
    vehicle: Vehicle,
    start: object,
    phases: object,
    *,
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
    max_tilt: float | None = MAX_TILT,
) -> HybridPlan:
    """Plan a taut/slack/taut... hybrid trajectory of the planar system (Definition 1).

    Parameters
    ----------
    vehicle : Vehicle
        Scalar fields (no Monte Carlo batch).
    start : (2,)
        Load position at t = 0 [m].
    phases : sequence
        TautPhase, SlackPhase, TautPhase, ...: every taut phase but the last ends in a
        ``release``, the last at a ``goal``; every slack phase ends in a ``catch``.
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
    t_wall = _time.perf_counter()
    vehicle = _check_vehicle(vehicle)
    k, release_continuity, jet_in = _check_orders(order, release_continuity, start_derivatives, DIM)
    x0 = _vec("start", start)
    specs = _check_phases(phases)
    obstacles = check_obstacles(obstacles)
    load_radius = _positive("load_radius", load_radius, strict=False)
    quad_radius = _positive("quad_radius", quad_radius, strict=False)
    for o in obstacles:
        if isinstance(o, Window) and not o.opening > 2.0 * load_radius:
            raise TrajectoryError(
                f"the window opening top - bottom = {o.opening:.6g} m is not wider than the load (diameter "
                f"2 load_radius = {2 * load_radius:.6g} m): the load cannot pass the window constraint.")
    ml, g = vehicle.load_mass, vehicle.gravity
    pos_in = x0
    t0 = 0.0
    solved: list[_Phase] = []
    events: list[PlanEvent] = []
    release_state = None   # (x_L, v_L, x_Q jet) after a release
    for i, spec in enumerate(specs):
        where = f"phases[{i}] ({'taut' if i % 2 == 0 else 'slack'})"
        if isinstance(spec, TautPhase):
            ph, xl_end, b_end = _solve_taut(spec, pos_in, jet_in, k, t0, g, where)
            solved.append(ph)
            if xl_end is None:
                break
            t1 = ph.t_end
            # Slack-phase x_Q jet at t_1^+ to order k - 1: position and velocity are those of
            # x_L - l b/|b| (the limit at t_1^-); from the acceleration on, the thrust-vector jet F
            # is continuous (attitude and body rate are states), not x_Q's: x_Q^(j) jumps by
            # (m_L/m_Q) x_L^(j)(t_1) for j >= 3 as the cable force -T p and its rate vanish.
            xq_end = _ph.release_slack_jet(xl_end, b_end, vehicle)                     # (k, 2)
            fl1 = _taut_flag(ph, np.array([ph.duration]), vehicle, np.array([t1]))
            x_taut = fl1.state[0]
            xs_rel = _model.taut_to_slack(x_taut, vehicle)
            events.append(PlanEvent(t1, SLACK, xs_rel.copy(), xs_rel.copy()))
            release_state = (xl_end[0].copy(), xl_end[1].copy(), xq_end)
            t0 = t1
        else:
            c = spec.catch
            ph, xl2, vl2, xq_end, end = _solve_slack(spec, release_state, k, vehicle, t0, release_continuity, where)
            solved.append(ph)
            t2 = ph.t_end
            # pre-impact state and thrust-vector jet at t_2^-
            F = _ph.quad_force_jet(xq_end, vehicle)                                    # (k - 2, 2)
            phi_q = jets.atan2(-F[None, :2, 0], F[None, :2, 1])[0]
            pre = np.empty(_model.N_XS)
            pre[[_model.S_XL, _model.S_ZL]] = xl2
            pre[[_model.S_XQ, _model.S_ZQ]] = xq_end[0]
            pre[_model.S_PHI_Q] = phi_q[0]
            pre[[_model.S_VXL, _model.S_VZL]] = vl2
            pre[[_model.S_VXQ, _model.S_VZQ]] = xq_end[1]
            pre[_model.S_DPHI_Q] = phi_q[1]
            x_jet, ev = _catch(where, c, pre, t2, xl2, F, end, k, vehicle, _model,
                               [_model.S_VXL, _model.S_VZL], [_model.S_VXQ, _model.S_VZQ])
            events.append(ev)
            pos_in = xl2
            jet_in = x_jet[1:k]
            t0 = t2
    plan = HybridPlan(vehicle, tuple(solved), tuple(events), k, None, float("nan"), obstacles,
                      load_radius, quad_radius)
    if tension_margin is None:
        tension_margin = TENSION_MARGIN_FRACTION * ml * g
    report = feasibility(plan, tension_margin=tension_margin, switch_window=switch_window,
                         slack_margin=slack_margin, limits=limits, check_dt=check_dt, max_tilt=max_tilt)
    elapsed = _time.perf_counter() - t_wall
    plan = HybridPlan(vehicle, plan.phases, plan.events, k, report, elapsed, obstacles, load_radius, quad_radius)
    if check and not report.ok:
        msgs = "; ".join(f"{c.name}: {c.detail}" for c in report.failed())
        raise TrajectoryError(f"the hybrid plan violates {len(report.failed())} constraint(s): {msgs}.")
    return plan


# ------------------------------------------------------------------------------- feasibility

def _grid(plan: HybridPlan, dt: float) -> np.ndarray:
    n = max(2, int(np.ceil(plan.duration / dt)) + 1)
    extra = [e.t for e in plan.events]
    for ph in plan.phases:
        extra += (ph.t_start + ph.traj.knots).tolist()
    return np.unique(np.concatenate([np.linspace(0.0, plan.duration, n), np.clip(extra, 0.0, plan.duration)]))


def feasibility(plan: HybridPlan, *, tension_margin: float | None = None, switch_window: float = SWITCH_WINDOW,
                slack_margin: float = SLACK_MARGIN, limits: InputLimits | None = None,
                check_dt: float = CHECK_DT, max_tilt: float | None = MAX_TILT) -> FeasibilityReport:
    """Check a plan on a dense grid: tension, slack cable length, inputs, obstacles, impacts.

    Checks (each a :class:`PlanCheck`):

    * ``tension margin``: T >= tension_margin in taut phases at least ``switch_window`` from
      every switch;
    * ``tension positive``: T > 0 everywhere in the taut phases except at the release instants;
      before a release this is |b| = T / (m_L (t_1 - t)) > 0;
    * ``cable slack``: |x_Q - x_L| - l <= GAP_TOL in every slack phase and <= -slack_margin
      away from its ends (the cable can only shorten while slack);
    * ``slack thrust``: the thrust a slack phase needs stays within ``limits.thrust_max`` (a slack
      phase too short for the ballistic arc to leave the sphere and return fails here);
    * ``thrust min`` / ``thrust max`` / ``moment max`` against ``limits`` (default
      0 < f <= THRUST_TO_WEIGHT (m_Q + m_L) g);
    * ``tilt max``: |phi_Q| <= ``max_tilt`` [rad] (None: no check): a flip is a valid flat
      trajectory of the planar model but not a flight plan (and in 3D the yaw construction is
      singular with the thrust axis horizontal);
    * ``<obstacle> <body>``: clearance >= 0 for the load, the quadrotor and the taut cable.
    """
    v = plan.vehicle
    check_dt = _positive("check_dt", check_dt)
    switch_window = _positive("switch_window", switch_window, strict=False)
    slack_margin = _positive("slack_margin", slack_margin, strict=False)
    if tension_margin is None:
        tension_margin = TENSION_MARGIN_FRACTION * v.load_mass * v.gravity
    tension_margin = _positive("tension_margin", tension_margin, strict=False)
    if limits is None:
        limits = InputLimits(thrust_max=THRUST_TO_WEIGHT * v.total_mass * v.gravity)
    if not isinstance(limits, InputLimits):
        raise ConfigError(f"`limits` must be an InputLimits, got {type(limits).__name__}.")
    t = _grid(plan, check_dt)
    smp = plan.sample(t)
    taut = smp.mode == TAUT
    checks: list[PlanCheck] = []

    def add(name, values, threshold, unit, *, upper: bool, times, detail, strict: bool = False):
        values = np.asarray(values, dtype=float)
        if values.size == 0:
            return
        j = int(np.argmax(values) if upper else np.argmin(values))
        val = float(values[j])
        if strict:
            ok = val < threshold if upper else val > threshold
        else:
            ok = val <= threshold if upper else val >= threshold
        checks.append(PlanCheck(name, bool(ok), val, float(threshold), unit, float(times[j]),
                                detail.format(val=val, thr=threshold, t=float(times[j])), upper))

    sw = plan.switch_times
    dist = np.min(np.abs(t[:, None] - sw[None, :]), axis=1) if sw.size else np.full(t.size, np.inf)
    far = taut & (dist >= switch_window)
    add("tension margin", smp.tension[far], tension_margin, "N", upper=False, times=t[far],
        detail="min tension {val:.4g} N < margin {thr:.4g} N at t = {t:.4f} s (outside the switching windows)")
    releases = np.array([e.t for e in plan.events if e.kind == SLACK])
    at_release = np.isin(t, releases)
    pos = taut & ~at_release
    # Before a release T ~ m_L |b| (t_1 - t): test T / (t_1 - t) > 0, which does not vanish at t_1.
    scaled = smp.tension.copy()
    for ph in plan.phases:
        if ph.kind == TAUT and ph.release_b is not None:
            near = pos & (t >= ph.t_start) & (t < ph.t_end)
            scaled[near] = smp.tension[near] / (ph.t_end - t[near])
    add("tension positive", scaled[pos], 0.0, "N or N/s", upper=False, times=t[pos], strict=True,
        detail="tension (or its release slope T/(t_1 - t)) {val:.4g} <= 0 at t = {t:.4f} s: the cable would go "
               "slack outside the planned slack phases")
    # slack: the cable can only be shorter than l
    gap_all = np.linalg.norm(smp.x_L - smp.x_Q, axis=-1) - v.cable_length
    for ph in plan.phases:
        if ph.kind != SLACK:
            continue
        inside = (t > ph.t_start) & (t < ph.t_end)
        d = min(switch_window, ph.duration / 4.0)
        core = inside & (t >= ph.t_start + d) & (t <= ph.t_end - d)
        add("cable slack", gap_all[inside], GAP_TOL, "m", upper=True, times=t[inside],
            detail=f"slack phase [{ph.t_start:.4g}, {ph.t_end:.4g}] s: " + "|x_Q - x_L| exceeds l by {val:.4g} m at "
                   "t = {t:.4f} s: the cable would have to stretch (the slack phase is too short, or the catch too "
                   "far, for the ballistic arc to stay inside the sphere |x_L - x_Q| < l)")
        if np.isfinite(limits.thrust_max):
            add("slack thrust", smp.thrust[inside], limits.thrust_max, "N", upper=True, times=t[inside],
                detail=f"slack phase [{ph.t_start:.4g}, {ph.t_end:.4g}] s: " + "thrust {val:.4g} N > {thr:.4g} N at "
                       "t = {t:.4f} s: the slack phase is too short (or the catch too far) for the ballistic arc to "
                       "leave the sphere |x_L - x_Q| < l and return to it with finite thrust; lengthen it")
        add("cable slack margin", gap_all[core], -slack_margin, "m", upper=True, times=t[core],
            detail=f"slack phase [{ph.t_start:.4g}, {ph.t_end:.4g}] s: " + "|x_Q - x_L| - l = {val:.4g} m > -{thr:.4g} "
                   "at t = {t:.4f} s: the cable nearly tightens early")
    add("thrust min", smp.thrust, limits.thrust_min, "N", upper=False, times=t, strict=limits.thrust_min == 0.0,
        detail="thrust {val:.4g} N below {thr:.4g} N at t = {t:.4f} s")
    if np.isfinite(limits.thrust_max):
        add("thrust max", smp.thrust, limits.thrust_max, "N", upper=True, times=t,
            detail="thrust {val:.4g} N above the limit {thr:.4g} N at t = {t:.4f} s")
    if np.isfinite(limits.moment_max):
        add("moment max", np.abs(smp.moment_size), limits.moment_max, "N m", upper=True, times=t,
            detail="|moment| {val:.4g} N m above the limit {thr:.4g} N m at t = {t:.4f} s")
    if max_tilt is not None:
        max_tilt = _positive("max_tilt", max_tilt)
        add("tilt max", smp.tilt, max_tilt, "rad", upper=True, times=t,
            detail="tilt of the thrust axis from vertical {val:.4g} rad above {thr:.4g} rad at t = {t:.4f} s (the "
                   "quadrotor would flip; in 3D the yaw construction is singular at 90 deg)")
    for o in plan.obstacles:
        cl = clearances(o, smp.x_L, smp.x_Q, taut, plan.load_radius, plan.quad_radius)
        desc = str(o.as_dict()).replace("{", "{{").replace("}", "}}")
        for body, vals in cl.items():
            finite = np.isfinite(vals)
            add(f"{o.name} {body}", vals[finite], 0.0, "m", upper=False, times=t[finite],
                detail=f"{o.name} {desc}: {body} " + "clearance {val:.4g} m < 0 at t = {t:.4f} s")
    catches = [e for e in plan.events if e.kind == TAUT]
    min_t = float(smp.tension[far].min()) if np.any(far) else float("nan")
    return FeasibilityReport(
        checks=tuple(checks), ok=all(c.ok for c in checks), slack_intervals=tuple(plan.slack_intervals()),
        min_tension=min_t, thrust_range=(float(smp.thrust.min()), float(smp.thrust.max())),
        moment_range=(float(smp.moment_size.min()), float(smp.moment_size.max())),
        impact_speeds=tuple(e.impact_speed for e in catches), impulses=tuple(e.impulse for e in catches),
        energy_lost=tuple(e.energy_lost for e in catches), grid_dt=check_dt)


# ------------------------------------------------------------------------------- simulation

def simulate_plan(plan: HybridPlan, dt: float = 1e-3, *, restitution: float = 0.0):
    """Fly the plan's feedforward inputs open loop through the hybrid model.

    Uses :func:`slung_ctrl.models.hybrid.simulate_hybrid` (RK4 on a uniform grid of step ``dt``
    with the taut -> slack and slack -> taut events located by Brent's method), starting from
    the plan's initial taut state. Returns the HybridTrajectory.
    """
    from ..models.hybrid import simulate_hybrid

    dt = _positive("dt", dt)
    n = max(1, int(np.ceil(plan.duration / dt - 1e-9)))    # the step never exceeds dt
    t_grid = np.linspace(0.0, plan.duration, n + 1)
    return simulate_hybrid(plan.vehicle, plan.initial_state(), plan.input_function(t_grid), t_grid,
                           restitution=restitution)


def compare_simulation(plan: HybridPlan, sim) -> dict:
    """Plan-versus-simulation figures of merit for a HybridTrajectory on its own grid.

    Returns a dict with the largest load / quadrotor position deviations before the first
    planned impact and after it [m], the planned and simulated slack intervals and their
    largest endpoint difference [s], momentum conservation at every simulated impact [N s],
    and the obstacle clearances along the simulated path [m].
    """
    v = plan.vehicle
    smp = plan.sample(sim.t)
    xl = sim.xs[:, [_model.S_XL, _model.S_ZL]]
    xq = sim.xs[:, [_model.S_XQ, _model.S_ZQ]]
    dl = np.linalg.norm(xl - smp.x_L, axis=-1)
    dq = np.linalg.norm(xq - smp.x_Q, axis=-1)
    catches = [e.t for e in plan.events if e.kind == TAUT]
    t_imp = catches[0] if catches else np.inf
    before = sim.t < t_imp
    sim_iv = sim.slack_intervals()
    plan_iv = plan.slack_intervals()
    if len(sim_iv) == len(plan_iv) and sim_iv:
        iv_err = float(np.max(np.abs(np.array(sim_iv) - np.array(plan_iv))))
    else:
        iv_err = float("inf")
    mom = []
    for ev in sim.events:
        if ev.kind != TAUT:
            continue
        b = ev.state_before
        a = _model.taut_to_slack(ev.state_after, v) if ev.state_after.size == _model.N_X else ev.state_after
        pb = v.load_mass * b[[_model.S_VXL, _model.S_VZL]] + v.quad_mass * b[[_model.S_VXQ, _model.S_VZQ]]
        pa = v.load_mass * a[[_model.S_VXL, _model.S_VZL]] + v.quad_mass * a[[_model.S_VXQ, _model.S_VZQ]]
        mom.append(float(np.max(np.abs(pb - pa))))
    taut = sim.mode == TAUT
    clear = {}
    for o in plan.obstacles:
        for body, vals in clearances(o, xl, xq, taut, plan.load_radius, plan.quad_radius).items():
            finite = vals[np.isfinite(vals)]
            clear[f"{o.name} {body}"] = float(finite.min()) if finite.size else float("inf")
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
        "sim_events": [(float(e.t), e.kind) for e in sim.events],
    }
