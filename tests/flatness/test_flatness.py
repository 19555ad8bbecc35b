"""Differential flatness (paper Lemma 1, Remark 2): jets, planar and 3D maps.

Oracles: sympy Taylor series and 40-digit mpmath.taylor for the jet arithmetic; the forward models
``models.planar.rhs`` / ``models.spatial.rhs`` and an independent Newton-Euler form
(22)-(24) written here; closed forms at hover and at constant acceleration; solve_ivp.
"""

from __future__ import annotations

from math import factorial

import mpmath
import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from slung_ctrl import ConfigError, FlatnessError, ShapeError, Vehicle
from slung_ctrl.flatness import jets
from slung_ctrl.flatness import planar as fp
from slung_ctrl.flatness import spatial as fs
from slung_ctrl.models import planar as mp
from slung_ctrl.models import spatial as ms

JET_RTOL = 1e-10        # jets vs sympy / mpmath, relative to the size of each derivative
ROUND_TRIP_TOL = 1e-9   # flat state derivative vs the model's rhs (rtol and atol)
IDENTITY_ATOL = 1e-12   # closed forms, batch vs loop, SO(3)
FD_RTOL = 1e-7          # 8th-order central difference sanity check
OPEN_LOOP_ATOL = 1e-6   # load position error of the open-loop flat input over 2 s [m]

# 8th-order central difference weights for the first derivative, offsets -4..4.
FD8 = np.array([1 / 280, -4 / 105, 1 / 5, -4 / 5, 0.0, 4 / 5, -1 / 5, 4 / 105, -1 / 280])


@pytest.fixture
def vehicle3d() -> Vehicle:
    """Hummingbird-like masses with a non-isotropic inertia (so Omega x J Omega matters)."""
    return Vehicle(quad_mass=0.5, load_mass=0.09, cable_length=1.0,
                   quad_inertia=np.diag([2.3e-3, 2.6e-3, 4.1e-3]))


# ----------------------------------------------------------------------------- helpers

def sinusoid_flat(t, amp, omega, phase, poly=None, K=6):
    """Analytic derivatives 0..K of x(t) = sum_i amp_i sin(omega_i t + phase_i) + poly(t).

    amp : (n, d), omega, phase : (n,), poly : (deg + 1, d) coefficients (low order first).
    Returns shape t.shape + (K + 1, d).
    """
    t = np.asarray(t, dtype=float)
    amp, omega, phase = np.atleast_2d(amp), np.asarray(omega, float), np.asarray(phase, float)
    out = np.zeros(t.shape + (K + 1, amp.shape[1]))
    arg = omega * t[..., None] + phase                                     # (..., n)
    for k in range(K + 1):
        out[..., k, :] = np.einsum("...i,id->...d", omega ** k * np.sin(arg + k * np.pi / 2), amp)
    if poly is not None:
        c = np.asarray(poly, dtype=float)
        for k in range(K + 1):
            out[..., k, :] += sum(cj * t[..., None] ** j for j, cj in enumerate(c))
            c = np.polynomial.polynomial.polyder(c, axis=0) if len(c) > 1 else np.zeros_like(c[:1])
    return out


def planar_traj(t):
    """A smooth, well-tensioned planar load trajectory: sinusoids plus a cubic."""
    return sinusoid_flat(t, amp=[[0.4, 0.0], [0.1, 0.15], [0.0, 0.1]], omega=[1.3, 2.7, 2.1],
                         phase=[0.0, 0.4, 1.0], poly=[[0.2, 1.0], [0.3, -0.1], [0.0, 0.05], [-0.02, 0.0]])


def spatial_traj(t):
    flat = sinusoid_flat(t, amp=[[0.4, 0.1, 0.0], [0.1, 0.3, 0.15], [0.0, 0.05, 0.1]],
                         omega=[1.3, 2.7, 2.1], phase=[0.0, 0.4, 1.0],
                         poly=[[0.2, -0.1, 1.0], [0.3, 0.2, -0.1], [0.0, 0.0, 0.05]])
    yaw = sinusoid_flat(t, amp=[[0.3]], omega=[0.9], phase=[0.2], poly=[[0.1], [0.2]], K=2)[..., 0]
    return flat, yaw


def central_difference(fun, t, h):
    """8th-order central difference of fun(t) (array-valued, t-batched) at t."""
    return sum(w * fun(t + (j - 4) * h) for j, w in enumerate(FD8) if w != 0.0) / h


