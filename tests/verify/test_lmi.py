"""LMI certificates (slung_ctrl.verify.lmi and .attitude_lmi): Props. 1-2 decay rates and the hover ROA level.

Oracles: closed-form spectral abscissae, matrix exponentials and solve_ivp of the error
dynamics (independent of the LMIs), the planar model for the true vector field, and states
where the true Vdot is >= 0. Certificates are never trusted on the solver's word: the tests
re-check them with plain numpy, and show that the re-check rejects a perturbed P.
"""

from __future__ import annotations

import json
import math
from fractions import Fraction

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import solve_ivp

from slung_ctrl import HUMMINGBIRD, Gains, Vehicle
from slung_ctrl.verify import attitude_lmi, lmi

RATE_RTOL_DISTINCT = 1e-3   # certified rate vs closed form, distinct eigenvalues
RATE_RTOL_DEFECTIVE = 2e-2  # critically damped: the supremum is not attained
IVP_TOL = 1e-10
DRAKE_SOS_LEVEL = 0.969
N_SAMPLES = 4000

HOVER_KAPPA = HUMMINGBIRD.hover_thrust / (HUMMINGBIRD.quad_mass * HUMMINGBIRD.cable_length)
BENCH_VEHICLE = Vehicle(quad_mass=0.5, load_mass=0.09, cable_length=1.0, quad_inertia=0.0023)
BENCH_GAINS = Gains(quad_attitude=(400.0, 40.0), load_attitude=(0.6, 0.35), load_position=(1.0, 1.0))


def gains(kpQ=900.0, kdQ=60.0, kpL=5.5, kdL=1.25) -> Gains:
    return Gains(quad_attitude=(kpQ, kdQ), load_attitude=(kpL, kdL), load_position=(0.36, 0.33))


def lmi_max_eig(A, P, rate):
    Q = A.T @ P + P @ A + 2 * rate * P
    return np.linalg.eigvalsh(0.5 * (Q + Q.T))[-1]


# --------------------------------------------------------------------------- exact arithmetic

def test_exact_pd():
    H = [[Fraction(1, i + j + 1) for j in range(4)] for i in range(4)]  # Hilbert matrix: PD
    assert lmi.exact_pd(H)
    assert not lmi.exact_pd([[1, 2], [2, 4]])          # singular
    assert not lmi.exact_pd([[1, 0], [0, -1e-300]])
    assert not lmi.exact_pd([[1, 0.5], [0.5000001, 1]])  # not symmetric


# --------------------------------------------------------------------------- Prop. 1

@pytest.mark.parametrize("kp,kd,rtol", [(100.0, 30.0, RATE_RTOL_DISTINCT), (900.0, 30.0, RATE_RTOL_DISTINCT),
                                        (900.0, 60.0, RATE_RTOL_DEFECTIVE)])
def test_prop1_rate_approaches_closed_form_from_below(kp, kd, rtol):
    g = gains(kpQ=kp, kdQ=kd)
    cert = lmi.prop1_rate_certificate(g)
    A = np.array([[0.0, 1.0], [-kp, -kd]])
    best = -np.max(np.linalg.eigvals(A).real)  # closed form: sup of quadratic-Lyapunov rates
    assert cert.certified and cert.status == "pass"
    assert best * (1 - rtol) <= cert.rate < best
    assert cert.recheck_margin >= lmi.RECHECK_MARGIN
    P = np.asarray(cert.P)
    assert np.linalg.eigvalsh(P)[0] > 0 and lmi_max_eig(A, P, cert.rate) < 0
    # Independent: V(z(t)) <= exp(-2 rate t) V(z0) along z(t) = expm(A t) z0.
    rng = np.random.default_rng(0)
    for z0 in rng.normal(size=(5, 2)):
        for t in (0.01, 0.1, 0.5):
            z = sla.expm(A * t) @ z0
            assert z @ P @ z <= math.exp(-2 * cert.rate * t) * (z0 @ P @ z0) * (1 + 1e-9)


def test_prop1_nonpositive_gain_not_certified():
    cert = lmi.prop1_rate_certificate(gains(kpQ=-4.0))
    assert not cert.certified and cert.status == "inconclusive" and cert.rate is None


# --------------------------------------------------------------------------- Prop. 2 corrected

