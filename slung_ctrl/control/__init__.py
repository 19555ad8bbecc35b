"""Controllers: the paper's three-tier planar cascade (Sec. IV, Fig. 2) and its 3D lift
(SO(3) attitude, S^2 cable direction; reduces to the planar tiers in the plane)."""

from . import cascade, spatial
from .cascade import (ActuatorLimits, Cascade, ControlDiagnostics, Feedforward, control, load_attitude_tier,
                      load_position_tier, nominal, quad_attitude_tier)
from .spatial import Feedforward3D, control3d

__all__ = ["cascade", "spatial", "ActuatorLimits", "Cascade", "ControlDiagnostics", "Feedforward", "Feedforward3D",
           "control", "control3d", "load_attitude_tier", "load_position_tier", "nominal", "quad_attitude_tier"]
