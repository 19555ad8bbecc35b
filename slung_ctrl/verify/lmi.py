"""LMI certificates for the decay rates of Props. 1-2, each re-checked with numpy.

The 4-state hover attitude certificate (a region-of-attraction level of the load-attitude /
quadrotor-attitude loop) lives in :mod:`.attitude_lmi`.

Solvers are reached through cvxpy, imported inside the functions (``import slung_ctrl``
stays fast), with ``cp.CLARABEL`` named explicitly and SCS as the fallback. A solver status
is never trusted: every certificate is re-checked a posteriori

* with numpy eigenvalues at the returned numbers, with a margin far above solver tolerance
  (``RECHECK_MARGIN`` times the matrix scale), and
* for the small rate LMIs also in exact rational arithmetic (``fractions``) on the float
  data,

and a solver failure or a re-check failure gives ``certified=False`` (status
``"inconclusive"``), never a pass.

Certificates
------------
1. :func:`prop1_rate_certificate`: V = z^T P z for (26), eddot_Q = -k_p^Q e_Q - k_d^Q edot_Q,
   with the best decay rate (bisection on lambda in A^T P + P A + 2 lambda P <= 0 with
   I <= P <= t I, minimising t so that P is as well conditioned as possible).
2. :func:`prop2_rate_certificate`: the corrected Prop. 2 (errata P2-2, P2-3). With
   z = [e_L, edot_L, e_Q, edot_Q], (47) reads eddot_L = kappa(-k_p^L e_L - k_d^L edot_L) + X and
   X = kappa delta e_Q with delta = 2 sin(e_Q/2) cos(.)/e_Q in [-1, 1]; with kappa in
   [alpha_min, alpha] the pair (kappa, kappa delta) ranges over the convex hull of the four
   vertices (alpha_min, +-alpha_min), (alpha, +-alpha). The closed loop is affine in that pair,
   so one quadratic V decreasing at all four vertex matrices certifies every (time-varying)
   kappa and delta; tier 1 is (26).
"""

from __future__ import annotations

import math
import warnings
from fractions import Fraction
from typing import Sequence

import numpy as np

from ..errors import ConfigError, ShapeError
from ..params import Gains
from .results import Certificate

__all__ = [
    "RECHECK_MARGIN",
    "common_lyapunov_rate", "recheck_common_lyapunov", "lyapunov_rate_of",
    "prop1_matrix", "prop1_rate_certificate",
    "prop2_vertex_matrices", "prop2_rate_certificate",
    "exact_pd", "solve", "scalar_gain_pair",
]

#: Relative eigenvalue margin of the a-posteriori re-check: an LMI counts as satisfied only
#: when its extreme eigenvalue clears RECHECK_MARGIN * (matrix scale), far above the
#: ~1e-8 relative accuracy of the interior-point solvers.
RECHECK_MARGIN = 1e-7


# --------------------------------------------------------------------------- helpers

def _cp():
    import cvxpy as cp  # lazy: cvxpy costs ~0.7 s to import

    return cp


def solve(prob, *, fallback: bool = True, clarabel_opts: dict | None = None) -> tuple[str, str]:
    """Solve with CLARABEL, then SCS if CLARABEL raises or returns no usable point.

    Returns (solver name(s), status). The status is reported, never trusted.

    Parameters
    ----------
    prob : cvxpy.Problem
        The problem; solved in place (its variables hold the point afterwards).
    fallback : bool
        Try SCS (``max_iters`` 20000) after CLARABEL (default True); False: CLARABEL only.
    clarabel_opts : dict, optional
        Keyword options passed to CLARABEL.

    Returns
    -------
    solver : str
        The solvers tried, joined by ``"->"`` (e.g. ``"CLARABEL->SCS"``).
    status : str
        The last solver's ``prob.status``, or ``"solver_error"`` when no solver returned one.
    """
    cp = _cp()
    tried = []
    for solver in (cp.CLARABEL, cp.SCS) if fallback else (cp.CLARABEL,):
        tried.append(str(solver))
        opts = {"max_iters": 20000} if solver == cp.SCS else dict(clarabel_opts or {})
        try:
            with warnings.catch_warnings():
                # "Solution may be inaccurate": irrelevant, every answer is re-checked.
                warnings.simplefilter("ignore", UserWarning)
                prob.solve(solver=solver, **opts)
        except (cp.SolverError, ValueError, ArithmeticError):
            continue
        if prob.status in ("optimal", "optimal_inaccurate", "infeasible", "infeasible_inaccurate"):
            return "->".join(tried), str(prob.status)
    return "->".join(tried), str(prob.status) if prob.status is not None else "solver_error"


