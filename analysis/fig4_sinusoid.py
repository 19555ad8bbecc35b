"""Paper Fig. 4: tracking a load sinusoid near the natural frequency from large initial errors.

Sreenath, Michael & Kumar (ICRA 2013), Sec. V: "tracking of a sinusoidal wave for the load
position at close to the natural frequency of the load system [...] even with large initial
errors in the load position (upto 1 m in the horizontal load position), the tracking error
converges to zero."

Where every number comes from
-----------------------------
* Vehicle: ``slung_ctrl.HUMMINGBIRD``: l = 1 m and m_L = 0.09 kg from the paper's Fig. 5
  caption; m_Q = 0.5 kg and J_Q = 2.3e-3 kg m^2 are not printed (Hummingbird-like values
  from the project's example gains file, examples/hummingbird.yaml).
* Gains: the hand-tuned set of examples/hummingbird.yaml (k_p^Q 900, k_d^Q 60, k_p^L 5.5,
  k_d^L 1.25, k_p^x 0.36, k_d^x 0.33); the paper prints no gains.
* Reference: x_L^d = 0.5 sin(2 pi 0.45 t) m, z_L^d = 0. The paper gives neither amplitude nor
  frequency beyond "close to the natural frequency" (1/2 Hz; sqrt(g/l)/2pi = 0.4985 Hz);
  0.45 Hz and 0.5 m are our choice.
* Initial errors: +-1 m and +-0.5 m horizontal ("upto 1 m"), with 0 or +-0.5 m vertical, on
  the nominal state at t = 0; both tier-3 splits (the printed one and the mass-weighted
  one of erratum P3-5).

Output: reports/fig4_sinusoid.png, and a table of figures of merit on stdout.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from slung_ctrl import HUMMINGBIRD, Gains, references
from slung_ctrl.control import cascade
from slung_ctrl.models import planar
from slung_ctrl.sim import simulate_batch

REPORTS = Path(__file__).resolve().parents[1] / "reports"
GAINS = Gains(quad_attitude=(900.0, 60.0), load_attitude=(5.5, 1.25), load_position=(0.36, 0.33))
HORIZON = 30.0       # [s]
DT = 1e-3            # [s], the step of the accuracy test
ERRORS = [(1.0, 0.0), (-1.0, 0.0), (0.5, 0.0), (-0.5, 0.0), (1.0, 0.5), (-1.0, -0.5), (0.0, 0.5), (0.0, -0.5)]


def attitude_errors(vehicle, reference, t, x, split):
    """e_L and e_Q of the cascade along a recorded trajectory (T,) each."""
    ff = cascade.nominal(reference, t, vehicle)
    _, d = cascade.control(x, ff, GAINS, vehicle, split=split)
    return d.e_l, d.e_q


def main() -> dict:
    t_start = time.perf_counter()
    vehicle = HUMMINGBIRD
    ref = references.sinusoid(amplitude=(0.5, 0.0), frequency_hz=0.45)
    x_nom0 = ref.feedforward([0.0], vehicle).state[0]
    x0 = np.repeat(x_nom0[None], len(ERRORS), axis=0)
    x0[:, planar.XL] += [e[0] for e in ERRORS]
    x0[:, planar.ZL] += [e[1] for e in ERRORS]
    results = {split: simulate_batch(vehicle, GAINS, ref, x0, HORIZON, DT, record_dt=0.01, split=split)
               for split in cascade.SPLITS}

    print("Fig. 4: load sinusoid 0.5 m at 0.45 Hz (natural frequency 0.4985 Hz), 30 s, RK4 dt = 1 ms")
    print(f"{'split':>14} {'dx0 [m]':>8} {'dz0 [m]':>8} {'conv':>5} {'t_conv [s]':>10} {'|e| end [m]':>11} "
          f"{'swing [deg]':>11} {'slack':>5} {'asin sat':>8}")
    merit = {}
    for split, res in results.items():
        for i, (dx, dz) in enumerate(ERRORS):
            print(f"{split:>14} {dx:8.2f} {dz:8.2f} {str(bool(res.converged[i])):>5} {res.time_to_converge[i]:10.2f} "
                  f"{res.error[i, -1]:11.2e} {np.degrees(res.max_swing[i]):11.1f} {int(res.slack_events[i]):5d} "
                  f"{int(res.asin_saturated_steps[i]):8d}")
        merit[split] = {"converged": res.converged.tolist(), "time_to_converge": res.time_to_converge.tolist()}
    i1 = 0   # the +1 m horizontal start, the paper's case
    res = results["paper"]
    print(f"paper split, +1 m start: converged={bool(res.converged[i1])}, "
          f"time to 1 cm = {res.time_to_converge[i1]:.2f} s, final error {res.error[i1, -1]:.1e} m")

    import matplotlib
    matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    t = res.t
    for split, style in (("paper", "-"), ("mass_weighted", "--")):
        r = results[split]
        x = r.x[i1]
        xq = planar.quad_position(x, vehicle)
        e_l, e_q = attitude_errors(vehicle, ref, t, x, split)
        ax[0, 0].plot(t, x[:, planar.XL], style, color="C0", label=f"load x ({split})")
        ax[0, 0].plot(t, xq[:, 0], style, color="C1", label=f"quad x ({split})")
        ax[0, 1].plot(t, x[:, planar.ZL], style, color="C0", label=f"load z ({split})")
        ax[0, 1].plot(t, xq[:, 1], style, color="C1", label=f"quad z ({split})")
        ax[1, 0].semilogy(t, np.maximum(r.error[i1], 1e-12), style, color="C2", label=f"|x_L - x_L^d| ({split})")
        ax[1, 1].plot(t, np.degrees(e_l), style, color="C3", label=f"e_L ({split})")
        ax[1, 1].plot(t, np.degrees(e_q), style, color="C4", label=f"e_Q ({split})")
    xr = res.x_ref
    ax[0, 0].plot(t, xr[:, planar.XL], ":", color="k", label="nominal load x")
    ax[0, 1].plot(t, xr[:, planar.ZL], ":", color="k", label="nominal load z")
    ax[0, 0].set_ylabel("x [m]")
    ax[0, 1].set_ylabel("z [m]")
    ax[1, 0].set_ylabel("load position error [m]")
    ax[1, 1].set_ylabel("attitude errors [deg]")
    ax[1, 1].set_ylim(-60, 60)
    for a in ax.ravel():
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7, loc="upper right")
    for a in ax[1]:
        a.set_xlabel("t [s]")
    fig.suptitle("Fig. 4 reproduction: 0.5 m, 0.45 Hz load sinusoid from a +1 m horizontal error")
    fig.tight_layout()
    REPORTS.mkdir(exist_ok=True)
    out = REPORTS / "fig4_sinusoid.png"
    fig.savefig(out, dpi=120)
    plt.close(fig)
    print(f"wrote {out} ({time.perf_counter() - t_start:.1f} s)")
    return merit


if __name__ == "__main__":
    main()
