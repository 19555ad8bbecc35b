"""The hybrid planner (paper Sec. III, Definition 1): one loop for the planar and the 3D system.

A plan is a sequence of phases taut, slack, taut, ...; :func:`plan` chains them, for a
:class:`.records.Geometry` (:data:`.planar.PLANAR` or :data:`.spatial.SPATIAL`):

* **taut** phases: the flat output is the load position x_L, a minimum-derivative piecewise
  polynomial (44) (:func:`slung_ctrl.trajectory.minimum_derivative`, exact direct solve);
  inputs, state and tension from the flatness of the model (Lemma 1).
* **release** (guard S_1, taut -> slack): the end of a taut phase satisfies S_1 in flat outputs,
  xddot_L(t_1) = -g e3, with a chosen jerk x_L^(3)(t_1) != 0 that fixes the cable direction
  p(t_1) = x_L^(3)/|x_L^(3)| (the limit of p = -a/|a|, see :mod:`.jets`). The slack phase starts
  from the quadrotor's position and velocity and from the thrust-vector jet F = f R e3 of the
  taut side to order k - 3 (x_Q itself is only C^2 there: its jerk jumps by
  (m_L/m_Q) x_L^(3)(t_1) as the cable force's rate vanishes), so attitude and body rate are
  continuous, f is C^(k-3) and M C^(k-5).
* **slack** phases: the flat output is the quadrotor position x_Q (free-quadrotor flatness,
  F = f R e3 = m_Q (xddot_Q + g e3) (14)), a minimum-derivative polynomial from the release jet
  to a chosen re-tension point on the sphere |x_Q - x_L(t_2)| = l with a chosen pre-impact
  velocity; the load flies the ballistic arc (12) fixed at the release.
* **catch** (guard S_2, reset Delta_2): the model's ``impact`` (inelastic) maps the pre-impact
  state to the post-impact one; both velocities jump (total momentum is conserved), while
  attitude, thrust vector F and F' stay continuous. The next taut phase starts from the
  post-impact flat jet (:func:`.jets.catch_jet`).

What differs between the dimensions (the model module, how a slack state is packed, the
attitude from the thrust vector, the yaw) is asked of the geometry; nothing else is.
"""

from __future__ import annotations

import dataclasses
import numbers
import time as _time

import numpy as np

from ..errors import ConfigError, ShapeError, TrajectoryError
from ..params import Vehicle
from ..trajectory import minimum_derivative
from ..trajectory.polynomial import PiecewisePolynomial
from . import jets as hjets
from .feasibility import CHECK_DT, MAX_TILT, SLACK_MARGIN, SWITCH_WINDOW, TENSION_MARGIN_FRACTION, feasibility
from .obstacles import check_obstacles
from .phases import SLACK, TAUT, InputLimits, as_vector, positive
from .records import Geometry, PlanEvent, SolvedPhase, phase_flag

__all__ = ["plan", "check_vehicle", "check_phases", "check_orders", "solve", "solve_taut", "solve_slack",
           "apply_catch", "MOMENTUM_TOL", "ORDERS"]

#: [N s] momentum conservation tolerance at a planned impact (re-checked on the states).
MOMENTUM_TOL = 1e-12
#: the orders k of (44) a plan may use (the moment needs x_L^(6)).
ORDERS = (6, 7, 8)


# ------------------------------------------------------------------------------- checks

def check_vehicle(vehicle: object, geo: Geometry) -> Vehicle:
    """A Vehicle with scalar fields (no Monte Carlo batch) and an inertia the geometry accepts.

    Parameters
    ----------
    vehicle : object
        The planner's ``vehicle`` argument.
    geo : Geometry
        The geometry, which judges the inertia (:meth:`.records.Geometry.inertia_ok`).

    Returns
    -------
    Vehicle
        ``vehicle`` itself.

    Raises
    ------
    ConfigError
        ``vehicle`` is not a Vehicle, or a mass, the cable length, gravity or the inertia is
        batched.
    """
    if not isinstance(vehicle, Vehicle):
        raise ConfigError(f"`vehicle` must be a slung_ctrl.Vehicle, got {type(vehicle).__name__}.")
    for name in ("quad_mass", "load_mass", "cable_length", "gravity"):
        if np.ndim(getattr(vehicle, name)) != 0:
            raise ShapeError(f"`vehicle.{name}` must be a scalar for planning, got shape {np.shape(getattr(vehicle, name))}.")
    if not geo.inertia_ok(vehicle):
        raise ConfigError("`vehicle.quad_inertia` must be a scalar or a 3x3 matrix for planning, not a batch.")
    return vehicle


