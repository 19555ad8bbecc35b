"""The planar model (paper (17)-(20), corrected) against independent oracles."""

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from slung_ctrl import ConfigError, ShapeError, Vehicle
from slung_ctrl.models import planar

ATOL_IDENTITY = 1e-10
ATOL_MOMENTUM = 1e-12


def random_states(rng, batch):
    x = rng.normal(size=(batch, planar.N_X))
    x[:, planar.PHI_L] = rng.uniform(-1.2, 1.2, batch)
    x[:, planar.PHI_Q] = rng.uniform(-1.0, 1.0, batch)
    u = np.column_stack([rng.uniform(2.0, 12.0, batch), rng.normal(scale=0.05, size=batch)])
    return x, u


def newton_euler(x, u, v):
    """Paper (22)-(24) with the tension T as an unknown, solved as a linear system.

    Unknowns (xddot_L, zddot_L, phiddot_L, T); equations: load (24) and quadrotor (22) in x and z,
    with xddot_Q = xddot_L - l pddot from (1).
    """
    mq, ml, l, g = v.quad_mass, v.load_mass, v.cable_length, v.gravity
    phl, phq, dphl = x[planar.PHI_L], x[planar.PHI_Q], x[planar.DPHI_L]
    f, M = u
    p = np.array([np.sin(phl), -np.cos(phl)])
    dp_dphi = np.array([np.cos(phl), np.sin(phl)])  # pddot = phiddot dp_dphi - phidot^2 p
    re3 = np.array([-np.sin(phq), np.cos(phq)])
    e3 = np.array([0.0, 1.0])
    A = np.zeros((4, 4))
    b = np.zeros(4)
    # load: m_L a_L + T p = -m_L g e3
    A[0:2, 0:2] = ml * np.eye(2)
    A[0:2, 3] = p
    b[0:2] = -ml * g * e3
    # quadrotor: m_Q (a_L - l (phiddot dp - phidot^2 p)) - T p = f R e3 - m_Q g e3
    A[2:4, 0:2] = mq * np.eye(2)
    A[2:4, 2] = -mq * l * dp_dphi
    A[2:4, 3] = -p
    b[2:4] = f * re3 - mq * g * e3 - mq * l * dphl**2 * p
    sol = np.linalg.solve(A, b)
    xdot = np.empty(8)
    xdot[:4] = x[4:]
    xdot[planar.VXL], xdot[planar.VZL], xdot[planar.DPHI_L] = sol[0], sol[1], sol[2]
    xdot[planar.DPHI_Q] = M / v.planar_inertia
    return xdot, sol[3]


def test_rhs_matches_newton_euler(rng, vehicle):
    x, u = random_states(rng, 64)
    got = planar.rhs(x, u, vehicle)
    tens = planar.tension(x, u, vehicle)
    for i in range(len(x)):
        ref, T = newton_euler(x[i], u[i], vehicle)
        np.testing.assert_allclose(got[i], ref, rtol=0, atol=ATOL_IDENTITY)
        assert abs(tens[i] - T) < ATOL_IDENTITY


def test_rhs_matches_lagrangian_sympy(rng, vehicle):
    """Euler-Lagrange equations of (2)-(3) in the plane, derived symbolically."""
    t = sp.symbols("t")
    mq, ml, l, g, J, f, M = sp.symbols("m_Q m_L l g J f M", positive=True)
    xl, zl, phl, phq = (sp.Function(n)(t) for n in ("x_L", "z_L", "phi_L", "phi_Q"))
    q = [xl, zl, phl, phq]
    xq, zq = xl - l * sp.sin(phl), zl + l * sp.cos(phl)
    T = ml / 2 * (xl.diff(t) ** 2 + zl.diff(t) ** 2) + mq / 2 * (xq.diff(t) ** 2 + zq.diff(t) ** 2)
    T += J / 2 * phq.diff(t) ** 2
    U = g * (ml * zl + mq * zq)
    L = T - U
    # generalised forces of the thrust f R e3 applied at x_Q, and of the moment M on phi_Q
    Fx, Fz = -f * sp.sin(phq), f * sp.cos(phq)
    Q = [sp.diff(xq, qi) * Fx + sp.diff(zq, qi) * Fz for qi in q]
    Q[3] += M
    eqs = [sp.diff(L.diff(qi.diff(t)), t) - L.diff(qi) - Qi for qi, Qi in zip(q, Q)]
    acc = [qi.diff(t, 2) for qi in q]
    sol = sp.solve(eqs, acc, dict=True)[0]
    sym_state = sp.symbols("s0:8")
    subs = {qi.diff(t): sym_state[4 + k] for k, qi in enumerate(q)}
    subs.update({qi: sym_state[k] for k, qi in enumerate(q)})
    exprs = [sol[a].subs(subs) for a in acc]
    fn = sp.lambdify((sym_state, mq, ml, l, g, J, f, M), exprs, "numpy")
    x, u = random_states(rng, 32)
    got = planar.rhs(x, u, vehicle)
    for i in range(len(x)):
        acc_i = fn(x[i], vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length, vehicle.gravity,
                   vehicle.planar_inertia, u[i, 0], u[i, 1])
        np.testing.assert_allclose(got[i, 4:], np.array(acc_i, dtype=float), rtol=0, atol=ATOL_IDENTITY)


