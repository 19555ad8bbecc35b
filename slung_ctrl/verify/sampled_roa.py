"""Certified region of attraction of the sampled, delayed cascade (``controller: {rate_hz,
delay_s}``) at a hover reference: the input-delay approach with a Lyapunov-Krasovskii functional.

Which loop. The simulator (:mod:`slung_ctrl.sim.batch`) samples the *whole* cascade (all three
tiers) at t_k = k T, T = 1 / rate_hz, applies the command (f, M) at t_k + tau (tau = delay_s)
and holds it until the next one arrives; before the first command (t < tau) the input is the
reference's nominal input. Every tier is sampled, so the certificate treats every tier so: the
whole input u = k(e(t_k)) is held and late. (An exact discretisation of the planar attitude
loop alone, phi_Q'' = M / J_Q, would only cover the inner tier and leave the outer tiers'
sampling unproved; the input-delay form below covers all of them at once and keeps the interval
LDI of :mod:`.roa`, so it was chosen.)

Method (every step rigorous, all enclosures by interval arithmetic with outward rounding):

1. Delay form (Fridman, Seuret & Richard, Automatica 40, 2004; Fridman, Automatica 46, 2010).
   For t_k + tau <= t < t_{k+1} + tau the applied input is u = k(e(t - h(t))) with
   h(t) = t - t_k in [h_m, h_M] = [tau, T + tau] (a sawtooth, no bound on its derivative
   needed). So e' = G(e(t), e(t - h(t))) with G(e, e_d) = f(e, k(e_d)) the plant (18)-(20)
   driven by the cascade (:mod:`.closed_loop`) evaluated at the sample e_d;
   G(e, e) is the continuous closed loop and G(0, 0) = 0.
2. LDI. Over the box B x B (|e_k|, |e_d,k| <= b_k) the Jacobian of G in (e, e_d) (8 x 16) is
   enclosed entrywise, [Ac - R, Ac + R], with the asin of (29) as the same sector as in
   :mod:`.roa` (one LDI vertex per sector end). By the mean-value theorem along the segment
   from 0 (B x B is convex and holds 0): G(e, e_d) = A e + A_d e_d with [A, A_d] in the hull.
   Only rows 4-7 are uncertain (rows 0-3 are e' = edot exactly).
3. Functional. With xi = (e, e(t - h_m), e(t - h), e(t - h_M), e') (the second block is dropped
   when tau = 0),

       V = e^T P e + int_{t-h_m}^t e^{2 a (s-t)} e^T S0 e ds + int_{t-h_M}^{t-h_m} e^{2 a (s-t)} e^T S1 e ds
           + h_m int_{-h_m}^0 int_{t+th}^t e^{2 a (s-t)} e'^T R0 e' ds dth
           + (h_M - h_m) int_{-h_M}^{-h_m} int_{t+th}^t e^{2 a (s-t)} e'^T R1 e' ds dth,

   P > 0, S0, S1, R0, R1 >= 0, a = the decay rate lambda. V' + 2 a V <= xi^T Phi xi follows from
   Jensen's inequality on [t - h_m, t] and the reciprocally convex bound (Park, Ko & Jeong,
   Automatica 47, 2011) on [t - h_M, t - h_m] split at t - h ([[R1, S12], [S12^T, R1]] >= 0),
   plus the descriptor term 0 = 2 (P2 e + P3 e')^T (A e + A_d e(t - h) - e'). The uncertain
   part [dA, dA_d] of row i enters as in :mod:`.roa` (Young and Cauchy-Schwarz):
   2 q_i (dz)_i <= q_i^2 / tau_i + tau_i rho_i sum_j r_ij z_j^2 with q = P2 e + P3 e',
   z = (e, e(t - h)), rho_i = sum_j r_ij; Schur's complement makes the q_i^2 / tau_i term linear.
   The LMI [[Phi + Z^T diag(sum_i tau_i rho_i r_i) Z, Gamma E], [., -diag(tau)]] < 0 at both
   sector vertices (size 5 x 8 + 4 = 44, or 36 when tau = 0) gives V(t) <= e^{-2 a (t - t0)} V(t0)
   while e(t) and e(t - h(t)) stay in B.
4. Start. The proof starts at t0 = tau, when the first command k(e(0)) arrives; the history
   the functional needs on [-T, 0] is extended constant, e(s) = e(0) (e' = 0 there; e(t - h(t))
   is always a real sample e(t_k), t_k >= 0, and e(t_k) - e(t - h_M) is still the integral of e').
   On [0, tau] the input is the nominal one, e' = G(e, 0) = A_0 e with A_0 in the hull's first 8
   columns, so (norms in e, L = P^{1/2}, |.| entrywise) e^T P e <= g^2 e(0)^T P e(0) with
   g^2 = exp(2 mu tau), mu = max over the two sector vertices of
   lambda_max(sym(L Ac L^-1)) + || |L| R |L^-1| ||_2, and e'^T R_i e' <= nu_i e^T P e with
   nu_i = (||R_i^{1/2} Ac L^-1|| + || |R_i^{1/2}| R |L^-1| ||)^2. Bounding each term of V(tau):

       V(tau) <= e(0)^T P0 e(0),  P0 = g^2 (1 + tau sigma0 + tau^3 nu0 + T^2 tau nu1) P + T S1,

   sigma0 = lambda_max(L^-1 S0 L^-1) (P0 = P + T S1 when tau = 0). The certified set of initial
   states is {e^T P0 e <= 1}; it lies in {e^T P e <= 1}, which lies in B (so the state stays in
   B on [0, tau], and after tau e^T P e <= V <= 1 keeps e(t) and every later sample in B).
5. Conclusion. From e(0)^T P0 e(0) <= 1: e(t)^T P e(t) <= exp(-2 lambda (t - tau)) e(0)^T P0 e(0)
   for all t >= 0 (the hold costs the factor exp(2 lambda tau) and the shape P0 >= P). The
   region factor t is the largest with t x requirements.region inside {e^T P0 e <= 1}. The
   model assumptions (tension > 0 for the held thrust over B x B, A_2 > 0, thrust and moment
   inside their limits, as in :func:`.roa.box_assumptions` for the commands) are checked by
   intervals over the box.
6. Re-check (numpy, independent of the solver): the largest eigenvalue of each LMI matrix,
   after a Jacobi congruence D M D (D = diag(|M_ii|^-1/2), which keeps the sign of every
   eigenvalue), below -RECHECK_LMI_MARGIN x its norm; P, S0, S1, R0, R1 and
   [[R1, S12], [S12^T, R1]] positive definite; tau > 0; {e^T P e <= 1} inside B with
   .roa's margin; P0 and t recomputed from the re-checked matrices. A solver failure or a failed
   re-check is ``inconclusive``; an infeasible LMI on every box tried is ``not_certified``.
7. Necessary condition, first (:func:`linear_sampled_radius`): the exact discretisation of the
   sampled loop linearised at hover (ZOH and latency, lifted over the delayed samples). If it
   decays slower than lambda the LMI is infeasible on every box, so the result is
   ``not_certified`` without an SDP (100 Hz with 10 ms on the bundled example: spectral radius
   1.205 per sample, the simulator oscillates).

Only the nominal plant at a hover reference is covered: under a sampled controller a box of
plants or a moving reference keeps the continuous certificate's rows inconclusive in the gate.
The box shape of the search is the continuous linearisation's Lyapunov ellipsoid's, as in
:mod:`.roa` (an unstable continuous linearisation gives ``not_certified``: nothing to search).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..params import ControllerTiming, Gains, Region, Vehicle
from . import interval as iv
from .closed_loop import NUMPY_OPS, hover_quantities
from .roa import (CLARABEL_SETTINGS, RECHECK_REL_MARGIN, UNCERTAIN_ROWS, EllipsoidSet, asin_sector, box_assumptions,
                  box_shape, box_variables, interval_ops, jacobian_hull, largest_valid_scale, load_ldi,
                  region_vertices, search_scale)

__all__ = ["SampledCertificate", "sampled_closed_loop", "sampled_jacobian", "sampled_assumptions",
           "certify_sampled", "recheck_sampled", "start_bound", "linear_sampled_radius", "METHOD",
           "sampled_closed_loop_array"]

METHOD = "sampled_lkf"           # region.method of this certificate
PSD_FLOOR = 1e-9                 # the functional's weights S0, S1, R0, R1 >= PSD_FLOOR I in the SDP
#: re-check margin of the LMI's largest eigenvalue, relative to the norm of the Jacobi-scaled matrix:
#: eigvalsh's backward error is ~ n eps ||M|| ~ 1e-14 (n = 44) and forming M costs at most a few
#: more ulps of its largest terms, so 1e-10 stays 1e4 times above rounding. (The SDP's optimum
#: sits on the LMI's boundary with strictness 1e-6 of the LDI's norm; the functional's blocks
#: are ~1e5 times larger than P, which leaves ~1e-9, below .roa's 1e-8.)
RECHECK_LMI_MARGIN = 1e-10
BOUND_REL_MARGIN = 1e-9          # relative inflation of the start constants (rounding of norms)


def sampled_closed_loop(e, ed, vehicle: Vehicle, gains: Gains, ops, split: str) -> list:
    """e' = G(e, e_d): the planar plant (18)-(20) at the error state ``e`` driven by the held
    command of the cascade computed at the sample ``e_d`` (hover reference, the nominal plant).

    G(e, e) equals :func:`.closed_loop.hover_closed_loop` (tested to 1e-12).

    Parameters
    ----------
    e, ed : sequence of 8
        The error state now and at the sample (floats, arrays, intervals or interval duals).
    vehicle : Vehicle
        Plant and controller model.
    gains : Gains
        The cascade's gains.
    ops : namespace
        ``sin``, ``cos``, ``atan``, ``asin_sat`` for the type of the components.
    split : str
        ``"paper"`` or ``"mass_weighted"``.

    Returns
    -------
    list of 8
        e', same type as ``e``.
    """
    mq, ml, l, g = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length, vehicle.gravity
    m = mq + ml
    kpQ, kdQ = gains.quad_attitude
    qd = hover_quantities(ed, vehicle, gains, ops, split)
    f = qd.f
    u = -kpQ * (qd.phq - (qd.phl + qd.w)) - kdQ * ed[7]        # (25): M / J_Q, held
    phl, phq, dphl = e[2], e[3], e[6]
    d = phq - phl
    a_p = -(f * ops.cos(d) + (mq * l) * dphl * dphl) / m
    return [e[4], e[5], e[6], e[7], a_p * ops.sin(phl), -a_p * ops.cos(phl) - g, f * ops.sin(d) / (mq * l), u]


def sampled_closed_loop_array(E: np.ndarray, Ed: np.ndarray, vehicle: Vehicle, gains: Gains, split: str) -> np.ndarray:
    """Vectorised numpy form of :func:`sampled_closed_loop`: (..., 8), (..., 8) -> (..., 8).

    Parameters
    ----------
    E, Ed : (..., 8) array
        Error states now and at the sample.
    vehicle : Vehicle
        Plant and controller model.
    gains : Gains
        The cascade's gains.
    split : str
        ``"paper"`` or ``"mass_weighted"``.

    Returns
    -------
    (..., 8) array
        e'.
    """
    E, Ed = np.asarray(E, float), np.asarray(Ed, float)
    out = sampled_closed_loop([E[..., i] for i in range(8)], [Ed[..., i] for i in range(8)], vehicle, gains,
                              NUMPY_OPS, split)
    return np.stack(np.broadcast_arrays(*out), axis=-1)


def sampled_jacobian(b: np.ndarray, vehicle: Vehicle, gains: Gains, split: str) -> list:
    """Interval Jacobian of G in (e, e_d) over B x B, B = {|e| <= b}: a list of (Ac, R) (8, 16),
    one per end of the asin sector (module docstring, 2).

    Parameters
    ----------
    b : (8,) array
        Half-widths of the box of error states.
    vehicle : Vehicle
        Plant and controller model.
    gains : Gains
        The cascade's gains.
    split : str
        ``"paper"`` or ``"mass_weighted"``.

    Returns
    -------
    list of (Ac, R)
        Centre and radius (rounded up) per sector vertex; columns 0-7 are d/de, 8-15 d/de_d.

    Raises
    ------
    ZeroDivisionError, ValueError
        When the box has no enclosure (A_2 or f straddling 0).
    """
    b = np.asarray(b, float)
    xs = box_variables(np.concatenate([b, b]), True)
    e, ed = xs[:8], xs[8:]
    theta = asin_sector(hover_quantities(ed, vehicle, gains, interval_ops(), split).v)
    out = []
    for th in (theta.lo, theta.hi):
        out.append(jacobian_hull(sampled_closed_loop(e, ed, vehicle, gains, interval_ops(iv.Interval(th, th)), split),
                                 16))
    return out


def sampled_assumptions(b: np.ndarray, vehicle: Vehicle, gains: Gains, *, thrust_max: float | None = None,
                        thrust_min: float | None = None, moment_max: float | None = None, split: str) -> dict:
    """:func:`.roa.box_assumptions` of the commands over the box B (they are computed at a sample
    in B), plus the tension of the held thrust at any state of B: T = m_L / m (f(e_d) cos d(e) +
    m_Q l phidot_L(e)^2) > 0 over B x B (``tension_held_min``).

    Parameters
    ----------
    b : (8,) array
        Box half-widths.
    vehicle : Vehicle
        Plant and controller model.
    gains : Gains
        The cascade's gains.
    thrust_max, thrust_min : float, optional
        Thrust limits [N].
    moment_max : float, optional
        Moment limit [N m].
    split : str
        ``"paper"`` or ``"mass_weighted"``.

    Returns
    -------
    dict
        The keys of :func:`.roa.box_assumptions` plus ``tension_held_min`` [N]; ``ok`` and ``why``.
    """
    out = box_assumptions(b, vehicle, gains, thrust_max=thrust_max, thrust_min=thrust_min, moment_max=moment_max,
                          split=split)
    if "thrust_min" not in out:      # no enclosure at all
        return out
    xs = box_variables(b, False)
    f = iv.Interval(out["thrust_min"], out["thrust_max"])
    mq, ml, l = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length
    T = (ml / (mq + ml)) * (f * iv.cos(xs[3] - xs[2]) + (mq * l) * xs[6] * xs[6])
    out["tension_held_min"] = float(iv.Interval.of(T).lo)
    if not out["tension_held_min"] > 0.0:
        out["ok"] = False
        out["why"] = "; ".join(w for w in (out["why"], "the held thrust's tension may reach 0 (slack cable)") if w)
    return out


def linear_sampled_radius(vehicle: Vehicle, gains: Gains, timing: ControllerTiming, split: str) -> dict:
    """Exact discretisation of the sampled loop linearised at hover (a necessary condition).

    With e' = A e + A_d e(t_k) (A, A_d the Jacobian of G at 0) and tau = d T + r (d whole,
    0 <= r < T), the samples obey e_{k+1} = Phi(T) e_k + Gam_1 e_{k-d-1} + Gam_2 e_{k-d} with
    Gam_2 = int_0^{T-r} Phi(s) ds A_d and Gam_1 = Phi(T - r) int_0^r Phi(s) ds A_d (before the first
    command the input is the nominal one, a zero sample). If the lifted map's spectral radius rho
    exceeds exp(-lambda T), some solution of the linear delay system decays slower than lambda, so
    the LMI of step 3 (which would give V' <= -2 lambda V for every solution with every
    h(t) in [h_m, h_M], and whose LDI always contains (A, A_d)) is infeasible on every box.

    Parameters
    ----------
    vehicle : Vehicle
        Plant and controller model.
    gains : Gains
        The cascade's gains.
    timing : ControllerTiming
        The sampled controller.
    split : str
        ``"paper"`` or ``"mass_weighted"``.

    Returns
    -------
    dict
        ``spectral_radius``, ``rate`` = -ln(rho) / T [1/s] (the slowest decay of the sampled
        linearisation), ``lifted_size``.
    """
    from scipy.linalg import expm

    Ac, _ = sampled_jacobian(np.zeros(8), vehicle, gains, split)[0]
    A, Ad = Ac[:, :8], Ac[:, 8:]
    T, tau = float(timing.period), float(timing.delay_s)
    d = int(np.floor(tau / T + 1e-9))
    r = max(tau - d * T, 0.0)

    def phi_int(h):          # (Phi(h), int_0^h Phi(s) ds) from one matrix exponential
        M = np.zeros((16, 16))
        M[:8, :8], M[:8, 8:] = A * h, np.eye(8) * h
        E = expm(M)
        return E[:8, :8], E[:8, 8:]
    PhiT, _ = phi_int(T)
    Phi_a, I_a = phi_int(T - r)
    _, I_r = phi_int(r)
    G2 = I_a @ Ad
    G1 = Phi_a @ I_r @ Ad
    k = d + 2                   # lifted state (e_k, e_{k-1}, ..., e_{k-d-1})
    L = np.zeros((8 * k, 8 * k))
    L[:8, :8] = PhiT
    L[:8, 8 * d:8 * d + 8] += G2
    L[:8, 8 * (d + 1):8 * (d + 2)] += G1
    L[8:, :-8] = np.eye(8 * (k - 1))
    rho = float(np.max(np.abs(np.linalg.eigvals(L))))
    return {"spectral_radius": rho, "rate": float(-np.log(rho) / T) if rho > 0 else np.inf, "lifted_size": 8 * k}


def _sqrtm(M):
    w, U = np.linalg.eigh(0.5 * (M + M.T))
    w = np.maximum(w, 0.0)
    return (U * np.sqrt(w)) @ U.T, (U / np.sqrt(np.where(w > 0, w, np.inf))) @ U.T


def start_bound(mats: dict, ldi: list, hm: float, T: float) -> tuple[np.ndarray, dict]:
    """P0 of the module docstring, step 4: V(tau) <= e(0)^T P0 e(0) (any coordinates, as long as
    ``mats`` and ``ldi`` share them).

    Parameters
    ----------
    mats : dict
        ``P``, ``S0``, ``S1``, ``R0``, ``R1`` (8, 8).
    ldi : list of (Ac, R)
        The (8, 16) interval Jacobians; their first 8 columns enclose d/de at e_d = 0.
    hm : float
        The smallest delay h_m = tau [s].
    T : float
        The sample period [s].

    Returns
    -------
    P0 : (8, 8) array
        The matrix of the set of certified initial states.
    constants : dict
        ``mu`` [1/s], ``g2``, ``sigma0``, ``nu0``, ``nu1`` [1/s^2].
    """
    P = 0.5 * (mats["P"] + mats["P"].T)
    if hm == 0.0:
        return P + T * mats["S1"], {"mu": 0.0, "g2": 1.0, "sigma0": 0.0, "nu0": 0.0, "nu1": 0.0}
    L, Li = _sqrtm(P)
    aL, aLi = np.abs(L), np.abs(Li)
    mu = -np.inf
    nus = {"R0": 0.0, "R1": 0.0}
    Rs = {k: _sqrtm(mats[k])[0] for k in nus}
    for Ac, R in ldi:
        A0, R0 = Ac[:, :8], R[:, :8]
        M = L @ A0 @ Li
        mu = max(mu, float(np.linalg.eigvalsh(0.5 * (M + M.T)).max() + np.linalg.norm(aL @ R0 @ aLi, 2)))
        for k, Rh in Rs.items():
            nus[k] = max(nus[k], float(np.linalg.norm(Rh @ A0 @ Li, 2) + np.linalg.norm(np.abs(Rh) @ R0 @ aLi, 2)) ** 2)
    mu = max(mu, 0.0) * (1.0 + BOUND_REL_MARGIN)
    sigma0 = float(np.linalg.eigvalsh(Li @ mats["S0"] @ Li).max()) * (1.0 + BOUND_REL_MARGIN)
    nu0, nu1 = nus["R0"] * (1.0 + BOUND_REL_MARGIN), nus["R1"] * (1.0 + BOUND_REL_MARGIN)
    g2 = float(np.exp(2.0 * mu * hm)) * (1.0 + BOUND_REL_MARGIN)
    c = g2 * (1.0 + hm * sigma0 + hm ** 3 * nu0 + T * T * hm * nu1) * (1.0 + BOUND_REL_MARGIN)
    return c * P + T * mats["S1"], {"mu": mu, "g2": g2, "sigma0": sigma0, "nu0": nu0, "nu1": nu1}


def _blocks(hm: float):
    """Selection matrices (8, nb * 8) of e, e(t - h_m), e(t - h), e(t - h_M), e' in xi."""
    nb = 5 if hm > 0 else 4
    I = np.eye(8)

    def sel(k):
        M = np.zeros((8, nb * 8))
        M[:, 8 * k:8 * (k + 1)] = I
        return M
    if hm > 0:
        return nb, sel(0), sel(1), sel(2), sel(3), sel(4)
    Ee, Eh, EM, Ed = (sel(k) for k in range(4))
    return nb, Ee, Ee, Eh, EM, Ed


