"""Benchmark: 10,000 closed-loop planar trajectories of 10 s against a loop of solve_ivp.

Targets (not a test): >= 5 million trajectory-steps per second on this 2-core machine, and
>= 300x faster per trajectory than scipy's solve_ivp (RK45, rtol 1e-8, atol 1e-10) on the
same closed loop (cascade.nominal + cascade.control + planar.rhs evaluated at every RHS
call), measured in the same run.

Setup: HUMMINGBIRD, the example gains, the reference sinusoid (0.3, 0.1) m at 0.3 Hz, initial
states = nominal + uniform errors (+-0.3 m in x and z, +-0.05 rad load angle), RK4 at
DEFAULT_DT = 1 ms (the step of the solve_ivp accuracy test), history recorded every 0.1 s.

    python analysis/bench/bench_sim.py [--batch 10000] [--horizon 10] [--ivp-runs 3]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from scipy.integrate import solve_ivp

from slung_ctrl import HUMMINGBIRD, Gains, references
from slung_ctrl.control import cascade
from slung_ctrl.models import planar
from slung_ctrl.sim import kernel, simulate_batch
from slung_ctrl.sim.batch import DEFAULT_DT

GAINS = Gains(quad_attitude=(900.0, 60.0), load_attitude=(5.5, 1.25), load_position=(0.36, 0.33))
SPLIT = "paper"    # tier-3 law of (37)-(38) as printed
CHUNK = 4096


def initial_states(ref, batch: int) -> np.ndarray:
    rng = np.random.default_rng(0)
    x0 = np.repeat(ref.feedforward([0.0], HUMMINGBIRD).state, batch, axis=0)
    x0[:, planar.XL] += rng.uniform(-0.3, 0.3, batch)
    x0[:, planar.ZL] += rng.uniform(-0.3, 0.3, batch)
    x0[:, planar.PHI_L] += rng.uniform(-0.05, 0.05, batch)
    return x0


def time_batch(ref, x0, horizon, threads):
    """Wall-clock and process CPU time of one simulate_batch call."""
    t, c = time.perf_counter(), time.process_time()
    res = simulate_batch(HUMMINGBIRD, GAINS, ref, x0, horizon, DEFAULT_DT, split=SPLIT, record_dt=0.1,
                         chunk_size=CHUNK, threads=threads)
    return time.perf_counter() - t, time.process_time() - c, res


def time_ivp(ref, x0, horizon):
    def f(t, x):
        ff = cascade.nominal(ref, [t], HUMMINGBIRD).take(0)
        u, _ = cascade.control(x, ff, GAINS, HUMMINGBIRD)
        return planar.rhs(x, u, HUMMINGBIRD)

    times, nfev, finals = [], [], []
    for x in x0:
        t = time.perf_counter()
        sol = solve_ivp(f, (0.0, horizon), x, method="RK45", rtol=1e-8, atol=1e-10)
        times.append(time.perf_counter() - t)
        nfev.append(sol.nfev)
        finals.append(sol.y[:, -1])
    return np.array(times), np.array(nfev), np.array(finals)


def kernel_ns_per_element(ref, n=CHUNK, reps=5):
    """Best-of time of one fused cascade + dynamics evaluation, ns per run and stage."""
    ff = cascade.nominal(ref, [0.5], HUMMINGBIRD).take(0)
    c = kernel.pack_constants(kernel.stage_constants(ff, GAINS, HUMMINGBIRD, "paper"))
    x = initial_states(ref, n)
    Q, V = np.ascontiguousarray(x[:, :4].T), np.ascontiguousarray(x[:, 4:].T)
    out = np.empty((4, n))
    k = kernel.FusedLoadPosition(n, HUMMINGBIRD, HUMMINGBIRD, GAINS, None)
    best = np.inf
    for _ in range(reps):
        t = time.perf_counter()
        for _ in range(200):
            k.accel(Q, V, c, out)
        best = min(best, (time.perf_counter() - t) / 200)
    return best / n * 1e9


def ufunc_ns(n=CHUNK):
    """Per-element cost of representative ufuncs at the chunk size [ns]."""
    a, b, o = np.random.rand(n), np.random.rand(n) + 0.5, np.empty(n)
    out = {}
    for name, fn in (("add", lambda: np.add(a, b, out=o)), ("tan", lambda: np.tan(a, out=o)),
                     ("sin", lambda: np.sin(a, out=o)), ("arctan2", lambda: np.arctan2(a, b, out=o)),
                     ("arcsin", lambda: np.arcsin(a, out=o))):
        best = np.inf
        for _ in range(5):
            t = time.perf_counter()
            for _ in range(500):
                fn()
            best = min(best, (time.perf_counter() - t) / 500)
        out[name] = best / n * 1e9
    return out


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--batch", type=int, default=10_000)
    p.add_argument("--horizon", type=float, default=10.0)
    p.add_argument("--ivp-runs", type=int, default=3)
    args = p.parse_args(argv)
    ref = references.sinusoid((0.3, 0.1), 0.3)
    x0 = initial_states(ref, args.batch)
    steps = int(round(args.horizon / DEFAULT_DT))
    print(f"{args.batch} trajectories x {args.horizon:g} s at dt = {DEFAULT_DT:g} s ({steps} RK4 steps each), "
          f"chunks of {CHUNK}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
    out = {}
    for threads in (1, 2):
        el, cpu, res = time_batch(ref, x0, args.horizon, threads)
        rate = args.batch * steps / el
        out[threads] = (el, rate, cpu)
        print(f"  batched RK4, {threads} thread(s): {el:7.2f} s = {rate / 1e6:6.2f} M trajectory-steps/s "
              f"= {el / args.batch * 1e3:.3f} ms per trajectory (process CPU {cpu:.2f} s: "
              f"{args.batch * steps / cpu / 1e6:.2f} M/s per busy core)")
    print(f"  outcomes: {int(res.converged.sum())} converged, {int(res.asin_saturated.sum())} asin-saturated, "
          f"{int(res.slack.sum())} slack, {int(res.diverged.sum())} diverged")
    tiv, nfev, finals = time_ivp(ref, x0[: args.ivp_runs], args.horizon)
    per_ivp = tiv.mean()
    best_el = min(v[0] for v in out.values())
    per_batch = best_el / args.batch
    dev = np.max(np.abs(finals - res.x_final[: args.ivp_runs]))
    print(f"  solve_ivp RK45 (rtol 1e-8, atol 1e-10), {args.ivp_runs} runs: {per_ivp:.2f} s per trajectory "
          f"({nfev.mean():.0f} RHS calls), {per_ivp * args.batch / 3600:.1f} h for {args.batch}; "
          f"final states agree with the batch to {dev:.1e}")
    print(f"  speed-up per trajectory: {per_ivp / per_batch:,.0f}x (target >= 300x); "
          f"best rate {max(v[1] for v in out.values()) / 1e6:.2f} M trajectory-steps/s (target >= 5; other "
          f"processes on the 2 cores slow the wall clock: compare the per-core CPU rates)")
    kns = kernel_ns_per_element(ref)
    u = ufunc_ns()
    per_step = out[1][2] / (args.batch * steps) * 1e9     # CPU ns per trajectory-step, 1 thread
    print("What bounds it (1 thread, measured now):")
    print(f"  one fused cascade + dynamics evaluation costs {kns:.1f} ns per run ({CHUNK}-run chunk, ~50 ufunc "
          f"calls); RK4 needs 4 per step = {4 * kns:.0f} ns of the {per_step:.0f} CPU-ns "
          f"per trajectory-step; the rest is the RK4 stage/update arithmetic (24 passes over (4, n)) and the "
          f"per-step statistics.")
    print(f"  per element: add {u['add']:.2f} ns, tan {u['tan']:.2f} ns, arctan2 {u['arctan2']:.2f} ns, "
          f"arcsin {u['arcsin']:.2f} ns, sin {u['sin']:.2f} ns (float64 sin/cos are not SIMD in this numpy, "
          "hence sin/cos from one tan of the half angles). numpy runs one pass over memory per ufunc, so the "
          "cost is ~65 element passes per stage plus ~0.3-0.5 us of call overhead per ufunc; the second "
          "thread helps only when the other core is idle.")
    return {"rates": {k: v[1] for k, v in out.items()}, "speedup": per_ivp / per_batch}


if __name__ == "__main__":
    main()