def check_phases(phases: object, taut: type, slack: type) -> tuple:
    """The phase specs as a tuple, checked to alternate ``taut``, ``slack``, ..., ``taut`` (the
    geometry's spec types) and to connect.

    Parameters
    ----------
    phases : object
        The planner's ``phases`` argument, a sequence of phase specs.
    taut, slack : type
        The geometry's taut and slack spec types (planar or 3D).

    Returns
    -------
    tuple
        The specs, an odd number of them, taut at even positions; every taut phase but the last
        ends in a ``release``, the last at a ``goal``.

    Raises
    ------
    ConfigError
        ``phases`` is not a sequence.
    TrajectoryError
        An even or zero count, a spec of the wrong type or dimension, or a taut phase whose end
        does not connect to what follows.
    """
    try:
        ph = tuple(phases)  # type: ignore[arg-type]
    except TypeError:
        raise ConfigError(f"`phases` must be a sequence of {taut.__name__} / {slack.__name__}, got {phases!r}.") from None
    if len(ph) == 0 or len(ph) % 2 == 0:
        raise TrajectoryError(f"`phases` must alternate taut, slack, taut, ... and start and end taut (an odd "
                              f"count), got {len(ph)} phases.")
    for i, p in enumerate(ph):
        want = taut if i % 2 == 0 else slack
        if not (isinstance(p, want) and p.DIM == want.DIM):
            raise TrajectoryError(f"`phases[{i}]` must be a {want.__name__} (phases alternate taut, slack, taut, "
                                  f"...), got {type(p).__name__}: the phases cannot connect.")
        if want is taut:
            last = i == len(ph) - 1
            if last and p.release is not None:
                raise TrajectoryError(f"`phases[{i}]` is the last phase and must end at a `goal`, not a `release` "
                                      "(no slack phase follows).")
            if not last and p.release is None:
                raise TrajectoryError(f"`phases[{i}]` is followed by a slack phase and must end in a `release` "
                                      "(xddot_L = -g e3), got a `goal`: the phases cannot connect.")
    return ph


def solve(waypoints, durations, k, start, end, where: str) -> PiecewisePolynomial:
    """The exact minimum-derivative polynomial (44) of one phase; errors prefixed with ``where``.

    Parameters
    ----------
    waypoints : np.ndarray
        Positions at the knots ``(N + 1, d)`` [m]: start, via points, end.
    durations : np.ndarray
        Segment durations ``(N,)`` [s].
    k : int
        Order of (44): the k-th derivative is minimised.
    start, end : np.ndarray or None
        Derivatives 1..k-1 at the start and the end ``(k - 1, d)``; a NaN row is free, None is
        rest (as :func:`slung_ctrl.trajectory.minimum_derivative` defines).
    where : str
        Prefix of error messages (``"phases[2] (taut)"``).

    Returns
    -------
    PiecewisePolynomial
        The phase's flat output in local time [0, sum(durations)].

    Raises
    ------
    TrajectoryError
        The solve fails; the message starts with ``where``.
    """
    try:
        return minimum_derivative(waypoints, durations, order=k, method="direct",
                                  start_derivatives=start, end_derivatives=end)
    except TrajectoryError as exc:
        raise TrajectoryError(f"{where}: {exc}") from None