def _lmi_numpy(mats: dict, tau: np.ndarray, Ac: np.ndarray, R: np.ndarray, lam: float, hm: float, hM: float):
    """The LMI matrix of step 3 (numpy), for the re-check."""
    nb, Ee, Em, Eh, EM, Ed = _blocks(hm)
    P, S0, S1, R0, R1, S12, P2, P3 = (mats[k] for k in ("P", "S0", "S1", "R0", "R1", "S12", "P2", "P3"))
    em, eM = np.exp(-2 * lam * hm), np.exp(-2 * lam * hM)
    Phi = Ee.T @ P @ Ed + Ed.T @ P @ Ee + 2 * lam * Ee.T @ P @ Ee
    if hm > 0:
        Phi = Phi + Ee.T @ S0 @ Ee - em * Em.T @ (S0 - S1) @ Em - em * (Ee - Em).T @ R0 @ (Ee - Em)
    else:
        Phi = Phi + Ee.T @ S1 @ Ee
    Phi = Phi - eM * EM.T @ S1 @ EM + Ed.T @ (hm ** 2 * R0 + (hM - hm) ** 2 * R1) @ Ed
    V1 = np.vstack([Em - Eh, Eh - EM])
    W = np.block([[R1, S12], [S12.T, R1]])
    Phi = Phi - eM * V1.T @ W @ V1
    Gam = Ee.T @ P2.T + Ed.T @ P3.T
    F = Ac[:, :8] @ Ee + Ac[:, 8:] @ Eh - Ed
    Phi = Phi + Gam @ F + F.T @ Gam.T
    Z = np.vstack([Ee, Eh])
    rho = R.sum(axis=1)
    rows = list(UNCERTAIN_ROWS)
    Dg = sum(tau[k] * rho[i] * R[i] for k, i in enumerate(rows))
    Phi = Phi + Z.T @ np.diag(Dg) @ Z
    GE = Gam[:, rows]
    return np.block([[Phi, GE], [GE.T, -np.diag(tau)]])


