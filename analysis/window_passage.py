"""Window passage with a zero-tension phase (paper Sec. I motivating scenario, Sec. III Definition 1).

A wall at x = 0 has an opening shorter than the 1 m cable, so the quadrotor and its hanging load
cannot pass together. The plan (taut -> slack -> taut, :func:`slung_ctrl.hybrid.plan_hybrid`):

1. taut: the load (flat output x_L) is swung up and forward; at the release t_1 it reaches the
   switching surface S_1 (xddot_L = -g e3, tension zero) moving through the opening;
2. slack: the load flies its ballistic arc through the opening while the quadrotor (flat output
   x_Q) follows through the opening, inside the sphere |x_Q - x_L| < l;
3. catch: beyond the wall the cable tightens (inelastic jerk of ``models.planar.impact``) and
   the last taut phase brings the load to rest.

The taut phases are placed on physically plausible paths: their via points (every 0.12 s) are
sampled from a pivot swing (``hybrid.jets.pivot_swing``: the load about a quadrotor
with a prescribed smooth acceleration), the release jet is where that swing's tension reaches
zero, and the last phase follows a swing-damping recovery from the planned post-impact state. The
minimum-derivative solves then give flat outputs whose inputs stay small (|M| ~ 0.3 N m).
The script plans (< 2 s), checks, flies the plan's inputs open loop through the hybrid model
(``hybrid.simulate.simulate_hybrid``, RK4 with events located by Brent's method) and closed loop
(the paper's cascade in the taut phases, a PD on the quadrotor position through its attitude in
the slack phase and near the switches), and writes ``reports/window_passage.json`` and
``reports/window_passage.png``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from slung_ctrl import HUMMINGBIRD, Gains, Vehicle
from slung_ctrl.models import planar
from slung_ctrl.hybrid import (Catch, Ceiling, Ground, InputLimits, Release, SlackPhase, TautPhase, Window,
                               compare_simulation, plan_hybrid, simulate_plan)
from slung_ctrl.hybrid import jets as hp
from slung_ctrl.hybrid import tracking as hybrid_tracking
from slung_ctrl.hybrid.tracking import fly_plan, tension_along

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _hybrid_common import jsonable, profile_panels, trace  # noqa: E402

REPORTS = Path(__file__).resolve().parents[1] / "reports"
VEHICLE: Vehicle = HUMMINGBIRD
# The opening (0.8 m) is shorter than the cable (1 m): hanging, the pair needs >= l + radii.
WINDOW = Window(wall_x=0.0, bottom=1.5, top=2.3, thickness=0.05)
CEILING = Ceiling(height=3.2)
OBSTACLES = (WINDOW, CEILING, Ground(height=0.0))
LOAD_RADIUS, QUAD_RADIUS = 0.05, 0.10          # [m]
# 15 N: the issue tracker's example gains file; 1 N m: a Hummingbird-class arm (0.17 m) x 6 N.
LIMITS = InputLimits(thrust_min=0.5, thrust_max=15.0, moment_max=1.0)
# Closed loop: the issue tracker's example gains (examples/hummingbird.yaml) for the taut cascade,
# and a PD on the quadrotor position (per unit mass) for the slack phase.
GAINS = Gains(quad_attitude=(900.0, 60.0), load_attitude=(5.5, 1.25), load_position=(0.36, 0.33))
SPLIT = "paper"                 # tier-3 law of (37)-(38) as printed (erratum P3-5 has the other)
SLACK_PD = hybrid_tracking.SLACK_PD             # [1/s^2, 1/s]
# The cascade's load-attitude reference p_d = -A/|A| (36) is undefined as the tension goes to zero
# (A -> 0 at the release): below this planned tension the quadrotor-position law flies instead.
SWITCH_TENSION = hybrid_tracking.SWITCH_TENSION  # [N]

#: Phase 1 (taut): the quadrotor, flying at V0 with the load hanging, accelerates, brakes and
#: accelerates again (smooth erf steps, [m/s^2] and [s]); the load swings up to the cable's
#: horizontal and the tension reaches zero by itself: the release.
SWING = {"v0": 2.0, "accel": 5.0, "brake": 5.0, "final": 3.0, "t_accel": 0.3, "t_brake": 1.4, "t_final": 2.1,
         "w_brake": 0.8, "w_final": 1.0}
RELEASE_AT = (-0.25, 1.9)        # [m] load position at the release (the swing is placed there)
KNOT_DT = 0.12                   # [s] via-point spacing on the swings
RELEASE_CONTINUITY = 1           # thrust-vector derivatives matched at the release (1: the state; M jumps)
#: Slack phase and catch: one polynomial segment (two would put a quadrotor via point at the middle
#: of the opening); re-tension at cable angle ``angle`` with the quadrotor's pre-impact velocity
#: ``quad_velocity`` [m/s].
SLACK = {"durations": (0.48,), "angle": 0.7854, "quad_velocity": (4.8, -0.3)}
#: Phase 3 (taut): from the catch the quadrotor blends into swing damping (a_x += k_d l phidot_L cos phi_L),
#: velocity damping and a position spring to the goal, holding its height.
RECOVERY = {"k_d": 2.5, "k_v": 2.4, "k_x": 1.2, "blend": 0.35, "duration": 6.0, "goal_x": 6.5, "skip": 0.24,
            "end_segment": 1.5}


def _erf_step(t: float, t0: float, w: float) -> float:
    from math import erf

    return 0.5 * (1.0 + erf((t - t0 - 0.5 * w) / (0.3 * w)))


def swing_phase(swing: dict = SWING):
    """Phase 1 from a pivot swing: start, via points, durations and the release jet."""
    v = VEHICLE
    a, b, c = swing["accel"], swing["brake"], swing["final"]

    def accel(t, y):
        ax = (a * _erf_step(t, swing["t_accel"], swing["w_brake"]) - (a + b) * _erf_step(t, swing["t_brake"], swing["w_brake"])
              + (b + c) * _erf_step(t, swing["t_final"], swing["w_final"]))
        return (ax, 0.0)

    z0 = RELEASE_AT[1]
    sw = hp.pivot_swing(v, (0.0, z0), (swing["v0"], 0.0), 0.0, 0.0, accel, 8.0, tension_event=0.0)
    t1 = sw["t_end"]
    shift = np.asarray(RELEASE_AT) - sw["load"](t1)
    n = max(1, int(round((t1 - KNOT_DT) / KNOT_DT)))
    knots = np.concatenate([np.linspace(0.0, t1 - KNOT_DT, n + 1), [t1]])
    via = np.array([sw["load"](t) + shift for t in knots[1:-1]])
    y1 = sw["state"](t1)
    p1, pp1 = np.array([np.sin(y1[4]), -np.cos(y1[4])]), np.array([np.cos(y1[4]), np.sin(y1[4])])
    vel = y1[2:4] + v.cable_length * y1[5] * pp1
    # x_L^(3..5) at t_1 from a quintic through the load acceleration just before the release
    h = np.arange(7) * 2e-3
    acc = np.array([sw["load_acceleration"](t1 - s) for s in h])
    coef = [np.polyfit(-h, acc[:, j], 5)[::-1] for j in range(2)]
    der = lambda k: np.array([coef[0][k], coef[1][k]]) * float(np.prod(np.arange(1, k + 1)))  # noqa: E731
    release = Release(position=RELEASE_AT, velocity=vel, jerk=der(1), snap=der(2), crackle=der(3))
    return {"start": sw["load"](0.0) + shift, "via": via, "durations": np.diff(knots), "release": release,
            "t_release": t1, "cable_at_release": p1}


def _catch(release: Release, slack: dict, tension_rates=None) -> Catch:
    """Catch spec from the quadrotor's pre-impact velocity: s = n.(v_L - v_Q), phidot_L = n_perp.(v_L - v_Q)/l."""
    D = float(sum(slack["durations"]))
    vl = release.velocity - np.array([0.0, VEHICLE.gravity]) * D
    ang = slack["angle"]
    n, n_perp = np.array([np.sin(ang), -np.cos(ang)]), np.array([np.cos(ang), np.sin(ang)])
    rel = vl - np.asarray(slack["quad_velocity"], dtype=float)
    return Catch(angle=ang, separation_rate=float(n @ rel), swing_rate=float(n_perp @ rel) / VEHICLE.cable_length,
                 tension_rates=tension_rates)


