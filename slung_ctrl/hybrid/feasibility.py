"""Feasibility of a hybrid plan on a dense grid (planar and 3D alike).

The checks read only a plan's ``sample`` (tension, positions, thrust, the moment as the limits
read it, the tilt of the thrust axis), its phases, events and obstacles, so one function serves
both dimensions: in 3D |M| is the Euclidean norm of the body moment and the tilt the angle of
b3 = R e3 from e3.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from .obstacles import clearances
from .phases import SLACK, TAUT, InputLimits, positive
from .records import FeasibilityReport, PlanBase, PlanCheck

__all__ = ["feasibility", "check_grid", "CHECK_DT", "SWITCH_WINDOW", "TENSION_MARGIN_FRACTION", "SLACK_MARGIN",
           "GAP_TOL", "THRUST_TO_WEIGHT", "MAX_TILT"]

#: [s] default spacing of the dense constraint-check grid.
CHECK_DT = 1e-3
#: [s] default half-width of the switching windows where the tension margin is not required.
SWITCH_WINDOW = 0.15
#: default tension margin as a fraction of the hanging-load tension m_L g.
TENSION_MARGIN_FRACTION = 0.1
#: [m] default cable slack margin: |x_Q - x_L| <= l - margin away from the slack phase's ends.
SLACK_MARGIN = 1e-3
#: [m] tolerance of |x_Q - x_L| <= l near the ends of a slack phase, where it is ~0 (round-off).
GAP_TOL = 1e-9
#: default thrust limit as a multiple of the hover thrust (m_Q + m_L) g (the issue tracker's
#: example gains file gives 15 N = 2.6 (m_Q + m_L) g for the Hummingbird-like vehicle).
THRUST_TO_WEIGHT = 3.0
#: [rad] default largest tilt of the thrust axis from vertical (feasibility ``tilt max``).
MAX_TILT = float(np.radians(80.0))


def check_grid(plan: PlanBase, dt: float) -> np.ndarray:
    """The check grid: uniform of spacing <= ``dt`` [s] over the plan, plus every switch and knot time.

    Parameters
    ----------
    plan : PlanBase
        The plan (``HybridPlan`` or ``HybridPlan3D``).
    dt : float
        Largest spacing of the uniform part [s].

    Returns
    -------
    np.ndarray
        Sorted unique times in ``[0, plan.duration]`` [s].
    """
    n = max(2, int(np.ceil(plan.duration / dt)) + 1)
    extra = [e.t for e in plan.events]
    for ph in plan.phases:
        extra += (ph.t_start + ph.traj.knots).tolist()
    return np.unique(np.concatenate([np.linspace(0.0, plan.duration, n), np.clip(extra, 0.0, plan.duration)]))


def feasibility(plan: PlanBase, *, tension_margin: float | None = None, switch_window: float = SWITCH_WINDOW,
                slack_margin: float = SLACK_MARGIN, limits: InputLimits | None = None,
                check_dt: float = CHECK_DT, max_tilt: float | None = MAX_TILT) -> FeasibilityReport:
    """Check a plan on a dense grid: tension, slack cable length, inputs, obstacles, impacts.

    Checks (each a :class:`PlanCheck`):

    * ``tension margin``: T >= tension_margin in taut phases at least ``switch_window`` from
      every switch;
    * ``tension positive``: T > 0 everywhere in the taut phases except at the release instants;
      before a release this is |b| = T / (m_L (t_1 - t)) > 0;
    * ``cable slack``: |x_Q - x_L| - l <= GAP_TOL in every slack phase and <= -slack_margin
      away from its ends (the cable can only shorten while slack);
    * ``slack thrust``: the thrust a slack phase needs stays within ``limits.thrust_max`` (a slack
      phase too short for the ballistic arc to leave the sphere and return fails here);
    * ``thrust min`` / ``thrust max`` / ``moment max`` against ``limits`` (default
      0 < f <= THRUST_TO_WEIGHT (m_Q + m_L) g);
    * ``tilt max``: |phi_Q| <= ``max_tilt`` [rad] (None: no check): a flip is a valid flat
      trajectory of the planar model but not a flight plan (and in 3D the yaw construction is
      singular with the thrust axis horizontal);
    * ``<obstacle> <body>``: clearance >= 0 for the load, the quadrotor and the taut cable.

    Parameters
    ----------
    plan : PlanBase
        The plan (``HybridPlan`` or ``HybridPlan3D``).
    tension_margin : float, optional
        T_min [N] outside the switching windows, >= 0; default
        ``TENSION_MARGIN_FRACTION`` m_L g.
    switch_window : float, optional
        Half-width [s] of the windows around each switch where T need only be > 0, >= 0.
    slack_margin : float, optional
        [m] required l - |x_Q - x_L| in the core of a slack phase (away from its ends by
        ``switch_window`` or a quarter of its duration), >= 0.
    limits : InputLimits, optional
        Actuator limits; default 0 < f <= ``THRUST_TO_WEIGHT`` (m_Q + m_L) g, no moment limit.
    check_dt : float, optional
        Spacing of the uniform check grid [s], > 0 (:func:`check_grid`).
    max_tilt : float or None, optional
        Largest tilt of the thrust axis from vertical [rad], > 0; None: no tilt check.

    Returns
    -------
    FeasibilityReport
        Every check, the verdict ``ok`` (all checks pass), the slack intervals, the smallest
        tension outside the switching windows (NaN when there is no such sample), the thrust and
        moment ranges, and the impact speed, impulse and energy lost at each planned catch.

    Raises
    ------
    ConfigError
        A margin, window, grid spacing or tilt is not a valid number, or ``limits`` is not an
        :class:`InputLimits`.
    """
    v = plan.vehicle
    check_dt = positive("check_dt", check_dt)
    switch_window = positive("switch_window", switch_window, strict=False)
    slack_margin = positive("slack_margin", slack_margin, strict=False)
    if tension_margin is None:
        tension_margin = TENSION_MARGIN_FRACTION * v.load_mass * v.gravity
    tension_margin = positive("tension_margin", tension_margin, strict=False)
    if limits is None:
        limits = InputLimits(thrust_max=THRUST_TO_WEIGHT * v.total_mass * v.gravity)
    if not isinstance(limits, InputLimits):
        raise ConfigError(f"`limits` must be an InputLimits, got {type(limits).__name__}.")
    t = check_grid(plan, check_dt)
    smp = plan.sample(t)
    taut = smp.mode == TAUT
    checks: list[PlanCheck] = []

    def add(name, values, threshold, unit, *, upper: bool, times, detail, strict: bool = False):
        values = np.asarray(values, dtype=float)
        if values.size == 0:
            return
        j = int(np.argmax(values) if upper else np.argmin(values))
        val = float(values[j])
        if strict:
            ok = val < threshold if upper else val > threshold
        else:
            ok = val <= threshold if upper else val >= threshold
        checks.append(PlanCheck(name, bool(ok), val, float(threshold), unit, float(times[j]),
                                detail.format(val=val, thr=threshold, t=float(times[j])), upper))

    sw = plan.switch_times
    dist = np.min(np.abs(t[:, None] - sw[None, :]), axis=1) if sw.size else np.full(t.size, np.inf)
    far = taut & (dist >= switch_window)
    add("tension margin", smp.tension[far], tension_margin, "N", upper=False, times=t[far],
        detail="min tension {val:.4g} N < margin {thr:.4g} N at t = {t:.4f} s (outside the switching windows)")
    releases = np.array([e.t for e in plan.events if e.kind == SLACK])
    at_release = np.isin(t, releases)
    pos = taut & ~at_release
    # Before a release T ~ m_L |b| (t_1 - t): test T / (t_1 - t) > 0, which does not vanish at t_1.
    scaled = smp.tension.copy()
    for ph in plan.phases:
        if ph.kind == TAUT and ph.release_b is not None:
            near = pos & (t >= ph.t_start) & (t < ph.t_end)
            scaled[near] = smp.tension[near] / (ph.t_end - t[near])
    add("tension positive", scaled[pos], 0.0, "N or N/s", upper=False, times=t[pos], strict=True,
        detail="tension (or its release slope T/(t_1 - t)) {val:.4g} <= 0 at t = {t:.4f} s: the cable would go "
               "slack outside the planned slack phases")
    # slack: the cable can only be shorter than l
    gap_all = np.linalg.norm(smp.x_L - smp.x_Q, axis=-1) - v.cable_length
    for ph in plan.phases:
        if ph.kind != SLACK:
            continue
        inside = (t > ph.t_start) & (t < ph.t_end)
        d = min(switch_window, ph.duration / 4.0)
        core = inside & (t >= ph.t_start + d) & (t <= ph.t_end - d)
        add("cable slack", gap_all[inside], GAP_TOL, "m", upper=True, times=t[inside],
            detail=f"slack phase [{ph.t_start:.4g}, {ph.t_end:.4g}] s: " + "|x_Q - x_L| exceeds l by {val:.4g} m at "
                   "t = {t:.4f} s: the cable would have to stretch (the slack phase is too short, or the catch too "
                   "far, for the ballistic arc to stay inside the sphere |x_L - x_Q| < l)")
        if np.isfinite(limits.thrust_max):
            add("slack thrust", smp.thrust[inside], limits.thrust_max, "N", upper=True, times=t[inside],
                detail=f"slack phase [{ph.t_start:.4g}, {ph.t_end:.4g}] s: " + "thrust {val:.4g} N > {thr:.4g} N at "
                       "t = {t:.4f} s: the slack phase is too short (or the catch too far) for the ballistic arc to "
                       "leave the sphere |x_L - x_Q| < l and return to it with finite thrust; lengthen it")
        add("cable slack margin", gap_all[core], -slack_margin, "m", upper=True, times=t[core],
            detail=f"slack phase [{ph.t_start:.4g}, {ph.t_end:.4g}] s: " + "|x_Q - x_L| - l = {val:.4g} m > -{thr:.4g} "
                   "at t = {t:.4f} s: the cable nearly tightens early")
    add("thrust min", smp.thrust, limits.thrust_min, "N", upper=False, times=t, strict=limits.thrust_min == 0.0,
        detail="thrust {val:.4g} N below {thr:.4g} N at t = {t:.4f} s")
    if np.isfinite(limits.thrust_max):
        add("thrust max", smp.thrust, limits.thrust_max, "N", upper=True, times=t,
            detail="thrust {val:.4g} N above the limit {thr:.4g} N at t = {t:.4f} s")
    if np.isfinite(limits.moment_max):
        add("moment max", np.abs(smp.moment_size), limits.moment_max, "N m", upper=True, times=t,
            detail="|moment| {val:.4g} N m above the limit {thr:.4g} N m at t = {t:.4f} s")
    if max_tilt is not None:
        max_tilt = positive("max_tilt", max_tilt)
        add("tilt max", smp.tilt, max_tilt, "rad", upper=True, times=t,
            detail="tilt of the thrust axis from vertical {val:.4g} rad above {thr:.4g} rad at t = {t:.4f} s (the "
                   "quadrotor would flip; in 3D the yaw construction is singular at 90 deg)")
    for o in plan.obstacles:
        cl = clearances(o, smp.x_L, smp.x_Q, taut, plan.load_radius, plan.quad_radius)
        desc = str(o.as_dict()).replace("{", "{{").replace("}", "}}")
        for body, vals in cl.items():
            finite = np.isfinite(vals)
            add(f"{o.name} {body}", vals[finite], 0.0, "m", upper=False, times=t[finite],
                detail=f"{o.name} {desc}: {body} " + "clearance {val:.4g} m < 0 at t = {t:.4f} s")
    catches = [e for e in plan.events if e.kind == TAUT]
    min_t = float(smp.tension[far].min()) if np.any(far) else float("nan")
    return FeasibilityReport(
        checks=tuple(checks), ok=all(c.ok for c in checks), slack_intervals=tuple(plan.slack_intervals()),
        min_tension=min_t, thrust_range=(float(smp.thrust.min()), float(smp.thrust.max())),
        moment_range=(float(smp.moment_size.min()), float(smp.moment_size.max())),
        impact_speeds=tuple(e.impact_speed for e in catches), impulses=tuple(e.impulse for e in catches),
        energy_lost=tuple(e.energy_lost for e in catches), grid_dt=check_dt)