def exact_pd(M: Sequence[Sequence[Fraction]]) -> bool:
    """Exact test that a symmetric rational matrix is positive definite (LDL^T pivots > 0).

    Parameters
    ----------
    M : (n, n) nested sequence of Fraction (or int/float, converted exactly)

    Returns
    -------
    bool
        True when M is symmetric and every LDL^T pivot is > 0, exactly.
    """
    A = [[Fraction(x) for x in row] for row in M]
    n = len(A)
    for i in range(n):
        for j in range(i + 1, n):
            if A[i][j] != A[j][i]:
                return False
    for k in range(n):
        piv = A[k][k]
        if piv <= 0:
            return False
        for i in range(k + 1, n):
            f = A[i][k] / piv
            if f:
                for j in range(k + 1, n):
                    A[i][j] -= f * A[k][j]
    return True


def _frac_mat(M: np.ndarray) -> list[list[Fraction]]:
    return [[Fraction(float(x)) for x in row] for row in np.asarray(M, dtype=float)]


def _exact_lyap_check(A_list: np.ndarray, P: np.ndarray, rate: float) -> bool:
    """Exact: P > 0 and -(A_i^T P + P A_i + 2 rate P) > 0 for every i (rational arithmetic
    on the float data, P symmetrised exactly)."""
    Pf = _frac_mat(P)
    n = len(Pf)
    Ps = [[(Pf[i][j] + Pf[j][i]) / 2 for j in range(n)] for i in range(n)]
    if not exact_pd(Ps):
        return False
    r2 = 2 * Fraction(float(rate))
    for A in A_list:
        Af = _frac_mat(A)
        Q = [[-(sum(Af[k][i] * Ps[k][j] for k in range(n)) + sum(Ps[i][k] * Af[k][j] for k in range(n))
                + r2 * Ps[i][j]) for j in range(n)] for i in range(n)]
        if not exact_pd(Q):
            return False
    return True


def lyapunov_rate_of(A_list: np.ndarray, P: np.ndarray) -> float:
    """Largest lambda with A_i^T P + P A_i + 2 lambda P <= 0 for all i (numpy, generalised
    eigenvalues); -inf when P is not positive definite.

    Parameters
    ----------
    A_list : (k, n, n) array
        Vertex matrices.
    P : (n, n) array
        Candidate Lyapunov matrix (symmetrised).

    Returns
    -------
    float
        The rate lambda [1/s], or -inf.
    """
    import scipy.linalg as sla

    P = 0.5 * (np.asarray(P, dtype=float) + np.asarray(P, dtype=float).T)
    if not np.all(np.isfinite(P)) or np.linalg.eigvalsh(P)[0] <= 0:
        return -math.inf
    r = math.inf
    for A in np.asarray(A_list, dtype=float):
        Q = A.T @ P + P @ A
        mu = sla.eigh(-0.5 * (Q + Q.T), P, eigvals_only=True)
        r = min(r, 0.5 * float(mu[0]))
    return r


