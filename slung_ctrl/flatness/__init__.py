"""Differential flatness (paper Sec. III, Lemma 1, Remark 2): flat outputs -> state and input.

The flat outputs are the load position x_L (and the quadrotor yaw psi in 3D). ``planar`` and
``spatial`` map x_L and its derivatives 0..6 to the taut state, the input [f, M] and the
cable tension; ``jets`` is the truncated-Taylor arithmetic that carries every derivative
exactly (no finite differences).
"""

from __future__ import annotations

from . import jets, planar, spatial
from .planar import PlanarFlag
from .spatial import SpatialFlag

__all__ = ["jets", "planar", "spatial", "PlanarFlag", "SpatialFlag"]
