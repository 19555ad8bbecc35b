"""Exception types of slung-ctrl.

Errors are raised at API boundaries for bad input; expected numerical outcomes
(divergence, slack cable, infeasible certificate) are returned as status values. So is a
solver that fails: a certificate whose solve fails or whose re-check fails is returned with
status ``"inconclusive"`` (never a pass), and a trajectory QP that is not solved to optimality
raises :class:`TrajectoryError`; there is no separate solver exception.

:class:`ConfigError` is for values of a configuration or a parameter record (a user's input);
:class:`ShapeError` is for arrays of the wrong shape passed by code (a programming error).
"""

from __future__ import annotations


class ConfigError(ValueError):
    """An argument, parameter or configuration value is malformed or out of range."""


class ShapeError(ValueError):
    """An array argument has the wrong shape, or batch shapes that do not broadcast: a programming
    error of the caller (a malformed configuration value is a :class:`ConfigError`)."""


class TrajectoryError(ValueError):
    """A trajectory problem is ill-posed or infeasible (shapes, durations, constraints)."""


class FlatnessError(ValueError):
    """A flat output cannot be mapped to a state: the cable tension would be <= 0 (or below a
    requested minimum), the thrust would be zero, or the 3D yaw construction is singular (b3
    parallel to the heading)."""
