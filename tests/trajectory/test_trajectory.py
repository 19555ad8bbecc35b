"""Minimum-derivative trajectories (paper (44)) against independent oracles.

Oracles: the closed-form minimiser of one segment (the regularised incomplete beta function,
i.e. the degree 2k-1 "smoothstep") and its closed-form cost; scipy's B-spline interpolation
(de Boor), which computes the same optimum by another algorithm; scipy's natural cubic spline;
the calculus of variations (the optimum is C^(2k-2) even when only C^(k-1) is imposed, and
no admissible perturbation lowers the cost); Gauss-Legendre quadrature and sympy for the cost
integrals; the load's Newton equation for the cable tension.
"""

from dataclasses import FrozenInstanceError
from math import factorial

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import Polynomial
from scipy.interpolate import CubicSpline, make_interp_spline
from scipy.linalg import null_space
from scipy.special import beta as beta_fn
from scipy.special import betainc

from slung_ctrl import ConfigError, TrajectoryError, Vehicle
from slung_ctrl.trajectory import (
    N_FLAT,
    PiecewisePolynomial,
    SinusoidalTrajectory,
    minimum_derivative,
    monomial_cost_factor,
    monomial_hessian,
    sample_times,
    sinusoidal_gram,
)
from slung_ctrl.trajectory.polynomial import build_problem, integrated_legendre_basis

RTOL_IDENTITY = 1e-10  # exact identities evaluated in floating point
RTOL_CLOSED = 1e-9  # solver vs closed form / independent algorithm
ATOL_WAYPOINT = 1e-9  # [m], waypoints hit
RTOL_CONTINUITY = 1e-8  # jump / max |derivative| at knots
RTOL_QUAD = 1e-9  # Gauss-Legendre quadrature of smooth integrands
TOL_INEQ = 1e-6  # inequality re-check at the sample points (relative)


# ---------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------


def smoothstep_cost(k: int, T: float) -> float:
    """Closed form of (44) for the unit rest-to-rest step in time T.

    x' = B(k,k)^-1 s^(k-1) (1-s)^(k-1) / T; by Rodrigues, d^(k-1)[s^(k-1)(1-s)^(k-1)] =
    (-1)^(k-1) (k-1)! P~_(k-1)(s) with integral_0^1 P~_n^2 = 1/(2n+1), which gives
    J = T^(1-2k) (2k-1)! (2k-2)! / ((k-1)!)^2.
    """
    return T ** (1 - 2 * k) * factorial(2 * k - 1) * factorial(2 * k - 2) / factorial(k - 1) ** 2


def gl_nodes(a: float, b: float, n: int = 40) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (b - a) * x + 0.5 * (a + b), 0.5 * (b - a) * w


def quad_cost(f, knots: np.ndarray, n: int = 40) -> float:
    """integral of |f(t)|^2 over [knots[0], knots[-1]], Gauss-Legendre per knot interval."""
    total = 0.0
    for a, b in zip(knots[:-1], knots[1:]):
        t, w = gl_nodes(a, b, n)
        total += float(np.sum(w[:, None] * f(t) ** 2))
    return total


def spline_oracle(knots, W, k):
    """scipy's interpolating spline of degree 2k-1 with derivatives 1..k-1 zero at both ends."""
    if k == 1:
        return make_interp_spline(knots, W, k=1)
    bc = [(r, np.zeros(W.shape[1])) for r in range(1, k)]
    return make_interp_spline(knots, W, k=2 * k - 1, bc_type=(bc, bc))


def segment_poly(traj: PiecewisePolynomial, s: int, a: int) -> Polynomial:
    """Segment s, axis a as a numpy Polynomial in tau (from the documented representation)."""
    return Polynomial(traj.coeffs[s, :, a])


def knot_jumps(traj: PiecewisePolynomial, r: int) -> np.ndarray:
    """|left - right| limits of d^r x/dt^r at interior knots, (N - 1, d), via numpy Polynomial."""
    N, d = traj.n_segments, traj.dim
    out = np.zeros((N - 1, d))
    for s in range(N - 1):
        for a in range(d):
            left = segment_poly(traj, s, a).deriv(r)(1.0) / traj.durations[s] ** r if r else segment_poly(traj, s, a)(1.0)
            right = segment_poly(traj, s + 1, a).deriv(r)(0.0) / traj.durations[s + 1] ** r if r else segment_poly(traj, s + 1, a)(0.0)
            out[s, a] = abs(left - right)
    return out


def random_problem(rng, n_seg, d=3):
    W = rng.normal(size=(n_seg + 1, d))
    T = rng.uniform(0.6, 1.8, n_seg)
    return W, T


