"""3D window passage through an oblique wall, with a zero-tension phase (paper Sec. III, Definition 1).

A vertical wall whose normal is at ``WALL_ANGLE`` (25 deg) to the flight direction has an
opening 0.8 m high (shorter than the 1 m cable) and 1.4 m wide. The quadrotor flies along x
while a lateral acceleration pulse swings the load out of the vertical plane, so the cable, the
release direction and the ballistic arc are all out of plane and the wall cuts the path
obliquely: the problem does not reduce to the planar one. The plan
(:func:`slung_ctrl.hybrid.plan_hybrid_3d`):

1. taut: via points every 0.12 s on a 3D pivot swing (``pivot_swing_3d``: the load about a
   quadrotor with a prescribed smooth acceleration) up to the instant its tension reaches zero,
   the release (S_1: xddot_L = -g e3, jerk from the swing);
2. slack: the load flies its ballistic arc through the opening; the quadrotor (flat output x_Q)
   follows through the opening inside the sphere |x_Q - x_L| < l;
3. catch beyond the wall (inelastic jerk, ``models.spatial.impact``), and a last taut phase on a
   3D swing-damping recovery from the planned post-impact state.

Yaw psi(t) turns smoothly by ``YAW_TURN`` over the flight (a 3D attitude throughout). The script
plans (bar: < 2 s), checks on a 1 ms grid, flies the plan's inputs open loop through the 3D
hybrid model (``hybrid.simulate.simulate_hybrid(..., model=spatial_model())``, RK4 with located
events), flies it closed loop from a 2 cm load offset (``hybrid.fly_plan_3d``: the
3D geometric cascade while taut, a geometric quadrotor-position law while slack and near the
switches; ``--no-closed-loop`` skips it), and writes ``reports/window_passage_3d.json`` and
``reports/window_passage_3d.png``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict
from math import erf
from pathlib import Path

import numpy as np

from slung_ctrl import HUMMINGBIRD, Gains, Vehicle
from slung_ctrl.models import spatial
from slung_ctrl.hybrid import (Catch3D, Ceiling3D, Ground3D, InputLimits, Release3D, SlackPhase3D, TautPhase3D,
                               Window3D, compare_simulation_3d, plan_hybrid_3d, simulate_plan_3d)
from slung_ctrl.hybrid.spatial import pivot_swing_3d
from slung_ctrl.hybrid.tracking_3d import SLACK_PD, SWITCH_TENSION, fly_plan_3d, tension_along_3d

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _hybrid_common import jsonable, profile_panels, trace  # noqa: E402

REPORTS = Path(__file__).resolve().parents[1] / "reports"
VEHICLE: Vehicle = HUMMINGBIRD
LOAD_RADIUS, QUAD_RADIUS = 0.05, 0.10            # [m]
LIMITS = InputLimits(thrust_min=0.5, thrust_max=15.0, moment_max=1.0)
WALL_ANGLE = np.radians(25.0)                    # [rad] wall normal from the flight direction (x)
#: opening in wall coordinates: lateral (along the wall) and height [m]
OPENING = {"half_width": 0.7, "bottom": 1.5, "top": 2.3, "thickness": 0.05}
CEILING_HEIGHT = 3.2                             # [m]
#: Phase 1: flying at v0 along x with the load hanging, the quadrotor accelerates, brakes and
#: accelerates again along x (erf steps, [m/s^2], [s]) while a lateral pulse (``lat``, between
#: ``t_lat0`` and ``t_lat1``) swings the load out of plane; the tension reaches zero: the release.
SWING = {"v0": 2.0, "accel": 5.0, "brake": 5.0, "final": 3.0, "t_accel": 0.3, "t_brake": 1.4, "t_final": 2.1,
         "w_brake": 0.8, "w_final": 1.0, "lat": 1.2, "t_lat0": 0.8, "t_lat1": 1.6, "w_lat": 0.8}
RELEASE_AT = (-0.25, 0.0, 1.9)                   # [m] load position at the release (the swing is placed there)
KNOT_DT = 0.12                                   # [s]
#: Slack phase: duration [s]; catch with the cable at ``angle`` from the downward vertical,
#: towards the load's horizontal velocity; the quadrotor then moves at ``quad_speed`` along that
#: direction and ``quad_vz`` vertically, laterally with the load.
SLACK = {"durations": (0.48,), "angle": 0.7854, "quad_speed": 4.8, "quad_vz": -0.3}
#: Last phase: swing damping, velocity damping and a spring to ``goal`` (x, y offset from the
#: catch), blended in from the catch.
RECOVERY = {"k_d": 2.5, "k_v": 2.4, "k_x": 1.2, "blend": 0.35, "duration": 6.0, "goal_x": 6.5, "goal_dy": 0.8,
            "skip": 0.24, "end_segment": 1.5}
YAW_TURN = np.radians(30.0)                      # [rad] yaw change over the flight
#: closed loop: the planar window passage's cascade gains (tier 1 on all three body axes)
GAINS = Gains(quad_attitude=(900.0, 60.0), load_attitude=(5.5, 1.25), load_position=(0.36, 0.33))
SPLIT = "paper"                 # tier-3 law of (37)-(38) as printed (erratum P3-5 has the other)


def _step(t: float, t0: float, w: float) -> float:
    return 0.5 * (1.0 + erf((t - t0 - 0.5 * w) / (0.3 * w)))


def yaw_profile(duration: float, turn: float = YAW_TURN):
    """psi(t) = turn * s(t / duration), s a quintic smoothstep (rest to rest): (t (M,)) -> (M, 3)."""
    def yaw(t):
        u = np.clip(np.asarray(t, dtype=float) / duration, 0.0, 1.0)
        s = u ** 3 * (10 - 15 * u + 6 * u ** 2)
        ds = 30 * u ** 2 * (1 - u) ** 2 / duration
        dds = 60 * u * (1 - u) * (1 - 2 * u) / duration ** 2
        return np.stack([turn * s, turn * ds, turn * dds], axis=-1)
    return yaw


def _jet_at(fn, t1: float, sign: float) -> np.ndarray:
    """Derivatives 1..3 at t1 of a vector function sampled on one side (quintic fit, 7 points)."""
    h = np.arange(7) * 2e-3
    vals = np.array([fn(t1 + sign * s) for s in h])
    coef = [np.polyfit(sign * h, vals[:, j], 5)[::-1] for j in range(vals.shape[1])]
    return np.array([[c[k] * float(np.prod(np.arange(1, k + 1))) for c in coef] for k in range(1, 4)])


def swing_phase(swing: dict = SWING) -> dict:
    """Phase 1 from a 3D pivot swing: start, via points, durations and the release jet."""
    s = swing
    a, b, c = s["accel"], s["brake"], s["final"]

    def accel(t, y):
        ax = (a * _step(t, s["t_accel"], s["w_brake"]) - (a + b) * _step(t, s["t_brake"], s["w_brake"])
              + (b + c) * _step(t, s["t_final"], s["w_final"]))
        ay = s["lat"] * (_step(t, s["t_lat0"], s["w_lat"]) - _step(t, s["t_lat1"], s["w_lat"]))
        return (ax, ay, 0.0)

    sw = pivot_swing_3d(VEHICLE, (0.0, 0.0, RELEASE_AT[2]), (s["v0"], 0.0, 0.0), (0.0, 0.0, -1.0), (0.0, 0.0, 0.0),
                        accel, 8.0, tension_event=0.0)
    t1 = sw["t_end"]
    shift = np.asarray(RELEASE_AT) - sw["load"](t1)
    n = max(1, int(round((t1 - KNOT_DT) / KNOT_DT)))
    knots = np.concatenate([np.linspace(0.0, t1 - KNOT_DT, n + 1), [t1]])
    via = np.array([sw["load"](t) + shift for t in knots[1:-1]])
    der = _jet_at(sw["load_acceleration"], t1, -1.0)          # x_L^(3..5) at t_1 from the left
    release = Release3D(position=RELEASE_AT, velocity=sw["load_velocity"](t1), jerk=der[0], snap=der[1],
                        crackle=der[2])
    return {"start": sw["load"](0.0) + shift, "via": via, "durations": np.diff(knots), "release": release,
            "t_release": t1}


def _catch(release: Release3D, slack: dict, tension_rates=None) -> Catch3D:
    """Catch spec from the quadrotor's pre-impact velocity (relative velocity -> s and pdot)."""
    D = float(sum(slack["durations"]))
    g = np.array([0.0, 0.0, VEHICLE.gravity])
    vl = release.velocity - g * D
    h = vl * np.array([1.0, 1.0, 0.0])
    h /= np.linalg.norm(h)
    ang = slack["angle"]
    n = np.sin(ang) * h - np.cos(ang) * np.array([0.0, 0.0, 1.0])
    vq = slack["quad_speed"] * h + np.array([0.0, 0.0, slack["quad_vz"]])
    rel = vl - vq
    s = float(n @ rel)
    return Catch3D(direction=n, separation_rate=s, cable_rate=(rel - s * n) / VEHICLE.cable_length,
                   tension_rates=tension_rates)


