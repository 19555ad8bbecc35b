"""Synthesised gains versus the hand-tuned example on the Fig. 7 chirp continued past resonance.

Sreenath, Michael & Kumar (ICRA 2013), Sec. V / Fig. 7: a fixed-amplitude load sinusoid whose
frequency rises slowly; the paper's controller tracks "upto a frequency of 0.49 Hz", with the load
swinging "almost 40 deg". Here the sweep continues to 0.7 Hz (0.2 -> 0.7 Hz in 100 s, the
paper's 0.3 Hz/min rate), and three gain sets are compared:

* ``hand``: the hand-tuned gains of examples/hummingbird.yaml (fail the gate: phase margins,
  separation);
* ``margins``: ``slung-verify synth`` from that file (objective: the smallest normalised margin
  of the gate), with the certified example's required region (1 mm / 1 mrad, see below);
* ``tracking``: the second objective of :func:`slung_ctrl.synth.tracking.optimise_tracking`
  started from ``margins``: highest tracked frequency, then the lowest RMS error over a
  perturbation set (model match + 5 cm, a 10 % heavier load), subject to the gate's linear
  margins only; verified separately (its region certificate is reported, not required).

Measures on each chirp (runs from the nominal plus 5 cm of horizontal load error, Fig. 7 run A;
and the same with a 10 % heavier load than the controller assumes, run C): the highest
instantaneous frequency tracked with error below 5 cm, the peak swing up to then, the RMS error
over the sweep up to 0.55 Hz (a window every gain set lives through). Beside them: the size of the
certified region (factor t on the required 1 mm / 1 mrad box at the required rate, and the
rate certified when the box fits), and the structural limit of the law (29): the frequency at
which the flat nominal's asin argument sin(phi_Q - phi_L) reaches 1, beyond which no gain can
track (:func:`slung_ctrl.synth.tracking.structural_limit`).

Amplitudes: Fig. 7's shape (x : z = 5 : 4, in phase; our choice, the paper prints none) and a
horizontal-only sinusoid, each scaled so that the nominal swing at 0.5 Hz is 40 deg (the paper's
"almost 40 deg"), and half of that.
Targets from the issue: tracked within 0.005 Hz of the structural limit at the 40-deg amplitude,
and through 0.6 Hz at half of it.

Why the certified example's region: no gain set has a certificate for the default 0.1 region
(the full-budget synthesis reaches a factor 0.056 on it), so
synthesis from examples/hummingbird.yaml as it is ends "unreachable target" (exit 2).

Output: a table on stdout, reports/synth_chirp_study.json and reports/synth_chirp_study.png.
``--quick`` cuts the synthesis budgets, the tracking iterations and the RK4 accuracy (for tests).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time
import warnings
from pathlib import Path

import numpy as np

from slung_ctrl import references
from slung_ctrl.synth import core, search, settings, tracking, vector
from slung_ctrl.verify import checks

ROOT = Path(__file__).resolve().parents[1]
REPORTS = ROOT / "reports"
EXAMPLE = ROOT / "examples" / "hummingbird.yaml"
REGION = """requirements:
  region: {load_position: 0.001, load_velocity: 0.001, load_angle: 0.001, quad_angle: 0.001}
"""
#: Fig. 7's amplitude ratio (fig7_chirp.py) and a horizontal-only sinusoid, each scaled below
SHAPES = {"fig7": np.array([0.5, 0.4]), "x-only": np.array([1.0, 0.0])}
SWING_DEG, SWING_AT_HZ = 40.0, 0.5
F0, F1, DURATION = 0.2, 0.7, 100.0  # 0.3 Hz/min as in the paper
TOL = 0.05                          # [m]
RMS_UNTIL = 0.55                    # [Hz]
LIMIT_SLACK = 0.005                 # [Hz] target: tracked within this of the structural limit
HALF_TARGET = 0.6                   # [Hz] target at half amplitude


def swing_deg(vehicle, amplitude, f_hz: float) -> float:
    """Largest |phi_L| [deg] of the flat nominal of a load sinusoid."""
    from slung_ctrl.flatness import planar as flat

    t = np.linspace(0.0, 1.0 / f_hz, 2001)
    ref = references.sinusoid(amplitude=tuple(amplitude), frequency_hz=f_hz)
    return float(np.degrees(np.max(np.abs(flat.flag(ref.flat(t), vehicle, t=t).phi_L[:, 0]))))


def amplitude_for_swing(vehicle, shape, swing: float = SWING_DEG, f_hz: float = SWING_AT_HZ) -> np.ndarray:
    """shape * s with the nominal swing at f_hz equal to ``swing`` deg (bisection on s)."""
    lo, hi = 0.1, 3.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if swing_deg(vehicle, shape * mid, f_hz) < swing else (lo, mid)
    return shape * 0.5 * (lo + hi)


def region_size(cfg, gains, quick: bool) -> dict:
    """Certified region factor at the required rate, and the gate's certified rate and factor."""
    from slung_ctrl.verify import checks

    kw = search.synthesis_roa_settings(quick)
    req = cfg.requirements
    loop = checks.build_closed_loop(cfg).with_gains(gains)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        at_req = checks.certify(loop, req.region, req.decay_rate, **kw)
        kw.pop("rate_steps")
        gate = checks.certify(loop, req.region, req.decay_rate, **kw)
    return {"status": at_req.status, "factor_at_required_rate": float(at_req.region_factor),
            "certified_box_m_or_rad": float(at_req.region_factor) * req.region.load_position,
            "gate_rate": float(gate.rate) if gate.certified else 0.0,
            "gate_factor": float(gate.region_factor) if gate.certified else 0.0}