def recheck_sampled(mats: dict, taus: list, ldi: list, lam: float, hm: float, hM: float, T: float,
                    vertices: np.ndarray) -> dict:
    """Solver-independent re-check (module docstring, 6), in the LMI's coordinates (box-normalised,
    so the box is the unit box); ``ok`` only with margins.

    Parameters
    ----------
    mats : dict
        ``P``, ``S0``, ``S1``, ``R0``, ``R1``, ``S12``, ``P2``, ``P3`` (8, 8).
    taus : list of (4,) arrays
        Multipliers, one per LDI vertex.
    ldi : list of (Ac, R)
        The (8, 16) interval Jacobians, one per sector vertex.
    lam : float
        Decay rate [1/s].
    hm, hM : float
        Delay bounds [s].
    T : float
        Sample period [s].
    vertices : (k, 8) array
        Region vertices.

    Returns
    -------
    dict
        ``lmi_margin``, ``P_min_eig``, ``weights_min_eig`` (S0, S1, R0, R1, the reciprocally convex
        block), ``tau_min``, ``box_margin``, ``P0`` (list), ``start`` constants, ``region_factor``
        and ``ok``.
    """
    mats = {k: (0.5 * (v + v.T) if k in ("P", "S0", "S1", "R0", "R1") else v) for k, v in mats.items()}
    out = {"lmi_margin": np.inf}
    for (Ac, R), tau in zip(ldi, taus):
        M = _lmi_numpy(mats, np.asarray(tau, float), Ac, R, lam, hm, hM)
        M = 0.5 * (M + M.T)
        # Jacobi congruence (sign-preserving: M < 0 iff D M D < 0), so that the blocks' very
        # different scales (P against h^2 R) do not hide the margin under the largest block
        d = 1.0 / np.sqrt(np.maximum(np.abs(np.diag(M)), 1e-300))
        M = M * d[:, None] * d[None, :]
        margin = -np.linalg.eigvalsh(M).max() / max(np.linalg.norm(M, 2), 1e-300)
        out["lmi_margin"] = min(out["lmi_margin"], float(margin))
    P = mats["P"]
    out["P_min_eig"] = float(np.linalg.eigvalsh(P).min())
    W = np.block([[mats["R1"], mats["S12"]], [mats["S12"].T, mats["R1"]]])
    weights = [mats["S1"], mats["R1"], W] + ([mats["S0"], mats["R0"]] if hm > 0 else [])
    out["weights_min_eig"] = float(min(np.linalg.eigvalsh(0.5 * (X + X.T)).min() for X in weights))
    out["tau_min"] = float(min(np.min(t) for t in taus))
    ok_pd = out["P_min_eig"] > 0.0 and out["weights_min_eig"] > 0.0
    if ok_pd:
        out["box_margin"] = float(np.min(1.0 - np.diag(np.linalg.inv(P))))
        P0, consts = start_bound(mats, ldi, hm, T)
        out["start"] = consts
        out["P0"] = P0
        lv = float(np.max(np.einsum("ki,ij,kj->k", vertices, P0, vertices)))
        out["region_factor"] = float(1.0 / np.sqrt(lv) * (1.0 - 1e-6)) if lv > 0 else 0.0
        out["P0_min_eig"] = float(np.linalg.eigvalsh(0.5 * (P0 + P0.T) - P).min())   # P0 >= P
    else:
        out.update(box_margin=-np.inf, region_factor=0.0, P0_min_eig=-np.inf)
    out["ok"] = bool(out["lmi_margin"] > RECHECK_LMI_MARGIN and ok_pd and out["tau_min"] > 0.0
                     and out["box_margin"] > RECHECK_REL_MARGIN and out["P0_min_eig"] >= -1e-12 * np.linalg.norm(P, 2))
    return out


