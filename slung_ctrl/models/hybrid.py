"""Deprecated: moved to :mod:`slung_ctrl.hybrid.simulate` (issue 14); this alias goes in the next release."""

from ..deprecation import moved

__getattr__ = moved(__name__, "slung_ctrl.hybrid.simulate")