def newton_euler_rhs(x, u, vehicle):
    """Independent 3D taut dynamics from Newton-Euler (22)-(24) and |p| = 1, one sample.

    The tension is the unknown of (22)-(24); the cable constraint p . pddot = -|pdot|^2 with
    pddot = (xddot_L - xddot_Q) / L fixes it. Then omegadot = d/dt (p x pdot) = p x pddot.
    """
    mq, ml, L, g = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length, vehicle.gravity
    J = vehicle.inertia_matrix
    e3 = np.array([0.0, 0.0, 1.0])
    vl, p, w, R, Om = x[3:6], x[6:9], x[9:12], x[12:21].reshape(3, 3), x[21:24]
    f, M = u[0], u[1:]
    pdot = np.cross(w, p)
    F = f * R @ e3
    # p.(a_L - a_Q) = -T (1/m_L + 1/m_Q) - p.F/m_Q = -L |pdot|^2
    T = (L * pdot @ pdot - p @ F / mq) / (1.0 / ml + 1.0 / mq)
    a_l = -T * p / ml - g * e3                                            # (24)
    a_q = (F + T * p) / mq - g * e3                                       # (22)
    pddot = (a_l - a_q) / L
    hat = np.array([[0, -Om[2], Om[1]], [Om[2], 0, -Om[0]], [-Om[1], Om[0], 0]])
    Omdot = np.linalg.solve(J, M - np.cross(Om, J @ Om))                 # (23)
    return np.concatenate([vl, a_l, pdot, np.cross(p, pddot), (R @ hat).ravel(), Omdot]), T


def rot_x(phi):
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_z(psi):
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


# ------------------------------------------------------------------------------- 1. jets

T_SYM = sp.symbols("t")
T0 = sp.Rational(3, 10)


def sympy_derivatives(expr, K=6, at=T0):
    """Derivatives 0..K of a scalar sympy expression at t = at, from its Taylor series."""
    h = sp.symbols("h")
    ser = sp.series(expr.subs(T_SYM, at + h), h, 0, K + 1).removeO()
    return np.array([float(sp.N(factorial(k) * ser.coeff(h, k), 30)) for k in range(K + 1)])


def poly_jet(coeffs, t0, K=6):
    """Jet of the polynomial sum_k coeffs[k] t^k at t0 (exact derivatives)."""
    c = np.asarray(coeffs, dtype=float)
    out = []
    for _ in range(K + 1):
        out.append(np.polynomial.polynomial.polyval(t0, c))
        c = np.polynomial.polynomial.polyder(c) if len(c) > 1 else np.zeros(1)
    return np.array(out)


def assert_jet_close(actual, expected, rtol=JET_RTOL):
    scale = np.maximum(np.abs(expected), 1.0)
    np.testing.assert_array_less(np.abs(actual - expected) / scale, rtol)


CURVE = [[1, 1, -0.5, 0.2], [2, 0, 0, -1, 0, 0.1], [0, 0.5, 0, 0, 1]]   # polynomial coefficients


def test_normalise_of_polynomial_curve_matches_sympy():
    t0 = float(T0)
    c = np.stack([poly_jet(k, t0) for k in CURVE], axis=-1)             # (7, 3)
    got = jets.normalise(c)
    cs = [sum(sp.nsimplify(a) * T_SYM ** k for k, a in enumerate(co)) for co in CURVE]
    nrm = sp.sqrt(sum(ci ** 2 for ci in cs))
    for i in range(3):
        assert_jet_close(got[:, i], sympy_derivatives(cs[i] / nrm))


def mp_derivatives(fun, at, K=6):
    """Derivatives 0..K of a scalar mpmath function at ``at`` (40-digit mpmath.taylor).

    Independent of the jet recursions: mpmath differentiates numerically at 40 significant
    digits, so its error is far below JET_RTOL (it matches sympy's symbolic series to all
    printed digits on the trig chain below; sympy is used for ``normalise``, where it is fast).
    """
    with mpmath.workdps(40):
        coeffs = mpmath.taylor(fun, mpmath.mpf(at), K)
        return np.array([float(c * mpmath.factorial(k)) for k, c in enumerate(coeffs)])


def _mp_poly(coeffs, t):
    return sum(mpmath.mpf(float(a)) * t ** k for k, a in enumerate(coeffs))


def test_trig_chain_matches_high_precision_taylor():
    # sin(atan2(y, x) + t^2/3) cos(t) + arcsin(0.4 sin t): sin_cos, atan2, arcsin, sqrt, mul.
    t0 = 0.3
    x, y = poly_jet(CURVE[0], t0), poly_jet(CURVE[1], t0)
    tj = jets.variable(t0, 6)
    theta = jets.atan2(y, x) + jets.mul(tj, tj) / 3.0
    got = jets.mul(jets.sin(theta), jets.cos(tj)) + jets.arcsin(0.4 * jets.sin(tj))

    def ref(t):
        th = mpmath.atan2(_mp_poly(CURVE[1], t), _mp_poly(CURVE[0], t)) + t ** 2 / 3
        return mpmath.sin(th) * mpmath.cos(t) + mpmath.asin(mpmath.mpf(2) / 5 * mpmath.sin(t))
    assert_jet_close(got, mp_derivatives(ref, t0))
    # atan2 in the third quadrant (across no branch cut: the derivatives are continuous).
    got = jets.atan2(-y, -x)
    assert_jet_close(got, mp_derivatives(lambda t: mpmath.atan2(-_mp_poly(CURVE[1], t),
                                                                -_mp_poly(CURVE[0], t)), t0))


