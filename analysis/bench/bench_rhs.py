"""Throughput of the vectorised planar dynamics (target: >= 10 million state evaluations/s).

Prints the rate of ``planar.rhs`` on a batch of 100,000 states against a baseline run in the
same process: a Python loop over single states (the looped call the batch replaces).
"""

from __future__ import annotations

import time

import numpy as np

from slung_ctrl import HUMMINGBIRD
from slung_ctrl.models import planar

BATCH = 100_000
TARGET = 10e6


def _best_of(fn, repeats):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> dict:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(BATCH, planar.N_X))
    u = np.column_stack([rng.uniform(2, 12, BATCH), rng.normal(scale=0.05, size=BATCH)])
    planar.rhs(x, u, HUMMINGBIRD)  # warm-up
    t_batch = _best_of(lambda: planar.rhs(x, u, HUMMINGBIRD), 20)
    n_loop = 2000
    t_loop = _best_of(lambda: [planar.rhs(x[i], u[i], HUMMINGBIRD) for i in range(n_loop)], 3)
    rate = BATCH / t_batch
    loop_rate = n_loop / t_loop
    print(f"planar.rhs batch {BATCH}: {t_batch * 1e3:.2f} ms -> {rate / 1e6:.1f} M states/s "
          f"(target {TARGET / 1e6:.0f} M/s: {'met' if rate >= TARGET else 'NOT met'})")
    print(f"baseline python loop: {loop_rate / 1e3:.1f} k states/s; batch/loop ratio {rate / loop_rate:.0f}x")
    return {"rate": rate, "loop_rate": loop_rate}


if __name__ == "__main__":
    main()