@pytest.fixture(scope="module")
def prop2_cert():
    return lmi.prop2_rate_certificate(gains(), alpha_min=0.7 * HOVER_KAPPA, alpha=1.3 * HOVER_KAPPA)


def test_prop2_certified_for_sensible_gains(prop2_cert):
    c = prop2_cert
    assert c.certified and c.rate > 0
    A4 = lmi.prop2_vertex_matrices(gains(), alpha_min=0.7 * HOVER_KAPPA, alpha=1.3 * HOVER_KAPPA)
    assert c.rate <= -max(np.max(np.linalg.eigvals(A).real) for A in A4)
    # Interior points of the (kappa, kappa delta) set are convex combinations of the vertices.
    rng = np.random.default_rng(1)
    P = np.asarray(c.P)
    for _ in range(50):
        kappa = rng.uniform(0.7, 1.3) * HOVER_KAPPA
        mu = rng.uniform(-1, 1) * kappa
        A = np.array([[0, 1, 0, 0], [-kappa * 5.5, -kappa * 1.25, mu, 0], [0, 0, 0, 1], [0, 0, -900.0, -60.0]])
        assert lmi_max_eig(A, P, c.rate) < 0


def test_prop2_certificate_bounds_nonlinear_error_dynamics(prop2_cert):
    """solve_ivp of (45)-(47) with the exact X = kappa 2 sin(e_Q/2) cos(.) and time-varying kappa:
    V decays at least at the certified rate."""
    c = prop2_cert
    P, r = np.asarray(c.P), c.rate
    kpL, kdL, kpQ, kdQ = 5.5, 1.25, 900.0, 60.0

    def rhs(t, z):
        eL, edL, eQ, edQ = z
        kappa = HOVER_KAPPA * (1.0 + 0.29 * math.sin(3.0 * t))          # in [0.7, 1.3] hover
        cosine = math.cos(0.7 * t + eL)                                   # the bounded cos factor of (46)
        X = kappa * 2.0 * math.sin(eQ / 2.0) * cosine
        return [edL, kappa * (-kpL * eL - kdL * edL) + X, edQ, -kpQ * eQ - kdQ * edQ]

    z0 = np.array([0.3, -0.5, 0.4, 2.0])
    ts = np.linspace(0.0, 2.0, 81)
    sol = solve_ivp(rhs, (0.0, 2.0), z0, t_eval=ts, rtol=IVP_TOL, atol=IVP_TOL, method="DOP853")
    V = np.einsum("ti,ij,tj->t", sol.y.T, P, sol.y.T)
    assert np.all(V <= V[0] * np.exp(-2 * r * ts) * (1 + 1e-6))


def test_prop2_not_certified_for_unstable_vertices():
    for g in (gains(kdL=-1.25), gains(kpL=-5.5), gains(kdQ=-1.0)):
        c = lmi.prop2_rate_certificate(g, alpha_min=0.7 * HOVER_KAPPA, alpha=1.3 * HOVER_KAPPA)
        assert not c.certified and c.status == "inconclusive"


def test_recheck_catches_perturbed_P(prop2_cert):
    c = prop2_cert
    A4 = lmi.prop2_vertex_matrices(gains(), alpha_min=0.7 * HOVER_KAPPA, alpha=1.3 * HOVER_KAPPA)
    P = np.asarray(c.P)
    ok, rel = lmi.recheck_common_lyapunov(A4, P, c.rate)
    assert ok and rel >= lmi.RECHECK_MARGIN
    # A rate above what P supports.
    assert not lmi.recheck_common_lyapunov(A4, P, 1.01 * c.extra["rate_of_P"])[0]
    # A perturbed P for which some vertex LMI is really violated (checked here with numpy).
    Pp = P.copy()
    Pp[0, 1] = Pp[1, 0] = P[0, 1] + 0.01 * math.sqrt(P[0, 0] * P[1, 1])  # a 1 % change of one entry
    assert np.linalg.eigvalsh(Pp)[0] > 0
    assert max(lmi_max_eig(A, Pp, c.rate) for A in A4) > 0
    assert not lmi.recheck_common_lyapunov(A4, Pp, c.rate)[0]
    # An indefinite P.
    w, U = np.linalg.eigh(P)
    assert not lmi.recheck_common_lyapunov(A4, P - 1.001 * w[0] * np.outer(U[:, 0], U[:, 0]), c.rate)[0]