def test_products_match_high_precision_taylor():
    # dot(cross(a, b), A a) / (1 + |b|^2): Leibniz for cross, matvec, dot, plus reciprocal.
    t0 = 0.7
    rng = np.random.default_rng(0)
    ca, cb, cA = rng.normal(size=(4, 3)), rng.normal(size=(3, 3)), rng.normal(size=(3, 3, 3))
    a = np.stack([poly_jet(ca[:, i], t0) for i in range(3)], axis=-1)
    b = np.stack([poly_jet(cb[:, i], t0) for i in range(3)], axis=-1)
    A = np.stack([np.stack([poly_jet(cA[:, i, j], t0) for j in range(3)], axis=-1) for i in range(3)], axis=-2)
    den = jets.dot(b, b)
    den[..., 0] += 1.0
    got = jets.div(jets.dot(jets.cross(a, b), jets.matvec(A, a)), den)

    def ref(t):
        av = mpmath.matrix([_mp_poly(ca[:, i], t) for i in range(3)])
        bv = mpmath.matrix([_mp_poly(cb[:, i], t) for i in range(3)])
        Am = mpmath.matrix([[_mp_poly(cA[:, i, j], t) for j in range(3)] for i in range(3)])
        cr = mpmath.matrix([av[1] * bv[2] - av[2] * bv[1], av[2] * bv[0] - av[0] * bv[2],
                            av[0] * bv[1] - av[1] * bv[0]])
        Aa = Am * av
        return sum(cr[i] * Aa[i] for i in range(3)) / (1 + sum(bv[i] ** 2 for i in range(3)))
    assert_jet_close(got, mp_derivatives(ref, t0))
    # matmul and transpose: (A A^T a) . b against mpmath; cross2 against the 3D cross product.
    got = jets.dot(jets.matvec(jets.matmul(A, jets.transpose(A)), a), b)

    def ref2(t):
        av = mpmath.matrix([_mp_poly(ca[:, i], t) for i in range(3)])
        bv = mpmath.matrix([_mp_poly(cb[:, i], t) for i in range(3)])
        Am = mpmath.matrix([[_mp_poly(cA[:, i, j], t) for j in range(3)] for i in range(3)])
        v = Am * Am.T * av
        return sum(v[i] * bv[i] for i in range(3))
    assert_jet_close(got, mp_derivatives(ref2, t0))
    pad = lambda v: np.concatenate([v[..., :2], np.zeros_like(v[..., :1])], axis=-1)  # noqa: E731
    np.testing.assert_allclose(jets.cross2(a[..., :2], b[..., :2]), jets.cross(pad(a), pad(b))[..., 2],
                               rtol=1e-13, atol=1e-12)


def test_jet_sqrt_reciprocal_identities_batched(rng):
    # sqrt(a)^2 = a and a * (1/a) = 1 on a batch of random jets (all orders).
    a = rng.normal(size=(5, 4, 7))
    a[..., 0] = 1.0 + np.abs(a[..., 0])
    r = jets.sqrt(a)
    np.testing.assert_allclose(jets.mul(r, r), a, rtol=0, atol=1e-12 * np.abs(a).max())
    one = jets.mul(a, jets.reciprocal(a))
    np.testing.assert_allclose(one, jets.constant(1.0, 6) + 0 * a, atol=1e-11)
    s, c = jets.sin_cos(a)
    np.testing.assert_allclose(jets.mul(s, s) + jets.mul(c, c), jets.constant(1.0, 6) + 0 * a, atol=1e-10)


# ----------------------------------------------------------------------- 2. planar round trip

def test_planar_round_trip_matches_model(vehicle):
    t = np.linspace(0.0, 3.0, 61)
    flat = planar_traj(t)
    fl = fp.flag(flat, vehicle, t=t)
    xdot = mp.rhs(fl.state, fl.input, vehicle)
    np.testing.assert_allclose(fl.state_dot, xdot, rtol=ROUND_TRIP_TOL, atol=ROUND_TRIP_TOL)
    # Independently of the flag: the model's load acceleration is the flat output's 2nd derivative.
    np.testing.assert_allclose(xdot[..., [mp.VXL, mp.VZL]], flat[..., 2, :], rtol=0, atol=ROUND_TRIP_TOL)
    np.testing.assert_allclose(fl.tension[..., 0], mp.tension(fl.state, fl.input, vehicle),
                               rtol=ROUND_TRIP_TOL, atol=ROUND_TRIP_TOL)
    # Geometry: p from phi_L (17), x_Q (1), v_Q, F = f R e3 with R e3 = [-sin phi_Q, cos phi_Q].
    np.testing.assert_allclose(fl.p[..., 0, :], mp.cable_direction(fl.state[..., mp.PHI_L]), atol=IDENTITY_ATOL)
    np.testing.assert_allclose(fl.x_Q[..., 0, :], mp.quad_position(fl.state, vehicle), atol=IDENTITY_ATOL)
    np.testing.assert_allclose(fl.x_Q[..., 1, :], mp.quad_velocity(fl.state, vehicle), atol=IDENTITY_ATOL)
    phi_q = fl.phi_Q[..., 0]
    np.testing.assert_allclose(fl.force[..., 0, :], fl.thrust[..., :1] * np.stack([-np.sin(phi_q), np.cos(phi_q)], -1),
                               atol=IDENTITY_ATOL)
    assert np.all(fl.tension[..., 0] > 0.5 * vehicle.load_mass * vehicle.gravity)
    # Energy balance: d/dt energy = input power, along the flat trajectory.
    dE = central_difference(lambda tt: mp.energy(fp.flag(planar_traj(tt), vehicle).state, vehicle), t, 1e-2)
    np.testing.assert_allclose(dE, mp.input_power(fl.state, fl.input, vehicle), rtol=FD_RTOL, atol=FD_RTOL)


