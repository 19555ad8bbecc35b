"""Deprecated: moved to :mod:`slung_ctrl.hybrid.spatial` (issue 14); this alias goes in the next release."""

from ..deprecation import moved

__getattr__ = moved(__name__,
                    "slung_ctrl.hybrid.spatial", "slung_ctrl.hybrid.phases", "slung_ctrl.hybrid.records",
                    "slung_ctrl.hybrid.obstacles", "slung_ctrl.hybrid.feasibility",
                    "slung_ctrl.hybrid.simulate")
