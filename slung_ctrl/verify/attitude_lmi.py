"""The hover attitude certificate: a region-of-attraction level of the 4-state loop, re-checked with numpy.

:func:`hover_roa_certificate` certifies a sublevel {x^T P x <= gamma} of the 4-state load-attitude /
quadrotor-attitude loop at hover inside the region of attraction, for a fixed P. The loop is
a Lur'e system x' = A0 x + B1 w1 + B2 w2, w1 = sin(psi), psi = phi_Q - phi_L,
w2 = asin(sat(v)), v = -k_p^L phi_L - k_d^L phidot_L. The plane (psi, v) is covered by an
inner box, certified by the S-procedure with the sector bounds of w1 and w2 there, and by
cells on which w1 and w2 lie between two parallel lines; each cell is one small LMI in
(1, x, w) (S-procedure with products of the cell, line and level constraints) that returns
the level it certifies. Cells are refined where the level is smallest. Each cell LMI is
re-checked with numpy at the returned multipliers (the level is recomputed from them by a
Schur complement, with the margin); these 7x7 checks are not done in rationals.

Solvers are reached through cvxpy (imported inside the functions) by :func:`.lmi.solve`
(CLARABEL, then SCS); the solver status is never trusted. Used by its tests and by
``analysis/bench/bench_roa_drake.py``; the gate's region certificate is :mod:`.roa`.
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, ShapeError
from ..params import Gains, Vehicle
from .lmi import RECHECK_MARGIN, scalar_gain_pair, solve
from .results import Certificate

__all__ = [
    "HoverLure", "hover_lure", "hover_attitude_rhs", "hover_vdot", "hover_lyapunov_P",
    "hover_roa_certificate", "sampled_vdot_check", "violation_level", "vdot_witness", "hover_search_P",
]


def _cp():
    import cvxpy as cp  # lazy: cvxpy costs ~0.7 s to import

    return cp


#: CLARABEL tolerances for the cell LMIs: the a-posteriori re-check, not the solver accuracy,
#: decides, and an interior point that stops early keeps a margin inside the PSD cone.
_LOOSE = {"tol_gap_abs": 1e-6, "tol_gap_rel": 1e-6, "tol_feas": 1e-8}


@dataclass(frozen=True, slots=True, kw_only=True)
class HoverLure:
    """Lur'e form of the hover load-attitude / quadrotor-attitude loop, x = (phi_L, phidot_L,
    phi_Q, phidot_Q) [rad, rad/s]:  x' = A0 x + B1 sin(c_psi.x) + B2 asin(sat(c_v.x)).

    Attributes
    ----------
    A0 : (4, 4) array
    B1, B2, c_psi, c_v : (4,) arrays
    A : (4, 4) array
        Linearisation A0 + B1 c_psi^T + B2 c_v^T.
    kappa : float
        f/(m_Q l) [1/s^2] at the fixed thrust.
    """

    A0: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    c_psi: np.ndarray
    c_v: np.ndarray
    A: np.ndarray
    kappa: float

    def rhs(self, x: np.ndarray) -> np.ndarray:
        """x' of the Lur'e form, x of shape (..., 4).

        Parameters
        ----------
        x : (..., 4) array
            (phi_L, phidot_L, phi_Q, phidot_Q) [rad, rad/s].

        Returns
        -------
        (..., 4) array
            x'.
        """
        x = np.asarray(x, dtype=float)
        w1 = np.sin(x @ self.c_psi)
        w2 = np.arcsin(np.clip(x @ self.c_v, -1.0, 1.0))
        return x @ self.A0.T + w1[..., None] * self.B1 + w2[..., None] * self.B2


def _hover_data(vehicle: Vehicle, gains: Gains, thrust: float | None):
    mq, l = float(vehicle.quad_mass), float(vehicle.cable_length)
    f = float(vehicle.hover_thrust) if thrust is None else float(thrust)
    if not (math.isfinite(f) and f > 0):
        raise ConfigError(f"`thrust` must be a finite thrust > 0 N, got {thrust!r}.")
    kpQ, kdQ = scalar_gain_pair(gains.quad_attitude)
    kpL, kdL = scalar_gain_pair(gains.load_attitude)
    return f, f / (mq * l), kpQ, kdQ, kpL, kdL


def hover_lure(vehicle: Vehicle, gains: Gains, *, thrust: float | None = None) -> HoverLure:
    """Lur'e form of the hover attitude loop (phi_L^d = 0, f fixed, default (m_Q + m_L) g).

    phiddot_L = kappa sin(phi_Q - phi_L) (19 corrected, M2); phi_Q^c = phi_L + asin(sat(v)),
    v = -k_p^L phi_L - k_d^L phidot_L (29, with the saturation the controller applies outside
    |v| < 1); phiddot_Q = -k_p^Q (phi_Q - phi_Q^c) - k_d^Q phidot_Q (25-26).

    Parameters
    ----------
    vehicle : Vehicle
        The plant (planar, scalar fields).
    gains : Gains
        Tiers 1-2 are used.
    thrust : float, optional
        Fixed f [N]; default (m_Q + m_L) g.

    Returns
    -------
    HoverLure
        Read-only arrays.
    """
    f, kappa, kpQ, kdQ, kpL, kdL = _hover_data(vehicle, gains, thrust)
    A0 = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], [kpQ, 0.0, -kpQ, -kdQ]])
    B1 = np.array([0.0, kappa, 0.0, 0.0])
    B2 = np.array([0.0, 0.0, 0.0, kpQ])
    c_psi = np.array([-1.0, 0.0, 1.0, 0.0])
    c_v = np.array([-kpL, -kdL, 0.0, 0.0])
    A = A0 + np.outer(B1, c_psi) + np.outer(B2, c_v)
    for a in (A0, B1, B2, c_psi, c_v, A):
        a.setflags(write=False)
    return HoverLure(A0=A0, B1=B1, B2=B2, c_psi=c_psi, c_v=c_v, A=A, kappa=kappa)


def hover_attitude_rhs(x: np.ndarray, vehicle: Vehicle, gains: Gains, *, thrust: float | None = None) -> np.ndarray:
    """True x' of the hover attitude loop through the planar model (independent of the Lur'e form).

    The state x = (phi_L, phidot_L, phi_Q, phidot_Q), shape (..., 4), is embedded in the
    planar taut state and passed to :func:`slung_ctrl.models.planar.rhs` with u = [f, M],
    M = J_Q(-k_p^Q(phi_Q - phi_Q^c) - k_d^Q phidot_Q) (25) and phi_Q^c = phi_L + asin(sat(v)).

    Parameters
    ----------
    x : (..., 4) array
        (phi_L, phidot_L, phi_Q, phidot_Q) [rad, rad/s].
    vehicle : Vehicle
        The plant (planar, scalar fields).
    gains : Gains
        Tiers 1-2 are used.
    thrust : float, optional
        Fixed f [N]; default (m_Q + m_L) g.

    Returns
    -------
    (..., 4) array
        x'.

    Raises
    ------
    ShapeError
        ``x`` is not of shape (..., 4).
    """
    from ..models import planar

    f, _, kpQ, kdQ, kpL, kdL = _hover_data(vehicle, gains, thrust)
    x = np.asarray(x, dtype=float)
    if x.ndim == 0 or x.shape[-1] != 4:
        raise ShapeError(f"`x` must have shape (..., 4), got {x.shape}.")
    X = np.zeros(x.shape[:-1] + (planar.N_X,))
    X[..., planar.PHI_L], X[..., planar.DPHI_L] = x[..., 0], x[..., 1]
    X[..., planar.PHI_Q], X[..., planar.DPHI_Q] = x[..., 2], x[..., 3]
    v = -kpL * x[..., 0] - kdL * x[..., 1]
    phi_c = x[..., 0] + np.arcsin(np.clip(v, -1.0, 1.0))
    J = vehicle.planar_inertia
    M = J * (-kpQ * (x[..., 2] - phi_c) - kdQ * x[..., 3])
    u = np.stack([np.full(x.shape[:-1], f), M], axis=-1)
    d = planar.rhs(X, u, vehicle)
    return np.stack([d[..., planar.PHI_L], d[..., planar.DPHI_L], d[..., planar.PHI_Q], d[..., planar.DPHI_Q]], -1)


def hover_vdot(x: np.ndarray, P: np.ndarray, vehicle: Vehicle, gains: Gains, *, thrust: float | None = None,
               model: str = "true") -> np.ndarray:
    """Vdot = 2 x^T P x' of V = x^T P x, shape (...,).

    Parameters
    ----------
    x : (..., 4) array
        (phi_L, phidot_L, phi_Q, phidot_Q) [rad, rad/s].
    P : (4, 4) array
        V = x^T P x.
    vehicle : Vehicle
        The plant (planar, scalar fields).
    gains : Gains
        Tiers 1-2 are used.
    thrust : float, optional
        Fixed f [N]; default (m_Q + m_L) g.
    model : {"true", "taylor3"}
        "true" uses :func:`hover_attitude_rhs` (sin, asin, sat); "taylor3" replaces
        sin(psi) by psi - psi^3/6 and asin(v) by v + v^3/6 (the unsound polynomial model).

    Returns
    -------
    (...) array
        Vdot.

    Raises
    ------
    ConfigError
        ``model`` is neither ``"true"`` nor ``"taylor3"``.
    """
    x = np.asarray(x, dtype=float)
    P = np.asarray(P, dtype=float)
    if model == "true":
        xd = hover_attitude_rhs(x, vehicle, gains, thrust=thrust)
    elif model == "taylor3":
        L = hover_lure(vehicle, gains, thrust=thrust)
        psi, v = x @ L.c_psi, x @ L.c_v
        xd = x @ L.A0.T + (psi - psi**3 / 6)[..., None] * L.B1 + (v + v**3 / 6)[..., None] * L.B2
    else:
        raise ConfigError(f"`model` must be 'true' or 'taylor3', got {model!r}.")
    return 2.0 * np.einsum("...i,ij,...j->...", x, P, xd)


def hover_lyapunov_P(vehicle: Vehicle, gains: Gains, *, thrust: float | None = None) -> np.ndarray:
    """P of A^T P + P A = -I for the linearisation A (the fixed V of the benchmark), (4, 4).

    Parameters
    ----------
    vehicle : Vehicle
        The plant (planar, scalar fields).
    gains : Gains
        Tiers 1-2 are used.
    thrust : float, optional
        Fixed f [N]; default (m_Q + m_L) g.

    Returns
    -------
    (4, 4) array
        Symmetric P.

    Raises
    ------
    ConfigError
        The linearisation is not Hurwitz.
    """
    import scipy.linalg as sla

    A = hover_lure(vehicle, gains, thrust=thrust).A
    if np.max(np.linalg.eigvals(A).real) >= 0:
        raise ConfigError("the hover linearisation is not Hurwitz for these gains, so no Lyapunov P exists.")
    P = sla.solve_continuous_lyapunov(A.T, -np.eye(4))
    return 0.5 * (P + P.T)


def _whiten(P: np.ndarray):
    P = np.asarray(P, dtype=float)
    if P.shape != (4, 4) or not np.all(np.isfinite(P)):
        raise ShapeError(f"`P` must be a finite (4, 4) matrix, got shape {P.shape}.")
    P = 0.5 * (P + P.T)
    try:
        L = np.linalg.cholesky(P)
    except np.linalg.LinAlgError:
        raise ConfigError("`P` must be positive definite.") from None
    return P, np.linalg.inv(L.T)  # x = T u gives V = |u|^2


def violation_level(vehicle: Vehicle, gains: Gains, P: np.ndarray, *, thrust: float | None = None,
                    level_cap: float = 1e3, n_dirs: int = 2000, seed: int = 0) -> tuple[float, np.ndarray | None]:
    """Smallest V found with Vdot > 0: an upper bound on any certifiable level of V = x^T P x.

    Scans rays x = r T u (|u| = 1, so V = r^2) on a geometric grid of r, bisects the first
    crossing on the best rays, then polishes with SLSQP (min V subject to Vdot >= 0, exact
    gradients of the Lur'e form); the state returned is pushed outward along its ray until the
    TRUE Vdot (:func:`hover_vdot`, planar model) is > 0 strictly.

    Parameters
    ----------
    vehicle : Vehicle
        The plant (planar, scalar fields).
    gains : Gains
        Tiers 1-2 are used.
    P : (4, 4) array
        V = x^T P x.
    thrust : float, optional
        Fixed f [N]; default (m_Q + m_L) g.
    level_cap : float
        Largest level searched (default 1e3).
    n_dirs : int
        Number of random ray directions (default 2000).
    seed : int
        Random seed (default 0).

    Returns
    -------
    (level, x)
        V(x) = level and true Vdot(x) > 0; (inf, None) when no violation is found below
        ``level_cap``.
    """
    from scipy.optimize import minimize

    P, T = _whiten(P)
    lure = hover_lure(vehicle, gains, thrust=thrust)

    def vdot_l(x):  # Lur'e form: equal to the true dynamics, and cheap
        return 2.0 * np.einsum("...i,ij,...j->...", x, P, lure.rhs(x))

    rng = np.random.default_rng(seed)
    U = rng.normal(size=(n_dirs, 4))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    X = U @ T.T  # V = 1 on every ray
    radii = np.geomspace(1e-2, math.sqrt(level_cap), 160)
    # Per ray, also the radii just past |v| = 1, where asin(sat(v)) has its kink: violations
    # can hide in a thin shell there that the geometric grid steps over.
    v1 = np.abs(X @ lure.c_v)
    rk = np.where(v1 > 0, 1.0 / np.maximum(v1, 1e-300), np.inf)[None, :] * (1.0 + np.array([0.0, 1e-3, 3e-3, 1e-2, 3e-2]))[:, None]
    R = np.concatenate([np.broadcast_to(radii[:, None], (radii.size, n_dirs)), rk], axis=0)
    R = np.where(R <= math.sqrt(level_cap), R, np.inf)
    R.sort(axis=0)
    fin = np.isfinite(R)
    pos = np.zeros(R.shape, dtype=bool)
    pos[fin] = vdot_l(np.where(fin, R, 0.0)[..., None] * X[None])[fin] > 0
    if not np.any(pos):
        return math.inf, None
    first = np.where(pos.any(axis=0), pos.argmax(axis=0), R.shape[0])
    hit = first < R.shape[0]
    cols = np.nonzero(hit)[0]
    rh = R[first[cols], cols]
    order = cols[np.argsort(rh)[:8]]
    rhi = R[first[order], order]
    rlo = np.where(first[order] > 0, R[np.maximum(first[order] - 1, 0), order], 0.0)
    Xs = X[order]
    for _ in range(50):  # bisection of the first crossing on each ray (vectorised)
        rm = 0.5 * (rlo + rhi)
        up = vdot_l(rm[:, None] * Xs) > 0
        rhi, rlo = np.where(up, rm, rhi), np.where(up, rlo, rm)

    def grad_vd(y):
        psi, v = y @ lure.c_psi, y @ lure.c_v
        dv = 1.0 / math.sqrt(1.0 - v * v) if abs(v) < 1.0 else 0.0
        J = lure.A0 + math.cos(psi) * np.outer(lure.B1, lure.c_psi) + dv * np.outer(lure.B2, lure.c_v)
        return 2.0 * (P @ lure.rhs(y) + J.T @ (P @ y))

    def true_vd(y):
        return float(hover_vdot(y, P, vehicle, gains, thrust=thrust))

    best, best_x = math.inf, None
    for j in np.argsort(rhi)[:3]:
        res = minimize(lambda y: float(y @ P @ y), rhi[j] * Xs[j], jac=lambda y: 2.0 * (P @ y), method="SLSQP",
                       constraints=[{"type": "ineq", "fun": lambda y: float(vdot_l(y)), "jac": grad_vd}],
                       options={"ftol": 1e-15, "maxiter": 200})
        for y in (np.asarray(res.x, dtype=float), rhi[j] * Xs[j]):
            for d in (0.0, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4):  # make Vdot > 0 strict
                yy = y * (1.0 + d)
                if true_vd(yy) > 0:
                    if 0 < float(yy @ P @ yy) < best:
                        best, best_x = float(yy @ P @ yy), yy
                    break
    return best, best_x


def hover_search_P(vehicle: Vehicle, gains: Gains, P_ref: np.ndarray, *, thrust: float | None = None,
                   n_iter: int = 60, seed: int = 0) -> tuple[np.ndarray, np.ndarray, float]:
    """Search a quadratic V' = x^T P' x whose certifiable sublevel set contains a large {x^T P_ref x <= c}.

    P' solves A^T P' + P' A = -diag(q) for the linearisation A; log q is searched (random, then
    local steps) to maximise c = gamma_up(P') / lambda_max(P_ref^-1 P'), with gamma_up from
    :func:`violation_level` (a fast, optimistic upper bound: certify the result with
    :func:`hover_roa_certificate`).

    Parameters
    ----------
    vehicle : Vehicle
        The plant (planar, scalar fields).
    gains : Gains
        Tiers 1-2 are used.
    P_ref : (4, 4) array
        The metric whose sublevel set should be large.
    thrust : float, optional
        Fixed f [N]; default (m_Q + m_L) g.
    n_iter : int
        Search iterations (default 60; the first third random).
    seed : int
        Random seed (default 0).

    Returns
    -------
    (P', q, c)
    """
    import scipy.linalg as sla

    A = hover_lure(vehicle, gains, thrust=thrust).A
    P_ref = 0.5 * (np.asarray(P_ref, dtype=float) + np.asarray(P_ref, dtype=float).T)

    def score(lq):
        Pq = sla.solve_continuous_lyapunov(A.T, -np.diag(np.exp(lq)))
        Pq = 0.5 * (Pq + Pq.T)
        up, _ = violation_level(vehicle, gains, Pq, thrust=thrust, n_dirs=500, seed=seed)
        return up / float(np.max(sla.eigh(Pq, P_ref, eigvals_only=True))), Pq

    rng = np.random.default_rng(seed)
    best_lq = np.zeros(4)
    best_c, best_P = score(best_lq)
    for i in range(n_iter):
        lq = rng.uniform(-3, 3, 4) if i < n_iter // 3 else np.clip(best_lq + rng.normal(0.0, 0.5, 4), -4, 4)
        c, Pq = score(lq)
        if c > best_c:
            best_c, best_lq, best_P = c, lq, Pq
    return best_P, np.exp(best_lq), best_c


def vdot_witness(vehicle: Vehicle, gains: Gains, P: np.ndarray, level: float, *, thrust: float | None = None,
                 n: int = 20000, seed: int = 1) -> tuple[np.ndarray, float]:
    """The sampled point of the shell {V = level} with the largest true Vdot.

    Returns (x, Vdot(x)); Vdot > 0 shows that {V <= level} is not a certified level.

    Parameters
    ----------
    vehicle : Vehicle
        The plant (planar, scalar fields).
    gains : Gains
        Tiers 1-2 are used.
    P : (4, 4) array
        V = x^T P x.
    level : float
        The level of the shell.
    thrust : float, optional
        Fixed f [N]; default (m_Q + m_L) g.
    n : int
        Number of samples (default 20000).
    seed : int
        Random seed (default 1).

    Returns
    -------
    x : (4,) array
        The sample.
    vdot : float
        Its true Vdot.
    """
    P, T = _whiten(P)
    rng = np.random.default_rng(seed)
    U = rng.normal(size=(n, 4))
    U *= math.sqrt(level) / np.linalg.norm(U, axis=1, keepdims=True)
    X = U @ T.T
    d = hover_vdot(X, P, vehicle, gains, thrust=thrust)
    i = int(np.argmax(d))
    return X[i], float(d[i])


def sampled_vdot_check(vehicle: Vehicle, gains: Gains, P: np.ndarray, level: float, *, thrust: float | None = None,
                       n: int = 20000, seed: int = 2) -> dict:
    """Evaluate the TRUE Vdot at sampled states of {V <= level}: half uniform in the ellipsoid,
    half on its boundary.

    Parameters
    ----------
    vehicle : Vehicle
        The plant (planar, scalar fields).
    gains : Gains
        Tiers 1-2 are used.
    P : (4, 4) array
        V = x^T P x.
    level : float
        The level of the set.
    thrust : float, optional
        Fixed f [N]; default (m_Q + m_L) g.
    n : int
        Number of samples (default 20000).
    seed : int
        Random seed (default 2).

    Returns
    -------
    dict
        ``n``, ``n_nonneg`` (samples with Vdot >= 0, must be 0), ``max_ratio`` (max Vdot/V,
        must be < 0), ``passed``.
    """
    P, T = _whiten(P)
    rng = np.random.default_rng(seed)
    U = rng.normal(size=(n, 4))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    r = np.ones(n)
    half = n // 2
    r[:half] = rng.uniform(size=half) ** 0.25  # uniform in the 4-ball
    X = (U * (math.sqrt(level) * r)[:, None]) @ T.T
    V = np.einsum("ni,ij,nj->n", X, P, X)
    d = hover_vdot(X, P, vehicle, gains, thrust=thrust)
    ratio = d / V
    n_bad = int(np.sum(d >= 0))
    return {"n": n, "n_boundary": n - half, "n_nonneg": n_bad, "max_ratio": float(np.max(ratio)),
            "passed": n_bad == 0}


# ---- the cell S-procedure

def _sat_asin(v):
    return np.arcsin(np.clip(v, -1.0, 1.0))


def _lines_sin(a: float, b: float) -> tuple[float, float, float]:
    """sin(p) in [s p + lo, s p + hi] for p in [a, b] (s: chord slope), padded outward."""
    s = (math.sin(b) - math.sin(a)) / (b - a)
    pts = [a, b]
    t = math.acos(min(1.0, max(-1.0, s)))
    k0, k1 = math.floor((a - t) / (2 * math.pi)) - 1, math.ceil((b + t) / (2 * math.pi)) + 1
    for k in range(k0, k1 + 1):  # critical points cos p = s
        for c in (t + 2 * math.pi * k, -t + 2 * math.pi * k):
            if a < c < b:
                pts.append(c)
    h = [math.sin(p) - s * p for p in pts]
    pad = 1e-12 * (1.0 + abs(s) * max(abs(a), abs(b)))
    return s, min(h) - pad, max(h) + pad


def _lines_asin(a: float, b: float) -> tuple[float, float, float]:
    """asin(sat(v)) in [s v + lo, s v + hi] for v in [a, b], padded outward."""
    s = float((_sat_asin(b) - _sat_asin(a)) / (b - a))
    pts = [a, b, -1.0, 1.0]
    if s >= 1.0:  # d/dv asin(v) = 1/sqrt(1 - v^2) = s
        t = math.sqrt(1.0 - 1.0 / (s * s))
        pts += [t, -t]
    pts = [p for p in pts if a <= p <= b]
    h = [float(_sat_asin(p)) - s * p for p in pts]
    pad = 1e-12 * (1.0 + abs(s) * max(abs(a), abs(b)))
    return s, min(h) - pad, max(h) + pad


def _sym_outer(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    M = np.outer(a, b)
    return 0.5 * (M + M.T)


_CELL_KEYS = ("pl", "ph", "vl", "vh", "a1", "b1", "a2", "b2")
_CELL_PAIRS = tuple(itertools.combinations(_CELL_KEYS, 2))


class _CellProblem:
    """max gamma  s.t.  MV - gamma E00 - sigma (Mvd + eps MV) - sum tau_k G_k >= 0 (7x7, in (1, u, w1, w2))."""

    def __init__(self, Au, B1u, B2u, cpsi_u, cv_u, eps):
        cp = _cp()
        n = 7
        F = np.zeros((4, n))
        F[:, 1:5], F[:, 5], F[:, 6] = Au, B1u, B2u
        X = np.zeros((4, n))
        X[:, 1:5] = np.eye(4)
        Mvd = X.T @ F
        self.Mvd = Mvd + Mvd.T
        self.MV = X.T @ X
        self.E00 = np.zeros((n, n))
        self.E00[0, 0] = 1.0
        self.eps = eps
        self.lp = np.r_[0.0, cpsi_u, 0.0, 0.0]
        self.lv = np.r_[0.0, cv_u, 0.0, 0.0]
        self.one = np.eye(n)[0]
        self.w1, self.w2 = np.eye(n)[5], np.eye(n)[6]
        self.G = [cp.Parameter((n, n), symmetric=True) for _ in _CELL_PAIRS]
        self.tau = cp.Variable(len(self.G), nonneg=True)
        self.sig = cp.Variable(nonneg=True)
        self.gam = cp.Variable()
        self.delta = cp.Parameter(nonneg=True, value=0.0)  # built-in margin, used on a retry
        expr = (self.MV - self.gam * self.E00 - self.sig * (self.Mvd + eps * self.MV)
                - sum(self.tau[i] * self.G[i] for i in range(len(self.G))))
        self.prob = cp.Problem(cp.Maximize(self.gam), [expr >> self.delta * np.eye(n), self.gam <= 1e6])
        self.n_solves = 0
        self.n_recheck_fail = 0  # cells whose LMI failed the re-check twice (level -inf)
        self.n_retries = 0
        self.min_rel_margin = math.inf
        self.solver, self.status = "CLARABEL", "not run"

    def mats(self, cell):
        pa, pb, va, vb = cell
        s1, d1l, d1h = _lines_sin(pa, pb)
        s2, d2l, d2h = _lines_asin(va, vb)
        one, lp, lv = self.one, self.lp, self.lv
        d = {"pl": lp - pa * one, "ph": pb * one - lp, "vl": lv - va * one, "vh": vb * one - lv,
             "a1": self.w1 - s1 * lp - d1l * one, "b1": s1 * lp + d1h * one - self.w1,
             "a2": self.w2 - s2 * lv - d2l * one, "b2": s2 * lv + d2h * one - self.w2}
        # Each factor is >= 0 on the cell (with the true w1, w2), so each product is too.
        return [_sym_outer(d[p], d[q]) for p, q in _CELL_PAIRS]

    def level(self, cell) -> float:
        """Level certified on the cell (re-checked), -inf on failure.

        When the solver's multipliers miss the re-check margin (slightly infeasible), the cell
        is solved once more with the margin built into the LMI (3x the re-check margin at the
        scale of the first answer)."""
        G = self.mats(cell)
        for par, M in zip(self.G, G):
            par.value = M
        self.delta.value = 0.0
        for attempt in range(2):
            self.solver, self.status = solve(self.prob, clarabel_opts=_LOOSE)
            self.n_solves += 1
            if self.sig.value is None or self.tau.value is None:
                return -math.inf
            sig, tau = float(self.sig.value), np.asarray(self.tau.value, dtype=float)
            g = self.recheck(G, sig, tau)
            if g > -math.inf:
                return g
            if attempt == 1:
                self.n_recheck_fail += 1
                return g
            self.n_retries += 1
            R = self.MV - max(sig, 0.0) * (self.Mvd + self.eps * self.MV) - np.tensordot(np.maximum(tau, 0.0), np.array(G), axes=1)
            self.delta.value = 3.0 * RECHECK_MARGIN * float(np.linalg.norm(R, 2))
        return -math.inf

    def recheck(self, G, sig: float, tau: np.ndarray) -> float:
        """Numpy re-check: the level gamma for which MV - gamma E00 - sig(.) - sum tau G clears
        the margin (Schur complement on the 6x6 block), verified by eigenvalues."""
        sig = max(sig, 0.0)
        tau = np.maximum(tau, 0.0)  # multipliers must be >= 0 for the S-procedure
        R = self.MV - sig * (self.Mvd + self.eps * self.MV) - np.tensordot(tau, np.array(G), axes=1)
        m = RECHECK_MARGIN * np.linalg.norm(R, 2)
        Rm = R - m * np.eye(7)
        try:
            Lc = np.linalg.cholesky(Rm[1:, 1:])
        except np.linalg.LinAlgError:
            return -math.inf
        y = np.linalg.solve(Lc, Rm[1:, 0])
        gam = float(Rm[0, 0] - y @ y)
        lam = float(np.linalg.eigvalsh(R - gam * self.E00)[0])
        if not lam >= 0.5 * m:
            return -math.inf
        self.min_rel_margin = min(self.min_rel_margin, lam / np.linalg.norm(R, 2))
        return gam


_SINC_ARGMIN = 4.493409457909064  # first positive root of tan(p) = p


def _inner_box(Au, B1u, B2u, cpsi_u, cv_u, eps, p0, v0) -> tuple[bool, float, str]:
    """Homogeneous S-procedure with the sector bounds valid for |psi| <= p0, |v| <= v0.

    Returns (ok, relative margin, solver status)."""
    cp = _cp()
    if p0 <= 0 or v0 <= 0:
        return False, math.nan, "not run"
    # sin(p)/p decreases on [0, 4.4934...] (its first minimum, -0.21723, is the global one).
    pc = min(p0, _SINC_ARGMIN)
    a1, b1 = math.sin(pc) / pc, 1.0
    if v0 <= 1.0:
        a2, b2 = 1.0, math.asin(v0) / v0
    else:
        a2, b2 = min(1.0, math.pi / (2 * v0)), math.pi / 2
    a1, b2 = a1 - 1e-12, b2 + 1e-12
    n = 6
    F = np.zeros((4, n))
    F[:, :4], F[:, 4], F[:, 5] = Au, B1u, B2u
    X = np.zeros((4, n))
    X[:, :4] = np.eye(4)
    Md = X.T @ F
    Md = Md + Md.T
    MV = X.T @ X
    p, v = np.r_[cpsi_u, 0.0, 0.0], np.r_[cv_u, 0.0, 0.0]
    e1, e2 = np.eye(n)[4], np.eye(n)[5]
    S1 = _sym_outer(e1 - a1 * p, b1 * p - e1)
    S2 = _sym_outer(e2 - a2 * v, b2 * v - e2)
    t = cp.Variable(2, nonneg=True)
    s = cp.Variable()
    prob = cp.Problem(cp.Maximize(s), [-(Md + eps * MV) - t[0] * S1 - t[1] * S2 >> s * np.eye(n), s <= 1.0])
    _, status = solve(prob, clarabel_opts=_LOOSE)
    if t.value is None:
        return False, math.nan, status
    tt = np.maximum(np.asarray(t.value, dtype=float), 0.0)
    Rh = -(Md + eps * MV) - tt[0] * S1 - tt[1] * S2
    rel = float(np.linalg.eigvalsh(Rh)[0] / np.linalg.norm(Rh, 2))
    return rel >= RECHECK_MARGIN, rel, status


def _min_q(H: np.ndarray, cell) -> float:
    """min over the box cell of z^T H z (H > 0), exact (interior or an edge)."""
    pa, pb, va, vb = cell
    if pa <= 0 <= pb and va <= 0 <= vb:
        return 0.0
    best = math.inf
    for i, val, lo, hi in ((0, pa, va, vb), (0, pb, va, vb), (1, va, pa, pb), (1, vb, pa, pb)):
        o = 1 - i
        t = min(max(-H[o, i] * val / H[o, o], lo), hi)
        z = np.zeros(2)
        z[i], z[o] = val, t
        best = min(best, float(z @ H @ z))
    return best


def hover_roa_certificate(vehicle: Vehicle, gains: Gains, *, P: np.ndarray | None = None,
                          thrust: float | None = None, level_cap: float = 1e3, time_budget: float = 0.8,
                          rel_gap: float = 1e-3, cell0: float | None = None, min_cell: float | None = None,
                          seed: int = 0) -> Certificate:
    """Certified sublevel {x^T P x <= gamma} of the hover attitude loop inside its region of attraction.

    Method (module docstring, item 3): whiten V to |u|^2; find an upper bound gamma_up (the
    smallest sampled V with Vdot >= 0, :func:`violation_level`), which caps the region;
    certify an inner box |psi| <= p0, |v| <= v0 by sectors (bisection on its size); cover the
    rest of the half plane v >= 0 of (psi, v) (Vdot is even in x) inside the projection of
    {V <= gamma_up} by cells, each giving a re-checked level; split the cell with the lowest
    level until it reaches gamma_up (1 - rel_gap), the cells reach ``min_cell`` or the time
    budget is spent. The certified level is min(gamma_up, levels of the leaf cells).

    Soundness: every point of {V <= level} with v >= 0 lies in the inner box or in a leaf cell
    (cells whose min V exceeds gamma_up are not needed); each cell LMI is re-checked with
    numpy (margin ``RECHECK_MARGIN``), so Vdot <= -eps V < 0 there; points with v < 0 follow
    from Vdot(-x) = Vdot(x).

    Parameters
    ----------
    vehicle, gains
        Plant and gains (tiers 1-2 used).
    P : (4, 4) array, optional
        V = x^T P x; default :func:`hover_lyapunov_P` (A^T P + P A = -I).
    thrust : float, optional
        Fixed f [N]; default (m_Q + m_L) g.
    level_cap : float
        Largest level considered when no violation is found.
    time_budget : float
        Seconds for the cell refinement (the certificate is sound whenever it stops).
    rel_gap : float
        Refinement stops once the level is within this fraction of gamma_up (default 1e-3).
    cell0 : float, optional
        Initial cell half-width in (psi, v) (default 1/5 of the larger half-extent of psi or v
        over the capped set {V <= gamma_up}).
    min_cell : float, optional
        Smallest cell half-width (default 1/200 of that half-extent).
    seed : int
        Random seed of :func:`violation_level` (default 0).

    Returns
    -------
    Certificate
        ``level`` and ``extra`` with ``upper_bound`` (gamma_up), ``witness`` (a state with
        V = gamma_up and Vdot >= 0), ``cells``, ``solves``, ``inner_box`` and ``time_s``.
    """
    t0 = time.perf_counter()
    lure = hover_lure(vehicle, gains, thrust=thrust)
    if np.max(np.linalg.eigvals(lure.A).real) >= 0:
        return Certificate(kind="roa.hover.level", P=P, rate=None, level=None, solver="none", solver_status="not run",
                           recheck_margin=math.nan, certified=False,
                           detail="The hover linearisation is not Hurwitz: no sublevel set can be certified.")
    if P is None:
        P = hover_lyapunov_P(vehicle, gains, thrust=thrust)
    P, T = _whiten(P)
    Ti = np.linalg.inv(T)
    Au, B1u, B2u = Ti @ lure.A0 @ T, Ti @ lure.B1, Ti @ lure.B2
    cpsi_u, cv_u = lure.c_psi @ T, lure.c_v @ T
    lin = Ti @ lure.A @ T
    lin_decay = float(-np.linalg.eigvalsh(lin + lin.T)[-1])  # Vdot_lin <= -lin_decay V
    if not lin_decay > 0:
        return Certificate(kind="roa.hover.level", P=P, rate=None, level=None, solver="none", solver_status="not run",
                           recheck_margin=math.nan, certified=False,
                           detail="V is not a Lyapunov function of the linearisation (A^T P + P A not < 0).")
    eps = 1e-6 * lin_decay
    gup, wit = violation_level(vehicle, gains, P, thrust=thrust, level_cap=level_cap, seed=seed)
    gbox = min(gup, level_cap)
    rp, rv = float(np.linalg.norm(cpsi_u)), float(np.linalg.norm(cv_u))
    pB, vB = rp * math.sqrt(gbox), rv * math.sqrt(gbox)
    Cu = np.vstack([cpsi_u, cv_u])
    H = np.linalg.inv(Cu @ Cu.T)  # min of V over the fibre {psi, v fixed} is z^T H z

    # Inner box: bisection on its size relative to the projection of {V <= gbox}.
    lo, hi, inner_rel, status = 0.0, 1.0, math.nan, "not run"
    for _ in range(20):
        rho = 0.5 * (lo + hi)
        ok, rel, status = _inner_box(Au, B1u, B2u, cpsi_u, cv_u, eps, rho * pB, rho * vB)
        if ok:
            lo, inner_rel = rho, rel
        else:
            hi = rho
        if lo > 0 and hi - lo < 0.02:  # 6 steps when the first box succeeds
            break
    if lo == 0.0:
        return Certificate(kind="roa.hover.level", P=P, rate=None, level=None, solver="CLARABEL", solver_status=status,
                           recheck_margin=math.nan, certified=False,
                           detail="The sector S-procedure certified no neighbourhood of the origin.")
    p0, v0 = lo * pB, lo * vB

    cells = _CellProblem(Au, B1u, B2u, cpsi_u, cv_u, eps)
    h0 = cell0 if cell0 is not None else max(pB, vB) / 5
    hmin = min_cell if min_cell is not None else max(pB, vB) / 200

    def brk(a, b, h):
        k = max(1, int(math.ceil((b - a) / h)))
        return np.linspace(a, b, k + 1)

    pbr = np.unique(np.r_[brk(-pB, -p0, h0), brk(-p0, p0, h0), brk(p0, pB, h0)])
    vbr = np.unique(np.r_[brk(0.0, v0, h0), brk(v0, vB, h0)])
    if v0 < 1.0 < vB:  # no cell straddles the kink of asin(sat(v)) at v = 1 (infinite slope)
        vbr = np.unique(np.r_[vbr[vbr < 1.0], 1.0, vbr[vbr > 1.0]])
    heap: list = []
    for i in range(len(pbr) - 1):
        for j in range(len(vbr) - 1):
            c = (float(pbr[i]), float(pbr[i + 1]), float(vbr[j]), float(vbr[j + 1]))
            if c[0] >= -p0 and c[1] <= p0 and c[3] <= v0:
                continue  # inside the inner box (breakpoints +-p0, v0 are exact grid points)
            if _min_q(H, c) > gbox:
                continue  # no point of {V <= gbox} here
            heapq.heappush(heap, (cells.level(c), c))
    target = gbox * (1 - rel_gap)
    while heap and heap[0][0] < target and time.perf_counter() - t0 < time_budget:
        g, c = heapq.heappop(heap)
        pa, pb, va, vb = c
        if max(pb - pa, vb - va) < hmin:
            heapq.heappush(heap, (g, c))
            break
        pm, vm = 0.5 * (pa + pb), 0.5 * (va + vb)
        for ch in ((pa, pm, va, vm), (pm, pb, va, vm), (pa, pm, vm, vb), (pm, pb, vm, vb)):
            if _min_q(H, ch) > gbox:
                continue
            # The parent's certificate also holds on the child, so the child keeps at least
            # the parent's level (a small cell can be numerically worse conditioned).
            heapq.heappush(heap, (max(g, cells.level(ch)), ch))
    level = min(gbox, heap[0][0]) if heap else gbox
    elapsed = time.perf_counter() - t0
    certified = bool(math.isfinite(level) and level > 0)
    margin = min(inner_rel, cells.min_rel_margin) if cells.n_solves else inner_rel
    return Certificate(
        kind="roa.hover.level", P=P, rate=None, level=level if certified else None, solver=cells.solver,
        solver_status=cells.status, recheck_margin=margin, certified=certified,
        detail=(f"Fixed V = x^T P x; Vdot <= -{eps:.3g} V on {{V <= level}} \\ {{0}}. Inner box |psi| <= {p0:.4g}, "
                f"|v| <= {v0:.4g} by sectors; {len(heap)} leaf cells in (psi, v >= 0), each LMI re-checked with numpy "
                f"(margin {RECHECK_MARGIN:g} relative); upper bound {gup:.6g} from a state with Vdot >= 0."),
        extra={"upper_bound": gup, "witness": None if wit is None else np.asarray(wit).tolist(),
               "cells": len(heap), "solves": cells.n_solves, "recheck_failures": cells.n_recheck_fail,
               "retries": cells.n_retries,
               "inner_box": [p0, v0], "time_s": elapsed, "eps": eps},
    )
