"""The hover equilibrium of a mismatched plant: the steady load offset a wrong model leaves.

The controller keeps its nominal model (the mass terms of (37)-(38) and the hover thrust
feedforward); the plant has other masses, cable length or inertia, and a thrust-gain factor k_f
(the applied thrust is k_f f). The closed loop then settles where the accelerations of
:func:`slung_ctrl.models.planar.rhs` vanish with all rates zero: four equations in
(x_L, z_L, phi_L, phi_Q), solved by Newton (scipy ``root``) from the nominal hover. The
equilibrium only counts when the closed loop is stable about it (the eigenvalues of the
numerical Jacobian); an unstable or missing equilibrium reports an infinite offset.

Closed form along the cable (what the tests check): f = m g - k_p^x e_z with the controller's
m = m_Q + m_L (both splits of (37)-(38)), and k_f f = m' g for the plant's m', so
e_z = (m g - m' g / k_f) / k_p^x; with only the load heavier by dm_L this is the
dm_L g / k_p^x of ``requirements.mass_error``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..control import cascade
from ..models import planar
from ..params import Gains, Vehicle
from .linear import numeric_jacobian

__all__ = ["HoverOffset", "hover_offset"]

_ROOT_TOL = 1e-12  # residual [m/s^2, rad/s^2] below which the equilibrium is accepted
_STABLE_TOL = 1e-9  # max Re(eig) of the closed-loop Jacobian at the equilibrium


@dataclass(frozen=True, slots=True)
class HoverOffset:
    """Equilibrium of the mismatched loop at a hover reference at the origin.

    ``state`` (8,) in the order of :mod:`slung_ctrl.models.planar` (rates zero); ``offset`` the
    load position error |x_L - x_L^d| [m]; ``stable`` whether the loop is stable about it.
    """

    state: np.ndarray
    offset: float
    stable: bool
    max_real_eig: float


def _closed_loop(plant: Vehicle, controller: Vehicle, gains: Gains, split: str, thrust_gain: float):
    ff = cascade.nominal(_hover(), np.array([0.0]), controller).take(0)
    scale = np.array([thrust_gain, 1.0])

    def f(X: np.ndarray) -> np.ndarray:
        u, _ = cascade.control(X, ff, gains, controller, split=split)
        return planar.rhs(X, u * scale, plant)

    return f


def _hover():
    from ..references import hover

    return hover((0.0, 0.0))


def hover_offset(plant: Vehicle, controller: Vehicle, gains: Gains, *, split: str,
                 thrust_gain: float = 1.0) -> HoverOffset:
    """Steady state of the cascade (model ``controller``) flying ``plant`` at hover.

    Parameters
    ----------
    plant, controller : Vehicle
        The true vehicle and the controller's model of it (scalar fields).
    gains : Gains
    split : "paper" or "mass_weighted"
        Tier-3 split of (37)-(38).
    thrust_gain : float
        k_f > 0: the plant receives k_f f.

    Returns
    -------
    HoverOffset
    """
    from scipy.optimize import root

    f = _closed_loop(plant, controller, gains, split, float(thrust_gain))
    pos = slice(planar.XL, planar.PHI_Q + 1)
    acc = slice(planar.VXL, planar.DPHI_Q + 1)

    def resid(p: np.ndarray) -> np.ndarray:
        X = np.zeros(planar.N_X)
        X[pos] = p
        return f(X[None])[0, acc]

    sol = root(resid, np.zeros(4), method="hybr", options={"xtol": 1e-14})
    X = np.zeros(planar.N_X)
    X[pos] = sol.x
    if not np.all(np.isfinite(sol.x)) or np.abs(resid(sol.x)).max() > _ROOT_TOL * max(1.0, plant.gravity):
        return HoverOffset(X, np.inf, False, np.nan)
    J = numeric_jacobian(f, X)
    max_re = float(np.linalg.eigvals(J).real.max())
    stable = max_re < -_STABLE_TOL
    offset = float(np.hypot(X[planar.XL], X[planar.ZL])) if stable else np.inf
    return HoverOffset(X, offset, stable, max_re)
