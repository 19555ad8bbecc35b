"""Transport under a ceiling over a ground obstacle (paper Sec. I motivating scenario).

A ceiling keeps the quadrotor low (z_Q + r_Q <= 2 m) and a box stands on the ground in the way
(1.15 m high): with the load hanging 1 m below the quadrotor the pair cannot pass, so the load must
swing over the box. The quadrotor, starting at rest with the load hanging, accelerates and brakes
(smooth erf steps) so that the load swings forward over the box, then damps the swing and stops.
The plan is one taut phase of :func:`slung_ctrl.hybrid.plan_hybrid` whose via points
(every 0.12 s) are sampled from that pivot swing (``hybrid.jets.pivot_swing``); the
planner checks the tension margin, the ceiling, the box and the ground for the load, the
quadrotor and the cable chord on a 1 ms grid. The plan's inputs are then flown open loop through
``hybrid.simulate.simulate_hybrid`` and closed loop with the paper's cascade (the closed-loop law of
``window_passage.py``). Writes ``reports/ceiling_flight.json`` and ``reports/ceiling_flight.png``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from slung_ctrl import HUMMINGBIRD, Vehicle
from slung_ctrl.models import planar
from slung_ctrl.hybrid import (Box, Ceiling, Ground, InputLimits, TautPhase, compare_simulation, plan_hybrid,
                               simulate_plan)
from slung_ctrl.hybrid import jets as hp

sys.path.insert(0, str(Path(__file__).resolve().parent))
import window_passage as _wp  # noqa: E402  (shared closed-loop law)
from _hybrid_common import jsonable, profile_panels, trace  # noqa: E402

REPORTS = Path(__file__).resolve().parents[1] / "reports"
VEHICLE: Vehicle = HUMMINGBIRD
CEILING = Ceiling(height=2.0)
BOX = Box(x_min=-0.2, x_max=0.2, z_max=1.15)      # [m] the obstacle the load swings over
OBSTACLES = (CEILING, BOX, Ground(height=0.0))
LOAD_RADIUS, QUAD_RADIUS = 0.05, 0.10
LIMITS = InputLimits(thrust_min=0.5, thrust_max=15.0, moment_max=1.0)
Z_FLIGHT = 1.85                                  # [m] quadrotor height (0.05 m under the ceiling margin)
#: Quadrotor acceleration profile [m/s^2, s]: accelerate, brake briefly (the load swings forward
#: and up while the quadrotor still moves at ~2 m/s, so it crosses the box high), release the
#: brake, then damp the swing (a_x += k_d l phidot_L cos phi_L) and stop (velocity damping k_v).
SWING = {"accel": 4.0, "brake": 4.0, "t_accel": 0.2, "t_brake": 1.4, "t_release": 2.0, "width": 0.8,
         "k_d": 2.0, "k_v": 1.0, "t_damp": 3.2, "duration": 10.0, "end_segment": 1.5}
KNOT_DT = 0.12


def swing(params: dict = SWING) -> dict:
    """The pivot swing; the box is centred where the load's lowest point over a box-wide strip
    (plus the load radius) is highest, i.e. where it crosses highest."""
    v = VEHICLE
    P = params
    step = _wp._erf_step

    def accel(t, y):
        ax = P["accel"] * step(t, P["t_accel"], P["width"]) - (P["accel"] + P["brake"]) * step(t, P["t_brake"], P["width"]) \
            + P["brake"] * step(t, P["t_release"], P["width"])
        s = step(t, P["t_damp"], 0.6)
        law = P["k_d"] * v.cable_length * y[5] * np.cos(y[4]) - P["k_v"] * y[2]
        return ((1.0 - s) * ax + s * law, 0.0)

    sw = hp.pivot_swing(v, (0.0, Z_FLIGHT), (0.0, 0.0), 0.0, 0.0, accel, P["duration"])
    X = np.array([sw["load"](ti) for ti in np.linspace(0.0, P["duration"], 4000)])
    half = 0.5 * (BOX.x_max - BOX.x_min) + LOAD_RADIUS
    centres = np.linspace(X[:, 0].min() + 1.0, X[:, 0].max() - 1.0, 600)
    lowest = [X[np.abs(X[:, 0] - c) <= half, 1].min() for c in centres]
    centre = centres[int(np.argmax(lowest))]
    sw["shift"] = np.array([0.5 * (BOX.x_min + BOX.x_max) - centre, 0.0])
    return sw


def make_plan(params: dict = SWING, check: bool = True):
    """Plan the transport (one taut phase through the swing's via points, rest to rest)."""
    sw = swing(params)
    T = params["duration"]
    knots = np.arange(KNOT_DT, T - params["end_segment"] + 1e-9, KNOT_DT)
    via = np.array([sw["load"](t) for t in knots]) + sw["shift"]
    durations = np.diff(np.concatenate([[0.0], knots, [T]]))
    goal = sw["load"](T) + sw["shift"]
    start = sw["load"](0.0) + sw["shift"]
    return plan_hybrid(VEHICLE, start, [TautPhase(durations=durations, via=via, goal=goal)], obstacles=OBSTACLES,
                       load_radius=LOAD_RADIUS, quad_radius=QUAD_RADIUS, limits=LIMITS, check=check)


def run(dt: float = 1e-3, *, plot: bool = True, closed_loop: bool = True, write: bool = True,
        perturbation: float = 0.02) -> dict:
    """Plan, check, fly open and closed loop; returns the plan, the runs and a summary."""
    t0 = time.perf_counter()
    plan = make_plan()
    planning_time = time.perf_counter() - t0
    sim = simulate_plan(plan, dt)
    rep = plan.report
    s = plan.sample(sim.t)
    hanging_bottom = Z_FLIGHT - VEHICLE.cable_length - LOAD_RADIUS
    summary = {
        "planning_time_s": planning_time,
        "plan_feasible": bool(rep.ok),
        "failed_checks": [c.name for c in rep.failed()],
        "hanging_load_bottom_m": hanging_bottom,
        "box_height_m": BOX.z_max,
        "ceiling_m": CEILING.height,
        "max_load_angle_deg": float(np.degrees(np.nanmax(np.abs(s.phi_L[:, 0])))),
        "min_tension_N": float(s.tension.min()),
        "thrust_range_N": list(rep.thrust_range),
        "moment_range_Nm": list(rep.moment_range),
        "checks": [c.as_dict() for c in rep.checks],
        "open_loop": compare_simulation(plan, sim),
    }
    out = {"plan": plan, "sim": sim, "summary": summary}
    if closed_loop:
        x0 = plan.initial_state().copy()
        x0[planar.XL] += perturbation
        cl, _ = _wp.fly_closed_loop(plan, x0=x0)
        out["closed"] = cl
        summary["closed_loop"] = dict(compare_simulation(plan, cl), initial_load_offset_m=perturbation)
    if write:
        REPORTS.mkdir(exist_ok=True)
        ol_u = plan.input_function(sim.t)
        T_sim = np.zeros(sim.t.size)
        for i, (t, xs) in enumerate(zip(sim.t, sim.xs)):
            x = planar.slack_to_taut(xs, VEHICLE)
            T_sim[i] = float(planar.tension(x, ol_u(float(t), x, "taut"), VEHICLE))
        doc = {"vehicle": {"quad_mass": VEHICLE.quad_mass, "load_mass": VEHICLE.load_mass,
                           "cable_length": VEHICLE.cable_length, "quad_inertia": float(VEHICLE.planar_inertia),
                           "gravity": VEHICLE.gravity},
               "ceiling": CEILING.as_dict(), "box": BOX.as_dict(),
               "plan": trace(s.t, s.x_L, s.x_Q, s.tension, s.mode),
               "simulation": trace(sim.t, sim.xs[:, [0, 1]], sim.xs[:, [2, 3]], T_sim, sim.mode),
               "summary": jsonable(summary)}
        (REPORTS / "ceiling_flight.json").write_text(json.dumps(doc))
    if plot:
        _figure(out)
    return out


def _figure(out: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plan, sim = out["plan"], out["sim"]
    smp = plan.sample(sim.t)
    fig = plt.figure(figsize=(12, 7.5))
    ax = fig.add_subplot(2, 1, 1)
    ax.add_patch(plt.Rectangle((BOX.x_min, 0.0), BOX.x_max - BOX.x_min, BOX.z_max, color="0.3"))
    ax.axhline(CEILING.height, color="0.3", lw=3)
    ax.axhline(0.0, color="saddlebrown", lw=2)
    ax.plot(*smp.x_L.T, "b-", lw=2, label="load, plan")
    ax.plot(*smp.x_Q.T, "r-", lw=2, label="quadrotor, plan")
    ax.plot(*sim.xs[:, [0, 1]].T, "c--", lw=1, label="load, open loop")
    if "closed" in out:
        ax.plot(*out["closed"].xs[:, [0, 1]].T, ":", color="navy", lw=1, label="load, closed loop")
        ax.plot(*out["closed"].xs[:, [2, 3]].T, ":", color="darkred", lw=1, label="quadrotor, closed loop")
    step = max(1, sim.t.size // 70)
    for i in range(0, sim.t.size, step):
        ax.plot([smp.x_L[i, 0], smp.x_Q[i, 0]], [smp.x_L[i, 1], smp.x_Q[i, 1]], color="0.6", lw=0.6)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    s = out["summary"]
    ax.set_title(f"Ceiling flight: load swings {s['max_load_angle_deg']:.0f} deg over a {BOX.z_max:.1f} m box "
                 f"(hanging bottom {s['hanging_load_bottom_m']:.2f} m); planned in {s['planning_time_s']:.2f} s")
    ax.legend(fontsize=7, ncol=3, loc="lower left")
    profile_panels(fig, sim.t, smp)
    fig.tight_layout()
    REPORTS.mkdir(exist_ok=True)
    fig.savefig(REPORTS / "ceiling_flight.png", dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dt", type=float, default=1e-3, help="simulation step [s] (default 1e-3)")
    p.add_argument("--no-plot", action="store_true", help="skip the figure")
    p.add_argument("--no-closed-loop", action="store_true", help="skip the closed-loop run")
    a = p.parse_args(argv)
    out = run(a.dt, plot=not a.no_plot, closed_loop=not a.no_closed_loop)
    s = out["summary"]
    ol = s["open_loop"]
    print(f"planning time        {s['planning_time_s']:.3f} s (feasible: {s['plan_feasible']}, failed: {s['failed_checks']})")
    print(f"load swing           {s['max_load_angle_deg']:.1f} deg; min tension {s['min_tension_N']:.3f} N")
    print(f"thrust / moment      [{s['thrust_range_N'][0]:.2f}, {s['thrust_range_N'][1]:.2f}] N, "
          f"[{s['moment_range_Nm'][0]:.3f}, {s['moment_range_Nm'][1]:.3f}] N m")
    print(f"open loop vs plan    load {ol['max_load_dev_before_impact_m']:.2e} m, quad {ol['max_quad_dev_before_impact_m']:.2e} m; "
          f"clearances {ol['sim_clearances_m']}")
    if "closed_loop" in s:
        cl = s["closed_loop"]
        print(f"closed loop vs plan  load {cl['max_load_dev_before_impact_m']:.3f} m (from a {cl['initial_load_offset_m']} m offset)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
