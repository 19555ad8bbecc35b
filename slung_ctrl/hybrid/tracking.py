"""Closed-loop flight of a planned hybrid trajectory (taut and slack phases), planar model.

The paper's cascade (25), (29), (35)-(38) tracks the load while the cable is taut; it cannot fly
the slack phase (the load is then not actuated) nor the instants around the switches, where
its load-attitude reference p_d = -A/|A| (36) degenerates as the tension A -> 0. There the
quadrotor position x_Q (the slack phase's flat output, Definition 1) is tracked instead:

    F_d = F^d + m_Q (-k_p e_Q - k_d edot_Q),   f = F_d . R e3,   phi_c = atan2(-F_d,x, F_d,z),

with F^d = f^d R^d e3 the plan's thrust vector and phi_c tracked by the tier-1 law (25). The
switch between the two laws is made on the *planned* tension (below ``switch_tension``) and on
the *simulated* mode (a slack cable always uses the x_Q law), so an early or late simulated
switch is handled by the law that does not need the cable.
"""

from __future__ import annotations

import numpy as np

from ..control.cascade import Feedforward, control, wrap_angle
from ..models import planar
from .simulate import HybridTrajectory, simulate_hybrid
from ..params import Gains

__all__ = ["fly_plan", "stage_times", "stage_lookup", "time_grid", "tension_along", "SWITCH_TENSION", "SLACK_PD"]

#: [N] planned tension below which the x_Q law flies instead of the cascade (see module docstring).
SWITCH_TENSION = 0.3
#: (k_p [1/s^2], k_d [1/s]) of the quadrotor-position law, per unit mass: a 5 rad/s, zeta 1 loop.
SLACK_PD = (25.0, 10.0)


def stage_times(t_grid: np.ndarray) -> np.ndarray:
    """Every time at which RK4 on ``t_grid`` evaluates the input (steps' ends and midpoints).

    Parameters
    ----------
    t_grid : np.ndarray
        The integrator's grid ``(T,)`` [s], increasing.

    Returns
    -------
    np.ndarray
        Sorted unique times [s]: the grid, ``t_i + h/2`` and ``t_i + h`` formed as RK4 forms them
        (``t_i + h`` may differ from ``t_{i+1}`` in the last bit).
    """
    t = np.asarray(t_grid, dtype=float)
    t0, h = t[:-1], np.diff(t)
    # the stage times exactly as RK4 forms them (t0 + h may differ from t1 in the last bit)
    return np.unique(np.concatenate([t, t0 + 0.5 * h, t0 + h]))


def time_grid(horizon: float, dt: float) -> np.ndarray:
    """Uniform RK4 grid over [0, horizon] whose step does not exceed ``dt``.

    Parameters
    ----------
    horizon : float
        End time [s].
    dt : float
        Largest step [s], > 0.

    Returns
    -------
    np.ndarray
        ``(n + 1,)`` times from 0 to ``horizon`` [s], n = ceil(horizon / dt) >= 1.
    """
    n = max(1, int(np.ceil(horizon / dt - 1e-9)))
    return np.linspace(0.0, horizon, n + 1)


def stage_lookup(t_grid: np.ndarray, evaluate):
    """The references at every RK4 stage time of ``t_grid``, evaluated once (vectorised).

    Parameters
    ----------
    t_grid : np.ndarray
        The integrator's grid ``(T,)`` [s].
    evaluate : callable
        ``evaluate(times) -> table``: the references for an array of times (a table indexed by
        the row of a time).

    Returns
    -------
    callable
        ``lookup(t) -> (table, i)``: the precomputed table and the row of t, or a fresh one-row
        table (row 0) for a time off the grid (the event location's fractional steps).
    """
    keys = stage_times(t_grid)
    table = evaluate(keys)
    index = {float(k): i for i, k in enumerate(keys)}

    def lookup(t):
        i = index.get(float(t))
        return (table, i) if i is not None else (evaluate(np.array([float(t)])), 0)

    return lookup


