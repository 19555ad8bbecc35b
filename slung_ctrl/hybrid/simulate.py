"""The hybrid system of paper Sec. II-B and Definition 1 (21): taut <-> slack cable.

Modes and maps (planar and 3D alike):

* taut (``x`` in the taut chart), guard S_1: the tension T(x, u) reaches 0 while falling;
  reset Delta_1 = ``taut_to_slack`` (a change of coordinates, no jump).
* slack (``xs``: load and quadrotor as separate bodies, (11)-(16)), guard S_2: the distance
  |x_L - x_Q| reaches l while the load separates; reset Delta_2 = ``impact`` (an impulse along
  the cable that conserves total linear momentum) followed by ``slack_to_taut``.

Event times are located by root finding (Brent's method on the length of a fractional RK4
step from the start of the step), not at the next grid point, so the event is that of the
integrator's own continuous extension to ~1e-13 s.

The integrator here is for single runs (planning, open-loop checks); the batched closed-loop
simulator lives in :mod:`slung_ctrl.sim`. :func:`simulate_plan` flies a plan's feedforward open
loop through it and :func:`compare_simulation` measures the run against the plan (planar and 3D
alike: the plan's geometry names the model and the state layout).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import ModuleType
from typing import Callable

import numpy as np

from ..errors import ConfigError, ShapeError
from ..models import planar, spatial
from ..models.integrators import rk4_step
from ..params import Vehicle
from .obstacles import clearances
from .phases import positive

__all__ = ["HybridModel", "HybridTrajectory", "Event", "planar_model", "spatial_model", "rk4_step",
           "simulate_hybrid", "simulate_plan", "compare_simulation"]

TAUT, SLACK = "taut", "slack"
_EVENT_XTOL = 1e-13  # [s] event-time tolerance of the root finder


@dataclass(frozen=True, slots=True)
class HybridModel:
    """The functions of one model (planar or 3D) that the hybrid integrator needs.

    Attributes
    ----------
    name : str
        ``"planar"`` or ``"spatial"``; also picks where v_L sits in a slack state when an
        impulse is measured.
    module : module
        :mod:`slung_ctrl.models.planar` or :mod:`slung_ctrl.models.spatial`: ``rhs``,
        ``rhs_slack``, ``tension``, ``cable_gap``, ``taut_to_slack``, ``impact``,
        ``slack_to_taut``, ``energy_slack`` and optionally ``project`` / ``project_slack``.
    n_x : int
        Size of the taut-chart state.
    n_xs : int
        Size of the slack state (load and quadrotor as separate bodies).
    """

    name: str
    module: ModuleType
    n_x: int
    n_xs: int

    def rhs(self, mode: str) -> Callable:
        """The right-hand side ``f(x, u, vehicle)`` of a mode.

        Parameters
        ----------
        mode : {"taut", "slack"}
            The mode; anything but ``"taut"`` selects the slack dynamics.

        Returns
        -------
        callable
            ``module.rhs`` (taut) or ``module.rhs_slack`` (slack, (11)-(16)).
        """
        return self.module.rhs if mode == TAUT else self.module.rhs_slack

    def project(self, mode: str, x: np.ndarray) -> np.ndarray:
        """Projection back onto the constraint manifold after a step (identity in the plane).

        Parameters
        ----------
        mode : {"taut", "slack"}
            The mode whose coordinates ``x`` is in.
        x : np.ndarray
            State after an RK4 step, ``(n_x,)`` taut or ``(n_xs,)`` slack.

        Returns
        -------
        np.ndarray
            ``module.project`` / ``module.project_slack`` of ``x`` (e.g. |p| = 1, R in SO(3));
            ``x`` itself when the model defines none.
        """
        fn = getattr(self.module, "project" if mode == TAUT else "project_slack", None)
        return x if fn is None else fn(x)

    def to_slack(self, x: np.ndarray, vehicle: Vehicle) -> np.ndarray:
        """The taut-chart state in slack coordinates (reset Delta_1, a change of coordinates).

        Parameters
        ----------
        x : np.ndarray
            Taut state ``(n_x,)``.
        vehicle : Vehicle
            Parameters (the cable length places the quadrotor).

        Returns
        -------
        np.ndarray
            Slack state ``(n_xs,)``.
        """
        return self.module.taut_to_slack(x, vehicle)


def planar_model() -> HybridModel:
    """Hybrid description of the planar model, :mod:`slung_ctrl.models.planar`.

    Returns
    -------
    HybridModel
        ``name="planar"``, ``n_x = N_X``, ``n_xs = N_XS`` of the planar model.
    """
    return HybridModel("planar", planar, planar.N_X, planar.N_XS)


def spatial_model() -> HybridModel:
    """Hybrid description of the 3D model, :mod:`slung_ctrl.models.spatial`.

    Returns
    -------
    HybridModel
        ``name="spatial"``, ``n_x = N_X``, ``n_xs = N_XS`` of the 3D model.
    """
    return HybridModel("spatial", spatial, spatial.N_X, spatial.N_XS)


@dataclass(frozen=True, slots=True)
class Event:
    """A mode switch at time ``t``: ``kind`` is "slack" (tension lost) or "taut" (re-tension).

    Attributes
    ----------
    t : float
        Located event time [s].
    kind : str
        ``"slack"`` (tension lost, guard S_1), ``"taut"`` (re-tension, guard S_2 then
        Delta_2), ``"bounce"`` (re-tension with restitution > 0: the load rebounds and the cable
        is slack again) or ``"graze"`` (taut with no tension after the impulse: stays slack).
    state_before : np.ndarray
        State just before the switch, in the coordinates of the mode before it.
    state_after : np.ndarray
        State just after the switch, in the coordinates of the mode after it.
    impulse : float
        Cable impulse at a re-tension, m_L |Delta v_L| [N s]; 0 at a release.
    energy_lost : float
        Kinetic energy dissipated by the jerk [J]; 0 at a release.
    """

    t: float
    kind: str
    state_before: np.ndarray
    state_after: np.ndarray
    impulse: float = 0.0
    energy_lost: float = 0.0


@dataclass(frozen=True, slots=True)
class HybridTrajectory:
    """A hybrid run sampled on the time grid.

    Attributes
    ----------
    t : (T,) array
        Grid times [s].
    xs : (T, n_xs) array
        The state in the slack coordinates (load and quadrotor as separate bodies) at every
        time, whatever the mode: ``taut_to_slack`` is an embedding, so nothing is lost.
    mode : (T,) array of str
        "taut" or "slack" at each grid time.
    events : tuple of Event
        The located mode switches, in time order.
    model : str
        Name of the :class:`HybridModel` that produced the run (``"planar"`` or ``"spatial"``).
    """

    t: np.ndarray
    xs: np.ndarray
    mode: np.ndarray
    events: tuple = field(default_factory=tuple)
    model: str = "planar"

    def slack_intervals(self) -> list[tuple[float, float]]:
        """(start, end) of each zero-tension phase, from the located event times.

        Returns
        -------
        list of (float, float)
            [s]; a slack phase still open at the end of the run ends at ``t[-1]``. Bounce and graze
            events neither open nor close an interval.
        """
        out, start = [], None
        for ev in self.events:
            if ev.kind == SLACK:
                start = ev.t
            elif ev.kind == TAUT and start is not None:
                out.append((start, ev.t))
                start = None
        if start is not None:
            out.append((start, float(self.t[-1])))
        return out


def _guard(model: HybridModel, mode: str, x: np.ndarray, t: float, u_fn: Callable, vehicle: Vehicle) -> float:
    if mode == TAUT:
        return float(model.module.tension(x, u_fn(t, x, mode), vehicle))
    return float(model.module.cable_gap(x, vehicle))


def simulate_hybrid(
    vehicle: Vehicle,
    x0: np.ndarray,
    u_fn: Callable,
    t_grid: np.ndarray,
    *,
    model: HybridModel | None = None,
    mode0: str = TAUT,
    restitution: float = 0.0,
    max_events: int = 1000,
) -> HybridTrajectory:
    """Integrate the hybrid system on a fixed grid with located mode switches.

    Parameters
    ----------
    vehicle : Vehicle
    x0 : array
        Initial state in the coordinates of ``mode0`` (taut chart ``(n_x,)`` or slack ``(n_xs,)``).
    u_fn : callable ``u_fn(t, x, mode) -> u``
        Input law (feedforward or feedback); ``x`` is in the current mode's coordinates.
    t_grid : (T,) array
        Strictly increasing times [s]; each interval is one RK4 step.
    model : HybridModel, optional
        ``planar_model()`` (default) or ``spatial_model()``.
    mode0 : "taut" or "slack"
    restitution : float
        Coefficient of restitution of the cable jerk, in [0, 1]; 0 (inelastic) by default.
    max_events : int
        Guard against Zeno chattering (e > 0): more events than this raise ConfigError.

    Returns
    -------
    HybridTrajectory
        The state at every grid time in slack coordinates, the mode there and the located
        events (a taut start without tension switches to slack at ``t_grid[0]``).

    Raises
    ------
    ConfigError
        ``t_grid`` is not strictly increasing with >= 2 times, ``mode0`` is unknown, ``x0``
        has the wrong shape, or more than ``max_events`` switches occur.
    """
    from scipy.optimize import brentq  # lazy: keeps `import slung_ctrl` fast

    model = planar_model() if model is None else model
    t_grid = np.asarray(t_grid, dtype=float)
    if t_grid.ndim != 1 or t_grid.size < 2 or not np.all(np.diff(t_grid) > 0):
        raise ConfigError(f"`t_grid` must be a strictly increasing 1-D array of >= 2 times, got shape {t_grid.shape}.")
    if mode0 not in (TAUT, SLACK):
        raise ConfigError(f"`mode0` must be 'taut' or 'slack', got {mode0!r}.")
    x = np.array(x0, dtype=float)
    n0 = model.n_x if mode0 == TAUT else model.n_xs
    if x.shape != (n0,):
        raise ShapeError(f"`x0` must have shape ({n0},) for mode {mode0!r}, got {x.shape}.")
    mode = mode0
    mod = model.module
    xs_out = np.empty((t_grid.size, model.n_xs))
    modes = np.empty(t_grid.size, dtype=object)
    events: list[Event] = []

    def step(x, t, h, mode):
        f_rhs = model.rhs(mode)
        fx = lambda tt, xx: f_rhs(xx, u_fn(tt, xx, mode), vehicle)  # noqa: E731
        return model.project(mode, rk4_step(fx, x, t, h))

    def record(i, x, mode):
        xs_out[i] = x if mode == SLACK else model.to_slack(x, vehicle)
        modes[i] = mode

    # A taut start with no tension switches at once (the cable cannot push).
    if mode == TAUT and _guard(model, mode, x, t_grid[0], u_fn, vehicle) <= 0.0:
        xs = mod.taut_to_slack(x, vehicle)
        events.append(Event(float(t_grid[0]), SLACK, x.copy(), xs.copy()))
        x, mode = xs, SLACK
    record(0, x, mode)

    for i in range(t_grid.size - 1):
        t, t_end = float(t_grid[i]), float(t_grid[i + 1])
        while True:
            h = t_end - t
            x_new = step(x, t, h, mode)
            g0 = _guard(model, mode, x, t, u_fn, vehicle)
            g1 = _guard(model, mode, x_new, t_end, u_fn, vehicle)
            # taut: tension falls through 0; slack: the gap rises through 0 (the load separates)
            crossed = (g0 > 0.0 >= g1) if mode == TAUT else (g0 < 0.0 <= g1)
            if not crossed:
                x = x_new
                break
            if len(events) >= max_events:
                raise ConfigError(f"more than `max_events`={max_events} mode switches (Zeno chattering?).")
            gs = lambda s: _guard(model, mode, step(x, t, s, mode), t + s, u_fn, vehicle)  # noqa: E731
            s = h if g1 == 0.0 else brentq(gs, 0.0, h, xtol=_EVENT_XTOL, rtol=4 * np.finfo(float).eps)
            x_ev = step(x, t, s, mode)
            t = t + s
            if mode == TAUT:
                xs = mod.taut_to_slack(x_ev, vehicle)
                events.append(Event(t, SLACK, x_ev.copy(), xs.copy()))
                x, mode = xs, SLACK
            else:
                x, mode, ev = _retension(model, vehicle, x_ev, t, u_fn, restitution)
                events.append(ev)
            if t_end - t <= _EVENT_XTOL:
                break
        record(i + 1, x, mode)
    return HybridTrajectory(t_grid.copy(), xs_out, modes.astype(str), tuple(events), model.name)


def _retension(model: HybridModel, vehicle: Vehicle, xs: np.ndarray, t: float, u_fn: Callable,
               restitution: float) -> tuple[np.ndarray, str, Event]:
    """Apply Delta_2 at a located re-tension: the impulse, then the taut chart if it holds."""
    mod = model.module
    after = mod.impact(xs, vehicle, restitution)
    energy = mod.energy_slack
    lost = float(energy(xs, vehicle) - energy(after, vehicle))
    # impulse magnitude from the load's velocity jump, m_L |dv_L|
    v_load = slice(5, 7) if model.name == "planar" else slice(3, 6)
    imp = float(np.linalg.norm(after[v_load] - xs[v_load]) * vehicle.load_mass)
    if restitution > 0.0:
        # the load rebounds inwards: the cable is slack again at once
        return after, SLACK, Event(t, "bounce", xs.copy(), after.copy(), imp, lost)
    x = mod.slack_to_taut(after, vehicle)
    if float(mod.tension(x, u_fn(t, x, TAUT), vehicle)) <= 0.0:
        # taut with zero radial speed but no tension: it stays slack (grazing contact)
        return after, SLACK, Event(t, "graze", xs.copy(), after.copy(), imp, lost)
    return x, TAUT, Event(t, TAUT, xs.copy(), x.copy(), imp, lost)


# ------------------------------------------------------------------------------- plans

def simulate_plan(plan, dt: float = 1e-3, *, restitution: float = 0.0) -> HybridTrajectory:
    """Fly a plan's feedforward inputs open loop through the hybrid model.

    Parameters
    ----------
    plan : HybridPlan or HybridPlan3D
        Its geometry names the model (:func:`planar_model` / :func:`spatial_model`).
    dt : float
        Largest RK4 step [s] of the uniform grid; the taut -> slack and slack -> taut events are
        located inside steps by Brent's method (:func:`simulate_hybrid`).
    restitution : float
        Coefficient of restitution of the cable jerk, in [0, 1].

    Returns
    -------
    HybridTrajectory
        From the plan's initial taut state; states in the model's slack coordinates.
    """
    dt = positive("dt", dt)
    n = max(1, int(np.ceil(plan.duration / dt - 1e-9)))    # the step never exceeds dt
    t_grid = np.linspace(0.0, plan.duration, n + 1)
    return simulate_hybrid(plan.vehicle, plan.initial_state(), plan.input_function(t_grid), t_grid,
                           model=plan.geometry.hybrid_model, restitution=restitution)


def compare_simulation(plan, sim: HybridTrajectory) -> dict:
    """Plan-versus-simulation figures of merit for a HybridTrajectory on its own grid.

    Returns a dict with the largest load / quadrotor position deviations before the first
    planned impact and after it [m], the planned and simulated slack intervals and their
    largest endpoint difference [s], momentum conservation at every simulated impact [N s],
    and the obstacle clearances along the simulated path [m]. For a 3D plan
    (``geometry.certify_clearances``) also ``sim_clearances_certified_m``: the clearance minus
    half the largest displacement between grid samples, a lower bound of the clearance along the
    whole continuous path (a signed distance is 1-Lipschitz; between samples each body stays
    within half a step's chord of one of them, up to O(dt^2) curvature), and ``sim_grid_dt_s``.

    Parameters
    ----------
    plan : HybridPlan or HybridPlan3D
        The plan; its geometry names the model and the state layout.
    sim : HybridTrajectory
        A run of that plan's model (e.g. :func:`simulate_plan`), its grid inside
        ``[0, plan.duration]``.

    Returns
    -------
    dict
        ``max_load_dev_before_impact_m``, ``max_quad_dev_before_impact_m``,
        ``max_load_dev_after_impact_m``, ``max_quad_dev_after_impact_m`` [m] (before / after
        the first planned catch); ``plan_slack_intervals``, ``sim_slack_intervals`` [s];
        ``slack_interval_error_s`` (inf when the counts differ or there is none);
        ``impact_momentum_error_Ns`` (largest component of the change of m_L v_L + m_Q v_Q at
        each simulated re-tension); ``sim_clearances_m`` (``"<obstacle> <body>"`` -> smallest
        clearance); for a 3D plan ``sim_clearances_certified_m`` and ``sim_grid_dt_s``; and
        ``sim_events``, a list of ``(t, kind)``.
    """
    v, geo = plan.vehicle, plan.geometry
    smp = plan.sample(sim.t)
    xl, xq = geo.positions(sim.xs)
    dl = np.linalg.norm(xl - smp.x_L, axis=-1)
    dq = np.linalg.norm(xq - smp.x_Q, axis=-1)
    catches = [e.t for e in plan.events if e.kind == TAUT]
    t_imp = catches[0] if catches else np.inf
    before = sim.t < t_imp
    sim_iv, plan_iv = sim.slack_intervals(), plan.slack_intervals()
    iv_err = (float(np.max(np.abs(np.array(sim_iv) - np.array(plan_iv))))
              if len(sim_iv) == len(plan_iv) and sim_iv else float("inf"))
    iv_l, iv_q = geo.velocity_index
    mom = []
    for ev in sim.events:
        if ev.kind != TAUT:
            continue
        b, a = ev.state_before, ev.state_after
        a = geo.model.taut_to_slack(a, v) if a.size == geo.model.N_X else a
        pb = v.load_mass * b[iv_l] + v.quad_mass * b[iv_q]
        pa = v.load_mass * a[iv_l] + v.quad_mass * a[iv_q]
        mom.append(float(np.max(np.abs(pb - pa))))
    taut = sim.mode == TAUT
    step_l = np.max(np.linalg.norm(np.diff(xl, axis=0), axis=-1)) if xl.shape[0] > 1 else 0.0
    step_q = np.max(np.linalg.norm(np.diff(xq, axis=0), axis=-1)) if xq.shape[0] > 1 else 0.0
    clear, cert = {}, {}
    for o in plan.obstacles:
        for body, vals in clearances(o, xl, xq, taut, plan.load_radius, plan.quad_radius).items():
            finite = vals[np.isfinite(vals)]
            c = float(finite.min()) if finite.size else float("inf")
            clear[f"{o.name} {body}"] = c
            half = 0.5 * max(step_l, step_q) if body == "cable" else 0.5 * (step_l if body == "load" else step_q)
            cert[f"{o.name} {body}"] = c - half
    out = {
        "max_load_dev_before_impact_m": float(dl[before].max()) if np.any(before) else 0.0,
        "max_quad_dev_before_impact_m": float(dq[before].max()) if np.any(before) else 0.0,
        "max_load_dev_after_impact_m": float(dl[~before].max()) if np.any(~before) else 0.0,
        "max_quad_dev_after_impact_m": float(dq[~before].max()) if np.any(~before) else 0.0,
        "plan_slack_intervals": [list(iv) for iv in plan_iv],
        "sim_slack_intervals": [list(iv) for iv in sim_iv],
        "slack_interval_error_s": iv_err,
        "impact_momentum_error_Ns": mom,
        "sim_clearances_m": clear,
    }
    if geo.certify_clearances:
        out["sim_clearances_certified_m"] = cert
        out["sim_grid_dt_s"] = float(np.max(np.diff(sim.t))) if sim.t.size > 1 else 0.0
    out["sim_events"] = [(float(e.t), e.kind) for e in sim.events]
    return out
