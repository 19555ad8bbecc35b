"""Minimum-derivative trajectories for the flat output (paper Sec. V, eq. (44)).

    minimise  sum_i integral |d^k x_i / dt^k|^2 dt     (k = 6: minimum snap of the quadrotor)

over a parametrised flat output through waypoints. Two bases:

* ``basis="polynomial"`` (default, :mod:`.polynomial`): piecewise polynomials of degree 2k - 1
  in per-segment normalised time, the exact minimiser of (44); solved directly by sparse LU
  (``method="direct"``) or as a cvxpy QP with Clarabel (``method="cvxpy"``), the latter also
  with box/corridor and minimum-tension inequality constraints (:mod:`.qp`).
* ``basis="sinusoidal"`` (:mod:`.sinusoidal`): the paper's Fig. 3 choice, half-period harmonics
  plus a low-order polynomial on [0, T].

Both results are frozen dataclasses: ``traj(t, k)`` -> ``t.shape + (d,)``, ``traj.flat(t)`` ->
``t.shape + (7, d)``, ``traj.cost`` = J of (44), ``traj.durations``, ``traj.duration``.
"""

from __future__ import annotations

import numbers

import numpy as np

from ..deprecation import moved
from ..errors import ConfigError, TrajectoryError
from . import qp  # cheap: cvxpy is imported inside qp.solve_cvxpy only
from ._base import MAX_ORDER, N_FLAT, check_boundary, check_interior, check_order, check_waypoints_durations
from .polynomial import PiecewisePolynomial, build_problem, monomial_cost_factor, monomial_hessian, sample_times, solve_direct
from .sinusoidal import SinusoidalTrajectory, sinusoidal_gram, solve_sinusoidal

__all__ = [
    "MAX_ORDER",
    "N_FLAT",
    "PiecewisePolynomial",
    "SinusoidalTrajectory",
    "minimum_derivative",
    "monomial_cost_factor",
    "monomial_hessian",
    "sample_times",
    "sinusoidal_gram",
]

# Extra degree above 2k - 1 for inequality-constrained problems: with degree 2k - 1 and
# C^(2k-2) continuity the equalities alone fix the trajectory, leaving the inequalities no room.
INEQ_EXTRA_DEGREE = 4
DEFAULT_SAMPLES = 16