def fly_plan(plan, gains: Gains, dt: float = 1e-3, *, slack_pd: tuple = SLACK_PD,
             switch_tension: float = SWITCH_TENSION, x0: np.ndarray | None = None, split: str):
    """Fly a planar :class:`slung_ctrl.hybrid.HybridPlan` closed loop.

    Parameters
    ----------
    plan : HybridPlan
        Planar plan (its ``taut_flag`` gives the cascade's flat feedforward, its ``sample`` the
        quadrotor reference and the planned tension).
    gains : Gains
        Cascade gains; tier 1 (k_p^Q, k_d^Q) also tracks the attitude command of the x_Q law.
    dt : float
        RK4 step [s]; events are located inside steps (Brent), see ``simulate_hybrid``.
    slack_pd : (float, float)
        (k_p, k_d) of the x_Q law [1/s^2, 1/s].
    switch_tension : float
        Planned tension [N] below which the x_Q law flies.
    x0 : (8,) array, optional
        Initial taut state (default: the plan's).
    split : "paper" or "mass_weighted"
        Tier-3 feedback split of the cascade (erratum P3-5); required.

    Returns
    -------
    (HybridTrajectory, callable)
        The run and the input law ``u_fn(t, x, mode)`` that flew it.
    """
    v = plan.vehicle
    t_grid = time_grid(plan.duration, dt)
    refs = stage_lookup(t_grid, lambda tt: (Feedforward.from_flag(plan.taut_flag(tt)), plan.sample(tt)))
    kp_q, kd_q = gains.quad_attitude
    kp, kd = slack_pd

    def u_fn(t, x, mode):
        (ff, ref), i = refs(t)
        if mode == "taut" and ref.tension[i] >= switch_tension:
            u, _ = control(x, ff.take(i), gains, v, split=split)
            return u
        if mode == "taut":
            x = planar.taut_to_slack(x, v)
        e = x[[planar.S_XQ, planar.S_ZQ]] - ref.x_Q[i]
        ed = x[[planar.S_VXQ, planar.S_VZQ]] - ref.v_Q[i]
        phd = ref.phi_Q[i]
        Fd = ref.thrust[i] * np.array([-np.sin(phd[0]), np.cos(phd[0])]) + v.quad_mass * (-kp * e - kd * ed)
        phi = x[planar.S_PHI_Q]
        f = float(Fd @ np.array([-np.sin(phi), np.cos(phi)]))
        phi_c = np.arctan2(-Fd[0], Fd[1])
        M = v.planar_inertia * (phd[2] - kp_q * wrap_angle(phi - phi_c) - kd_q * (x[planar.S_DPHI_Q] - phd[1]))
        return np.array([max(f, 0.0), M])        # a cable cannot push, a rotor cannot pull

    x0 = plan.initial_state() if x0 is None else x0
    return simulate_hybrid(v, x0, u_fn, t_grid), u_fn


def tension_along(sim: HybridTrajectory, u_fn, vehicle, model=planar) -> np.ndarray:
    """(T,) cable tension [N] of a simulated run under the input law that flew it (0 when slack).

    Parameters
    ----------
    sim : HybridTrajectory
        The simulated run (states in slack coordinates).
    u_fn : callable
        ``u_fn(t, x, mode) -> u``, the input law of the run.
    vehicle : Vehicle
        Parameters.
    model : module, optional
        The module of the run's dynamics (:mod:`slung_ctrl.models.planar`, the default, or
        ``.spatial``): its ``slack_to_taut`` and ``tension``.

    Returns
    -------
    np.ndarray
        Tension T ``(T,)`` [N] at the grid times; 0 where the run is slack.
    """
    T = np.zeros(sim.t.size)
    for i, (t, xs, md) in enumerate(zip(sim.t, sim.xs, sim.mode)):
        if md == "taut":
            x = model.slack_to_taut(xs, vehicle)
            T[i] = float(model.tension(x, u_fn(float(t), x, "taut"), vehicle))
    return T
