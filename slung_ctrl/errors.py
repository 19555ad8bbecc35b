"""Exception types of slung-ctrl.

Errors are raised at API boundaries for bad input; expected numerical outcomes
(divergence, slack cable, infeasible certificate) are returned as status values.
"""

from __future__ import annotations


class ConfigError(ValueError):
    """An argument, parameter or configuration value is malformed or out of range."""


class TrajectoryError(ValueError):
    """A trajectory problem is ill-posed or infeasible (shapes, durations, constraints)."""


class FlatnessError(ValueError):
    """A flat output cannot be mapped to a state: the cable tension would be <= 0 (or below a
    requested minimum), the thrust would be zero, or the 3D yaw construction is singular (b3
    parallel to the heading)."""


class SolverError(RuntimeError):
    """A numerical solver failed in a way the caller cannot treat as a status."""