def recheck_common_lyapunov(A_list: np.ndarray, P: np.ndarray, rate: float,
                            *, margin: float = RECHECK_MARGIN) -> tuple[bool, float]:
    """A-posteriori check of V = z^T P z with Vdot <= -2 rate V at every vertex matrix.

    Two tests, both required:

    * numpy, scale-free: with P = L L^T and S_i = L^-1 (A_i^T P + P A_i) L^-T (the LMI in the
      coordinates where V = |y|^2), lambda_max(S_i + 2 rate I) <= -margin * max_i |S_i|_2;
    * exact: P > 0 and -(A_i^T P + P A_i + 2 rate P) > 0 in rational arithmetic on the float
      data (:func:`exact_pd`).

    Parameters
    ----------
    A_list : (k, n, n) array
        Vertex matrices.
    P : (n, n) array
        The Lyapunov matrix to check.
    rate : float
        The claimed decay rate [1/s].
    margin : float
        Required relative eigenvalue margin (default ``RECHECK_MARGIN``).

    Returns
    -------
    (ok, relative margin)
        The relative margin is min_i -lambda_max(S_i + 2 rate I) / max_i |S_i|_2 (> margin on
        pass); NaN when P is not positive definite.
    """
    A_list = np.asarray(A_list, dtype=float)
    P = np.asarray(P, dtype=float)
    if P.ndim != 2 or not np.all(np.isfinite(P)) or rate is None or not math.isfinite(rate):
        return False, math.nan
    P = 0.5 * (P + P.T)
    try:
        L = np.linalg.cholesky(P)
    except np.linalg.LinAlgError:
        return False, math.nan
    Li = np.linalg.inv(L)
    S = [Li @ (A.T @ P + P @ A) @ Li.T for A in A_list]
    S = [0.5 * (M + M.T) for M in S]
    scale = max(np.linalg.norm(M, 2) for M in S)
    if not scale > 0:
        return False, math.nan
    rel = float(min(-(np.linalg.eigvalsh(M)[-1] + 2 * rate) for M in S) / scale)
    ok = bool(rel >= margin) and _exact_lyap_check(A_list, P, rate)
    return ok, rel