class _SampledSdp:
    """Step 3's LMIs as one parametrised (DPP) cvxpy problem in box-normalised coordinates;
    maximises the region in {e^T (P + T S1 + tau S0) e <= 1} (the linear part of P0; the exact
    P0 is computed after the solve)."""

    def __init__(self, hm: float, hM: float, T: float, n_vertices: int = 2):
        import cvxpy as cp

        self.cp, self.hm, self.hM = cp, hm, hM
        n, k = 8, len(UNCERTAIN_ROWS)
        nb, Ee, Em, Eh, EM, Ed = _blocks(hm)
        sym = lambda: cp.Variable((n, n), symmetric=True)  # noqa: E731
        self.v = {"P": sym(), "S0": sym(), "S1": sym(), "R0": sym(), "R1": sym(),
                  "S12": cp.Variable((n, n)), "P2": cp.Variable((n, n)), "P3": cp.Variable((n, n))}
        v = self.v
        self.taus = [cp.Variable(k, nonneg=True) for _ in range(n_vertices)]
        self.s = cp.Variable()
        self.Ac = [cp.Parameter((n, 2 * n)) for _ in range(n_vertices)]
        self.D = [[cp.Parameter(2 * n, nonneg=True) for _ in range(k)] for _ in range(n_vertices)]
        self.lam = cp.Parameter(nonneg=True)
        self.em = cp.Parameter(nonneg=True)
        self.eM = cp.Parameter(nonneg=True)
        self.VV = cp.Parameter((64, n * n))
        self.eps = cp.Parameter(nonneg=True)     # strictness, relative to the scale of the LDI
        I = np.eye(n)
        P, S0, S1, R0, R1, S12, P2, P3 = (v[x] for x in ("P", "S0", "S1", "R0", "R1", "S12", "P2", "P3"))
        W = cp.bmat([[R1, S12], [S12.T, R1]])
        cons = [P >> 1e-6 * I, S1 >> PSD_FLOOR * I, R1 >> PSD_FLOOR * I, W >> PSD_FLOOR * np.eye(2 * n)]
        if hm > 0:
            cons += [S0 >> PSD_FLOOR * I, R0 >> PSD_FLOOR * I]
        Phi0 = Ee.T @ P @ Ed + Ed.T @ P @ Ee + 2 * self.lam * (Ee.T @ P @ Ee)
        if hm > 0:
            Phi0 = Phi0 + Ee.T @ S0 @ Ee - self.em * (Em.T @ (S0 - S1) @ Em) - self.em * ((Ee - Em).T @ R0 @ (Ee - Em))
        else:
            Phi0 = Phi0 + Ee.T @ S1 @ Ee
        V1 = np.vstack([Em - Eh, Eh - EM])
        Phi0 = Phi0 - self.eM * (EM.T @ S1 @ EM) + Ed.T @ (hm ** 2 * R0 + (hM - hm) ** 2 * R1) @ Ed \
            - self.eM * (V1.T @ W @ V1)
        Gam = Ee.T @ P2.T + Ed.T @ P3.T
        Z = np.vstack([Ee, Eh])
        rows = list(UNCERTAIN_ROWS)
        Sel = np.eye(n)[:, rows]
        for Ac, D, tau in zip(self.Ac, self.D, self.taus):
            F = Ac @ Z - Ed
            Phi = Phi0 + Gam @ F + F.T @ Gam.T + Z.T @ sum(tau[j] * cp.diag(D[j]) for j in range(k)) @ Z
            GE = Gam @ Sel
            M = cp.bmat([[Phi, GE], [GE.T, -cp.diag(tau)]])
            cons += [0.5 * (M + M.T) << -self.eps * np.eye(nb * n + k), tau >= 1e-9]
        for j in range(n):
            ej = np.zeros((n, 1))
            ej[j] = 1.0
            cons.append(cp.bmat([[P, ej], [ej.T, (1.0 - 1e-6) * np.ones((1, 1))]]) >> 0)
        Plin = P + T * S1 + (hm * S0 if hm > 0 else 0)
        cons.append(self.VV @ cp.vec(Plin, order="C") <= self.s)
        self.prob = cp.Problem(cp.Minimize(self.s), cons)

    def solve(self, ldi_z, lam, vertices_z):
        """(mats, taus, solver, status); mats None when there is no solution."""
        cp = self.cp
        # columns 0-7 act on e, 8-15 on e(t - h): F = Ac[:, :8] e + Ac[:, 8:] e_h - e'
        self.eps.value = load_ldi(ldi_z, self.Ac, self.D)
        self.lam.value = lam
        self.em.value = float(np.exp(-2 * lam * self.hm))
        self.eM.value = float(np.exp(-2 * lam * self.hM))
        self.VV.value = np.einsum("ki,kj->kij", vertices_z, vertices_z).reshape(len(vertices_z), -1)
        solver = "CLARABEL"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:      # (SCS as a fallback took ~40 s per SDP here and never passed the re-check)
                self.prob.solve(solver=cp.CLARABEL, **CLARABEL_SETTINGS)
            except cp.error.SolverError:
                return None, None, solver, "solver_error"
        status = self.prob.status
        if status not in ("optimal", "optimal_inaccurate") or self.v["P"].value is None:
            return None, None, solver, status
        mats = {k: np.array(x.value, float) for k, x in self.v.items() if x.value is not None}
        for k in ("S0", "R0"):
            mats.setdefault(k, np.zeros((8, 8)))
        return mats, [t.value.copy() for t in self.taus], solver, status