def test_planar_jets_match_central_differences(vehicle):
    # Sanity check of every stored derivative: d/dt jet[k] = jet[k+1] (8th-order differences).
    t, h = np.linspace(0.0, 3.0, 13), 1e-2
    fl = fp.flag(planar_traj(t), vehicle)
    for name in ("x_Q", "p", "phi_L", "phi_Q", "tension", "thrust", "force"):
        jet = getattr(fl, name)
        fd = central_difference(lambda tt: getattr(fp.flag(planar_traj(tt), vehicle), name), t, h)
        ax = 1 if jet.ndim == 3 else jet.ndim - 1
        lo = np.take(fd, range(jet.shape[ax] - 1), axis=ax)
        hi = np.take(jet, range(1, jet.shape[ax]), axis=ax)
        np.testing.assert_allclose(lo, hi, rtol=FD_RTOL, atol=FD_RTOL * np.abs(hi).max(), err_msg=name)
    fd_state = central_difference(lambda tt: fp.flag(planar_traj(tt), vehicle).state, t, h)
    np.testing.assert_allclose(fd_state, fl.state_dot, rtol=FD_RTOL, atol=FD_RTOL * np.abs(fl.state_dot).max())


def test_planar_open_loop_follows_flat_output(vehicle):
    # The flat input, integrated open loop through the model, reproduces the flat load path.
    t_end = 2.0
    x0 = fp.flag(planar_traj(np.array(0.0)), vehicle).state

    def f(tt, x):
        return mp.rhs(x, fp.state_and_input(planar_traj(np.array(tt)), vehicle)[1], vehicle)
    sol = solve_ivp(f, (0.0, t_end), x0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    assert sol.success
    tt = np.linspace(0.0, t_end, 41)
    err = np.abs(sol.sol(tt).T[:, [mp.XL, mp.ZL]] - planar_traj(tt)[:, 0, :]).max()
    assert err < OPEN_LOOP_ATOL, err
    x_end = fp.flag(planar_traj(np.array(t_end)), vehicle).state
    np.testing.assert_allclose(sol.y[:, -1], x_end, atol=1e2 * OPEN_LOOP_ATOL)


# --------------------------------------------------------------------------- 3. 3D round trip

def test_spatial_round_trip_matches_models(vehicle3d):
    t = np.linspace(0.0, 3.0, 31)
    flat, yaw = spatial_traj(t)
    fl = fs.flag(flat, yaw, vehicle3d, t=t)
    # (a) the package's 3D model (5)-(10).
    xdot = ms.rhs(fl.state, fl.input, vehicle3d)
    np.testing.assert_allclose(fl.state_dot, xdot, rtol=ROUND_TRIP_TOL, atol=ROUND_TRIP_TOL)
    np.testing.assert_allclose(fl.tension[..., 0], ms.tension(fl.state, fl.input, vehicle3d),
                               rtol=ROUND_TRIP_TOL, atol=ROUND_TRIP_TOL)
    # (b) the independent Newton-Euler form (22)-(24) with the cable constraint.
    for i in range(len(t)):
        ne, T = newton_euler_rhs(fl.state[i], fl.input[i], vehicle3d)
        np.testing.assert_allclose(fl.state_dot[i], ne, rtol=ROUND_TRIP_TOL, atol=ROUND_TRIP_TOL)
        assert abs(T - fl.tension[i, 0]) < ROUND_TRIP_TOL
    np.testing.assert_allclose(xdot[..., ms.IV_L], flat[..., 2, :], atol=ROUND_TRIP_TOL)
    # Invariants: |p| = 1, omega . p = 0, R in SO(3), R e3 = F / f, b2 . b1c = 0, x_Q (1).
    R = fl.R
    np.testing.assert_allclose(np.linalg.norm(fl.p[..., 0, :], axis=-1), 1.0, atol=IDENTITY_ATOL)
    np.testing.assert_allclose(np.sum(fl.omega[..., 0, :] * fl.p[..., 0, :], -1), 0.0, atol=IDENTITY_ATOL)
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=IDENTITY_ATOL)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=IDENTITY_ATOL)
    np.testing.assert_allclose(R[..., :, 2] * fl.thrust[..., :1], fl.force[..., 0, :], atol=IDENTITY_ATOL)
    b1c = np.stack([np.cos(yaw[:, 0]), np.sin(yaw[:, 0]), 0 * t], -1)
    np.testing.assert_allclose(np.sum(R[..., :, 1] * b1c, -1), 0.0, atol=IDENTITY_ATOL)
    np.testing.assert_allclose(fl.x_Q[..., 0, :], ms.quad_position(fl.state, vehicle3d), atol=IDENTITY_ATOL)
    np.testing.assert_allclose(fl.x_Q[..., 1, :], ms.quad_velocity(fl.state, vehicle3d), atol=IDENTITY_ATOL)


