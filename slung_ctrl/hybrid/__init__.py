"""Hybrid plans with zero-tension phases (paper Sec. III, Definition 1), planar and 3D.

The package sits above :mod:`slung_ctrl.control` and :mod:`slung_ctrl.sim`, beside
:mod:`slung_ctrl.verify`. Its modules, bottom up:

* :mod:`.phases`: the phase specs (taut, slack, release, catch; planar and ``...3D``) and
  :class:`InputLimits`;
* :mod:`.obstacles`: planar and 3D shapes with exact signed distances;
* :mod:`.jets`: the exact phase maths (release quotient, ballistic arc, catch jet, pivot swing);
* :mod:`.simulate`: the hybrid integrator with located mode switches (guards S_1, S_2, resets),
  open-loop flight of a plan and its comparison with the plan;
* :mod:`.records`: plan records, the :class:`~.records.Geometry` protocol and the shared plan record;
* :mod:`.feasibility`: the dense-grid checks of a plan;
* :mod:`.planner`: the one planner loop over a geometry;
* :mod:`.planar`, :mod:`.spatial`: the two geometries (model module, state packing, attitude from
  thrust) and their plans, :func:`plan_hybrid` and :func:`plan_hybrid_3d`;
* :mod:`.search`: the outer search over phase durations, :func:`optimise_durations`;
* :mod:`.tracking`, :mod:`.tracking_3d`: closed-loop flight of a plan, :func:`fly_plan` and
  :func:`fly_plan_3d`.
"""

from __future__ import annotations

from .feasibility import feasibility
from .obstacles import Box, Ceiling, Ceiling3D, Ground, Ground3D, Window, Window3D
from .phases import (Catch, Catch3D, InputLimits, Release, Release3D, SlackPhase, SlackPhase3D, TautPhase,
                     TautPhase3D)
from .records import FeasibilityReport, PlanCheck, PlanEvent, PlanSample, PlanSample3D
from .planar import HybridPlan, plan_hybrid
from .search import DurationSearch, optimise_durations, plan_cost
from .simulate import HybridTrajectory, compare_simulation, simulate_hybrid, simulate_plan
from .spatial import HybridPlan3D, compare_simulation_3d, feasibility_3d, plan_hybrid_3d, simulate_plan_3d
from .tracking import fly_plan
from .tracking_3d import fly_plan_3d

__all__ = [
    "Box", "Catch", "Catch3D", "Ceiling", "Ceiling3D", "DurationSearch", "FeasibilityReport", "Ground", "Ground3D",
    "HybridPlan", "HybridPlan3D", "HybridTrajectory", "InputLimits", "PlanCheck", "PlanEvent", "PlanSample",
    "PlanSample3D", "Release", "Release3D", "SlackPhase", "SlackPhase3D", "TautPhase", "TautPhase3D", "Window",
    "Window3D", "compare_simulation", "compare_simulation_3d", "feasibility", "feasibility_3d", "fly_plan",
    "fly_plan_3d", "optimise_durations", "plan_cost", "plan_hybrid", "plan_hybrid_3d", "simulate_hybrid",
    "simulate_plan", "simulate_plan_3d",
]
