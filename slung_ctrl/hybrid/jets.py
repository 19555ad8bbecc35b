"""Phase maths of the differentially-flat hybrid system (paper Sec. III, Definition 1).

Dimension-generic (planar d = 2 and 3D d = 3; the vertical axis is the last one, e3). These
are the pieces the hybrid planner of :mod:`.planner` chains together; each is exact (jets of
:mod:`slung_ctrl.flatness.jets`, polynomial division), none integrates anything.

Release (taut -> slack, guard S_1 of (21))
------------------------------------------
The tension T = m_L |a| with a := xddot_L + g e3 (paper (24)) vanishes at the switch t_1:
S_1 written in the flat output is ``xddot_L(t_1) = -g e3``. There p = -a / |a| is 0/0. If
a(t_1) = 0 with a simple zero, a(t) = (t - t_1) b(t) with b(t_1) = x_L^(3)(t_1) and
b^(k)(t_1) = x_L^(k+3)(t_1) / (k + 1), and for t < t_1

    p = -a / |a| = b / |b|,

a function that is smooth *through* t_1. The quadrotor flat output x_Q = x_L - l p (1) is then
smooth up to the switch with the limit p(t_1) = x_L^(3)(t_1) / |x_L^(3)(t_1)|. On the last
polynomial segment of a taut phase b is computed by synthetic division of the polynomial
a(tau) by (tau - 1), so no 0/0 is ever evaluated. The tension falls linearly,
T = m_L (t_1 - t) |b(t)|, with slope -m_L |b(t_1)|.

What must match across the release is the quadrotor *state* and, for continuous inputs, the
thrust vector F = f R e3 and its derivatives, not x_Q's derivatives: before the switch
F = m_Q (xddot_Q + g e3) + m_L a ((22) with T p = -m_L a), after it F = m_Q (xddot_Q + g e3)
(14), and a^(k)(t_1) = x_L^(k+2)(t_1) != 0 for k >= 1. So x_Q, xdot_Q, xddot_Q are continuous
and x_Q^(j) jumps by (m_L / m_Q) x_L^(j)(t_1) for j >= 3 (:func:`release_slack_jet`); matching
x_Q^(3) would make the body rate phidot_Q jump. Matching F to order k - 3 makes f continuous to
order k - 3 and M to order k - 5.

Slack (zero tension, paper (11)-(16))
-------------------------------------
The load is ballistic: x_L(t) = x_L(t_1) + v_L(t_1) s - g s^2 / 2 e3, s = t - t_1. The
quadrotor is a free quadrotor with flat output x_Q: F := f R e3 = m_Q (xddot_Q + g e3) (14); in
the plane f = |F|, phi_Q = atan2(-F_x, F_z), M = J_Q phiddot_Q (16). Across the release the cable length r := |x_L - x_Q| keeps rdot = rddot = 0 and
r^(3)(t_1^+) = -(m / m_Q) |x_L^(3)(t_1^-)| < 0 (m = m_Q + m_L): the cable slackens at once,
cubically.

Catch (slack -> taut, guard S_2 and reset Delta_2)
--------------------------------------------------
At |x_L - x_Q| = l with separation rate s > 0 the inelastic impulse of
:func:`slung_ctrl.models.planar.impact` removes the radial relative velocity; the attitude, the
thrust vector F and its derivatives are continuous. The next taut phase starts from the
post-impact state; its flat-output jet follows from F = f R e3 = m a - m_Q l p'' (m = m_Q + m_L,
from (22) + (24) with x_Q = x_L - l p) and a = -(T / m_L) p, differentiated order by order: at
order k the unknowns T^(k) and the tangential part of p^(k+2) enter linearly (the radial part of
p^(k+2) is fixed by |p| = 1), see :func:`catch_jet`.
"""

from __future__ import annotations

from math import comb

import numpy as np

from ..errors import TrajectoryError
from ..flatness import jets
from ..params import Vehicle

__all__ = ["pivot_swing", "pivot_swing_vector", "release_quotient", "direction_jet", "release_quad_jet", "release_slack_jet", "ballistic_jet", "quad_force_jet",
           "planar_quad_flag", "catch_jet"]



