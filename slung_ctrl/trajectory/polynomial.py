"""Piecewise-polynomial minimum-derivative trajectories, paper (44), solved directly.

Problem (paper (44), summed over the axes of the flat output x = x_L)::

    minimise    J = sum_i  integral_0^T |d^k x_i / dt^k|^2 dt
    subject to  x(t_j) = w_j                       (waypoints, exactly)
                d^r x / dt^r continuous at t_j     (r in the continuity set, interior knots)
                d^r x / dt^r (0), (T) given        (r = 1..k-1; rest-to-rest by default)
                d^r x / dt^r (t_j) given           (optional, interior waypoints)

k = 6 is the paper's choice: the 6th derivative of the load is the snap of the quadrotor
(Remark 2: M needs the 6th derivative of x_L).

Parametrisation: on segment s (t in [t_s, t_s + T_s]) with normalised time
tau = (t - t_s) / T_s in [0, 1], x(t) = sum_{i=0}^{n} c[s, i] tau^i, so
d^r x/dt^r = T_s^-r d^r/dtau^r. The default degree is n = 2k - 1 with continuity of
derivatives 1..2k-2: then the piecewise polynomial *is* the minimiser of (44) over all
functions with k square-integrable derivatives (its Euler-Lagrange equation is
x^(2k) = 0 between knots; the natural interface conditions give C^(2k-2)), and the equality
constraints alone determine it (2kN equations, 2kN unknowns). Fixing derivative r at an
interior waypoint adds a Lagrange multiplier that makes derivative 2k-1-r jump there, so by
default that continuity condition is dropped at that knot and the system stays square.
With a higher ``degree`` or a lower ``continuity`` the problem is a genuine QP, solved
from its KKT system; the tests check both routes give the same optimum.

Cost: J = sum_s T_s^(1-2k) c_s^T H c_s with the analytic Hessian of the monomial basis
H[i, j] = i!/(i-k)! j!/(j-k)! / (i + j - 2k + 1) for i, j >= k (:func:`monomial_hessian`),
evaluated as |L c_s|^2 with the exact factor L^T L = H (:func:`monomial_cost_factor`).

Solve: sparse LU (SuperLU) of the square system or of the KKT system, all axes as right-hand
sides of one factorisation, one step of iterative refinement, and a normwise backward-error
check. Accurate to ~1e-12 up to k = 8 (degree 15); :data:`._base.MAX_ORDER` caps k there.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import factorial

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from ..errors import TrajectoryError
from ._base import Evaluable, check_int, falling

__all__ = ["PiecewisePolynomial", "monomial_hessian", "monomial_cost_factor", "integrated_legendre_basis",
           "sample_times"]

# A direct solve whose equality residual exceeds this (relative to the data scale) is rejected.
EQ_RESIDUAL_TOL = 1e-9


def monomial_hessian(degree: int, order: int) -> np.ndarray:
    """H[i, j] = integral_0^1 (d^k tau^i)(d^k tau^j) dtau for the monomials tau^0..tau^n.

    Parameters
    ----------
    degree : int
        n, the polynomial degree.
    order : int
        k, the derivative order of (44).

    Returns
    -------
    (n + 1, n + 1) array
        Symmetric positive semidefinite, rank n + 1 - k (rows i < k are zero).
    """
    n, k = degree, order
    F = falling(n, k)[k]
    i = np.arange(n + 1)
    denom = i[:, None] + i[None, :] - 2 * k + 1
    H = np.zeros((n + 1, n + 1))
    m = (i[:, None] >= k) & (i[None, :] >= k)
    H[m] = (np.outer(F, F) / np.where(m, denom, 1))[m]
    return H


def monomial_cost_factor(degree: int, order: int) -> np.ndarray:
    """L with L^T L = :func:`monomial_hessian`: Gauss-Legendre rows sqrt(w_q) d^k tau^i (tau_q).

    The k-th derivative has degree n - k, its square 2(n - k): n - k + 1 nodes integrate it
    exactly. Used by the cvxpy formulation (a sum of squares is better posed than a PSD
    quadratic form) and, in the tests, as an independent check of the Hessian.

    Parameters
    ----------
    degree : int
        n, the polynomial degree.
    order : int
        k, the derivative whose squared integral is the cost (44).

    Returns
    -------
    (max(n - k + 1, 1), n + 1) array
        L, with L^T L equal to the monomial Hessian on tau in [0, 1].
    """
    n, k = degree, order
    q = max(n - k + 1, 1)
    x, w = np.polynomial.legendre.leggauss(q)
    tau, w = 0.5 * (x + 1.0), 0.5 * w
    F = falling(n, k)[k]
    pw = np.clip(np.arange(n + 1) - k, 0, None)
    L = np.sqrt(w)[:, None] * F[None, :] * tau[:, None] ** pw[None, :]
    return L


def integrated_legendre_basis(degree: int, order: int) -> tuple[np.ndarray, np.ndarray]:
    """A basis of degree-n polynomials in which the cost (44) is diagonal.

    Columns of Q are the monomial coefficients of tau^0..tau^(k-1) and of phi_j, the k-fold
    integral from 0 of the shifted Legendre polynomial P~_j(tau) = P_j(2 tau - 1), j = 0..n-k.
    Since d^k phi_j / dtau^k = P~_j and integral_0^1 P~_i P~_j = delta_ij / (2j + 1), the
    Hessian in this basis is Q^T H Q = diag(h) with h = (0, ..., 0, 1, 1/3, 1/5, ...). The cvxpy
    formulation uses it: the monomial Hessian's condition number grows like a Hilbert matrix's.

    Parameters
    ----------
    degree : int
        n, the polynomial degree.
    order : int
        k, the derivative whose squared integral is the cost (44).

    Returns
    -------
    Q : (n + 1, n + 1) array
        Monomial coefficients (rows) of each basis function (columns).
    h : (n + 1,) array
        The diagonal of the Hessian in this basis.
    """
    from numpy.polynomial import Legendre, Polynomial

    n, k = degree, order
    Q = np.zeros((n + 1, n + 1))
    Q[np.arange(k), np.arange(k)] = 1.0
    h = np.zeros(n + 1)
    for j in range(n + 1 - k):
        p = Legendre.basis(j, domain=[0, 1]).convert(kind=Polynomial, domain=[0, 1], window=[0, 1]).integ(k)
        Q[: p.coef.size, k + j] = p.coef
        h[k + j] = 1.0 / (2 * j + 1)
    return Q, h


def sample_times(durations: np.ndarray, samples_per_segment: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample points of the inequality constraints: m equispaced tau in [0, 1] per segment.

    Both ends of every segment are included, so a knot is sampled by both neighbours.

    Parameters
    ----------
    durations : (N,) array
        Segment durations [s].
    samples_per_segment : int
        m >= 2.

    Returns
    -------
    t : (N m,) array
        Sample times [s].
    seg : (N m,) int array
        Segment of each sample.
    tau : (N m,) array
        Normalised time of each sample in its segment.
    """
    T = np.asarray(durations, dtype=float)
    m = check_int("samples_per_segment", samples_per_segment, 2)
    knots = np.concatenate([[0.0], np.cumsum(T)])
    tau1 = np.linspace(0.0, 1.0, m)
    seg = np.repeat(np.arange(T.size), m)
    tau = np.tile(tau1, T.size)
    return knots[seg] + tau * T[seg], seg, tau