def test_spatial_jets_match_central_differences(vehicle3d):
    t, h = np.linspace(0.0, 3.0, 9), 1e-2
    fl = fs.flag(*spatial_traj(t), vehicle3d)

    def at(tt):
        return fs.flag(*spatial_traj(tt), vehicle3d)
    scale = np.abs(fl.state_dot).max()
    np.testing.assert_allclose(central_difference(lambda tt: at(tt).state, t, h), fl.state_dot,
                               rtol=FD_RTOL, atol=FD_RTOL * scale)
    np.testing.assert_allclose(central_difference(lambda tt: at(tt).Omega, t, h), fl.Omegadot,
                               rtol=FD_RTOL, atol=FD_RTOL * np.abs(fl.Omegadot).max())
    # Omegadot = vee(R^T Rddot - hat(Omega)^2), with Rddot by differences of Rdot = R hat(Omega).
    Rddot = central_difference(lambda tt: at(tt).state_dot[..., ms.IR].reshape(tt.shape + (3, 3)), t, h)
    H = ms.hat(fl.Omega)
    W = np.swapaxes(fl.R, -1, -2) @ Rddot - H @ H
    vee = np.stack([W[..., 2, 1], W[..., 0, 2], W[..., 1, 0]], -1)
    np.testing.assert_allclose(vee, fl.Omegadot, rtol=FD_RTOL, atol=FD_RTOL * np.abs(fl.Omegadot).max())


# --------------------------------------------------------------------- 4. planar = 3D in-plane

def test_planar_equals_spatial_restricted_to_plane(vehicle3d):
    t = np.linspace(0.0, 3.0, 31)
    flat2 = planar_traj(t)
    flat3 = np.concatenate([np.zeros_like(flat2[..., :1]), flat2], axis=-1)   # 3D x = 0
    p2 = fp.flag(flat2, vehicle3d)
    p3 = fs.flag(flat3, np.zeros(t.shape + (3,)), vehicle3d)
    np.testing.assert_allclose(p3.x_L[..., 1:], p2.x_L, atol=IDENTITY_ATOL)
    np.testing.assert_allclose(p3.p[..., 1:], p2.p, atol=IDENTITY_ATOL)
    np.testing.assert_allclose(p3.p[..., 0], 0.0, atol=IDENTITY_ATOL)
    np.testing.assert_allclose(p3.tension, p2.tension, atol=IDENTITY_ATOL)
    np.testing.assert_allclose(p3.thrust, p2.thrust, atol=IDENTITY_ATOL)
    np.testing.assert_allclose(p3.R, np.stack([rot_x(a) for a in p2.phi_Q[..., 0]]), atol=IDENTITY_ATOL)
    e1 = np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(p3.Omega, p2.phi_Q[..., 1:2] * e1, atol=IDENTITY_ATOL)
    np.testing.assert_allclose(p3.omega[..., 0, :], p2.phi_L[..., 1:2] * e1, atol=IDENTITY_ATOL)
    # J diagonal: Omega x J Omega = 0 for Omega along e1, so M = J_11 phiddot_Q e1 (20).
    np.testing.assert_allclose(p3.moment, p2.moment[..., None] * e1, atol=IDENTITY_ATOL)
    # The models' own embedding agrees.
    np.testing.assert_allclose(p3.state, ms.from_planar(p2.state), atol=IDENTITY_ATOL)
    np.testing.assert_allclose(p3.input, ms.from_planar_input(p2.input), atol=IDENTITY_ATOL)


# ------------------------------------------------------------------------ 5. closed forms

def _constant_accel_flat(a, x0, v0=None, t=0.0):
    """Flat output x_L(t) = x0 + v0 t + a t^2 / 2 at one time, derivatives 0..6."""
    a, x0 = np.asarray(a, float), np.asarray(x0, float)
    v0 = np.zeros_like(x0) if v0 is None else np.asarray(v0, float)
    out = np.zeros((7, a.size))
    out[0], out[1], out[2] = x0 + v0 * t + 0.5 * a * t * t, v0 + a * t, a
    return out


