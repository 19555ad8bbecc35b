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

    Parameters
    ----------
    f : callable
        ``f(t, x) -> xdot``, same shape as ``x``.
    x : ndarray, shape (*batch, n)
        State at time ``t``.
    t : float or ndarray, shape (*batch,)
        Time [s] at the start of the step.
    h : float or ndarray, shape (*batch,)
        Step [s].
    hx : float or ndarray, optional
        ``h`` broadcastable against ``x`` (e.g. ``h[..., None]``); default ``h``.

    Returns
    -------
    ndarray, shape (*batch, n)
        The state at ``t + h``.
    """
    hx = h if hx is None else hx
    k1 = f(t, x)
    k2 = f(t + 0.5 * h, x + (0.5 * hx) * k1)
    k3 = f(t + 0.5 * h, x + (0.5 * hx) * k2)
    k4 = f(t + h, x + hx * k3)
    return x + (hx / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
