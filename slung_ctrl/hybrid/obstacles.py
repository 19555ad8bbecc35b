"""Obstacles for the hybrid planner: a window in a wall, a ceiling, boxes, the ground.

Planar shapes (:class:`Window`, :class:`Ceiling`, :class:`Ground`, :class:`Box`) live in the
(x, z) plane, 3D ones (:class:`Window3D`, :class:`Ceiling3D`, :class:`Ground3D`) in (x, y, z);
the vertical axis is the last one in both. Every obstacle is a closed region with an exact signed distance
``signed_distance(points) -> (...)`` [m] (positive outside, negative inside), vectorised over a
leading batch shape. A body of radius r centred at c clears the obstacle when
``signed_distance(c) - r >= 0``; the cable (taut phases) is checked at points along its chord.
Axis-aligned rectangles use the standard exact distance
``|max(q, 0)| + min(max(q_x, q_z), 0)`` with q the per-axis excess over the half-widths.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

__all__ = ["Window", "Ceiling", "Box", "Ground", "Window3D", "Ceiling3D", "Ground3D", "rectangle_distance",
           "box_distance", "check_obstacles", "clearances", "OBSTACLE_TYPES", "OBSTACLE_TYPES_3D"]


def _finite(name: str, value: object, *, allow_inf: bool = False) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"`{name}` must be a number in m, got {value!r}.") from None
    if np.isnan(v) or (not allow_inf and not np.isfinite(v)):
        raise ConfigError(f"`{name}` must be a {'non-NaN' if allow_inf else 'finite'} number in m, got {value!r}.")
    return v


def rectangle_distance(points: np.ndarray, x_min: float, x_max: float, z_min: float, z_max: float) -> np.ndarray:
    """Signed distance [m] from points (..., 2) to the rectangle [x_min, x_max] x [z_min, z_max].

    Bounds may be infinite (half-strips); the distance is exact (Euclidean outside, minus the
    penetration depth inside).

    Parameters
    ----------
    points : array_like
        Points ``(..., 2)`` in (x, z) [m].
    x_min, x_max : float
        Horizontal bounds [m], ``x_min < x_max`` (may be -inf / +inf).
    z_min, z_max : float
        Vertical bounds [m], ``z_min < z_max`` (may be -inf / +inf).

    Returns
    -------
    np.ndarray
        Signed distance ``(...)`` [m], > 0 outside, < 0 inside.
    """
    P = np.asarray(points, dtype=float)
    with np.errstate(invalid="ignore"):
        qx = np.maximum(x_min - P[..., 0], P[..., 0] - x_max)
        qz = np.maximum(z_min - P[..., 1], P[..., 1] - z_max)
    outside = np.hypot(np.maximum(qx, 0.0), np.maximum(qz, 0.0))
    return outside + np.minimum(np.maximum(qx, qz), 0.0)


@dataclass(frozen=True, slots=True, kw_only=True)
class Window:
    """A wall x in [wall_x, wall_x + thickness] with an opening z in (bottom, top).

    Parameters
    ----------
    wall_x : float
        x of the wall's near face [m].
    bottom, top : float
        Lower and upper edge of the opening [m], bottom < top.
    thickness : float
        Wall thickness [m] (>= 0; 0 is a plane).
    """

    wall_x: float
    bottom: float
    top: float
    thickness: float = 0.05

    def __post_init__(self) -> None:
        for name in ("wall_x", "bottom", "top", "thickness"):
            object.__setattr__(self, name, _finite(f"window.{name}", getattr(self, name)))
        if not self.top > self.bottom:
            raise ConfigError(f"`window.top` must exceed `window.bottom` = {self.bottom!r} m, got {self.top!r} m.")
        if self.thickness < 0.0:
            raise ConfigError(f"`window.thickness` must be >= 0 m, got {self.thickness!r}.")

    name = "window"

    @property
    def opening(self) -> float:
        """top - bottom [m]."""
        return self.top - self.bottom

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance [m] to the wall: the nearer of the pieces below and above the opening.

        Parameters
        ----------
        points : array_like
            Points ``(..., 2)`` in (x, z) [m].

        Returns
        -------
        np.ndarray
            ``(...)`` [m], > 0 outside the wall (in the opening or beside the wall).
        """
        x1 = self.wall_x + self.thickness
        lower = rectangle_distance(points, self.wall_x, x1, -np.inf, self.bottom)
        upper = rectangle_distance(points, self.wall_x, x1, self.top, np.inf)
        return np.minimum(lower, upper)

    def as_dict(self) -> dict:
        """The window as JSON-ready data.

        Returns
        -------
        dict
            ``wall_x``, ``bottom``, ``top``, ``thickness`` [m].
        """
        return {"wall_x": self.wall_x, "bottom": self.bottom, "top": self.top, "thickness": self.thickness}


