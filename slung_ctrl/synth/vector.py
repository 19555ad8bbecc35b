"""The gain vector of synthesis: the six cascade gains as one (6,) array, and back.

The order is :data:`GAIN_NAMES` everywhere in :mod:`slung_ctrl.synth` (bounds, searched flags,
log-gains of the search, the tuned file's header). This module imports only ``params``, so
:mod:`.settings` and :mod:`.search` both use it without importing each other.
"""

from __future__ import annotations

import numpy as np

from ..params import Gains

__all__ = ["GAIN_NAMES", "SIG_DIGITS", "gains_to_vector", "vector_to_gains", "round_sig"]

#: The six searched gains, in the order of every gain vector of this package.
GAIN_NAMES = ("quad_attitude.kp", "quad_attitude.kd", "load_attitude.kp", "load_attitude.kd",
              "load_position.kp", "load_position.kd")
#: Significant digits of every evaluated (and written) gain.
SIG_DIGITS = 4


def gains_to_vector(gains: Gains, *, log: bool = True) -> np.ndarray:
    """(6,) gains in the order of :data:`GAIN_NAMES` (natural logarithms when ``log``).

    Parameters
    ----------
    gains : Gains
        Scalar gains (a batch is not a vector).
    log : bool
        Return natural logarithms (the search's coordinates); -inf or NaN for gains <= 0.

    Returns
    -------
    (6,) ndarray
    """
    k = np.array([float(np.asarray(v)) for pair in (gains.quad_attitude, gains.load_attitude, gains.load_position)
                  for v in pair])
    if log:
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.log(k)
    return k


def round_sig(k: np.ndarray, digits: int = SIG_DIGITS) -> np.ndarray:
    """Round each entry to ``digits`` significant digits (exactly as it is written to YAML).

    Parameters
    ----------
    k : array_like
        Gains, any shape; returned flattened to 1-D.
    digits : int
        Significant digits (default ``SIG_DIGITS``).

    Returns
    -------
    1-D array
        The rounded values.
    """
    return np.array([float(f"{v:.{digits}g}") for v in np.asarray(k, float)])


def vector_to_gains(k: np.ndarray, *, log: bool = True) -> Gains:
    """A (6,) vector (log-gains when ``log``) as :class:`Gains`.

    Parameters
    ----------
    k : (6,) array_like
        In the order of :data:`GAIN_NAMES`.
    log : bool
        ``k`` holds natural logarithms of the gains.

    Returns
    -------
    Gains
        The gains (k_p^Q, k_d^Q), (k_p^L, k_d^L), (k_p^x, k_d^x).
    """
    k = np.exp(np.asarray(k, float)) if log else np.asarray(k, float)
    return Gains(quad_attitude=(k[0], k[1]), load_attitude=(k[2], k[3]), load_position=(k[4], k[5]))