def minimum_derivative(
    waypoints,
    durations,
    order: int = 6,
    *,
    basis: str = "polynomial",
    method: str = "auto",
    start_derivatives=None,
    end_derivatives=None,
    interior_derivatives=None,
    degree: int | None = None,
    continuity: int | None = None,
    box=None,
    min_tension: float | None = None,
    vehicle=None,
    vertical_axis: int = -1,
    samples_per_segment: int | None = None,
    n_harmonics: int | None = None,
    poly_degree: int | None = None,
    solver: str | None = None,
) -> PiecewisePolynomial | SinusoidalTrajectory:
    """Minimum k-th-derivative trajectory through waypoints, paper (44).

    Parameters
    ----------
    waypoints : (N + 1, d) array
        Flat-output positions [m] (load position x_L), hit exactly at the knot times
        0, T_0, T_0 + T_1, ...; (N + 1,) is one axis.
    durations : (N,) array
        Segment durations [s], finite and > 0.
    order : int
        k in [1, 8]; 6 (minimum 6th derivative of the load = minimum snap of the quadrotor).
    basis : {"polynomial", "sinusoidal"}
    method : {"auto", "direct", "cvxpy"}
        Polynomial basis only. "auto": direct without inequalities, cvxpy with them.
    start_derivatives, end_derivatives : (k - 1, d) arrays, optional
        Derivatives 1..k-1 at t = 0 and t = T [m / s^r]; default zeros (rest-to-rest). A row of
        NaN leaves that derivative free.
    interior_derivatives : dict, optional
        {(waypoint index in 1..N-1, order in 1..k-1): (d,) values} fixed at interior waypoints.
    degree : int, optional
        Polynomial degree n >= 2k - 1 per segment; default 2k - 1, or 2k + 3 with inequalities.
    continuity : int, optional
        Enforce continuity of derivatives 1..continuity at interior knots, in [k - 1, n - 1].
        Default 2k - 2, minus derivative 2k - 1 - r at a knot where derivative r is fixed.
    box : (lower, upper), optional
        Position bounds [m] at the sample points, each (d,) (a box) or (N, d) (a corridor per
        segment); +-inf leaves a side open.
    min_tension : float, optional
        T_min [N]: enforces zddot_L >= -g + T_min / m_L on ``vertical_axis`` at the sample points,
        which guarantees cable tension T >= T_min (see :mod:`.qp`). Needs ``vehicle``.
    vehicle : slung_ctrl.Vehicle, optional
        Source of m_L and g for ``min_tension`` (unused otherwise).
    vertical_axis : int
        Axis of z (default -1: the last, z in (x, y, z) and in the planar (x, z)).
    samples_per_segment : int, optional
        Sample points per segment (ends included) for the inequalities; default 16.
    n_harmonics, poly_degree : int, optional
        Sinusoidal basis only: M and P of :mod:`.sinusoidal`.
    solver : {"CLARABEL", "SCS"}, optional
        Force one cvxpy solver (default Clarabel, SCS as fallback).

    Returns
    -------
    PiecewisePolynomial or SinusoidalTrajectory

    Raises
    ------
    TrajectoryError
        Malformed waypoints/durations/derivatives, or an infeasible/unsolved problem.
    ConfigError
        Malformed options (order, basis, method, degree, continuity, box, vehicle, ...).
    """
    k = check_order(order)
    W, T = check_waypoints_durations(waypoints, durations)
    N, d = T.size, W.shape[1]
    with np.errstate(over="ignore", under="ignore"):
        weights = T ** (1.0 - 2.0 * k)  # the time scaling of (44) per segment
    if not (np.all(np.isfinite(weights)) and np.all(weights > 0.0)):
        raise TrajectoryError(
            f"`durations` must keep T^(1-2k) representable for order={k}, got durations from {float(T.min())!r} "
            f"to {float(T.max())!r} s; rescale time."
        )
    start = check_boundary("start_derivatives", start_derivatives, k, d)
    end = check_boundary("end_derivatives", end_derivatives, k, d)
    interior = check_interior(interior_derivatives, N + 1, k, d)
    if basis not in ("polynomial", "sinusoidal"):
        raise ConfigError(f"`basis` must be 'polynomial' or 'sinusoidal', got {basis!r}.")
    if method not in ("auto", "direct", "cvxpy"):
        raise ConfigError(f"`method` must be 'auto', 'direct' or 'cvxpy', got {method!r}.")
    if solver is not None and solver not in ("CLARABEL", "SCS"):
        raise ConfigError(f"`solver` must be 'CLARABEL' or 'SCS', got {solver!r}.")
    if isinstance(vertical_axis, bool) or not isinstance(vertical_axis, numbers.Integral) or not -d <= vertical_axis < d:
        raise ConfigError(f"`vertical_axis` must be an axis index in [{-d}, {d - 1}], got {vertical_axis!r}.")
    vertical_axis = int(vertical_axis)
    has_ineq = box is not None or min_tension is not None

    if basis == "sinusoidal":
        for name, val in (("box", box), ("min_tension", min_tension), ("degree", degree),
                          ("continuity", continuity), ("samples_per_segment", samples_per_segment),
                          ("solver", solver)):
            if val is not None:
                raise ConfigError(f"`{name}` applies to basis='polynomial' only, got {name}={val!r}.")
        if method == "cvxpy":
            raise ConfigError("`method`='cvxpy' applies to basis='polynomial' only; the sinusoidal basis is solved directly.")
        return solve_sinusoidal(W, T, k, start=start, end=end, interior=interior,
                                n_harmonics=n_harmonics, poly_degree=poly_degree)

    for name, val in (("n_harmonics", n_harmonics), ("poly_degree", poly_degree)):
        if val is not None:
            raise ConfigError(f"`{name}` applies to basis='sinusoidal' only, got {name}={val!r}.")
    if has_ineq and method == "direct":
        raise ConfigError("`method`='direct' solves equality constraints only; use method='cvxpy' (or 'auto') "
                          "with `box` or `min_tension`.")
    if degree is None and has_ineq:
        degree = 2 * k - 1 + INEQ_EXTRA_DEGREE
    prob = build_problem(W, T, k, degree=degree, continuity=continuity, start=start, end=end, interior=interior)
    if method == "direct" or (method == "auto" and not has_ineq):
        return PiecewisePolynomial(coeffs=solve_direct(prob), durations=T, order=k, method="direct")

    box_b = qp.check_box(box, N, d, W) if box is not None else None
    floor = None
    if min_tension is not None:
        floor = qp.tension_floor(min_tension, vehicle)
        axis = vertical_axis % d
        # Where the acceleration is fixed (k >= 3), the floor must already hold there.
        if k >= 3:
            for where, v in (("start", start), ("end", end)):
                if not np.isnan(v[1, 0]) and v[1, axis] < floor:
                    raise TrajectoryError(
                        f"the problem is infeasible: `min_tension`={min_tension!r} N needs zddot_L >= {floor:.6g} "
                        f"m/s^2, but `{where}_derivatives` fixes zddot_L = {float(v[1, axis])!r} m/s^2 at the {where} "
                        f"(at rest the tension is m_L g = {vehicle.load_mass * vehicle.gravity:.6g} N)."
                    )
    samples = DEFAULT_SAMPLES if samples_per_segment is None else samples_per_segment
    return qp.solve_cvxpy(prob, box=box_b, accel_floor=floor, vertical_axis=vertical_axis % d,
                          samples_per_segment=samples, solver=solver)


# Deprecated (issue 14): the hybrid planner moved to slung_ctrl.hybrid; these names stay
# reachable from here, with a DeprecationWarning, for one release.
__getattr__ = moved(__name__, "slung_ctrl.hybrid", names=(
    "Catch", "HybridPlan", "InputLimits", "Release", "SlackPhase", "TautPhase", "plan_hybrid", "simulate_plan",
    "DurationSearch", "optimise_durations", "HybridPlan3D", "plan_hybrid_3d"))