# ---------------------------------------------------------------------------------------
# cost integrals
# ---------------------------------------------------------------------------------------


def test_monomial_hessian_matches_sympy():
    n, k = 7, 3
    tau = sp.symbols("tau")
    H_sym = np.array([[float(sp.integrate(sp.diff(tau**i, tau, k) * sp.diff(tau**j, tau, k), (tau, 0, 1)))
                       for j in range(n + 1)] for i in range(n + 1)])
    np.testing.assert_allclose(monomial_hessian(n, k), H_sym, rtol=RTOL_IDENTITY, atol=0)


@pytest.mark.parametrize("n,k", [(1, 1), (5, 3), (11, 6), (15, 6), (15, 8)])
def test_hessian_factor_and_legendre_basis(n, k):
    H = monomial_hessian(n, k)
    L = monomial_cost_factor(n, k)
    np.testing.assert_allclose(L.T @ L, H, rtol=RTOL_IDENTITY, atol=RTOL_IDENTITY * np.abs(H).max())
    # In the integrated-Legendre basis the Hessian is diag(0..0, 1, 1/3, 1/5, ...): checked in
    # exact rationals with sympy (the float monomial Hessian is too ill-conditioned at n = 15).
    Q, h = integrated_legendre_basis(n, k)
    tau = sp.symbols("tau")
    for j in (0, n - k):
        pj = sum(sp.Rational(float(Q[i, k + j])).limit_denominator(10**12) * tau**i for i in range(n + 1))
        d_k = sp.expand(sp.diff(pj, tau, k))
        leg = sp.expand(sp.legendre(j, 2 * tau - 1))
        assert sp.Abs(sp.Poly(d_k - leg, tau).max_norm()) < 1e-8
        assert abs(h[k + j] - 1.0 / (2 * j + 1)) < 1e-15
        for r in range(k):  # the k-fold integral from 0 vanishes to order k - 1 at tau = 0
            assert abs(float(sp.diff(pj, tau, r).subs(tau, 0))) < 1e-12


# ---------------------------------------------------------------------------------------
# closed forms and independent solves
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("k", [1, 2, 3, 4, 6, 8])
@pytest.mark.parametrize("T", [0.7, 2.5])
def test_one_segment_is_the_smoothstep(k, T):
    x0, x1 = np.array([0.3, -1.0, 2.0]), np.array([1.3, 0.5, -0.5])
    traj = minimum_derivative(np.stack([x0, x1]), [T], order=k)
    t = np.linspace(0.0, T, 201)
    s = t / T
    D = x1 - x0
    # position: x0 + D I_s(k, k); velocity: D s^(k-1)(1-s)^(k-1) / (B(k,k) T)
    np.testing.assert_allclose(traj(t), x0 + np.outer(betainc(k, k, s), D), rtol=0, atol=RTOL_CLOSED * 10)
    vel = np.outer(s ** (k - 1) * (1 - s) ** (k - 1) / (beta_fn(k, k) * T), D)
    np.testing.assert_allclose(traj(t, 1), vel, rtol=0, atol=RTOL_CLOSED * 10 * np.abs(vel).max())
    assert traj.cost == pytest.approx(smoothstep_cost(k, T) * float(D @ D), rel=RTOL_CLOSED)


def test_order3_is_the_classic_quintic():
    T = 1.7
    traj = minimum_derivative([[0.0], [1.0]], [T], order=3)
    s = np.linspace(0, 1, 51)
    np.testing.assert_allclose(traj(s * T)[:, 0], 10 * s**3 - 15 * s**4 + 6 * s**5, rtol=0, atol=1e-13)
    assert traj.cost == pytest.approx(720.0 / T**5, rel=RTOL_CLOSED)  # the min-jerk constant


@pytest.mark.parametrize("k,n_seg", [(2, 2), (3, 2), (6, 2), (6, 7), (4, 12)])
def test_multi_segment_matches_scipy_spline(rng, k, n_seg):
    W, T = random_problem(rng, n_seg)
    traj = minimum_derivative(W, T, order=k)
    spl = spline_oracle(traj.knots, W, k)
    t = np.linspace(0.0, traj.duration, 777)
    for r in range(2 * k - 1):  # every continuous derivative
        ref = spl(t, nu=r)
        np.testing.assert_allclose(traj(t, r), ref, rtol=0, atol=RTOL_CLOSED * max(1.0, np.abs(ref).max()))
    j_ref = quad_cost(lambda tt: spl(tt, nu=k), traj.knots)
    assert traj.cost == pytest.approx(j_ref, rel=RTOL_QUAD)