def check_orders(order: object, release_continuity: object, start_derivatives: object, dim: int) -> tuple:
    """(k, release_continuity, x_L^(1..k-1) at t = 0) of a planner call, validated.

    Parameters
    ----------
    order : object
        k of (44), one of ``ORDERS``.
    release_continuity : object
        Number of thrust-vector derivatives matched at a release, an integer in [1, k - 3].
    start_derivatives : object
        x_L^(1..k-1)(0) ``(k - 1, dim)``, or None for rest.
    dim : int
        2 or 3.

    Returns
    -------
    k : int
        The order.
    release_continuity : int
        As given.
    jet_in : np.ndarray
        ``(k - 1, dim)`` start derivatives (zeros for None).

    Raises
    ------
    ConfigError
        Any of the three is invalid (a bool is not an integer here).
    """
    if isinstance(order, bool) or not isinstance(order, numbers.Integral) or int(order) not in ORDERS:
        raise ConfigError(f"`order` must be one of {ORDERS} (the moment needs x_L^(6)), got {order!r}.")
    k = int(order)
    if isinstance(release_continuity, bool) or not isinstance(release_continuity, numbers.Integral) \
            or not 1 <= int(release_continuity) <= k - 3:
        raise ConfigError(f"`release_continuity` must be an integer in [1, {k - 3}], got {release_continuity!r}.")
    if start_derivatives is None:
        return k, int(release_continuity), np.zeros((k - 1, dim))
    jet_in = np.array(start_derivatives, dtype=float)
    if jet_in.shape != (k - 1, dim) or not np.all(np.isfinite(jet_in)):
        raise ConfigError(f"`start_derivatives` must be a finite ({k - 1}, {dim}) array, got {start_derivatives!r}.")
    return k, int(release_continuity), jet_in


def solve_taut(spec, pos_in: np.ndarray, jet_in: np.ndarray, k: int, t0: float, g: float, where: str) -> tuple:
    """Solve a taut phase (planar or 3D spec): x_L from ``pos_in`` with the jet ``jet_in``.

    A phase ending in a release meets S_1 exactly: xddot_L(t_1) = -g e3 with the chosen jerk,
    and its last segment is snapped so that a(t_1) = 0 with b = a / (t - t_1) kept as a
    polynomial (no 0/0 at the release).

    Parameters
    ----------
    spec : TautPhase or TautPhase3D
        The phase spec.
    pos_in : np.ndarray
        x_L at the phase start ``(d,)`` [m].
    jet_in : np.ndarray
        x_L^(1..k-1) at the phase start ``(k - 1, d)``.
    k : int
        Order of (44).
    t0 : float
        Absolute start time [s].
    g : float
        Gravity [m/s^2].
    where : str
        Prefix of error messages.

    Returns
    -------
    phase : SolvedPhase
        The solved taut phase (with ``release_b`` when it ends in a release).
    xl_end : np.ndarray or None
        x_L and derivatives 0..k-1 at t_1, ``(k, d)``; None for the last phase.
    b_end : np.ndarray or None
        b and derivatives 0..k-1 at t_1, ``(k, d)``; None for the last phase.

    Raises
    ------
    TrajectoryError
        The minimum-derivative solve fails.
    """
    dim = spec.DIM
    ge3 = g * np.eye(dim)[-1]
    if spec.release is not None:
        r = spec.release
        end = np.full((k - 1, dim), np.nan)
        end[0], end[1], end[2] = r.velocity, -ge3, r.jerk
        if r.snap is not None:
            end[3] = r.snap
        if r.crackle is not None:
            end[4] = r.crackle
        target = r.position
    else:
        end = None if spec.goal_derivatives is None else np.array(spec.goal_derivatives, dtype=float)
        target = spec.goal
    W = np.vstack([pos_in[None], spec.via, target[None]])
    tr = solve(W, spec.durations, k, jet_in, end, where)
    t1 = t0 + tr.duration
    if spec.release is None:
        return SolvedPhase(TAUT, t0, t1, tr), None, None
    C = np.array(tr.coeffs)
    C[-1], bq = hjets.release_quotient(C[-1], float(tr.durations[-1]), g)
    tr = PiecewisePolynomial(coeffs=C, durations=tr.durations, order=k, method=tr.method)
    bpoly = PiecewisePolynomial(coeffs=bq[None], durations=tr.durations[-1:], order=1, method="release")
    xl_end = tr.derivatives(np.array([tr.duration]), tuple(range(k)))[0]                 # (k, dim)
    b_end = bpoly.derivatives(np.array([float(tr.durations[-1])]), tuple(range(k)))[0]
    return SolvedPhase(TAUT, t0, t1, tr, release_b=bpoly), xl_end, b_end