def eval_matrix(n_seg: int, degree: int, r: int, seg: np.ndarray, tau: np.ndarray) -> sp.csr_matrix:
    """Sparse rows evaluating d^r / dtau^r at (seg, tau): (len(tau), n_seg (n + 1)), no 1/T^r.

    Parameters
    ----------
    n_seg : int
        Number of segments N.
    degree : int
        Polynomial degree n of every segment.
    r : int
        Derivative order with respect to the normalised time tau.
    seg : np.ndarray of int
        Segment index of each sample, shape ``(M,)``.
    tau : np.ndarray
        Normalised time in its segment, in [0, 1], shape ``(M,)``.

    Returns
    -------
    scipy.sparse.csr_matrix
        Shape ``(M, N (n + 1))``; row i times the stacked coefficients (segment-major, power
        0..n within a segment) is d^r p / dtau^r at sample i. Divide by T_seg^r for the time
        derivative.
    """
    n1 = degree + 1
    F = falling(degree, r)[r]
    pw = np.clip(np.arange(n1) - r, 0, None)
    vals = F[None, :] * tau[:, None] ** pw[None, :]
    rows = np.repeat(np.arange(tau.size), n1)
    cols = (seg[:, None] * n1 + np.arange(n1)[None, :]).ravel()
    return sp.csr_matrix((vals.ravel(), (rows, cols)), shape=(tau.size, n_seg * n1))