def obstacles(plan_release: Release3D, slack: dict = SLACK) -> tuple:
    """The oblique wall placed across the ballistic arc (the opening centred on the load's
    crossing point), the ceiling and the ground."""
    n = np.array([np.cos(WALL_ANGLE), np.sin(WALL_ANGLE), 0.0])
    u = np.array([-np.sin(WALL_ANGLE), np.cos(WALL_ANGLE), 0.0])
    origin = np.zeros(3)                                      # wall through (0, 0): near x = 0 like the planar case
    # where the ballistic arc crosses the near face s = 0 (first root of n . (x(t) - o) = 0)
    x1, v1 = plan_release.position, plan_release.velocity
    tc = -(n @ (x1 - origin)) / (n @ v1)
    lat = float(u @ (x1 + v1 * tc - origin))
    w = OPENING
    wall = Window3D(origin=(0.0, 0.0), normal_angle=WALL_ANGLE, left=lat - w["half_width"], right=lat + w["half_width"],
                    bottom=w["bottom"], top=w["top"], thickness=w["thickness"])
    return (wall, Ceiling3D(height=CEILING_HEIGHT), Ground3D(height=0.0))


def _phases(ph1: dict, slack: dict, last: TautPhase3D, tension_rates=None) -> list:
    return [TautPhase3D(durations=ph1["durations"], via=ph1["via"], release=ph1["release"]),
            SlackPhase3D(durations=slack["durations"], catch=_catch(ph1["release"], slack, tension_rates)),
            last]