def solve_slack(spec, release_state: tuple, k: int, vehicle: Vehicle, t0: float, release_continuity: int,
                 where: str) -> tuple:
    """Solve a slack phase (planar or 3D spec): x_Q from the release jet to the catch point.

    The load flies the ballistic arc from the release (x_L, v_L); at t_2 the quadrotor is on the
    sphere, x_Q = x_L - l p, with the pre-impact velocity the catch spec fixes (its separation
    rate along p, its tangential rate across it). The thrust-vector derivatives beyond
    ``release_continuity`` are left free at the release.

    Parameters
    ----------
    spec : SlackPhase or SlackPhase3D
        The phase spec.
    release_state : tuple
        ``(x_L, v_L, x_Q jet)`` at t_1^+: load position [m], velocity [m/s] ``(d,)`` and the
        quadrotor jet to order k - 1, ``(k, d)``.
    k : int
        Order of (44).
    vehicle : Vehicle
        Parameters (m_Q, m_L, l, g).
    t0 : float
        Absolute start time t_1 [s].
    release_continuity : int
        Thrust-vector derivatives matched at the release.
    where : str
        Prefix of error messages.

    Returns
    -------
    phase : SolvedPhase
        The solved slack phase (``load_start`` set).
    xl2, vl2 : np.ndarray
        Load position [m] and velocity [m/s] at t_2^-, ``(d,)``.
    xq_end : np.ndarray
        x_Q and derivatives 0..k-1 at t_2^-, ``(k, d)``.
    end : np.ndarray
        The end conditions x_Q^(1..k-1)(t_2^-) imposed, ``(k - 1, d)`` (NaN free).

    Raises
    ------
    ConfigError
        ``catch.quad_derivatives`` has the wrong shape for this order.
    TrajectoryError
        The minimum-derivative solve fails.
    """
    dim = spec.DIM
    c = spec.catch
    mq, ml, l = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length
    ge3 = vehicle.gravity * np.eye(dim)[-1]
    x1, v1, xq_jet = release_state
    D = spec.duration
    t2 = t0 + D
    xl2 = x1 + v1 * D - 0.5 * ge3 * D * D                      # ballistic arc (12)
    vl2 = v1 - ge3 * D
    n = c.direction
    end = np.full((k - 1, dim), np.nan)
    end[0] = vl2 - (c.separation_rate * n + l * c.tangential_rate)
    if c.quad_derivatives is None:
        end[1] = (ml / mq) * ge3              # thrust vector (m_Q + m_L) g e3 at the catch
        end[2] = 0.0
    else:
        qd = c.quad_derivatives
        if qd.shape != (k - 2, dim):
            raise ShapeError(f"`{where}.catch.quad_derivatives` must have shape ({k - 2}, {dim}) for order "
                              f"{k}, got {qd.shape}.")
        end[1:] = qd
    W = np.vstack([xq_jet[0][None], spec.via, (xl2 - l * n)[None]])
    start = xq_jet[1:].copy()
    start[2 + release_continuity:] = np.nan      # thrust-vector derivatives left free
    tr = solve(W, spec.durations, k, start, end, where)
    xq_end = tr.derivatives(np.array([tr.duration]), tuple(range(k)))[0]                 # (k, dim)
    return SolvedPhase(SLACK, t0, t2, tr, load_start=(x1.copy(), v1.copy())), xl2, vl2, xq_end, end