@dataclass(frozen=True, slots=True, kw_only=True)
class PiecewisePolynomial(Evaluable):
    """Piecewise polynomial in per-segment normalised time: the result of (44).

    On segment s, x(t) = sum_i coeffs[s, i] tau^i with tau = (t - knots[s]) / durations[s].

    Parameters
    ----------
    coeffs : (N, n + 1, d) array
        Monomial coefficients in tau [m].
    durations : (N,) array
        Segment durations T_s [s].
    order : int
        k of (44), the derivative whose squared integral ``cost`` is.
    method : str
        How it was computed ("direct", "cvxpy:CLARABEL", "cvxpy:SCS"); informational.

    Attributes
    ----------
    knots : (N + 1,) array
        Knot times [s], knots[0] = 0.
    cost : float
        J of (44): sum over axes of integral_0^T |d^k x_i/dt^k|^2 dt [m^2 / s^(2k-1)], from the
        analytic Hessian (as |L c|^2, :func:`monomial_cost_factor`).
    axis_cost : (d,) array
        The per-axis terms of ``cost``.

    Notes
    -----
    Evaluation (``traj(t, k)``, ``traj.flat(t)``) follows the conventions of
    :mod:`slung_ctrl.trajectory._base`: error outside [0, T] unless ``clamp=True``,
    right limits at knots, zeros for k above the degree.
    """

    coeffs: np.ndarray
    durations: np.ndarray
    order: int
    method: str = "direct"
    knots: np.ndarray = field(init=False)
    cost: float = field(init=False)
    axis_cost: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        C = np.array(self.coeffs, dtype=float)
        T = np.array(self.durations, dtype=float).reshape(-1)
        if C.ndim != 3 or C.shape[0] != T.size or C.shape[1] < 1 or C.shape[2] < 1:
            raise TrajectoryError(
                f"`coeffs` must have shape (N, n + 1, d) with N = len(durations) = {T.size}, got {C.shape}."
            )
        if not np.all(np.isfinite(C)):
            raise TrajectoryError("`coeffs` must be finite; the solve produced non-finite coefficients.")
        if not np.all(np.isfinite(T) & (T > 0.0)):
            raise TrajectoryError(f"`durations` must be finite and > 0 s, got {T.tolist()!r}.")
        k = check_int("order", self.order, 1)
        C.setflags(write=False)
        T.setflags(write=False)
        knots = np.concatenate([[0.0], np.cumsum(T)])
        knots.setflags(write=False)
        object.__setattr__(self, "coeffs", C)
        object.__setattr__(self, "durations", T)
        object.__setattr__(self, "order", k)
        object.__setattr__(self, "knots", knots)
        # (44) per segment: integral over t of (T_s^-k d^k/dtau^k)^2, dt = T_s dtau, i.e.
        # T_s^(1-2k) c^T H c. Evaluated as |L c|^2 with L^T L = H exactly (Gauss-Legendre):
        # the sum of squares avoids the cancellation of the quadratic form (30x smaller error
        # at k = 6).
        L = monomial_cost_factor(C.shape[1] - 1, k)
        with np.errstate(over="ignore", invalid="ignore"):
            ac = np.einsum("s,sqa->a", T ** (1.0 - 2.0 * k), np.einsum("qi,sia->sqa", L, C) ** 2)
        self._set_cost(ac)

    @property
    def dim(self) -> int:
        """d, the number of axes."""
        return self.coeffs.shape[2]

    @property
    def degree(self) -> int:
        """n, the polynomial degree of every segment."""
        return self.coeffs.shape[1] - 1

    @property
    def n_segments(self) -> int:
        """N."""
        return self.coeffs.shape[0]

    @property
    def waypoints(self) -> np.ndarray:
        """(N + 1, d) positions at the knots [m]."""
        return self.derivatives(self.knots, (0,))[:, 0, :]

    def derivatives(self, t: np.ndarray, orders: tuple[int, ...]) -> np.ndarray:
        """Derivatives of the given orders at flat times t (M,) [s], no checks: (M, len(orders), d).

        Parameters
        ----------
        t : np.ndarray
            Times [s], shape ``(M,)``; a time outside the knots is evaluated at the nearer end.
        orders : tuple of int
            Derivative orders to evaluate (0 is the position); orders above the degree give zeros.

        Returns
        -------
        np.ndarray
            Shape ``(M, len(orders), d)``: the r-th time derivative [m/s^r] for each order r.
        """
        N, n1, d = self.coeffs.shape
        seg = np.clip(np.searchsorted(self.knots, t, side="right") - 1, 0, N - 1)
        Ts = self.durations[seg]
        tau = np.clip((t - self.knots[seg]) / Ts, 0.0, 1.0)
        C = self.coeffs[seg]  # (M, n + 1, d)
        r_max = max(orders)
        F = falling(n1 - 1, min(r_max, n1 - 1))
        P = tau[:, None] ** np.arange(n1)[None, :]
        out = np.zeros((t.size, len(orders), d))
        for q, r in enumerate(orders):
            if r >= n1:
                continue  # beyond the degree: identically zero
            w = F[r, r:][None, :] * P[:, : n1 - r]
            out[:, q, :] = np.einsum("mj,mjd->md", w, C[:, r:, :]) / Ts[:, None] ** r
        return out