def gate_verdict(cfg, gains, quick: bool) -> tuple[str, float, str]:
    from slung_ctrl.verify import checks

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rep = checks.run(dataclasses.replace(cfg, gains=gains), quick=quick)
    m, which = core.smallest_margin(rep)
    return rep.verdict, m, which


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small budgets, coarse RK4 step (for tests)")
    ap.add_argument("--no-plot", action="store_true")
    args = ap.parse_args(argv)
    t_start = time.perf_counter()
    quick = args.quick
    dt = 2e-3 if quick else 1e-3

    text = EXAMPLE.read_text() + REGION
    if quick:
        text += "synthesis:\n  budget: {linear: 90, roa: 2}\n"
    cfg, st = settings.loads(text, source=str(EXAMPLE))
    veh = cfg.vehicle
    loop = checks.build_closed_loop(cfg)    # split and actuator limits of the example

    # ---- structural limit of (29), for Fig. 7's shape and for a horizontal-only sinusoid
    amps = {}
    for shape_name, shape in SHAPES.items():
        a40 = amplitude_for_swing(veh, shape)
        amps[f"{shape_name}:A40"] = a40
        amps[f"{shape_name}:A40/2"] = a40 / 2
    limits = {k: tracking.structural_limit(veh, a) for k, a in amps.items()}
    print("Structural limit of (29) (nominal |phi_Q - phi_L| reaches 90 deg, asin argument 1):")
    for k, a in amps.items():
        print(f"  {k:12s} amplitude ({a[0]:.4f}, {a[1]:.4f}) m: nominal swing at 0.5 Hz {swing_deg(veh, a, 0.5):.1f} "
              f"deg, limit {limits[k]:.4f} Hz")
    a40 = amps["fig7:A40"]

    # ---- gain sets
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        syn = core.synthesise(cfg, st, quick=quick)
    print(f"margins synthesis: {syn.before.verdict} -> {syn.after.verdict}, smallest margin "
          f"{syn.margin_before[0]:.4g} -> {syn.margin_after[0]:.4g} ({syn.search.n_linear} linear, "
          f"{syn.search.n_roa} certificates, {time.perf_counter() - t0:.0f} s)")
    spec = settings.TrackingSpec(amplitude=tuple(a40), f0_hz=F0, f1_hz=F1, duration=DURATION, tolerance=TOL,
                                 initial_error=0.05, dt=2e-3 if quick else 2e-3)
    t0 = time.perf_counter()
    tr = tracking.optimise_tracking(dataclasses.replace(cfg, gains=syn.gains), dataclasses.replace(st, tracking=spec),
                                    iterations=1 if quick else 6)
    print(f"tracking synthesis: {tr.simulations} batched simulations, {time.perf_counter() - t0:.0f} s")
    sets = {"hand": cfg.gains, "margins": syn.gains, "tracking": tr.gains}

    # ---- measures
    heavy = dataclasses.replace(veh, load_mass=1.1 * veh.load_mass)
    out: dict = {"structural_limit_hz": limits, "amplitudes_m": {k: a.tolist() for k, a in amps.items()}, "sets": {}}
    gl = list(sets.values())
    runs = {}
    for ak, a in amps.items():
        sp = dataclasses.replace(spec, amplitude=tuple(a), dt=dt)
        runs[(ak, "A")] = tracking.chirp_metrics(veh, gl, sp, split=loop.split, limits=loop.limits,
                                                       rms_until_hz=RMS_UNTIL)
        runs[(ak, "C")] = tracking.chirp_metrics(veh, gl, sp, split=loop.split, limits=loop.limits, plant=heavy,
                                                       rms_until_hz=RMS_UNTIL)
    for i, (name, g) in enumerate(sets.items()):
        verdict, m, which = gate_verdict(cfg, g, quick)
        rec = {"gains": vector.gains_to_vector(g, log=False).tolist(), "gate": verdict, "smallest_margin": m,
               "binding": which, "region": region_size(cfg, g, quick)}
        for (ak, case), cm in runs.items():
            rec[f"{ak}.{case}"] = {"f_tracked_hz": float(cm.f_tracked[i]), "peak_swing_deg": float(cm.peak_swing_deg[i]),
                                   "rms_error_m": float(cm.rms_error[i]), "max_error_m": float(cm.max_error[i])}
        rec["targets"] = {}
        for shape_name in SHAPES:
            k40, k20 = f"{shape_name}:A40", f"{shape_name}:A40/2"
            rec["targets"][f"{k40} within {LIMIT_SLACK} Hz of its limit"] = bool(
                rec[f"{k40}.A"]["f_tracked_hz"] >= limits[k40] - LIMIT_SLACK)
            rec["targets"][f"{k20} through {HALF_TARGET} Hz"] = bool(rec[f"{k20}.A"]["f_tracked_hz"] >= HALF_TARGET)
        out["sets"][name] = rec

    # ---- table
    print(f"\nChirp {F0} -> {F1} Hz in {DURATION:.0f} s, RK4 dt {dt * 1e3:g} ms; tracked: error < {TOL * 100:.0f} cm "
          f"(run A: nominal + 5 cm; run C: load +10 %); RMS over the sweep up to {RMS_UNTIL} Hz")
    print(f"{'set':9s} {'gate':5s} {'margin':>8s} {'region t':>9s} {'rate':>7s}   gains (kpQ kdQ kpL kdL kpx kdx)")
    for name, rec in out["sets"].items():
        r = rec["region"]
        print(f"{name:9s} {rec['gate']:5s} {rec['smallest_margin']:8.3g} {r['factor_at_required_rate']:9.3g} "
              f"{r['gate_rate']:7.3g}   " + " ".join(f"{v:.4g}" for v in rec["gains"]))
    print(f"{'chirp':13s} {'limit':>7s} {'set':9s} {'f_tr A':>7s} {'swing A':>8s} {'rms A':>8s} {'f_tr C':>7s} {'rms C':>8s}")
    for ak in amps:
        for name, rec in out["sets"].items():
            a, c = rec[f"{ak}.A"], rec[f"{ak}.C"]
            print(f"{ak:13s} {limits[ak]:7.4f} {name:9s} {a['f_tracked_hz']:7.4f} {a['peak_swing_deg']:8.1f} "
                  f"{a['rms_error_m']:8.4f} {c['f_tracked_hz']:7.4f} {c['rms_error_m']:8.4f}")
    for name, rec in out["sets"].items():
        met = "; ".join(f"{k}: {'met' if v else 'NOT met'}" for k, v in rec["targets"].items())
        print(f"  {name}: {met}")

    REPORTS.mkdir(exist_ok=True)
    (REPORTS / "synth_chirp_study.json").write_text(json.dumps(out, indent=2, sort_keys=True, default=float) + "\n")
    if not args.no_plot:
        _plot(loop, sets, dataclasses.replace(spec, amplitude=tuple(a40)), dt)
    out["wall_s"] = time.perf_counter() - t_start
    print(f"wrote {REPORTS / 'synth_chirp_study.json'} ({out['wall_s']:.0f} s)")
    return out