def catch_orders(end: np.ndarray, k: int, tension_rates) -> tuple:
    """Orders of the thrust-vector jet matched through a catch, and the tension rates beyond.

    F is matched to the order the slack phase fixed at its end (at least F, F': the state; for
    k > 6 also the orders x_L^(k-1) needs); beyond it the post-impact tension's derivatives are
    ``catch.tension_rates`` (default zero).

    Parameters
    ----------
    end : np.ndarray
        The slack phase's end conditions x_Q^(1..k-1)(t_2^-) ``(k - 1, d)``, NaN where free.
    k : int
        Order of (44).
    tension_rates : np.ndarray or None
        ``catch.tension_rates``, padded with zeros or cut to the number needed.

    Returns
    -------
    n_F : int
        How many orders of F (0..n_F-1) are matched.
    rates : np.ndarray or None
        Tension derivatives for :func:`.jets.catch_jet` (None: its default, zeros).
    """
    known = end[1:]
    n_known = int(np.argmax(np.isnan(known[:, 0]))) if np.any(np.isnan(known[:, 0])) else known.shape[0]
    n_F = max(2, n_known, k - 4)
    need = max(0, k - 2 - n_F)
    rates = None if tension_rates is None else np.concatenate([tension_rates, np.zeros(need)])[:need]
    return n_F, rates


def apply_catch(where: str, catch, pre: np.ndarray, t2: float, xl2: np.ndarray, F: np.ndarray, end: np.ndarray, k: int,
           vehicle: Vehicle, model, iv_l, iv_q) -> tuple:
    """The catch at t_2 (planar or 3D): reset Delta_2 and the post-impact flat jet.

    The inelastic impulse conserves the total momentum (re-checked to MOMENTUM_TOL) and the next
    taut phase starts from the load jet :func:`.jets.catch_jet` builds on the post-impact state.

    Parameters
    ----------
    where : str
        Prefix of error messages.
    catch : Catch or Catch3D
        The catch spec (direction, separation rate, tension rates).
    pre : np.ndarray
        The slack state just before the jerk, in the coordinates of ``model``.
    t2 : float
        Time of the catch [s].
    xl2 : np.ndarray
        Load position at t_2 ``(d,)`` [m].
    F : np.ndarray
        Thrust-vector jet F = f R e3 at t_2^- ``(k - 2, d)`` [N, N/s, ...].
    end : np.ndarray
        The slack phase's end conditions (:func:`catch_orders`).
    k : int
        Order of (44).
    vehicle : Vehicle
        Parameters (m_Q, m_L, l).
    model : module
        :mod:`slung_ctrl.models.planar` or ``.spatial``: its ``impact``, ``slack_to_taut``,
        ``taut_to_slack``, ``energy_slack``.
    iv_l, iv_q : index
        Where the load and quadrotor velocities sit in a slack state.

    Returns
    -------
    x_jet : np.ndarray
        The post-impact load jet x_L^(0..k-1), ``(k, d)``.
    event : PlanEvent
        The catch: states before and after (slack coordinates), impulse mu s [N s], energy lost
        [J], impact speed s [m/s], tension just after [N].

    Raises
    ------
    TrajectoryError
        No tension just after the impact (T <= 0, erratum M3), or momentum not conserved to
        ``MOMENTUM_TOL``.
    """
    mq, ml, l = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length
    post = model.impact(pre, vehicle)
    vl_post = post[iv_l]
    pdot = (vl_post - post[iv_q]) / l
    n_F, rates = catch_orders(end, k, catch.tension_rates)
    x_jet, T_jet, _ = hjets.catch_jet(xl2, vl_post, catch.direction, pdot, F[:n_F], vehicle, order=k - 1,
                                    tension_rates=rates)
    if not T_jet[0] > 0.0:
        raise TrajectoryError(
            f"{where}: the phases cannot connect at the re-tension t = {t2:.6g} s: the tension just after the "
            f"impact would be T = {T_jet[0]:.6g} N <= 0 (m_L/m (m_Q l |pdot|^2 - p . F) <= 0, erratum M3), so the "
            "cable would not stay taut; raise the thrust along the cable (`catch.quad_derivatives`) or the "
            "cable's tangential rate.")
    mom = lambda xs: ml * xs[iv_l] + mq * xs[iv_q]  # noqa: E731
    if not np.max(np.abs(mom(pre) - mom(post))) <= MOMENTUM_TOL * max(1.0, float(np.abs(mom(pre)).max())):
        raise TrajectoryError(f"{where}: momentum not conserved by the impact to {MOMENTUM_TOL} N s.")
    lost = float(model.energy_slack(pre, vehicle) - model.energy_slack(post, vehicle))
    ev = PlanEvent(t2, TAUT, pre, model.taut_to_slack(model.slack_to_taut(post, vehicle), vehicle),
                   impulse=mq * ml / (mq + ml) * catch.separation_rate, energy_lost=lost,
                   impact_speed=catch.separation_rate, tension_after=float(T_jet[0]))
    return x_jet, ev


