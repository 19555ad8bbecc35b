"""Tests of the 3D model, slung_ctrl.models.spatial (paper (5)-(16), corrected).

Oracles: a numeric solve of the constrained Newton-Euler equations (22)-(24) with the tension
as unknown; the planar model restricted from 3D; energy / momentum / angular-momentum balance;
closed-form free fall; solve_ivp at tight tolerance; polar-decomposition properties.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson, solve_ivp
from scipy.spatial.transform import Rotation

from slung_ctrl import HUMMINGBIRD, ConfigError, ShapeError, Vehicle
from slung_ctrl.models import planar
from slung_ctrl.models import spatial as S

ATOL_ID = 1e-10        # algebraic identities at O(1) states
ATOL_PLANAR = 1e-12    # 3D restricted to the plane vs planar model
ATOL_CONSTR = 1e-9     # |p| = 1, p . omega = 0, R in SO(3) after 10 s
ATOL_MOMENTUM = 1e-12  # impact momentum conservation
RTOL_POWER = 1e-9      # energy change vs integrated input power, relative to max |work| (RK4 h = 2 ms, Simpson)
RTOL_ENERGY = 1e-11    # energy drift with no input work, relative to the largest kinetic energy
RTOL_FD = 1e-7         # central-difference directional derivative
ATOL_IVP = 1e-9        # RK4 (h = 1 ms) vs DOP853 (rtol 1e-12)

E3 = np.array([0.0, 0.0, 1.0])
J3 = np.array([[2.3e-3, 1.0e-4, -5.0e-5],
               [1.0e-4, 2.6e-3, 2.0e-5],
               [-5.0e-5, 2.0e-5, 4.1e-3]])


@pytest.fixture
def veh3() -> Vehicle:
    """Asymmetric, non-diagonal inertia so every term of (10) is exercised."""
    return Vehicle(quad_mass=0.5, load_mass=0.09, cable_length=1.0, quad_inertia=J3)


def random_taut(rng, n, omega_p=0.0):
    """Random taut states on |p| = 1 with omega . p = omega_p, and inputs."""
    x = np.empty((n, S.N_X))
    x[:, S.IX_L] = rng.normal(size=(n, 3))
    x[:, S.IV_L] = rng.normal(size=(n, 3))
    p = rng.normal(size=(n, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    w = rng.normal(size=(n, 3))
    w -= np.sum(w * p, axis=1, keepdims=True) * p
    x[:, S.IP] = p
    x[:, S.IOMEGA_L] = w + omega_p * p
    x[:, S.IR] = Rotation.random(n, random_state=rng).as_matrix().reshape(n, 9)
    x[:, S.IOMEGA_Q] = rng.normal(size=(n, 3))
    u = np.c_[rng.uniform(2.0, 10.0, n), 0.01 * rng.normal(size=(n, 3))]
    return x, u


def random_slack(rng, n, vehicle, on_guard=True):
    xs = S.taut_to_slack(random_taut(rng, n)[0], vehicle)
    xs[:, S.IS_V_Q] += rng.normal(size=(n, 3))  # generic relative velocity, radial part too
    if not on_guard:
        xs[:, S.IS_X_Q] += 0.3 * rng.normal(size=(n, 3))
    return xs


# --------------------------------------------------------------------------- 1. Newton-Euler

def newton_euler(x, u, vehicle):
    """Solve (22) and (24) with the rigid-cable constraint for (a_L, a_Q, T), state by state.

    Unknowns z = [a_L, a_Q, T]:  m_L a_L + T p = -m_L g e3;  m_Q a_Q - T p = f R e3 - m_Q g e3;
    and d^2/dt^2 |x_L - x_Q|^2 = 0 gives r . (a_L - a_Q) = -|v_L - v_Q|^2 with r = L p.
    """
    mq, ml, l, g = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length, vehicle.gravity
    out = []
    for xi, ui in zip(x, u):
        p, w = xi[S.IP], xi[S.IOMEGA_L]
        R = xi[S.IR].reshape(3, 3)
        vrel = l * np.cross(w, p)  # v_L - v_Q from (1) and (7)
        A = np.zeros((7, 7))
        b = np.zeros(7)
        A[0:3, 0:3] = ml * np.eye(3)
        A[0:3, 6] = p
        b[0:3] = -ml * g * E3
        A[3:6, 3:6] = mq * np.eye(3)
        A[3:6, 6] = -p
        b[3:6] = ui[0] * R[:, 2] - mq * g * E3
        A[6, 0:3] = l * p
        A[6, 3:6] = -l * p
        b[6] = -vrel @ vrel
        out.append(np.linalg.solve(A, b))
    out = np.array(out)
    return out[:, 0:3], out[:, 3:6], out[:, 6]


def pddot_from_rhs(x, xdot):
    p, w, wdot = x[:, S.IP], x[:, S.IOMEGA_L], xdot[:, S.IOMEGA_L]
    return np.cross(wdot, p) + np.cross(w, np.cross(w, p))


def test_rhs_matches_constrained_newton_euler(rng, veh3):
    x, u = random_taut(rng, 50)
    xdot = S.rhs(x, u, veh3)
    a_l, a_q, T = newton_euler(x, u, veh3)
    l = veh3.cable_length
    pdd_ne = (a_l - a_q) / l
    np.testing.assert_allclose(xdot[:, S.IV_L], a_l, rtol=0, atol=ATOL_ID)           # (6)
    np.testing.assert_allclose(pddot_from_rhs(x, xdot), pdd_ne, rtol=0, atol=ATOL_ID)  # (7)-(8)
    # omega = p x pdot on omega . p = 0, hence omegadot = p x pddot.
    np.testing.assert_allclose(xdot[:, S.IOMEGA_L], np.cross(x[:, S.IP], pdd_ne), rtol=0, atol=ATOL_ID)
    np.testing.assert_allclose(S.tension(x, u, veh3), T, rtol=0, atol=ATOL_ID)       # erratum M3
    np.testing.assert_allclose(xdot[:, S.IX_L], x[:, S.IV_L], rtol=0, atol=0)
    np.testing.assert_allclose(xdot[:, S.IP], np.cross(x[:, S.IOMEGA_L], x[:, S.IP]), rtol=0, atol=0)


def test_erratum_m4_printed_eq8_fails_off_omega_dot_p_zero(rng, veh3):
    """Printed (8) moves p wrongly when omega . p != 0; the corrected rhs still matches (22)-(24)."""
    x, u = random_taut(rng, 50, omega_p=0.7)
    xdot = S.rhs(x, u, veh3)
    a_l, a_q, _ = newton_euler(x, u, veh3)
    pdd_ne = (a_l - a_q) / veh3.cable_length
    np.testing.assert_allclose(pddot_from_rhs(x, xdot), pdd_ne, rtol=0, atol=ATOL_ID)
    # d/dt (omega . p) = 0 along the corrected (8).
    wp_rate = np.sum(xdot[:, S.IOMEGA_L] * x[:, S.IP] + x[:, S.IOMEGA_L] * xdot[:, S.IP], axis=1)
    np.testing.assert_allclose(wp_rate, 0.0, atol=ATOL_ID)
    # The printed form m_Q L omegadot = -p x f R e3 misses p'' by |omega.p| |pdot| (order 1 here).
    p = x[:, S.IP]
    printed = xdot.copy()
    printed[:, S.IOMEGA_L] = -np.cross(p, u[:, :1] * x[:, S.IR].reshape(-1, 3, 3)[:, :, 2]) / (
        veh3.quad_mass * veh3.cable_length)
    assert np.min(np.linalg.norm(pddot_from_rhs(x, printed) - pdd_ne, axis=1)) > 1e-2


def test_attitude_obeys_euler_angular_momentum_law(rng, veh3):
    """d/dt (R J Omega) = R M (inertial angular momentum balance, equivalent to (9)-(10))."""
    x, u = random_taut(rng, 30)
    u[:, 1:] = rng.normal(size=(30, 3)) * 1e-2
    xdot = S.rhs(x, u, veh3)
    R, Rdot = x[:, S.IR].reshape(-1, 3, 3), xdot[:, S.IR].reshape(-1, 3, 3)
    Om, Omdot = x[:, S.IOMEGA_Q], xdot[:, S.IOMEGA_Q]
    dH = np.einsum("nij,jk,nk->ni", Rdot, J3, Om) + np.einsum("nij,jk,nk->ni", R, J3, Omdot)
    np.testing.assert_allclose(dH, np.einsum("nij,nj->ni", R, u[:, 1:]), rtol=0, atol=ATOL_ID)
    # Slack mode uses the same (15)-(16).
    xs = S.taut_to_slack(x, veh3)
    np.testing.assert_allclose(S.rhs_slack(xs, u, veh3)[:, S.IS_OMEGA_Q], Omdot, rtol=0, atol=0)


def test_hover_equilibrium_and_tension(veh3):
    x = np.zeros(S.N_X)
    x[S.IP] = -E3
    x[S.IR] = np.eye(3).ravel()
    u = np.array([veh3.hover_thrust, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(S.rhs(x, u, veh3), 0.0, atol=1e-14)
    np.testing.assert_allclose(S.tension(x, u, veh3), veh3.load_mass * veh3.gravity, rtol=1e-14)


# --------------------------------------------------------------------------- 2. planar restriction

def random_planar(rng, n):
    xp = rng.normal(size=(n, planar.N_X))
    up = np.c_[rng.uniform(2.0, 10.0, n), 0.01 * rng.normal(size=n)]
    return xp, up


def embed_taut_derivative(xp, dp):
    """d/dt from_planar(xp(t)) by the chain rule, from the planar derivative dp."""
    n = xp.shape[0]
    out = np.zeros((n, S.N_X))
    out[:, [1, 2]] = dp[:, [planar.XL, planar.ZL]]
    out[:, [4, 5]] = dp[:, [planar.VXL, planar.VZL]]
    phl, dphl = xp[:, planar.PHI_L], xp[:, planar.DPHI_L]
    out[:, [7, 8]] = np.c_[np.cos(phl), np.sin(phl)] * dphl[:, None]
    out[:, 9] = dp[:, planar.DPHI_L]
    phq, dphq = xp[:, planar.PHI_Q], xp[:, planar.DPHI_Q]
    c, s = np.cos(phq), np.sin(phq)
    dR = np.zeros((n, 3, 3))
    dR[:, 1, 1], dR[:, 1, 2], dR[:, 2, 1], dR[:, 2, 2] = -s, -c, c, -s
    out[:, S.IR] = (dR * dphq[:, None, None]).reshape(n, 9)
    out[:, 21] = dp[:, planar.DPHI_Q]
    return out


@pytest.mark.parametrize("J", [None, np.diag([0.0023, 0.0031, 0.0047])])
def test_planar_restriction_taut(rng, J):
    veh = HUMMINGBIRD if J is None else dataclasses.replace(HUMMINGBIRD, quad_inertia=J)
    xp, up = random_planar(rng, 40)
    x3, u3 = S.from_planar(xp, veh), S.from_planar_input(up)
    d3 = S.rhs(x3, u3, veh)
    expect = embed_taut_derivative(xp, planar.rhs(xp, up, veh))
    np.testing.assert_allclose(d3, expect, rtol=ATOL_PLANAR, atol=ATOL_PLANAR)
    np.testing.assert_allclose(S.tension(x3, u3, veh), planar.tension(xp, up, veh), atol=ATOL_PLANAR)
    np.testing.assert_allclose(S.energy(x3, veh), planar.energy(xp, veh), atol=ATOL_PLANAR)
    np.testing.assert_allclose(S.input_power(x3, u3, veh), planar.input_power(xp, up, veh), atol=ATOL_PLANAR)
    np.testing.assert_allclose(S.quad_position(x3, veh)[:, 1:], planar.quad_position(xp, veh), atol=ATOL_PLANAR)
    np.testing.assert_allclose(S.quad_velocity(x3, veh)[:, 1:], planar.quad_velocity(xp, veh), atol=ATOL_PLANAR)
    xs3 = S.taut_to_slack(x3, veh)
    np.testing.assert_allclose(S.to_planar_slack(xs3), _wrap_slack(planar.taut_to_slack(xp, veh)),
                               atol=ATOL_PLANAR)


def _wrap_taut(xp):
    out = xp.copy()
    out[:, [planar.PHI_L, planar.PHI_Q]] = np.angle(np.exp(1j * xp[:, [planar.PHI_L, planar.PHI_Q]]))
    return out


def _wrap_slack(xp):
    out = xp.copy()
    out[:, planar.S_PHI_Q] = np.angle(np.exp(1j * xp[:, planar.S_PHI_Q]))
    return out


def test_planar_restriction_slack(rng, vehicle):
    xsp = rng.normal(size=(40, planar.N_XS))
    up = np.c_[rng.uniform(2.0, 10.0, 40), 0.01 * rng.normal(size=40)]
    xs3, u3 = S.from_planar_slack(xsp), S.from_planar_input(up)
    d3 = S.rhs_slack(xs3, u3, vehicle)
    dp = planar.rhs_slack(xsp, up, vehicle)
    expect = np.zeros_like(d3)
    for (iy, iz), sl in (((planar.S_XL, planar.S_ZL), S.IS_X_L), ((planar.S_VXL, planar.S_VZL), S.IS_V_L),
                         ((planar.S_XQ, planar.S_ZQ), S.IS_X_Q), ((planar.S_VXQ, planar.S_VZQ), S.IS_V_Q)):
        expect[:, sl.start + 1], expect[:, sl.start + 2] = dp[:, iy], dp[:, iz]
    phq, dphq = xsp[:, planar.S_PHI_Q], xsp[:, planar.S_DPHI_Q]
    c, s = np.cos(phq), np.sin(phq)
    dR = np.zeros((40, 3, 3))
    dR[:, 1, 1], dR[:, 1, 2], dR[:, 2, 1], dR[:, 2, 2] = -s, -c, c, -s
    expect[:, S.IS_R] = (dR * dphq[:, None, None]).reshape(40, 9)
    expect[:, S.IS_OMEGA_Q.start] = dp[:, planar.S_DPHI_Q]
    np.testing.assert_allclose(d3, expect, rtol=ATOL_PLANAR, atol=ATOL_PLANAR)
    np.testing.assert_allclose(S.energy_slack(xs3, vehicle), planar.energy_slack(xsp, vehicle), atol=ATOL_PLANAR)
    np.testing.assert_allclose(S.input_power_slack(xs3, u3, vehicle),
                               planar.input_power_slack(xsp, up, vehicle), atol=ATOL_PLANAR)
    np.testing.assert_allclose(S.cable_gap(xs3, vehicle), planar.cable_gap(xsp, vehicle), atol=ATOL_PLANAR)
    np.testing.assert_allclose(S.separation_rate(xs3, vehicle), planar.separation_rate(xsp, vehicle),
                               atol=ATOL_PLANAR)
    for e in (0.0, 0.5, 1.0):
        np.testing.assert_allclose(S.to_planar_slack(S.impact(xs3, vehicle, e)),
                                   _wrap_slack(planar.impact(xsp, vehicle, e)), atol=ATOL_PLANAR)
    # On the guard |r| = l the two slack -> taut charts coincide.
    xp_taut, _ = random_planar(rng, 40)
    on_guard = planar.impact(planar.taut_to_slack(xp_taut, vehicle), vehicle, 0.0)
    np.testing.assert_allclose(S.to_planar(S.slack_to_taut(S.from_planar_slack(on_guard), vehicle)),
                               _wrap_taut(planar.slack_to_taut(on_guard, vehicle)), atol=ATOL_PLANAR)


def test_planar_round_trips(rng):
    xp, up = random_planar(rng, 20)
    x3 = S.from_planar(xp)
    np.testing.assert_allclose(S.to_planar(x3), _wrap_taut(xp), atol=1e-14)
    np.testing.assert_allclose(S.project(x3), x3, atol=1e-14)  # the embedding lies on the constraint set
    np.testing.assert_allclose(S.to_planar_input(S.from_planar_input(up)), up, atol=0)
    xsp = rng.normal(size=(20, planar.N_XS))
    np.testing.assert_allclose(S.to_planar_slack(S.from_planar_slack(xsp)), _wrap_slack(xsp), atol=1e-14)


# --------------------------------------------------------------------------- 3. energy and power

def test_instantaneous_power_balance(rng, veh3):
    """d(energy)/dt along rhs equals input_power (central difference along the vector field)."""
    eps = 1e-5
    x, u = random_taut(rng, 30)
    F = S.rhs(x, u, veh3)
    dE = (S.energy(x + eps * F, veh3) - S.energy(x - eps * F, veh3)) / (2 * eps)
    P = S.input_power(x, u, veh3)
    np.testing.assert_allclose(dE, P, rtol=RTOL_FD, atol=RTOL_FD)
    xs = random_slack(rng, 30, veh3, on_guard=False)
    Fs = S.rhs_slack(xs, u, veh3)
    dEs = (S.energy_slack(xs + eps * Fs, veh3) - S.energy_slack(xs - eps * Fs, veh3)) / (2 * eps)
    np.testing.assert_allclose(dEs, S.input_power_slack(xs, u, veh3), rtol=RTOL_FD, atol=RTOL_FD)
    # Coordinate change preserves energy.
    np.testing.assert_allclose(S.energy_slack(S.taut_to_slack(x, veh3), veh3), S.energy(x, veh3), atol=ATOL_ID)


def _u_varying(vehicle):
    f0 = vehicle.hover_thrust

    def u_fn(t, x):
        t = np.asarray(t, dtype=float)
        return np.stack([f0 * (1.0 + 0.2 * np.sin(3.0 * t)), 2e-4 * np.sin(2.0 * t),
                         2e-4 * np.cos(5.0 * t), 1e-4 * np.sin(t)], axis=-1)
    return u_fn


def _swing_state(vehicle):
    x = np.zeros(S.N_X)
    p = np.array([np.sin(0.6) * np.cos(0.3), np.sin(0.6) * np.sin(0.3), -np.cos(0.6)])
    x[S.IP] = p
    w = np.array([0.4, -1.1, 0.3])
    x[S.IOMEGA_L] = w - (w @ p) * p
    x[S.IV_L] = [0.3, -0.2, 0.5]
    x[S.IR] = Rotation.from_euler("xyz", [0.1, -0.2, 0.3]).as_matrix().ravel()
    x[S.IOMEGA_Q] = [0.5, -0.3, 0.8]
    return x


def test_power_balance_over_run(veh3):
    """energy(t) - energy(0) = int_0^t input_power dt along a run with time-varying inputs."""
    t = np.linspace(0.0, 3.0, 1501)
    u_fn = _u_varying(veh3)
    X = S.integrate(_swing_state(veh3), u_fn, t, veh3)
    E = S.energy(X, veh3)
    P = S.input_power(X, u_fn(t, X), veh3)
    W = cumulative_simpson(P, x=t, initial=0.0)
    scale = np.max(np.abs(W))
    assert scale > 1.0  # the inputs do real work
    np.testing.assert_allclose(E - E[0], W, rtol=0, atol=RTOL_POWER * scale)


def test_no_work_conserves_energy_and_momenta(veh3):
    """f = 0, M = 0 from a swinging, tumbling state: energy, angular momentum R J Omega and
    horizontal total momentum are conserved; vertical momentum falls at -m g."""
    t = np.linspace(0.0, 4.0, 2001)
    X = S.integrate(_swing_state(veh3), lambda t, x: np.zeros(4), t, veh3)
    T = S.tension(X, np.zeros(4), veh3)
    assert np.all(T > 0.0)  # centripetal only (f = 0): the taut model is physical here
    E = S.energy(X, veh3)
    ke = E - veh3.gravity * (veh3.load_mass * X[:, 2] + veh3.quad_mass * S.quad_position(X, veh3)[:, 2])
    np.testing.assert_allclose(E, E[0], rtol=0, atol=RTOL_ENERGY * ke.max())
    Pm = veh3.load_mass * X[:, S.IV_L] + veh3.quad_mass * S.quad_velocity(X, veh3)
    np.testing.assert_allclose(Pm - Pm[0], -veh3.total_mass * veh3.gravity * t[:, None] * E3,
                               rtol=0, atol=ATOL_ID * 10)
    H = np.einsum("nij,jk,nk->ni", X[:, S.IR].reshape(-1, 3, 3), J3, X[:, S.IOMEGA_Q])
    np.testing.assert_allclose(H, np.broadcast_to(H[0], H.shape), rtol=0,
                               atol=RTOL_ENERGY * np.linalg.norm(H[0]))


def test_integrate_matches_solve_ivp(veh3):
    t = np.linspace(0.0, 2.0, 2001)
    u_fn = _u_varying(veh3)
    x0 = _swing_state(veh3)
    X = S.integrate(x0, u_fn, t, veh3)
    sol = solve_ivp(lambda tt, x: S.rhs(x, u_fn(tt, x), veh3), (0.0, 2.0), x0, method="DOP853",
                    t_eval=t[::500], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(X[::500], sol.y.T, rtol=0, atol=ATOL_IVP)


def test_step_slack_exact_for_polynomial_motion(veh3):
    """Free fall (12) and (14) with R fixed and f(t) quadratic are quartic in t: RK4 is exact,
    and only if the input is sampled at the stage times."""
    xs0 = np.zeros(S.N_XS)
    xs0[S.IS_X_L] = [0.1, 0.2, -1.0]
    xs0[S.IS_V_L] = [0.5, -0.3, 1.2]
    xs0[S.IS_V_Q] = [-0.2, 0.1, 0.4]
    R = Rotation.from_euler("xyz", [0.2, -0.1, 0.4]).as_matrix()
    xs0[S.IS_R] = R.ravel()
    f = np.array([5.0, 2.0, -1.5])  # f(t) = f0 + f1 t + f2 t^2
    u_fn = lambda t, x: np.array([f[0] + f[1] * t + f[2] * t * t, 0.0, 0.0, 0.0])  # noqa: E731
    t = np.linspace(0.0, 1.0, 11)
    XS = S.integrate_slack(xs0, u_fn, t, veh3)
    g, mq = veh3.gravity, veh3.quad_mass
    tt = t[:, None]
    xl = xs0[S.IS_X_L] + xs0[S.IS_V_L] * tt - 0.5 * g * tt ** 2 * E3
    Fint2 = f[0] * tt ** 2 / 2 + f[1] * tt ** 3 / 6 + f[2] * tt ** 4 / 12  # double integral of f
    xq = xs0[S.IS_X_Q] + xs0[S.IS_V_Q] * tt + Fint2 * R[:, 2] / mq - 0.5 * g * tt ** 2 * E3
    np.testing.assert_allclose(XS[:, S.IS_X_L], xl, rtol=0, atol=1e-13)
    np.testing.assert_allclose(XS[:, S.IS_X_Q], xq, rtol=0, atol=1e-13)


# --------------------------------------------------------------------------- 4. constraints

def test_constraints_preserved_over_10s(rng, veh3):
    x0, _ = random_taut(rng, 8)
    x0[:, S.IOMEGA_Q] *= 0.2
    u_fn = _u_varying(veh3)
    x = x0
    t, h = 0.0, 1e-2
    for _ in range(1000):
        x = S.step(x, u_fn, t, h, veh3)
        t += h
    p, w, R = x[:, S.IP], x[:, S.IOMEGA_L], x[:, S.IR].reshape(-1, 3, 3)
    assert np.max(np.abs(np.linalg.norm(p, axis=1) - 1.0)) < ATOL_CONSTR
    assert np.max(np.abs(np.sum(p * w, axis=1))) < ATOL_CONSTR
    assert np.max(np.linalg.norm(np.swapaxes(R, 1, 2) @ R - np.eye(3), axis=(1, 2))) < ATOL_CONSTR
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=ATOL_CONSTR)


def test_project_is_polar_factor(rng):
    x, _ = random_taut(rng, 20)
    np.testing.assert_allclose(S.project(x), x, atol=1e-14)  # identity on the constraint set
    noisy = x + 1e-2 * rng.normal(size=x.shape)
    y = S.project(noisy)
    np.testing.assert_allclose(S.project(y), y, atol=1e-14)  # idempotent
    # omega loses only its p-component: pdot = omega x p is unchanged for the normalised p.
    np.testing.assert_allclose(np.cross(y[:, S.IOMEGA_L], y[:, S.IP]),
                               np.cross(noisy[:, S.IOMEGA_L], y[:, S.IP]), atol=1e-14)
    # Polar decomposition: A = Q H with H = Q^T A symmetric positive definite.
    A = noisy[:, S.IR].reshape(-1, 3, 3)
    Q = y[:, S.IR].reshape(-1, 3, 3)
    H = np.swapaxes(Q, 1, 2) @ A
    np.testing.assert_allclose(H, np.swapaxes(H, 1, 2), atol=1e-14)
    assert np.all(np.linalg.eigvalsh(H) > 0)
    # A reflection maps to a proper rotation.
    refl = np.diag([1.0, 1.0, -1.0]) @ Q[0] * 1.01
    np.testing.assert_allclose(np.linalg.det(S.project_rotation(refl)), 1.0, atol=1e-14)


# --------------------------------------------------------------------------- 5. impact

@pytest.mark.parametrize("e", [0.0, 0.5, 1.0])
def test_impact(rng, veh3, e):
    xs = random_slack(rng, 200, veh3)
    s = S.separation_rate(xs, veh3)
    assert np.any(s > 0) and np.any(s < 0)
    post = S.impact(xs, veh3, e)
    mq, ml = veh3.quad_mass, veh3.load_mass
    mom = lambda z: ml * z[:, S.IS_V_L] + mq * z[:, S.IS_V_Q]  # noqa: E731
    np.testing.assert_allclose(mom(post), mom(xs), rtol=0, atol=ATOL_MOMENTUM)
    ke = lambda z: S.energy_slack(z, veh3)  # noqa: E731  (positions unchanged: potential cancels)
    assert np.all(ke(post) <= ke(xs) + 1e-14)
    dke_expected = np.where(s > 0, 0.5 * (1 - e * e) * veh3.reduced_mass * s * s, 0.0)
    np.testing.assert_allclose(ke(xs) - ke(post), dke_expected, atol=1e-12)
    np.testing.assert_allclose(S.separation_rate(post, veh3), np.where(s > 0, -e * s, s), atol=1e-12)
    np.testing.assert_allclose(post[s <= 0], xs[s <= 0], atol=0)
    np.testing.assert_allclose(np.delete(post, np.r_[S.IS_V_L, S.IS_V_Q], axis=1),
                               np.delete(xs, np.r_[S.IS_V_L, S.IS_V_Q], axis=1), atol=0)
    if e == 0.0:
        # After an inelastic jerk the taut chart reproduces the slack state: v_Q = v_L - L pdot.
        hit = post[s > 0]
        x = S.slack_to_taut(hit, veh3)
        np.testing.assert_allclose(S.taut_to_slack(x, veh3), hit, atol=ATOL_ID)
        np.testing.assert_allclose(S.project(x), x, atol=1e-14)


def test_taut_slack_round_trip(rng, veh3):
    x, _ = random_taut(rng, 20)
    np.testing.assert_allclose(S.slack_to_taut(S.taut_to_slack(x, veh3), veh3), x, atol=ATOL_ID)
    xs = S.taut_to_slack(x, veh3)
    np.testing.assert_allclose(S.cable_gap(xs, veh3), 0.0, atol=ATOL_ID)
    np.testing.assert_allclose(S.separation_rate(xs, veh3), 0.0, atol=ATOL_ID)


# --------------------------------------------------------------------------- 6. batching

def test_batched_equals_looped(rng, veh3):
    x, u = random_taut(rng, 12)
    xs = random_slack(rng, 12, veh3, on_guard=False)
    u_fn = _u_varying(veh3)
    for fn, z in ((S.rhs, x), (S.tension, x), (S.input_power, x), (S.rhs_slack, xs),
                  (S.input_power_slack, xs)):
        looped = np.stack([fn(zi, ui, veh3) for zi, ui in zip(z, u)])
        np.testing.assert_allclose(fn(z, u, veh3), looped, rtol=0, atol=0)
    for fn, z in ((S.energy, x), (S.quad_velocity, x), (S.taut_to_slack, x), (S.energy_slack, xs),
                  (S.slack_to_taut, xs), (S.cable_gap, xs), (S.impact, xs)):
        np.testing.assert_allclose(fn(z, veh3), np.stack([fn(zi, veh3) for zi in z]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(S.step(x, u_fn, 0.3, 1e-2, veh3),
                               np.stack([S.step(xi, u_fn, 0.3, 1e-2, veh3) for xi in x]), atol=1e-14)
    # Extra leading dims.
    np.testing.assert_allclose(S.rhs(x.reshape(3, 4, -1), u.reshape(3, 4, -1), veh3).reshape(12, -1),
                               S.rhs(x, u, veh3), atol=0)


def test_vehicle_parameter_arrays_broadcast(rng):
    B = 5
    mq, ml, l = rng.uniform(0.4, 0.6, B), rng.uniform(0.05, 0.2, B), rng.uniform(0.5, 1.5, B)
    for J in (J3, rng.uniform(2e-3, 4e-3, B)):
        vb = Vehicle(quad_mass=mq, load_mass=ml, cable_length=l, quad_inertia=J)
        singles = [Vehicle(quad_mass=mq[i], load_mass=ml[i], cable_length=l[i],
                           quad_inertia=J if np.ndim(J) == 2 else J[i]) for i in range(B)]
        x, u = random_taut(rng, B)
        xs = random_slack(rng, B, HUMMINGBIRD, on_guard=False)
        np.testing.assert_allclose(S.rhs(x, u, vb), np.stack([S.rhs(x[i], u[i], v) for i, v in enumerate(singles)]),
                                   atol=1e-14)
        np.testing.assert_allclose(S.rhs_slack(xs, u, vb),
                                   np.stack([S.rhs_slack(xs[i], u[i], v) for i, v in enumerate(singles)]), atol=1e-14)
        np.testing.assert_allclose(S.energy(x, vb), [S.energy(x[i], v) for i, v in enumerate(singles)], atol=1e-14)
        np.testing.assert_allclose(S.impact(xs, vb, 0.5),
                                   np.stack([S.impact(xs[i], v, 0.5) for i, v in enumerate(singles)]), atol=1e-14)
        # One state, B vehicles -> B derivatives.
        np.testing.assert_allclose(S.rhs(x[0], u[0], vb),
                                   np.stack([S.rhs(x[0], u[0], v) for v in singles]), atol=1e-14)


# --------------------------------------------------------------------------- 7. bad input

def test_bad_input_raises_config_or_shape_error(veh3):
    """A malformed value is a ConfigError, an array of the wrong shape a ShapeError (both ValueError)."""
    x = np.zeros(S.N_X)
    u = np.zeros(S.N_U)
    vb = Vehicle(quad_mass=np.ones(3), load_mass=0.1, cable_length=1.0, quad_inertia=J3)
    cases = [
        lambda: S.rhs(np.zeros(23), u, veh3),
        lambda: S.rhs(x, np.zeros(2), veh3),
        lambda: S.rhs(5.0, u, veh3),
        lambda: S.rhs(np.zeros((2, 24)), np.zeros((3, 4)), veh3),
        lambda: S.rhs(np.zeros((2, 24)), u, vb),
        lambda: S.rhs(x, u, "hummingbird"),
        lambda: S.rhs_slack(np.zeros(10), u, veh3),
        lambda: S.tension(x, np.zeros(5), veh3),
        lambda: S.impact(np.zeros(24), veh3, restitution=1.5),
        lambda: S.impact(np.zeros(24), veh3, restitution="x"),
        lambda: S.integrate(x, lambda t, x: u, [0.0, 1.0, 0.5], veh3),
        lambda: S.integrate(x, lambda t, x: u, [[0.0, 1.0]], veh3),
        lambda: S.step(x, lambda t, x: np.zeros(3), 0.0, 0.1, veh3),
        lambda: S.project(np.zeros(8)),
        lambda: S.project_rotation(np.eye(2)),
        lambda: S.from_planar(np.zeros(24)),
        lambda: S.from_planar_input(np.zeros(4)),
        lambda: S.hat(np.zeros(2)),
    ]
    for case in cases:
        with pytest.raises((ConfigError, ShapeError)):
            case()
