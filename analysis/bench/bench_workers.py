"""Benchmark: ``slung-verify`` on 8 gain files, serially and with ``--workers 2`` (a Dask LocalCluster).

Target (issue #13, not a test): ``--workers 2`` on a ``LocalCluster`` of 2 processes at least
1.6x faster than the serial run, in the same run, with byte-identical JSON.

Setup: 8 gain files, copies of the three passing examples (hummingbird-certified,
-mass-weighted, -robust) with Monte-Carlo seeds 0, 1, 2 (the eighth file is the certified set
at seed 3), written to a temporary folder. Each mode runs ``slung-verify FOLDER --json OUT
[--quick]`` in a fresh Python process (so both pay the same imports; the cluster run also
pays the start of its cluster and its workers' imports), serially then with ``--workers 2``,
``--repeats`` times each, alternating (and alternating which goes first); the median wall
times, their ratio, the JSON check, the load average, the CPU time of each run (with its
workers') and the cores it got are printed, and, before each pair, what a second busy process
gains on the machine (:func:`capacity`: 2.0 on an idle machine; the ceiling of any 2-worker
speedup at that moment). The machine's other load spoils the ratio: compare runs at the same
load, and read the ratio against that capacity.

    python analysis/bench/bench_workers.py [--mode full|quick|both] [--repeats 1] [--workers 2] [--files 8]

Measured 2026-12-18 12:15-12:16 UTC (load average 1.15 before), main 07e3ceb (the compiled
event path), ``--mode full --repeats 2``: serial 28.4 s, ``--workers 2`` 24.4 s, ratio 1.16x
both times (bar >= 1.6x: NOT met); JSON byte-identical; CPU serial 54.1 s (1.91 cores),
cluster 46.1 s (1.89 cores); two busy processes got 2.00x the CPU of one just before. The
serial run keeps 1.91 of the 2 cores busy, so a 2-process cluster can only gain by doing less
work (46.1 against 54.1 CPU-s: each file's forked children re-import python-control and
numba in the serial run, once per worker in the cluster): about 2 / 1.91 x 54.1 / 46.1 = 1.23x
at most here. A third arm the same minute (12:29, the same 8 files, one run each): serial with
``SLUNG_CTRL_FORK=0 NUMBA_NUM_THREADS=1`` (no forked children, one numba thread) 30.0 s, 40.9
CPU-s, still 1.36 cores (the probes' thread beside the inside check); default serial 31.0 s
(58.7 CPU-s, 1.90 cores); ``--workers 2`` 26.6 s (49.5 CPU-s, 1.86 cores): 1.13x and 1.16x, the
JSON the same bytes in all three. The cluster spends ~9 CPU-s more than the fork-free serial run
(each worker imports python-control, cvxpy and numba's cache once, and the scheduler, nannies
and workers start), so even a serial run on one core would leave it ~1.4x at best here.

Measured 2026-12-18 10:21 UTC on the QUIET machine (load average 1.2 before), main 2527e70 (the
probes beyond the set in a second thread as well), ``--mode full --repeats 1``: serial 32.0 s,
``--workers 2`` 26.4 s, ratio 1.21x (bar >= 1.6x: NOT met); JSON byte-identical; CPU serial
56.6 s (1.77 cores), cluster 50.4 s (1.91 cores). Every gain inside one run (the forked
children, the probes' thread) is a gain of the serial run too, and takes from this ratio.

Measured 2026-12-18 09:52 UTC on the QUIET machine (load average 1.5 before), the merged tree
(Monte Carlo in its own forked child, the faster kernel), ``--mode full --repeats 1``: serial
37.1 s, ``--workers 2`` 25.7 s, ratio 1.45x (bar >= 1.6x: NOT met); JSON byte-identical; CPU
serial 56.8 s (1.53 cores), cluster 49.0 s (1.91 cores); two busy processes got 1.99x the CPU of
one just before. The serial run keeps 1.53 cores busy on its own (forked linear and Monte-Carlo
children, numba's threads), so the cluster's gain is bounded by its better packing of the
files, not by a second core.

Measured 2026-12-18 07:32 UTC on the QUIET machine (load average 0.6 before), at main df8aaaa
(with the forked linear/conditions stages of full mode and the compiled time loop), ``--mode full
--repeats 1``: serial 33.8 s, ``--workers 2`` 26.3 s, ratio 1.29x (bar >= 1.6x: NOT met); JSON
byte-identical; CPU serial 52.6 s (1.56 cores), cluster 50.1 s (1.91 cores); two busy processes
got 2.00x the CPU of one just before. The serial run itself now keeps 1.56 cores busy (the
forked child overlaps linear and conditions with the region certificate, numba's two threads run
Monte Carlo), so a 2-worker cluster can gain at most 1.91 / 1.56 x (CPU ratio 52.6 / 50.1) ~
1.29x over it here: the measured ratio is that ceiling. The figures below are from the shared
machine earlier that day, before the fork.

Measured 2026-12-18, 2 cores shared with 4 other sessions (shared machine), ``--mode both
--repeats 3``, medians, load average 4.7-7.0 during the run: full: serial 89.7 s, ``--workers 2``
95.6 s, ratio 0.94x (per pair 1.01, 0.85, 1.04); CPU serial 59.9 s (0.63 cores), cluster 70.4 s
(0.75 cores). quick: serial 22.0 s, cluster 29.7 s, 0.74x; CPU 14.7 s and 20.0 s (0.67 cores
each). JSON byte-identical; a second busy process got 1.00-1.01x the CPU of one before every
pair, so no parallel speedup was to be had then: the bar (>= 1.6x) is NOT met on this machine.
Earlier the same day: 0.72x (full) before files were one per worker (a file waiting on its
sub-tasks let a second file into its worker process, sharing its interpreter lock), 1.22x after
(load ~5), 1.34x in the session before (#13).

Where the time goes (serial, full mode, the same 8 files at load ~3: 62 s): per file linear
0.03 s, conditions 0.24 s, roa 2.35 s (single-threaded: F ~ 2.6 s) and Monte Carlo 3.7-4.5 s
on 2 numba threads (M2), plus ~3 s of imports (python-control alone 1.6 s in the first file's
linear stage). One file with NUMBA_NUM_THREADS=1 vs 2 (load ~4): Monte Carlo 5.0 and 4.8 s vs
4.2 and 6.6 s, 8.7 CPU-s either way, so a worker's single-threaded Monte Carlo M1 ~ 4.5-5 s.
The cluster adds ~1.5-3.5 s of start-up and each worker's imports (~2.5 CPU-s: distributed,
cvxpy, python-control, the numba cache), in parallel. Ceiling with 2 free cores: serial
8 (F + M2) + 3 ~ 56 s against 4 (F + M1) + ~4 ~ 32-34 s, about 1.7x; were the serial run's
second Monte-Carlo thread worth its full 1.7x (a quiet machine, M2 ~ 2.7 s), 45 s against
32 s, about 1.4x. The files' data are small (a config 0.6 kB, a full report 22 kB pickled).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ("hummingbird-certified", "hummingbird-mass-weighted", "hummingbird-robust")
TARGET_RATIO = 1.6
CODE = "import sys; from slung_ctrl.cli import main; sys.exit(main(sys.argv[1:]))"


def write_files(folder: Path, n: int) -> list[Path]:
    """``n`` copies of the passing examples, each with its own name and Monte-Carlo seed."""
    out = []
    for i in range(n):
        name = EXAMPLES[i % len(EXAMPLES)]
        seed = i // len(EXAMPLES)
        text = (ROOT / "examples" / f"{name}.yaml").read_text()
        text = text.replace(f"name: {name}\n", f"name: {name}-seed{seed}\n", 1)
        text = text.replace("seed: 0}", f"seed: {seed}}}", 1)
        assert f"seed: {seed}}}" in text and f"-seed{seed}" in text, name
        p = folder / f"{i:02d}-{name}-seed{seed}.yaml"
        p.write_text(text)
        out.append(p)
    return out


def _children_cpu() -> float:
    """CPU seconds (user + system) of the finished child processes of this one (the CLI and, as
    its children, the cluster's worker processes)."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _spin(seconds: float, q) -> None:
    t0, c0 = time.perf_counter(), time.process_time()
    while time.perf_counter() - t0 < seconds:
        pass
    q.put(time.process_time() - c0)


def capacity(seconds: float = 1.5) -> float:
    """Cores that 2 busy processes got together, divided by what 1 got, each for ``seconds``:
    the most that 2 workers can gain on this machine now (2.0 on an idle one)."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    got = []
    for n in (1, 2):
        q = ctx.Queue()
        ps = [ctx.Process(target=_spin, args=(seconds, q)) for _ in range(n)]
        for p in ps:
            p.start()
        got.append(sum(q.get() for _ in ps))
        for p in ps:
            p.join()
    return got[1] / max(got[0], 1e-9)


def run_cli(folder: Path, out: Path, quick: bool, workers: int) -> tuple[float, int, float]:
    """Wall time [s], exit code and CPU time [s] (with the workers') of one ``slung-verify`` process."""
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    env.pop("DASK_SCHEDULER_ADDRESS", None)
    argv = [sys.executable, "-c", CODE, str(folder), "--json", str(out), "--no-progress"]
    argv += ["--quick"] if quick else []
    argv += ["--workers", str(workers)] if workers > 1 else []
    c0, t0 = _children_cpu(), time.perf_counter()
    done = subprocess.run(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
    if done.returncode not in (0, 1):
        raise SystemExit(f"slung-verify exited {done.returncode}: {done.stderr.strip()[-500:]}")
    return wall, done.returncode, cpu


def bench(mode: str, repeats: int, workers: int, n_files: int) -> dict:
    quick = mode == "quick"
    with tempfile.TemporaryDirectory(prefix="bench_workers_") as tmp:
        folder = Path(tmp) / "gains"
        folder.mkdir()
        write_files(folder, n_files)
        serial, cluster, cpu_s, cpu_c, caps, same = [], [], [], [], [], True
        load0 = os.getloadavg()
        for r in range(repeats):
            s_out, c_out = Path(tmp) / f"serial{r}.json", Path(tmp) / f"cluster{r}.json"
            caps.append(capacity())
            runs = [(s_out, 1), (c_out, workers)]
            got = {}
            for out, w in (runs if r % 2 == 0 else runs[::-1]):     # alternate which goes first
                got[w] = run_cli(folder, out, quick, w)
            (ts, code_s, cs), (tc, code_c, cc) = got[1], got[workers]
            serial.append(ts)
            cluster.append(tc)
            cpu_s.append(cs)
            cpu_c.append(cc)
            same &= s_out.read_bytes() == c_out.read_bytes() and code_s == code_c
        load1 = os.getloadavg()
    ts, tc = statistics.median(serial), statistics.median(cluster)
    return {"mode": mode, "files": n_files, "workers": workers, "serial_s": ts, "cluster_s": tc, "ratio": ts / tc,
            "ratios": [a / b for a, b in zip(serial, cluster)], "identical_json": same, "exit_code": code_s,
            "load_before": load0, "load_after": load1, "serial_all": serial, "cluster_all": cluster,
            "cores_serial": statistics.median(c / t for c, t in zip(cpu_s, serial)),
            "cores_cluster": statistics.median(c / t for c, t in zip(cpu_c, cluster)),
            "cpu_serial": statistics.median(cpu_s), "cpu_cluster": statistics.median(cpu_c),
            "capacity": statistics.median(caps)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mode", choices=("full", "quick", "both"), default="full")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--files", type=int, default=8)
    a = ap.parse_args(argv)
    modes = ("quick", "full") if a.mode == "both" else (a.mode,)
    ok = True
    for mode in modes:
        r = bench(mode, a.repeats, a.workers, a.files)
        lb, la = (" ".join(f"{x:.2f}" for x in r[k]) for k in ("load_before", "load_after"))
        print(f"{mode}: {r['files']} files, serial {r['serial_s']:.1f} s, --workers {r['workers']} "
              f"{r['cluster_s']:.1f} s: ratio {r['ratio']:.2f}x (bar >= {TARGET_RATIO}x: "
              f"{'met' if r['ratio'] >= TARGET_RATIO else 'NOT met'}); JSON byte-identical: {r['identical_json']}; "
              f"exit code {r['exit_code']}; load average before {lb}, after {la}; "
              f"all serial {[round(x, 1) for x in r['serial_all']]}, all cluster {[round(x, 1) for x in r['cluster_all']]}, "
              f"ratios {[round(x, 2) for x in r['ratios']]}; CPU serial {r['cpu_serial']:.1f} s "
              f"({r['cores_serial']:.2f} cores), cluster {r['cpu_cluster']:.1f} s ({r['cores_cluster']:.2f} cores); "
              f"2 busy processes got {r['capacity']:.2f}x the CPU of 1 just before")
        ok &= r["identical_json"]
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
