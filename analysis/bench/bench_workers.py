"""Benchmark: ``slung-verify`` on 8 gain files, serially and with ``--workers 2`` (a Dask LocalCluster).

Target (issue #13, not a test): ``--workers 2`` on a ``LocalCluster`` of 2 processes at least
1.6x faster than the serial run, in the same run, with byte-identical JSON.

Setup: 8 gain files, copies of the three passing examples (hummingbird-certified,
-mass-weighted, -robust) with Monte-Carlo seeds 0, 1, 2 (the eighth file is the certified set
at seed 3), written to a temporary folder. Each mode runs ``slung-verify FOLDER --json OUT
[--quick]`` in a fresh Python process (so both pay the same imports; the cluster run also
pays the start of its cluster and its workers' imports), serially then with ``--workers 2``,
``--repeats`` times each, alternating; the median wall times, their ratio, the JSON check and
the load average are printed. The machine's other load spoils the ratio: compare runs at the
same load.

    python analysis/bench/bench_workers.py [--mode full|quick|both] [--repeats 1] [--workers 2] [--files 8]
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
