"""The one planner loop (slung_ctrl.hybrid.planner.plan) behind plan_hybrid and plan_hybrid_3d."""

from __future__ import annotations

import numpy as np
import pytest

from slung_ctrl import HUMMINGBIRD, ConfigError
from slung_ctrl.hybrid import (Catch, HybridPlan, HybridPlan3D, Release, SlackPhase, TautPhase, feasibility,
                               plan_hybrid)
from slung_ctrl.hybrid.planar import PLANAR
from slung_ctrl.hybrid.planner import plan
from slung_ctrl.hybrid.spatial import SPATIAL

IDENTITY = 1e-12


def _phases(slack=0.5, sep=0.5):
    rel = Release(position=[-0.5, 0.5], velocity=[1.5, 1.0], jerk=[0.0, 5.0])
    return [TautPhase(durations=[1.5, 1.0], via=[[-1.5, 0.35]], release=rel),
            SlackPhase(durations=[slack], catch=Catch(angle=0.2, separation_rate=sep)),
            TautPhase(durations=[2.0], goal=[1.5, 0.5])]


def test_plan_hybrid_is_the_planar_loop():
    a = plan_hybrid(HUMMINGBIRD, [-2.5, 0.3], _phases(), check=False)
    b = plan(PLANAR, HUMMINGBIRD, [-2.5, 0.3], _phases(), check=False)
    assert type(a) is HybridPlan and type(b) is HybridPlan and a.geometry is PLANAR
    t = np.linspace(0.0, a.duration, 301)
    np.testing.assert_array_equal(a.sample(t).xs, b.sample(t).xs)
    assert a.report.as_dict() == b.report.as_dict() == feasibility(a).as_dict()


def test_geometries_name_their_plans_and_samples():
    assert PLANAR.plan_type is HybridPlan and SPATIAL.plan_type is HybridPlan3D
    assert (PLANAR.dim, SPATIAL.dim) == (2, 3)
    assert PLANAR.model.N_X == 8 and SPATIAL.model.N_X == 24


def test_planar_options_are_checked():
    with pytest.raises(ConfigError, match="`yaw` applies to the 3D planner"):
        plan_hybrid(HUMMINGBIRD, [-2.5, 0.3], _phases(), yaw=0.3)
    with pytest.raises(TypeError, match="no_such_option"):
        plan_hybrid(HUMMINGBIRD, [-2.5, 0.3], _phases(), no_such_option=1)


def test_sample_and_input_agree(rng):
    """PlanBase.sample (vectorised per phase) and _input_in (one time) give the same inputs."""
    p = plan_hybrid(HUMMINGBIRD, [-2.5, 0.3], _phases(), check=False)
    t = np.sort(rng.uniform(0.0, p.duration, 40))
    smp = p.sample(t)
    one = np.stack([p.input_at(float(ti), md) for ti, md in zip(t, smp.mode)])
    np.testing.assert_allclose(one, smp.input, rtol=IDENTITY, atol=IDENTITY * np.abs(smp.input).max())