def test_hover(vehicle, vehicle3d):
    fl = fp.flag(_constant_accel_flat([0.0, 0.0], [0.3, 1.2]), vehicle)
    m, g, l = vehicle.total_mass, vehicle.gravity, vehicle.cable_length
    assert abs(fl.thrust[0] - m * g) < IDENTITY_ATOL and abs(fl.moment) < IDENTITY_ATOL
    assert abs(fl.tension[0] - vehicle.load_mass * g) < IDENTITY_ATOL
    np.testing.assert_allclose(fl.state, [0.3, 1.2, 0, 0, 0, 0, 0, 0], atol=IDENTITY_ATOL)
    np.testing.assert_allclose(fl.x_Q[0], [0.3, 1.2 + l], atol=IDENTITY_ATOL)
    # 3D hover with a yaw ramp psi = psi0 + r t and yaw acceleration alpha: R = Rz(psi),
    # Omega = r e3, M = J (alpha e3) + Omega x J Omega = J_33 alpha e3 (J diagonal).
    psi0, r, alpha = 0.4, 0.3, 0.7
    fl3 = fs.flag(_constant_accel_flat([0.0, 0.0, 0.0], [0.3, -0.2, 1.2]), [psi0, r, alpha], vehicle3d)
    assert abs(fl3.thrust[0] - vehicle3d.total_mass * g) < IDENTITY_ATOL
    assert abs(fl3.tension[0] - vehicle3d.load_mass * g) < IDENTITY_ATOL
    np.testing.assert_allclose(fl3.R, rot_z(psi0), atol=IDENTITY_ATOL)
    np.testing.assert_allclose(fl3.Omega, [0, 0, r], atol=IDENTITY_ATOL)
    np.testing.assert_allclose(fl3.moment, [0, 0, vehicle3d.inertia_matrix[2, 2] * alpha], atol=IDENTITY_ATOL)
    np.testing.assert_allclose(fl3.p[0], [0, 0, -1], atol=IDENTITY_ATOL)


def test_constant_acceleration_is_tilted_equilibrium(vehicle, vehicle3d):
    # xddot_L = a constant: the cable and thrust both point along a + g e3, no rotation,
    # tan(phi) = -a_x / (g + a_z), T = m_L |a + g e3|, f = (m_Q + m_L) |a + g e3|, M = 0.
    g, l = vehicle.gravity, vehicle.cable_length
    for a in ([2.0, 0.5], [-3.0, -4.0], [1.0, 3.0]):
        fl = fp.flag(_constant_accel_flat(a, [0.1, 0.2], v0=[0.4, -0.3], t=0.8), vehicle)
        n = np.hypot(a[0], a[1] + g)
        phi = -np.arctan(a[0] / (g + a[1]))
        assert abs(fl.phi_L[0] - phi) < IDENTITY_ATOL and abs(fl.phi_Q[0] - phi) < IDENTITY_ATOL
        np.testing.assert_allclose(fl.phi_L[1:], 0.0, atol=IDENTITY_ATOL)
        np.testing.assert_allclose(fl.phi_Q[1:], 0.0, atol=IDENTITY_ATOL)
        assert abs(fl.tension[0] - vehicle.load_mass * n) < IDENTITY_ATOL
        assert abs(fl.thrust[0] - vehicle.total_mass * n) < IDENTITY_ATOL
        assert abs(fl.moment) < IDENTITY_ATOL
        np.testing.assert_allclose(fl.x_Q[0], fl.x_L[0] + l * np.array([a[0], a[1] + g]) / n, atol=IDENTITY_ATOL)
        np.testing.assert_allclose(fl.x_Q[2], a, atol=IDENTITY_ATOL)    # the quad accelerates alike
    a3 = np.array([1.5, -2.0, 0.5])
    fl3 = fs.flag(_constant_accel_flat(a3, [0.0, 0.0, 1.0]), [0.2, 0.0, 0.0], vehicle3d)
    b3 = (a3 + [0, 0, g]) / np.linalg.norm(a3 + [0, 0, g])
    np.testing.assert_allclose(fl3.R[:, 2], b3, atol=IDENTITY_ATOL)
    np.testing.assert_allclose(fl3.p[0], -b3, atol=IDENTITY_ATOL)
    np.testing.assert_allclose(fl3.Omega, 0.0, atol=IDENTITY_ATOL)
    np.testing.assert_allclose(fl3.moment, 0.0, atol=IDENTITY_ATOL)
    assert abs(fl3.thrust[0] - vehicle3d.total_mass * np.linalg.norm(a3 + [0, 0, g])) < IDENTITY_ATOL


# ------------------------------------------------------ 6. batches, singularities, hypothesis

def _random_flat(rng, shape, d):
    flat = rng.normal(size=shape + (7, d))
    flat[..., 2, -1] = np.abs(flat[..., 2, -1])     # z-acceleration > -g: tension > 0
    return flat


def test_batched_equals_looped(rng, vehicle, vehicle3d):
    flat = _random_flat(rng, (3, 4), 2)
    fl = fp.flag(flat, vehicle)
    for idx in np.ndindex(3, 4):
        one = fp.flag(flat[idx], vehicle)
        for name in fp.PlanarFlag.__slots__:
            np.testing.assert_allclose(getattr(fl, name)[idx], getattr(one, name), rtol=0,
                                       atol=IDENTITY_ATOL, err_msg=name)
    flat3, yaw = _random_flat(rng, (2, 3), 3), rng.normal(size=(2, 3, 3))
    fl3 = fs.flag(flat3, yaw, vehicle3d)
    for idx in np.ndindex(2, 3):
        one = fs.flag(flat3[idx], yaw[idx], vehicle3d)
        for name in fs.SpatialFlag.__slots__:
            np.testing.assert_allclose(getattr(fl3, name)[idx], getattr(one, name), rtol=0,
                                       atol=IDENTITY_ATOL, err_msg=name)


