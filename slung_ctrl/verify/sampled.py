"""A sampled controller in the linear analysis: zero-order hold and latency as a rational H(s).

The cascade runs as one discrete controller at ``rate_hz``: every tier is computed from the
same sample, and the commands (f, M) are applied ``delay_s`` later and held for one period T.
Between the controller and the plant this is

    H(s) = (1 - e^{-sT}) / (sT) * e^{-s tau},

the hold (a T/2 delay in phase, sinc in magnitude) times the latency. Both exponentials are
replaced by their [n/n] Pade approximants P_n(x) = N_n(-x)/N_n(x), with
N_n(x) = sum_k (2n-k)! n! / ((2n)! k! (n-k)!) x^k; the hold becomes (N(sT) - N(-sT)) / (sT N(sT)),
an exact polynomial division since N(x) - N(-x) is odd. :func:`slung_ctrl.verify.linear.tier_loops`
takes H as its ``actuator``. The tests compare the result with the exact ZOH discretisation of
the attitude loop (python-control ``sample_system``) for delays of whole samples.
"""

from __future__ import annotations

from math import factorial

import numpy as np

from ..params import DEFAULT_PADE_ORDER, ControllerTiming

__all__ = ["ControllerTiming", "pade", "hold_and_delay", "actuator"]


def _pade_poly(n: int) -> np.ndarray:
    """N_n(x) coefficients, highest power first (N_n(0) = 1)."""
    c = [factorial(2 * n - k) * factorial(n) / (factorial(2 * n) * factorial(k) * factorial(n - k))
         for k in range(n + 1)]
    return np.array(c[::-1], dtype=float)


def _scaled(p: np.ndarray, a: float) -> np.ndarray:
    """Coefficients of p(a s) (highest power first)."""
    deg = p.size - 1
    return p * a ** (deg - np.arange(p.size))


def pade(theta: float, order: int = DEFAULT_PADE_ORDER) -> tuple[np.ndarray, np.ndarray]:
    """[n/n] Pade approximant (num, den) of e^{-s theta}; theta = 0 gives (1, 1).

    Parameters
    ----------
    theta : float
        Delay [s] (>= 0).
    order : int
        n, the approximant's order (default ``DEFAULT_PADE_ORDER``).

    Returns
    -------
    num, den : 1-D arrays
        Polynomial coefficients in s, highest power first.

    Raises
    ------
    ValueError
        ``theta < 0``.
    """
    if theta < 0.0:
        raise ValueError(f"`theta` must be >= 0 s, got {theta!r}.")
    if theta == 0.0:
        return np.array([1.0]), np.array([1.0])
    N = _pade_poly(int(order))
    return _scaled(N, -theta), _scaled(N, theta)


def hold_and_delay(period: float, delay: float, order: int = DEFAULT_PADE_ORDER) -> tuple[np.ndarray, np.ndarray]:
    """H(s) = ZOH(s) e^{-s delay} as (num, den), both exponentials by [n/n] Pade (module docstring).

    Parameters
    ----------
    period : float
        Sample period T [s] (> 0).
    delay : float
        Latency [s] (>= 0).
    order : int
        Pade order (default ``DEFAULT_PADE_ORDER``).

    Returns
    -------
    num, den : 1-D arrays
        Polynomial coefficients in s, highest power first.

    Raises
    ------
    ValueError
        ``period <= 0`` or ``delay < 0``.
    """
    if not period > 0.0:
        raise ValueError(f"`period` must be > 0 s, got {period!r}.")
    N = _pade_poly(int(order))
    Np, Nm = _scaled(N, period), _scaled(N, -period)
    odd = np.polysub(Np, Nm)  # N(sT) - N(-sT): odd, zero constant term
    hold_num = odd[:-1] / period  # divided by sT
    hold_den = Np
    dn, dd = pade(delay, order)
    return np.polymul(hold_num, dn), np.polymul(hold_den, dd)


def actuator(timing: ControllerTiming) -> tuple[np.ndarray, np.ndarray]:
    """H(s) of a :class:`slung_ctrl.params.ControllerTiming`'s hold and latency, for
    ``tier_loops(actuator=...)``.

    Parameters
    ----------
    timing : ControllerTiming
        Rate [Hz], latency [s] and Pade order.

    Returns
    -------
    num, den : 1-D arrays
        H(s), as :func:`hold_and_delay`.
    """
    return hold_and_delay(timing.period, timing.delay_s, timing.pade_order)
