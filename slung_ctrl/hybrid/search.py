"""Outer search over the phase durations of a hybrid plan (issue: durations fixed, or optimised).

For fixed durations every phase of :func:`slung_ctrl.hybrid.plan_hybrid` is a
convex minimum-derivative problem (44) solved exactly; the durations enter non-convexly (the
release, the ballistic arc and the catch all move with them). So the durations are searched
outside, as in the time allocation of minimum-snap planners: minimise

    J(T) = log( sum_phases integral |x^(k)|^2 dt  +  rho * sum(T) )          (feasible plans)
    J(T) = J_INFEASIBLE + sum_c log(1 + violation_c / max(|threshold_c|, floor))   (otherwise)

(the logarithm: the cost spans decades, 1e10 and more at k = 6) over log-durations within
bounds: a coarse design, then bounded Nelder-Mead (scipy; derivative-free because the
feasibility checks are max/min over a grid, kinked). An infeasible plan always ranks below a
feasible one, and among infeasible plans the one closer to feasibility ranks higher, so the
search can start from durations that violate constraints; when it does, a first phase minimises
the violations with a 2 % margin on every check and stops at the first feasible plan (a penalty
alone creeps up to the boundary from outside and never crosses it). The x^(k) integral of a
taut phase is that of the load, of a slack phase that of the quadrotor (the flat output of each
mode).

Deterministic (no randomness, no clock); never worse than the starting durations when they are
feasible; the returned plan passes every check of its feasibility report (dense grid), and when
no searched plan does, TrajectoryError names the constraints the best one violates: never a
silent infeasible plan.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import ConfigError, ShapeError, TrajectoryError

__all__ = ["DurationSearch", "plan_cost", "optimise_durations", "J_INFEASIBLE"]

#: Objective of an infeasible plan before its violations (above the log of any finite cost).
J_INFEASIBLE = 1e3
#: Relative margin the feasibility phase aims for on every check (it stops at the first feasible plan).
FEASIBILITY_BUFFER = 0.02
#: Floor of the normalising denominators of the violations (a zero threshold still normalises).
VIOLATION_FLOOR = 1e-3


@dataclass(frozen=True, slots=True)
class DurationSearch:
    """Outcome of :func:`optimise_durations`.

    Attributes
    ----------
    plan : HybridPlan
        The plan at ``durations`` (feasible: every check of its report passes).
    durations : (n,) array
        The searched durations [s], in the order ``build`` takes them.
    objective, start_objective : float
        The cost (integral plus rho x duration) at the result and at the start (inf when the
        start is infeasible).
    n_evaluations, n_infeasible : int
        Plans built, and how many of them failed a check or could not be built.
    """

    plan: object
    durations: np.ndarray
    objective: float
    start_objective: float
    n_evaluations: int
    n_infeasible: int


def plan_cost(plan, time_weight: float = 0.0) -> float:
    """sum over phases of integral |x^(k)|^2 dt (44) plus ``time_weight`` x the plan's duration.

    Parameters
    ----------
    plan : HybridPlan or HybridPlan3D
        A solved plan.
    time_weight : float, optional
        Weight of the total duration [cost units per s] (default 0).

    Returns
    -------
    float
        The cost of (44) summed over the phases (x_L in taut, x_Q in slack phases) plus
        ``time_weight`` times ``plan.duration``.
    """
    return float(sum(ph.traj.cost for ph in plan.phases)) + time_weight * plan.duration


def _violation(plan, buffer: float = 0.0) -> float:
    """sum_c max(0, buffer - margin_c / max(|threshold_c|, floor)) over the report's checks (a check
    with no finite margin that fails counts 1): 0 when every check holds with ``buffer`` to spare."""
    v = 0.0
    for c in plan.report.checks:
        if np.isfinite(c.margin):
            # log1p: one wild check (a thrust spike of 1e5 N) must not drown the others
            v += math.log1p(max(0.0, buffer - c.margin / max(abs(c.threshold), VIOLATION_FLOOR)))
        elif not c.ok:
            v += 1.0
    return float(v)


class _Found(Exception):
    """Stops the feasibility phase at the first feasible plan."""


def optimise_durations(build: Callable[[np.ndarray], object], durations0, bounds, *, time_weight: float = 0.0,
                       max_evaluations: int = 150) -> DurationSearch:
    """Search the phase durations for the cheapest feasible plan.

    Parameters
    ----------
    build : callable ``build(durations) -> HybridPlan``
        Plans with the given durations [s], with ``check=False`` (so that a violating plan is
        returned with its report rather than raised); may raise TrajectoryError or ConfigError
        when the phases cannot connect (scored as infeasible).
    durations0 : (n,) array_like
        Starting durations [s], inside ``bounds``.
    bounds : sequence of (low, high)
        Per duration, 0 < low <= high [s] (low == high fixes it).
    time_weight : float
        rho >= 0 [cost units per s]: the price of time (the integral alone prefers slow plans).
    max_evaluations : int
        Plans built at most (each is one ``build`` call).

    Returns
    -------
    DurationSearch
    """
    d0 = np.asarray(durations0, dtype=float).reshape(-1)
    b = np.asarray(bounds, dtype=float)
    if b.shape != (d0.size, 2):
        raise ShapeError(f"`bounds` must be {d0.size} pairs (low, high), one per duration, got shape {b.shape}.")
    lo, hi = b[:, 0], b[:, 1]
    if not np.all(np.isfinite(b)) or np.any(lo <= 0) or np.any(lo > hi):
        raise ConfigError(f"`bounds` must be finite pairs with 0 < low <= high [s], got {b.tolist()!r}.")
    if np.any(d0 < lo) or np.any(d0 > hi):
        raise ConfigError(f"`durations0` {d0.tolist()!r} must lie inside `bounds` {b.tolist()!r}.")
    if not (np.isfinite(time_weight) and time_weight >= 0):
        raise ConfigError(f"`time_weight` must be a finite number >= 0, got {time_weight!r}.")
    if int(max_evaluations) < 1:
        raise ConfigError(f"`max_evaluations` must be >= 1, got {max_evaluations!r}.")
    from scipy.optimize import minimize

    free = lo < hi
    llo, lhi = np.log(lo), np.log(hi)
    cache: dict = {}
    count = {"n": 0, "bad": 0}

    def durations_of(u: np.ndarray) -> np.ndarray:
        logd = np.log(d0).copy()
        logd[free] = llo[free] + np.clip(u, 0.0, 1.0) * (lhi[free] - llo[free])
        return np.round(np.exp(logd), 6)          # the durations that are built are the ones reported

    def evaluate(d: np.ndarray):
        key = tuple(d)
        if key in cache:
            return cache[key]
        if count["n"] >= max_evaluations:
            raise StopIteration
        count["n"] += 1
        try:
            plan = build(d.copy())
        except (TrajectoryError, ConfigError):
            cache[key] = (2.0 * J_INFEASIBLE, None)
            count["bad"] += 1
            return cache[key]
        if plan.report is None or not plan.report.ok:
            count["bad"] += 1
            v = _violation(plan) if plan.report is not None else J_INFEASIBLE
            cache[key] = (J_INFEASIBLE + v, plan)
        else:
            cache[key] = (math.log(max(plan_cost(plan, time_weight), 1e-300)), plan)
        return cache[key]

    def nelder_mead(fun, u_start, maxfev):
        minimize(fun, u_start, method="Nelder-Mead", bounds=[(0.0, 1.0)] * int(free.sum()),
                 options={"maxfev": maxfev, "xatol": 1e-3, "fatol": 1e-9})

    u0 = (np.log(d0[free]) - llo[free]) / (lhi[free] - llo[free])
    start = evaluate(np.round(d0, 6))
    if free.any():
        try:
            # a coarse design first (3 levels per free duration, up to 3 of them; else the
            # start's axes): Nelder-Mead from one point stalls in a kinked, patchy feasible set
            n = int(free.sum())
            design = (list(itertools.product((0.1, 0.5, 0.9), repeat=n)) if n <= 3 else
                      [u0 + s * np.eye(n)[i] for i in range(n) for s in (-0.25, 0.25)])
            for u in design:
                evaluate(durations_of(np.asarray(u, dtype=float)))
            best_key = min(cache, key=lambda k: (cache[k][0], k))
            u0 = (np.log(np.asarray(best_key)[free]) - llo[free]) / (lhi[free] - llo[free])
            start_best = cache[best_key]
            if start_best[1] is None or not start_best[1].report.ok:
                # phase 1: reach feasibility with a margin (a penalty alone creeps up to the
                # boundary from outside and never crosses it)
                def f_feasible(u):
                    J, plan = evaluate(durations_of(u))
                    if plan is not None and plan.report.ok:
                        raise _Found(u)
                    return 2.0 * J_INFEASIBLE if plan is None else _violation(plan, FEASIBILITY_BUFFER)

                try:
                    nelder_mead(f_feasible, u0, max_evaluations)
                except _Found as hit:
                    u0 = np.asarray(hit.args[0], dtype=float)
            # phase 2: the cheapest feasible plan (an infeasible one always ranks below)
            nelder_mead(lambda u: evaluate(durations_of(u))[0], u0, max_evaluations)
        except StopIteration:
            pass
    key, (J, plan) = min(cache.items(), key=lambda kv: (kv[1][0], kv[0]))
    if plan is None or plan.report is None or not plan.report.ok:
        why = "; ".join(f"{c.name}: {c.detail or c.value}" for c in plan.report.failed()[:3]) \
            if plan is not None and plan.report is not None else "the phases cannot be connected"
        raise TrajectoryError(f"no feasible durations found within `bounds` in {count['n']} plans; "
                              f"the best violates: {why}")
    start_cost = plan_cost(start[1], time_weight) if start[1] is not None and start[1].report.ok else math.inf
    return DurationSearch(plan, np.array(key), plan_cost(plan, time_weight), start_cost, count["n"], count["bad"])