def common_lyapunov_rate(A_list: np.ndarray, *, kind: str, rate_rtol: float = 1e-4,
                         max_iter: int = 40, detail: str = "") -> Certificate:
    """Best decay rate of a common quadratic Lyapunov function for the matrices A_i.

    Bisection on lambda of the LMIs P >= I, A_i^T P + P A_i + 2 lambda P <= 0 (CLARABEL, SCS
    fallback). Each solver answer is turned into the rate its P really has
    (:func:`lyapunov_rate_of`); the final rate is lowered so that the LMIs hold with the
    margin of :func:`recheck_common_lyapunov`, which must pass for ``certified=True``.

    Parameters
    ----------
    A_list : (k, n, n) array
        Vertex matrices.
    kind : str
        Certificate kind.
    rate_rtol : float
        Bisection stops when the bracket is below rate_rtol times the upper bound.
    max_iter : int
        Largest number of bisection steps (default 40).
    detail : str
        Text stored in the certificate's ``detail``.

    Returns
    -------
    Certificate
        ``rate`` [1/s] with Vdot <= -2 rate V, so |z(t)| <= sqrt(cond P) exp(-rate t)|z(0)|.
    """
    A_list = np.asarray(A_list, dtype=float)
    if A_list.ndim != 3 or A_list.shape[1] != A_list.shape[2]:
        raise ShapeError(f"`A_list` must have shape (k, n, n), got {A_list.shape}.")
    n = A_list.shape[1]
    if not np.all(np.isfinite(A_list)):
        return Certificate(kind=kind, P=None, rate=None, level=None, solver="none", solver_status="not run",
                           recheck_margin=math.nan, certified=False, detail=detail + " Non-finite matrices.")
    spec = [float(np.max(np.linalg.eigvals(A).real)) for A in A_list]
    hi = -max(spec)
    if not hi > 0:
        i = int(np.argmax(spec))
        return Certificate(kind=kind, P=None, rate=None, level=None, solver="none", solver_status="not run",
                           recheck_margin=math.nan, certified=False,
                           detail=detail + f" Vertex {i} is not Hurwitz (max Re eig = {spec[i]:.4g}): no common "
                                           "quadratic Lyapunov function exists.",
                           extra={"vertex_max_re_eig": spec})
    cp = _cp()
    P = cp.Variable((n, n), symmetric=True)
    t = cp.Variable()
    lam = cp.Parameter(nonneg=True)
    cons = [P >> np.eye(n), P << t * np.eye(n)]
    cons += [A.T @ P + P @ A + 2 * lam * P << 0 for A in A_list]
    prob = cp.Problem(cp.Minimize(t), cons)  # the best-conditioned P for this lambda
    cert_P, cert_rate, cert_rel, cert_raw = None, -math.inf, math.nan, math.nan
    last_rel, found = math.nan, False
    solver_used, last_status = "CLARABEL", "not run"
    lo, up = 0.0, hi
    for _ in range(max_iter):
        if up - lo <= rate_rtol * hi:
            break
        mid = 0.5 * (lo + up)
        lam.value = mid
        solver_used, last_status = solve(prob)
        r = lyapunov_rate_of(A_list, P.value) if P.value is not None else -math.inf
        if not (r > 0 and r >= mid * (1 - 1e-6)):
            up = mid  # the status is not trusted: only a P with the rate counts
            continue
        found = True
        lo = max(mid, min(r, up))
        Pn = 0.5 * (P.value + P.value.T)
        # Certify slightly below the rate of P so that the margin holds: in the whitened
        # coordinates lowering the rate by d lowers every eigenvalue by 2 d.
        Li = np.linalg.inv(np.linalg.cholesky(Pn))
        scale = max(np.linalg.norm(Li @ (A.T @ Pn + Pn @ A) @ Li.T, 2) for A in A_list)
        rc = r - 1.01 * RECHECK_MARGIN * scale / 2
        if rc > cert_rate:
            ok, rel = recheck_common_lyapunov(A_list, Pn, rc) if rc > 0 else (False, math.nan)
            last_rel = rel
            if ok:
                cert_P, cert_rate, cert_rel, cert_raw = Pn, rc, rel, r
    if cert_P is None:
        why = " No solver answer passed the re-check." if found else " No solver answer had a positive rate."
        return Certificate(kind=kind, P=None, rate=None, level=None, solver=solver_used, solver_status=last_status,
                           recheck_margin=last_rel, certified=False, detail=detail + why,
                           extra={"upper_bound_rate": hi})
    return Certificate(
        kind=kind, P=cert_P, rate=cert_rate, level=None, solver=solver_used, solver_status=last_status,
        recheck_margin=cert_rel, certified=True,
        detail=detail + (" Bisection on lambda of I <= P <= t I (min t), A_i^T P + P A_i + 2 lambda P <= 0; the best "
                         f"P re-checked with numpy eigenvalues (margin {RECHECK_MARGIN:g} relative, whitened) and in "
                         "exact rational arithmetic."),
        extra={"upper_bound_rate": hi, "rate_of_P": cert_raw},
    )


# --------------------------------------------------------------------------- Prop. 1 / 2

def scalar_gain_pair(pair) -> tuple[float, float]:
    """``(k_p, k_d)`` of one tier as floats; the certificates need scalar gains (not a batch).

    Parameters
    ----------
    pair : (k_p, k_d)
        One tier's gains from :class:`~slung_ctrl.params.Gains` (e.g. ``gains.quad_attitude``),
        k_p [1/s^2], k_d [1/s].

    Returns
    -------
    k_p, k_d : float
        The two gains.

    Raises
    ------
    ShapeError
        Either gain is an array (a Monte Carlo batch) rather than a scalar.
    """
    kp, kd = pair
    if np.ndim(kp) or np.ndim(kd):
        raise ShapeError(f"certificates need scalar gains, got {pair!r}.")
    return float(kp), float(kd)


def prop1_matrix(gains: Gains) -> np.ndarray:
    """A of (26) in z_Q = [e_Q, edot_Q]: [[0, 1], [-k_p^Q, -k_d^Q]], shape (2, 2).

    Parameters
    ----------
    gains : Gains
        Supplies k_p^Q [1/s^2], k_d^Q [1/s] (scalars).

    Returns
    -------
    (2, 2) array
        The tier-1 error matrix.

    Raises
    ------
    ShapeError
        The tier's gains are a batch, not scalars.
    """
    kp, kd = scalar_gain_pair(gains.quad_attitude)
    return np.array([[0.0, 1.0], [-kp, -kd]])