@dataclass(frozen=True, slots=True)
class SampledCertificate(EllipsoidSet):
    """A certified set of initial states {e^T P e <= 1} of the sampled, delayed loop (module
    docstring), or why there is none; the interface of :class:`.roa.RoaCertificate`.

    Attributes
    ----------
    status : str
        ``"certified"``, ``"not_certified"`` or ``"inconclusive"``.
    P : (8, 8) array or None
        P0 of step 4: the set of certified initial states.
    lyapunov_P : (8, 8) array or None
        The P of the functional: e(t)^T P e(t) <= exp(-2 rate (t - lag)) e(0)^T P0 e(0).
    rate : float
        Certified decay rate lambda [1/s].
    lag : float
        The latency tau [s] from which the decay is counted (``overshoot`` = exp(2 rate lag)).
    region_factor : float
        t with t x requirements.region inside {e^T P0 e <= 1}.
    box_halfwidths : (8,) array or None
        The box B.
    timing : dict
        ``rate_hz``, ``delay_s``, ``period_s``, ``h_min_s``, ``h_max_s`` (the delay bound used),
        the functional and the LMI sizes.
    tau : list or None
        The LMI multipliers per sector vertex.
    assumptions, recheck : dict
        :func:`sampled_assumptions` and :func:`recheck_sampled` (scalars).
    solver, solver_status, detail : str
        The SDP solver, its last status, and what was proved (or why not).
    solve_time : float
        Wall-clock time of the search [s].
    centre : None
        The set is about e = 0 (the interface of :class:`.roa.RoaCertificate`).
    over_range : dict
        Empty (the nominal plant only).
    method : str
        ``"sampled_lkf"`` (``region.method`` in the report).
    """

    status: str
    P: np.ndarray | None = None
    lyapunov_P: np.ndarray | None = None
    rate: float = 0.0
    lag: float = 0.0
    region_factor: float = 0.0
    box_halfwidths: np.ndarray | None = None
    timing: dict = field(default_factory=dict)
    tau: list | None = None
    assumptions: dict = field(default_factory=dict)
    recheck: dict = field(default_factory=dict)
    solver: str = ""
    solver_status: str = ""
    solve_time: float = 0.0
    detail: str = ""
    centre: None = None
    over_range: dict = field(default_factory=dict)
    method: str = METHOD

    @property
    def certified(self) -> bool:
        """True when ``status == "certified"``.
        """
        return self.status == "certified"

    @property
    def overshoot(self) -> float:
        """exp(2 rate lag): the factor the hold's latency costs on the V-decay envelope.
        """
        return float(np.exp(2.0 * self.rate * self.lag))


