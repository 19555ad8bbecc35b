"""Batched closed-loop simulation of the planar cascade on the hybrid (taut/slack) model."""

from . import batch, kernel
from .batch import (DEFAULT_DT, BatchResult, SimResult, Status, simulate, simulate_batch, simulate_loop)

__all__ = ["batch", "kernel", "BatchResult", "DEFAULT_DT", "SimResult", "Status", "simulate", "simulate_batch", "simulate_loop"]
