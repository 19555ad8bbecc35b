"""Benchmark: the compiled (numba) taut RK4 kernel against the numpy reference kernel.

Prints, in one process, trajectory-steps/s of ``simulate_batch`` with ``kernel="numpy"`` (1
thread) and ``kernel="numba"`` on 1 and on 2 threads, medians of ``--repeats`` runs, and their
ratios; then the compiled kernel's first-call cost (import + load of the cached machine code,
or a compile when there is no cache) measured in fresh subprocesses.

Bars (issue 13): numba 1 thread >= 5x numpy 1 thread (goal 10x); numba 2 threads >= 1.7x
numba 1 thread.

Setup as analysis/bench/bench_sim.py: HUMMINGBIRD, the example gains, the reference sinusoid
(0.3, 0.1) m at 0.3 Hz, nominal + uniform initial errors, RK4 at DEFAULT_DT = 1 ms, history
every 0.1 s, the paper split, no limits (``--limits`` adds thrust/moment limits).

    python analysis/bench/bench_kernel.py [--batch 4096] [--horizon 2] [--repeats 3] [--limits]

Measured 2026-12-18 09:48 UTC on the QUIET machine (load average 2.3 falling: the helpers had
stopped), the merged tree (kernel3 + fullrun + nested), medians of 3: numpy 1 thread 3.33 M
trajectory-steps/s, numba 1 thread 20.51 M/s: 6.16x (bar 5x met; goal 10x not); numba 2 threads
40.97 M/s, 2.00x one thread (bar 1.7x met), 12.3x numpy; final states agree with numpy to
9.4e-15.

Measured 2026-12-18 09:15 UTC, commit 0328007 (branch kernel3), ``python
analysis/bench/bench_kernel.py`` three times (load average 4.4, 4.3, 3.8 at the starts: two
other sessions on the 2 cores, which were free during the last two runs, where wall equals
per busy core): numpy 1 thread 3.22-3.40 M trajectory-steps/s, numba 1 thread 22.0-22.5 M/s
per busy core; numba 1 thread / numpy: 6.97x, 6.76x, 6.61x wall (median 6.76x; per busy core
6.83x, 6.52x, 6.61x): bar 5x met, goal 10x not; numba 2 threads / 1 thread: 1.07x (the
second core busy with another session), 1.83x, 1.82x (quiet runs): bar 1.7x met; 2 threads
12.0-12.4x numpy. Final states agree with numpy to 9.4e-15. What made the stage passes alone
1.34x (no limits) and 1.40x (limits) faster than main's (timed interleaved in one process;
``kernel_numba``'s docstrings): each evaluation in two loops
(shorter dependency chains per loop body), e_L = atan2(A0, A1) + phi_L (the atan2 not
waiting for sincos(phi_L)), the early terms of v and phiddot_Q summed first, Estrin
polynomials, and the small-argument flags as floats (vector lanes, not bytes).

Before, 2026-12-18 07:31 UTC on the QUIET machine (load average 0.74), main df8aaaa: numpy 1
thread 3.22 M trajectory-steps/s, numba 1 thread 14.95 M/s (4.64x: bar 5x NOT met), numba 2
threads 26.12 M/s (1.75x one thread: bar 1.7x met; 8.10x numpy); final states agree with
numpy to 9.4e-15.

Measured 2026-12-18, shared machine (2 cores, AMD EPYC Zen 2; other sessions running: load
average 3.5 to 8), with the compiled time loop (``kernel_span.span``: statistics, checks and
records in the loop, spans of up to 512 steps): numba 1 thread 15.1-16.3 M trajectory-steps/s
per busy core against numpy's 2.8-3.2 M/s, 5.1x, 5.4x and 5.5x per busy core in three runs
(before it, 4.5x); the wall ratios of those runs (4.2x, 7.2x, 4.5x) and the 2-thread ratios
(0.9-1.1x) follow the load of the other sessions, the second core being busy throughout, and
are not a measurement of the kernel.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np

from slung_ctrl import HUMMINGBIRD, Gains, references
from slung_ctrl.control import cascade
from slung_ctrl.models import planar
from slung_ctrl.sim import simulate_batch
from slung_ctrl.sim.batch import DEFAULT_DT

GAINS = Gains(quad_attitude=(900.0, 60.0), load_attitude=(5.5, 1.25), load_position=(0.36, 0.33))
LIMITS = cascade.ActuatorLimits(thrust_max=2.0 * HUMMINGBIRD.total_mass * HUMMINGBIRD.gravity, moment_max=0.5)

_COLD = """
import time, numpy as np
t = time.perf_counter()
from slung_ctrl import HUMMINGBIRD, Gains, references
from slung_ctrl.sim import simulate_batch
t1 = time.perf_counter()
g = Gains(quad_attitude=(900.0, 60.0), load_attitude=(5.5, 1.25), load_position=(0.36, 0.33))
ref = references.sinusoid((0.3, 0.1), 0.3)
x0 = ref.feedforward([0.0], HUMMINGBIRD).state
r = simulate_batch(HUMMINGBIRD, g, ref, x0, 0.01, split="paper", kernel="{kernel}")
print(t1 - t, time.perf_counter() - t1, r.kernel)
"""


def initial_states(ref, batch: int) -> np.ndarray:
    rng = np.random.default_rng(0)
    x0 = np.repeat(ref.feedforward([0.0], HUMMINGBIRD).state, batch, axis=0)
    x0[:, planar.XL] += rng.uniform(-0.3, 0.3, batch)
    x0[:, planar.ZL] += rng.uniform(-0.3, 0.3, batch)
    x0[:, planar.PHI_L] += rng.uniform(-0.05, 0.05, batch)
    return x0


def rate(ref, x0, horizon, kernel, threads, limits, repeats):
    """Median trajectory-steps/s over ``repeats`` calls (wall clock and per busy core from the
    process CPU time, which other processes on the machine disturb less), and the last result."""
    els, cpus = [], []
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        res = simulate_batch(HUMMINGBIRD, GAINS, ref, x0, horizon, DEFAULT_DT, split="paper", limits=limits,
                             record_dt=0.1, threads=threads, kernel=kernel)
        els.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
    assert res.kernel == kernel
    steps = x0.shape[0] * res.n_steps
    return steps / np.median(els), steps / np.median(cpus), els, res


def first_call(kernel: str) -> tuple:
    """(import s, first simulate_batch call s) in a fresh interpreter."""
    out = subprocess.run([sys.executable, "-c", _COLD.replace("{kernel}", kernel)], capture_output=True, text=True,
                         check=True, env=dict(os.environ))
    a, b, _ = out.stdout.split()
    return float(a), float(b)


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--batch", type=int, default=4096)
    p.add_argument("--horizon", type=float, default=2.0)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--limits", action="store_true")
    args = p.parse_args(argv)
    ref = references.sinusoid((0.3, 0.1), 0.3)
    x0 = initial_states(ref, args.batch)
    limits = LIMITS if args.limits else None
    print(f"{args.batch} trajectories x {args.horizon:g} s at dt = {DEFAULT_DT:g} s, limits "
          f"{'on' if limits else 'off'}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}, "
          f"medians of {args.repeats}")
    simulate_batch(HUMMINGBIRD, GAINS, ref, x0[:2], 0.01, split="paper", limits=limits, kernel="numba")  # warm
    r, cpu = {}, {}
    for name, kernel, threads in (("numpy, 1 thread", "numpy", 1), ("numba, 1 thread", "numba", 1),
                                  ("numba, 2 threads", "numba", 2)):
        r[name], cpu[name], els, res = rate(ref, x0, args.horizon, kernel, threads, limits, args.repeats)
        print(f"  {name:17s}: {r[name] / 1e6:7.2f} M trajectory-steps/s wall, {cpu[name] / 1e6:6.2f} M/s per busy "
              f"core (wall s: {', '.join(f'{e:.3f}' for e in els)})")
        if kernel == "numpy":
            ref_final = res.x_final
        else:
            print(f"  {'':17s}  final states vs numpy: max |diff| = {np.max(np.abs(res.x_final - ref_final)):.1e}")
    one = r["numba, 1 thread"] / r["numpy, 1 thread"]
    two = r["numba, 2 threads"] / r["numba, 1 thread"]
    print(f"  ratio numba 1 thread / numpy 1 thread : {one:5.2f}x wall, "
          f"{cpu['numba, 1 thread'] / cpu['numpy, 1 thread']:5.2f}x per busy core (bar >= 5x, goal 10x)")
    print(f"  ratio numba 2 threads / numba 1 thread: {two:5.2f}x (bar >= 1.7x)")
    print(f"  ratio numba 2 threads / numpy 1 thread: {r['numba, 2 threads'] / r['numpy, 1 thread']:5.2f}x")
    print(f"  bars: 1 thread {'met' if one >= 5.0 else 'NOT met'} (wall), 2 threads {'met' if two >= 1.7 else 'NOT met'}; "
          f"load average now {os.getloadavg()[0]:.2f} (other processes share the cores: per busy core is the "
          "steadier figure)")
    for kernel in ("numpy", "numba"):
        imp, call = first_call(kernel)
        print(f"  fresh process, kernel={kernel}: import {imp:.2f} s, first (tiny) simulate_batch {call:.2f} s")
    return {"rates": r, "cpu_rates": cpu, "ratio_1": one, "ratio_2": two}


if __name__ == "__main__":
    main()
