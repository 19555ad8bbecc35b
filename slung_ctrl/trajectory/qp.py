"""cvxpy formulation of (44) with inequality constraints, solved by Clarabel (SCS fallback).

Same variables, objective and equality constraints as :mod:`.polynomial`, plus, at the sample
points of :func:`.polynomial.sample_times` (m equispaced tau per segment, ends included):

* box / corridor:  lower <= x(t_q) <= upper, per axis, with bounds per segment (corridor) or
  global; +-inf leaves a side open.
* minimum tension, the sufficient linear form on the vertical axis:
      zddot_L(t_q) >= -g + T_min / m_L.
  Why it suffices: the load obeys m_L xddot_L = -T p - m_L g e3 with |p| = 1 (paper (24)), so
  T = m_L |xddot_L + g e3| >= m_L (zddot_L + g). g and m_L come from a ``Vehicle``.

Constraints hold at the samples only, not between them: raise ``samples_per_segment`` for a
denser guarantee. With the default degree 2k - 1 and C^(2k-2) continuity the equalities fix the
trajectory completely, so constrained problems default to degree 2k + 3 (see
``minimum_derivative``).

Variables: per segment, the integrated-Legendre basis of
:func:`.polynomial.integrated_legendre_basis`, in which the Hessian of (44) is diagonal, scaled
so that the variables are O(1): an interior-point solver meets its (relative) tolerances on the
monomial coefficients only poorly beyond degree 2k - 1. Results are returned as monomials.

Never trusting a status: only ``OPTIMAL`` is accepted; the solution is then projected onto the
equality constraints exactly (a minimum-norm correction) and every inequality is re-checked with
plain numpy on the returned trajectory. A Clarabel infeasibility certificate is final (the
inequality families are then re-solved one at a time to name the culprit); any other failure
falls back to SCS. cvxpy is imported lazily.
"""

from __future__ import annotations

import warnings
from math import factorial

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from ..errors import ConfigError, TrajectoryError
from ..params import Vehicle
from .polynomial import PiecewisePolynomial, Problem, eval_matrix, integrated_legendre_basis, sample_times

__all__ = ["solve_cvxpy", "check_box", "tension_floor"]

# Re-check of the inequalities on the returned trajectory, relative to the problem scale.
INEQ_TOL = 1e-6
# Equality residual accepted from the solver before the exact projection, normalised units.
EQ_SOLVER_TOL = 1e-5
_CLARABEL_OPTS = dict(tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10, max_iter=400)
_SCS_OPTS = dict(eps_abs=1e-9, eps_rel=1e-9, max_iters=200_000)