@dataclass(frozen=True, slots=True, kw_only=True)
class Ceiling:
    """The half-plane z >= height [m] (z: the last axis, so the 3D :class:`Ceiling3D` is this class).

    Parameters
    ----------
    height : float
        z of the ceiling [m].
    """

    height: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "height", _finite("ceiling.height", self.height))

    name = "ceiling"

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance ``height - z`` [m] (z the last coordinate).

        Parameters
        ----------
        points : array_like
            Points ``(..., d)`` [m].

        Returns
        -------
        np.ndarray
            ``(...)`` [m], > 0 below the ceiling.
        """
        return self.height - np.asarray(points, dtype=float)[..., -1]

    def as_dict(self) -> dict:
        """The ceiling as JSON-ready data.

        Returns
        -------
        dict
            ``height`` [m].
        """
        return {"height": self.height}


@dataclass(frozen=True, slots=True, kw_only=True)
class Ground:
    """The half-plane z <= height [m] (the floor; z: the last axis, as for :class:`Ceiling`).

    Parameters
    ----------
    height : float, optional
        z of the floor [m] (default 0).
    """

    height: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "height", _finite("ground.height", self.height))

    name = "ground"

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance ``z - height`` [m] (z the last coordinate).

        Parameters
        ----------
        points : array_like
            Points ``(..., d)`` [m].

        Returns
        -------
        np.ndarray
            ``(...)`` [m], > 0 above the floor.
        """
        return np.asarray(points, dtype=float)[..., -1] - self.height

    def as_dict(self) -> dict:
        """The floor as JSON-ready data.

        Returns
        -------
        dict
            ``height`` [m].
        """
        return {"height": self.height}


@dataclass(frozen=True, slots=True, kw_only=True)
class Box:
    """The rectangle [x_min, x_max] x [z_min, z_max] [m]; z_min may be -inf (standing on the ground).

    Parameters
    ----------
    x_min, x_max : float
        Horizontal extent [m], ``x_min < x_max``, finite.
    z_max : float
        Top [m], finite.
    z_min : float, optional
        Bottom [m], ``< z_max``; default -inf.
    """

    x_min: float
    x_max: float
    z_max: float
    z_min: float = -np.inf

    def __post_init__(self) -> None:
        for name in ("x_min", "x_max", "z_max"):
            object.__setattr__(self, name, _finite(f"box.{name}", getattr(self, name)))
        object.__setattr__(self, "z_min", _finite("box.z_min", self.z_min, allow_inf=True))
        if not (self.x_max > self.x_min and self.z_max > self.z_min):
            raise ConfigError(f"`box` must have x_max > x_min and z_max > z_min, got {self.as_dict()!r}.")

    name = "box"

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance [m] to the box (:func:`rectangle_distance`).

        Parameters
        ----------
        points : array_like
            Points ``(..., 2)`` in (x, z) [m].

        Returns
        -------
        np.ndarray
            ``(...)`` [m], > 0 outside.
        """
        return rectangle_distance(points, self.x_min, self.x_max, self.z_min, self.z_max)

    def as_dict(self) -> dict:
        """The box as JSON-ready data.

        Returns
        -------
        dict
            ``x_min``, ``x_max``, ``z_min``, ``z_max`` [m] (``z_min`` may be -inf).
        """
        return {"x_min": self.x_min, "x_max": self.x_max, "z_min": self.z_min, "z_max": self.z_max}


# ------------------------------------------------------------------------------- 3D shapes

def box_distance(points: np.ndarray, lo, hi) -> np.ndarray:
    """Signed distance [m] from points (..., d) to the box prod_i [lo_i, hi_i] (bounds may be inf).

    Exact: Euclidean outside, minus the penetration depth inside; the d-dimensional form of
    :func:`rectangle_distance`.

    Parameters
    ----------
    points : array_like
        Points ``(..., d)`` [m].
    lo, hi : array_like
        Lower and upper bounds per axis ``(d,)`` [m], ``lo < hi`` (may be -inf / +inf).

    Returns
    -------
    np.ndarray
        Signed distance ``(...)`` [m], > 0 outside, < 0 inside.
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
        """Wall-frame coordinates (s, u, z) of points (..., 3): s along n, u along the wall.

        Parameters
        ----------
        points : array_like
            Points ``(..., 3)`` in (x, y, z) [m].

        Returns
        -------
        np.ndarray
            ``(..., 3)`` [m]: (x - o) . n, (x - o) . u and z.
        """
        P = np.asarray(points, dtype=float)
        d = P[..., :2] - np.asarray(self.origin)
        c, s = np.cos(self.normal_angle), np.sin(self.normal_angle)
        return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1], P[..., 2]], axis=-1)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """[m] to the wall: the union of four slab pieces around the opening (below, above, left, right).

        Parameters
        ----------
        points : array_like
            Points ``(..., 3)`` in (x, y, z) [m].

        Returns
        -------
        np.ndarray
            ``(...)`` [m], > 0 outside the wall.
        """
        W = self.to_wall(points)
        th, inf = self.thickness, np.inf
        pieces = [((0.0, -inf, -inf), (th, inf, self.bottom)), ((0.0, -inf, self.top), (th, inf, inf)),
                  ((0.0, -inf, -inf), (th, self.left, inf)), ((0.0, self.right, -inf), (th, inf, inf))]
        return np.min(np.stack([box_distance(W, lo, hi) for lo, hi in pieces]), axis=0)

    def as_dict(self) -> dict:
        """The window as JSON-ready data.

        Returns
        -------
        dict
            ``origin`` [x_0, y_0], ``normal_angle`` [rad], ``left``, ``right``, ``bottom``, ``top``,
            ``thickness`` [m].
        """
        return {"origin": list(self.origin), "normal_angle": self.normal_angle, "left": self.left,
                "right": self.right, "bottom": self.bottom, "top": self.top, "thickness": self.thickness}



