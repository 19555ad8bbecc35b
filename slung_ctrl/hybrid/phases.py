"""Phase specifications of a hybrid plan (paper Sec. III, Definition 1): what the user asks for.

A plan alternates taut and slack phases. A taut phase names the load's via points and ends in a
:class:`Release` (guard S_1: xddot_L(t_1) = -g e3 with a chosen jerk) or, last, at a goal; a slack
phase names the quadrotor's via points and ends in a :class:`Catch` (guard S_2: where and how fast
the cable tightens). The planar specs work in (x, z), the 3D ones (``...3D``) in (x, y, z); the
3D taut, slack and release specs are the planar classes with ``DIM = 3``. Every spec is a frozen
dataclass checked at construction; the validators below are shared with the planner.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..errors import ConfigError, ShapeError, TrajectoryError

__all__ = ["Release", "Catch", "TautPhase", "SlackPhase", "InputLimits", "Release3D", "Catch3D", "TautPhase3D",
           "SlackPhase3D", "TAUT", "SLACK", "as_vector", "as_points", "as_durations", "positive"]

TAUT, SLACK = "taut", "slack"
#: [m/s^3] smallest accepted release jerk |x_L^(3)(t_1)|: it sets p(t_1) and the slackening rate.
MIN_RELEASE_JERK = 1e-3
#: [-] |p . pdot| / max(1, |pdot|) above which a catch's cable rate is not perpendicular to p.
PERP_TOL = 1e-9


# ------------------------------------------------------------------------------- validators

_AXES = {2: ("a pair of numbers (x, z)", "a finite pair (x, z)"), 3: ("a 3-vector (x, y, z)", "a finite 3-vector (x, y, z)")}


def as_vector(name: str, value: object, *, allow_none: bool = False, dim: int = 2) -> np.ndarray | None:
    """A read-only (dim,) position-like vector; ConfigError naming ``name`` otherwise.

    Parameters
    ----------
    name : str
        Name of the argument or field, for the message (``"release.position"``).
    value : object
        The given vector.
    allow_none : bool, optional
        Accept ``None`` (an optional field) and return it.
    dim : int, optional
        2 (x, z) or 3 (x, y, z).

    Returns
    -------
    np.ndarray or None
        A new read-only float array ``(dim,)`` [the unit of the field], or ``None``.

    Raises
    ------
    ConfigError
        ``value`` is not a finite vector of length ``dim``.
    """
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


def as_points(name: str, value: object, *, dim: int = 2) -> np.ndarray:
    """A read-only (N, dim) array of points (one point may be given flat); ConfigError otherwise.

    Parameters
    ----------
    name : str
        Name of the argument or field, for the message (``"taut.via"``).
    value : object
        ``None``, an empty sequence, one point ``(dim,)`` or points ``(N, dim)`` [m].
    dim : int, optional
        2 (x, z) or 3 (x, y, z).

    Returns
    -------
    np.ndarray
        Read-only float array ``(N, dim)``; ``(0, dim)`` for ``None`` or empty.

    Raises
    ------
    ConfigError
        ``value`` is not numeric, or not a finite ``(N, dim)`` array.
    """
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
        raise ShapeError(f"`{name}` must be a finite (N, {dim}) array of points, got shape {v.shape}.")
    v.setflags(write=False)
    return v


def as_durations(name: str, value: object) -> np.ndarray:
    """A read-only non-empty (N,) array of finite durations > 0 [s]; TrajectoryError otherwise.

    Parameters
    ----------
    name : str
        Name of the argument or field, for the message (``"taut.durations"``).
    value : object
        One duration or a sequence of them [s].

    Returns
    -------
    np.ndarray
        Read-only float array ``(N,)``, N >= 1.

    Raises
    ------
    ConfigError
        ``value`` is not numeric.
    TrajectoryError
        ``value`` is empty, not 1-D, or holds a non-finite or non-positive duration.
    """
    try:
        v = np.atleast_1d(np.array(value, dtype=float))
    except (TypeError, ValueError):
        raise ConfigError(f"`{name}` must be positive durations in s, got {value!r}.") from None
    if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)) or not np.all(v > 0.0):
        raise TrajectoryError(f"`{name}` must be a non-empty list of finite durations > 0 s, got {value!r}.")
    v.setflags(write=False)
    return v


def positive(name: str, value: object, *, strict: bool = True) -> float:
    """``value`` as a finite float > 0 (``strict``) or >= 0; ConfigError naming ``name`` otherwise.

    Parameters
    ----------
    name : str
        Name of the argument, for the message.
    value : object
        The given number.
    strict : bool, optional
        Require > 0 (default) rather than >= 0.

    Returns
    -------
    float
        ``value`` as a float.

    Raises
    ------
    ConfigError
        ``value`` is not a number, not finite, or breaks the sign requirement.
    """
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

    DIM: ClassVar[int] = 2             # (x, z); the 3D spec subclasses with 3

    position: np.ndarray
    velocity: np.ndarray
    jerk: np.ndarray
    snap: np.ndarray | None = None
    crackle: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("position", "velocity", "jerk"):
            object.__setattr__(self, name, as_vector(f"release.{name}", getattr(self, name), dim=self.DIM))
        for name in ("snap", "crackle"):
            object.__setattr__(self, name, as_vector(f"release.{name}", getattr(self, name), allow_none=True,
                                                dim=self.DIM))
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
    tension_rates : (j,) array, optional
        T^(k) [N/s^k] after the catch for the orders beyond those the thrust-vector jet F
        fixes (default 0), as in :func:`.jets.catch_jet`.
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
        _check_catch_common(self, 2)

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

    DIM: ClassVar[int] = 2
    RELEASE_TYPE: ClassVar[type] = Release

    durations: np.ndarray
    via: np.ndarray | None = None
    release: Release | None = None
    goal: np.ndarray | None = None
    goal_derivatives: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "durations", as_durations("taut.durations", self.durations))
        object.__setattr__(self, "via", as_points("taut.via", self.via, dim=self.DIM))
        object.__setattr__(self, "goal", as_vector("taut.goal", self.goal, allow_none=True, dim=self.DIM))
        if self.via.shape[0] != self.durations.size - 1:
            raise TrajectoryError(f"a taut phase with {self.durations.size} segment durations needs "
                                  f"{self.durations.size - 1} via points, got {self.via.shape[0]}.")
        if self.release is not None and not (isinstance(self.release, self.RELEASE_TYPE)
                                             and self.release.DIM == self.DIM):
            raise ConfigError(f"`taut.release` must be a {self.RELEASE_TYPE.__name__}, got {type(self.release).__name__}.")
        if (self.release is None) == (self.goal is None):
            raise TrajectoryError("a taut phase must end either in a `release` (a slack phase follows) or at a "
                                  f"`goal` (the last phase), got release={self.release!r}, goal={self.goal!r}.")

    @property
    def duration(self) -> float:
        """Total duration of the phase, the sum of ``durations`` [s]."""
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

    DIM: ClassVar[int] = 2
    CATCH_TYPE: ClassVar[type] = Catch

    durations: np.ndarray
    catch: Catch
    via: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "durations", as_durations("slack.durations", self.durations))
        object.__setattr__(self, "via", as_points("slack.via", self.via, dim=self.DIM))
        if not isinstance(self.catch, self.CATCH_TYPE):
            raise ConfigError(f"`slack.catch` must be a {self.CATCH_TYPE.__name__}, got {type(self.catch).__name__}.")
        if self.via.shape[0] != self.durations.size - 1:
            raise TrajectoryError(f"a slack phase with {self.durations.size} segment durations needs "
                                  f"{self.durations.size - 1} via points, got {self.via.shape[0]}.")

    @property
    def duration(self) -> float:
        """Total duration of the phase, the sum of ``durations`` [s]."""
        return float(self.durations.sum())


@dataclass(frozen=True, slots=True, kw_only=True)
class InputLimits:
    """Actuator limits checked by the feasibility report: thrust in [thrust_min, thrust_max] [N],
    |M| <= moment_max [N m]; +inf for no limit.

    Parameters
    ----------
    thrust_min : float, optional
        Smallest thrust f [N], >= 0 (default 0).
    thrust_max : float, optional
        Largest thrust f [N], > ``thrust_min`` (default inf).
    moment_max : float, optional
        Largest moment |M| [N m] (in 3D the 2-norm), >= 0 (default inf).
    """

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



# ------------------------------------------------------------------------------- phase specs

@dataclass(frozen=True, slots=True, kw_only=True)
class Release3D(Release):
    """End of a taut phase on S_1 (tension zero): the load's jet at t_1 (as :class:`Release`).

    Parameters
    ----------
    position, velocity : (3,)
        x_L(t_1) [m], xdot_L(t_1) [m/s]: they fix the ballistic arc.
    jerk : (3,)
        x_L^(3)(t_1) [m/s^3], |jerk| >= MIN_RELEASE_JERK: p(t_1) = jerk/|jerk|, T ~ m_L |jerk| (t_1 - t).
    snap, crackle : (3,), optional
        x_L^(4), x_L^(5) at t_1; None leaves them free. The acceleration is fixed by S_1: -g e3.
    """

    DIM = 3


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
        T^(j) after the catch beyond the orders F fixes (default 0), as :func:`.jets.catch_jet`.
    """

    direction: np.ndarray
    separation_rate: float
    cable_rate: np.ndarray = (0.0, 0.0, 0.0)
    quad_derivatives: np.ndarray | None = None
    tension_rates: np.ndarray | None = None

    def __post_init__(self) -> None:
        d = as_vector("catch.direction", self.direction, dim=3)
        nd = float(np.linalg.norm(d))
        if not nd > 1e-12:
            raise ConfigError(f"`catch.direction` must be a nonzero 3-vector, got {d.tolist()!r}.")
        d = d / nd
        d.setflags(write=False)
        object.__setattr__(self, "direction", d)
        _check_catch_common(self, 3)
        w = as_vector("catch.cable_rate", self.cable_rate, dim=3)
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
    """A taut phase: the load (flat output x_L) through via points (as :class:`TautPhase`).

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

    DIM = 3
    RELEASE_TYPE = Release3D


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

    DIM = 3
    CATCH_TYPE = Catch3D
