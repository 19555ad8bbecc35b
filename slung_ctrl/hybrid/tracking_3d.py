"""Closed-loop 3D flight of a planned hybrid trajectory (taut and slack phases), beyond the paper.

The 3D counterpart of :mod:`.tracking`, same structure: the 3D geometric
cascade :func:`slung_ctrl.control.spatial.control3d` tracks the load while the cable is taut and
the *planned* tension is at least ``switch_tension``; elsewhere (slack, or near the switches,
where p_d = -A/|A| of (36) degenerates as A -> 0) a geometric quadrotor-position law tracks the
slack phase's flat output x_Q (Definition 1)::

    F_d = F^d + m_Q (-k_p e_Q - k_d edot_Q),   b3_c = F_d / |F_d|,   f = max(F_d . R e3, 0),

with F^d = f^d R^d e3 the plan's thrust vector, R_c from b3_c and the planned yaw
(:func:`slung_ctrl.control.spatial.attitude_command`) and tier 1 on SO(3)
(:func:`slung_ctrl.control.spatial.quad_attitude_tier3d`) tracking R_c with the plan's Omega^d
and Omegadot^d = J^-1 (M^d - Omega^d x J Omega^d) (16) as feedforward. In the vertical plane
this is the planar law of :func:`.tracking.fly_plan`. A slack simulated
cable always uses the x_Q law, so an early or late simulated switch is flown by the law that
does not need the cable.
"""

from __future__ import annotations

import numpy as np

from ..control.spatial import Feedforward3D, attitude_command, control3d, quad_attitude_tier3d
from ..errors import ConfigError
from ..models import spatial as _m
from ..models.spatial import cross, dot, matvec
from ..params import Gains
from .simulate import HybridTrajectory, simulate_hybrid, spatial_model
from .spatial import HybridPlan3D
from .tracking import SLACK_PD, SWITCH_TENSION, stage_lookup, tension_along, time_grid

__all__ = ["fly_plan_3d", "quad_position_law", "tension_along_3d", "SWITCH_TENSION", "SLACK_PD"]


def quad_position_law(xs: np.ndarray, x_q_d: np.ndarray, v_q_d: np.ndarray, thrust_d: np.ndarray, R_d: np.ndarray,
                      Omega_d: np.ndarray, Omegadot_d: np.ndarray, yaw_d: np.ndarray, gains_q: tuple,
                      slack_pd: tuple, vehicle, errors: str = "geodesic") -> np.ndarray:
    """The geometric quadrotor-position law (module docstring), vectorised.

    Parameters
    ----------
    xs : (..., 24) array
        Slack-coordinate state, :mod:`slung_ctrl.models.spatial` order.
    x_q_d, v_q_d : (..., 3) arrays
        Planned quadrotor position [m] and velocity [m/s].
    thrust_d : (...) array
        Planned f^d [N].
    R_d : (..., 3, 3) array
        Planned attitude (F^d = f^d R^d e3).
    Omega_d, Omegadot_d : (..., 3) arrays
        Planned body rate [rad/s] and its derivative [rad/s^2] (tier-1 feedforward).
    yaw_d : (...) array
        Planned heading psi [rad].
    gains_q : (k_p^Q, k_d^Q)
        Tier-1 gains [1/s^2, 1/s].
    slack_pd : (k_p, k_d)
        Position gains per unit mass [1/s^2, 1/s].
    vehicle : Vehicle
    errors : "geodesic" or "chordal"
        Tier-1 attitude error (:func:`slung_ctrl.control.spatial.quad_attitude_tier3d`).

    Returns
    -------
    (..., 4) array
        u = [f, M_1, M_2, M_3].
    """
    kp, kd = slack_pd
    R = xs[..., _m.IS_R].reshape(xs.shape[:-1] + (3, 3))
    e = xs[..., _m.IS_X_Q] - x_q_d
    ed = xs[..., _m.IS_V_Q] - v_q_d
    F_d = (np.asarray(thrust_d)[..., None] * np.asarray(R_d)[..., :, 2]
           + np.asarray(vehicle.quad_mass)[..., None] * (-kp * e - kd * ed))
    b3_c = F_d / np.sqrt(dot(F_d, F_d))[..., None]
    f = np.maximum(dot(F_d, R[..., :, 2]), 0.0)          # a rotor cannot pull
    R_c = attitude_command(b3_c, yaw_d)
    M, _, _ = quad_attitude_tier3d(R, xs[..., _m.IS_OMEGA_Q], R_c, Omega_d, Omegadot_d, gains_q,
                                   vehicle.inertia_matrix, errors)
    return np.concatenate([f[..., None], M], axis=-1)


