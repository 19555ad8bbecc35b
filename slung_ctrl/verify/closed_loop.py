"""The nonlinear closed-loop error dynamics at a hover reference, written once over a
numeric namespace so the same expression serves floats/arrays (numpy) and interval
enclosures (:mod:`slung_ctrl.verify.interval`).

State: e = x - x^d with x in the order of :mod:`slung_ctrl.models.planar` and x^d the hover
state (x_L^d, z_L^d, 0, 0, 0, 0, 0, 0); every nominal derivative is zero at hover, so the
cascade of :mod:`slung_ctrl.control` reduces to the static law below.

    A = -k_p^x e_x - k_d^x e_v + m_L g e3           (37), printed split (erratum P3-5 option)
    B = m_Q g e3                                      (38), first line (erratum P3-0)
    phi_L^d = atan(-A_1 / A_2)   (A_2 > 0)            (36)
    f = (A + B) . R e3                                (35)
    v = -k_p^L (phi_L - phi_L^d) - k_d^L phidot_L;  phi_Q^c = phi_L + asin(sat(v))   (29)
    M / J_Q = -k_p^Q (phi_Q - phi_Q^c) - k_d^Q phidot_Q                              (25)

and the corrected planar model (18)-(20) (errata M1, M2). ``tests/test_closed_loop.py``
checks that this equals ``models.planar.rhs`` under ``control.cascade`` to 1e-12.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from ..params import Gains, Vehicle

__all__ = ["NUMPY_OPS", "hover_closed_loop", "hover_quantities"]

# asin_sat(v) = asin(sat(v)): the controller saturates the asin argument of (29) to [-1, 1].
NUMPY_OPS = SimpleNamespace(sin=np.sin, cos=np.cos, atan=np.arctan,
                            asin_sat=lambda v: np.arcsin(np.clip(v, -1.0, 1.0)))


def hover_quantities(e, vehicle: Vehicle, gains: Gains, ops=NUMPY_OPS, split: str = "paper") -> dict:
    """Controller internals along the error state ``e`` (a sequence of 8 components).

    Returns A_1, A_2, f, v (the asin argument), phi_Q^c - phi_L, and the tension T.
    """
    mq, ml, l, g = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length, vehicle.gravity
    m = mq + ml
    kpQ, kdQ = gains.quad_attitude
    kpL, kdL = gains.load_attitude
    kpx, kdx = gains.load_position
    ex, ez, phl, phq, vx, vz, dphl, dphq = e
    fb1 = -kpx * ex - kdx * vx
    fb2 = -kpx * ez - kdx * vz
    if split == "paper":
        A1, A2 = fb1, fb2 + ml * g
        B1, B2 = 0.0, mq * g
    else:  # mass-weighted split of erratum P3-5: A + B unchanged
        A1, A2 = (ml / m) * fb1, (ml / m) * fb2 + ml * g
        B1, B2 = (mq / m) * fb1, (mq / m) * fb2 + mq * g
    phld = ops.atan(-A1 / A2)
    f = -(A1 + B1) * ops.sin(phq) + (A2 + B2) * ops.cos(phq)
    v = -kpL * (phl - phld) - kdL * dphl
    w = ops.asin_sat(v)
    d = phq - phl
    cd = ops.cos(d)
    T = (ml / m) * (f * cd + (mq * l) * dphl * dphl)
    return {"A1": A1, "A2": A2, "f": f, "v": v, "w": w, "tension": T, "cos_d": cd, "d": d}


def hover_closed_loop(e, vehicle: Vehicle, gains: Gains, ops=NUMPY_OPS, split: str = "paper") -> list:
    """Time derivative of the error state, a list of 8 components (same type as ``e``)."""
    mq, ml, l, g = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length, vehicle.gravity
    m = mq + ml
    kpQ, kdQ = gains.quad_attitude
    ex, ez, phl, phq, vx, vz, dphl, dphq = e
    q = hover_quantities(e, vehicle, gains, ops, split)
    f, w, d = q["f"], q["w"], q["d"]
    a_p = -(f * q["cos_d"] + (mq * l) * dphl * dphl) / m
    ddphq = -kpQ * (phq - (phl + w)) - kdQ * dphq
    return [vx, vz, dphl, dphq,
            a_p * ops.sin(phl),
            -a_p * ops.cos(phl) - g,
            f * ops.sin(d) / (mq * l),
            ddphq]


def hover_closed_loop_array(E: np.ndarray, vehicle: Vehicle, gains: Gains, split: str = "paper") -> np.ndarray:
    """Vectorised numpy form: E (..., 8) -> Edot (..., 8)."""
    E = np.asarray(E, float)
    out = hover_closed_loop([E[..., i] for i in range(8)], vehicle, gains, NUMPY_OPS, split)
    return np.stack(np.broadcast_arrays(*out), axis=-1)