def _phases(ph1: dict, slack: dict, last: TautPhase, tension_rates=None) -> list:
    durations = slack["durations"]
    q_via = [[WINDOW.wall_x + WINDOW.thickness / 2, 0.5 * (WINDOW.bottom + WINDOW.top)]] if len(durations) > 1 else None
    return [TautPhase(durations=ph1["durations"], via=ph1["via"], release=ph1["release"]),
            SlackPhase(durations=durations, via=q_via, catch=_catch(ph1["release"], slack, tension_rates)),
            last]


def recovery_phase(plan, recovery: dict = RECOVERY) -> tuple:
    """Phase 3 from a pivot swing that starts at the planned post-impact state.

    Returns the TautPhase and the swing's tension derivatives T^(2), T^(3) just after the
    catch, which the catch spec takes so that the phase starts on the swing's own jet."""
    v = VEHICLE
    ev = [e for e in plan.events if e.kind == "taut"][0]
    fl = plan.sample([ev.t]).flags[0][1]
    xq0, vq0, aq0, jq0 = fl.x_Q[0, 0], fl.x_Q[0, 1], fl.x_Q[0, 2], fl.x_Q[0, 3]
    r = recovery
    z_hold = float(xq0[1])

    def accel(t, y):
        law = np.array([r["k_d"] * v.cable_length * y[5] * np.cos(y[4]) - r["k_v"] * y[2] - r["k_x"] * (y[0] - r["goal_x"]),
                        -r["k_v"] * y[3] - r["k_x"] * (y[1] - z_hold)])
        s = _erf_step(t, 0.0, 2.0 * r["blend"])
        return (1.0 - s) * (aq0 + jq0 * t * np.exp(-t / 0.1)) + s * law

    T2 = r["duration"]
    sw = hp.pivot_swing(v, xq0, vq0, fl.phi_L[0, 0], fl.phi_L[0, 1], accel, T2)
    knots = np.arange(r["skip"], T2 - r["end_segment"] + 1e-9, KNOT_DT)
    via = np.array([sw["load"](t) for t in knots])
    durations = np.diff(np.concatenate([[0.0], knots, [T2]]))
    h = np.arange(7) * 2e-3
    coef = np.polyfit(h, [sw["tension"](s) for s in h], 5)[::-1]
    rates = np.array([2.0 * coef[2], 6.0 * coef[3]])
    return TautPhase(durations=durations, via=via, goal=sw["load"](T2)), rates