def _references(plan, t: np.ndarray) -> tuple[dict, Feedforward3D]:
    """Plan quantities at times t (M,) and the cascade feedforward (NaN outside taut phases)."""
    smp = plan.sample(t)
    M = t.size
    J = plan.vehicle.inertia_matrix
    # Omegadot^d from (16), exact in taut and slack phases alike
    domega_q = np.linalg.solve(J, (smp.moment - cross(smp.Omega, matvec(J, smp.Omega))).T).T
    ref = {"tension": smp.tension, "x_Q": smp.x_Q, "v_Q": smp.v_Q, "thrust": smp.thrust, "R": smp.R,
           "Omega": smp.Omega, "Omegadot": domega_q, "yaw": smp.yaw[:, 0]}
    nan = lambda *core: np.full((M,) + core, np.nan)  # noqa: E731
    kw = {n: nan(3) for n in ("x_l", "v_l", "a_l", "a_q", "p", "omega", "domega", "Omega", "Omegadot", "moment")}
    kw.update(R=nan(3, 3), yaw=smp.yaw[:, 0].copy(), thrust=nan(), state=nan(_m.N_X))
    for sel, fl in smp.flags:
        part = Feedforward3D.from_flag(fl)
        for name in kw:
            if name != "yaw":
                kw[name][sel] = getattr(part, name)
    return ref, Feedforward3D(**kw)


def fly_plan_3d(plan, gains: Gains, dt: float = 1e-3, *, slack_pd: tuple = SLACK_PD,
                switch_tension: float = SWITCH_TENSION, x0: np.ndarray | None = None, split: str,
                errors: str = "geodesic", t_end: float | None = None):
    """Fly a :class:`slung_ctrl.hybrid.HybridPlan3D` closed loop in 3D.

    Parameters
    ----------
    plan : HybridPlan3D
        Its ``sample`` gives the cascade's flat feedforward (taut phases), the quadrotor
        reference and the planned tension.
    gains, slack_pd, switch_tension, split
        As :func:`.tracking.fly_plan`.
    dt : float
        RK4 step [s] (uniform grid of step <= dt); events located inside steps by Brent's method
        (:func:`.simulate.simulate_hybrid` with ``model=spatial_model()``).
    x0 : (24,) array, optional
        Initial taut state (default: the plan's).
    errors : "geodesic" or "chordal"
        Attitude errors (:mod:`slung_ctrl.control.spatial`).
    t_end : float, optional
        Stop at this time [s] (default: the plan's duration).

    Returns
    -------
    (HybridTrajectory, callable)
        The run and the input law ``u_fn(t, x, mode)`` that flew it.
    """
    if not isinstance(plan, HybridPlan3D):
        raise ConfigError(f"`plan` must be a HybridPlan3D, got {type(plan).__name__}.")
    if not (np.isfinite(dt) and dt > 0.0):
        raise ConfigError(f"`dt` must be a finite step > 0 s, got {dt!r}.")
    horizon = plan.duration if t_end is None else float(t_end)
    if not (0.0 < horizon <= plan.duration):
        raise ConfigError(f"`t_end` must be in (0, {plan.duration:.6g}] s (the plan's duration), got {t_end!r}.")
    v = plan.vehicle
    t_grid = time_grid(horizon, dt)
    refs = stage_lookup(t_grid, lambda tt: _references(plan, tt))

    def u_fn(t, x, mode):
        (ref, ff), i = refs(t)
        if mode == "taut" and ref["tension"][i] >= switch_tension:
            u, _ = control3d(x, ff.take(i), gains, v, split=split, errors=errors)
            return u
        xs = _m.taut_to_slack(x, v) if mode == "taut" else x
        return quad_position_law(xs, ref["x_Q"][i], ref["v_Q"][i], ref["thrust"][i], ref["R"][i], ref["Omega"][i],
                                 ref["Omegadot"][i], ref["yaw"][i], gains.quad_attitude, slack_pd, v, errors)

    x0 = plan.initial_state() if x0 is None else np.asarray(x0, dtype=float)
    return simulate_hybrid(v, x0, u_fn, t_grid, model=spatial_model()), u_fn


def tension_along_3d(sim: HybridTrajectory, u_fn, vehicle) -> np.ndarray:
    """(T,) cable tension [N] of a simulated 3D run under the input law that flew it (0 when slack).

    Parameters
    ----------
    sim : HybridTrajectory
        The simulated 3D run (states in slack coordinates).
    u_fn : callable
        ``u_fn(t, x, mode) -> u``, the input law of the run.
    vehicle : Vehicle
        Parameters.

    Returns
    -------
    np.ndarray
        Tension T ``(T,)`` [N] at the grid times; 0 where the run is slack.
    """
    return tension_along(sim, u_fn, vehicle, model=_m)
