"""Outer search over hybrid-plan durations (slung_ctrl.hybrid.search).

The fast tests use the small taut-slack-taut spec of test_hybrid_trajectory.py: at its
hand-picked durations (2.5, 0.5, 2.5) s it violates the thrust limit in the slack phase (too short
for the ballistic arc), so the search must first reach feasibility and then lower the cost (44).
That spec is about the search, not a flight: its quadrotor turns upside down near the release at
every duration, so its tilt check is off (max_tilt=None). The slow test searches the slack
duration of the window passage with every check on.
"""

from __future__ import annotations

import numpy as np
import pytest

from slung_ctrl import HUMMINGBIRD
from slung_ctrl.errors import ConfigError, TrajectoryError
from slung_ctrl.hybrid import Catch, Release, SlackPhase, TautPhase, optimise_durations, plan_cost, plan_hybrid

BOUNDS = [(1.0, 5.0), (0.2, 1.0), (1.0, 5.0)]
INFEASIBLE_START = [2.5, 0.5, 2.5]
FEASIBLE_START = [3.5, 0.7, 4.0]        # feasible (a grid of 36 duration sets had 2 feasible)
DURATION_ATOL = 1e-9                    # [s] the plan's phases vs the reported durations


def _phases(d):
    return [TautPhase(durations=[d[0]], release=Release(position=[-0.3, 1.2], velocity=[2.2, 1.5], jerk=[20.0, 0.0])),
            SlackPhase(durations=[d[1]], catch=Catch(angle=np.radians(40), separation_rate=0.5)),
            TautPhase(durations=[d[2]], goal=[2.0, 0.3])]


def _build(d):
    return plan_hybrid(HUMMINGBIRD, [-2.5, 0.3], _phases(d), check=False, max_tilt=None)


@pytest.fixture(scope="module")
def from_infeasible():
    return optimise_durations(_build, INFEASIBLE_START, BOUNDS, max_evaluations=60)


def test_start_is_infeasible_and_the_search_reaches_a_feasible_plan(from_infeasible):
    assert not _build(INFEASIBLE_START).report.ok
    r = from_infeasible
    assert r.plan.report.ok and not r.plan.report.failed()
    assert np.isinf(r.start_objective) and np.isfinite(r.objective)
    # the plan is the one of the reported durations, and re-planning them with the checks on passes
    got = [ph.duration for ph in r.plan.phases]
    assert np.allclose(got, r.durations, atol=DURATION_ATOL)
    plan_hybrid(HUMMINGBIRD, [-2.5, 0.3], _phases(r.durations), max_tilt=None)   # check=True: raises if infeasible
    assert r.objective == pytest.approx(plan_cost(r.plan), rel=1e-12)
    assert all(lo <= d <= hi for d, (lo, hi) in zip(r.durations, BOUNDS))


def test_never_worse_than_a_feasible_start_and_deterministic():
    a = optimise_durations(_build, FEASIBLE_START, BOUNDS, max_evaluations=40)
    b = optimise_durations(_build, FEASIBLE_START, BOUNDS, max_evaluations=40)
    assert a.start_objective == pytest.approx(plan_cost(_build(FEASIBLE_START)), rel=1e-12)
    assert a.objective <= a.start_objective
    assert a.objective < 0.5 * a.start_objective          # measured: 0.15 x the start's cost
    assert np.array_equal(a.durations, b.durations) and a.objective == b.objective


def test_fixed_durations_and_bad_input():
    with pytest.raises(ConfigError, match="bounds"):
        optimise_durations(_build, FEASIBLE_START, [(1.0, 5.0), (1.0, 0.2), (1.0, 5.0)])
    with pytest.raises(ConfigError, match="inside `bounds`"):
        optimise_durations(_build, [6.0, 0.7, 4.0], BOUNDS)
    with pytest.raises(ConfigError, match="time_weight"):
        optimise_durations(_build, FEASIBLE_START, BOUNDS, time_weight=-1.0)
    # a slack phase pinned too short for the ballistic arc: no feasible durations, named
    with pytest.raises(TrajectoryError, match="no feasible durations.*slack"):
        optimise_durations(_build, [3.5, 0.3, 4.0], [(3.5, 3.5), (0.3, 0.3), (1.0, 5.0)], max_evaluations=12)


@pytest.mark.slow
def test_window_passage_slack_duration_search_keeps_every_check():
    """The scenario of analysis/window_passage.py with its slack duration free in [0.4, 0.6] s
    (all checks on, the tilt limit included): a feasible plan, never costlier than the script's."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "analysis" / "window_passage.py"
    spec = importlib.util.spec_from_file_location(path.stem, path)
    wp = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(wp)

    def build(d):
        return wp.make_plan(slack={**wp.SLACK, "durations": (float(d[0]),)}, check=False)

    d0 = wp.SLACK["durations"]
    r = optimise_durations(build, d0, [(0.4, 0.6)], max_evaluations=16)
    assert r.plan.report.ok
    assert r.objective <= r.start_objective == pytest.approx(plan_cost(build(d0)), rel=1e-12)
    (t1, t2), = r.plan.slack_intervals()
    assert t2 - t1 == pytest.approx(r.durations[0], abs=1e-9) and t2 - t1 >= 0.3
