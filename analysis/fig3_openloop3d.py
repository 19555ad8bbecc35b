"""Paper Fig. 3: a 3D load trajectory planned with the sinusoidal basis, flown open loop.

Plans a rest-to-rest load trajectory x_L(t) with the paper's sinusoidal basis minimising the
6th derivative (44), maps it through the 3D flatness (Lemma 1, Remark 2: f and M from the load
position up to its 6th derivative, yaw held at 0), integrates the 3D taut model (5)-(10) open
loop with that feedforward (RK4 with projection onto |p| = 1, p.omega = 0, R in SO(3)), and
plots the planned load path against the quadrotor path. Prints the largest deviation of the
simulated load from the plan.

Vehicle: the Hummingbird-like parameters of the paper's Sec. V (m_L 90 g, l 1 m from the
Fig. 5 caption; m_Q 0.5 kg), with J_Q = diag(2.3e-3, 2.3e-3, 4.0e-3) kg m^2 (a Hummingbird-class
estimate: the paper gives no inertia).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from slung_ctrl import Vehicle
from slung_ctrl.flatness import spatial as flat3d
from slung_ctrl.models import spatial
from slung_ctrl.trajectory import minimum_derivative

REPORTS = Path(__file__).resolve().parents[1] / "reports"
VEHICLE = Vehicle(quad_mass=0.5, load_mass=0.09, cable_length=1.0, quad_inertia=np.diag([2.3e-3, 2.3e-3, 4.0e-3]))
WAYPOINTS = np.array([[0.0, 0.0, 0.0], [1.0, 0.8, 0.4], [2.0, 0.0, 0.8]])  # load positions [m]
DURATIONS = np.array([2.5, 2.5])                                           # [s]


def run(dt: float = 1e-3, plot: bool = True) -> dict:
    """Plan, fly open loop and compare; returns the figures of merit."""
    traj = minimum_derivative(WAYPOINTS, DURATIONS, order=6, basis="sinusoidal")
    T = traj.duration
    n = int(round(T / dt))
    # the RK4 stage times lie on the half-step grid: evaluate the feedforward there once
    t_half = np.linspace(0.0, T, 2 * n + 1)
    yaw = np.zeros((t_half.size, 3))
    x_ff, u_ff = flat3d.state_and_input(traj.flat(t_half), yaw, VEHICLE, t=t_half)
    half = 0.5 * T / n

    def u_fn(t, x):
        return u_ff[int(round(float(t) / half))]

    t_grid = t_half[::2]
    xs = spatial.integrate(x_ff[0], u_fn, t_grid, VEHICLE)
    plan_load = traj(t_grid)
    load_dev = np.linalg.norm(xs[:, spatial.IX_L] - plan_load, axis=-1)
    quad_plan = flat3d.flag(traj.flat(t_grid), np.zeros((t_grid.size, 3)), VEHICLE).x_Q[:, 0]
    quad_sim = spatial.quad_position(xs, VEHICLE)
    out = {
        "duration_s": float(T),
        "dt_s": dt,
        "max_load_deviation_m": float(load_dev.max()),
        "max_quad_deviation_m": float(np.linalg.norm(quad_sim - quad_plan, axis=-1).max()),
        "max_thrust_N": float(u_ff[:, 0].max()),
        "max_moment_Nm": float(np.abs(u_ff[:, 1:]).max()),
        "cost": float(traj.cost),
    }
    if plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        REPORTS.mkdir(exist_ok=True)
        fig = plt.figure(figsize=(7, 5.5))
        ax = fig.add_subplot(projection="3d")
        ax.plot(*plan_load.T, "b-", lw=2.5, label="planned load $x_L$")
        ax.plot(*xs[:, spatial.IX_L].T, "c--", lw=1, label="simulated load (open loop)")
        ax.plot(*quad_sim.T, "r-", lw=1.5, label="quadrotor $x_Q$")
        for k in range(0, t_grid.size, max(1, t_grid.size // 12)):
            ax.plot(*np.stack([xs[k, spatial.IX_L], quad_sim[k]]).T, color="0.6", lw=0.7)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        ax.set_title(f"Fig. 3: open-loop flatness feedforward, max load deviation {load_dev.max():.1e} m")
        ax.legend(loc="upper left", fontsize=8)
        fig.tight_layout()
        fig.savefig(REPORTS / "fig3_openloop3d.png", dpi=120)
        plt.close(fig)
        (REPORTS / "fig3_openloop3d.json").write_text(json.dumps(out, indent=2))
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dt", type=float, default=1e-3, help="RK4 step [s] (default 1e-3)")
    p.add_argument("--no-plot", action="store_true", help="skip the figure")
    a = p.parse_args(argv)
    out = run(a.dt, plot=not a.no_plot)
    for k, v in out.items():
        print(f"{k:>24}: {v:.6g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