# ------------------------------------------------------------------------------- the loop

def plan(geo: Geometry, vehicle: Vehicle, start: object, phases: object, *, yaw: object = None, order: int = 6,
         start_derivatives: object = None, obstacles: object = (), load_radius: float = 0.05,
         quad_radius: float = 0.1, tension_margin: float | None = None, switch_window: float = SWITCH_WINDOW,
         slack_margin: float = SLACK_MARGIN, limits: InputLimits | None = None, check_dt: float = CHECK_DT,
         check: bool = True, release_continuity: int = 1, max_tilt: float | None = MAX_TILT):
    """Plan a taut/slack/taut... hybrid trajectory (Definition 1) for the geometry ``geo``.

    The arguments are those of :func:`slung_ctrl.hybrid.plan_hybrid` (planar) and
    :func:`slung_ctrl.hybrid.plan_hybrid_3d` (3D, with ``yaw``), which document them in full.

    Parameters
    ----------
    geo : Geometry
        :data:`.planar.PLANAR` or :data:`.spatial.SPATIAL`.
    vehicle : Vehicle
        Scalar fields (no Monte Carlo batch).
    start : array_like
        x_L(0), ``(d,)`` [m].
    phases : sequence
        Taut, slack, taut, ... specs of the geometry's types.
    yaw : float, callable or None, optional
        3D only: psi [rad] or ``yaw(t) -> (M, 3)``; None (psi = 0 in 3D). Must be None in the plane.
    order : int, optional
        k of (44), one of ``ORDERS`` (default 6).
    start_derivatives : array_like, optional
        x_L^(1..k-1)(0) ``(k - 1, d)``; default rest.
    obstacles : sequence, optional
        Obstacles of the geometry's types.
    load_radius, quad_radius : float, optional
        Radii of the load and quadrotor [m], >= 0.
    tension_margin : float, optional
        T_min [N] outside the switching windows; default ``TENSION_MARGIN_FRACTION`` m_L g.
    switch_window : float, optional
        Half-width [s] of the windows around the switches (:func:`.feasibility.feasibility`).
    slack_margin : float, optional
        [m] cable slack margin inside a slack phase.
    limits : InputLimits, optional
        Actuator limits; default 0 < f <= ``THRUST_TO_WEIGHT`` (m_Q + m_L) g.
    check_dt : float, optional
        Spacing of the dense check grid [s].
    check : bool, optional
        Raise if a feasibility check fails (default); else return the plan with the report.
    release_continuity : int, optional
        Thrust-vector derivatives matched at a release, 1..k-3 (default 1).
    max_tilt : float or None, optional
        Largest tilt of the thrust axis [rad] (default 80 deg); None: no tilt check.

    Returns
    -------
    HybridPlan or HybridPlan3D
        The geometry's plan record, with its feasibility report and planning time.

    Raises
    ------
    ConfigError
        Malformed arguments.
    TrajectoryError
        Phases that cannot connect, a window narrower than the load, no tension after an impact,
        or (``check=True``) any failed feasibility check, named in the message.
    """
    t_wall = _time.perf_counter()
    vehicle = check_vehicle(vehicle, geo)
    k, release_continuity, jet_in = check_orders(order, release_continuity, start_derivatives, geo.dim)
    yaw_fn = geo.check_yaw(yaw)
    x0 = as_vector("start", start, dim=geo.dim)
    specs = check_phases(phases, geo.taut_phase, geo.slack_phase)
    obstacles = check_obstacles(obstacles, geo.obstacle_types)
    load_radius = positive("load_radius", load_radius, strict=False)
    quad_radius = positive("quad_radius", quad_radius, strict=False)
    for o in obstacles:
        geo.check_window(o, load_radius)
    heading = (lambda t: None) if yaw_fn is None else yaw_fn
    ml, g = vehicle.load_mass, vehicle.gravity
    pos_in = x0
    t0 = 0.0
    solved: list[SolvedPhase] = []
    events: list[PlanEvent] = []
    release_state = None   # (x_L, v_L, x_Q jet) after a release
    for i, spec in enumerate(specs):
        where = f"phases[{i}] ({'taut' if i % 2 == 0 else 'slack'})"
        if isinstance(spec, geo.taut_phase):
            ph, xl_end, b_end = solve_taut(spec, pos_in, jet_in, k, t0, g, where)
            solved.append(ph)
            if xl_end is None:
                break
            t1 = ph.t_end
            # Slack-phase x_Q jet at t_1^+ to order k - 1: position and velocity are those of
            # x_L - l b/|b| (the limit at t_1^-); from the acceleration on, the thrust-vector jet F
            # is continuous (attitude and body rate are states), not x_Q's: x_Q^(j) jumps by
            # (m_L/m_Q) x_L^(j)(t_1) for j >= 3 as the cable force -T p and its rate vanish.
            xq_end = hjets.release_slack_jet(xl_end, b_end, vehicle)                   # (k, d)
            tt = np.array([t1])
            fl1 = phase_flag(geo, ph, np.array([ph.duration]), vehicle, tt, heading(tt))
            xs_rel = geo.model.taut_to_slack(fl1.state[0], vehicle)
            events.append(PlanEvent(t1, SLACK, xs_rel.copy(), xs_rel.copy()))
            release_state = (xl_end[0].copy(), xl_end[1].copy(), xq_end)
            t0 = t1
        else:
            ph, xl2, vl2, xq_end, end = solve_slack(spec, release_state, k, vehicle, t0, release_continuity, where)
            solved.append(ph)
            t2 = ph.t_end
            # pre-impact state and thrust-vector jet at t_2^-
            F = hjets.quad_force_jet(xq_end, vehicle)                                  # (k - 2, d)
            tt = np.array([t2])
            pre = geo.pre_impact(xl2, vl2, xq_end, F, vehicle, tt, heading(tt))
            x_jet, ev = apply_catch(where, spec.catch, pre, t2, xl2, F, end, k, vehicle, geo.model,
                                    *geo.velocity_index)
            events.append(ev)
            pos_in = xl2
            jet_in = x_jet[1:k]
            t0 = t2
    extra = {} if yaw_fn is None else {"yaw": yaw_fn}
    result = geo.plan_type(vehicle=vehicle, phases=tuple(solved), events=tuple(events), order=k, obstacles=obstacles,
                           load_radius=load_radius, quad_radius=quad_radius, **extra)
    if tension_margin is None:
        tension_margin = TENSION_MARGIN_FRACTION * ml * g
    report = feasibility(result, tension_margin=tension_margin, switch_window=switch_window,
                         slack_margin=slack_margin, limits=limits, check_dt=check_dt, max_tilt=max_tilt)
    result = dataclasses.replace(result, report=report, planning_time=_time.perf_counter() - t_wall)
    if check and not report.ok:
        msgs = "; ".join(f"{c.name}: {c.detail}" for c in report.failed())
        raise TrajectoryError(f"the hybrid plan violates {len(report.failed())} constraint(s): {msgs}.")
    return result
