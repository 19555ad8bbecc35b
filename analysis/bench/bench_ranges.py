"""Benchmark: ``slung-verify`` (full mode) on a range of 3 parameters vs the single vehicle.

Target (issue #12, not a test): the run over the box takes at most 3x the single-vehicle run.

Setup: examples/hummingbird-robust.yaml as it is (single vehicle), and the same file with
load_mass {0.09: [0.05, 0.15]}, cable_length {1.0: [0.9, 1.1]} and quad_inertia
{0.0023: [0.002, 0.0026]} (27 grid plants + the finer search with their loop shapes, the
region certificate over the box (then the nominal one when it does not hold), Monte Carlo over
the box).
Each is verified ``--repeats`` times (default 3) through :func:`slung_ctrl.verify.checks.run`;
the median wall times and their ratio are printed, with the per-stage timings.

    python analysis/bench/bench_ranges.py [--repeats 3] [--quick]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from slung_ctrl import config
from slung_ctrl.verify import checks

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "hummingbird-robust.yaml"
RANGES = {"load_mass": "{nominal: 0.09, range: [0.05, 0.15]}", "cable_length": "{nominal: 1.0, range: [0.9, 1.1]}",
          "quad_inertia": "{nominal: 0.0023, range: [0.002, 0.0026]}"}
TARGET_RATIO = 3.0


def ranged_text(text: str) -> str:
    lines = text.splitlines(keepends=True)
    for i, ln in enumerate(lines):
        key = ln.strip().split(":", 1)[0]
        if key in RANGES and ln.startswith("  "):
            lines[i] = f"  {key}: {RANGES[key]}\n"
    return "".join(lines)


def _time(cfg, repeats: int, quick: bool):
    walls, last = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        last = checks.run(cfg, quick=quick)
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls), last


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="quick mode instead of the full one")
    a = ap.parse_args(argv)
    text = EXAMPLE.read_text()
    single = config.loads(text, source=str(EXAMPLE))
    box = config.loads(ranged_text(text), source=str(EXAMPLE))
    assert box.plant is not None and len(box.plant.uncertain) == 3
    t1, r1 = _time(single, a.repeats, a.quick)
    t3, r3 = _time(box, a.repeats, a.quick)
    ratio = t3 / t1
    mode = "quick" if a.quick else "full"
    print(f"single vehicle ({mode}): median {t1:.2f} s of {a.repeats}, verdict {r1.verdict}, stages "
          + ", ".join(f"{k} {v:.2f}" for k, v in r1.timings.items()))
    print(f"3-parameter box ({mode}): median {t3:.2f} s of {a.repeats}, verdict {r3.verdict}, "
          f"{len(r3.linear.range['points'])} plants, stages " + ", ".join(f"{k} {v:.2f}" for k, v in r3.timings.items()))
    print(f"ratio {ratio:.2f} (target <= {TARGET_RATIO:g}: {'met' if ratio <= TARGET_RATIO else 'NOT met'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