def test_free_ends_give_the_natural_cubic_spline(rng):
    # k = 2 with free end velocities: natural boundary condition x'' = 0, scipy's 'natural'.
    W, T = random_problem(rng, 5, d=2)
    traj = minimum_derivative(W, T, order=2, start_derivatives=[[np.nan, np.nan]],
                              end_derivatives=[[np.nan, np.nan]])
    cs = CubicSpline(traj.knots, W, bc_type="natural")
    t = np.linspace(0, traj.duration, 301)
    for r in range(3):
        np.testing.assert_allclose(traj(t, r), cs(t, r), rtol=0, atol=RTOL_CLOSED * max(1, np.abs(cs(t, r)).max()))


def test_waypoints_and_continuity(rng):
    k = 6
    W, T = random_problem(rng, 9)
    traj = minimum_derivative(W, T, order=k)
    np.testing.assert_allclose(traj(traj.knots), W, rtol=0, atol=ATOL_WAYPOINT)
    t = np.linspace(0, traj.duration, 2001)
    for r in range(1, 2 * k - 1):
        scale = np.abs(traj(t, r)).max()
        assert knot_jumps(traj, r).max() <= RTOL_CONTINUITY * scale, r
    # rest-to-rest: derivatives 1..k-1 vanish at both ends
    ends = traj(np.array([0.0, traj.duration]), 1)
    assert np.abs(ends).max() < ATOL_WAYPOINT
    flag = traj.flat(np.array([0.0, traj.duration]))
    assert np.abs(flag[:, 1:k]).max() <= RTOL_CONTINUITY * np.abs(traj.flat(t)[:, 1:k]).max()
    # derivative 2k-1 does jump (this is what makes the test able to fail)
    assert knot_jumps(traj, 2 * k - 1).max() > 1e-3 * np.abs(traj(t, 2 * k - 1)).max()


def test_optimum_emerges_from_weaker_constraints(rng):
    """Imposing only C^(k-1), or a higher degree, returns the same C^(2k-2) degree-(2k-1) optimum."""
    k = 6
    W, T = random_problem(rng, 4)
    ref = minimum_derivative(W, T, order=k)
    t = np.linspace(0, ref.duration, 501)
    for kw in ({"continuity": k - 1}, {"degree": 2 * k + 1}, {"degree": 2 * k + 1, "continuity": k - 1}):
        tr = minimum_derivative(W, T, order=k, **kw)
        assert tr.cost == pytest.approx(ref.cost, rel=RTOL_CLOSED)
        for r in range(2 * k - 1):
            sc = max(1.0, np.abs(ref(t, r)).max())
            np.testing.assert_allclose(tr(t, r), ref(t, r), rtol=0, atol=1e-7 * sc)


def test_no_admissible_perturbation_lowers_the_cost(rng):
    """Bumps tau^k (1-tau)^k q(tau) per segment keep waypoints, boundary derivatives and C^(k-1):
    they span admissible directions of (44) over all functions with k derivatives. At the optimum
    the first variation vanishes (cross term 0), so J(x + d) = J(x) + J(d) >= J(x)."""
    k = 6
    W, T = random_problem(rng, 3, d=2)
    traj = minimum_derivative(W, T, order=k)
    knots = traj.knots
    bump = Polynomial.fromroots([0.0] * k + [1.0] * k)
    for _ in range(20):
        q = [[Polynomial(rng.normal(size=4)) for _ in range(2)] for _ in range(3)]

        def d_k(t):
            s = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, 2)
            tau = (t - knots[s]) / T[s]
            out = np.zeros((t.size, 2))
            for seg in range(3):
                m = s == seg
                for a in range(2):
                    out[m, a] = (bump * q[seg][a]).deriv(k)(tau[m]) / T[seg] ** k
            return out

        j_d = quad_cost(d_k, knots)
        cross = 0.0
        for a, b in zip(knots[:-1], knots[1:]):
            tt, w = gl_nodes(a, b)
            cross += float(np.sum(w[:, None] * traj(tt, k) * d_k(tt)))
        assert abs(cross) <= 1e-8 * np.sqrt(traj.cost * j_d)
        for eps in (1e-3, 1.0):
            j_pert = quad_cost(lambda tt: traj(tt, k) + eps * d_k(tt), knots)
            assert j_pert >= traj.cost * (1 - RTOL_QUAD)