def recovery_phase(plan, recovery: dict = RECOVERY) -> tuple:
    """Phase 3 from a 3D pivot swing starting at the planned post-impact state; returns the
    TautPhase3D and the swing's T'', T''' just after the catch (for ``Catch3D.tension_rates``)."""
    v, r = VEHICLE, recovery
    ev = [e for e in plan.events if e.kind == "taut"][0]
    fl = plan.sample([ev.t]).flags[0][1]
    xq0, vq0, aq0, jq0 = fl.x_Q[0, 0], fl.x_Q[0, 1], fl.x_Q[0, 2], fl.x_Q[0, 3]
    p0, pd0 = fl.p[0, 0], fl.p[0, 1]
    goal = np.array([r["goal_x"], xq0[1] + r["goal_dy"], xq0[2]])

    def accel(t, y):
        rd = y[9:12]
        law = r["k_d"] * rd * np.array([1.0, 1.0, 0.0]) - r["k_v"] * y[3:6] - r["k_x"] * (y[0:3] - goal)
        s = _step(t, 0.0, 2.0 * r["blend"])
        return (1.0 - s) * (aq0 + jq0 * t * np.exp(-t / 0.1)) + s * law

    T2 = r["duration"]
    sw = pivot_swing_3d(v, xq0, vq0, p0, pd0, accel, T2)
    knots = np.arange(r["skip"], T2 - r["end_segment"] + 1e-9, KNOT_DT)
    via = np.array([sw["load"](t) for t in knots])
    durations = np.diff(np.concatenate([[0.0], knots, [T2]]))
    h = np.arange(7) * 2e-3
    coef = np.polyfit(h, [sw["tension"](s) for s in h], 5)[::-1]
    return TautPhase3D(durations=durations, via=via, goal=sw["load"](T2)), np.array([2.0 * coef[2], 6.0 * coef[3]])