def prop1_rate_certificate(gains: Gains, *, rate_rtol: float = 1e-4) -> Certificate:
    """Quadratic Lyapunov certificate of Prop. 1 with the best decay rate.

    The supremum of certifiable rates is -max Re eig(A) (not attained when A is defective,
    e.g. critically damped gains); the certified rate approaches it from below.

    Parameters
    ----------
    gains : Gains
        Supplies k_p^Q, k_d^Q.
    rate_rtol : float
        Relative tolerance of the rate bisection (default 1e-4).

    Returns
    -------
    Certificate
        Kind ``"prop1.rate"``; certified only if its numpy and exact re-checks pass.
    """
    return common_lyapunov_rate(prop1_matrix(gains)[None], kind="prop1.rate", rate_rtol=rate_rtol,
                                detail="Prop. 1, (26): eddot_Q = -k_p^Q e_Q - k_d^Q edot_Q.")


def prop2_vertex_matrices(gains: Gains, *, alpha_min: float, alpha: float) -> np.ndarray:
    """The four vertex matrices of the corrected Prop. 2 loop, shape (4, 4, 4).

    z = [e_L, edot_L, e_Q, edot_Q]; vertex (kappa, mu) in {(alpha_min, +-alpha_min),
    (alpha, +-alpha)}:  eddot_L = kappa(-k_p^L e_L - k_d^L edot_L) + mu e_Q (mu = kappa delta,
    |X| <= kappa|2 sin(e_Q/2)| <= kappa|e_Q|, P2-3), eddot_Q = -k_p^Q e_Q - k_d^Q edot_Q (26).

    Parameters
    ----------
    gains : Gains
        Supplies k_p^Q, k_d^Q, k_p^L, k_d^L.
    alpha_min, alpha : float
        Bounds on kappa = f/(m_Q l) [1/s^2], 0 < alpha_min <= alpha.

    Returns
    -------
    (4, 4, 4) array
        The vertex matrices.

    Raises
    ------
    ConfigError
        The bounds are not finite with 0 < alpha_min <= alpha.
    """
    if not (math.isfinite(alpha_min) and math.isfinite(alpha) and 0 < alpha_min <= alpha):
        raise ConfigError(f"need 0 < alpha_min <= alpha, got alpha_min={alpha_min!r}, alpha={alpha!r}.")
    kpQ, kdQ = scalar_gain_pair(gains.quad_attitude)
    kpL, kdL = scalar_gain_pair(gains.load_attitude)
    out = []
    for kappa in (alpha_min, alpha):
        for mu in (kappa, -kappa):
            out.append([[0.0, 1.0, 0.0, 0.0],
                        [-kappa * kpL, -kappa * kdL, mu, 0.0],
                        [0.0, 0.0, 0.0, 1.0],
                        [0.0, 0.0, -kpQ, -kdQ]])
    return np.array(out)


def prop2_rate_certificate(gains: Gains, *, alpha_min: float, alpha: float,
                           rate_rtol: float = 1e-4) -> Certificate:
    """Common quadratic V for the corrected Prop. 2 (four vertices), best decay rate.

    Valid while f/(m_Q l) stays in [alpha_min, alpha] and (30) holds along the solution
    (so that (29) is defined; P2-8); no small-angle assumption is needed (P2-3).

    Parameters
    ----------
    gains : Gains
        Supplies the tier-1 and tier-2 gains.
    alpha_min, alpha : float
        Bounds on kappa = f/(m_Q l) [1/s^2].
    rate_rtol : float
        Relative tolerance of the rate bisection (default 1e-4).

    Returns
    -------
    Certificate
        Kind ``"prop2.rate.corrected"``.
    """
    return common_lyapunov_rate(
        prop2_vertex_matrices(gains, alpha_min=alpha_min, alpha=alpha), kind="prop2.rate.corrected",
        rate_rtol=rate_rtol,
        detail=(f"Corrected Prop. 2: z = [e_L, edot_L, e_Q, edot_Q], kappa in [{alpha_min:.6g}, {alpha:.6g}] (P2-2), "
                "X = kappa delta e_Q with |delta| <= 1 (P2-3); four vertex matrices."))
