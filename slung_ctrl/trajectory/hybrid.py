"""Deprecated: moved to :mod:`slung_ctrl.hybrid.planar` (issue 14); this alias goes in the next release."""

from ..deprecation import moved

__getattr__ = moved(__name__,
                    "slung_ctrl.hybrid.planar", "slung_ctrl.hybrid.phases", "slung_ctrl.hybrid.records",
                    "slung_ctrl.hybrid.feasibility", "slung_ctrl.hybrid.planner",
                    "slung_ctrl.hybrid.obstacles", "slung_ctrl.hybrid.simulate")