def make_plan(swing: dict = SWING, slack: dict = SLACK, recovery: dict = RECOVERY, check: bool = True):
    """Plan the scenario (two passes: the catch state does not depend on the last phase)."""
    ph1 = swing_phase(swing)
    obs = obstacles(ph1["release"], slack)
    duration = ph1["t_release"] + float(sum(slack["durations"])) + recovery["duration"]
    kw = dict(yaw=yaw_profile(duration), start_derivatives=[[swing["v0"], 0.0, 0.0]] + [[0.0, 0.0, 0.0]] * 4,
              obstacles=obs, load_radius=LOAD_RADIUS, quad_radius=QUAD_RADIUS, limits=LIMITS, release_continuity=1)
    provisional = plan_hybrid_3d(VEHICLE, ph1["start"], _phases(ph1, slack, TautPhase3D(
        durations=[3.0], goal=(recovery["goal_x"], 0.0, 1.0))), check=False, **kw)
    last, rates = recovery_phase(provisional, recovery)
    return plan_hybrid_3d(VEHICLE, ph1["start"], _phases(ph1, slack, last, rates), check=check, **kw)


# ------------------------------------------------------------------------------ closed loop

def fly_closed_loop(plan, dt: float = 1e-3, *, gains: Gains = GAINS, slack_pd: tuple = SLACK_PD,
                    x0: np.ndarray | None = None):
    """Fly the plan closed loop in 3D (:func:`slung_ctrl.hybrid.fly_plan_3d`)."""
    return fly_plan_3d(plan, gains, dt, slack_pd=slack_pd, switch_tension=SWITCH_TENSION, x0=x0, split=SPLIT)


# ------------------------------------------------------------------------------ report

def _tension_along(plan, sim) -> np.ndarray:
    """T of the simulated run (0 where slack) under the plan's feedforward, vectorised."""
    T = np.zeros(sim.t.size)
    taut = sim.mode == "taut"
    if not np.any(taut):
        return T
    smp = plan.sample(sim.t[taut])
    u = smp.input.copy()
    # in the ~1e-9 s slivers where the simulated mode differs from the planned one, the
    # feedforward of the simulated mode's phase flew (HybridPlan.input_at)
    for j in np.flatnonzero(smp.mode != "taut"):
        u[j] = plan.input_at(float(smp.t[j]), "taut")
    x = spatial.slack_to_taut(sim.xs[taut], VEHICLE)
    T[taut] = spatial.tension(x, u, VEHICLE)
    return T


def run(dt: float = 1e-3, *, plot: bool = True, write: bool = True, out_dir: Path | None = None,
        closed_loop: bool = True, perturbation: float = 0.02) -> dict:
    """Plan, check, fly open loop and (``closed_loop``) closed loop from a load offset of
    ``perturbation`` [m] along x; returns the plan, the runs and a summary (and writes them)."""
    out_dir = REPORTS if out_dir is None else Path(out_dir)
    t0 = time.perf_counter()
    plan = make_plan()
    planning_time = time.perf_counter() - t0
    sim = simulate_plan_3d(plan, dt)
    ol = compare_simulation_3d(plan, sim)
    rep = plan.report
    (t1, t2), = plan.slack_intervals()
    catch = [e for e in plan.events if e.kind == "taut"][0]
    wall = plan.obstacles[0]
    smp = plan.sample(np.linspace(0.0, plan.duration, 2001))
    summary = {
        "planning_time_s": planning_time,
        "plan_feasible": bool(rep.ok),
        "failed_checks": [c.name for c in rep.failed()],
        "window_opening_m": {"width": wall.opening[0], "height": wall.opening[1]},
        "wall_angle_deg": float(np.degrees(WALL_ANGLE)),
        "cable_length_m": VEHICLE.cable_length,
        "slack_interval_s": [t1, t2],
        "slack_duration_s": t2 - t1,
        "impact_speed_mps": catch.impact_speed,
        "impulse_Ns": catch.impulse,
        "energy_lost_J": catch.energy_lost,
        "tension_after_catch_N": catch.tension_after,
        "release_direction": list(plan.sample([t1 - 1e-9]).p[0]),
        "max_lateral_cable_component": float(np.nanmax(np.abs(smp.p[:, 1]))),
        "min_tension_outside_switches_N": rep.min_tension,
        "thrust_range_N": list(rep.thrust_range),
        "moment_norm_range_Nm": list(rep.moment_range),
        "plan_check_grid_dt_s": rep.grid_dt,
        "limits": asdict(LIMITS),
        "checks": [c.as_dict() for c in rep.checks],
        "open_loop_dt_s": dt,
        "open_loop": ol,
    }
    out = {"plan": plan, "sim": sim, "summary": summary}
    if closed_loop:
        x0 = plan.initial_state().copy()
        x0[spatial.IX_L.start] += perturbation     # a load offset the feedback must remove
        cl, u_cl = fly_closed_loop(plan, x0=x0)
        dev = np.linalg.norm(cl.xs[:, spatial.IS_X_L] - plan.sample(cl.t).x_L, axis=-1)
        out["closed"], out["closed_u_fn"] = cl, u_cl
        summary["closed_loop"] = dict(compare_simulation_3d(plan, cl), initial_load_offset_m=perturbation,
                                      max_load_dev_m=float(dev.max()), final_load_dev_m=float(dev[-1]),
                                      dt_s=float(np.max(np.diff(cl.t))))
    if write:
        out_dir.mkdir(parents=True, exist_ok=True)
        tp = np.linspace(0.0, plan.duration, int(np.ceil(plan.duration / dt)) + 1)
        sp = plan.sample(tp)
        doc = {
            "vehicle": {k: jsonable(np.asarray(getattr(VEHICLE, k)).tolist()) for k in
                        ("quad_mass", "load_mass", "cable_length", "quad_inertia", "gravity")},
            "window": wall.as_dict(),
            "obstacles": [dict(o.as_dict(), kind=o.name) for o in plan.obstacles],
            "plan": trace(tp, sp.x_L, sp.x_Q, sp.tension, sp.mode),
            "simulation": trace(sim.t, sim.xs[:, spatial.IS_X_L], sim.xs[:, spatial.IS_X_Q], _tension_along(plan, sim),
                                 sim.mode),
            "summary": jsonable(summary),
        }
        if closed_loop:
            cl = out["closed"]
            doc["closed_loop_simulation"] = trace(cl.t, cl.xs[:, spatial.IS_X_L], cl.xs[:, spatial.IS_X_Q],
                                                   tension_along_3d(cl, out["closed_u_fn"], VEHICLE), cl.mode)
        (out_dir / "window_passage_3d.json").write_text(json.dumps(doc))
    if plot:
        _figure(out, out_dir)
    return out