def pivot_swing_vector(vehicle: Vehicle, x_q0, v_q0, p0, pdot0, accel, t_end: float, *,
                       tension_event: float | None = None) -> dict:
    """The load swinging about a quadrotor that follows a prescribed acceleration (plane or 3D).

    A planning aid for physically plausible via points: the quadrotor is a kinematic pivot, and
    r = x_L - x_Q obeys m_L (rddot + a_Q + g e3) = -T p with p = r/|r| and the tension that
    keeps |r| = l, T = m_L (|rdot|^2 / |r| - p . (a_Q + g e3)) (the radial part of
    m_L xddot_L = -T p - m_L g e3; |r| and r . rdot are invariants of the flow). The dimension d
    (2 or 3, e3 the last axis) is that of ``x_q0``. Integrated by ``scipy.integrate.solve_ivp``
    (DOP853, rtol 1e-10).

    Parameters
    ----------
    vehicle : Vehicle
    x_q0, v_q0 : (d,)
        Quadrotor position [m] and velocity [m/s] at t = 0.
    p0, pdot0 : (d,)
        Cable direction (quadrotor to load, normalised here) and its rate [1/s] (normal to p0).
    accel : callable ``accel(t, y) -> (d,)``
        Quadrotor acceleration [m/s^2]; y = [x_Q, v_Q, r, rdot] (4 d,).
    t_end : float
        [s].
    tension_event : float, optional
        Stop when T falls through this value [N] (e.g. 0 for a release) after t = 1e-6 s.

    Returns
    -------
    dict with ``sol``, ``t_end`` [s] (the event time if it fired), ``load(t)``, ``quad(t)``,
    ``load_velocity(t)`` (d,) [m, m/s], ``load_acceleration(t)`` (d,) [m/s^2], ``tension(t)``
    [N] and ``state(t)`` (4 d,).
    """
    from scipy.integrate import solve_ivp  # lazy: planning aid only

    x_q0 = np.asarray(x_q0, dtype=float)
    d = x_q0.size
    g, l, ml = vehicle.gravity, vehicle.cable_length, vehicle.load_mass
    ge3 = g * np.eye(d)[-1]

    def parts(t, y):
        a = np.asarray(accel(t, y), dtype=float)
        r, rd = y[2 * d:3 * d], y[3 * d:]
        nr = np.sqrt(r @ r)
        p = r / nr
        return a, p, ml * (rd @ rd / nr - p @ (a + ge3))

    def rhs(t, y):
        a, p, T = parts(t, y)
        return np.concatenate([y[d:2 * d], a, y[3 * d:], -(T / ml) * p - ge3 - a])

    events = None
    if tension_event is not None:
        ev = lambda t, y: parts(t, y)[2] - tension_event if t > 1e-6 else 1.0  # noqa: E731
        ev.terminal, ev.direction = True, -1
        events = ev
    p0 = np.asarray(p0, dtype=float) / np.linalg.norm(p0)
    y0 = np.concatenate([x_q0, np.asarray(v_q0, float), l * p0, l * np.asarray(pdot0, float)])
    sol = solve_ivp(rhs, (0.0, float(t_end)), y0, method="DOP853", rtol=1e-10, atol=1e-11, dense_output=True,
                    events=events, max_step=0.01)
    if sol.status < 0:
        raise TrajectoryError(f"the pivot swing could not be integrated: {sol.message}")
    t_stop = float(sol.t_events[0][0]) if events is not None and sol.t_events[0].size else float(sol.t[-1])

    def load_acceleration(t):
        _, p, T = parts(t, sol.sol(t))
        return -(T / ml) * p - ge3

    return {"sol": sol, "t_end": t_stop, "state": sol.sol,
            "load": lambda t: sol.sol(t)[0:d] + sol.sol(t)[2 * d:3 * d], "quad": lambda t: sol.sol(t)[0:d],
            "load_velocity": lambda t: sol.sol(t)[d:2 * d] + sol.sol(t)[3 * d:],
            "load_acceleration": load_acceleration, "tension": lambda t: float(parts(t, sol.sol(t))[2])}


