"""Planar obstacles for the hybrid planner: a window in a wall, a ceiling, boxes, the ground.

Every obstacle is a closed region of the (x, z) plane with an exact signed distance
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

__all__ = ["Window", "Ceiling", "Box", "Ground", "rectangle_distance", "check_obstacles"]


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
        x1 = self.wall_x + self.thickness
        lower = rectangle_distance(points, self.wall_x, x1, -np.inf, self.bottom)
        upper = rectangle_distance(points, self.wall_x, x1, self.top, np.inf)
        return np.minimum(lower, upper)

    def as_dict(self) -> dict:
        return {"wall_x": self.wall_x, "bottom": self.bottom, "top": self.top, "thickness": self.thickness}


@dataclass(frozen=True, slots=True, kw_only=True)
class Ceiling:
    """The half-plane z >= height [m]."""

    height: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "height", _finite("ceiling.height", self.height))

    name = "ceiling"

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        return self.height - np.asarray(points, dtype=float)[..., 1]

    def as_dict(self) -> dict:
        return {"height": self.height}


@dataclass(frozen=True, slots=True, kw_only=True)
class Ground:
    """The half-plane z <= height [m] (the floor)."""

    height: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "height", _finite("ground.height", self.height))

    name = "ground"

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(points, dtype=float)[..., 1] - self.height

    def as_dict(self) -> dict:
        return {"height": self.height}


@dataclass(frozen=True, slots=True, kw_only=True)
class Box:
    """The rectangle [x_min, x_max] x [z_min, z_max] [m]; z_min may be -inf (standing on the ground)."""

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
        return rectangle_distance(points, self.x_min, self.x_max, self.z_min, self.z_max)

    def as_dict(self) -> dict:
        return {"x_min": self.x_min, "x_max": self.x_max, "z_min": self.z_min, "z_max": self.z_max}


OBSTACLE_TYPES = (Window, Ceiling, Ground, Box)
#: Points per cable chord for the taut-cable clearance check.
CHORD_POINTS = 17


def check_obstacles(obstacles: object, types: tuple = OBSTACLE_TYPES) -> tuple:
    """Validate a sequence of obstacles of the given ``types`` (default the planar Window,
    Ceiling, Ground, Box; the 3D planner passes its own); one obstacle alone is accepted too."""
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
    """
    out = {"load": obstacle.signed_distance(x_load) - load_radius,
           "quad": obstacle.signed_distance(x_quad) - quad_radius}
    s = np.linspace(0.0, 1.0, CHORD_POINTS)[:, None, None]
    chord = obstacle.signed_distance(x_quad[None] + s * (x_load - x_quad)[None]).min(axis=0)
    out["cable"] = np.where(taut, chord, np.inf)
    return out