def check_box(box: object, n_seg: int, d: int, W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``box = (lower, upper)`` broadcast to (N, d) each; waypoints must lie inside.

    A (d,) bound is a global box, an (N, d) bound a corridor per segment. Waypoint j must lie in
    the boxes of both segments that meet there.

    Parameters
    ----------
    box : pair of array_like
        ``(lower, upper)`` position bounds [m], each (d,) or (N, d); -inf/inf for an open side.
    n_seg : int
        N, the number of segments.
    d : int
        Number of axes.
    W : (N + 1, d) array
        Waypoints [m].

    Returns
    -------
    lower, upper : (N, d) arrays
        The bounds per segment [m].

    Raises
    ------
    ConfigError
        Malformed or NaN bounds, lower > upper, or a waypoint outside a box of a segment it
        belongs to.
    """
    try:
        lo, hi = box  # type: ignore[misc]
        lo = np.broadcast_to(np.asarray(lo, dtype=float), (n_seg, d)).copy()
        hi = np.broadcast_to(np.asarray(hi, dtype=float), (n_seg, d)).copy()
    except (TypeError, ValueError):
        raise ConfigError(
            f"`box` must be a pair (lower, upper) of shape (d,) = ({d},) or (N, d) = ({n_seg}, {d}), got {box!r}."
        ) from None
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
        raise ConfigError("`box` bounds must not be NaN (use -inf / inf for an open side).")
    if np.any(lo > hi):
        s, a = np.argwhere(lo > hi)[0]
        raise ConfigError(f"`box` lower bound {float(lo[s, a])!r} exceeds the upper bound {float(hi[s, a])!r} (segment {s}, axis {a}).")
    for side, segs in (("start", np.arange(n_seg)), ("end", np.arange(n_seg))):
        P = W[segs] if side == "start" else W[segs + 1]
        bad = (P < lo) | (P > hi)
        if np.any(bad):
            s, a = np.argwhere(bad)[0]
            j = s if side == "start" else s + 1
            raise TrajectoryError(
                f"the problem is infeasible: waypoint {j} has axis {a} = {float(P[s, a])!r}, outside the `box` "
                f"[{float(lo[s, a])!r}, {float(hi[s, a])!r}] of segment {s}."
            )
    return lo, hi


def tension_floor(min_tension: object, vehicle: object) -> float:
    """a_min = -g + T_min / m_L [m/s^2], the floor on zddot_L that guarantees T >= T_min.

    Parameters
    ----------
    min_tension : float
        T_min [N] (finite, >= 0).
    vehicle : Vehicle
        Scalar m_L [kg] and g [m/s^2].

    Returns
    -------
    float
        a_min [m/s^2].

    Raises
    ------
    ConfigError
        ``vehicle`` is not a scalar Vehicle, or ``min_tension`` is not a finite number >= 0.
    """
    if not isinstance(vehicle, Vehicle):
        raise ConfigError(f"`vehicle` must be a slung_ctrl.Vehicle when `min_tension` is given, got {vehicle!r}.")
    if np.ndim(vehicle.load_mass) or np.ndim(vehicle.gravity):
        raise ConfigError("`vehicle` must have scalar `load_mass` and `gravity` for trajectory design, got a batch.")
    try:
        tmin = float(min_tension)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"`min_tension` must be a number of newtons, got {min_tension!r}.") from None
    if not np.isfinite(tmin) or tmin < 0.0:
        raise ConfigError(f"`min_tension` must be finite and >= 0 N, got {min_tension!r}.")
    return -vehicle.gravity + tmin / vehicle.load_mass


def _solve_once(cp, C, objective, constraints, solver: str) -> tuple[str, np.ndarray | None]:
    prob = cp.Problem(objective, constraints)
    opts = _CLARABEL_OPTS if solver == "CLARABEL" else _SCS_OPTS
    try:
        with warnings.catch_warnings():
            # cvxpy warns on inaccurate statuses; the status is checked below instead.
            warnings.filterwarnings("ignore", message="Solution may be inaccurate", category=UserWarning)
            prob.solve(solver=getattr(cp, solver), **opts)
    except cp.error.SolverError as exc:
        return f"solver error ({exc})", None
    if prob.status != cp.OPTIMAL or C.value is None:
        return str(prob.status), None
    return prob.status, np.asarray(C.value, dtype=float)


def solve_cvxpy(prob: Problem, *, box: tuple[np.ndarray, np.ndarray] | None = None,
                accel_floor: float | None = None, vertical_axis: int = -1,
                samples_per_segment: int = 16, solver: str | None = None) -> PiecewisePolynomial:
    """Solve (44) as a cvxpy QP, with optional box and minimum-tension constraints.

    Parameters
    ----------
    prob : Problem
        Equality data, see :func:`.polynomial.build_problem`.
    box : ((N, d), (N, d)) arrays, optional
        Lower and upper position bounds per segment [m] (from :func:`check_box`).
    accel_floor : float, optional
        a_min [m/s^2] of :func:`tension_floor`: zddot >= a_min on ``vertical_axis``.
    vertical_axis : int
        Index of the vertical axis (default the last: z in 3D, z of the planar (x, z)).
    samples_per_segment : int
        m sample points per segment (ends included) for the inequalities.
    solver : {"CLARABEL", "SCS"}, optional
        Force one solver; by default Clarabel, then SCS if Clarabel fails without a verdict.

    Returns
    -------
    PiecewisePolynomial
        ``method`` records the solver that produced it.

    Raises
    ------
    TrajectoryError
        Infeasible (naming the constraint), or no solver reached an optimal, re-checked solution.
    """
    import cvxpy as cp  # lazy: heavy import, only this path needs it

    W, T, k, n = prob.W, prob.T, prob.k, prob.degree
    N, d = T.size, W.shape[1]
    n1 = n + 1
    # Normalise positions: y = (x - x0) / scale keeps the solver's data O(1).
    x0 = W[0].copy()
    scale = float(np.abs(W - x0).max())
    scale = scale if scale > 0.0 else 1.0
    sprob = prob.scaled(x0, scale)
    A, B = sprob.constraints()

    # Variables in the integrated-Legendre basis, where the Hessian of (44) is diagonal:
    # c_s = Q chat_s, cost_s = T_s^(1-2k) sum_j h_j chat_sj^2. The monomial Hessian is too
    # ill-conditioned for an interior-point solver beyond degree ~ 2k - 1.
    Q, h = integrated_legendre_basis(n, k)
    # Columns j >= k scaled by the k-th-derivative size of a unit rest-to-rest step in tau,
    # sqrt((2k-1)! (2k-2)!) / (k-1)! (the closed-form cost of the smoothstep), so that the
    # solver's variables are O(1): its feasibility tolerance is relative to |variables|.
    sig = np.sqrt(float(factorial(2 * k - 1)) * float(factorial(2 * k - 2))) / factorial(k - 1)
    Q = Q * np.where(h > 0.0, sig, 1.0)[None, :]
    Qbig = sp.kron(sp.identity(N), sp.csr_matrix(Q), format="csr")
    A = (A @ Qbig).tocsr()
    lw = 0.5 * (1.0 - 2.0 * k) * np.log(T)  # sqrt of T_s^(1-2k), relative to the largest
    wdiag = (np.exp(lw - lw.max())[:, None] * np.sqrt(h)[None, :]).ravel()
    live = np.flatnonzero(wdiag > 0.0)

    C = cp.Variable((N * n1, d))
    objective = cp.Minimize(cp.sum_squares(sp.diags(wdiag[live]) @ C[live, :]))
    eq = [A @ C == B] if A.shape[0] else []

    _, seg, tau = sample_times(T, samples_per_segment)
    ineq: dict[str, list] = {}
    if box is not None:
        S0 = eval_matrix(N, n, 0, seg, tau) @ Qbig
        lo, hi = (box[0] - x0) / scale, (box[1] - x0) / scale
        cons = []
        for a in range(d):
            for sign, bound in ((1.0, lo[seg, a]), (-1.0, hi[seg, a])):
                rows = np.flatnonzero(np.isfinite(bound))
                if rows.size:
                    cons.append(sign * (S0[rows] @ C[:, a]) >= sign * bound[rows])
        if cons:
            ineq["box"] = cons
    if accel_floor is not None:
        S2 = eval_matrix(N, n, 2, seg, tau) @ Qbig
        # zddot = T_s^-2 d^2/dtau^2: multiply through by T_s^2 > 0
        ineq["min_tension"] = [S2 @ C[:, vertical_axis] >= accel_floor * T[seg] ** 2 / scale]

    all_ineq = [c for cons in ineq.values() for c in cons]
    solvers = [solver] if solver is not None else ["CLARABEL", "SCS"]
    statuses = []
    y = None
    used = None
    for name in solvers:
        if name not in cp.installed_solvers():
            statuses.append(f"{name}: not installed")
            continue
        status, y = _solve_once(cp, C, objective, eq + all_ineq, name)
        statuses.append(f"{name}: {status}")
        if y is not None:
            used = name
            break
        if status == cp.INFEASIBLE:  # a certificate, not a failure: no point in a fallback
            _raise_infeasible(cp, C, eq, ineq, name, samples_per_segment)
    if y is None:
        raise TrajectoryError(
            f"the trajectory QP was not solved to optimality ({'; '.join(statuses)}); "
            "try fewer `samples_per_segment` or a looser constraint."
        )

    # Back to monomials, then the exact projection onto A c = B: c <- c - A^T (A A^T)^-1 (A c - B).
    y = Qbig @ y
    A, _ = sprob.constraints()
    r = A @ y - B
    if A.shape[0]:
        if np.abs(r).max() > EQ_SOLVER_TOL:
            raise TrajectoryError(
                f"{used} reported optimal but violates the waypoint/continuity equalities by "
                f"{np.abs(r).max():.3g} (normalised); the result is inconclusive."
            )
        AAt = (A @ A.T).tocsc()
        y = y - A.T @ splu(AAt).solve(r)
    coeffs = scale * y.reshape(N, n1, d)
    coeffs[:, 0, :] += x0
    traj = PiecewisePolynomial(coeffs=coeffs, durations=T, order=k, method=f"cvxpy:{used}")

    # Re-check every inequality with plain numpy on the returned trajectory.
    t_s = traj.knots[seg] + tau * T[seg]
    if box is not None:
        x = traj.derivatives(t_s, (0,))[:, 0, :]
        viol = max(float(np.max(box[0][seg] - x, initial=-np.inf)), float(np.max(x - box[1][seg], initial=-np.inf)))
        if viol > INEQ_TOL * scale:
            raise TrajectoryError(
                f"{used} reported optimal but the `box` constraint is violated by {viol:.3g} m at a sample point; "
                "the result is inconclusive."
            )
    if accel_floor is not None:
        zdd = traj.derivatives(t_s, (2,))[:, 0, vertical_axis]
        viol = float(np.max(accel_floor - zdd))
        if viol > INEQ_TOL * max(1.0, abs(accel_floor)):
            raise TrajectoryError(
                f"{used} reported optimal but the `min_tension` floor zddot >= {accel_floor:.6g} m/s^2 is "
                f"violated by {viol:.3g} m/s^2 at a sample point; the result is inconclusive."
            )
    return traj


def _raise_infeasible(cp, C, eq, ineq: dict, solver: str, m: int) -> None:
    """Name the inequality family that makes the problem infeasible, then raise."""
    names = list(ineq)
    if not names:
        raise TrajectoryError(
            f"the problem is infeasible: the waypoint, continuity and boundary equalities are inconsistent ({solver})."
        )
    culprits = names
    if len(names) > 1:
        culprits = []
        for name in names:
            status, _ = _solve_once(cp, C, cp.Minimize(0), eq + ineq[name], solver)
            if status == cp.INFEASIBLE:
                culprits.append(name)
    what = {
        "box": "the `box` position bounds",
        "min_tension": "the `min_tension` floor zddot_L >= -g + T_min/m_L",
    }
    if culprits:
        desc = " and ".join(what[c] for c in culprits)
        alone = " (each alone)" if len(culprits) > 1 else ""
    else:
        desc = " together with ".join(what[c] for c in names)
        alone = " (only in combination)"
    raise TrajectoryError(
        f"the problem is infeasible: {desc}{alone} cannot be met at the {m} sample points per segment with the "
        f"waypoints, durations and boundary conditions ({solver}); try longer `durations`, a looser bound or a "
        "higher `degree`."
    )