def test_printed_eq18_19_are_wrong_at_hover(vehicle):
    """Errata M1/M2: the printed (18) and (19) do not hold the hover equilibrium."""
    m = vehicle.total_mass
    f = vehicle.hover_thrust
    p = np.array([0.0, -1.0])
    # printed (18): m (vdot + g e3) = (+f cos(0) - 0) p  ->  vdot_z = -f/m - g = -2 g, not 0
    vdot_printed = (f * 1.0) * p / m - np.array([0.0, vehicle.gravity])
    assert abs(vdot_printed[1] + 2 * vehicle.gravity) < 1e-12
    # corrected model: hover is an equilibrium
    xdot = planar.rhs(np.zeros(8), np.array([f, 0.0]), vehicle)
    np.testing.assert_allclose(xdot, 0.0, atol=1e-14)
    # printed (19) lacks f: at phi_Q - phi_L = 0.1 it gives sin(0.1)/(m_Q l), the model f sin(0.1)/(m_Q l)
    x = np.zeros(8)
    x[planar.PHI_Q] = 0.1
    acc = planar.rhs(x, np.array([f, 0.0]), vehicle)[planar.DPHI_L]
    np.testing.assert_allclose(acc, f * np.sin(0.1) / (vehicle.quad_mass * vehicle.cable_length), rtol=1e-14)
    printed = np.sin(0.1) / (vehicle.quad_mass * vehicle.cable_length)
    np.testing.assert_allclose(acc / printed, f, rtol=1e-12)  # printed form is off by the factor f


def _inputs(t):
    return np.array([5.0 + 1.5 * np.sin(2.0 * t), 0.004 * np.cos(3.0 * t)])


def test_power_balance(vehicle):
    """d(energy)/dt = f R e3 . v_Q + M phidot_Q: energy change equals the input work."""

    def f(t, y):
        x = y[:8]
        u = _inputs(t)
        return np.concatenate([planar.rhs(x, u, vehicle), [planar.input_power(x, u, vehicle)]])

    x0 = np.array([0.0, 0.0, 0.4, -0.2, 0.3, -0.1, 0.5, 1.0])
    sol = solve_ivp(f, (0.0, 3.0), np.concatenate([x0, [0.0]]), rtol=1e-12, atol=1e-12, method="DOP853")
    e0, e1 = planar.energy(x0, vehicle), planar.energy(sol.y[:8, -1], vehicle)
    work = sol.y[8, -1]
    assert abs(work) > 1.0  # the test means something: the inputs do real work
    assert abs((e1 - e0) - work) < 1e-8


def test_energy_conserved_without_input_work(vehicle):
    """f = 0 and M = 0: no input does work, so T + U is constant (the taut equations still hold)."""
    x0 = np.array([0.0, 0.0, 0.8, 0.1, 0.0, 0.0, 2.0, 0.3])
    u = np.zeros(2)
    sol = solve_ivp(lambda t, x: planar.rhs(x, u, vehicle), (0.0, 5.0), x0, rtol=1e-12, atol=1e-12,
                    method="DOP853")
    e = planar.energy(sol.y.T, vehicle)
    assert np.max(np.abs(e - e[0])) < 1e-9 * max(1.0, abs(e[0]))


