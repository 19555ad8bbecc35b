"""Benchmark: certified region of attraction of the hover attitude loop, against Drake's numbers.

The 4-state load-attitude / quadrotor-attitude loop at hover (m_Q 0.5 kg, m_L 0.09 kg, l 1 m,
f = (m_Q + m_L) g fixed, k_p^Q 400, k_d^Q 40, k_p^L 0.6, k_d^L 0.35, phi_L^d = 0), state
(phi_L, phidot_L, phi_Q, phidot_Q), with V = x^T P x and A^T P + P A = -I for the
linearisation (fixed V). Drake's numbers on this machine are yardsticks only, never a
dependency: its Taylor-3 SOS claims V <= 3.87 (unsound), its lifted degree-4 SOS certifies
V <= 0.969 in 0.94 s, and simulation converges from every sampled state up to V ~ 200.

The work is done by :func:`slung_ctrl.verify.attitude_lmi.hover_roa_certificate`; this script times it,
runs the sampled soundness check with the TRUE dynamics (planar model, sin, asin, sat), finds
the smallest V at which Vdot >= 0 (a hard cap for any sound certificate of this V), and
refutes the Taylor-3 level with a state of V ~ 3.07 whose true Vdot is > 0.

    python analysis/bench/bench_roa_drake.py [--samples N] [--no-search]

An extra (skipped with --no-search): a quadratic V' found by a short search whose certified
sublevel set contains {V <= c} for c well above Drake's 0.969, which no sublevel set of the
fixed V itself can reach (Vdot > 0 at V = 0.9772).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from slung_ctrl import Gains, Vehicle

DRAKE_TAYLOR3_LEVEL = 3.87      # unsound (Taylor-3 polynomial model)
DRAKE_SOS_LEVEL = 0.969         # sound lifted degree-4 SOS
DRAKE_SOS_TIME = 0.94           # [s]
DRAKE_SIM_LEVEL = 200.0         # simulation converges from sampled states up to this V
TAYLOR3_PROBE_LEVEL = 3.07      # a state here with true Vdot > 0 refutes 3.87

VEHICLE = Vehicle(quad_mass=0.5, load_mass=0.09, cable_length=1.0, quad_inertia=0.0023)
GAINS = Gains(quad_attitude=(400.0, 40.0), load_attitude=(0.6, 0.35), load_position=(1.0, 1.0))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=20000, help="states for the sampled Vdot check")
    ap.add_argument("--budget", type=float, default=0.8, help="time budget of the cell refinement [s]")
    ap.add_argument("--no-search", action="store_true", help="skip the extra: a searched V' (a few seconds)")
    args = ap.parse_args(argv)

    t = time.perf_counter()
    import cvxpy  # noqa: F401  (timed separately: the solver stack's import cost)
    import scipy.optimize  # noqa: F401

    t_import = time.perf_counter() - t
    from slung_ctrl.verify import attitude_lmi

    P = attitude_lmi.hover_lyapunov_P(VEHICLE, GAINS)
    t = time.perf_counter()
    cert = attitude_lmi.hover_roa_certificate(VEHICLE, GAINS, P=P, time_budget=args.budget)
    t_cold = time.perf_counter() - t
    t = time.perf_counter()
    cert2 = attitude_lmi.hover_roa_certificate(VEHICLE, GAINS, P=P, time_budget=args.budget)
    t_warm = time.perf_counter() - t
    level = cert.level if cert.certified else float("nan")
    chk = attitude_lmi.sampled_vdot_check(VEHICLE, GAINS, P, level, n=args.samples) if cert.certified else None
    up = cert.extra["upper_bound"]
    wit = np.asarray(cert.extra["witness"]) if cert.extra["witness"] is not None else None
    x3, vd3 = attitude_lmi.vdot_witness(VEHICLE, GAINS, P, TAYLOR3_PROBE_LEVEL)
    vd3_taylor = float(attitude_lmi.hover_vdot(x3, P, VEHICLE, GAINS, model="taylor3"))
    # First sampled level at which even the Taylor-3 polynomial model has Vdot > 0.
    rng = np.random.default_rng(3)
    U = rng.normal(size=(4000, 4))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    X1 = U @ np.linalg.inv(np.linalg.cholesky(P).T).T  # V = 1
    lv_taylor = next((lv for lv in np.arange(0.5, 4.0, 0.01)
                      if np.any(attitude_lmi.hover_vdot(np.sqrt(lv) * X1, P, VEHICLE, GAINS, model="taylor3") > 0)), np.inf)

    print("Hover attitude loop ROA, fixed V = x^T P x (A^T P + P A = -I)")
    print(f"  ours: certified level          {level:.5f}   ({'sound, re-checked' if cert.certified else 'NOT certified'})")
    print(f"        time (first call)         {t_cold:.3f} s   warm {t_warm:.3f} s (level {cert2.level:.5f}); "
          f"cvxpy+scipy import {t_import:.2f} s")
    print(f"        cells {cert.extra['cells']}, LMI solves {cert.extra['solves']}, retries {cert.extra['retries']}, "
          f"re-check failures {cert.extra['recheck_failures']}, min re-check margin {cert.recheck_margin:.2e}")
    print(f"        inner box |psi| <= {cert.extra['inner_box'][0]:.4f}, |v| <= {cert.extra['inner_box'][1]:.4f}")
    if chk is not None:
        print(f"  sampled check (true dynamics): {chk['n']} states in {{V <= {level:.4f}}} ({chk['n_boundary']} on the "
              f"boundary): Vdot >= 0 at {chk['n_nonneg']}, max Vdot/V = {chk['max_ratio']:.4g} -> "
              f"{'PASS' if chk['passed'] else 'FAIL'}")
    print(f"  hard cap: V = {up:.6f} has a state with true Vdot > 0: no sound certificate of THIS V can exceed it")
    if wit is not None:
        print(f"        witness x = {np.array2string(wit, precision=6)}, "
              f"Vdot = {float(attitude_lmi.hover_vdot(wit, P, VEHICLE, GAINS)):.3e}")
    print("  Drake (yardstick, same machine):")
    print(f"        lifted deg-4 SOS {DRAKE_SOS_LEVEL} in {DRAKE_SOS_TIME} s  -> ours/Drake = {level / DRAKE_SOS_LEVEL:.4f}, "
          f"Drake/cap = {DRAKE_SOS_LEVEL / up:.4f}, ours/cap = {level / up:.4f}")
    print(f"        Taylor-3 claim {DRAKE_TAYLOR3_LEVEL} is UNSOUND: x = {np.array2string(x3, precision=4)} has "
          f"V = {float(x3 @ P @ x3):.3f} and true Vdot = {vd3:+.3f} (Taylor-3 model: {vd3_taylor:+.3f})")
    print(f"        even the Taylor-3 model has Vdot > 0 on sampled states with V ~ {lv_taylor:.2f} < "
          f"{DRAKE_TAYLOR3_LEVEL}, so Drake's run may use another P or model than the one stated")
    print(f"        simulation converges up to V ~ {DRAKE_SIM_LEVEL:g}: the ROA is far larger than any sublevel "
          f"set of this V on which Vdot < 0")
    ok = bool(cert.certified and chk is not None and chk["passed"] and vd3 > 0)
    if not args.no_search:
        import scipy.linalg as sla

        t = time.perf_counter()
        P2, q, c_up = attitude_lmi.hover_search_P(VEHICLE, GAINS, P, n_iter=60)
        t_search = time.perf_counter() - t
        t = time.perf_counter()
        cert_s = attitude_lmi.hover_roa_certificate(VEHICLE, GAINS, P=P2, time_budget=2.0)
        t_cert = time.perf_counter() - t
        if cert_s.certified:
            lam = float(np.max(sla.eigh(P2, P, eigvals_only=True)))
            chk2 = attitude_lmi.sampled_vdot_check(VEHICLE, GAINS, P2, cert_s.level, n=args.samples)
            print("  extra, another V' = x^T P' x (A^T P' + P' A = -diag(q), q = "
                  f"{np.array2string(q, precision=3)} from a {t_search:.1f} s search):")
            print(f"        certified {{V' <= {cert_s.level:.4f}}} in {t_cert:.3f} s (upper bound {cert_s.extra['upper_bound']:.4g}); "
                  f"it contains {{V <= {cert_s.level / lam:.4f}}} = {cert_s.level / lam / DRAKE_SOS_LEVEL:.2f} x Drake's level "
                  f"(in Drake's V); sampled check {'PASS' if chk2['passed'] else 'FAIL'} ({chk2['n']} states)")
            ok = ok and chk2["passed"]
        else:
            print("  extra, searched V': not certified")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
