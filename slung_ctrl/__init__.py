"""slung-ctrl: design and verification of a quadrotor with a cable-suspended load.

Implements and checks Sreenath, Michael & Kumar, "Trajectory Generation and Control of
a Quadrotor with a Cable-Suspended Load - A Differentially-Flat Hybrid System" (ICRA 2013),
with the paper's errata corrected (see analysis/ERRATA.md).
"""

from __future__ import annotations

from .errors import ConfigError, FlatnessError, ShapeError, TrajectoryError
from .params import HUMMINGBIRD, Gains, Vehicle

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "FlatnessError",
    "Gains",
    "HUMMINGBIRD",
    "ShapeError",
    "TrajectoryError",
    "Vehicle",
    "__version__",
]
