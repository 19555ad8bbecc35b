"""Fixed-step integrators shared by the models (the batched closed-loop simulator in
:mod:`slung_ctrl.sim` has its own fused kernel for speed)."""

from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = ["rk4_step"]


def rk4_step(f: Callable, x: np.ndarray, t, h, hx=None) -> np.ndarray:
    """One classical Runge-Kutta step of xdot = f(t, x).

    ``t`` and ``h`` are the times passed to ``f`` (scalars, or per-run arrays of the batch
    shape); ``hx`` is h shaped to multiply the state (default ``h``; per-run steps need
    ``h[..., None]``).
    """
    hx = h if hx is None else hx
    k1 = f(t, x)
    k2 = f(t + 0.5 * h, x + (0.5 * hx) * k1)
    k3 = f(t + 0.5 * h, x + (0.5 * hx) * k2)
    k4 = f(t + h, x + hx * k3)
    return x + (hx / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