# ---------------------------------------------------------------------------------------
# Problem assembly (shared by the direct solve here and the cvxpy formulation in qp.py)
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Problem:
    """Validated equality data of (44) for the polynomial basis (internal).

    ``cont[q, r]`` marks continuity of derivative r at interior knot q + 1; ``start`` and
    ``end`` are (k - 1, d) with NaN rows free; ``interior`` maps (waypoint, order) -> (d,).

    Attributes
    ----------
    W : (N + 1, d) array
        Waypoints [m].
    T : (N,) array
        Segment durations [s].
    k : int
        Order of the cost (44).
    degree : int
        n, the polynomial degree per segment.
    cont : (N - 1, n + 1) bool array
        Continuity mask at the interior knots.
    start, end : (k - 1, d) arrays
        Derivatives 1..k-1 at the first and last waypoint; NaN rows are free.
    interior : dict
        ``(waypoint index, derivative order) -> (d,) array`` of fixed interior derivatives.
    """

    W: np.ndarray
    T: np.ndarray
    k: int
    degree: int
    cont: np.ndarray
    start: np.ndarray
    end: np.ndarray
    interior: dict

    @property
    def n_unknowns(self) -> int:
        """Number of polynomial coefficients per axis, N (n + 1).
        """
        return self.T.size * (self.degree + 1)

    def scaled(self, x0: np.ndarray, scale: float) -> "Problem":
        """The same problem for y = (x - x0) / scale.

        Parameters
        ----------
        x0 : (d,) array
            Offset [m].
        scale : float
            Length scale [m] (> 0).

        Returns
        -------
        Problem
            The problem in the scaled coordinates y.
        """
        return Problem((self.W - x0) / scale, self.T, self.k, self.degree, self.cont, self.start / scale,
                       self.end / scale, {key: v / scale for key, v in self.interior.items()})

    def constraints(self) -> tuple[sp.csr_matrix, np.ndarray]:
        """Equality constraints A c = B on the stacked coefficients c = coeffs.reshape(N (n+1), d).

        Rows are scaled for conditioning: derivative r conditions are written for
        d^r/dtau^r / r! (binomial coefficients, not factorials) and continuity rows use the
        geometric-mean duration of the two segments as the time unit.

        Returns
        -------
        A : scipy.sparse.csr_matrix, shape (m, N (n + 1))
            The scaled equality-constraint matrix.
        B : (m, d) array
            Right-hand sides, one column per axis.
        """
        W, T, k, n = self.W, self.T, self.k, self.degree
        N, d = T.size, W.shape[1]
        n1 = n + 1
        r_all = max(2 * k - 1, n)
        Bn = falling(n, r_all) / np.array([factorial(r) for r in range(r_all + 1)], dtype=float)[:, None]
        idx = np.arange(n1)
        rows: list[np.ndarray] = []
        cols: list[np.ndarray] = []
        vals: list[np.ndarray] = []
        rhs: list[np.ndarray] = []
        m = 0

        def add(r_idx, c_idx, v, b):
            nonlocal m
            rows.append(m + r_idx)
            cols.append(c_idx)
            vals.append(v)
            rhs.append(b)
            m += b.shape[0]

        s = np.arange(N)
        # waypoints: start (tau = 0) and end (tau = 1) of every segment
        add(s, s * n1, np.ones(N), W[:-1])
        add(np.repeat(s, n1), (s[:, None] * n1 + idx).ravel(), np.ones(N * n1), W[1:])
        # continuity of derivative r across interior knots q + 1 (segments q | q + 1)
        for r in range(1, n1):
            q = np.flatnonzero(self.cont[:, r])
            if q.size == 0:
                continue
            g = np.sqrt(T[q] * T[q + 1])
            left = Bn[r][None, r:] * ((g / T[q]) ** r)[:, None]  # (nq, n1 - r)
            ri = np.arange(q.size)
            add(np.concatenate([np.repeat(ri, n1 - r), ri]),
                np.concatenate([(q[:, None] * n1 + idx[None, r:]).ravel(), (q + 1) * n1 + r]),
                np.concatenate([left.ravel(), -((g / T[q + 1]) ** r)]),
                np.zeros((q.size, d)))
        # boundary derivatives (NaN rows are free)
        for r in range(1, k):
            v = self.start[r - 1]
            if not np.isnan(v[0]):
                add(np.zeros(1, dtype=int), np.array([r]), np.ones(1), (v * T[0] ** r / factorial(r))[None])
            v = self.end[r - 1]
            if not np.isnan(v[0]):
                add(np.zeros(n1 - r, dtype=int), (N - 1) * n1 + idx[r:], Bn[r, r:],
                    (v * T[-1] ** r / factorial(r))[None])
        # fixed derivatives at interior waypoints: end of the segment before the waypoint
        for (j, r), v in sorted(self.interior.items()):
            add(np.zeros(n1 - r, dtype=int), (j - 1) * n1 + idx[r:], Bn[r, r:],
                (v * T[j - 1] ** r / factorial(r))[None])
        A = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(m, N * n1))
        return A, np.concatenate(rhs, axis=0)

    def hessian(self) -> sp.csr_matrix:
        """Block-diagonal Hessian of (44) on the stacked coefficients, scaled to max entry 1.

        Returns
        -------
        scipy.sparse.csr_matrix, shape (N (n + 1), N (n + 1))
            The Hessian, blocks weighted by T_s^(1 - 2k) relative to the largest.
        """
        N, n1 = self.T.size, self.degree + 1
        H0 = monomial_hessian(self.degree, self.k)
        H0 = H0 / np.abs(H0).max()
        # weights T_s^(1-2k) relative to the largest, computed in logs to avoid overflow
        lw = (1.0 - 2.0 * self.k) * np.log(self.T)
        w = np.exp(lw - lw.max())
        s = np.arange(N)
        ii, jj = np.meshgrid(np.arange(n1), np.arange(n1), indexing="ij")
        rows = s[:, None, None] * n1 + ii[None]
        cols = s[:, None, None] * n1 + jj[None]
        vals = w[:, None, None] * H0[None]
        return sp.csr_matrix((vals.ravel(), (rows.ravel(), cols.ravel())), shape=(N * n1, N * n1))