# --------------------------------------------------------------------------- hover ROA benchmark

@pytest.fixture(scope="module")
def roa():
    P = attitude_lmi.hover_lyapunov_P(BENCH_VEHICLE, BENCH_GAINS)
    # A generous budget: the test is about the level and its soundness, not the timing
    # (analysis/bench/bench_roa_drake.py times it); refinement stops at the cap anyway.
    cert = attitude_lmi.hover_roa_certificate(BENCH_VEHICLE, BENCH_GAINS, P=P, time_budget=10.0)
    return P, cert


def test_lure_form_equals_planar_model():
    L = attitude_lmi.hover_lure(BENCH_VEHICLE, BENCH_GAINS)
    X = np.random.default_rng(2).normal(scale=2.0, size=(500, 4))  # includes |v| > 1 (saturation)
    assert np.any(np.abs(X @ L.c_v) > 1)
    np.testing.assert_allclose(L.rhs(X), attitude_lmi.hover_attitude_rhs(X, BENCH_VEHICLE, BENCH_GAINS), rtol=0, atol=1e-10)
    P = attitude_lmi.hover_lyapunov_P(BENCH_VEHICLE, BENCH_GAINS)
    np.testing.assert_allclose(L.A.T @ P + P @ L.A, -np.eye(4), atol=1e-9)
    # Vdot is even (odd vector field, even V): the certificate covers only v >= 0.
    np.testing.assert_allclose(attitude_lmi.hover_vdot(X, P, BENCH_VEHICLE, BENCH_GAINS),
                               attitude_lmi.hover_vdot(-X, P, BENCH_VEHICLE, BENCH_GAINS), rtol=1e-12, atol=1e-9)


def test_roa_level_beats_drake_and_is_sound(roa):
    P, cert = roa
    assert cert.certified and cert.status == "pass"
    assert cert.level > DRAKE_SOS_LEVEL
    chk = attitude_lmi.sampled_vdot_check(BENCH_VEHICLE, BENCH_GAINS, P, cert.level, n=N_SAMPLES)
    assert chk["passed"] and chk["n_nonneg"] == 0 and chk["max_ratio"] < 0
    d = json.loads(json.dumps(cert.to_dict()))
    assert d["certified"] and d["status"] == "pass" and d["level"] == pytest.approx(cert.level)


def test_roa_level_below_hard_cap(roa):
    """A state with V just above the certified level and true Vdot > 0 exists: no sound method can
    certify more for this V (the cap is ~0.9772, so Drake's 0.969 is within 1 %)."""
    P, cert = roa
    up, wit = cert.extra["upper_bound"], np.asarray(cert.extra["witness"])
    assert wit @ P @ wit == pytest.approx(up, rel=1e-9)
    assert attitude_lmi.hover_vdot(wit, P, BENCH_VEHICLE, BENCH_GAINS) > 0
    assert cert.level <= up < 0.98
    # The sampled check is able to fail: above the cap it finds Vdot >= 0.
    assert not attitude_lmi.sampled_vdot_check(BENCH_VEHICLE, BENCH_GAINS, P, 1.05 * up, n=N_SAMPLES)["passed"]


def test_taylor3_level_refuted():
    P = attitude_lmi.hover_lyapunov_P(BENCH_VEHICLE, BENCH_GAINS)
    x, vd = attitude_lmi.vdot_witness(BENCH_VEHICLE, BENCH_GAINS, P, 3.07)
    assert x @ P @ x == pytest.approx(3.07, rel=1e-9) and vd > 0  # so {V <= 3.87} is not certified


def test_roa_not_certified_when_unstable():
    bad = Gains(quad_attitude=(400.0, 40.0), load_attitude=(-0.6, 0.35), load_position=(1.0, 1.0))
    c = attitude_lmi.hover_roa_certificate(BENCH_VEHICLE, bad)
    assert not c.certified and c.status == "inconclusive" and c.level is None


def test_bench_script_runs(capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "analysis" / "bench" / "bench_roa_drake.py"
    spec = importlib.util.spec_from_file_location("bench_roa_drake", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--samples", "2000", "--budget", "10", "--no-search"]) == 0
    out = capsys.readouterr().out
    assert "certified level" in out and "UNSOUND" in out and "PASS" in out
