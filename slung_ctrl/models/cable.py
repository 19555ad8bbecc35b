"""The cable jerk at re-tension, shared by the planar and 3D models (paper Sec. II-B).

The paper gives no reset map for slack -> taut; we use an impulse J_imp along the cable
n = (x_L - x_Q)/|x_L - x_Q| acting on the load (-J_imp n) and on the quadrotor (+J_imp n), so
total linear momentum is conserved exactly. With separation rate s = n.(v_L - v_Q) > 0 the
post-impact rate is -e s, which gives J_imp = (1 + e) mu s, mu = m_Q m_L / (m_Q + m_L); the
kinetic energy drops by (1 - e^2) mu s^2 / 2 >= 0. No impulse while approaching (s <= 0).
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError

__all__ = ["check_restitution", "impulse"]


def check_restitution(restitution: object) -> float:
    """The coefficient of restitution e as a float in [0, 1], or ConfigError.

    Parameters
    ----------
    restitution : object
        The coefficient of restitution e, anything ``float`` accepts.

    Returns
    -------
    float
        e in [0, 1].

    Raises
    ------
    ConfigError
        ``restitution`` is not a number or lies outside [0, 1].
    """
    try:
        e = float(restitution)
    except (TypeError, ValueError):
        raise ConfigError(f"`restitution` must be a float in [0, 1], got {restitution!r}.") from None
    if not 0.0 <= e <= 1.0:
        raise ConfigError(f"`restitution` must lie in [0, 1], got {restitution!r}.")
    return e


def impulse(r: np.ndarray, v_rel: np.ndarray, quad_mass, load_mass, restitution: float):
    """Velocity jumps of the load and the quadrotor, shape (..., d) each.

    Parameters
    ----------
    r, v_rel : (..., d) arrays
        x_L - x_Q and v_L - v_Q at the guard (d = 2 planar, 3 in 3D).
    quad_mass, load_mass : float or (...) arrays
        m_Q, m_L [kg].
    restitution : float
        e in [0, 1], already checked.

    Returns
    -------
    dv_load, dv_quad : (..., d) arrays
        -J_imp n / m_L and +J_imp n / m_Q.
    """
    n = r / np.sqrt(np.sum(r * r, axis=-1, keepdims=True))
    s = np.sum(n * v_rel, axis=-1)
    j = (1.0 + restitution) * np.maximum(s, 0.0) * (quad_mass * load_mass / (quad_mass + load_mass))
    return -(j / load_mass)[..., None] * n, (j / quad_mass)[..., None] * n