def pivot_swing(vehicle: Vehicle, x_q0, v_q0, phi0: float, dphi0: float, accel, t_end: float, *,
                tension_event: float | None = None):
    """:func:`pivot_swing_vector` in the plane, in the angle chart of :mod:`slung_ctrl.models.planar`.

    p = [sin phi_L, -cos phi_L]; the pendulum reads phiddot_L = -(g sin phi_L + p_perp . a_Q) / l
    with p_perp = [cos phi_L, sin phi_L], and T = m_L (l phidot_L^2 - p . a_Q + g cos phi_L).

    Parameters
    ----------
    vehicle : Vehicle
    x_q0, v_q0 : (2,)
        Quadrotor position [m] and velocity [m/s] at t = 0.
    phi0, dphi0 : float
        phi_L [rad] and phidot_L [rad/s] at t = 0.
    accel : callable ``accel(t, y) -> (2,)``
        Quadrotor acceleration [m/s^2]; y = [x_Q, z_Q, xdot_Q, zdot_Q, phi_L, phidot_L].
    t_end : float
        [s].
    tension_event : float, optional
        Stop when T falls through this value [N] (e.g. 0 for a release) after t = 0.

    Returns
    -------
    dict with ``sol`` (the OdeSolution of the vector form), ``t_end`` [s] (the event time if it
    fired), ``load(t) -> (2,)`` [m], ``state(t) -> (6,)`` (the angle chart above),
    ``tension(t) -> float`` [N] and ``load_acceleration(t) -> (2,)`` [m/s^2].
    """
    l = vehicle.cable_length

    def chart(y):
        """[x_Q, v_Q, r, rdot] (8,) -> [x_Q, z_Q, xdot_Q, zdot_Q, phi_L, phidot_L]."""
        r, rd = y[4:6], y[6:8]
        phi = np.arctan2(r[0], -r[1])
        return np.concatenate([y[0:4], [phi, (np.cos(phi) * rd[0] + np.sin(phi) * rd[1]) / l]])

    sw = pivot_swing_vector(vehicle, x_q0, v_q0, [np.sin(phi0), -np.cos(phi0)],
                            dphi0 * np.array([np.cos(phi0), np.sin(phi0)]), lambda t, y: accel(t, chart(y)), t_end,
                            tension_event=tension_event)
    return {**sw, "state": lambda t: chart(sw["state"](t))}


def release_quotient(coeffs: np.ndarray, duration: float, gravity: float) -> tuple[np.ndarray, np.ndarray]:
    """Split a = xddot_L + g e3 on the release segment as a(tau) = (tau - 1) q(tau).

    Parameters
    ----------
    coeffs : (n + 1, d) array
        Monomial coefficients in tau in [0, 1] of the load position on the last segment of a
        taut phase [m]; tau = 1 is the release t_1.
    duration : float
        T_s [s], the segment duration (t = t_s + tau T_s).
    gravity : float
        g [m/s^2].

    Returns
    -------
    snapped : (n + 1, d) array
        The same polynomial with c_2 shifted by -r T_s^2 / 2, where r = a(1) is the (round-off
        sized) remainder of the division: S_1 then holds exactly, a(1) = 0.
    b : (n - 2, d) array
        Coefficients in tau of b(t) = a(t) / (t - t_1) = q(tau) / T_s [m/s^3].
    """
    c = np.array(coeffs, dtype=float)
    n = c.shape[0] - 1
    if n < 3:
        raise TrajectoryError(f"a release segment needs degree >= 3 (the jerk sets p), got degree {n}.")
    i = np.arange(2, n + 1)
    A = (i * (i - 1))[:, None] * c[2:] / duration ** 2       # a(tau) without g: (n - 1, d)
    A[0, -1] += gravity
    # synthetic division by (tau - 1): q_{j-1} = A_j + q_j, from the top
    q = np.zeros((n - 2, c.shape[1]))
    acc = np.zeros(c.shape[1])
    for j in range(n - 2, 0, -1):
        acc = A[j] + acc
        q[j - 1] = acc
    remainder = A[0] + acc                                    # = a(tau = 1)
    snapped = c.copy()
    snapped[2] -= remainder * duration ** 2 / 2.0
    return snapped, q / duration


def direction_jet(b: np.ndarray) -> np.ndarray:
    """p = b / |b| as a vector jet (..., K+1, d); b must not vanish (checked by the caller).

    Parameters
    ----------
    b : np.ndarray
        Vector jet ``(..., K+1, d)`` of b = a / (t - t_1) on a release segment.

    Returns
    -------
    np.ndarray
        Jet of the unit vector p = b / |b| ``(..., K+1, d)`` (quadrotor to load; for t < t_1,
        p = -a / |a| = b / |b|).
    """
    return jets.normalise(b)


def release_quad_jet(x_l: np.ndarray, b: np.ndarray, cable_length: float) -> np.ndarray:
    """x_Q = x_L - l b/|b| (1) on the release segment, derivatives 0..K of b's jet (..., K+1, d).

    Parameters
    ----------
    x_l : np.ndarray
        Load position jet ``(..., K_L+1, d)`` [m], K_L >= K.
    b : np.ndarray
        Jet of b = a / (t - t_1), ``(..., K+1, d)``.
    cable_length : float
        l [m].

    Returns
    -------
    np.ndarray
        Quadrotor position jet x_Q ``(..., K+1, d)`` [m, m/s, ...].
    """
    K = jets.order(b, 1)
    return x_l[..., :K + 1, :] - cable_length * direction_jet(b)