def test_nullspace_perturbations_of_the_qp(rng):
    """Degree 2k+1 (a genuine QP): random directions in the null space of the equalities never
    lower the cost, and the perturbed trajectories still satisfy the constraints."""
    k = 6
    W, T = random_problem(rng, 3, d=1)
    traj = minimum_derivative(W, T, order=k, degree=2 * k + 1)
    prob = build_problem(W, T, k, degree=2 * k + 1, continuity=None, start=np.zeros((k - 1, 1)),
                         end=np.zeros((k - 1, 1)), interior={})
    A, _ = prob.constraints()
    Z = null_space(A.toarray())
    assert Z.shape[1] == 2 * 3  # two free coefficients per segment
    t = np.linspace(0, traj.duration, 601)
    for _ in range(20):
        dc = (Z @ rng.normal(size=Z.shape[1])).reshape(traj.coeffs.shape[:2] + (1,))
        pert = PiecewisePolynomial(coeffs=traj.coeffs + 0.1 * dc / np.abs(dc).max(), durations=T, order=k)
        np.testing.assert_allclose(pert(pert.knots), W, rtol=0, atol=ATOL_WAYPOINT)
        assert knot_jumps(pert, 2 * k - 2).max() <= RTOL_CONTINUITY * np.abs(pert(t, 2 * k - 2)).max()
        assert pert.cost >= traj.cost * (1 - RTOL_CLOSED)
        assert pert.cost == pytest.approx(quad_cost(lambda tt: pert(tt, k), pert.knots), rel=RTOL_QUAD)


