"""Benchmark: the full ``slung-verify`` run of an example, numpy kernel against the fast path.

Runs the CLI (``--timings --no-progress``) in fresh subprocesses, round robin so that load on
a shared machine falls on every variant alike, and prints the medians of the CPU time (user +
system, the steadier figure on a shared machine) and wall time of the whole process and the
wall time of each stage (reference, linear, conditions, roa, monte_carlo), then their ratios:

* ``numpy``: this tree with ``SLUNG_CTRL_KERNEL=numpy`` (the reference kernel; the rest of
  the code as the fast path);
* ``fast``: this tree with the defaults (the compiled kernel where it applies, numba threads);
* ``main`` (with ``--main DIR``): the code in DIR (e.g. a checkout of main) with its defaults,
  for "x times faster than today" in the same session.

Bar (issue 13): the full run of examples/hummingbird-certified.yaml >= 3x faster than today's
main in the same run; goal < 5 s on 2 cores with 10,000 Monte-Carlo samples (``--samples
10000`` runs a copy of the file with that many).

    python analysis/bench/bench_full_run.py [FILE] [--repeats 3] [--main /work/main] [--samples N]
        [--variants numpy,fast,main]

Measured 2026-12-18 12:12-12:14 UTC (load average median 1.43 during the runs, max 1.71), main
07e3ceb (the compiled event path takes the cable gap from the slack step, a hover's feedforward
is one record whose stage constants are kept, and the slack runs' step is one compiled call
when none of them re-tensions), against 4d307b3, ``--repeats 5 --variants fast,main --main
BASELINE``, medians: process wall 4.02 s against 13.47 s, **3.35x (bar 3x met)**; the run's own
total 3.75 s against 12.82 s (3.42x); CPU 7.63 s against 13.74 s; monte_carlo 1.40 / 8.63 s
(6.17x), roa 1.83 / 2.24, linear 1.61 (forked child), conditions 0.41, concurrent (wait) 0.39.
The probes beyond the set, the Monte Carlo's longer thread, took 2.0 s and now 1.75 s beside
the inside check's 1.4 s (the two threads timed in one process); the JSON is
the same bits (compared without the timings for the certified, robust and mass-weighted
examples against the tree before). A lower priority for the forked linear child (os.nice 4 or
10, so that the region certificate gets a core of its own) measured no better at load 2: the
child then ends last. Goal (< 5 s with 10,000 samples): 11.6 s at load 2.4, not met.

Measured 2026-12-18 10:12 UTC on the QUIET machine (load average median 1.31 during the runs),
with the probes beyond the set in a second thread beside the inside check (nogil kernel entry
points), against 4d307b3, ``--repeats 5 --variants fast,main --main BASELINE``, medians: process
wall 4.32 s against 12.66 s, 2.93x (the run's own total 4.07 s against 12.07 s, 2.97x; bar 3x
NOT met, by 0.1 s); CPU 7.73 s against 12.91 s; monte_carlo 1.91 / 8.14 s (4.27x), roa 1.71 /
2.09, linear 1.53 (forked child), concurrent (wait) 0.37. The JSON is the same bits (compared
without the timings against the tree before: equal). Setting numba's thread count to 1 in the
probes' thread (3 threads on 2 cores, not 4) measured no better (4.40-4.47 s) and was dropped.

Measured 2026-12-18 09:48-09:50 UTC on the QUIET machine (load average median 1.54 during the
runs), the merged tree (the kernel3, fullrun and nested branches) against the issue's baseline
4d307b3, ``--repeats 5 --variants fast,main --main BASELINE``, medians: process wall 5.00 s
against 12.63 s, 2.53x (bar 3x NOT met; df8aaaa was 2.34x); CPU 7.77 s against 12.86 s;
stages (fast / baseline): linear 1.49 / 1.49 (forked child), conditions 0.33 / 0.22, roa 1.72 /
2.14, concurrent (wait) 0.28, monte_carlo 2.59 / 8.10 (3.12x). The Monte Carlo is what is left:
profiled in one process (SLUNG_CTRL_FORK=0), 4.0 s of it are the probes beyond the set 2.3 s and
the inside check 1.7 s, of which the compiled spans are 1.0 s and the rest the Python event path
of the runs that go slack (advance, the feed-forward, event location).

Measured 2026-12-18 09:27 UTC, branch fullrun at 31b3142 (the Monte Carlo in a forked child
that loads the compiled kernel while the region is certified; the LDI's SDP solved without
cvxpy from its stored compiled problem, verify/conic_replay.py; the box grid pruned, 23 SDPs
instead of 28), on the SHARED machine (2 cores, load average median 5.43, max 5.67: another
session's test suite), ``--repeats 5 --variants fast,main --main BASELINE`` (4d307b3), medians:
process wall 11.11 s against 19.52 s (1.76x; bar 3x NOT met at this load), CPU 7.27 s against
12.92 s (1.78x); monte_carlo 3.90 / 12.48 s. Earlier runs of the branch the same morning: load
median 3.45, wall 7.35 / 13.26 s (1.81x), CPU 7.23 / 12.78 s; load 3.80, 11.56 / 20.06 s
(1.73x), CPU 7.42 / 13.19 s. Against main 8031fd5 (``--main`` a ``git archive`` of it,
``--repeats 3``, load 4.41): wall 11.37 / 11.94 s (1.05x), CPU 7.46 / 7.78 s (1.04x). At these
loads the wall time follows the CPU time: the kernel shares the CPU between sessions
(``/proc/sys/kernel/sched_autogroup_enabled`` = 1), so a run's forked children split one
session's share instead of using the second core, and only less CPU makes a run faster. The
CPU of a run: the run's own process ~1.7 s (start-up and imports ~0.4, the region certificate
~1.2: 23 Clarabel solves ~1.0 s), the linear child ~2 s (python-control's and cvxpy's imports
~1.5 s), the Monte-Carlo child ~3.5 s (the kernel ~2.9 s on one 1024-run block at a time,
numba's start-up ~0.6 s). On a quieter machine (one run at a load average of 2.4) the stages
overlapped as intended: roa 1.84 s, then the Monte Carlo 1.90 s after it, total 4.26 s; the
quiet 3x (<= 4.3 s of process wall) needs a quiet measurement to confirm.

Measured 2026-12-18 07:30 UTC on the QUIET machine (2 cores, load average median 0.93 during
the runs), main df8aaaa against the issue's baseline 4d307b3 (``git archive 4d307b3`` into a
folder, its own example file), ``--repeats 5 --variants fast,main --main BASELINE``, medians:
process wall 5.55 s against 12.97 s (2.34x; bar 3x NOT met), CPU 7.99 s against 13.21 s;
stages (fast / baseline): linear 1.05 / 1.45 s (in the forked child, overlapping roa),
conditions 0.23 / 0.23, roa 1.84 / 2.17, concurrent (wait) 0.50 / -, monte_carlo 2.57 / 8.34
(3.25x). What is left on the critical path: start-up and the cvxpy import (~1 s), the region
certificate's 28 Clarabel solves (~1.3 s of its 1.84 s), numba's start-up (~0.45 s) and the
Monte Carlo's own work (~1.7 s on two threads).

Measured 2026-12-18, shared machine (2 cores; other sessions running, load average 4.7-5.3
during the runs), ``--repeats 3 --variants fast,main --main /work/main`` (main = 44da214), after
the compiled time loop and event path (kernel_span): monte_carlo 4.62 s -> 3.94 s (1.17x),
total 9.33 s -> 8.97 s (1.04x), process CPU 10.16 s -> 9.26 s (1.10x). An earlier run at a
load average of 5.2-5.8 gave monte_carlo 6.49 s -> 6.06 s: at such loads the wall times
measure the other sessions more than this code. The issue's 3x on the whole run is not met:
linear and roa (2.0 s and 2.6 s here) are untouched by the kernel, and the Monte Carlo keeps
the numba start-up (~0.45 s per process) and the kernel's own arithmetic (~1.3 CPU-s for the
2000 x 10,000 steps inside the set).
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[2]
_RUN = "import sys; from slung_ctrl.cli import main; sys.exit(main(sys.argv[1:]))"
_LINE = re.compile(r"^\s+([a-z_ ()]+?)\s+([0-9.eE+-]+)\s*$")


def run_once(tree: Path, cfg: Path, env_extra: dict) -> dict:
    """Wall time of one CLI process and its ``--timings`` lines (s)."""
    env = dict(os.environ, PYTHONPATH=str(tree), **env_extra)
    t = time.perf_counter()
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([sys.executable, "-c", _RUN, str(cfg), "--timings", "--no-progress"], cwd=tree,
                         env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (ru1.ru_utime + ru1.ru_stime) - (ru.ru_utime + ru.ru_stime)
    if out.returncode not in (0, 1, 3):
        raise RuntimeError(f"{tree}: exit {out.returncode}\n{out.stderr[-2000:]}")
    times = {"process (wall)": wall, "process (cpu)": cpu}
    on = False
    for line in out.stdout.splitlines():
        if line.startswith("timings [s]:"):
            on = True
            continue
        m = _LINE.match(line) if on else None
        if m:
            times[m.group(1)] = float(m.group(2))
        elif on:
            on = False
    verdict = next((ln for ln in out.stdout.splitlines() if ln.startswith("verdict:")), "?")
    return {"times": times, "verdict": verdict}


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("file", nargs="?", default=str(ROOT / "examples" / "hummingbird-certified.yaml"))
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--main", default=None, help="a tree with today's main, run with its defaults")
    p.add_argument("--samples", type=int, default=None, help="Monte-Carlo samples (a copy of the file)")
    p.add_argument("--variants", default=None, help="comma-separated subset of numpy,fast,main")
    p.add_argument("--no-warm", action="store_true", help="skip the warm-up run of each variant")
    args = p.parse_args(argv)
    cfg = Path(args.file).resolve()
    tmp = None
    if args.samples is not None:
        doc = yaml.safe_load(cfg.read_text())
        doc.setdefault("simulation", {})["samples"] = int(args.samples)
        tmp = tempfile.TemporaryDirectory()
        cfg = Path(tmp.name) / cfg.name
        cfg.write_text(yaml.safe_dump(doc, sort_keys=False))
    variants = {"numpy": (ROOT, {"SLUNG_CTRL_KERNEL": "numpy"}), "fast": (ROOT, {})}
    if args.main:
        variants["main"] = (Path(args.main).resolve(), {})
    if args.variants:
        variants = {k: v for k, v in variants.items() if k in args.variants.split(",")}
    print(f"{cfg.name}{'' if args.samples is None else f' with {args.samples} samples'}: {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.2f} at the start, medians of {args.repeats} (round robin)")
    for name, (tree, env) in ({} if args.no_warm else variants).items():   # warm: numba's on-disk cache
        run_once(tree, cfg, env)
    res = {k: [] for k in variants}
    loads = []
    for _ in range(args.repeats):
        for name, (tree, env) in variants.items():
            res[name].append(run_once(tree, cfg, env))
            loads.append(os.getloadavg()[0])
    stages = []
    for rs in res.values():
        for r in rs:
            stages += [s for s in r["times"] if s not in stages]
    med = {k: {s: float(np.median([r["times"].get(s, np.nan) for r in rs])) for s in stages} for k, rs in res.items()}
    w = max(len(s) for s in stages)
    print(f"  {'[s]':<{w}} " + " ".join(f"{k:>9}" for k in variants))
    for s in stages:
        print(f"  {s:<{w}} " + " ".join(f"{med[k][s]:9.3f}" for k in variants))
    for k, rs in res.items():
        print(f"  {k}: {rs[-1]['verdict']}")
    base = "main" if "main" in variants else "numpy"
    if "fast" in variants and base in variants:
        for s in ("process (cpu)", "process (wall)", "total (wall)", "monte_carlo"):
            if s in stages:
                print(f"  ratio {base} / fast, {s}: {med[base][s] / med['fast'][s]:5.2f}x"
                      + (" (bar >= 3x vs main)" if base == "main" and s == "total (wall)" else ""))
    if base == "main" and "numpy" in variants:
        print(f"  ratio numpy / fast, total (wall): {med['numpy']['total (wall)'] / med['fast']['total (wall)']:5.2f}x")
    print(f"  load average during the runs: median {np.median(loads):.2f}, max {max(loads):.2f}")
    if tmp is not None:
        tmp.cleanup()
    return {"medians": med, "runs": res}


if __name__ == "__main__":
    main()
