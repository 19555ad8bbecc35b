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

__all__ = ["HoverOffset", "hover_offset", "mismatched_loops", "mismatched_jacobian", "range_grid", "refine_grid",
           "describe_point"]

_ROOT_TOL = 1e-12  # residual [m/s^2, rad/s^2] below which the equilibrium is accepted
_STABLE_TOL = 1e-9  # max Re(eig) of the closed-loop Jacobian at the equilibrium


@dataclass(frozen=True, slots=True)
class HoverOffset:
    """Equilibrium of the mismatched loop at a hover reference at the origin.

    ``state`` (8,) in the order of :mod:`slung_ctrl.models.planar` (rates zero); ``offset`` the
    load position error |x_L - x_L^d| [m]; ``stable`` whether the loop is stable about it.

    Attributes
    ----------
    state : (8,) array
        The equilibrium state (rates zero).
    offset : float
        |x_L - x_L^d| [m].
    stable : bool
        The loop is stable about the equilibrium.
    max_real_eig : float
        Largest real part of the Jacobian's eigenvalues there [1/s].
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


# ------------------------------------------------------------------ linear loops of a mismatched plant

def mismatched_loops(plant: Vehicle, controller: Vehicle, gains: Gains, *, split: str, thrust_gain: float = 1.0,
                     kappa: float | None = None, backend: str = "control"):
    """The four tier loops of :func:`.linear.tier_loops` for ``plant`` under the cascade whose
    model is ``controller``, linearised at the mismatched hover equilibrium.

    Derivation (small angles about the equilibrium of :func:`hover_offset`, where x_L = angles
    = 0 and the load sits z_L* off the reference, so horizontal and vertical decouple):

    * tier 1: M = J_Q u with the controller's J_Q, the plant's J_Q' phiddot_Q = M: loop gain
      times J_Q / J_Q';
    * tier 2: phiddot_L = kappa' (phi_Q - phi_L), kappa' = k_f f* / (m_Q' l') = m' g / (m_Q' l')
      (the equilibrium thrust carries the plant's weight); the law (29) has no model parameter
      at hover;
    * tier 3 horizontal: xddot_L = -(T'/m_L') phi_L = -g phi_L, and phi_L^d = atan2(-A_x, A_z)
      with A_x = -c (k_p^x e_x + k_d^x edot_x), c = m_L/m_x the feedback share of A in the
      controller's split, and A_z* = m_L g - c k_p^x z_L* at the equilibrium: the loop mass is
      A_z* / (c g) (the split's m_x when z_L* = 0);
    * tier 3 vertical: m' zddot_L = k_f (k_p^x e_z + k_d^x edot_z): mass m' / k_f.

    ``kappa`` overrides kappa' (the extreme-thrust points of a moving reference). Returns
    ``(loops, equilibrium)``; loops is None when there is no stable equilibrium.

    Parameters
    ----------
    plant, controller : Vehicle
        The true vehicle and the controller's model of it (scalar fields).
    gains : Gains
        The cascade's gains.
    split : str
        ``"paper"`` or ``"mass_weighted"``.
    thrust_gain : float
        k_f > 0: the plant receives k_f f (default 1).
    kappa : float, optional
        The plant's f/(m_Q l) [1/s^2] (default at its hover thrust).
    backend : str
        As :func:`slung_ctrl.verify.linear.tier_loops`.

    Returns
    -------
    loops : dict of str to TierLoop or None
        The four loops; None when there is no finite equilibrium.
    equilibrium : HoverOffset
        The mismatched hover equilibrium.
    """
    from . import linear

    eq = hover_offset(plant, controller, gains, split=split, thrust_gain=thrust_gain)
    if not np.isfinite(eq.offset):
        return None, eq
    z = float(eq.state[planar.ZL])
    A, _ = cascade.thrust_split(np.array([0.0, z]), np.zeros(2), np.zeros(2), np.zeros(2), gains.load_position,
                                controller, split)
    mx = linear.position_loop_mass(controller, split)
    loop_mass = float(A[..., 1]) * mx / (float(controller.load_mass) * float(controller.gravity))
    kap = plant.hover_thrust / (plant.quad_mass * plant.cable_length) if kappa is None else float(kappa)
    loops = linear.tier_loops(controller, gains, kappa=kap, split=split, backend=backend,
                              inertia_ratio=float(controller.planar_inertia) / float(plant.planar_inertia),
                              loop_mass=loop_mass, vertical_mass=float(plant.total_mass) / float(thrust_gain))
    return loops, eq


def mismatched_jacobian(plant: Vehicle, controller: Vehicle, gains: Gains, *, split: str,
                        thrust_gain: float = 1.0) -> tuple[np.ndarray, HoverOffset]:
    """8x8 numeric Jacobian of planar.rhs(plant) under cascade.control(controller) at the
    mismatched hover equilibrium (the oracle of :func:`mismatched_loops`).

    Parameters
    ----------
    plant, controller : Vehicle
        The true vehicle and the controller's model.
    gains : Gains
        The cascade's gains.
    split : str
        ``"paper"`` or ``"mass_weighted"``.
    thrust_gain : float
        k_f > 0 (default 1).

    Returns
    -------
    jacobian : (8, 8) array
        At the equilibrium.
    equilibrium : HoverOffset
        :func:`hover_offset`.
    """
    eq = hover_offset(plant, controller, gains, split=split, thrust_gain=thrust_gain)
    f = _closed_loop(plant, controller, gains, split, float(thrust_gain))
    return numeric_jacobian(f, eq.state), eq


# ------------------------------------------------------------------ points of a parameter box

#: Grid points per uncertain parameter (lo, middle, hi: the vertices are on the grid).
GRID_POINTS = 3


def range_grid(plant_range, n: int = GRID_POINTS) -> np.ndarray:
    """(N, 5) points of the box, order :data:`slung_ctrl.params.PLANT_PARAMETERS`: a grid of n
    per uncertain parameter (n >= 2 holds every vertex); fixed parameters at their point.

    Parameters
    ----------
    plant_range : PlantRange
        The box of plants.
    n : int
        Points per uncertain parameter (default ``GRID_POINTS``).

    Returns
    -------
    (N, 5) array
        The grid points.
    """
    from ..params import PLANT_PARAMETERS

    axes = [np.linspace(*getattr(plant_range, k), n) if k in plant_range.uncertain else
            np.array([getattr(plant_range, k)[0]]) for k in PLANT_PARAMETERS]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))


def refine_grid(plant_range, center: np.ndarray, n: int = GRID_POINTS) -> np.ndarray:
    """Points of a finer grid (half the spacing of :func:`range_grid`) around ``center``,
    clipped to the box: the finer search near the worst grid point.

    Parameters
    ----------
    plant_range : PlantRange
        The box of plants.
    center : (5,) array
        The point to refine around.
    n : int
        Points per uncertain parameter of the coarse grid (default ``GRID_POINTS``).

    Returns
    -------
    (N, 5) array
        Up to 3 points per uncertain parameter.
    """
    from ..params import PLANT_PARAMETERS

    lo, hi = plant_range.lo, plant_range.hi
    step = (hi - lo) / (2 * (n - 1))
    axes = [np.unique(np.clip(center[i] + step[i] * np.array([-1.0, 0.0, 1.0]), lo[i], hi[i]))
            if k in plant_range.uncertain else np.array([center[i]]) for i, k in enumerate(PLANT_PARAMETERS)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))


def describe_point(plant_range, point: np.ndarray) -> str:
    """The uncertain parameters of ``point``, e.g. ``load_mass=0.15``.

    Parameters
    ----------
    plant_range : PlantRange
        Names which parameters are uncertain.
    point : (5,) array
        A point of the box.

    Returns
    -------
    str
        ``"name=value, ..."``, or ``"the single plant"`` when nothing is uncertain.
    """
    from ..params import PLANT_PARAMETERS

    return ", ".join(f"{k}={point[i]:.4g}" for i, k in enumerate(PLANT_PARAMETERS) if k in plant_range.uncertain) \
        or "the single plant"
