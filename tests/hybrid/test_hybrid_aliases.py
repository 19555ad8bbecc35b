"""The old import paths of the hybrid planner (before issue 14) still work, and warn.

Each deprecated module forwards its names to :mod:`slung_ctrl.hybrid` with a
DeprecationWarning that names the new home; the alias goes in the next release.
"""

from __future__ import annotations

import importlib

import pytest

import slung_ctrl.hybrid as hybrid
from slung_ctrl.hybrid import jets, obstacles, search, simulate, tracking, tracking_3d

# (old module, name, the object it must forward to)
OLD_PATHS = [
    ("slung_ctrl.trajectory.hybrid", "plan_hybrid", hybrid.plan_hybrid),
    ("slung_ctrl.trajectory.hybrid", "HybridPlan", hybrid.HybridPlan),
    ("slung_ctrl.trajectory.hybrid", "feasibility", hybrid.feasibility),
    ("slung_ctrl.trajectory.hybrid_spatial", "plan_hybrid_3d", hybrid.plan_hybrid_3d),
    ("slung_ctrl.trajectory.hybrid_spatial", "Window3D", hybrid.Window3D),
    ("slung_ctrl.trajectory.hybrid_phases", "catch_jet", jets.catch_jet),
    ("slung_ctrl.trajectory.hybrid_obstacles", "Window", obstacles.Window),
    ("slung_ctrl.trajectory.hybrid_search", "optimise_durations", search.optimise_durations),
    ("slung_ctrl.models.hybrid", "simulate_hybrid", simulate.simulate_hybrid),
    ("slung_ctrl.sim.hybrid_tracking", "fly_plan", tracking.fly_plan),
    ("slung_ctrl.sim.hybrid_tracking_3d", "fly_plan_3d", tracking_3d.fly_plan_3d),
    ("slung_ctrl.trajectory", "plan_hybrid", hybrid.plan_hybrid),
    ("slung_ctrl.trajectory", "plan_hybrid_3d", hybrid.plan_hybrid_3d),
    ("slung_ctrl.trajectory", "optimise_durations", hybrid.optimise_durations),
]


@pytest.mark.parametrize(("old", "name", "new"), OLD_PATHS, ids=[f"{o}.{n}" for o, n, _ in OLD_PATHS])
def test_old_path_forwards_with_a_deprecation_warning(old, name, new):
    module = importlib.import_module(old)
    with pytest.warns(DeprecationWarning, match=rf"`{old}\.{name}` is deprecated.*slung_ctrl\.hybrid"):
        got = getattr(module, name)
    assert got is new


def test_from_import_of_an_old_path_warns():
    with pytest.warns(DeprecationWarning, match="slung_ctrl.trajectory.hybrid.plan_hybrid"):
        from slung_ctrl.trajectory.hybrid import plan_hybrid
    assert plan_hybrid is hybrid.plan_hybrid


def test_unknown_names_still_raise_attribute_error():
    import slung_ctrl.trajectory as trajectory
    from slung_ctrl.trajectory import hybrid as old

    with pytest.raises(AttributeError, match="no_such_name"):
        old.no_such_name  # noqa: B018
    # the package forwards only the hybrid names it used to export
    with pytest.raises(AttributeError, match="catch_jet"):
        trajectory.catch_jet  # noqa: B018