def release_slack_jet(x_l: np.ndarray, b: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """Quadrotor flat-output jet x_Q^(0..K) at t_1^+ that continues a release without a jump in state.

    The quadrotor state (x_Q, v_Q, attitude, body rate) and, for continuous inputs, the thrust
    vector F = f R e3 and its derivatives must be continuous through the release. Before it
    F = m_Q (xddot_Q + g e3) + m_L a ((22) with T p = -m_L a (24)), after it F = m_Q (xddot_Q + g e3)
    (14). With a = (t - t_1) b, a(t_1) = 0 but a^(k)(t_1) = x_L^(k+2)(t_1) for k >= 1, so

        x_Q^(j)(t_1^+) = x_Q^(j)(t_1^-) + (m_L / m_Q) x_L^(j)(t_1),   j >= 3,

    and x_Q, xdot_Q, xddot_Q are continuous. Matching x_Q^(3) instead would make the body rate
    jump by m_L |x_L^(3)| / f (the tension rate at the release), which no finite moment can do.

    Parameters
    ----------
    x_l : (K+1, d) array
        x_L and derivatives 0..K at t_1 (with xddot_L = -g e3).
    b : (K+1, d) array
        b = a / (t - t_1) and derivatives 0..K at t_1.
    vehicle : Vehicle

    Returns
    -------
    (K+1, d) array
        x_Q and derivatives 0..K at t_1^+.
    """
    xq = release_quad_jet(x_l, b, vehicle.cable_length).copy()
    xq[3:] += (vehicle.load_mass / vehicle.quad_mass) * x_l[3:xq.shape[0]]
    return xq


def ballistic_jet(x1: np.ndarray, v1: np.ndarray, s: np.ndarray, gravity: float, K: int) -> np.ndarray:
    """Free-fall load (12): derivatives 0..K of x_L(t_1 + s), shape ``s.shape + (K+1, d)``.

    Parameters
    ----------
    x1 : np.ndarray
        Load position at the release x_L(t_1), ``(d,)`` [m].
    v1 : np.ndarray
        Load velocity at the release xdot_L(t_1), ``(d,)`` [m/s].
    s : np.ndarray
        Time since the release [s], any shape.
    gravity : float
        g [m/s^2]; it acts along the last axis (e3).
    K : int
        Highest derivative; orders above 2 are zero.

    Returns
    -------
    np.ndarray
        x_L = x1 + v1 s - g e3 s^2 / 2 and its derivatives 0..K, ``s.shape + (K+1, d)``.
    """
    x1, v1 = np.asarray(x1, float), np.asarray(v1, float)
    s = np.asarray(s, dtype=float)[..., None]
    ge3 = np.zeros_like(x1)
    ge3[-1] = gravity
    out = np.zeros(s.shape[:-1] + (K + 1, x1.size))
    out[..., 0, :] = x1 + v1 * s - 0.5 * ge3 * s * s
    if K >= 1:
        out[..., 1, :] = v1 - ge3 * s
    if K >= 2:
        out[..., 2, :] = -ge3
    return out


def quad_force_jet(x_q: np.ndarray, vehicle: Vehicle) -> np.ndarray:
    """F = f R e3 = m_Q (xddot_Q + g e3) of a free quadrotor (14), jet (..., K-1, d).

    Parameters
    ----------
    x_q : np.ndarray
        Quadrotor position jet ``(..., K+1, d)`` [m], K >= 2; the last axis is vertical.
    vehicle : Vehicle
        Parameters (m_Q, g).

    Returns
    -------
    np.ndarray
        Thrust-vector jet F [N, N/s, ...], ``(..., K-1, d)``.
    """
    F = vehicle.quad_mass * jets.diff(x_q, 2, rank=1).copy()
    F[..., 0, -1] += vehicle.quad_mass * vehicle.gravity
    return F


def planar_quad_flag(x_q: np.ndarray, vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Planar quadrotor flatness in the slack mode, (14) and (16).

    Parameters
    ----------
    x_q : (..., K+1, 2) array, K >= 4
        Quadrotor position [m] and derivatives 0..K.
    vehicle : Vehicle
        Parameters (m_Q, g, J_Q = ``planar_inertia``).

    Returns
    -------
    force : (..., K-1, 2) array
        F = f R e3 [N] and derivatives.
    thrust : (..., K-1) array
        f = |F| [N] and derivatives.
    phi_q : (..., K-1) array
        phi_Q = atan2(-F_x, F_z) [rad] (R e3 = [-sin phi_Q, cos phi_Q]) and derivatives.
    moment : (...) array
        M = J_Q phiddot_Q [N m] (16).
    """
    F = quad_force_jet(x_q, vehicle)
    f = jets.norm(F)
    phi = jets.atan2(-F[..., 0], F[..., 1])
    return F, f, phi, np.asarray(vehicle.planar_inertia) * phi[..., 2]


def catch_jet(x_l: np.ndarray, v_l: np.ndarray, p: np.ndarray, pdot: np.ndarray, force: np.ndarray,
              vehicle: Vehicle, order: int | None = None,
              tension_rates: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat-output jet of the taut phase that starts at a re-tension (post-impact state).

    Solves F^(k) = m a^(k) - m_Q l p^(k+2) with a = -(T / m_L) p, k = 0..K, for T^(k) and
    p^(k+2), given the post-impact p, pdot and the thrust-vector jet F (continuous through
    the impact). At order k:

    * |p| = 1 gives p . p^(n) = -1/2 sum_{0<j<n} C(n, j) p^(j) . p^(n-j), n = k + 2;
    * radial part: T^(k) = -(m_L/m)(p . F^(k) + m_Q l p . p^(k+2)) - sum_{j<k} C(k, j) T^(j) p . p^(k-j)
      (k = 0 is T = m_L/m (m_Q l |pdot|^2 - p . F), erratum M3);
    * tangential part: (I - p p^T) p^(k+2) = -(I - p p^T)(F^(k) + (m/m_L) sum_{j<k} C(k,j) T^(j) p^(k-j)) / (m_Q l).

    F and F' fix the state after the impact (attitude and body rate); with them x_L is known to
    order 3 and the tangential parts of x_L^(4), x_L^(5). Orders of x_L beyond 2 + K need
    tension derivatives T^(k), k > K, that F does not fix: ``tension_rates`` (default 0).

    Parameters
    ----------
    x_l, v_l : (d,) arrays
        Load position [m] and post-impact velocity [m/s].
    p, pdot : (d,) arrays
        Cable direction (unit, quadrotor to load) and its rate [1/s], p . pdot = 0 after an
        inelastic impact.
    force : (K+1, d) array, K >= 0
        F = f R e3 [N] and its derivatives 0..K at the impact.
    vehicle : Vehicle
    order : int, optional
        Highest x_L derivative wanted, <= K + 4 (x_L^(k+2) needs p^(k), known to K + 2; default K + 2).
    tension_rates : array, optional
        T^(K+1), T^(K+2), ... [N/s^k] used for the orders beyond 2 + K (default zeros).

    Returns
    -------
    x_l_jet : (order + 1, d) array
        x_L and derivatives 0..order [m/s^j] at the start of the taut phase.
    tension : (order - 1,) array
        T and derivatives 0..order - 2 [N/s^j].
    p_jet : (K+3, d) array
        p and derivatives 0..K+2.
    """
    mq, ml, l, g = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length, vehicle.gravity
    m = mq + ml
    p0 = np.asarray(p, dtype=float)
    F = np.asarray(force, dtype=float)
    K = F.shape[0] - 1
    order = K + 2 if order is None else int(order)
    if not 2 <= order <= K + 4:
        raise TrajectoryError(f"`order` must lie in [2, {K + 4}] for a thrust-vector jet of order {K}, got {order}.")
    P = [p0, np.asarray(pdot, dtype=float)]
    T: list[float] = []
    for k in range(K + 1):
        n = k + 2
        radial = -0.5 * sum(comb(n, j) * float(P[j] @ P[n - j]) for j in range(1, n))   # p . p^(n)
        lower = sum(comb(k, j) * T[j] * float(p0 @ P[k - j]) for j in range(k))
        T.append(-(ml / m) * (float(p0 @ F[k]) + mq * l * radial) - lower)
        rest = F[k] + (m / ml) * sum((comb(k, j) * T[j] * P[k - j] for j in range(k)), np.zeros_like(p0))
        tang = -rest / (mq * l)
        tang = tang - float(p0 @ tang) * p0
        P.append(tang + radial * p0)
    extra = np.zeros(max(0, order - 2 - K)) if tension_rates is None else np.asarray(tension_rates, dtype=float)
    if extra.size < order - 2 - K:
        raise TrajectoryError(f"`tension_rates` must hold {order - 2 - K} values for order {order}, got {extra.size}.")
    T += [float(v) for v in extra[:order - 2 - K]]
    Pj = np.array(P)
    Tj = np.array(T)
    xj = np.zeros((order + 1, p0.size))
    xj[0], xj[1] = x_l, v_l
    for k in range(order - 1):
        xj[k + 2] = -sum(comb(k, j) * Tj[j] * Pj[k - j] for j in range(k + 1)) / ml
    xj[2, -1] -= g
    return xj, Tj, Pj