@dataclass(frozen=True, slots=True, kw_only=True)
class Ceiling3D(Ceiling):
    """The half-space z >= height [m].

    Parameters
    ----------
    height : float
        z of the ceiling [m].
    """


@dataclass(frozen=True, slots=True, kw_only=True)
class Ground3D(Ground):
    """The half-space z <= height [m] (the floor).

    Parameters
    ----------
    height : float, optional
        z of the floor [m] (default 0).
    """


OBSTACLE_TYPES = (Window, Ceiling, Ground, Box)
OBSTACLE_TYPES_3D = (Window3D, Ceiling3D, Ground3D)
#: Points per cable chord for the taut-cable clearance check.
CHORD_POINTS = 17


def check_obstacles(obstacles: object, types: tuple = OBSTACLE_TYPES) -> tuple:
    """Validate a sequence of obstacles of the given ``types`` (default the planar Window,
    Ceiling, Ground, Box; the 3D planner passes its own); one obstacle alone is accepted too.

    Parameters
    ----------
    obstacles : object
        None, one obstacle, or a sequence of them.
    types : tuple of type, optional
        The accepted obstacle classes.

    Returns
    -------
    tuple
        The obstacles (empty for None).

    Raises
    ------
    ConfigError
        ``obstacles`` is not a sequence, or an entry is not of one of ``types``.
    """
    names = "/".join(t.__name__ for t in types)
    if obstacles is None:
        return ()
    if isinstance(obstacles, types):
        obstacles = (obstacles,)
    try:
        obs = tuple(obstacles)  # type: ignore[arg-type]
    except TypeError:
        raise ConfigError(f"`obstacles` must be a sequence of {names}, got {obstacles!r}.") from None
    for o in obs:
        if not isinstance(o, types):
            raise ConfigError(f"`obstacles` entries must be one of {names}, got {o!r}.")
    return obs


def clearances(obstacle, x_load: np.ndarray, x_quad: np.ndarray, taut: np.ndarray, load_radius: float,
               quad_radius: float) -> dict[str, np.ndarray]:
    """Clearance [m] of the load disk, the quadrotor disk and the taut cable chord, per sample.

    The chord is checked only where ``taut`` is set (a slack cable has no known shape); elsewhere
    its clearance is +inf. Negative values are penetrations.

    Parameters
    ----------
    obstacle : Window, Ceiling, Ground, Box, Window3D, Ceiling3D or Ground3D
        Anything with ``signed_distance(points) -> (...)``.
    x_load, x_quad : np.ndarray
        Load and quadrotor positions ``(M, d)`` [m].
    taut : np.ndarray of bool
        ``(M,)``, where the cable is taut.
    load_radius, quad_radius : float
        Radii of the load and quadrotor bodies [m].

    Returns
    -------
    dict of str to np.ndarray
        ``"load"``, ``"quad"`` and ``"cable"`` (the smallest signed distance over
        ``CHORD_POINTS`` points along the chord; +inf where slack), each ``(M,)`` [m].
    """
    out = {"load": obstacle.signed_distance(x_load) - load_radius,
           "quad": obstacle.signed_distance(x_quad) - quad_radius}
    s = np.linspace(0.0, 1.0, CHORD_POINTS)[:, None, None]
    chord = obstacle.signed_distance(x_quad[None] + s * (x_load - x_quad)[None]).min(axis=0)
    out["cable"] = np.where(taut, chord, np.inf)
    return out