def make_plan(swing: dict = SWING, slack: dict = SLACK, recovery: dict = RECOVERY, check: bool = True):
    """Plan the scenario (raises TrajectoryError naming any violated constraint).

    Two passes: the catch state does not depend on the last phase, so a provisional plan gives
    it; the recovery swing from that state supplies the last phase's via points.
    """
    ph1 = swing_phase(swing)
    kw = dict(start_derivatives=[[swing["v0"], 0.0]] + [[0.0, 0.0]] * 4, obstacles=OBSTACLES, load_radius=LOAD_RADIUS,
              quad_radius=QUAD_RADIUS, limits=LIMITS, release_continuity=RELEASE_CONTINUITY)
    provisional = plan_hybrid(VEHICLE, ph1["start"], _phases(ph1, slack, TautPhase(durations=[3.0], goal=(recovery["goal_x"], 1.0))),
                              check=False, **kw)
    last, rates = recovery_phase(provisional, recovery)
    return plan_hybrid(VEHICLE, ph1["start"], _phases(ph1, slack, last, rates), check=check, **kw)


# ------------------------------------------------------------------------------ closed loop

def fly_closed_loop(plan, dt: float = 1e-3, *, gains: Gains = GAINS, slack_pd: tuple = SLACK_PD,
                    x0: np.ndarray | None = None):
    """Fly the plan closed loop (:func:`slung_ctrl.hybrid.fly_plan`: the cascade
    while taut, the quadrotor-position law while slack and near the switches)."""
    return fly_plan(plan, gains, dt, slack_pd=slack_pd, switch_tension=SWITCH_TENSION, x0=x0, split=SPLIT)