def build_problem(W: np.ndarray, T: np.ndarray, k: int, *, degree: int | None, continuity: int | None,
                  start: np.ndarray, end: np.ndarray, interior: dict) -> Problem:
    """Validate degree / continuity and build the continuity mask (see module docstring).

    Parameters
    ----------
    W : (N + 1, d) array
        Waypoints [m], already validated.
    T : (N,) array
        Segment durations [s], already validated.
    k : int
        Order of the cost (44).
    degree : int or None
        Polynomial degree n >= 2k - 1; None: 2k - 1.
    continuity : int or None
        Highest derivative kept continuous at interior knots (k - 1 <= c <= n - 1); None: 1..2k-2
        except those implied by fixed interior derivatives.
    start, end : (k - 1, d) arrays
        Boundary derivatives 1..k-1; NaN rows free.
    interior : dict
        ``(waypoint index, derivative order) -> (d,) array`` of fixed interior derivatives.

    Returns
    -------
    Problem
        The validated problem.

    Raises
    ------
    ConfigError
        ``degree`` or ``continuity`` out of range.
    TrajectoryError
        More equality conditions than unknowns.
    """
    n = 2 * k - 1 if degree is None else check_int("degree", degree, 2 * k - 1)
    N = T.size
    cont = np.zeros((max(N - 1, 0), n + 1), dtype=bool)
    if continuity is None:
        cont[:, 1 : 2 * k - 1] = True
        # Fixing derivative r at a waypoint makes derivative 2k-1-r of the optimum jump there.
        for (j, r) in interior:
            cont[j - 1, 2 * k - 1 - r] = False
    else:
        c = check_int("continuity", continuity, k - 1, n - 1)
        cont[:, 1 : c + 1] = True
    prob = Problem(W, T, k, n, cont, start, end, interior)
    n_eq = (2 * N + int(cont.sum()) + int((~np.isnan(start[:, 0])).sum())
            + int((~np.isnan(end[:, 0])).sum()) + len(interior))
    if n_eq > prob.n_unknowns:
        raise TrajectoryError(
            f"the equality constraints over-determine the trajectory ({n_eq} conditions on "
            f"{prob.n_unknowns} coefficients): lower `continuity` (got {continuity!r}) or raise "
            f"`degree` (got {degree!r}), or fix fewer `interior_derivatives`."
        )
    return prob


