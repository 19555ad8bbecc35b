"""The paper's sinusoidal basis for (44) (Sec. V, Fig. 3), solved directly.

Basis. With T the total duration and s = t / T in [0, 1], every axis i is

    x_i(t) = sum_{p=0}^{P} a_{i,p} s^p  +  sum_{j=1}^{M} ( b_{i,j} sin(j pi s) + c_{i,j} cos(j pi s) ),

i.e. the paper's x_i(t) = sum_j c_{i,j} beta_j(t) with beta = {1, s, ..., s^P, sin(j pi s),
cos(j pi s), j = 1..M}. The paper names only "a sinusoidal basis"; this choice is ours:
half-period harmonics on [0, T], both sine and cosine, so that neither end is forced to a node
or an antinode, plus a polynomial of degree P <= k - 1 (zero k-th derivative, so it costs
nothing) that carries the net displacement. Defaults: P = min(1, k - 1) (an affine ramp),
M = 2k + 4N harmonics.

Objective: (44), J = T^(1-2k) sum_i y_i^T G y_i with the analytic Gram matrix
G[a, b] = integral_0^1 beta_a^(k)(s) beta_b^(k)(s) ds (:func:`sinusoidal_gram`), from
d^k sin(w s) = w^k sin(w s + k pi/2), integral_0^1 sin(j pi s) sin(l pi s) ds =
integral_0^1 cos(j pi s) cos(l pi s) ds = delta_jl / 2 and integral_0^1 sin(j pi s) cos(l pi s) ds
= 2 j / (pi (j^2 - l^2)) for j + l odd, 0 otherwise.

Constraints: the waypoints at the knot times (one global basis over [0, T], no segments),
derivatives 1..k-1 at both ends (rest-to-rest by default; NaN rows free) and optional interior
derivatives. Solved from the KKT system (dense LU, equilibrated, one refinement step).

Conditioning. sin and cos(j pi s) together are a *frame* on [0, 1], not a basis (each family
alone is complete there), and low-order polynomials lie nearly in their span. That is what
makes the expansion converge fast (a Fourier extension; the cost error is ~1e-9 at M ~ 8-20
for k = 6) and also what makes G nearly singular. A ridge 1e-13 |y~|^2 on O(1)-scaled
coefficients selects bounded coefficients among the near-equivalent ones, changing the cost
by less than ~1e-12 relative.

This basis is smooth (C^inf), so continuity is automatic; it cannot beat the piecewise
polynomial of :mod:`.polynomial`, the exact minimiser of (44) under the same constraints, and
its cost decreases towards that optimum as M grows (nested spaces).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import factorial

import numpy as np
import scipy.linalg

from ..errors import TrajectoryError
from ._base import Evaluable, check_int, falling

__all__ = ["SinusoidalTrajectory", "sinusoidal_gram", "solve_sinusoidal"]

# Singular values below this fraction of the largest make the constraints rank-deficient.
_RANK_RTOL = 1e-9
# Ridge on the coefficients relative to the largest Gram entry (see solve_sinusoidal).
_RIDGE = 1e-13


def _cross(M: int) -> np.ndarray:
    """X[j-1, l-1] = integral_0^1 sin(j pi s) cos(l pi s) ds, j, l = 1..M."""
    j = np.arange(1, M + 1, dtype=float)[:, None]
    l = np.arange(1, M + 1, dtype=float)[None, :]
    odd = ((j + l) % 2) == 1
    with np.errstate(divide="ignore", invalid="ignore"):
        X = np.where(odd, 2.0 * j / (np.pi * (j * j - l * l)), 0.0)
    return X


def _phase(k: int) -> tuple[float, float]:
    """(cos, sin) of k pi / 2 as exact integers: d^k sin(w s) = w^k sin(w s + k pi / 2)."""
    return float([1, 0, -1, 0][k % 4]), float([0, 1, 0, -1][k % 4])


def sinusoidal_gram(n_harmonics: int, poly_degree: int, order: int) -> np.ndarray:
    """G[a, b] = integral_0^1 beta_a^(k) beta_b^(k) ds over [s^0..s^P, sin(j pi s), cos(j pi s)].

    Parameters
    ----------
    n_harmonics : int
        M.
    poly_degree : int
        P <= k - 1 (its rows and columns are zero).
    order : int
        k.

    Returns
    -------
    (P + 1 + 2M, P + 1 + 2M) array, in s (multiply by T^(1-2k) for t).
    """
    M, P, k = n_harmonics, poly_degree, order
    cphi, sphi = _phase(k)
    w = (np.pi * np.arange(1, M + 1)) ** k
    # k-th derivative in (sin, cos) coordinates: sin_j -> w_j (cphi, sphi), cos_j -> w_j (-sphi, cphi)
    D = np.block([[np.diag(cphi * w), np.diag(-sphi * w)], [np.diag(sphi * w), np.diag(cphi * w)]])
    X = _cross(M)
    Phi = np.block([[0.5 * np.eye(M), X], [X.T, 0.5 * np.eye(M)]])
    G = np.zeros((P + 1 + 2 * M,) * 2)
    G[P + 1 :, P + 1 :] = D.T @ Phi @ D
    return G


@dataclass(frozen=True, slots=True, kw_only=True)
class SinusoidalTrajectory(Evaluable):
    """A flat output in the sinusoidal basis of this module (see the module docstring).

    Parameters
    ----------
    poly_coeffs : (P + 1, d) array
        a_{i,p} [m], coefficients of s^p.
    sin_coeffs, cos_coeffs : (M, d) arrays
        b_{i,j}, c_{i,j} [m], coefficients of sin(j pi s), cos(j pi s), j = 1..M.
    durations : (N,) array
        Durations between the waypoints [s]; s = t / sum(durations).
    order : int
        k of (44).
    method : str
        How it was computed (default ``"direct"``); informational.

    Attributes
    ----------
    knots : (N + 1,) array
        Waypoint times [s].
    cost : float
        J of (44) from the analytic Gram matrix [m^2 / s^(2k-1)].
    axis_cost : (d,) array
        Per-axis terms of ``cost``.
    """

    poly_coeffs: np.ndarray
    sin_coeffs: np.ndarray
    cos_coeffs: np.ndarray
    durations: np.ndarray
    order: int
    method: str = "direct"
    knots: np.ndarray = field(init=False)
    cost: float = field(init=False)
    axis_cost: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        a = np.array(self.poly_coeffs, dtype=float)
        b = np.array(self.sin_coeffs, dtype=float)
        c = np.array(self.cos_coeffs, dtype=float)
        T = np.array(self.durations, dtype=float).reshape(-1)
        k = check_int("order", self.order, 1)
        if a.ndim != 2 or b.ndim != 2 or b.shape != c.shape or a.shape[1] != b.shape[1] or a.shape[0] > k:
            raise TrajectoryError(
                f"`poly_coeffs` (P + 1, d) with P <= k - 1 and `sin_coeffs`, `cos_coeffs` (M, d) must agree, got "
                f"{a.shape}, {b.shape}, {c.shape} for order={k}."
            )
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and np.all(np.isfinite(c))):
            raise TrajectoryError("the sinusoidal coefficients must be finite; the solve produced non-finite values.")
        if T.size < 1 or not np.all(np.isfinite(T) & (T > 0.0)):
            raise TrajectoryError(f"`durations` must be finite and > 0 s, got {T.tolist()!r}.")
        knots = np.concatenate([[0.0], np.cumsum(T)])
        for arr in (a, b, c, T, knots):
            arr.setflags(write=False)
        for name, arr in (("poly_coeffs", a), ("sin_coeffs", b), ("cos_coeffs", c), ("durations", T),
                          ("knots", knots)):
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "order", k)
        M = b.shape[0]
        cphi, sphi = _phase(k)
        w = ((np.pi * np.arange(1, M + 1)) ** k)[:, None]
        u = w * (cphi * b - sphi * c)  # sin coordinates of d^k x / ds^k
        v = w * (sphi * b + cphi * c)  # cos coordinates
        X = _cross(M)
        with np.errstate(over="ignore", invalid="ignore"):
            ac = 0.5 * (u * u).sum(0) + 0.5 * (v * v).sum(0) + 2.0 * np.einsum("ja,jl,la->a", u, X, v)
            ac = np.maximum(ac, 0.0) * knots[-1] ** (1.0 - 2.0 * k)
        self._set_cost(ac)

    @property
    def dim(self) -> int:
        """d, the number of axes."""
        return self.poly_coeffs.shape[1]

    @property
    def n_harmonics(self) -> int:
        """M."""
        return self.sin_coeffs.shape[0]

    @property
    def poly_degree(self) -> int:
        """P."""
        return self.poly_coeffs.shape[0] - 1

    def derivatives(self, t: np.ndarray, orders: tuple[int, ...]) -> np.ndarray:
        """Derivatives of the given orders at flat times t (M,) [s], no checks: (M, len(orders), d).

        Parameters
        ----------
        t : np.ndarray
            Times [s], shape ``(M,)``.
        orders : tuple of int
            Derivative orders to evaluate (0 is the position).

        Returns
        -------
        np.ndarray
            Shape ``(M, len(orders), d)``: the r-th time derivative [m/s^r] for each order r.

        Raises
        ------
        TrajectoryError
            An order r is so high that (pi n_harmonics / T)^r overflows float64 (T the duration).
        """
        Ttot = self.knots[-1]
        s = t / Ttot
        P, M = self.poly_degree, self.n_harmonics
        F = falling(P, P)
        sp_ = s[:, None] ** np.arange(P + 1)[None, :]
        w = np.pi * np.arange(1, M + 1)
        th = s[:, None] * w[None, :]
        S, Cc = np.sin(th), np.cos(th)
        out = np.zeros((t.size, len(orders), self.dim))
        for q, r in enumerate(orders):
            val = np.zeros((t.size, self.dim))
            if r <= P:
                val += (F[r, r:][None, :] * sp_[:, : P + 1 - r]) @ self.poly_coeffs[r:] / Ttot**r
            # d^r sin(th) = sin(th + r pi/2), d^r cos(th) = cos(th + r pi/2); d/dt = (1/T) d/ds
            sin_r = [S, Cc, -S, -Cc][r % 4]
            cos_r = [Cc, -S, -Cc, S][r % 4]
            with np.errstate(over="ignore"):
                wr = (w / Ttot) ** r
            if not np.all(np.isfinite(wr)):
                raise TrajectoryError(f"derivative order k={r} overflows float64 for this sinusoidal trajectory.")
            val += sin_r @ (wr[:, None] * self.sin_coeffs) + cos_r @ (wr[:, None] * self.cos_coeffs)
            out[:, q, :] = val
        return out


def solve_sinusoidal(W: np.ndarray, T: np.ndarray, k: int, *, start: np.ndarray, end: np.ndarray,
                     interior: dict, n_harmonics: int | None = None,
                     poly_degree: int | None = None) -> SinusoidalTrajectory:
    """Minimise (44) in the sinusoidal basis subject to the equality constraints.

    Parameters
    ----------
    W : (N + 1, d) array
        Waypoints [m], hit at the knot times.
    T : (N,) array
        Durations [s].
    k : int
        Order of (44).
    start, end : (k - 1, d) arrays
        Derivatives 1..k-1 at t = 0 and t = T [m / s^r]; NaN rows are free.
    interior : dict
        {(waypoint, order): (d,) values}.
    n_harmonics : int, optional
        M >= 1; default 2k + 4N.
    poly_degree : int, optional
        P in [0, k - 1]; default min(1, k - 1).

    Returns
    -------
    SinusoidalTrajectory
    """
    N, d = T.size, W.shape[1]
    M = 2 * k + 4 * N if n_harmonics is None else check_int("n_harmonics", n_harmonics, 1)
    P = min(1, k - 1) if poly_degree is None else check_int("poly_degree", poly_degree, 0, k - 1)
    Ttot = float(T.sum())
    knots = np.concatenate([[0.0], np.cumsum(T)])
    # Unknowns y~ with sinusoid columns scaled by sigma_k (j pi)^-k: every column's k-th
    # derivative then has amplitude sigma_k, and G / sigma_k^2 is O(1).
    w = np.pi * np.arange(1, M + 1)
    # sigma_k = sqrt((2k-1)! (2k-2)!) / (k-1)! is the k-th-derivative size of a unit rest-to-rest
    # step on [0, 1] (the square root of its closed-form cost), so y~ = O(1) for O(1) data.
    sk = np.sqrt(float(factorial(2 * k - 1)) * float(factorial(2 * k - 2))) / factorial(k - 1)
    sig = np.concatenate([np.ones(P + 1), sk * w**-k, sk * w**-k])
    Fp = falling(P, max(k - 1, 1))

    def row(s0: float, r: int) -> np.ndarray:
        out = np.zeros(P + 1 + 2 * M)
        if r <= P:
            out[r : P + 1] = Fp[r, r:] * s0 ** np.arange(P + 1 - r)
        out[P + 1 : P + 1 + M] = w**r * np.sin(w * s0 + r * np.pi / 2)
        out[P + 1 + M :] = w**r * np.cos(w * s0 + r * np.pi / 2)
        return out * sig

    rows, rhs = [], []
    for j in range(N + 1):
        rows.append(row(knots[j] / Ttot, 0))
        rhs.append(W[j])
    for r in range(1, k):
        for s0, v in ((0.0, start[r - 1]), (1.0, end[r - 1])):
            if not np.isnan(v[0]):
                rows.append(row(s0, r))
                rhs.append(v * Ttot**r)  # d^r/ds^r = T^r d^r/dt^r
    for (j, r), v in sorted(interior.items()):
        rows.append(row(knots[j] / Ttot, r))
        rhs.append(v * Ttot**r)
    A = np.array(rows)
    b = np.array(rhs)
    nrm = np.abs(A).max(axis=1)
    A, b = A / nrm[:, None], b / nrm[:, None]
    m, n = A.shape
    if m > n:
        raise TrajectoryError(
            f"the sinusoidal basis has {n} functions for {m} conditions: raise `n_harmonics` (got {M})."
        )
    sv = np.linalg.svd(A, compute_uv=False)
    rank = int(np.sum(sv > _RANK_RTOL * sv[0]))
    if rank < m:
        raise TrajectoryError(
            f"the sinusoidal basis cannot meet the {m} waypoint and boundary conditions independently "
            f"(rank {rank}): raise `n_harmonics` (got {M}) or `poly_degree` (got {P})."
        )
    G = sinusoidal_gram(M, P, k) * np.outer(sig, sig) / sk**2
    # G has near-null directions that are near-zero *functions* (the frame, module docstring):
    # a ridge eps |y~|^2 keeps their coefficients bounded, as a truncated SVD would, and makes
    # the KKT system nonsingular.
    eps = _RIDGE * np.abs(G).max()
    K = np.block([[2.0 * (G + eps * np.eye(n)), A.T], [A, np.zeros((m, m))]])
    rhs = np.vstack([np.zeros((n, d)), b])
    # Symmetric Ruiz equilibration: the multipliers and coefficients differ by many decades.
    D = np.ones(n + m)
    for _ in range(8):
        r = np.sqrt(np.abs(K * D[:, None] * D[None, :]).max(axis=1))
        D = D / np.where(r > 0.0, r, 1.0)
    Ks = K * D[:, None] * D[None, :]
    lu = scipy.linalg.lu_factor(Ks)
    z = D[:, None] * scipy.linalg.lu_solve(lu, D[:, None] * rhs)
    z = z + D[:, None] * scipy.linalg.lu_solve(lu, D[:, None] * (rhs - K @ z))
    y = z[:n]
    res = float(np.abs(A @ y - b).max())
    if not np.all(np.isfinite(y)) or res > 1e-9 * max(1.0, float(np.abs(b).max())):
        raise TrajectoryError(
            f"the sinusoidal solve is ill-conditioned (constraint residual {res:.3g}); try another `n_harmonics` "
            f"(got {M}) or `poly_degree` (got {P})."
        )
    coef = y * sig[:, None]
    return SinusoidalTrajectory(poly_coeffs=coef[: P + 1], sin_coeffs=coef[P + 1 : P + 1 + M],
                                cos_coeffs=coef[P + 1 + M :], durations=T, order=k)