def _timing_record(timing: ControllerTiming, hm: float, hM: float) -> dict:
    nb = 5 if hm > 0 else 4
    return {"rate_hz": timing.rate_hz, "delay_s": timing.delay_s, "period_s": timing.period,
            "h_min_s": hm, "h_max_s": hM,
            "model": "every tier sampled at rate_hz, commands applied delay_s late and held: u(t) = k(e(t - h(t))), "
                     "h(t) = t - t_k in [h_min_s, h_max_s]",
            "functional": "Lyapunov-Krasovskii (input-delay approach): e^T P e + S0/S1 integrals + R0/R1 double "
                          "integrals, Jensen and reciprocally convex bounds, descriptor form",
            "lmi_size": nb * 8 + len(UNCERTAIN_ROWS), "lmi_count": 2}


def certify_sampled(vehicle: Vehicle, gains: Gains, region: Region, rate: float, timing: ControllerTiming, *,
                    thrust_max: float | None = None, thrust_min: float | None = None,
                    moment_max: float | None = None, split: str, n_grid: int = 6, rounds: int = 2,
                    golden_steps: int = 4) -> SampledCertificate:
    """Search for the certificate of the module docstring that covers the most of ``region``
    (box search as :func:`.roa.certify_hover`: the box shape of the linear Lyapunov ellipsoid,
    a log grid and golden section over its scale, then a reshape to the best set's bounding box).

    Parameters
    ----------
    vehicle : Vehicle
        Plant and controller model.
    gains : Gains
        The cascade's gains.
    region : Region
        The required region.
    rate : float
        Decay rate lambda [1/s] to certify.
    timing : ControllerTiming
        The sampled controller (rate and latency).
    thrust_max, thrust_min : float, optional
        Thrust limits [N].
    moment_max : float, optional
        Moment limit [N m].
    split : str
        ``"paper"`` or ``"mass_weighted"``.
    n_grid, rounds, golden_steps : int
        Search effort (as :func:`.roa.certify_hover`).

    Returns
    -------
    SampledCertificate
        Certified (re-checked), not certified (the LMI infeasible on every box) or inconclusive
        (a solver failure or a failed re-check).
    """
    t0 = time.perf_counter()
    hm, T = float(timing.delay_s), float(timing.period)
    hM = hm + T
    rec = _timing_record(timing, hm, hM)
    vertices = region_vertices(region)
    shape = box_shape(vehicle, gains, vertices, split)
    if shape is None:
        return SampledCertificate("not_certified", timing=rec, solve_time=time.perf_counter() - t0,
                                  detail="the hover linearisation is not asymptotically stable")
    lin = linear_sampled_radius(vehicle, gains, timing, split)
    rec["linearisation"] = lin
    if not lin["rate"] > rate * (1.0 + 1e-9):
        return SampledCertificate("not_certified", timing=rec, solve_time=time.perf_counter() - t0,
                                  detail=(f"the sampled loop linearised at hover decays at most at {lin['rate']:.4g} 1/s "
                                          f"(exact discretisation, spectral radius {lin['spectral_radius']:.6g} per "
                                          f"{1e3 * T:.4g} ms sample) < the rate {rate} 1/s: no certificate exists"))
    sdp = _SampledSdp(hm, hM, T)
    best, statuses = None, []

    def attempt(s, shape):
        nonlocal best
        b = s * shape
        try:
            ldi = sampled_jacobian(b, vehicle, gains, split)
        except (ZeroDivisionError, ValueError):
            statuses.append(("", "no_enclosure"))
            return -np.inf
        ldi_z = [((Ac * np.concatenate([b, b])[None, :]) / b[:, None], (R * np.concatenate([b, b])[None, :]) / b[:, None])
                 for Ac, R in ldi]
        vz = vertices / b
        mats, taus, solver, status = sdp.solve(ldi_z, rate, vz)
        statuses.append((solver, status))
        if mats is None:
            return -np.inf
        chk = recheck_sampled(mats, taus, ldi_z, rate, hm, hM, T, vz)
        if not chk["ok"]:
            statuses.append((solver, "recheck_failed"))
            return -np.inf
        t = chk["region_factor"]
        if best is None or t > best[0]:
            best = (t, mats, taus, b, solver, status, chk)
        return t

    for _ in range(rounds):
        s_max = _largest_valid_scale_sampled(shape, vehicle, gains, thrust_max, thrust_min, moment_max, split)
        if s_max is None:
            break
        search_scale(lambda s: attempt(s, shape), s_max, n_grid, golden_steps)
        if best is None:
            break
        Pe = best[1]["P"] / best[3][None, :] / best[3][:, None]
        shape = np.sqrt(np.diag(np.linalg.inv(Pe)))
    elapsed = time.perf_counter() - t0
    what = (f"the sampled loop ({timing.rate_hz:g} Hz, {1e3 * timing.delay_s:.4g} ms latency: input delay "
            f"h in [{1e3 * hm:.4g}, {1e3 * hM:.4g}] ms)")
    if best is None:
        numerical = [st for _, st in statuses if st in ("solver_error", "recheck_failed")]
        if numerical:
            return SampledCertificate("inconclusive", timing=rec, solve_time=elapsed,
                                      detail=f"no certificate of {what}: {len(numerical)} of {len(statuses)} SDP "
                                             "attempts failed numerically or failed the re-check, the others were "
                                             "infeasible")
        return SampledCertificate("not_certified", timing=rec, solve_time=elapsed,
                                  detail=f"no box admits a Lyapunov-Krasovskii functional with decay rate {rate} 1/s "
                                         f"for {what} (LMI infeasible on all {len(statuses)} boxes tried)")
    t, mats, taus, b, solver, status, chk = best
    D = 1.0 / b
    P0 = chk["P0"] * D[None, :] * D[:, None]
    Pl = mats["P"] * D[None, :] * D[:, None]
    asm = sampled_assumptions(b, vehicle, gains, thrust_max=thrust_max, thrust_min=thrust_min,
                              moment_max=moment_max, split=split)
    rc = {k: v for k, v in chk.items() if k != "P0"}
    if not asm["ok"]:   # the search only tries boxes where they hold; a failure here is a bug
        return SampledCertificate("inconclusive", timing=rec, solve_time=elapsed,
                                  detail=f"the box of {what} fails its assumptions: {asm['why']}")
    return SampledCertificate(
        "certified", P=P0, lyapunov_P=Pl, rate=float(rate), lag=hm, region_factor=float(t), box_halfwidths=b,
        timing=rec, tau=[np.asarray(x) for x in taus], assumptions=asm, recheck=rc, solver=solver,
        solver_status=status, solve_time=elapsed,
        detail=(f"Lyapunov-Krasovskii functional of {what} on an interval LDI over the box (e, e(t - h)); "
                f"{len(statuses)} SDPs, best re-checked with numpy; start bound P0 (mu = {chk['start']['mu']:.4g} "
                f"1/s over the latency): e^T P e <= exp(-2 rate (t - {1e3 * hm:.4g} ms)) e(0)^T P0 e(0)"))


def _largest_valid_scale_sampled(shape, vehicle, gains, thrust_max, thrust_min, moment_max, split):
    """Largest s with :func:`sampled_assumptions` valid on s * shape (bisection on a log scale)."""
    return largest_valid_scale(shape, lambda b: sampled_assumptions(
        b, vehicle, gains, thrust_max=thrust_max, thrust_min=thrust_min, moment_max=moment_max, split=split)["ok"])