def _tension_along(sim, u_fn) -> np.ndarray:
    return tension_along(sim, u_fn, VEHICLE)


def run(dt: float = 5e-4, *, plot: bool = True, closed_loop: bool = True, write: bool = True,
        perturbation: float = 0.02) -> dict:
    """Plan, check, fly open and closed loop; returns the plan, the runs and a summary."""
    t0 = time.perf_counter()
    plan = make_plan()
    planning_time = time.perf_counter() - t0
    sim = simulate_plan(plan, dt)
    ol = compare_simulation(plan, sim)
    rep = plan.report
    (t1, t2), = plan.slack_intervals()
    catch = [e for e in plan.events if e.kind == "taut"][0]
    summary = {
        "planning_time_s": planning_time,
        "plan_feasible": bool(rep.ok),
        "failed_checks": [c.name for c in rep.failed()],
        "window_opening_m": WINDOW.opening,
        "cable_length_m": VEHICLE.cable_length,
        "slack_interval_s": [t1, t2],
        "slack_duration_s": t2 - t1,
        "impact_speed_mps": catch.impact_speed,
        "impulse_Ns": catch.impulse,
        "energy_lost_J": catch.energy_lost,
        "tension_after_catch_N": catch.tension_after,
        "min_tension_outside_switches_N": rep.min_tension,
        "thrust_range_N": list(rep.thrust_range),
        "moment_range_Nm": list(rep.moment_range),
        "limits": asdict(LIMITS),
        "checks": [c.as_dict() for c in rep.checks],
        "open_loop_dt_s": dt,
        "open_loop": ol,
    }
    out = {"plan": plan, "sim": sim, "window": WINDOW, "summary": summary}
    if closed_loop:
        x0 = plan.initial_state().copy()
        x0[planar.XL] += perturbation          # a load offset the feedback must remove
        cl, _ = fly_closed_loop(plan, x0=x0)
        out["closed"] = cl
        summary["closed_loop"] = dict(compare_simulation(plan, cl), initial_load_offset_m=perturbation)
    if write:
        REPORTS.mkdir(exist_ok=True)
        smp = plan.sample(sim.t)
        ol_u = plan.input_function(sim.t)
        doc = {
            "vehicle": {"quad_mass": VEHICLE.quad_mass, "load_mass": VEHICLE.load_mass,
                        "cable_length": VEHICLE.cable_length, "quad_inertia": float(VEHICLE.planar_inertia),
                        "gravity": VEHICLE.gravity},
            "window": WINDOW.as_dict(),
            "ceiling": CEILING.as_dict(),
            "load_radius": LOAD_RADIUS, "quad_radius": QUAD_RADIUS,
            "plan": trace(smp.t, smp.x_L, smp.x_Q, smp.tension, smp.mode),
            "simulation": trace(sim.t, sim.xs[:, [0, 1]], sim.xs[:, [2, 3]], _tension_along(sim, ol_u), sim.mode),
            "summary": jsonable(summary),
        }
        (REPORTS / "window_passage.json").write_text(json.dumps(doc))
    if plot:
        _figure(out)
    return out