def _figure(out: dict, out_dir: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plan, sim = out["plan"], out["sim"]
    t = sim.t
    smp = plan.sample(t)
    wall = plan.obstacles[0]
    fig = plt.figure(figsize=(14, 9))
    ax = fig.add_subplot(2, 2, 1, projection="3d")
    # the wall around the opening, as a wireframe of its near face
    u = wall.lateral
    o = np.array([*wall.origin, 0.0])
    for lat in (wall.left, wall.right):
        a, b = o + lat * u, o + lat * u + [0, 0, CEILING_HEIGHT]
        ax.plot(*np.stack([a, b]).T, color="0.3")
    for z in (wall.bottom, wall.top):
        a, b = o + (wall.left - 1.0) * u + [0, 0, z], o + (wall.right + 1.0) * u + [0, 0, z]
        ax.plot(*np.stack([a, b]).T, color="0.3")
    ax.plot(*smp.x_L.T, "b-", lw=1.5, label="load, plan")
    ax.plot(*smp.x_Q.T, "r-", lw=1.5, label="quadrotor, plan")
    ax.plot(*sim.xs[:, spatial.IS_X_L].T, "c--", lw=1, label="load, open loop")
    ax.plot(*sim.xs[:, spatial.IS_X_Q].T, "m--", lw=1, label="quadrotor, open loop")
    if "closed" in out:
        cl = out["closed"]
        ax.plot(*cl.xs[:, spatial.IS_X_L].T, "g:", lw=1.2, label="load, closed loop (2 cm offset)")
        ax.plot(*cl.xs[:, spatial.IS_X_Q].T, "y:", lw=1.2, label="quadrotor, closed loop")
    step = max(1, t.size // 50)
    for i in range(0, t.size, step):
        ax.plot(*np.stack([smp.x_L[i], smp.x_Q[i]]).T, color="0.6" if smp.mode[i] == "taut" else "orange", lw=0.6)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=7)
    s = out["summary"]
    ax.set_title(f"3D window passage, wall at {s['wall_angle_deg']:.0f} deg; slack {s['slack_duration_s']:.3f} s; "
                 f"planned in {s['planning_time_s']:.2f} s", fontsize=9)
    # the wall frame: (s, z) side view and (s, u) top view
    W = wall.to_wall
    ax2 = fig.add_subplot(2, 2, 2)
    for arr, st, lab in ((smp.x_L, "b.", "load"), (smp.x_Q, "r.", "quadrotor")):
        w = W(arr)
        near = np.abs(w[:, 0]) < 0.5                          # within 0.5 m of the wall plane
        ax2.plot(w[near, 1], w[near, 2], st, ms=2, label=lab)
    ax2.add_patch(plt.Rectangle((wall.left, wall.bottom), wall.right - wall.left, wall.top - wall.bottom, fill=False,
                                ec="k", lw=2))
    ax2.set_xlabel("along the wall u [m]")
    ax2.set_ylabel("z [m]")
    ax2.set_title("wall view: plan samples within 0.5 m of the wall plane; black: the opening", fontsize=9)
    ax2.set_aspect("equal")
    ax2.legend(fontsize=7)
    a = profile_panels(fig, t, smp, plan.slack_intervals(), moment_norm=True)[0]
    if "closed" in out:
        # closed-loop tracking error of the load on a second axis of the tension panel
        cl = out["closed"]
        dev = np.linalg.norm(cl.xs[:, spatial.IS_X_L] - plan.sample(cl.t).x_L, axis=-1)
        a2 = a.twinx()
        a2.plot(cl.t, 100.0 * dev, "g-", lw=0.8)
        a2.set_ylabel("closed loop |x_L - x_L^d| [cm]", color="g", fontsize=8)
    fig.subplots_adjust(left=0.05, right=0.98, bottom=0.07, top=0.95, wspace=0.3, hspace=0.25)
    out_dir.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_dir / "window_passage_3d.png", dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dt", type=float, default=1e-3, help="open-loop step [s] (default 1e-3; <= 1e-3)")
    p.add_argument("--no-plot", action="store_true", help="skip the figure")
    p.add_argument("--out", type=Path, default=REPORTS, help="output directory (default reports/)")
    p.add_argument("--no-closed-loop", action="store_true", help="skip the closed-loop run")
    a = p.parse_args(argv)
    out = run(a.dt, plot=not a.no_plot, out_dir=a.out, closed_loop=not a.no_closed_loop)
    s = out["summary"]
    ol = s["open_loop"]
    print(f"planning time          {s['planning_time_s']:.3f} s (feasible: {s['plan_feasible']}; checks on a "
          f"{s['plan_check_grid_dt_s'] * 1e3:.0f} ms grid + knots)")
    print(f"slack interval         [{s['slack_interval_s'][0]:.4f}, {s['slack_interval_s'][1]:.4f}] s "
          f"({s['slack_duration_s']:.3f} s of zero tension)")
    print(f"impact                 {s['impact_speed_mps']:.3f} m/s, impulse {s['impulse_Ns']:.4f} N s, "
          f"energy lost {s['energy_lost_J']:.4f} J")
    print(f"thrust / |moment|      [{s['thrust_range_N'][0]:.2f}, {s['thrust_range_N'][1]:.2f}] N, "
          f"[{s['moment_norm_range_Nm'][0]:.3f}, {s['moment_norm_range_Nm'][1]:.3f}] N m")
    print(f"open loop vs plan      load {ol['max_load_dev_before_impact_m']:.2e} / {ol['max_load_dev_after_impact_m']:.2e} m, "
          f"quad {ol['max_quad_dev_before_impact_m']:.2e} / {ol['max_quad_dev_after_impact_m']:.2e} m (before / after impact)")
    print(f"slack interval error   {ol['slack_interval_error_s']:.2e} s; momentum error {ol['impact_momentum_error_Ns']}")
    cl = ol["sim_clearances_certified_m"]
    print(f"clearances (sim, {ol['sim_grid_dt_s'] * 1e3:.1f} ms grid, minus half a step) "
          + ", ".join(f"{k} {v:.3f}" for k, v in cl.items() if np.isfinite(v)) + " m")
    if "closed_loop" in s:
        c = s["closed_loop"]
        print(f"closed loop vs plan    load max {c['max_load_dev_m']:.3f} m, final {c['final_load_dev_m']:.4f} m "
              f"(from a {c['initial_load_offset_m']} m offset); slack {c['sim_slack_intervals']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