def solve_direct(prob: Problem) -> np.ndarray:
    """Solve the equality-constrained QP by sparse LU: coefficients (N, n + 1, d).

    Square case (the default): A c = B alone. Otherwise the KKT system
    [[H, A^T], [A, 0]] [c; lambda] = [0; B]. All axes are right-hand sides of one
    factorisation; one step of iterative refinement reuses it.

    Parameters
    ----------
    prob : Problem
        The equality data (from :func:`build_problem`).

    Returns
    -------
    (N, n + 1, d) array
        Monomial coefficients per segment in normalised time tau.

    Raises
    ------
    TrajectoryError
        The system is singular or the solution fails the backward-error check.
    """
    A, B = prob.constraints()
    nu, d = prob.n_unknowns, B.shape[1]
    m = A.shape[0]
    try:
        if m == nu:
            K, rhs = A.tocsc(), B
        else:
            K = sp.bmat([[prob.hessian(), A.T], [A, None]], format="csc")
            rhs = np.vstack([np.zeros((nu, d)), B])
        lu = splu(K)
        z = lu.solve(rhs)
        z = z + lu.solve(rhs - K @ z)
    except RuntimeError as exc:  # SuperLU: "Factor is exactly singular"
        raise TrajectoryError(
            f"the equality constraints are degenerate ({exc}); check for repeated or conflicting conditions."
        ) from None
    c = z[:nu]
    # Normwise backward error ||A c - B|| / (||A|| ||c|| + ||B||) (its rounding floor is ~eps).
    res = np.abs(A @ c - B).max()
    ref = abs(A).sum(axis=1).max() * np.abs(c).max() + np.abs(B).max()
    berr = float(res / ref) if ref > 0.0 else 0.0
    if not np.all(np.isfinite(c)) or berr > EQ_RESIDUAL_TOL:
        raise TrajectoryError(
            f"the direct solve is ill-conditioned (relative constraint residual {berr:.3g}); "
            "try a lower `order`/`degree` or less disparate `durations`."
        )
    return c.reshape(prob.T.size, prob.degree + 1, d)