def _figure(out: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plan, sim = out["plan"], out["sim"]
    t = sim.t
    smp = plan.sample(t)
    fig = plt.figure(figsize=(13, 8))
    ax = fig.add_subplot(2, 1, 1)
    w = WINDOW
    ax.add_patch(plt.Rectangle((w.wall_x, 0.0), w.thickness, w.bottom, color="0.3"))
    ax.add_patch(plt.Rectangle((w.wall_x, w.top), w.thickness, CEILING.height - w.top, color="0.3"))
    ax.axhline(CEILING.height, color="0.3", lw=3)
    ax.axhline(0.0, color="saddlebrown", lw=2)
    ax.plot(*smp.x_L.T, "b-", lw=2, label="load, plan")
    ax.plot(*smp.x_Q.T, "r-", lw=2, label="quadrotor, plan")
    ax.plot(*sim.xs[:, [0, 1]].T, "c--", lw=1, label="load, open loop")
    ax.plot(*sim.xs[:, [2, 3]].T, "m--", lw=1, label="quadrotor, open loop")
    if "closed" in out:
        cl = out["closed"]
        ax.plot(*cl.xs[:, [0, 1]].T, ":", color="navy", lw=1, label="load, closed loop")
        ax.plot(*cl.xs[:, [2, 3]].T, ":", color="darkred", lw=1, label="quadrotor, closed loop")
    step = max(1, t.size // 60)
    for i in range(0, t.size, step):
        ax.plot([smp.x_L[i, 0], smp.x_Q[i, 0]], [smp.x_L[i, 1], smp.x_Q[i, 1]],
                color="0.6" if smp.mode[i] == "taut" else "orange", lw=0.6)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    s = out["summary"]
    ax.set_title(f"Window passage: opening {w.opening:.2f} m < l = {VEHICLE.cable_length:.0f} m; "
                 f"slack {s['slack_duration_s']:.3f} s; impact {s['impact_speed_mps']:.2f} m/s, "
                 f"{s['energy_lost_J']:.3f} J lost; planned in {s['planning_time_s']:.2f} s")
    ax.legend(fontsize=7, ncol=3, loc="upper left")
    profile_panels(fig, t, smp, plan.slack_intervals(), LIMITS)
    fig.tight_layout()
    REPORTS.mkdir(exist_ok=True)
    fig.savefig(REPORTS / "window_passage.png", dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dt", type=float, default=5e-4, help="simulation step [s] (default 5e-4; <= 1e-3)")
    p.add_argument("--no-plot", action="store_true", help="skip the figure")
    p.add_argument("--no-closed-loop", action="store_true", help="skip the closed-loop run")
    a = p.parse_args(argv)
    out = run(a.dt, plot=not a.no_plot, closed_loop=not a.no_closed_loop)
    s = out["summary"]
    ol = s["open_loop"]
    print(f"planning time          {s['planning_time_s']:.3f} s (feasible: {s['plan_feasible']})")
    print(f"slack interval         [{s['slack_interval_s'][0]:.4f}, {s['slack_interval_s'][1]:.4f}] s "
          f"({s['slack_duration_s']:.3f} s of zero tension)")
    print(f"impact                 {s['impact_speed_mps']:.3f} m/s, impulse {s['impulse_Ns']:.4f} N s, "
          f"energy lost {s['energy_lost_J']:.4f} J")
    print(f"thrust / moment        [{s['thrust_range_N'][0]:.2f}, {s['thrust_range_N'][1]:.2f}] N, "
          f"[{s['moment_range_Nm'][0]:.3f}, {s['moment_range_Nm'][1]:.3f}] N m")
    print(f"open loop vs plan      load {ol['max_load_dev_before_impact_m']:.2e} / {ol['max_load_dev_after_impact_m']:.2e} m, "
          f"quad {ol['max_quad_dev_before_impact_m']:.2e} / {ol['max_quad_dev_after_impact_m']:.2e} m (before / after impact)")
    print(f"slack interval error   {ol['slack_interval_error_s']:.2e} s; momentum error {ol['impact_momentum_error_Ns']}")
    if "closed_loop" in s:
        cl = s["closed_loop"]
        print(f"closed loop vs plan    load {cl['max_load_dev_before_impact_m']:.3f} / {cl['max_load_dev_after_impact_m']:.3f} m "
              f"(from a {cl['initial_load_offset_m']} m offset); slack {cl['sim_slack_intervals']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