def test_batched_vehicle_equals_looped(rng):
    masses = np.array([0.05, 0.09, 0.2])
    veh = Vehicle(quad_mass=0.5, load_mass=masses, cable_length=np.array([0.5, 1.0, 1.5]), quad_inertia=0.0023)
    flat = _random_flat(rng, (3,), 2)
    fl = fp.flag(flat, veh)
    for i in range(3):
        vi = Vehicle(quad_mass=0.5, load_mass=masses[i], cable_length=veh.cable_length[i], quad_inertia=0.0023)
        np.testing.assert_allclose(fl.state[i], fp.flag(flat[i], vi).state, atol=IDENTITY_ATOL)
        np.testing.assert_allclose(fl.input[i], fp.flag(flat[i], vi).input, atol=IDENTITY_ATOL)
    fl3 = fs.flag(np.concatenate([0 * flat[..., :1], flat], -1), np.zeros((3, 3)), veh)
    np.testing.assert_allclose(fl3.input, ms.from_planar_input(fl.input), atol=IDENTITY_ATOL)


def test_free_fall_raises_naming_samples(vehicle, vehicle3d):
    t = np.linspace(0.0, 1.0, 11)
    flat = planar_traj(t)
    flat[[3, 7], 2:, :] = 0.0
    flat[[3, 7], 2, 1] = -vehicle.gravity               # xddot_L = -g e3 at two samples
    with pytest.raises(FlatnessError, match=r"tension.* at 2 of 11 samples.*\(3,\), \(7,\).*t = 0\.3, 0\.7 s"):
        fp.state_and_input(flat, vehicle, t=t)
    # A ballistic load everywhere, in 3D, batch (2, 3).
    flat3 = np.zeros((2, 3, 7, 3))
    flat3[..., 2, 2] = -vehicle3d.gravity
    with pytest.raises(FlatnessError, match=r"at 6 of 6 samples.*\(0, 0\), \(0, 1\)"):
        fs.state_and_input(flat3, np.zeros(3), vehicle3d)


def test_min_tension_threshold(vehicle):
    hover = _constant_accel_flat([0.0, 0.0], [0.0, 1.0])   # T = m_L g = 0.883 N
    fp.flag(hover, vehicle, min_tension=0.8)
    with pytest.raises(FlatnessError, match="1 of 1 samples"):
        fp.flag(hover, vehicle, min_tension=0.9)


def test_zero_thrust_raises(vehicle):
    # Choose x_L'' .. x_L^(4) at one instant so that F = m_Q (xddot_Q + g e3) + m_L a = 0 while
    # T = m_L |a| > 0: with a = A e3 and adot = B e1, |pdot| = B / A must equal sqrt(m A / (m_Q l))
    # (normal part of F); the tangential part is affine in a'' and solved for.
    mq, ml, l, g = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length, vehicle.gravity
    A = 5.0
    B = A * np.sqrt((mq + ml) * A / (mq * l))

    def thrust_vector(a2):
        a = np.array([[0.0, A], [B, 0.0], a2])
        p = -jets.normalise(a)
        return mq * (a[0] - l * p[2]) + ml * a[0]     # xddot_Q + g e3 = a - l pddot
    F0 = thrust_vector(np.zeros(2))
    Jm = np.stack([thrust_vector(e) - F0 for e in np.eye(2)], axis=-1)
    a2 = np.linalg.lstsq(Jm, -F0, rcond=None)[0]
    assert np.linalg.norm(thrust_vector(a2)) < 1e-12
    flat = np.zeros((7, 2))
    flat[2] = [0.0, A - g]
    flat[3], flat[4] = [B, 0.0], a2
    with pytest.raises(FlatnessError, match="thrust"):
        fp.flag(flat, vehicle)


def test_yaw_singularity_raises(vehicle3d):
    # a + g e3 horizontal along e1 and yaw 0: b3 = e1 = b1c.
    flat = _constant_accel_flat([2.0, 0.0, -vehicle3d.gravity], [0.0, 0.0, 0.0])
    with pytest.raises(FlatnessError, match="yaw"):
        fs.flag(flat, [0.0, 0.0, 0.0], vehicle3d)
    fs.flag(flat, [0.5, 0.0, 0.0], vehicle3d)          # any other heading is fine


def test_bad_input_raises_config_or_shape_error(vehicle):
    with pytest.raises(ShapeError, match="`flat`"):
        fp.flag(np.zeros((6, 2)), vehicle)
    with pytest.raises(ShapeError, match="`flat`"):
        fp.flag(np.zeros((7, 3)), vehicle)
    with pytest.raises(ConfigError, match="finite"):
        fp.flag(np.full((7, 2), np.nan), vehicle)
    with pytest.raises(ShapeError, match="`t`"):
        fp.flag(np.zeros((4, 7, 2)), vehicle, t=np.zeros(3))
    with pytest.raises(ConfigError, match="`min_tension`"):
        fp.flag(np.zeros((7, 2)), vehicle, min_tension=-1.0)
    with pytest.raises(ShapeError, match="`yaw`"):
        fs.flag(np.zeros((7, 3)), np.zeros(2), vehicle)


