"""The verification pipeline behind ``slung-verify``: one gain file in, a VerifyReport out.

Four independent lines of evidence, each a list of checks (``required`` ones gate):

1. linear analysis of each cascade tier (python-control, :mod:`.linear`): closed-loop
   stability, phase and gain margins, bandwidth ratios between tiers, and the eigenvalues of
   the full 8-state closed-loop Jacobian (finite differences of the nonlinear closed loop,
   checked against the analytic hover matrix);
2. the paper's Proposition 1-3 conditions as printed and corrected (:mod:`.conditions`,
   never gating) and LMI rate certificates of Props. 1-2 (:mod:`.lmi`, reported);
3. a certified region of attraction of the full closed loop (:mod:`.roa`), gating on the
   certified decay rate and on containing ``requirements.region``; in full mode, when the LDI's
   set misses the region, the shell certificate (:mod:`.shell`, branch and bound on the
   nonlinear V-dot, budget ``roa_budget``) grows it, and counts only once its proof contains
   the region and passes the independent re-check (region ``method`` "shell", else "ldi");
   with vehicle ranges the rows are judged on the LDI certificate over the box of plants (plant
   parameters as intervals, a contraction about each plant's own equilibrium, re-checked at
   every vertex plant: :mod:`.roa` steps a-e; ``region.over_range``), inconclusive when it does
   not hold, and the shell never runs; with a sampled controller they are inconclusive (no
   inter-sample bound is proved);
4. Monte Carlo (:mod:`.montecarlo`): zero failures inside the certified set, and probes
   beyond it for the conservatism ratio.

Verdict (:func:`.results.verdict_of`): any required check "fail" -> fail; else any
"inconclusive" -> inconclusive; else pass. A solver failure is inconclusive, never a pass.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Callable

import numpy as np

from .. import __version__
from ..config import VerifyConfig
from ..errors import ConfigError
from .results import CheckResult, LinearResult, MonteCarloResult, RegionResult, RunSettings, VerifyReport, verdict_of
from .roa import EllipsoidSet

__all__ = ["run", "build_reference", "build_closed_loop", "certify", "roa_settings", "roa_checks_from", "QUICK",
           "ROA_BUDGET", "ShellRegion", "shell_region", "shell_applies", "region_evidence"]

# --quick: what is cut (documented in the README)
# (and the Prop. 1-2 rate certificates, which are reported but never gate, are skipped)
QUICK = {"mc_samples": 200, "mc_horizon": 5.0, "probe": False, "roa_grid": 4, "roa_golden_steps": 2, "roa_rate_steps": 2}
#: Load-mass error whose offset is reported when requirements.mass_error is absent (10 %, the
#: chirp study's mismatched plant).
MASS_ERROR_FRACTION = 0.1
MC_DT = 2e-3  # [s] RK4 step of the Monte-Carlo runs (the sim accuracy test's step)
REFERENCE_DT = 0.01        # [s] sampling of the reference's nominal over the horizon
PROBE_HORIZON = 15.0       # [s] horizon of the runs beyond the certified set (convergence only)
PROBE_SHELL_SAMPLES = 100  # runs per shell beyond the certified set
#: Budget [s] of the shell certificate's search in full mode when the LDI's set misses
#: ``requirements.region`` (CLI ``--roa-budget``), counted as work (:data:`.shell.CELLS_PER_SECOND`)
#: so the level is the same on any machine; the independent re-check of a proof that reaches the
#: region comes on top of it.
ROA_BUDGET = 180.0
#: The shell search's largest target: this multiple of the required region (the gate needs t > 1).
SHELL_REGION_MARGIN = 1.01
#: Extra first targets (fractions of the required region) for an LDI set far inside the region:
#: the search stops at the first target it cannot prove, so it climbs in steps.
SHELL_SMALL_FACTORS = (0.01, 0.02, 0.03)
SHELL_WORKERS = 2          # processes evaluating the shell's cells (search and re-check)


def build_reference(spec):
    """The :mod:`slung_ctrl.references` object of a config's ``reference`` section
    (:meth:`slung_ctrl.config.ReferenceSpec.build`, the one place that maps the section).

    Parameters
    ----------
    spec : ReferenceSpec
        The config's ``reference`` section.

    Returns
    -------
    Reference
        Hover, Sinusoid or Chirp.
    """
    return spec.build()


def build_closed_loop(cfg: VerifyConfig):
    """The closed-loop spec of a verified configuration: a :class:`slung_ctrl.control.Cascade`
    with its vehicle, gains, tier-3 split, actuator limits and reference.

    Built once per run; every stage of :func:`run` (and the report's figures, and the
    synthesis) evaluates this record, so they all describe the same controller.

    Parameters
    ----------
    cfg : VerifyConfig
        A loaded gains file.

    Returns
    -------
    Cascade
        The closed-loop spec.
    """
    from ..control import Cascade

    return Cascade(gains=cfg.gains, vehicle=cfg.vehicle, reference=build_reference(cfg.reference), split=cfg.split,
                   thrust_max=cfg.thrust_max, thrust_min=cfg.thrust_min, moment_max=cfg.moment_max,
                   timing=cfg.timing, plant=cfg.plant)


def certify(loop, region, rate: float, *, ref=None, over_range: bool = False, **settings):
    """:func:`.roa.certify_hover` of the spec ``loop``: its vehicle, gains, split and limits.

    ``ref`` is the :class:`.closed_loop.Nominal` to cover (hover by default); ``settings`` are
    the search's keywords (:func:`roa_settings`); ``over_range``: the certificate over the box
    of plants ``loop.plant`` (interval plant parameters, each plant about its own equilibrium,
    re-checked at every vertex plant), else for the nominal plant ``loop.vehicle``.

    Parameters
    ----------
    loop : Cascade
        The closed-loop spec (vehicle, gains, split, thrust and moment limits, ``plant``).
    region : Region
        Half-widths of the region the set should contain (``requirements.region``).
    rate : float
        Decay rate lambda the certificate must prove [1/s].
    ref : Nominal, optional
        The nominal to cover (default hover).
    over_range : bool
        Certify over the box of plants ``loop.plant`` (default False: the nominal plant).
    **settings
        Search keywords of :func:`.roa.certify_hover` (e.g. from :func:`roa_settings`).

    Returns
    -------
    RoaCertificate
        Certified, not certified, or inconclusive, with its set (over a box of plants with its
        ``centre`` and ``over_range`` record).
    """
    from . import roa
    from .closed_loop import HOVER

    return roa.certify_hover(loop.vehicle, loop.gains, region, rate, thrust_max=loop.thrust_max,
                             thrust_min=loop.thrust_min, moment_max=loop.moment_max, split=loop.split,
                             ref=HOVER if ref is None else ref, plant=loop.plant if over_range else None,
                             **settings)


def _check(id, status, value, threshold, margin, unit="", detail="", required=True) -> CheckResult:
    return CheckResult(id=id, status=status, value=value, threshold=threshold, margin=margin, unit=unit,
                       detail=detail, required=required)


def _ge(id, value, threshold, unit, detail, required=True) -> CheckResult:
    """value >= threshold, relative margin; NaN (not computable) fails."""
    if not np.isfinite(value) and not (np.isinf(value) and value > 0):
        return _check(id, "fail", value, threshold, float("nan"), unit, detail + " (not computable)", required)
    margin = np.inf if np.isinf(value) else (value - threshold) / max(abs(threshold), 1e-300)
    return _check(id, "pass" if value > threshold else "fail", value, threshold, margin, unit,
                  detail + "; margin: relative", required)


def _linear_checks(cfg: VerifyConfig, loop, flag, quick: bool = False) -> tuple[list, dict]:
    from . import linear

    veh, gains, req = loop.vehicle, loop.gains, cfg.requirements
    kappas = {}
    if cfg.reference.kind != "hover":
        f = flag.thrust[:, 0]
        kappas = {"kappa_min": float(f.min() / (veh.quad_mass * veh.cable_length)),
                  "kappa_max": float(f.max() / (veh.quad_mass * veh.cable_length))}
    actuator, timed = None, ""
    if loop.timing is not None:
        from .sampled import actuator as _hold

        actuator = _hold(loop.timing)
        timed = (f"; sampled controller {loop.timing.rate_hz:g} Hz, latency {1e3 * loop.timing.delay_s:.4g} ms "
                 f"(effective delay {1e3 * loop.timing.effective_delay:.4g} ms with the hold's T/2), "
                 f"hold and latency by [{loop.timing.pade_order}/{loop.timing.pade_order}] Pade where f and M "
                 "reach the plant")
    rep = linear.analyse(veh, gains, kappas, split=loop.split, backend="numpy" if quick else "control",
                         actuator=actuator)
    checks, out = [], {"points": {}, "separation": rep.separation,
                       "timing": None if loop.timing is None else {
                           **loop.timing.to_dict(), "model": "the whole cascade is one discrete controller: every "
                           "tier from the same sample, (f, M) applied delay_s late and held one period; H(s) = "
                           "ZOH(s) exp(-s delay_s) by Pade between the commands and the plant, in every tier"}}
    for label, (kap, loops) in rep.points.items():
        out["points"][label] = {"kappa": kap, "tiers": {k: t.analysis.to_dict() for k, t in loops.items()}}
        for tier, tier_loop in loops.items():
            a = tier_loop.analysis
            pre = f"linear.{label}.{tier}"
            checks.append(_check(f"{pre}.stable", "pass" if a.stable else "fail", float(a.stable), 1.0,
                                 1.0 if a.stable else -1.0, "",
                                 "closed-loop poles of the tier with its inner tiers closed in the open left half plane"
                                 + timed))
            checks.append(_ge(f"{pre}.phase_margin", a.pm_deg, req.phase_margin_deg, "deg",
                              f"phase margin at crossover {a.wgc:.4g} rad/s" + timed))
            checks.append(_ge(f"{pre}.gain_margin", a.gm_db, req.gain_margin_db, "dB",
                              "exact root-locus gain margin, the smaller of raising and lowering the loop gain" + timed))
            shape_checks, shape = _loop_shape_checks(pre, tier_loop, req, timed)
            checks.extend(shape_checks)
            out["points"][label]["tiers"][tier]["loop_shape"] = shape
        sep = rep.separation[label]
        for pair, r in sep.items():
            checks.append(_ge(f"linear.{label}.separation.{pair.replace('/', '_over_')}", r, req.tier_separation, "",
                              f"closed-loop bandwidth ratio {pair}"))
    # full 8-state closed loop at the reference's start: FD Jacobian of the nonlinear model
    J = linear.closed_loop_jacobian(loop)
    eig = np.linalg.eigvals(J)
    out["closed_loop_eigenvalues"] = [[float(e.real), float(e.imag)] for e in np.sort_complex(eig)]
    max_re = float(eig.real.max())
    detail = "largest real part of the 8-state closed-loop Jacobian (finite differences, O(h^4))"
    if cfg.reference.kind == "hover":
        err = float(np.abs(J - linear.hover_state_matrix(veh, gains, loop.split)).max())
        out["jacobian_vs_analytic"] = err
        detail += f"; agrees with the analytic hover matrix to {err:.1e}"
    checks.append(_check("linear.closed_loop.max_real_eig", "pass" if max_re < 0 else "fail", max_re, 0.0, -max_re,
                         "1/s", detail))
    checks.append(_mass_error_check(cfg, loop))
    if loop.plant is not None:
        checks, out["range"] = _range_checks(cfg, loop, flag, checks, quick)
    return checks, out


def _le(id, value, threshold, unit, detail, required=True) -> CheckResult:
    """value <= threshold, relative margin; NaN (not computable) fails."""
    if np.isnan(value):
        return _check(id, "fail", value, threshold, float("nan"), unit, detail + " (not computable)", required)
    margin = -np.inf if np.isinf(value) else (threshold - value) / max(abs(threshold), 1e-300)
    return _check(id, "pass" if value < threshold else "fail", value, threshold, margin, unit,
                  detail + "; margin: relative", required)


def _gate_or_info(row: CheckResult, threshold) -> CheckResult:
    """A loop-shape row: gating when its requirement is given, else info (not required)."""
    if threshold is not None:
        return row
    return dataclasses.replace(row, status="info", threshold=float("nan"), margin=float("nan"), required=False,
                               detail=row.detail.replace("; margin: relative", "") + "; not required")


def _loop_shape_checks(pre: str, tier_loop, req, timed: str = "") -> tuple[list, dict | None]:
    """Balanced disk margin, Ms, Mt and delay margin rows of one tier loop (:func:`.loopshape.loop_shape`,
    exact, numpy only); they gate under requirements.disk_margin / sensitivity_peak / delay_margin."""
    from . import loopshape

    a = tier_loop.analysis
    dm = req.disk_margin
    nan = float("nan")
    if a.stable:
        ls = loopshape.loop_shape(tier_loop.L_num, tier_loop.L_den)
        d = ls.disk
        alpha, gdb, pdeg, ms, mt = d.alpha, d.gain_db, d.phase_deg, ls.ms, ls.mt
        shape = ls.to_dict()
        where = (f"balanced disk (skew 0) alpha = {alpha:.4g} at {d.w:.4g} rad/s, gain factors "
                 f"[{d.gamma_min:.4g}, {d.gamma_max:.4g}]")
    else:
        alpha = gdb = pdeg = ms = mt = nan
        shape, where = None, "closed loop unstable: no loop shape"
    rows = [
        _gate_or_info(_ge(f"{pre}.disk_gain_margin", gdb, nan if dm is None or dm.gain_db is None else dm.gain_db,
                          "dB", f"disk-based gain margin; {where}" + timed),
                      None if dm is None else dm.gain_db),
        _gate_or_info(_ge(f"{pre}.disk_phase_margin", pdeg, nan if dm is None or dm.phase_deg is None else dm.phase_deg,
                          "deg", f"disk-based phase margin (simultaneous with the gain figure); {where}" + timed),
                      None if dm is None else dm.phase_deg),
        _gate_or_info(_le(f"{pre}.sensitivity_peak", ms, nan if req.sensitivity_peak is None else req.sensitivity_peak,
                          "", "Ms = ||1/(1 + L)||_inf (1/Ms is the distance of L(jw) from -1)" + timed),
                      req.sensitivity_peak),
        _check(f"{pre}.comp_sensitivity_peak", "info", mt, nan, nan, "",
               "Mt = ||L/(1 + L)||_inf at the break point; reported, never gating" + timed, required=False),
        _gate_or_info(_ge(f"{pre}.delay_margin", a.delay_margin, nan if req.delay_margin is None else req.delay_margin,
                          "s", f"extra pure delay the loop tolerates: phase margin / crossover {a.wgc:.4g} rad/s"
                          + timed), req.delay_margin),
    ]
    return rows, shape


#: Nominal-plant rows that the range rows replace as gates (``linear.range.*``).
_RANGED = (".stable", ".phase_margin", ".gain_margin")


def _range_point(cfg, loop, flag, p, backend) -> dict:
    """Values of the ranged linear checks for the plant at box point ``p``."""
    from . import robust

    plant, kf = loop.plant.vehicle(p, loop.vehicle)
    req = cfg.requirements
    kappas = {}
    if cfg.reference.kind != "hover":  # the plant's kappa under the nominal command, k_f f / (m_Q' l')
        f = flag.thrust[:, 0] * kf
        kappas = {"kappa_min": float(f.min() / (plant.quad_mass * plant.cable_length)),
                  "kappa_max": float(f.max() / (plant.quad_mass * plant.cable_length))}
    vals = {}
    eq = None
    for label, kap in {"hover": None, **kappas}.items():
        loops, eq_l = robust.mismatched_loops(plant, loop.vehicle, loop.gains, split=loop.split, thrust_gain=kf,
                                              kappa=kap, backend=backend)
        eq = eq_l if label == "hover" else eq
        names = ("quad_attitude", "load_attitude", "load_position", "load_position_vertical")
        for tier in names:
            a = None if loops is None else loops[tier].analysis
            vals[f"{label}.{tier}.stable"] = float(a is not None and a.stable)
            vals[f"{label}.{tier}.phase_margin"] = np.nan if a is None else a.pm_deg
            vals[f"{label}.{tier}.gain_margin"] = np.nan if a is None else a.gm_db
            for key, v in _shape_values(None if loops is None else loops[tier]).items():
                vals[f"{label}.{tier}.{key}"] = v
        bw = {t: (np.nan if loops is None else loops[t].analysis.bandwidth) for t in names}
        vals[f"{label}.separation.quad_attitude_over_load_attitude"] = bw["quad_attitude"] / bw["load_attitude"]
        vals[f"{label}.separation.load_attitude_over_load_position"] = bw["load_attitude"] / bw["load_position"]
    vals["closed_loop.max_real_eig"] = eq.max_real_eig if np.isfinite(eq.max_real_eig) else np.inf
    vals["hover.offset"] = eq.offset
    # the smallest normalised margin (the worst point is where it is least)
    rel = [np.inf]
    for k, v in vals.items():
        if k.endswith(".phase_margin"):
            rel.append((v - req.phase_margin_deg) / max(abs(req.phase_margin_deg), 1e-9))
        elif k.endswith(".gain_margin"):
            rel.append((v - req.gain_margin_db) / max(abs(req.gain_margin_db), 1e-9))
        elif ".separation." in k:
            rel.append((v - req.tier_separation) / req.tier_separation)
        elif k.endswith(".stable"):
            rel.append(0.0 if v else -np.inf)
        else:
            rel.extend(_shape_margin(k, v, req))
    rel.append(-vals["closed_loop.max_real_eig"])
    rel.append((req.mass_error.max_offset - vals["hover.offset"]) / req.mass_error.max_offset
               if req.mass_error is not None else np.inf)
    rel = np.nan_to_num(np.array(rel, float), nan=-np.inf)
    return {"parameters": p, "values": vals, "min_margin": float(rel.min())}


#: Loop-shape values of a range point (:func:`.loopshape.loop_shape`), larger is better except Ms, Mt.
_SHAPES = ("disk_gain_margin", "disk_phase_margin", "sensitivity_peak", "comp_sensitivity_peak", "delay_margin")


def _shape_values(tier_loop) -> dict:
    """Disk gain and phase margins, Ms, Mt and the delay margin of one tier loop (NaN when
    there is no stable loop: a NaN is the worst value, it fails where it gates)."""
    from . import loopshape

    nan = float("nan")
    if tier_loop is None or not tier_loop.analysis.stable:
        return dict.fromkeys(_SHAPES, nan)
    ls = loopshape.loop_shape(tier_loop.L_num, tier_loop.L_den)
    return {"disk_gain_margin": float(ls.disk.gain_db), "disk_phase_margin": float(ls.disk.phase_deg),
            "sensitivity_peak": float(ls.ms), "comp_sensitivity_peak": float(ls.mt),
            "delay_margin": float(tier_loop.analysis.delay_margin)}


def _shape_threshold(key: str, req):
    """The requirement that gates a loop-shape key, or None (then the row is info)."""
    dm = req.disk_margin
    if key.endswith(".disk_gain_margin"):
        return None if dm is None else dm.gain_db
    if key.endswith(".disk_phase_margin"):
        return None if dm is None else dm.phase_deg
    if key.endswith(".sensitivity_peak") and not key.endswith(".comp_sensitivity_peak"):
        return req.sensitivity_peak
    if key.endswith(".delay_margin"):
        return req.delay_margin
    return None


def _shape_margin(key: str, v: float, req) -> list:
    """The normalised margin of a gating loop-shape value (for the worst point), else none."""
    thr = _shape_threshold(key, req)
    if thr is None:
        return []
    if key.endswith(".sensitivity_peak"):
        return [(thr - v) / max(abs(thr), 1e-300)]
    return [(v - thr) / max(abs(thr), 1e-300)]


def _range_checks(cfg: VerifyConfig, loop, flag, checks: list, quick: bool) -> tuple[list, dict]:
    """Linear checks and the steady offset over ``loop.plant``, the box of plants.

    Every point of a grid of 3 per uncertain parameter (vertices included) is analysed with
    the controller's nominal model and the plant's physics (:func:`.robust.mismatched_loops`,
    at the mismatched hover equilibrium); then a finer grid (half the spacing) around the
    grid point of the smallest normalised margin. Each ``linear.range.*`` row gates on the
    worst value over all these plants and names where it is; the nominal-plant rows it
    replaces are kept as information.
    """
    from . import robust
    from ..params import PLANT_PARAMETERS

    pr, req = loop.plant, cfg.requirements
    backend = "numpy" if quick else "control"
    grid = robust.range_grid(pr)
    pts = [_range_point(cfg, loop, flag, p, backend) for p in grid]
    worst = min(pts, key=lambda r: r["min_margin"])
    if pr.uncertain:
        seen = {tuple(p) for p in grid}
        for p in robust.refine_grid(pr, worst["parameters"]):
            if tuple(p) not in seen:
                pts.append(_range_point(cfg, loop, flag, p, backend))
    n = len(pts)
    where = f"worst of {n} plants of the box ({len(grid)} on the grid, vertices included, {n - len(grid)} near " \
            "its worst point) under the nominal controller"
    out_checks, worst_of = [], {}
    for key in pts[0]["values"]:
        larger_bad = key in ("closed_loop.max_real_eig", "hover.offset") or key.endswith("sensitivity_peak")
        vs = np.array([r["values"][key] for r in pts], float)
        bad = np.where(np.isnan(vs), np.inf if larger_bad else -np.inf, vs)
        i = int(np.argmax(bad) if larger_bad else np.argmin(bad))
        v, at = float(vs[i]), robust.describe_point(pr, pts[i]["parameters"])
        worst_of[key] = {"value": v, "parameters": dict(zip(PLANT_PARAMETERS, map(float, pts[i]["parameters"])))}
        cid, det = f"linear.range.{key}", f"{where}; at {at}"
        if key.endswith(".stable"):
            ok = bool(np.all(vs == 1.0))
            out_checks.append(_check(cid, "pass" if ok else "fail", v, 1.0, 1.0 if ok else -1.0, "",
                                     "tier closed loop stable for every plant; " + det))
        elif key.endswith(".phase_margin"):
            out_checks.append(_ge(cid, v, req.phase_margin_deg, "deg", "phase margin, " + det))
        elif key.endswith(".gain_margin"):
            out_checks.append(_ge(cid, v, req.gain_margin_db, "dB", "gain margin, " + det))
        elif ".separation." in key:
            out_checks.append(_ge(cid, v, req.tier_separation, "", "closed-loop bandwidth ratio, " + det))
        elif key.rsplit(".", 1)[-1] in _SHAPES:
            out_checks.append(_range_shape_row(cid, key, v, req, det))
        elif key == "closed_loop.max_real_eig":
            ok = v < 0
            out_checks.append(_check(cid, "pass" if ok else "fail", v, 0.0, -v, "1/s",
                                     "largest real part of the 8-state Jacobian at the mismatched hover "
                                     "equilibrium, " + det))
        elif req.mass_error is not None:
            me = req.mass_error
            out_checks.append(_check(cid, "pass" if v < me.max_offset else "fail", v, me.max_offset,
                                     (me.max_offset - v) / me.max_offset if np.isfinite(v) else -np.inf, "m",
                                     "steady load offset at hover (equilibrium of the mismatched plant, no "
                                     "integral action), " + det + "; margin: relative"))
    demoted = []
    for c in checks:
        if c.required and c.id.startswith("linear.") and not c.id.startswith("linear.range.") and (
                c.id == "linear.closed_loop.max_real_eig" or ".separation." in c.id or c.id.endswith(_RANGED)
                or c.id.rsplit(".", 1)[-1] in _SHAPES):
            c = dataclasses.replace(c, required=False, detail=c.detail + "; nominal plant only (the "
                                    "linear.range rows gate over the box)")
        demoted.append(c)
    out = {"box": pr.as_dict(), "uncertain": list(pr.uncertain), "grid_points": len(grid), "points": [
        {"parameters": dict(zip(PLANT_PARAMETERS, map(float, r["parameters"]))), "min_margin": r["min_margin"],
         "values": {k: float(v) for k, v in r["values"].items()}} for r in pts], "worst": worst_of}
    return demoted + out_checks, out


def _range_shape_row(cid: str, key: str, v: float, req, det: str) -> CheckResult:
    """A worst-case loop-shape row over the box: gating under its requirement, else info."""
    thr = _shape_threshold(key, req)
    nan = float("nan")
    what = key.rsplit(".", 1)[-1]
    if what == "comp_sensitivity_peak":
        return _check(cid, "info", v, nan, nan, "", "largest Mt = ||L/(1 + L)||_inf; reported, never gating; " + det,
                      required=False)
    if what == "sensitivity_peak":
        row = _le(cid, v, nan if thr is None else thr, "", "largest Ms = ||1/(1 + L)||_inf, " + det)
    else:
        unit, name = {"disk_gain_margin": ("dB", "balanced disk gain margin"),
                      "disk_phase_margin": ("deg", "balanced disk phase margin"),
                      "delay_margin": ("s", "delay margin (phase margin / crossover)")}[what]
        row = _ge(cid, v, nan if thr is None else thr, unit, f"smallest {name}, " + det)
    return _gate_or_info(row, thr)


def mass_error_offset(vehicle, gains, load_fraction: float) -> float:
    """Steady load offset [m] at hover when the load is m_L (1 + load_fraction) and the cascade
    assumes m_L: dm_L g / k_p^x, for both tier-3 splits (see :class:`slung_ctrl.params.MassError`);
    inf when k_p^x <= 0 (no restoring force). The closed form of :func:`.robust.hover_offset`
    for a pure load-mass error (the gate computes the equilibrium; synthesis scores this).

    Parameters
    ----------
    vehicle : Vehicle
        Supplies m_L [kg] and g [m/s^2].
    gains : Gains
        Supplies k_p^x [N/m].
    load_fraction : float
        Relative load-mass error dm_L / m_L.

    Returns
    -------
    float
        The offset [m] (inf when k_p^x <= 0).
    """
    kp = float(gains.load_position[0])
    return load_fraction * float(vehicle.load_mass) * float(vehicle.gravity) / kp if kp > 0 else np.inf


def _mass_error_check(cfg: VerifyConfig, loop) -> CheckResult:
    from .robust import hover_offset

    me = cfg.requirements.mass_error
    frac = MASS_ERROR_FRACTION if me is None else me.load_fraction
    veh = loop.vehicle
    plant = dataclasses.replace(veh, load_mass=float(veh.load_mass) * (1.0 + frac))
    ho = hover_offset(plant, veh, loop.gains, split=loop.split)
    offset = ho.offset
    detail = (f"steady load offset at hover with the load {100 * frac:.3g} % heavier than the controller assumes: "
              "hover equilibrium of the mismatched plant (closed form dm_L g / k_p^x; no integral action)"
              + ("" if ho.stable else "; no stable equilibrium"))
    if me is None:
        return _check("linear.hover.mass_error_offset", "info", offset, float("nan"), float("nan"), "m",
                      detail + "; not required (requirements.mass_error: null)", required=False)
    margin = (me.max_offset - offset) / me.max_offset if np.isfinite(offset) else -np.inf
    return _check("linear.hover.mass_error_offset", "pass" if offset < me.max_offset else "fail", offset,
                  me.max_offset, margin, "m", detail + "; margin: relative")


def _condition_checks(cfg: VerifyConfig, loop, flag, quick: bool = False) -> tuple[list, dict]:
    from . import conditions, lmi

    veh, gains = loop.vehicle, loop.gains
    kw = dict(thrust_max=loop.thrust_max, thrust_min=loop.thrust_min,
              reference_flag=None if cfg.reference.kind == "hover" else flag,
              region=cfg.requirements.region, given=dict(cfg.certificate))
    consts = conditions.derive_constants(veh, gains, **kw)
    # Reported, never gating: the printed conditions are wrong in places, and the corrected
    # Prop. 3 chain is necessary but not sufficient (P3-5, P3-8). Only the ROA certificate,
    # re-checked, and the linear and Monte-Carlo evidence gate.
    checks = [dataclasses.replace(c, required=False)
              for c in conditions.check_conditions(veh, gains, consts, **kw)]
    certs = {}
    if quick:  # the Prop. 1-2 rate certificates are reported, never gating: --quick skips them
        return checks, {"constants": consts.to_dict() if hasattr(consts, "to_dict") else {}, "certificates": certs}
    c1 = lmi.prop1_rate_certificate(gains)
    certs["prop1.rate"] = c1.to_dict()
    checks.append(_check("cert.prop1.rate", c1.status, c1.rate or 0.0, 0.0, c1.recheck_margin, "1/s",
                         "common quadratic Lyapunov function of (26), best decay rate, re-checked with numpy "
                         "and exact rationals", required=False))
    alpha, alpha_min = consts.alpha, consts.alpha_min
    if np.isfinite(alpha) and np.isfinite(alpha_min) and 0 < alpha_min <= alpha:
        c2 = lmi.prop2_rate_certificate(gains, alpha_min=alpha_min, alpha=alpha)
        certs["prop2.rate.corrected"] = c2.to_dict()
        checks.append(_check("cert.prop2.rate.corrected", c2.status, c2.rate or 0.0, 0.0, c2.recheck_margin, "1/s",
                             f"load + quadrotor attitude error system with f/(m_Q l) in [{alpha_min:.4g}, {alpha:.4g}] "
                             "(errata P2-2, P2-3): common quadratic V over the polytope", required=False))
    return checks, {"constants": consts.to_dict() if hasattr(consts, "to_dict") else {}, "certificates": certs}


def _roa_checks(cfg: VerifyConfig, loop, flag, quick: bool, roa_budget: float = ROA_BUDGET, given=None,
                given_only: bool = False, progress=None):
    from .closed_loop import HOVER, Nominal

    req = cfg.requirements
    # a moving reference: one certificate for every time, with the nominal quantities as
    # intervals enclosing the whole reference over the horizon
    ref = HOVER if cfg.reference.kind == "hover" else Nominal.enclosing(flag, REFERENCE_DT)
    ranged = None
    if loop.timing is not None and loop.plant is None and cfg.reference.kind == "hover":
        return _sampled_roa_checks(cfg, loop, quick, given, given_only)
    if loop.plant is not None:  # the certificate over the box of plants (interval plant parameters)
        ranged = certify(loop, req.region, req.decay_rate, ref=ref, over_range=True, **roa_settings(quick))
        if ranged.certified:
            checks, region = roa_checks_from(ranged, req)
            region["over_range"] = dict(ranged.over_range)
            region["centre"] = ranged.centre.tolist()
            if loop.timing is not None:
                checks = [_sampled_inconclusive(c, loop.timing) for c in checks]
                region["sampled_controller"] = "the certificate covers the continuous-time loop only"
            return ranged, checks, region
    cert = certify(loop, req.region, req.decay_rate, ref=ref, **roa_settings(quick))
    attempt = None
    if not quick and shell_applies(cfg, loop, cert):
        cert, attempt = shell_region(loop, cert, req, ref, roa_budget, given=given, given_only=given_only,
                                     sha256=cfg.sha256, progress=progress)
    checks, region = roa_checks_from(cert, req, shell_attempt=attempt)
    if given is not None:
        checks.append(_given_check(cert, attempt, quick, given_only))
    if loop.timing is not None:  # never certify the continuous loop and call it the sampled one
        checks = [_sampled_inconclusive(c, loop.timing) for c in checks]
        region["sampled_controller"] = "the certificate covers the continuous-time loop only"
    if loop.plant is not None:
        checks = _not_over_range(checks, loop, ranged)
        region["over_range"] = {"status": ranged.status, "detail": ranged.detail, **dict(ranged.over_range)}
    return cert, checks, region


def region_evidence(cfg: VerifyConfig, loop, *, quick: bool, roa_budget: float = ROA_BUDGET) -> tuple:
    """The gate's region stage of ``cfg`` for the closed loop ``loop`` (hover reference): the
    certificate it counts (the LDI's, grown by the shell certificate in full mode, or the sampled
    loop's) and its region record, as :func:`run` finds them. For synthesis, which scores a
    candidate with exactly the gate's evidence.

    Parameters
    ----------
    cfg : VerifyConfig
        The configuration (its requirements and reference, which must be hover).
    loop : Cascade
        The closed-loop spec (e.g. ``build_closed_loop(cfg)`` with other gains).
    quick : bool
        The ``--quick`` search.
    roa_budget : float
        The shell search's budget [s] (default ``ROA_BUDGET``).

    Returns
    -------
    certificate : RoaCertificate, ShellRegion or SampledCertificate
        What the gate's region checks are computed from.
    region : dict
        The gate's region record (``region_factor``; ``shell_attempt`` when the shell ran).
    """
    if cfg.reference.kind != "hover":
        raise ConfigError(f"{cfg.source}: region_evidence needs `reference.kind: hover`, got {cfg.reference.kind!r}.")
    cert, _, region = _roa_checks(cfg, loop, None, quick, roa_budget)
    return cert, region


def _sampled_roa_checks(cfg: VerifyConfig, loop, quick: bool, given, given_only: bool):
    """The region rows of a sampled controller (nominal plant, hover): the Lyapunov-Krasovskii
    certificate of the sampled, delayed loop (:mod:`.sampled_roa`), never the continuous one."""
    from . import sampled_roa

    req = cfg.requirements
    cert = sampled_roa.certify_sampled(loop.vehicle, loop.gains, req.region, req.decay_rate, loop.timing,
                                       thrust_max=loop.thrust_max, thrust_min=loop.thrust_min,
                                       moment_max=loop.moment_max, split=loop.split, **sampled_roa_settings(quick))
    checks, region = roa_checks_from(cert, req)
    tm = dict(cert.timing)
    region["timing"] = tm
    region["sampled_controller"] = (
        f"the certificate is of the sampled loop ({loop.timing.rate_hz:g} Hz, {1e3 * loop.timing.delay_s:.4g} ms "
        f"latency, every tier held): input delay h(t) in [{1e3 * tm['h_min_s']:.4g}, {1e3 * tm['h_max_s']:.4g}] ms, "
        "Lyapunov-Krasovskii functional on the interval LDI of (e, e(t - h))")
    if cert.certified:
        region["lyapunov_P"] = cert.lyapunov_P.tolist()
        region["lag_s"] = float(cert.lag)
        checks = [dataclasses.replace(c, detail=c.detail + f"; sampled loop: e^T P e <= exp(-2 rate (t - "
                                      f"{1e3 * cert.lag:.4g} ms)) e(0)^T P0 e(0), the set is {{e^T P0 e <= 1}}")
                  if c.id == "roa.decay_rate" else c for c in checks]
    if given is not None:
        checks.append(_check("roa.given_proof", "fail" if given_only else "info", 0.0, 1.0, -1.0, "",
                             "not used: a given proof is of the continuous loop; the sampled loop has its own "
                             "certificate", required=given_only))
    return cert, checks, region


def sampled_roa_settings(quick: bool) -> dict:
    """Search effort of :func:`.sampled_roa.certify_sampled` (each SDP of the functional costs
    ~4 s on a busy 2-core machine, 10 times the LDI's). Two box-shape rounds in both modes: the
    reshaped box is what reaches the region (1 kHz, no latency, ``hummingbird-certified.yaml``:
    region factor 0.25 after one round, 1.06 after two in --quick, 1.10 in full mode).

    Parameters
    ----------
    quick : bool
        The ``--quick`` search.

    Returns
    -------
    dict
        ``n_grid``, ``rounds``, ``golden_steps``.
    """
    return {"n_grid": 4, "rounds": 2, "golden_steps": 2} if quick else {"n_grid": 6, "rounds": 2, "golden_steps": 4}


def _sampled_inconclusive(c: CheckResult, timing) -> CheckResult:
    """A region check of the continuous certificate under a sampled controller: inconclusive
    (no inter-sample bound is proved, so the continuous certificate says nothing sound about the
    held, delayed loop)."""
    return dataclasses.replace(c, status="inconclusive", detail=(
        f"{c.detail}; INCONCLUSIVE: the region certificate covers the continuous loop only, the controller is "
        f"sampled at {timing.rate_hz:g} Hz with {1e3 * timing.delay_s:.4g} ms latency (no inter-sample bound proved)"))


def nominal_in_box(loop) -> bool:
    """Whether the controller's nominal plant (k_f = 1) is one of the plants of ``loop.plant``.

    Parameters
    ----------
    loop : Cascade
        The closed-loop spec with a ``plant`` range.

    Returns
    -------
    bool
        True when every nominal parameter (m_Q, m_L, l, J_Q of ``loop.vehicle`` and k_f = 1) lies
        in its interval of ``loop.plant``.
    """
    from ..params import PlantRange

    nom = PlantRange.exact(loop.vehicle)
    return bool(np.all((loop.plant.lo <= nom.lo) & (nom.hi <= loop.plant.hi)))


def _not_over_range(checks: list, loop, ranged) -> list:
    """With a box of plants whose certificate over the range (``ranged``, interval plant
    parameters) did not hold, the nominal plant's certificate says nothing of the other plants:
    no region row may pass on it. A pass becomes inconclusive; a fail stays a fail when the
    nominal plant is in the box (one plant of the box fails)."""
    inside = nominal_in_box(loop)
    out = []
    for c in checks:
        if c.status == "pass" or (c.status == "fail" and not inside):
            c = dataclasses.replace(c, status="inconclusive", detail=c.detail + "; certified for the nominal plant "
                                    f"only: the certificate over the box of plants is {ranged.status} "
                                    f"({ranged.detail}): inconclusive")
        out.append(c)
    return out


def _given_check(cert, attempt, quick: bool, given_only: bool) -> CheckResult:
    """``roa.given_proof``: what became of a proof given with ``--certificate`` (required only
    with ``--certificate-only``)."""
    why = (attempt or {}).get("given")
    if why is None:
        why = ("not used: --quick runs the LDI certificate only" if quick else
               "not used: the LDI certificate already contains the required region" if cert.certified else
               "not used: there is no LDI certificate for the shell to grow from")
        ok = cert.certified and not quick
    else:
        ok = why == "ok"
        why = ("the given proof matches the gains file, passes its re-check and contains the required region"
               if ok else why)
    status = "pass" if ok else ("fail" if given_only else "info")
    return _check("roa.given_proof", status, float(ok), 1.0, 1.0 if ok else -1.0, "", why, required=given_only)


def shell_applies(cfg: VerifyConfig, loop, ldi) -> bool:
    """Whether full mode runs the shell certificate (:mod:`.shell`) after the LDI one: only when
    the LDI certificate holds but its set misses ``requirements.region``. The shell proof is for
    the nominal vehicle and the continuous-time cascade, so cases it does not cover (parameter
    ranges, a sampled controller) must return False here and keep the LDI's verdict.

    Parameters
    ----------
    cfg : VerifyConfig
        The configuration (its requirements).
    loop : Cascade
        The closed-loop spec (its ``timing`` and ``plant``).
    ldi : RoaCertificate
        The LDI certificate.

    Returns
    -------
    bool
        True when the shell search should run.
    """
    if loop.timing is not None or loop.plant is not None:
        return False
    return bool(ldi.certified and ldi.region_factor <= 1.0)


@dataclasses.dataclass(frozen=True)
class ShellRegion(EllipsoidSet):
    """A re-checked shell certificate (:class:`.shell.ShellCertificate`) presented with the
    interface of :class:`.roa.RoaCertificate`: ``P`` is the shell's P divided by its level, so the
    certified set is {e^T P e <= 1} as for the LDI (the Monte-Carlo inside check and probes and
    the report's figures sample exactly the proved set); ``shell`` keeps the proof itself
    (P, level, cell tree) and ``ldi`` the inner LDI certificate it grew from.

    Attributes
    ----------
    shell : ShellCertificate
        The proof (P, level, cell tree).
    ldi : RoaCertificate
        The inner LDI certificate it grew from.
    region_factor : float
        t such that t x ``requirements.region`` lies in the certified set.
    recheck : dict
        Scalar results of the independent re-check (:func:`.shell.recheck`).
    detail : str
        One-line description for the report.
    status : str
        ``"certified"``.
    method : str
        ``"shell"``.
    """

    shell: object
    ldi: object
    region_factor: float
    recheck: dict
    detail: str
    status: str = "certified"
    method: str = "shell"

    @property
    def certified(self) -> bool:
        """True when ``status == "certified"``.
        """
        return self.status == "certified"

    @property
    def P(self) -> np.ndarray:
        """(8, 8) array: the shell's P divided by its level, so the set is {e^T P e <= 1}.
        """
        return np.asarray(self.shell.P, float) / float(self.shell.level)

    @property
    def rate(self) -> float:
        """The shell's certified decay rate [1/s].
        """
        return float(self.shell.rate)

    @property
    def box_halfwidths(self) -> np.ndarray:
        """The inner LDI certificate's box half-widths.
        """
        return self.ldi.box_halfwidths

    @property
    def assumptions(self) -> dict:
        """The shell proof's assumptions (a copy).
        """
        return dict(self.shell.assumptions)

    def axis_extent(self) -> np.ndarray:
        """Largest |e_k| on each axis alone inside the certified region: the set's, or an axis
        segment's where larger (:meth:`.shell.ShellCertificate.union_axis_extent`), so that the
        probes' rays and the conservatism start from the union.

        Returns
        -------
        (8,) array
            The union's extent per axis.
        """
        return self.shell.union_axis_extent()

    solver = "branch and bound (no solver)"
    solver_status = "re-checked"



def shell_region(loop, ldi, req, ref, budget: float, *, given: dict | None = None, given_only: bool = False,
                 sha256: str = "", progress=None) -> tuple:
    """Grow the LDI certificate ``ldi`` (certified, missing ``req.region``) by the shell
    certificate within ``budget`` seconds (:func:`.shell.certify_region`, targets up to
    ``SHELL_REGION_MARGIN`` x the required region). Returns (certificate, attempt): a
    :class:`ShellRegion` when the shell's set contains the region and its proof passes the
    independent re-check (:func:`.shell.recheck`), else ``ldi`` unchanged; ``attempt`` is a
    record of how far the shell got (None when it did not run).

    ``given``: a proof written by ``--certificate-out`` ({"gains_sha256", "proof"}); it is
    re-checked instead of searching when it is for this gains file (``sha256``), and counts
    when it passes and contains the region. Otherwise ``attempt["given"]`` says why not, and
    the search runs (not with ``given_only``).

    Parameters
    ----------
    loop : Cascade
        The closed-loop spec.
    ldi : RoaCertificate
        The certified LDI certificate.
    req : Requirements
        Supplies ``region``.
    ref : Nominal
        The nominal covered.
    budget : float
        Wall-clock budget of the search [s].
    given : dict, optional
        A proof written by ``--certificate-out``.
    given_only : bool
        Do not search when ``given`` does not count (default False).
    sha256 : str
        SHA-256 of the gains file, matched against ``given["gains_sha256"]``.
    progress : callable, optional
        ``progress(stage, fraction)`` of the search (e.g. :class:`.output.ProgressBar`), passed to
        :func:`.shell.certify_region`.

    Returns
    -------
    certificate : ShellRegion or RoaCertificate
        The grown certificate, or ``ldi`` unchanged.
    attempt : dict or None
        Status, region factor, level, budget, search time, cell counts and detail of the attempt.
    """
    from . import roa, shell

    kw = dict(split=loop.split, thrust_max=loop.thrust_max, thrust_min=loop.thrust_min,
              moment_max=loop.moment_max, ref=ref)
    if given is not None:
        out, attempt = _given_proof(loop, ldi, req, given, sha256, kw)
        if out is not ldi or given_only:
            return out, attempt
        why = attempt["given"]
        out, attempt = shell_region(loop, ldi, req, ref, budget, progress=progress)
        attempt["given"] = f"{why}; searched again"
        return out, attempt
    factors = SHELL_SMALL_FACTORS + tuple(f for f in shell.REGION_FACTORS if f < 1.0) + (SHELL_REGION_MARGIN,)
    t0 = time.perf_counter()
    cert = shell.certify_region(ldi, req.region, ldi.rate, loop.vehicle, loop.gains, budget=budget,
                                workers=SHELL_WORKERS, factors=factors, progress=progress, **kw)
    t = cert.region_factor(roa.region_vertices(req.region)) if cert.certified else 0.0
    attempt = {"status": cert.status, "region_factor": float(t), "level": float(cert.level),
               "budget": float(budget), "search_time": float(time.perf_counter() - t0),
               "cells": {k: int(cert.cells.get(k, 0)) for k in ("proved", "split", "undecided")},
               "detail": cert.detail}
    if not (cert.certified and t > 1.0):
        return ldi, attempt
    chk = shell.recheck(cert, loop.vehicle, loop.gains, workers=SHELL_WORKERS, **kw)
    attempt["recheck"] = {k: v for k, v in chk.items() if isinstance(v, (bool, int, float, str))}
    if not chk["ok"]:
        attempt["detail"] = f"{cert.detail}; its independent re-check FAILED ({chk['why']}): not counted"
        return ldi, attempt
    around = ("the LDI's set V <= 1" if cert.inner_cert is None else
              f"a nested set inside the first proof's (the LDI's P, its shell to level {cert.inner_cert.level:.4g}, "
              f"{cert.inner_cert.cells.get('proved', 0)} cells)")
    detail = (f"shell certificate (V-dot bounded by branch and bound on the shell {cert.inner_level:.4g} <= V <= "
              f"{cert.level:.4g} around {around}; {cert.cells.get('proved', 0)} cells proved, "
              f"search {attempt['search_time']:.1f} s of a {budget:g} s budget, independent re-check of "
              f"{chk['cells']} cells ok in {chk['time']:.1f} s)")
    if cert.axis_sets:
        names = roa.STATE_NAMES
        detail += "; axis segments (validated integration into the set): " + ", ".join(
            f"{names[a.axis]} to {a.extent:.4g} (the set alone {cert.axis_extent()[a.axis]:.4g})" for a in cert.axis_sets)
    out = ShellRegion(shell=cert, ldi=ldi, region_factor=float(t), recheck=attempt["recheck"], detail=detail)
    return out, attempt


def roa_settings(quick: bool) -> dict:
    """Keyword arguments of :func:`.roa.certify_hover` for the full or the --quick search.

    Parameters
    ----------
    quick : bool
        The ``--quick`` search.

    Returns
    -------
    dict
        Empty for the full search; ``n_grid``, ``golden_steps``, ``rate_steps`` from ``QUICK``.
    """
    if not quick:
        return {}
    return {"n_grid": QUICK["roa_grid"], "golden_steps": QUICK["roa_golden_steps"],
            "rate_steps": QUICK["roa_rate_steps"]}


def _given_proof(loop, ldi, req, given: dict, sha256: str, kw: dict) -> tuple:
    """Re-check a given shell proof (see :func:`shell_region`)."""
    from . import roa, shell

    attempt = {"status": "not_certified", "region_factor": 0.0, "level": 0.0, "budget": 0.0, "search_time": 0.0,
               "cells": {}, "detail": "given proof (--certificate)"}
    if not isinstance(given, dict) or given.get("gains_sha256") != sha256:
        attempt["given"] = ("the given proof is for another gains file (its gains_sha256 does not match this "
                            "file's sha256)")
        return ldi, attempt
    try:
        d = given["proof"]
        if isinstance(d, str):      # as written by --certificate-out / the report (exact JSON text)
            import json

            d = json.loads(d)
        cert = shell.ShellCertificate.from_dict(d)
        if np.asarray(cert.P).shape != (8, 8):
            raise ValueError("P is not 8x8")
    except (KeyError, TypeError, ValueError) as exc:
        attempt["given"] = f"the given proof is malformed ({exc.__class__.__name__}: {exc})"
        return ldi, attempt
    t = cert.region_factor(roa.region_vertices(req.region)) if cert.status == "certified" else 0.0
    attempt.update(status=cert.status, region_factor=float(t), level=float(cert.level),
                   cells={k: int(cert.cells.get(k, 0)) for k in ("proved", "split", "undecided")})
    if not t > 1.0:
        attempt["given"] = f"the given proof's set covers only {t:.3g}x of the required region"
        return ldi, attempt
    try:
        chk = shell.recheck(cert, loop.vehicle, loop.gains, workers=SHELL_WORKERS, **kw)
    except (KeyError, TypeError, ValueError, IndexError, np.linalg.LinAlgError) as exc:
        chk = {"ok": False, "why": f"malformed ({exc.__class__.__name__}: {exc})"}
    attempt["recheck"] = {k: v for k, v in chk.items() if isinstance(v, (bool, int, float, str))}
    if not chk["ok"]:
        attempt["given"] = f"the given proof FAILED its re-check ({chk['why']})"
        return ldi, attempt
    attempt["given"] = "ok"
    detail = (f"shell certificate given with --certificate (shell {cert.inner_level:.4g} <= V <= {cert.level:.4g}; "
              f"independent re-check of {chk['cells']} cells ok in {chk['time']:.1f} s; no search)")
    return ShellRegion(shell=cert, ldi=ldi, region_factor=float(t), recheck=attempt["recheck"], detail=detail), attempt


def roa_checks_from(cert, req, shell_attempt: dict | None = None) -> tuple[list, dict]:
    """The gate's region checks from a certificate: it exists, its rate meets
    ``req.decay_rate`` and it contains ``req.region`` (factor t > 1); plus the region record.

    ``cert`` is a :class:`.roa.RoaCertificate` (region ``method`` "ldi", level 1) or a
    :class:`ShellRegion` (method "shell": the record's P and level are the shell's own, the set
    {e^T P e <= level}, plus :func:`.shell.region_fields`). ``shell_attempt`` (from
    :func:`shell_region`) says how far a shell proof that does not count got.

    Parameters
    ----------
    cert : RoaCertificate or ShellRegion
        The region certificate.
    req : Requirements
        Supplies ``decay_rate`` and ``region``.
    shell_attempt : dict, optional
        The attempt record of :func:`shell_region`.

    Returns
    -------
    checks : list of CheckResult
        ``roa.certificate``, and when certified ``roa.decay_rate`` and the region check.
    region : dict
        The report's ``region`` record.
    """
    from . import roa

    status = {"certified": "pass", "not_certified": "fail", "inconclusive": "inconclusive"}[cert.status]
    checks = [_check("roa.certificate", status, float(cert.certified), 1.0, 1.0 if cert.certified else -1.0, "",
                     cert.detail or "quadratic V on an interval LDI of the 8-state closed loop")]
    t = cert.region_factor if cert.certified else 0.0
    if cert.certified:
        checks.append(_ge("roa.decay_rate", cert.rate, req.decay_rate, "1/s",
                          "certified exponential rate of V on the certified set (|e| decays like exp(-rate t))")
                      if cert.rate != req.decay_rate else
                      _check("roa.decay_rate", "pass", cert.rate, req.decay_rate, 0.0, "1/s",
                             "certified exponential rate, exactly the required one (certified at that rate)"))
        why = "largest t such that t x requirements.region (rates zero) lies in the certified set"
        if getattr(cert, "method", "ldi") == "shell":
            why += " (the shell certificate's set)"
        elif shell_attempt is not None:
            why += f" (the LDI's set); {_shell_progress(shell_attempt, req)}"
        checks.append(_ge("roa.contains_region", t, 1.0, "", why))
    else:
        for cid, unit in (("roa.decay_rate", "1/s"), ("roa.contains_region", "")):
            checks.append(_check(cid, status, 0.0, req.decay_rate if unit else 1.0, float("nan"), unit,
                                 f"no certificate ({cert.status})"))
    reg = req.region.as_dict()
    region = {"status": cert.status, "certified": cert.certified, "required": reg,
              "box": {k: float(t * v) for k, v in reg.items()}, "contains_required": bool(cert.certified and t >= 1.0),
              "region_factor": float(t), "rate": float(cert.rate), "detail": cert.detail}
    if cert.certified:
        region.update({"axis_extent": dict(zip(roa.STATE_NAMES, cert.axis_extent().tolist())),
                       "projection_extent": dict(zip(roa.STATE_NAMES, cert.projection_extent().tolist())),
                       "P": cert.P.tolist(), "level": 1.0, "box_halfwidths": cert.box_halfwidths.tolist(),
                       "assumptions": dict(cert.assumptions), "recheck": dict(cert.recheck),
                       "solver": cert.solver, "solver_status": cert.solver_status,
                       "method": getattr(cert, "method", "ldi"), "inner_level": 1.0})
        if getattr(cert, "method", "ldi") == "shell":
            from . import shell

            fields = shell.region_fields(cert.shell, req.region)
            fields.pop("detail", None)
            region.update(fields)           # P and level: the shell's own, set {e^T P e <= level}
    if shell_attempt is not None:
        region["shell_attempt"] = dict(shell_attempt)
    return checks, region


def _shell_progress(attempt: dict, req) -> str:
    """How far a shell proof that does not count got, for the contains-region detail."""
    budget, spent = attempt["budget"], attempt["search_time"]
    if attempt.get("recheck") is not None and not attempt["recheck"].get("ok", False):
        return f"the shell proof reached {attempt['region_factor']:.2f}x of the required region but FAILED its re-check"
    if attempt["status"] != "certified":
        return f"the shell proof reached no level beyond the LDI's set in {spent:.0f} s ({attempt['detail']})"
    out = f"shell proof reached {attempt['region_factor']:.2f}x of the required region in {spent:.0f} s"
    if spent >= 0.95 * budget:
        out += f" (out of its {budget:g} s budget, --roa-budget)"
    return out


def _monte_carlo(cfg: VerifyConfig, cert, loop, quick: bool, seed: int, progress, executor=None) -> tuple[list, dict]:
    from ..parallel import ShardError
    from . import montecarlo

    sim = cfg.simulation
    n = QUICK["mc_samples"] if quick else sim.samples
    horizon = min(sim.horizon, QUICK["mc_horizon"]) if quick else sim.horizon
    if not cert.certified:
        return [_check("mc.inside", "info", 0.0, 0.0, float("nan"), "",
                       "not run: there is no certified set to sample", required=False)], {"inside": {"samples": 0, "failures": 0}}
    ranged = bool(getattr(cert, "over_range", None))
    # a certificate over a box that does not hold the nominal plant: mc.range samples the box,
    # there is no nominal run from the set (and no probe beyond it)
    nominal_runs = not (ranged and not nominal_in_box(loop))
    total = (n * ((1 if nominal_runs else 0) + (1 if loop.plant is not None else 0))
             + (montecarlo.probe_runs(PROBE_SHELL_SAMPLES) if nominal_runs and not quick else 0))
    done = 0
    lock = threading.Lock()     # ticks come from the probes' thread too

    def tick(runs: int) -> None:
        nonlocal done
        with lock:
            done += runs
            if progress:
                progress("monte_carlo", done / max(total, 1), runs=(done, total))

    kw = dict(dt=MC_DT, executor=executor, on_done=tick)
    probe_kw = dict(horizon=min(horizon, PROBE_HORIZON), seed=seed, shell_samples=PROBE_SHELL_SAMPLES, **kw)
    # the probes beyond the set in a second thread, beside the inside check (not with an executor,
    # whose workers take the blocks): many of their runs go slack, and the Python event path then
    # leaves a core idle that the other thread's compiled spans (nogil) fill. The runs are
    # independent, so the results are the same bits either way
    pool = ThreadPoolExecutor(1) if nominal_runs and not quick and executor is None else None
    probe_thread = None if pool is None else pool.submit(montecarlo.probe_beyond, cert, loop, **probe_kw)
    try:
        inside = (montecarlo.inside_check(cert, loop, samples=n, horizon=horizon, seed=seed, **kw)
                  if nominal_runs else None)
        rr = (montecarlo.inside_range_check(cert, loop, samples=n, horizon=horizon, seed=seed,
                                            hover=cfg.reference.kind == "hover", **kw)
              if loop.plant is not None else None)
        probe = ({} if quick or not nominal_runs else probe_thread.result() if probe_thread is not None else
                 montecarlo.probe_beyond(cert, loop, **probe_kw))
    except ShardError as exc:   # a lost or failing task: nothing was confirmed, never a pass
        msg = " ".join(str(exc).split())
        return [_check("mc.inside", "inconclusive", float("nan"), 0.0, float("nan"), "runs",
                       f"Monte Carlo did not complete: {msg}")], {"inside": {"samples": n, "failures": None, "error": msg}}
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    if inside is None:
        checks = [_check("mc.inside", "info", 0.0, 0.0, float("nan"), "",
                         "not run: the certificate is over the box of plants, which does not hold the nominal plant "
                         "(mc.range samples the box)", required=False)]
        out = {"inside": {"samples": 0, "failures": 0}}
    else:
        fails = inside["failures"]
        detail = (f"{n} runs from the certified set (half on its boundary), {horizon:g} s: each must keep "
                  f"V(e(t)) <= V(e(0)) exp(-2 x {cert.rate:g} t), stay taut and not diverge")
        if getattr(cert, "lyapunov_P", None) is not None:   # the sampled loop's certificate
            detail = (f"{n} runs from the certified set {{e^T P0 e <= 1}} (half on its boundary), {horizon:g} s: each "
                      f"must keep e(t)^T P e(t) <= e(0)^T P0 e(0) exp(-2 x {cert.rate:g} (t - {1e3 * cert.lag:.4g} ms)), "
                      "stay taut and not diverge")
        if loop.timing is not None:
            detail += (f"; simulated with the sampled controller ({loop.timing.rate_hz:g} Hz, "
                       f"{1e3 * loop.timing.delay_s:.4g} ms latency, commands held)")
        if fails:
            detail += f"; SOUNDNESS ALARM: first failing initial error {inside['failed_initial_errors'][0]}"
        checks = [_check("mc.inside", "pass" if fails == 0 else "fail", float(fails), 0.0, -float(fails), "runs",
                         detail)]
        out = {"inside": inside}
    if rr is not None:
        f = rr["failures"]
        hover = cfg.reference.kind == "hover"
        what = ("the certified set over the box" if ranged else "the nominal certified set")
        rate = (f", and keep |x - x*_p|_P^2 <= its start x exp(-2 x {cert.rate:g} t) about its own plant's "
                "equilibrium x*_p (the certificate's claim)" if ranged and hover else "")
        checks.append(_check("mc.range", "pass" if f == 0 else "fail", float(f), 0.0, -float(f), "runs",
                             f"{n} runs from {what}, each with plant parameters drawn uniformly "
                             f"from the box, {horizon:g} s under the nominal controller: each must stay taut, not "
                             "diverge and (at hover) end closer to its plant's offset equilibrium than it started"
                             + rate + (f"; first failure {rr['failed'][0]}" if f else "")))
        out["range"] = rr
    out.update(probe)
    return checks, out


def run(cfg: VerifyConfig, *, quick: bool = False, seed: int | None = None,
        progress: Callable[[str, float], None] | None = None, roa_budget: float = ROA_BUDGET,
        certificate: dict | None = None, certificate_only: bool = False, executor=None) -> VerifyReport:
    """Verify one gain file; see the module docstring for what is checked.

    Parameters
    ----------
    cfg : VerifyConfig
        The loaded gains file.
    quick : bool
        Smaller Monte Carlo and region search (``QUICK``), no probes (default False).
    seed : int, optional
        Monte-Carlo seed (default ``cfg.simulation.seed``).
    progress : callable, optional
        ``progress(stage, fraction)``, called as each stage starts and ends.
    roa_budget : float
        Wall-clock seconds of the shell certificate's search (full mode, only when the LDI's set
        misses ``requirements.region``; :data:`ROA_BUDGET` by default).
    certificate : dict, optional
        A shell proof as written by ``--certificate-out`` (the report's
        ``certificates.roa.proof``), re-checked instead of searching (:func:`shell_region`).
    certificate_only : bool
        Never search, and the check ``roa.given_proof`` is required (default False).
    executor : Executor, optional
        Where the Monte-Carlo sample blocks run (a :mod:`slung_ctrl.parallel` executor; serial
        by default); the report does not depend on it. During Monte Carlo ``progress`` is also
        called as each sample block ends, with the keyword ``runs=(done, total)``.

    Returns
    -------
    VerifyReport
        Checks, verdict, region, Monte-Carlo and linear records, certificates and timings.
    """
    import threading

    timings: dict[str, float] = {}
    seed = cfg.simulation.seed if seed is None else int(seed)

    def stage(name, fn, *a):
        t0 = time.perf_counter()
        if progress:
            progress(name, 0.0)
        out = fn(*a)
        timings[name] = time.perf_counter() - t0
        if progress:
            progress(name, 1.0)
        return out

    def ref_stage():
        from ..flatness import planar as flat

        loop = build_closed_loop(cfg)
        T = cfg.simulation.horizon
        t = np.linspace(0.0, T, max(2, int(round(T / REFERENCE_DT)) + 1))
        return loop, flat.flag(loop.reference.flat(t), loop.vehicle, t=t)

    loop, flag = stage("reference", ref_stage)
    # full mode: the Monte Carlo in a forked child that loads the compiled kernel while the region
    # is certified, then simulates from the certified set it is sent (:func:`_fork_monte_carlo`);
    # forked first, so that its loading also overlaps the cvxpy import below
    mc_child = _fork_monte_carlo(cfg, loop, quick, seed, executor, progress is not None)
    child = None
    try:
        # full mode: the linear and conditions stages in a forked child, concurrently with the region
        # certificate (:mod:`.forked`: the same results, or computed here when the child gives none);
        # their timings are then the child's, and "concurrent (wait)" the time this run spent on them:
        # importing cvxpy before the fork (so that the child shares it), forking, and waiting for the
        # child's result
        t0 = time.perf_counter()
        child = _fork_concurrent(cfg, loop, flag, quick)
        wait = time.perf_counter() - t0
        if child is None:
            # cvxpy takes ~1 s to import; start it now so it overlaps the linear stage (the import
            # lock makes the certificate stage wait for it if it is not done)
            threading.Thread(target=_import_solvers, daemon=True).start()
            lin_checks, lin = stage("linear", _linear_checks, cfg, loop, flag, quick)
            cond_checks, cond = stage("conditions", _condition_checks, cfg, loop, flag, quick)
        else:
            timings.update({"linear": float("nan"), "conditions": float("nan")})   # the stages' order
        cert, roa_checks, region = stage("roa", _roa_checks, cfg, loop, flag, quick, roa_budget, certificate,
                                         certificate_only, progress)
        # the Monte-Carlo child starts on the certified set now, while the linear child finishes
        if mc_child is not None and not mc_child.send(cert):
            mc_child.cancel()
            mc_child = None
        if child is not None:
            t0 = time.perf_counter()
            got = child.result()
            if got is None:
                lin_checks, lin = stage("linear", _linear_checks, cfg, loop, flag, quick)
                cond_checks, cond = stage("conditions", _condition_checks, cfg, loop, flag, quick)
            else:
                (lin_checks, lin), (cond_checks, cond), own = got
                timings.update(own)
            timings["concurrent (wait)"] = wait + time.perf_counter() - t0
        mc_checks, mc = stage("monte_carlo", _monte_carlo_via, mc_child, cfg, cert, loop, quick, seed, progress,
                              executor)
    finally:
        for c in (child, mc_child):
            if c is not None:
                c.cancel()
    checks = tuple(lin_checks + cond_checks + roa_checks + mc_checks)
    certificates = dict(cond["certificates"])
    certificates["roa"] = {k: v for k, v in region.items() if k in ("status", "certified", "P", "rate", "level", "detail",
                                                                   "solver", "solver_status", "recheck", "method",
                                                                   "inner_level", "centre", "over_range")}
    if getattr(cert, "method", "ldi") == "shell":   # the proof itself (what --certificate re-checks)
        # as JSON text: the report's numbers are written to 12 digits, which would break the proof
        # (its root box, levels and T must be exact); this object is a valid --certificate file
        import json

        certificates["roa"]["proof"] = {"gains_sha256": cfg.sha256, "proof": json.dumps(cert.shell.to_dict())}
    versions = _versions()
    settings = {"seed": seed, "quick": quick, "mc_samples": mc.get("inside", {}).get("samples", 0),
                "kernel": mc.get("inside", {}).get("kernel"),
                "roa_budget": None if quick else float(roa_budget),
                "requirements": {"phase_margin_deg": cfg.requirements.phase_margin_deg,
                                 "gain_margin_db": cfg.requirements.gain_margin_db,
                                 "tier_separation": cfg.requirements.tier_separation,
                                 "decay_rate": cfg.requirements.decay_rate,
                                 "region": cfg.requirements.region.as_dict(),
                                 "mass_error": (None if cfg.requirements.mass_error is None
                                                else cfg.requirements.mass_error.as_dict()),
                                 "disk_margin": (None if cfg.requirements.disk_margin is None
                                                 else cfg.requirements.disk_margin.as_dict()),
                                 "sensitivity_peak": cfg.requirements.sensitivity_peak,
                                 "delay_margin": cfg.requirements.delay_margin},
                "reference": {"kind": cfg.reference.kind, **dict(cfg.reference.params)},
                "controller": {"split": loop.split,
                               "timing": None if loop.timing is None else loop.timing.to_dict(),
                               "timing_model": ("continuous-time controller" if loop.timing is None else
                                                "the whole cascade is one discrete controller; the hold and latency "
                                                "sit where f and M reach the plant (linear: ZOH x delay by Pade; "
                                                "simulation: commands held and applied delay_s late)")},
                "constants": cond["constants"]}
    return VerifyReport(name=cfg.name, source=cfg.source, sha256=cfg.sha256, verdict=verdict_of(checks), checks=checks,
                        region=RegionResult.from_mapping(region), monte_carlo=MonteCarloResult.from_mapping(mc),
                        linear=LinearResult.from_mapping(lin), certificates=certificates,
                        settings=RunSettings.from_mapping(settings), timings=timings, versions=versions)


def _concurrent_stages(cfg: VerifyConfig, loop, flag, quick: bool) -> tuple:
    """The linear and conditions stages, and their times [s] (what the forked child computes)."""
    t0 = time.perf_counter()
    lin = _linear_checks(cfg, loop, flag, quick)
    t1 = time.perf_counter()
    cond = _condition_checks(cfg, loop, flag, quick)
    return lin, cond, {"linear": t1 - t0, "conditions": time.perf_counter() - t1}


def _fork_concurrent(cfg: VerifyConfig, loop, flag, quick: bool):
    """:func:`_concurrent_stages` started in a forked child (:class:`.forked.Forked`), or None:
    in --quick (the numpy backend, no python-control, no rate certificates: cheap), where forking
    is not safe (:func:`.forked.fork_safe`), or when python-control is already imported (then the
    stages are cheap here)."""
    import sys

    from . import forked

    if quick or "control" in sys.modules or not forked.fork_safe():
        return None
    from .roa import sdp_replay_ready

    if not sdp_replay_ready():
        # both need cvxpy: imported once, before the fork (else each imports it); where the
        # region certificate's SDP is replayed without cvxpy (:mod:`.conic_replay`), only the
        # child imports it, concurrently with the certificate
        _import_solvers()
    child = forked.Forked(_concurrent_stages, cfg, loop, flag, quick)
    return child if child.pid is not None else None


def _monte_carlo_via(child, cfg: VerifyConfig, cert, loop, quick: bool, seed: int, progress,
                     executor=None) -> tuple[list, dict]:
    """:func:`_monte_carlo` computed by the forked child of :func:`_fork_monte_carlo` (already
    sent ``cert``, :meth:`.forked.Forked.send`; its progress forwarded to ``progress``), or here
    when there is no child or it gives no result: the same checks and record either way."""
    if child is not None:
        got = child.result(on_message=None if progress is None else (lambda m: progress(m[0], m[1], **m[2])))
        if got is not None:
            return got
    return _monte_carlo(cfg, cert, loop, quick, seed, progress, executor)


def _monte_carlo_child(channel, cfg: VerifyConfig, loop, quick: bool, seed: int, report_progress: bool):
    """The forked child of :func:`_fork_monte_carlo`: load the compiled kernel, wait for the
    certified set, then :func:`_monte_carlo` (progress sent to the parent as messages)."""
    from . import montecarlo

    montecarlo.warm_up(loop)
    cert = channel.recv()
    if cert is None:
        return None
    progress = (lambda stage, frac, **kw: channel.emit((stage, frac, kw))) if report_progress else None
    return _monte_carlo(cfg, cert, loop, quick, seed, progress, None)


def _fork_monte_carlo(cfg: VerifyConfig, loop, quick: bool, seed: int, executor, report_progress: bool):
    """:func:`_monte_carlo_child` started in a forked child (:class:`.forked.Forked`, ``inbox``),
    or None: in --quick (its short runs take the numpy kernel), with an executor (the sample
    blocks go there), where forking is not safe (:func:`.forked.fork_safe`), when the compiled
    kernel would not be used (numba not installed, ``SLUNG_CTRL_KERNEL=numpy``), or when it is
    already loaded here (nothing to overlap; and an OpenMP runtime that has started is not
    safe to fork)."""
    import importlib.util
    import os
    import sys

    from . import forked

    if (quick or executor is not None or not forked.fork_safe() or "numba" in sys.modules
            or os.environ.get("SLUNG_CTRL_KERNEL", "").strip().lower() == "numpy"
            or importlib.util.find_spec("numba") is None):
        return None
    child = forked.Forked(_monte_carlo_child, cfg, loop, quick, seed, report_progress, inbox=True)
    return child if child.pid is not None else None


def _import_solvers() -> None:
    try:
        import cvxpy  # noqa: F401
    except ImportError:  # a failed import is reported where the solver is used
        pass


def _versions() -> dict:
    from importlib import metadata

    out = {"slung-ctrl": __version__}
    for pkg in ("numpy", "scipy", "control", "cvxpy", "clarabel", "scs", "pyyaml"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out
