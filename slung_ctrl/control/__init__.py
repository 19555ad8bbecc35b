"""Controllers: the paper's three-tier planar cascade (Sec. IV, Fig. 2)."""

from . import cascade
from .cascade import (ActuatorLimits, Cascade, ControlDiagnostics, Feedforward, control, load_attitude_tier,
                      load_position_tier, nominal, quad_attitude_tier)

__all__ = ["cascade", "ActuatorLimits", "Cascade", "ControlDiagnostics", "Feedforward", "control",
           "load_attitude_tier", "load_position_tier", "nominal", "quad_attitude_tier"]
