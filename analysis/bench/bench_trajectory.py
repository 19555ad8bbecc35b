"""Benchmark: minimum 6th-derivative trajectories (paper (44)), direct solve vs plain cvxpy.

Not a test: prints median wall times end to end (input checks, problem construction, solve,
result object) and their ratios. Targets: 10 waypoints in 3D under 20 ms and 50 segments
under 100 ms for the direct equality-constrained path. The cvxpy column is the same problem
through ``method="cvxpy"`` (Clarabel), after one warm-up call so the import is not counted.

    python analysis/bench/bench_trajectory.py [--repeats 30]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from slung_ctrl.trajectory import minimum_derivative

TARGET_MS = {9: 20.0, 50: 100.0}


def median_ms(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def problem(n_seg: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-2.0, 2.0, size=(n_seg + 1, 3)), rng.uniform(0.8, 1.5, size=n_seg)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30, help="repeats of the direct solve (cvxpy: a third)")
    args = ap.parse_args(argv)
    reps = max(args.repeats, 1)
    reps_cvx = max(reps // 3, 1)

    W, T = problem(3)
    minimum_derivative(W, T, method="cvxpy")  # warm-up: imports cvxpy and Clarabel

    print(f"minimum 6th-derivative trajectory in 3D, median of {reps} (direct) / {reps_cvx} (cvxpy) runs")
    print(f"{'segments':>8} {'direct [ms]':>12} {'target':>8} {'cvxpy [ms]':>11} {'ratio':>7} {'cost rel diff':>14}")
    ok = True
    for n_seg in (9, 50):
        W, T = problem(n_seg)
        t_dir = median_ms(lambda: minimum_derivative(W, T, order=6), reps)
        t_cvx = median_ms(lambda: minimum_derivative(W, T, order=6, method="cvxpy"), reps_cvx)
        c_dir = minimum_derivative(W, T, order=6).cost
        c_cvx = minimum_derivative(W, T, order=6, method="cvxpy").cost
        met = t_dir < TARGET_MS[n_seg]
        ok &= met
        print(f"{n_seg:>8} {t_dir:>12.2f} {TARGET_MS[n_seg]:>6.0f}{'ok' if met else '!!':>2} {t_cvx:>11.1f} "
              f"{t_cvx / t_dir:>6.0f}x {abs(c_cvx - c_dir) / c_dir:>14.1e}")

    # The same 10-waypoint problem as a genuine QP (degree 2k + 3) and with a box constraint.
    W, T = problem(9)
    t_kkt = median_ms(lambda: minimum_derivative(W, T, degree=15), reps)
    t_kkt_cvx = median_ms(lambda: minimum_derivative(W, T, degree=15, method="cvxpy"), reps_cvx)
    box = (W.min(axis=0) - 0.2, W.max(axis=0) + 0.2)
    t_box = median_ms(lambda: minimum_derivative(W, T, box=box), reps_cvx)
    print(f"10 waypoints, degree 15 (KKT): direct {t_kkt:.2f} ms, cvxpy {t_kkt_cvx:.1f} ms "
          f"({t_kkt_cvx / t_kkt:.0f}x); with a box at 16 samples/segment (cvxpy): {t_box:.1f} ms")
    print("targets met" if ok else "TARGET MISSED")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
