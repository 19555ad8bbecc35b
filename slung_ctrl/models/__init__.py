"""Dynamic models: planar (paper Sec. II-C) and 3D (Sec. II-A/B), taut and slack cable."""

from . import hybrid, planar, spatial

__all__ = ["hybrid", "planar", "spatial"]
