"""Paper Figs. 7, 8 and 9: a fixed-amplitude load sinusoid whose frequency rises slowly.

Sreenath, Michael & Kumar (ICRA 2013), Sec. V: the load moves sinusoidally in x and z with a
frequency "starting at 1/5 Hz and increasing to the natural frequency of the suspended load
at 1/2 Hz"; the controller "is able to track the load trajectory upto a frequency of 0.49 Hz,
beyond which the system becomes unstable", the load swings "almost 40 deg at the very end"
(Fig. 7, in the plane Fig. 8), and the quadrotor's horizontal peak-to-peak motion is "almost
70%" smaller at the end than at the start (Fig. 9).

Where every number comes from
-----------------------------
* Vehicle: ``slung_ctrl.HUMMINGBIRD`` (l = 1 m, m_L = 0.09 kg from the Fig. 5 caption; m_Q =
  0.5 kg, J_Q = 2.3e-3 kg m^2 from examples/hummingbird.yaml, not printed in the paper).
* Gains: examples/hummingbird.yaml (the paper prints none); the printed tier-3 split.
* Reference: ``references.chirp`` with a linear sweep at the paper's rate, 0.3 Hz per 60 s
  (the duration is not printed; 60 s for 0.2 -> 0.5 Hz is our choice), continued to 0.6 Hz
  (80 s) to find where tracking is lost. Amplitudes are not printed: 0.5 m in x and 0.4 m
  in z, in phase, our choice, for which the *nominal* swing at 0.49 Hz is about 38 deg.
* Runs: (A) the model-matched plant from the nominal state plus 5 cm of horizontal error;
  (B) a plant 5 % heavier (quadrotor mass 0.525 kg: the paper blames battery-to-battery mass
  variation for its vertical offset) under the nominal controller; (C) a 10 % heavier load.

"Tracked with bounded error": before the first loss of cable tension or divergence, and the
largest horizontal load error in each sweep cycle stays below half the x amplitude (0.25 m).

Output: reports/fig7_chirp.png, fig8_chirp_plane.png, fig9_quad_motion.png; figures of merit
on stdout.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from slung_ctrl import HUMMINGBIRD, Gains, Vehicle, references
from slung_ctrl.models import planar
from slung_ctrl.sim import simulate_batch

REPORTS = Path(__file__).resolve().parents[1] / "reports"
GAINS = Gains(quad_attitude=(900.0, 60.0), load_attitude=(5.5, 1.25), load_position=(0.36, 0.33))
SPLIT = "paper"                 # tier-3 law of (37)-(38) as printed (erratum P3-5 has the other)
AMPLITUDE = (0.5, 0.4)          # [m]
F0, F1, SWEEP_RATE = 0.2, 0.6, 0.3 / 60.0   # [Hz], [Hz], [Hz/s]
DT = 1e-3
BOUND = 0.25                    # [m] per-cycle horizontal error bound
CASES = ("A: matched model, +5 cm", "B: quadrotor +5 % mass", "C: load +10 % mass")


def per_cycle(theta):
    """(cycle number, sample mask) of each complete sweep cycle, theta in [2 pi c, 2 pi (c + 1))."""
    cyc = np.floor(theta / (2 * np.pi)).astype(int)
    out = []
    for c in range(cyc.min(), cyc.max()):
        m = cyc == c
        if m.sum() > 5:
            out.append((c, m))
    return out


def main() -> dict:
    t_start = time.perf_counter()
    duration = (F1 - F0) / SWEEP_RATE
    ref = references.chirp(amplitude=AMPLITUDE, f0_hz=F0, f1_hz=F1, duration=duration)
    nominal = HUMMINGBIRD
    plant = Vehicle(quad_mass=np.array([0.5, 0.525, 0.5]), load_mass=np.array([0.09, 0.09, 0.099]),
                    cable_length=1.0, quad_inertia=0.0023)
    x0 = np.repeat(ref.feedforward([0.0], nominal).state, 3, axis=0)
    x0[0, planar.XL] += 0.05
    res = simulate_batch(plant, GAINS, ref, x0, duration, DT, controller_vehicle=nominal, split=SPLIT,
                         record_dt=0.01)
    t = res.t
    freq = ref.frequency(t)
    theta = ref.phase_jet(t)[:, 0]
    cycles = per_cycle(theta)
    xr = res.x_ref
    merit: dict = {}
    print(f"Figs. 7-9: chirp {F0} -> {F1} Hz at {SWEEP_RATE * 60:.2f} Hz/min, amplitude {AMPLITUDE} m, "
          f"{duration:.0f} s, RK4 dt = 1 ms")
    f_49 = np.argmin(np.abs(np.array([freq[m].mean() for _, m in cycles]) - 0.49))
    for i, name in enumerate(CASES):
        x = res.x[i]
        ex = x[:, planar.XL] - xr[:, planar.XL]
        xq = planar.quad_position(x, HUMMINGBIRD)[:, 0]
        lost = np.nanmin([res.first_slack_time[i], res.diverged_time[i], np.inf])
        ok_f, swing, ptp = [], [], []
        for c, m in cycles:
            ptp.append(np.ptp(xq[m]))
            swing.append(np.degrees(np.max(np.abs(x[m, planar.PHI_L]))))
            ok_f.append(np.max(np.abs(ex[m])) < BOUND and t[m].max() < lost)
        ok_f = np.array(ok_f)
        first_bad = int(np.argmin(ok_f)) if not ok_f.all() else len(cycles)
        f_max = freq[cycles[first_bad - 1][1]].max() if first_bad > 0 else np.nan
        swing_max = max(swing[:first_bad]) if first_bad > 0 else np.nan
        reduction = 1.0 - ptp[f_49] / ptp[0]
        z_off = np.mean(x[t < 40, planar.ZL] - xr[t < 40, planar.ZL])
        f_lost = ref.frequency([lost])[0] if np.isfinite(lost) else np.nan
        print(f"  {name}: tracked with bounded error up to {f_max:.3f} Hz (paper 0.49 Hz); tension lost at "
              f"{f_lost:.3f} Hz; peak swing while tracking {swing_max:.1f} deg, at 0.49 Hz {swing[f_49]:.1f} deg "
              f"(paper: almost 40 deg); quadrotor x peak-to-peak {ptp[0]:.2f} m -> {ptp[f_49]:.2f} m at 0.49 Hz, "
              f"{100 * reduction:.0f} % smaller (paper: almost 70 %); mean vertical offset {z_off:+.2f} m")
        merit[name] = {"f_tracked_hz": float(f_max), "f_tension_lost_hz": float(f_lost),
                       "peak_swing_deg": float(swing_max), "swing_at_049_deg": float(swing[f_49]),
                       "quad_ptp_reduction": float(reduction), "vertical_offset_m": float(z_off)}

    import matplotlib
    matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
    import matplotlib.pyplot as plt

    REPORTS.mkdir(exist_ok=True)
    colors = ("C0", "C1", "C2")
    # Fig. 7: x, z, phi_L against time
    fig, ax = plt.subplots(3, 1, figsize=(11, 8), sharex=True)
    ax[0].plot(t, xr[:, planar.XL], "k:", lw=1, label="nominal")
    ax[1].plot(t, xr[:, planar.ZL], "k:", lw=1, label="nominal")
    ax[2].plot(t, np.degrees(xr[:, planar.PHI_L]), "k:", lw=1, label="nominal")
    for i, name in enumerate(CASES):
        ax[0].plot(t, res.x[i, :, planar.XL], color=colors[i], lw=0.8, label=name)
        ax[1].plot(t, res.x[i, :, planar.ZL], color=colors[i], lw=0.8, label=name)
        ax[2].plot(t, np.degrees(res.x[i, :, planar.PHI_L]), color=colors[i], lw=0.8, label=name)
    for a, lab, lim in zip(ax, ("load x [m]", "load z [m]", "load angle [deg]"), ((-1.5, 1.5), (-2, 1.5), (-90, 90))):
        a.set_ylabel(lab)
        a.set_ylim(*lim)
        a.grid(True, alpha=0.3)
    ax[0].legend(fontsize=7, loc="lower left", ncol=4)
    ax[2].set_xlabel("t [s]")
    top = ax[0].secondary_xaxis("top", functions=(lambda s: F0 + SWEEP_RATE * s, lambda f: (f - F0) / SWEEP_RATE))
    top.set_xlabel("instantaneous frequency [Hz]")
    fig.suptitle("Fig. 7 reproduction: chirp tracking of the load (0.2 -> 0.6 Hz)")
    fig.tight_layout()
    fig.savefig(REPORTS / "fig7_chirp.png", dpi=120)
    plt.close(fig)
    # Fig. 8: in the plane, the cycles around 0.45-0.5 Hz
    fig, ax = plt.subplots(figsize=(6, 5))
    m = (freq >= 0.45) & (freq <= 0.5)
    ax.plot(xr[m, planar.XL], xr[m, planar.ZL], "k:", label="nominal")
    for i, name in enumerate(CASES):
        ax.plot(res.x[i, m, planar.XL], res.x[i, m, planar.ZL], color=colors[i], lw=0.8, label=name)
    ax.set_xlabel("load x [m]")
    ax.set_ylabel("load z [m]")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("Fig. 8 reproduction: load in the plane, 0.45-0.5 Hz")
    fig.tight_layout()
    fig.savefig(REPORTS / "fig8_chirp_plane.png", dpi=120)
    plt.close(fig)
    # Fig. 9: quadrotor horizontal motion
    fig, ax = plt.subplots(figsize=(11, 4))
    for i, name in enumerate(CASES[:2]):
        xq = planar.quad_position(res.x[i], HUMMINGBIRD)[:, 0]
        ax.plot(t, xq, color=colors[i], lw=0.8, label=f"quadrotor x, {name}")
    ax.plot(t, planar.quad_position(xr, HUMMINGBIRD)[:, 0], "k:", lw=1, label="nominal quadrotor x")
    ax.set_ylim(-1.5, 1.5)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("quadrotor x [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    top = ax.secondary_xaxis("top", functions=(lambda s: F0 + SWEEP_RATE * s, lambda f: (f - F0) / SWEEP_RATE))
    top.set_xlabel("instantaneous frequency [Hz]")
    ax.set_title("Fig. 9 reproduction: quadrotor horizontal motion")
    fig.tight_layout()
    fig.savefig(REPORTS / "fig9_quad_motion.png", dpi=120)
    plt.close(fig)
    print(f"wrote {REPORTS / 'fig7_chirp.png'}, fig8_chirp_plane.png, fig9_quad_motion.png "
          f"({time.perf_counter() - t_start:.1f} s)")
    return merit


if __name__ == "__main__":
    main()
