"""Benchmark: the shell certificate (verify.shell) against the LDI certificate (verify.roa).

For a gain file, with the default 0.1 region (0.1 m, 0.1 m/s, 0.1 rad, 0.1 rad) as the shape:
the LDI certificate's P and level 1 (the inner set), then the shell proof for increasing
targets within the budget, its independent re-check, a sampled soundness check with the
TRUE closed loop (planar.rhs under cascade.control; 100,000 states, half on the boundary),
and optionally the Monte-Carlo probes beyond the set for the conservatism per axis.

    python analysis/bench/bench_roa_shell.py examples/fail-mass-error.yaml [--budget 180] [--workers 2] [--probe]

Prints the certified box fraction (t such that t x the 0.1 box lies in the certified set),
the per-axis extents (each axis alone, and the projection of the set), each axis segment (its
axis, extent, pieces, steps, entry time, boxes) and the union's extents, the time of the search
and of the re-check, the TRUE loop's sampled check of each segment (100,000 states, half in its
outer 5 %: inside the set at 1.5 x the proof's entry time), and the conservatism (empirical extent
over the union's certified extent, and over the set alone's) with --probe. ``--load FILE`` of a
proof without segments searches them; ``--no-segments`` leaves them out.

Axis segments (:mod:`slung_ctrl.verify.segment`, issue 11's conservatism bar). Measured 2026-12-18
11:33-11:36 UTC on the quiet machine (load average 0.6-1.2), branch axisset,
``hummingbird-certified.yaml --start 0.1 --probe``: the set as before (0.500 x the 0.1 box, the same
levels and cells), then with the work left an axis segment on e_L: every state s e_L with
|s| <= 0.1027 rad (1.35 x the set's own 0.0761) enters the set within 0.073 s, proved by
validated integration of 44 pieces (1456 steps of 50 us, log-norm bound <= 16.5 1/s, tube radius
<= 0.039 in V's metric; 245,124 boxes over the search's passes, 4.1 s; the 1.2 x rung before it,
the 1.5 x one skipped: its re-check would exceed 100,000 boxes). Search 92.9 s in all (144.6
CPU-s; bar 180 s). Re-check (cells and the segment, 64,064 boxes) ok in 8.3 s wall, 16.1 CPU-s
(bar < 10 s; 5.9-6.2 s without the segment). Sampled: max (V-dot + 2 lambda V)/V = -0.747 on
100,000 states of the set; the TRUE loop from 100,000 states of the segment (half in its outer
5 %) is inside the set at 1.5 x the entry time, max V / level 0.777, tension >= 0.55 N. Level
+5 % and P 1 % rejected. Conservatism on the uncapped axes (probes' rays from the union's
extents): e_L 8 (it was 12; the true ratio is below 1.0 / 0.1027 = 9.7: the loop recovers along
e_L alone from 0.95 rad, not from 1.0), edot_L 6: bar <= 10 met. The same empirical extents over
the set alone's: e_L 10.8.
The gate (11:53-11:58 UTC, quiet): hummingbird-certified.yaml with its region raised to 0.033 (a
copy in /tmp) passes in full mode with the shell set (level 25.23, the LDI's P) and an e_L segment
to 0.0763 rad (the set alone 0.0509; 64 pieces, 1308 steps), search 37.1 s; the JSON's
``region.axis_sets`` lists it and ``monte_carlo.certified_axis_extent`` is the union's. Its
``--certificate-out`` proof (1.9 MB) re-checks with ``--certificate --certificate-only`` in 6.1 s
(618,392 cells and 83,712 segment boxes; the roa stage 7.7 s); with the segment's extent raised
1.5 x the given proof FAILS its re-check ("its axis segment on axis 2 ... fails the re-check"),
with 9 segments it is malformed ("axis_sets must be a list of at most 8 segments").
Why segments, not ellipsoids (measured the same morning on main's saved proof): one P_2 whose set
holds the 0.5 x box and +-0.105 rad on e_L has a sampled reach of 0.475 x (below the 0.5 x it must
prove); an axis ellipsoid nested around the set (inner level inside it) reaches 0.14 rad sampled
at best, and its shell's first layer alone (0.0749 -> 0.0822 rad) took 3.44 million proved cells
(the re-check would be ~30 s); thinner ones have no sampled decay at all (the load's swing needs
the whole energy ellipse).
- ``hummingbird-robust.yaml --start 0.05 --probe`` (11:36-11:40 UTC, load 0.6-1): the set as
  before (0.300 x), an e_L segment to 0.0551 rad (1.2 x the set's 0.0459; 26 pieces, 771 steps,
  entry by 0.039 s, 69,316 boxes, 1.4 s; the 1.35 x rung fails: a tube box there has no enclosure,
  A_2 or f straddling 0). Search 86.1 s (136.8 CPU-s), re-check 6.5 s (12.4 CPU-s, 20,046 segment
  boxes); sampled max -0.873; the true loop from 100,000 segment states inside the set at 1.5 x
  the entry time (max V / level 0.745). Conservatism e_L 16 (19.2 over the set alone), edot_x 24,
  edot_L 6: the robust example's bar is NOT met (e_L would need 1.6 x, edot_x 2.4 x; no segment is
  tried on edot_x, whose rays the certified example's probes cap).

Measured 2026-12-18 09:50 UTC on the QUIET machine (load average 1.4), the merged tree,
``hummingbird-certified.yaml --start 0.1 --samples 20000``: certified 0.500 x the 0.1 box with
the nested proof (the same proof as below: same levels and cells, the budget being work); search
85.8 s (bar 180 s met); re-check ok in 5.4 s wall, 10.7 CPU-s, 107,772 cells per CPU-second (bar
< 10 s met); level +5 % and P 1 % rejected; sampled max (V-dot + 2 lambda V)/V = -0.816.

With nested proofs (:func:`slung_ctrl.verify.shell.certify_region`: the first proof with the
LDI's P gets 40 % of the budget's work, then a P_2 shaped on samples of the true loop is proved
on a shell that starts inside a first proof's set). Measured 2026-12-18 09:11-09:22 UTC, main
8031fd5 + branch nested, on the shared machine (load average 3-7 from two helpers' benchmarks:
the wall times below are inflated; the levels are not, the budget being work), ``--start 0.1
--probe`` (``--start 0.05`` for the robust file):

- hummingbird-certified.yaml: certified 0.500 x the 0.1 box (bar 0.5 x met; the LDI's P alone
  stops at 0.35 x, sampled reach 0.569; P_2's sampled reach 0.745). The nested shell 0.0887 <=
  V_2 <= 0.768 (1,034,477 cells proved) inside the first proof at 0.200 x (121,921 cells).
  Search 194 s wall at load 4-7, 151.5 CPU-s. Re-check ok, 12.3 CPU-s (15.2 s wall at load 5).
  100,000 sampled states max (V-dot + 2 lambda V)/V = -0.747, taut; level +5 % and P 1 %
  rejected. Conservatism on the uncapped axes: e_L 12, edot_L 6 (bar <= 10 NOT met on e_L: the
  probe's 12 x ray along e_L, 0.91 rad, converges; a P_2 whose set reaches 1.6 x the box along
  e_L alone had a sampled reach of 0.03 x, so no ellipsoid that holds the half box reaches
  much further along the load's swing).
- hummingbird-robust.yaml: certified 0.300 x (bar 0.15 x met, goal 0.3 x met; 0.20 x with the
  LDI's P alone). Nested shell 865,124 cells inside the first proof at 0.125 x (68,071 cells).
  Search 152 s wall (120 CPU-s); re-check 4.8 s wall, 9.5 CPU-s; sampled max -0.873; level
  +5 % and P 1 % rejected; conservatism e_L 16, edot_x 24, edot_L 6.
- The nested proof's cells depend on the target P_2 is shaped for (a multiple NEST_STRETCH of
  the first proof's best factor, here 0.57 x): measured 1.04, 1.13, 1.69, 1.83 million cells for
  targets 0.57, 0.55, 0.53, 0.6 x (the re-check's cost), all proving 0.5 x.

Measured 2026-12-18 07:23-07:29 UTC on the QUIET machine (load average below 1), main df8aaaa
(midpoint-radius jets, the reflection, the work budget), ``hummingbird-certified.yaml --start
0.1 --probe``: certified 0.350 x the 0.1 box (level 27.82; 820,324 cells proved, 1,049,849
splits), search 92.0 s (148.0 CPU-s: it stops when the next target, 0.4 x, reaches the
1,000,000 active-cell limit of a round); re-check ok in 6.3 s wall (11.3 CPU-s, 72,531 cells per
CPU-second: bar < 10 s met); 100,000 sampled states max (V-dot + 2 lambda V)/V = -0.6215, taut;
level +5 % and P 1 % rejected; conservatism e_L 16, edot_L 8 (the others capped by the probes).

Measured 2026-12-18 06:33-06:57 UTC on the SHARED 2-core machine (load average 6-11 from the
other helpers' jobs: the search got 39-98 CPU-s of its wall budget, an eighth to a quarter of
two idle cores, so the wall times below are not the code's), budget 180 s, 2 workers, after
the cell evaluation was made 2x faster and the x-reflection halved the cells
(:func:`slung_ctrl.verify.shell.mirror_matrix`; the search and re-check times are now also
printed in CPU seconds, which the other jobs do not inflate):

- hummingbird-certified.yaml ``--start 0.35 --probe``: shell 0.35 (level 27.82, 820,324 cells,
  half of the quiet-machine run's 1,639,172 before these changes; search 182 s wall = 39.1 CPU-s).
  Re-check 34.3 s wall at load 9 = 14.3 CPU-s, i.e. 7.2 s on two idle cores (an estimate from the
  CPU time; the quiet-machine run before measured 18.7 s). Sampled max -0.6215; level +5 % and
  P 1 % rejected; conservatism e_L 16, edot_L 8 (the same set as before, the others capped).
- ``--start 0.1 --probe``: 0.30 (407,344 cells; 811,858 without the reflection) in 48.2 CPU-s;
  the 0.35 target did not finish in the starved budget. Re-check 5.8 CPU-s.
- ``--start 0.4 --budget 500``: 0.4 reaches the search's cell limit (1,000,000 active cells in a
  round) after 98 CPU-s, with nothing certified: one tree cannot reach 0.4 with this P (its
  sampled reach is 0.569), whatever the budget.
- Cells per CPU-second of :func:`slung_ctrl.verify.shell.cell_bounds` on a fixed set of 40,960
  cells of a 0.2 x proof (``time.process_time``, one process, back-to-back pairs at load 3-9):
  41-54k before (44da214), 91-106k after, 2.0-2.2x; the bounds agree to 2e-9 relative and the
  same cells are proved. The gains:
  midpoint-radius gradients with the exact hull of each product (fewer array passes), the
  gradient index first and the Jacobian in (col, row, cell) layout (numpy's inner loops over the
  cells), and no (4096, 8) x (8, 8) product handed to OpenBLAS's threads (which cost 10-50x the
  product on a loaded machine).

History. Measured 2026-12-18 04:00-04:20 UTC on the shared 2-core machine (load average 4-5 from other jobs,
so well under 2 cores), budget 180 s, 2 workers (``python analysis/bench/bench_roa_shell.py FILE
--probe ...``), with the joint cell bound (:func:`slung_ctrl.verify.shell._joint_form`):

- hummingbird-certified.yaml (synthesised mass-weighted gains), ``--start 0.1``: LDI 0.066 of the
  0.1 box; shell 0.30 (level 20.4, 811,858 cells, search 181 s, re-check 34.6 s); it was 0.125
  (282,490 cells, re-check 33.3 s) before the joint bound. Sampled max (V-dot + 2 lambda V)/V
  over 100,000 states: -0.632. Conservatism on the uncapped axes: e_L 16, edot_L 8 (the others
  capped by the probes). The sampled reach of the LDI's P is 0.57, which bounds any proof with it.
- hummingbird-robust.yaml, ``--start 0.05``: LDI 0.039; shell 0.20 (level 26.8, 525,006 cells,
  search 181 s, re-check 17.7 s; 0.10 before); sampled max -0.609; conservatism e_L 24, edot_x 24,
  edot_L 12. The sampled reach of its P is 0.33.
- the old certified gains (fail-mass-error.yaml), ``--ldi-rate 0.07 --start 0.35``: LDI 0.029;
  shell 0.60 (level 425, 263,968 cells, search 181 s, re-check 7.3 s; 0.40 with 337,102 cells and
  a 31.9 s re-check before); sampled max -0.128; conservatism e_L 8, edot_L 3. These gains fail
  the offset gate (issue 12), so they are not the example's.
- Every file: the level 5 % higher and P perturbed by 1 % are rejected by the re-check (the
  samples say both are still true there, so the bar asks nothing more of them).
- The re-check's cost is its cell count: 43-55k cells per CPU-second of one process (measured
  with ``time.process_time`` on 40,960 cells of a proof). The 0.1 x proof of
  hummingbird-certified.yaml has 44,168 cells and re-checks in 4.0 s at load 4 (163,890 cells and
  11.3 s before). The 0.30 x proof's 812k cells are 15-19 CPU-s by that rate, so about 8-10 s on
  two idle cores: an estimate, not measured (the machine was never idle); 35 s measured here.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from slung_ctrl import config, references
from slung_ctrl.control import cascade
from slung_ctrl.models import planar
from slung_ctrl.params import Region
from slung_ctrl.verify import montecarlo, roa, shell

REGION = Region(load_position=0.1, load_velocity=0.1, load_angle=0.1, quad_angle=0.1)
FACTORS = (0.05, 0.07, 0.1, 0.125, 0.15, 0.175, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6, 0.7, 0.85, 1.0)


def true_margin(P, level, rate, cfg, n, rng):
    """max of (V-dot + 2 rate V) / V over n states of {V <= level}, half on the boundary."""
    Pn = P / level
    E = np.concatenate([montecarlo.sample_ellipsoid(Pn, n - n // 2, rng),
                        montecarlo.sample_ellipsoid(Pn, n // 2, rng, boundary=True)])
    ff = cascade.nominal(references.hover(), np.array([0.0]), cfg.vehicle).take(0)
    u, _ = cascade.control(E, ff, cfg.gains, cfg.vehicle, split=cfg.split)
    Ed = planar.rhs(E, u, cfg.vehicle)
    V = np.einsum("ki,ij,kj->k", E, P, E)
    W = 2 * np.einsum("ki,ij,kj->k", E, P, Ed) + 2 * rate * V
    return float(np.max(W / V)), bool(np.all(planar.tension(E, u, cfg.vehicle) > 0))


def segment_entry(seg, P, level, cfg, n, rng, dt=5e-4):
    """The TRUE loop (planar.rhs under cascade.control, RK4 with ``dt``) from n states of an axis
    segment (half uniform on its integrated part, half in its outer 5 %, random signs) up to 1.5 x
    the proof's entry time: max V(x(T)) / level (< 1: all inside the set) and min tension."""
    a, s0 = seg.extent, seg.start
    mag = np.concatenate([rng.uniform(s0, a, n - n // 2), rng.uniform(0.95 * a, a, n // 2)])
    E = np.zeros((n, 8))
    E[:, seg.axis] = mag * rng.choice([-1.0, 1.0], n)
    ff = cascade.nominal(references.hover(), np.array([0.0]), cfg.vehicle).take(0)

    def f(X):
        u, _ = cascade.control(X, ff, cfg.gains, cfg.vehicle, split=cfg.split)
        return planar.rhs(X, u, cfg.vehicle), float(np.min(planar.tension(X, u, cfg.vehicle)))

    T = 1.5 * max(seg.margins.get("entry_time", 0.0), seg.step)
    tmin = np.inf
    for _ in range(int(np.ceil(T / dt))):
        k1, t1 = f(E)
        k2, _ = f(E + 0.5 * dt * k1)
        k3, _ = f(E + 0.5 * dt * k2)
        k4, _ = f(E + dt * k3)
        E = E + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        tmin = min(tmin, t1)
    V = np.einsum("ki,ij,kj->k", E, P, E) / level
    return float(V.max()), tmin, T


def cpu_seconds() -> float:
    """CPU time of this process and of its finished children (the cell workers) [s]: unlike the
    wall clock, it does not grow with other jobs on a shared machine."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("gains")
    ap.add_argument("--budget", type=float, default=180.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--probe", action="store_true")
    ap.add_argument("--start", type=float, default=0.0, help="smallest target factor of the 0.1 box tried")
    ap.add_argument("--save", default=None, help="write the proof (ShellCertificate.to_dict) to this JSON file")
    ap.add_argument("--load", default=None, help="re-check a proof saved with --save instead of searching")
    ap.add_argument("--no-nest", action="store_true", help="the LDI's P only (no nested proof with a P of its own)")
    ap.add_argument("--no-segments", action="store_true", help="no axis segments (the set alone)")
    ap.add_argument("--ldi-rate", type=float, default=None,
                    help="rate of the LDI certificate that supplies P and the inner set (default: the required "
                         "decay rate); a higher one leaves V a larger linear decay margin on the shell")
    args = ap.parse_args(argv)
    cfg = config.load(args.gains)
    lim = dict(split=cfg.split, thrust_max=cfg.thrust_max, thrust_min=cfg.thrust_min, moment_max=cfg.moment_max)
    t0 = time.perf_counter()
    rate = cfg.requirements.decay_rate
    ldi = roa.certify_hover(cfg.vehicle, cfg.gains, REGION, args.ldi_rate or rate, rate_steps=0, **lim)
    t_ldi = time.perf_counter() - t0
    vert = roa.region_vertices(REGION)
    print(f"{cfg.name}: LDI {ldi.status}, box fraction {ldi.region_factor:.4f} of the 0.1 box, {t_ldi:.1f} s")
    if not ldi.certified:
        return {"ldi": ldi}
    c0 = cpu_seconds()
    if args.load:
        with open(args.load) as fh:
            cert = shell.ShellCertificate.from_dict(json.load(fh))
        if cert.certified and not cert.axis_sets and not args.no_segments:
            import dataclasses

            from slung_ctrl.verify import segment

            t_seg = time.perf_counter()
            segs = segment.certify_segments(cert, segment.SEGMENT_AXES, cfg.vehicle, cfg.gains,
                                            workers=args.workers, **lim)
            cert = dataclasses.replace(cert, axis_sets=segs)
            print(f"  (loaded proof without axis segments: searched them, {time.perf_counter() - t_seg:.1f} s)")
    else:
        cert = shell.certify_region(ldi, REGION, rate, cfg.vehicle, cfg.gains, budget=args.budget,
                                    workers=args.workers, factors=[f for f in FACTORS if f >= args.start],
                                    nest=not args.no_nest, segment_axes=() if args.no_segments else None, **lim)
    if args.save:
        with open(args.save, "w") as fh:
            json.dump(cert.to_dict(), fh)
    search_cpu = cpu_seconds() - c0
    print(f"shell: {cert.status}, level {cert.level:.4g} (inner {cert.inner_level:.4g}), "
          f"search {cert.proof_time:.1f} s ({search_cpu:.1f} CPU-s), cells {cert.cells}, "
          f"reflection {'used' if 'mirror_axis' in cert.margins else 'not used'}")
    if cert.inner_cert is not None:
        ic = cert.inner_cert
        print(f"  nested: inner set V <= {cert.inner_level:.4g} inside the first proof's set (LDI's P, level "
              f"{ic.level:.4g}, {ic.region_factor(vert):.3f} x the 0.1 box, {ic.cells.get('proved', 0)} cells)")
    print(f"  {cert.detail}")
    out = {"ldi": ldi, "shell": cert}
    if not cert.certified:
        return out
    frac = cert.region_factor(vert)
    samp = shell.sampled_factor(cert.P, vert, cert.rate, cfg.vehicle, cfg.gains, split=cfg.split,
                                thrust_max=cfg.thrust_max)
    print(f"  sampled reach of this P (optimistic, rays of the true closed loop): {samp:.3f} of the 0.1 box")
    print(f"  certified box fraction: {frac:.4f} of the 0.1 box ({frac / ldi.region_factor:.1f}x the LDI's)")
    names = roa.STATE_NAMES
    print("  axis extent (alone): " + ", ".join(f"{n} {v:.4g}" for n, v in zip(names, cert.axis_extent())))
    for a in cert.axis_sets:
        print(f"  axis set: segment on {names[a.axis]}, |e| <= {a.extent:.4g} (the set alone {cert.axis_extent()[a.axis]:.4g}), "
              f"{2 * a.pieces} pieces, {len(a.tube)} steps of {a.step:g} s, entry by {a.margins['entry_time']:.3g} s, "
              f"log-norm bound <= {a.margins['mu_max']:.3g} 1/s, tube <= {a.margins['eps_max']:.3g}, "
              f"{a.margins['boxes']:.0f} boxes, {a.proof_time:.1f} s")
    if cert.axis_sets:
        print("  union axis extent:   " + ", ".join(f"{n} {v:.4g}" for n, v in zip(names, cert.union_axis_extent())))
    print("  projection extent:   " + ", ".join(f"{n} {v:.4g}" for n, v in zip(names, cert.projection_extent())))
    c0 = cpu_seconds()
    chk = shell.recheck(cert, cfg.vehicle, cfg.gains, workers=args.workers, **lim)
    chk_cpu = cpu_seconds() - c0
    print(f"  re-check: ok={chk['ok']} {chk.get('why', '')} in {chk.get('time', float('nan')):.1f} s "
          f"({chk.get('segment_boxes', 0)} segment boxes), "
          f"{chk_cpu:.1f} CPU-s ({chk_cpu / args.workers:.1f} s on {args.workers} idle cores), "
          f"{chk.get('cells', 0) / max(chk_cpu, 1e-9):.0f} cells per CPU-second")
    rng = np.random.default_rng(0)
    worst, taut = true_margin(cert.P, cert.level, cert.rate, cfg, args.samples, rng)
    print(f"  sampled (true loop, {args.samples} states): max (V-dot + 2 rate V)/V = {worst:.4g}  taut: {taut}")
    seg_worst = []
    for a in cert.axis_sets:
        vmax, tmin, T = segment_entry(a, cert.P, cert.level, cfg, args.samples, rng)
        seg_worst.append(vmax)
        print(f"  sampled axis set {names[a.axis]} (true loop, {args.samples} states, half in its outer 5 %): after {T:.3g} s "
              f"max V / level = {vmax:.4g} (< 1: inside the set), min tension {tmin:.3g} N")
    hi_worst, _ = true_margin(cert.P, 1.05 * cert.level, cert.rate, cfg, args.samples, rng)
    hi_chk = shell.recheck(cert, cfg.vehicle, cfg.gains, level=1.05 * cert.level, **lim)
    print(f"  level +5 %: re-check ok={hi_chk['ok']} ({hi_chk['why']}); sampled max {hi_worst:.4g}")
    bad = cert.P * (1 + 0.01 * rng.standard_normal((8, 8)))
    bad = 0.5 * (bad + bad.T)
    bad_worst, _ = true_margin(bad, cert.level, cert.rate, cfg, args.samples, rng)
    bad_chk = shell.recheck(cert, cfg.vehicle, cfg.gains, P=bad, workers=args.workers, **lim)
    print(f"  P perturbed 1 %: re-check ok={bad_chk['ok']} ({bad_chk['why']}); sampled max {bad_worst:.4g}")
    out.update(fraction=frac, recheck=chk, sampled_worst=worst, search_cpu=search_cpu, recheck_cpu=chk_cpu,
               segment_worst=seg_worst)
    cons_max = None
    if args.probe:
        from slung_ctrl.verify import checks

        # the union's extents start the rays (checks.ShellRegion, as the gate); the shells scale the set
        rc = checks.ShellRegion(shell=cert, ldi=ldi, region_factor=float(frac), recheck=chk, detail="")
        pr = montecarlo.probe_beyond(rc, checks.build_closed_loop(cfg), horizon=15.0, seed=0, shell_samples=100)
        print("  conservatism (empirical / certified axis extent of the union; * = capped by the probes): " + ", ".join(
            f"{n} {pr['conservatism'][n]:.3g}{'*' if pr['empirical_extent_capped'][n] else ''}" for n in names))
        if cert.axis_sets:
            emp = np.array([pr["empirical_axis_extent"][n] for n in names])
            print("  the same empirical extents over the set alone's: " + ", ".join(
                f"{n} {v:.3g}" for n, v in zip(names, emp / cert.axis_extent())))
        unc = [pr["conservatism"][n] for n in names if not pr["empirical_extent_capped"][n]]
        cons_max = max(unc) if unc else None
        out["probe"] = pr
    # every bar of issue 11, one line each
    print("bars (issue 11):")
    print(f"  certified box: {frac:.3f} x the 0.1 box (bar 0.5 x for the certified example, 0.15 x for the robust one; "
          f"goals 1.0 x / 0.3 x)")
    print(f"  conservatism on the uncapped axes: max {'not probed' if cons_max is None else f'{cons_max:.3g}'} (bar <= 10, goal <= 3)")
    print(f"  soundness: {args.samples} sampled states, max (V-dot + 2 lambda V)/V = {worst:.4g} (bar < 0): "
          f"{'met' if worst < 0 and taut else 'NOT met'}")
    for a, v in zip(cert.axis_sets, seg_worst):
        print(f"  soundness of the axis set on {names[a.axis]}: {args.samples} sampled states, max V / level at 1.5 x its "
              f"entry time = {v:.4g} (bar < 1): {'met' if v < 1 else 'NOT met'}")
    print(f"  wrong claims rejected where the samples say false: level +5 % "
          f"{'rejected' if not hi_chk['ok'] else 'accepted'} (sampled {'false' if hi_worst >= 0 else 'true'}), "
          f"P 1 % {'rejected' if not bad_chk['ok'] else 'accepted'} (sampled {'false' if bad_worst >= 0 else 'true'})")
    print(f"  search {cert.proof_time:.1f} s (budget {args.budget:g} s, bar 180 s); re-check {chk.get('time', float('nan')):.1f} s, "
          f"{chk_cpu:.1f} CPU-s = {chk_cpu / args.workers:.1f} s on {args.workers} idle cores (bar < 10 s)")
    return out


if __name__ == "__main__":
    main()