def _plot(loop, sets, spec, dt) -> None:
    import matplotlib
    matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
    import matplotlib.pyplot as plt

    from slung_ctrl.models import planar
    from slung_ctrl.sim import simulate_batch

    veh = loop.vehicle
    ref = references.chirp(amplitude=spec.amplitude, f0_hz=spec.f0_hz, f1_hz=spec.f1_hz, duration=spec.duration)
    gl = list(sets.values())
    x0 = np.repeat(ref.feedforward([0.0], veh).state, len(gl), axis=0)
    x0[:, planar.XL] += spec.initial_error
    res = simulate_batch(veh, tracking.stack_gains(gl), ref, x0, spec.duration, dt, limits=loop.limits, split=loop.split,
                         record_dt=0.01)
    f = ref.frequency(res.t)
    fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for i, name in enumerate(sets):
        ax[0].semilogy(f, np.maximum(res.error[i], 1e-6), lw=0.8, label=name)
        ax[1].plot(f, np.degrees(res.x[i, :, planar.PHI_L]), lw=0.6, label=name)
    lim = tracking.structural_limit(veh, spec.amplitude)
    for a in ax:
        a.axvline(lim, color="k", ls=":", lw=1)
        a.grid(True, alpha=0.3)
    ax[0].axhline(TOL, color="r", ls="--", lw=0.8)
    ax[0].set_ylim(1e-5, 2)
    ax[0].set_ylabel("|x_L - x_L^d| [m]")
    ax[1].set_ylabel("phi_L [deg]")
    ax[1].set_ylim(-120, 120)
    ax[1].set_xlabel("instantaneous frequency [Hz] (dotted: structural limit of (29))")
    ax[0].legend(fontsize=8)
    fig.suptitle("Fig. 7 chirp continued past resonance: hand-tuned vs synthesised gains (run A)")
    fig.tight_layout()
    fig.savefig(REPORTS / "synth_chirp_study.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