def test_fixed_interior_derivatives_decouple_segments(rng):
    """Fixing derivatives 1..k-1 at the interior waypoint splits the problem in two independent
    one-segment problems; fixing only some of them gives the optimum over C^(k-1) functions."""
    k = 4
    W = rng.normal(size=(3, 2))
    T = np.array([1.1, 0.8])
    vals = rng.normal(size=(k - 1, 2))
    fixed = {(1, r): vals[r - 1] for r in range(1, k)}
    traj = minimum_derivative(W, T, order=k, interior_derivatives=fixed)
    left = minimum_derivative(W[:2], T[:1], order=k, end_derivatives=vals)
    right = minimum_derivative(W[1:], T[1:], order=k, start_derivatives=vals)
    t0, t1 = np.linspace(0, T[0], 101), np.linspace(T[0], T.sum(), 101)
    for r in range(2 * k):
        sc = max(1.0, np.abs(left(t0, r)).max(), np.abs(right(t1 - T[0], r)).max())
        np.testing.assert_allclose(traj(t0[:-1], r), left(t0[:-1], r), rtol=0, atol=RTOL_CLOSED * sc)
        np.testing.assert_allclose(traj(t1, r), right(t1 - T[0], r), rtol=0, atol=RTOL_CLOSED * sc)
    assert traj.cost == pytest.approx(left.cost + right.cost, rel=RTOL_CLOSED)
    # velocity only: the square system drops continuity of derivative 2k-2 there; compare with
    # the KKT optimum over C^(k-1) piecewise polynomials of a higher degree.
    only_v = {(1, 1): vals[0]}
    sq = minimum_derivative(W, T, order=k, interior_derivatives=only_v)
    kkt = minimum_derivative(W, T, order=k, interior_derivatives=only_v, continuity=k - 1, degree=2 * k + 1)
    assert sq.cost == pytest.approx(kkt.cost, rel=RTOL_CLOSED)
    np.testing.assert_allclose(sq(T[0], 1), vals[0], rtol=0, atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(n_seg=st.integers(1, 6), d=st.integers(1, 3), k=st.integers(1, 6), seed=st.integers(0, 2**16))
def test_random_problems_hit_waypoints(n_seg, d, k, seed):
    rng = np.random.default_rng(seed)
    W = rng.uniform(-5, 5, size=(n_seg + 1, d))
    T = rng.uniform(0.2, 3.0, n_seg)
    traj = minimum_derivative(W, T, order=k)
    np.testing.assert_allclose(traj(traj.knots), W, rtol=0, atol=ATOL_WAYPOINT)
    assert np.isfinite(traj.cost) and traj.cost >= 0.0


# ---------------------------------------------------------------------------------------
# cvxpy / Clarabel
# ---------------------------------------------------------------------------------------


def clarabel_deviation_bound(W, T, direct, t):
    """Largest |cvx(t) - direct(t)| that Clarabel's tolerances allow, per sample time.

    Both results satisfy the equalities A c = B (the cvxpy path projects onto them exactly),
    so D = c_cvx - c_direct lies in null(A) = range(Z). The direct result is the KKT optimum,
    hence J(c_cvx) - J(c_direct) = D^T H D exactly (the cross term vanishes on null(A)), and by
    Cauchy-Schwarz in the metric M = Z^T H Z: |e(t)^T D| <= sqrt(e^T Z M^-1 Z^T e * D^T H D).
    Returns g(t) = e^T Z M^-1 Z^T e, so that the bound is sqrt(g(t) * cost gap).
    """
    k, n, N = direct.order, direct.degree, T.size
    zeros = np.zeros((k - 1, W.shape[1]))
    prob = build_problem(W, T, k, degree=n, continuity=None, start=zeros, end=zeros, interior={})
    A, _ = prob.constraints()
    Z = null_space(A.toarray())
    if Z.shape[1] == 0:  # the equalities alone fix the trajectory
        return np.zeros(t.size)
    H0 = monomial_hessian(n, k)
    H = np.zeros((N * (n + 1), N * (n + 1)))
    for s in range(N):
        H[s * (n + 1):(s + 1) * (n + 1), s * (n + 1):(s + 1) * (n + 1)] = T[s] ** (1 - 2 * k) * H0
    seg = np.clip(np.searchsorted(direct.knots, t, side="right") - 1, 0, N - 1)
    tau = (t - direct.knots[seg]) / T[seg]
    E = np.zeros((t.size, N * (n + 1)))
    for i in range(t.size):
        E[i, seg[i] * (n + 1):(seg[i] + 1) * (n + 1)] = tau[i] ** np.arange(n + 1)
    G = E @ Z
    return np.einsum("ti,ti->t", G, np.linalg.solve(Z.T @ H @ Z, G.T).T)


# Clarabel runs with tol_gap_rel = 1e-10 (trajectory.qp) on its equilibrated, normalised
# problem; the gap it leaves in J of (44) is bounded here by 100x that, relative.
RTOL_CLARABEL_GAP = 1e-8


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("degree", [None, 13])
def test_direct_matches_clarabel(seed, degree):
    # The deviation is what the solver's tolerance implies, not a fixed atol: in the degree-13
    # space the cost is flat in some directions, so |dx| ~ sqrt(gap) (3.6e-6 m under cvxpy 1.9.4).
    W, T = random_problem(np.random.default_rng(seed), 9)
    direct = minimum_derivative(W, T, degree=degree)
    cvx = minimum_derivative(W, T, degree=degree, method="cvxpy")
    assert cvx.method == "cvxpy:CLARABEL"
    np.testing.assert_allclose(cvx(cvx.knots), W, rtol=0, atol=ATOL_WAYPOINT)
    gap = cvx.cost - direct.cost
    D = (cvx.coeffs - direct.coeffs).reshape(-1, W.shape[1])
    k, n = direct.order, direct.degree
    JD = sum(T[s] ** (1 - 2 * k) * np.einsum("ia,ij,ja->", D[s * (n + 1):(s + 1) * (n + 1)],
                                                monomial_hessian(n, k), D[s * (n + 1):(s + 1) * (n + 1)])
             for s in range(T.size))
    rounding = RTOL_IDENTITY * direct.cost
    assert gap >= -rounding  # the direct result is the optimum
    assert gap == pytest.approx(JD, abs=rounding)  # J(c) - J* = D^T H D on null(A)
    assert gap <= RTOL_CLARABEL_GAP * direct.cost
    t = np.linspace(0, direct.duration, 401)
    g = clarabel_deviation_bound(W, T, direct, t)
    bound = np.sqrt(g * RTOL_CLARABEL_GAP * direct.cost) + ATOL_WAYPOINT
    assert np.all(np.abs(cvx(t) - direct(t)).max(axis=1) <= bound)


def test_scs_solver_path(rng):
    W, T = random_problem(rng, 3, d=2)
    direct = minimum_derivative(W, T, degree=13)
    scs = minimum_derivative(W, T, degree=13, method="cvxpy", solver="SCS")
    assert scs.method == "cvxpy:SCS"
    assert scs.cost == pytest.approx(direct.cost, rel=1e-4)


def test_box_constraint_holds_at_samples():
    W = np.array([[0.0, 0.0], [1.0, 0.0], [1.05, 0.5], [0.0, 1.0]])
    T = np.ones(3)
    lo, hi = np.array([-0.1, -0.1]), np.array([1.05, 1.0])
    free = minimum_derivative(W, T)
    t_s, _, _ = sample_times(T, 16)
    assert free(t_s)[:, 0].max() > hi[0] + 0.5  # the unconstrained optimum overshoots: active
    traj = minimum_derivative(W, T, box=(lo, hi), samples_per_segment=16)
    x = traj(t_s)
    assert np.all(x >= lo - TOL_INEQ) and np.all(x <= hi + TOL_INEQ)
    np.testing.assert_allclose(traj(traj.knots), W, rtol=0, atol=ATOL_WAYPOINT)
    # the constrained optimum costs more than the unconstrained one (degree 2k+3 space)
    assert traj.cost >= free.cost
    assert traj.degree == 2 * 6 + 3


def test_corridor_per_segment():
    W = np.array([[0.0], [1.0], [0.0]])
    T = np.array([1.0, 1.0])
    lo = np.array([[-0.05], [-0.3]])
    hi = np.array([[1.0], [1.02]])
    traj = minimum_derivative(W, T, box=(lo, hi))
    t_s, seg, _ = sample_times(T, 16)
    x = traj(t_s)[:, 0]
    assert np.all(x >= lo[seg, 0] - TOL_INEQ) and np.all(x <= hi[seg, 0] + TOL_INEQ)


def test_min_tension_holds_at_samples(vehicle):
    W = np.array([[0.0, 0.0, 2.0], [1.0, 0.0, 0.0]])
    T = [2.2]
    t_min = 0.6  # [N]; the hover tension m_L g is 0.88 N
    floor = -vehicle.gravity + t_min / vehicle.load_mass
    t_s, _, _ = sample_times(np.array(T), 16)
    free = minimum_derivative(W, T)
    assert free(t_s, 2)[:, 2].min() < floor - 1.0  # active
    traj = minimum_derivative(W, T, min_tension=t_min, vehicle=vehicle)
    acc = traj(t_s, 2)
    assert np.all(acc[:, 2] >= floor - TOL_INEQ * vehicle.gravity)
    # the physical tension from the load's Newton equation m_L (a + g e3) = -T p, |p| = 1
    tension = vehicle.load_mass * np.linalg.norm(acc + np.array([0.0, 0.0, vehicle.gravity]), axis=1)
    assert np.all(tension >= t_min - TOL_INEQ)
    assert traj.cost >= free.cost
    np.testing.assert_allclose(traj(traj.knots), W, rtol=0, atol=ATOL_WAYPOINT)


def test_min_tension_planar_vertical_axis(vehicle):
    # planar (x, z): z is the last axis by default
    W = np.array([[0.0, 1.5], [0.5, 0.0]])
    traj = minimum_derivative(W, [2.0], min_tension=0.5, vehicle=vehicle, samples_per_segment=10)
    t_s, _, _ = sample_times(np.array([2.0]), 10)
    assert traj(t_s, 2)[:, 1].min() >= -vehicle.gravity + 0.5 / vehicle.load_mass - 1e-5


def test_infeasible_problems_name_the_constraint(vehicle):
    W = np.array([[0.0, 0.0, 2.0], [1.0, 0.0, 0.0]])
    # minimum time at |zddot| <= 3.14 m/s^2 for a 2 m drop is 2 sqrt(2 / 3.14) = 1.6 s > 1.2 s
    with pytest.raises(TrajectoryError, match="infeasible.*min_tension"):
        minimum_derivative(W, [1.2], min_tension=0.6, vehicle=vehicle)
    # at rest the tension is m_L g: asking for more is infeasible at the endpoints
    with pytest.raises(TrajectoryError, match="min_tension"):
        minimum_derivative(W, [3.0], min_tension=1.1 * vehicle.load_mass * vehicle.gravity, vehicle=vehicle)
    # a zero-width box on z cannot meet a non-zero start acceleration
    W1 = np.array([[0.0, 1.0], [1.0, 1.0]])
    with pytest.raises(TrajectoryError, match="infeasible.*box"):
        minimum_derivative(W1, [1.0], order=3, start_derivatives=[[0.0, 0.0], [0.0, 1.0]],
                           box=([-1.0, 1.0], [2.0, 1.0]))
    with pytest.raises(TrajectoryError, match="waypoint 1.*box"):
        minimum_derivative(W1, [1.0], box=([-1.0, 0.0], [0.5, 2.0]))


# ---------------------------------------------------------------------------------------
# sinusoidal basis
# ---------------------------------------------------------------------------------------


def test_sinusoidal_gram_matches_sympy():
    M, P, k = 3, 1, 2
    s = sp.symbols("s")
    basis = [sp.Integer(1), s] + [sp.sin(j * sp.pi * s) for j in range(1, M + 1)] + \
            [sp.cos(j * sp.pi * s) for j in range(1, M + 1)]
    d = [sp.diff(a, s, k) for a in basis]
    G_sym = np.zeros((len(basis), len(basis)))
    for i in range(len(basis)):
        for j in range(i, len(basis)):      # the integrand is symmetric in (a, b): the upper triangle, mirrored
            G_sym[i, j] = G_sym[j, i] = float(sp.integrate(d[i] * d[j], (s, 0, 1)))
    np.testing.assert_allclose(sinusoidal_gram(M, P, k), G_sym, rtol=RTOL_IDENTITY, atol=1e-9)


def test_sinusoidal_basis_conditions_and_cost(rng):
    k = 6
    W, T = random_problem(rng, 3)
    traj = minimum_derivative(W, T, order=k, basis="sinusoidal")
    assert isinstance(traj, SinusoidalTrajectory)
    np.testing.assert_allclose(traj(traj.knots), W, rtol=0, atol=ATOL_WAYPOINT)
    t = np.linspace(0, traj.duration, 1001)
    for r in range(1, k):
        sc = np.abs(traj(t, r)).max()
        assert np.abs(traj(np.array([0.0, traj.duration]), r)).max() <= RTOL_CONTINUITY * sc
    # the documented basis, evaluated independently of the class
    s = t / traj.duration
    j = np.arange(1, traj.n_harmonics + 1)
    x = (s[:, None] ** np.arange(traj.poly_degree + 1)) @ traj.poly_coeffs \
        + np.sin(np.pi * np.outer(s, j)) @ traj.sin_coeffs + np.cos(np.pi * np.outer(s, j)) @ traj.cos_coeffs
    np.testing.assert_allclose(traj(t), x, rtol=0, atol=1e-12 * np.abs(x).max())
    # derivatives are consistent: integral of d^r x = jump of d^(r-1) x (fundamental theorem)
    for r in range(1, k + 1):
        tt, w = gl_nodes(0.0, traj.duration, 200)
        lhs = np.sum(w[:, None] * traj(tt, r), axis=0)
        rhs = traj(traj.duration, r - 1) - traj(0.0, r - 1)
        np.testing.assert_allclose(lhs, rhs, rtol=0, atol=RTOL_QUAD * max(1, np.abs(traj(t, r - 1)).max()))
    # Gram-matrix cost = quadrature of the squared k-th derivative
    j_quad = quad_cost(lambda tt: traj(tt, k), np.linspace(0, traj.duration, 9), n=80)
    assert traj.cost == pytest.approx(j_quad, rel=RTOL_QUAD)


def test_sinusoidal_cost_converges_to_the_polynomial_optimum(rng):
    k = 6
    W, T = random_problem(rng, 2)
    opt = minimum_derivative(W, T, order=k).cost
    costs = [minimum_derivative(W, T, order=k, basis="sinusoidal", n_harmonics=M).cost for M in (8, 12, 16, 24, 32)]
    # the polynomial is the exact minimiser over all admissible functions; the bases are nested
    assert all(c >= opt * (1 - RTOL_CLOSED) for c in costs)
    assert all(b <= a * (1 + RTOL_CLOSED) for a, b in zip(costs, costs[1:]))
    assert costs[0] > opt * (1 + 1e-4)  # a coarse basis is measurably worse
    assert costs[-1] == pytest.approx(opt, rel=1e-8)


# ---------------------------------------------------------------------------------------
# the result object
# ---------------------------------------------------------------------------------------


def test_result_object_shapes_and_conventions(rng):
    W, T = random_problem(rng, 4)
    traj = minimum_derivative(W, T)
    assert traj.durations.shape == (4,) and traj.duration == pytest.approx(T.sum())
    assert traj(0.3).shape == (3,)
    assert traj([0.1, 0.2]).shape == (2, 3)
    tt = rng.uniform(0, traj.duration, size=(5, 7))
    assert traj(tt, 2).shape == (5, 7, 3)
    assert traj.flat(tt).shape == (5, 7, N_FLAT, 3)
    flat = traj.flat(tt.ravel())
    for r in range(N_FLAT):  # flat stacks traj(t, r); batch equals loop
        np.testing.assert_array_equal(flat[:, r], traj(tt.ravel(), r))
        np.testing.assert_allclose(np.stack([traj(ti, r) for ti in tt.ravel()]), traj(tt.ravel(), r), rtol=1e-14, atol=0)
    assert np.all(traj(tt, traj.degree + 1) == 0.0)
    assert np.all(traj(tt, 40) == 0.0)
    with pytest.raises(TrajectoryError, match="`t` must lie in"):
        traj(traj.duration + 0.1)
    with pytest.raises(TrajectoryError, match="`t` must lie in"):
        traj(-0.1)
    np.testing.assert_allclose(traj(traj.duration + 5.0, clamp=True), W[-1], atol=ATOL_WAYPOINT)
    np.testing.assert_allclose(traj(-1.0, 1, clamp=True), 0.0, atol=ATOL_WAYPOINT)
    np.testing.assert_allclose(traj(traj.duration * (1 + 1e-15)), W[-1], atol=ATOL_WAYPOINT)  # round-off
    with pytest.raises(ConfigError, match="`k`"):
        traj(0.1, -1)
    with pytest.raises(TrajectoryError, match="`t` must be finite"):
        traj(np.nan)
    with pytest.raises(FrozenInstanceError):
        traj.cost = 0.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        traj.coeffs[0, 0, 0] = 1.0
    sin = minimum_derivative(W, T, basis="sinusoidal")
    assert sin(tt, 3).shape == (5, 7, 3) and sin.flat(0.5).shape == (N_FLAT, 3)
    assert sin.duration == pytest.approx(T.sum())


def test_one_dimensional_waypoints():
    traj = minimum_derivative([0.0, 1.0, 3.0], [1.0, 2.0], order=3)
    assert traj(0.5).shape == (1,)
    np.testing.assert_allclose(traj(traj.knots)[:, 0], [0.0, 1.0, 3.0], atol=ATOL_WAYPOINT)


# ---------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------


W3 = np.zeros((3, 2)) + np.arange(3)[:, None]


@pytest.mark.parametrize(
    "kwargs,exc,match",
    [
        ({"waypoints": W3, "durations": [1.0]}, TrajectoryError, "`durations` must have shape \\(2,\\)"),
        ({"waypoints": W3, "durations": [1.0, 0.0]}, TrajectoryError, "`durations` must be finite and > 0"),
        ({"waypoints": W3, "durations": [1.0, -2.0]}, TrajectoryError, "`durations`.*-2.0"),
        ({"waypoints": W3, "durations": [1.0, np.inf]}, TrajectoryError, "`durations`.*inf"),
        ({"waypoints": W3, "durations": [np.nan, 1.0]}, TrajectoryError, "`durations`.*nan"),
        ({"waypoints": [[0.0, np.nan], [1.0, 1.0]], "durations": [1.0]}, TrajectoryError, "`waypoints` must be finite"),
        ({"waypoints": [[0.0, 1.0]], "durations": []}, TrajectoryError, "`waypoints` must have shape"),
        ({"waypoints": "abc", "durations": [1.0]}, TrajectoryError, "`waypoints`"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "order": 0}, ConfigError, "`order`.*0"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "order": 2.5}, ConfigError, "`order` must be an integer"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "order": True}, ConfigError, "`order`"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "order": 9}, ConfigError, "`order`"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "method": "magic"}, ConfigError, "`method`"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "basis": "wavelet"}, ConfigError, "`basis`"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "degree": 5}, ConfigError, "`degree`"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "continuity": 11}, ConfigError, "`continuity`"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "start_derivatives": np.zeros((2, 2))}, TrajectoryError,
         "`start_derivatives` must have shape \\(5, 2\\)"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "interior_derivatives": {(0, 1): [0, 0]}}, TrajectoryError,
         "`interior_derivatives` waypoint index"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "interior_derivatives": {(1, 6): [0, 0]}}, TrajectoryError,
         "`interior_derivatives` order"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "continuity": 10, "interior_derivatives": {(1, 1): [0, 0]}},
         TrajectoryError, "over-determine"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "min_tension": 0.5}, ConfigError, "`vehicle`"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "min_tension": -1.0, "vehicle": None}, ConfigError, "`vehicle`"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "box": (0.0,)}, ConfigError, "`box`"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "box": ([1.0, 1.0], [0.0, 0.0])}, ConfigError, "`box` lower"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "box": ([-9, -9], [9, 9]), "method": "direct"}, ConfigError,
         "`method`"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "box": ([-9, -9], [9, 9]), "samples_per_segment": 1},
         ConfigError, "`samples_per_segment`"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "basis": "sinusoidal", "box": ([-9, -9], [9, 9])},
         ConfigError, "`box`"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "basis": "sinusoidal", "n_harmonics": 1}, TrajectoryError,
         "`n_harmonics`"),
        ({"waypoints": W3, "durations": [1.0, 1.0], "vertical_axis": 2}, ConfigError, "`vertical_axis`"),
    ],
)
def test_bad_input_raises(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        minimum_derivative(**kwargs)


def test_bad_tension_values(vehicle):
    with pytest.raises(ConfigError, match="`min_tension` must be finite and >= 0"):
        minimum_derivative(W3, [1.0, 1.0], min_tension=-1.0, vehicle=vehicle)
    batch = Vehicle(quad_mass=0.5, load_mass=np.array([0.09, 0.1]), cable_length=1.0, quad_inertia=0.0023)
    with pytest.raises(ConfigError, match="scalar"):
        minimum_derivative(W3, [1.0, 1.0], min_tension=0.1, vehicle=batch)


def test_degenerate_free_ends_raise():
    # every boundary derivative free with k = 6 on one segment: any quintic through the two points
    # has zero cost, so the minimiser is not unique
    nan = np.full((5, 1), np.nan)
    with pytest.raises(TrajectoryError, match="degenerate"):
        minimum_derivative([[0.0], [1.0]], [1.0], start_derivatives=nan, end_derivatives=nan)