def test_batch_matches_loop(rng, vehicle):
    x, u = random_states(rng, 16)
    batched = planar.rhs(x, u, vehicle)
    looped = np.stack([planar.rhs(xi, ui, vehicle) for xi, ui in zip(x, u)])
    np.testing.assert_allclose(batched, looped, rtol=0, atol=0)
    tb = planar.tension(x, u, vehicle)
    tl = np.array([planar.tension(xi, ui, vehicle) for xi, ui in zip(x, u)])
    np.testing.assert_allclose(tb, tl, rtol=0, atol=0)


def test_parameter_arrays_broadcast(rng):
    B = 5
    masses = np.linspace(0.4, 0.6, B)
    vb = Vehicle(quad_mass=masses, load_mass=0.09, cable_length=1.0, quad_inertia=0.0023)
    x, u = random_states(rng, B)
    got = planar.rhs(x, u, vb)
    for i in range(B):
        vi = Vehicle(quad_mass=masses[i], load_mass=0.09, cable_length=1.0, quad_inertia=0.0023)
        np.testing.assert_allclose(got[i], planar.rhs(x[i], u[i], vi), rtol=0, atol=1e-15)


def test_slack_roundtrip_and_quad_kinematics(rng, vehicle):
    x, _ = random_states(rng, 20)
    xs = planar.taut_to_slack(x, vehicle)
    np.testing.assert_allclose(planar.cable_gap(xs, vehicle), 0.0, atol=1e-14)
    np.testing.assert_allclose(planar.separation_rate(xs, vehicle), 0.0, atol=1e-12)
    back = planar.slack_to_taut(xs, vehicle)
    dphi = np.angle(np.exp(1j * (back[:, planar.PHI_L] - x[:, planar.PHI_L])))
    np.testing.assert_allclose(dphi, 0.0, atol=1e-13)
    np.testing.assert_allclose(back[:, planar.DPHI_L], x[:, planar.DPHI_L], atol=1e-12)
    np.testing.assert_allclose(planar.energy(x, vehicle), planar.energy_slack(xs, vehicle), rtol=1e-13)


def test_impact_conserves_momentum_and_dissipates(rng, vehicle):
    mq, ml = vehicle.quad_mass, vehicle.load_mass
    xs = rng.normal(size=(200, planar.N_XS))
    for e in (0.0, 0.5, 1.0):
        after = planar.impact(xs, vehicle, restitution=e)
        mom = lambda s: ml * s[:, [5, 6]] + mq * s[:, [7, 8]]  # noqa: E731
        np.testing.assert_allclose(mom(after), mom(xs), rtol=0, atol=ATOL_MOMENTUM)
        de = planar.energy_slack(after, vehicle) - planar.energy_slack(xs, vehicle)
        assert np.all(de <= 1e-12)
        s0, s1 = planar.separation_rate(xs, vehicle), planar.separation_rate(after, vehicle)
        sep = s0 > 0
        np.testing.assert_allclose(s1[sep], -e * s0[sep], atol=1e-12)
        np.testing.assert_allclose(s1[~sep], s0[~sep], atol=1e-15)  # approaching: no impulse
        # inelastic jerk loses exactly mu s^2 / 2
        if e == 0.0:
            np.testing.assert_allclose(-de[sep], 0.5 * vehicle.reduced_mass * s0[sep] ** 2, rtol=1e-10)


def test_bad_input(vehicle):
    with pytest.raises(ShapeError, match="x"):
        planar.rhs(np.zeros(7), np.zeros(2), vehicle)
    with pytest.raises(ShapeError, match="u"):
        planar.rhs(np.zeros(8), np.zeros(3), vehicle)
    with pytest.raises(ConfigError, match="restitution"):
        planar.impact(np.zeros(10) + 1.0, vehicle, restitution=1.5)
    for bad in (0.0, -1.0, np.nan, np.inf):
        with pytest.raises(ConfigError, match="cable_length"):
            Vehicle(quad_mass=0.5, load_mass=0.09, cable_length=bad, quad_inertia=0.0023)
    with pytest.raises(ConfigError, match="quad_inertia"):
        Vehicle(quad_mass=0.5, load_mass=0.09, cable_length=1.0, quad_inertia=np.diag([1.0, -1.0, 1.0]))
    with pytest.raises(ConfigError, match="symmetric"):
        Vehicle(quad_mass=0.5, load_mass=0.09, cable_length=1.0, quad_inertia=[[1, 0.1, 0], [0, 1, 0], [0, 0, 1]])