_amp = st.floats(0.0, 0.3)
_freq = st.floats(0.3, 2.5)


@settings(max_examples=15, deadline=None)
@given(amps=st.lists(_amp, min_size=6, max_size=6), freqs=st.lists(_freq, min_size=2, max_size=2),
       phases=st.lists(st.floats(0.0, 6.3), min_size=2, max_size=2), psi=st.floats(-3.0, 3.0))
def test_round_trip_random_trajectories(amps, freqs, phases, psi):
    # |xddot_L| <= 2 * 0.3 * 2.5^2 = 3.75 m/s^2 per axis < g: the cable stays taut.
    vehicle = Vehicle(quad_mass=0.5, load_mass=0.09, cable_length=1.0, quad_inertia=np.diag([2.3e-3, 2.6e-3, 4.1e-3]))
    t = np.linspace(0.0, 4.0, 9)
    amp = np.reshape(amps, (2, 3))
    flat3 = sinusoid_flat(t, amp, freqs, phases, poly=[[0.0, 0.0, 1.0]])
    yaw = sinusoid_flat(t, [[0.5]], [freqs[0]], [psi], K=2)[..., 0]
    fl2 = fp.flag(flat3[..., 1:], vehicle)
    np.testing.assert_allclose(fl2.state_dot, mp.rhs(fl2.state, fl2.input, vehicle),
                               rtol=ROUND_TRIP_TOL, atol=ROUND_TRIP_TOL)
    fl3 = fs.flag(flat3, yaw, vehicle)
    np.testing.assert_allclose(fl3.state_dot, ms.rhs(fl3.state, fl3.input, vehicle),
                               rtol=ROUND_TRIP_TOL, atol=ROUND_TRIP_TOL)
    for i in (0, len(t) // 2, len(t) - 1):
        ne, _ = newton_euler_rhs(fl3.state[i], fl3.input[i], vehicle)
        np.testing.assert_allclose(fl3.state_dot[i], ne, rtol=ROUND_TRIP_TOL, atol=ROUND_TRIP_TOL)


def test_remark2_moment_needs_sixth_derivative(vehicle, vehicle3d):
    # Remark 2: x_L^(6) enters only M; x_L^(5) enters phidot_Q but not f; x_L^(4) enters f.
    flat = planar_traj(np.linspace(0.0, 1.0, 5))
    base = fp.flag(flat, vehicle)
    for k, changes_state, changes_f in ((6, False, False), (5, True, False), (4, True, True)):
        bumped = flat.copy()
        bumped[..., k, 0] += 1.0
        fl = fp.flag(bumped, vehicle)
        assert np.abs(fl.moment - base.moment).min() > 1e-6
        assert (np.abs(fl.state - base.state).max() > 1e-6) == changes_state
        assert (np.abs(fl.thrust[..., 0] - base.thrust[..., 0]).max() > 1e-6) == changes_f
    flat3, yaw = spatial_traj(np.linspace(0.0, 1.0, 5))
    b3 = fs.flag(flat3, yaw, vehicle3d)
    bumped = flat3.copy()
    bumped[..., 6, 0] += 1.0
    fl3 = fs.flag(bumped, yaw, vehicle3d)
    np.testing.assert_array_equal(fl3.state, b3.state)
    assert np.abs(fl3.moment - b3.moment).max() > 1e-6


def test_printed_planar_equations_fail_round_trip(vehicle):
    # Errata M1/M2: the printed (18) (mQ+mL)(vdot_L + g e3) = (f cos(phi_Q-phi_L) - mQ l phidot_L^2) p
    # and (19) mQ l phiddot_L = sin(phi_Q - phi_L) are not satisfied by the flat trajectory,
    # whose load acceleration is the flat output itself; the corrected forms are (test above).
    t = np.linspace(0.0, 3.0, 31)
    flat = planar_traj(t)
    fl = fp.flag(flat, vehicle)
    mq, ml, l, g = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length, vehicle.gravity
    f, d = fl.thrust[..., 0], fl.phi_Q[..., 0] - fl.phi_L[..., 0]
    lhs = (mq + ml) * (flat[..., 2, :] + np.array([0.0, g]))
    printed = (f * np.cos(d) - mq * l * fl.phi_L[..., 1] ** 2)[..., None] * fl.p[..., 0, :]
    corrected = -(f * np.cos(d) + mq * l * fl.phi_L[..., 1] ** 2)[..., None] * fl.p[..., 0, :]
    np.testing.assert_allclose(lhs, corrected, atol=ROUND_TRIP_TOL)
    np.testing.assert_allclose(lhs - printed, -2.0 * (f * np.cos(d))[..., None] * fl.p[..., 0, :], atol=ROUND_TRIP_TOL)
    assert np.abs(lhs - printed).min(axis=0).max() > 1.0                        # newtons, not rounding
    np.testing.assert_allclose(mq * l * fl.phi_L[..., 2], f * np.sin(d), atol=ROUND_TRIP_TOL)
    assert np.abs(mq * l * fl.phi_L[..., 2] - np.sin(d)).max() > 0.1
