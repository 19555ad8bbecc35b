"""Props. 1-3 gain conditions, as printed and corrected (slung_ctrl.verify.conditions).

Oracles: sympy derivations of Vdot_L, Vdot_Q and Vdot_x done here (independently of the
module), the errata's numeric counterexamples recomputed from the formulas, and exact
boundary cases (a condition failing by a relative 1e-6 must fail).
"""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
import sympy as sp

from slung_ctrl import ConfigError, Gains, ShapeError, Vehicle
from slung_ctrl.verify import CheckResult, check_conditions, derive_constants
from slung_ctrl.verify import conditions as C

ATOL = 1e-10          # identities
EIG_TOL = 5e-3        # eigenvalues quoted to 3-4 digits in the errata notes
ALPHA_HOVER = 11.5758  # (m_Q + m_L) g / (m_Q l) for m_Q 0.5, m_L 0.09, l 1, g 9.81
REL = 1e-6            # "fails by a relative 1e-6"


def gains(kpQ=900.0, kdQ=60.0, kpL=5.5, kdL=1.25, kpx=0.36, kdx=0.33) -> Gains:
    return Gains(quad_attitude=(kpQ, kdQ), load_attitude=(kpL, kdL), load_position=(kpx, kdx))


def by_id(checks: list[CheckResult]) -> dict[str, CheckResult]:
    return {c.id: c for c in checks}


def run(vehicle, g, **given):
    return by_id(check_conditions(vehicle, g, given=given))


# --------------------------------------------------------------------------- sympy oracles

def test_sympy_vdot_L_reproduces_W_kappa():
    """Vdot_L along (47) = -z^T W(kappa) z + (edot_L + c1 e_L) X exactly (P2-1); W(alpha) = (31)."""
    eL, edL, X, k, a, kp, kd, c1 = sp.symbols("e_L edot_L X kappa alpha k_p k_d c_1", real=True)
    V = a * kp / 2 * eL**2 + edL**2 / 2 + c1 * eL * edL            # (48)
    eddL = k * (-kp * eL - kd * edL) + X                            # (47)
    Vd = sp.diff(V, eL) * edL + sp.diff(V, edL) * eddL
    z = sp.Matrix([eL, edL])
    quad = -sp.expand(Vd - (edL + c1 * eL) * X)                     # = z^T W z
    W = sp.Matrix(2, 2, lambda i, j: sp.Rational(1, 2) * sp.diff(quad, z[i], z[j]))
    assert sp.expand((z.T * W * z)[0] - quad) == 0
    rng = np.random.default_rng(0)
    for _ in range(5):
        vals = dict(zip((k, a, kp, kd, c1), rng.uniform(0.2, 12.0, 5)))
        Wn = np.array(W.subs(vals).evalf(), dtype=float)
        np.testing.assert_allclose(C.W_L_kappa(*(vals[s] for s in (k, a, kp, kd, c1))), Wn, atol=ATOL, rtol=ATOL)
        Wa = np.array(W.subs(k, a).subs(vals).evalf(), dtype=float)
        np.testing.assert_allclose(C.W_L_printed(vals[a], vals[kp], vals[kd], vals[c1]), Wa, atol=ATOL, rtol=ATOL)
    # The coefficient of X is 1, not alpha (P2-3).
    assert sp.expand(sp.diff(Vd, X) - (edL + c1 * eL)) == 0
    # Exact PD condition of W(alpha) (P2-5).
    Wa = W.subs(k, a)
    root = sp.solve(sp.Eq(sp.factor(Wa.det() / (a * c1)), 0), c1)
    assert len(root) == 1
    assert sp.simplify(root[0] - a * kp * kd / (kp + a * kd**2 / 4)) == 0


def test_sympy_vdot_Q_fixed_VQ():
    """V_Q = kp e^2/2 + edot^2/2 + c_Q e edot gives Vdot_Q = -z^T W_Q z along (26)."""
    e, ed, kp, kd, cq = sp.symbols("e edot k_p k_d c_Q", real=True)
    V = kp * e**2 / 2 + ed**2 / 2 + cq * e * ed
    Vd = sp.diff(V, e) * ed + sp.diff(V, ed) * (-kp * e - kd * ed)
    vals = {kp: 900.0, kd: 60.0, cq: 0.7}
    W = C.W_Q(900.0, 60.0, 0.7)
    M = C.M_Q(900.0, 0.7)
    for ev, edv in [(0.3, -1.1), (-2.0, 0.5)]:
        z = np.array([ev, edv])
        assert float(Vd.subs(vals).subs({e: ev, ed: edv})) == pytest.approx(-z @ W @ z, abs=1e-9)
        assert float(V.subs(vals).subs({e: ev, ed: edv})) == pytest.approx(z @ M @ z, abs=1e-9)


def test_sympy_W_x_corrected_with_mass_and_beta():
    """Corrected W_x (P3-1..P3-3) from sympy: exact Vdot_x with the mass plus the paper's Y bound."""
    ex, ev, m, kp, kd, c2, b, D = sp.symbols("e_x e_v m k_p k_d c_2 beta D", positive=True)
    V = kp / 2 * ex**2 + m / 2 * ev**2 + c2 * m * ex * ev
    Vd = sp.expand(sp.diff(V, ex) * ev + sp.diff(V, ev) * (-kp * ex - kd * ev + D) / m)
    # Exact identity (scalar case): the cross term is -c2 kd e_x e_v and D enters as (e_v + c2 e_x) D.
    assert sp.expand(Vd - (-c2 * kp * ex**2 - (kd - c2 * m) * ev**2 - c2 * kd * ex * ev + (ev + c2 * ex) * D)) == 0
    # Norm bound: -c2 kd ex.ev <= +c2 kd |ex||ev| (P3-2) and (ev + c2 ex).Y <= (|ev| + c2|ex|) beta (kp|ex| + kd|ev|).
    bound = (-c2 * kp * ex**2 - (kd - c2 * m) * ev**2 + c2 * kd * ex * ev
             + (ev + c2 * ex) * b * (kp * ex + kd * ev))
    z = sp.Matrix([ex, ev])
    quad = -sp.expand(bound)
    W = sp.Matrix(2, 2, lambda i, j: sp.Rational(1, 2) * sp.diff(quad, z[i], z[j]))
    vals = {kp: 4.0, kd: 0.5, c2: 0.3, b: 0.2, m: 0.59}
    np.testing.assert_allclose(C.W_x_corrected(4.0, 0.5, 0.3, 0.2, 0.59), np.array(W.subs(vals), dtype=float),
                               atol=ATOL)
    # det of the corrected W_x as a quadratic in c2 (the interval used by prop3.eq43.corrected).
    det = sp.Poly(sp.expand(W.det()), c2)
    A, B, C0 = det.all_coeffs()
    assert sp.simplify(A + (kp * (1 - b) * m + kd**2 * (1 + b) ** 2 / 4)) == 0
    assert sp.simplify(B - (kp * kd * (1 - b) ** 2 - b * kp * kd * (1 + b) / 2)) == 0
    assert sp.simplify(C0 + b**2 * kp**2 / 4) == 0


# --------------------------------------------------------------------------- errata counterexamples

def test_P2_5_counterexample_33_holds_W_L_indefinite(vehicle):
    r = run(vehicle, gains(kpL=1.0, kdL=5.0), alpha=ALPHA_HOVER, alpha_min=ALPHA_HOVER, c1=1.0)
    assert r["prop2.eq33"].status == "pass"
    assert r["prop2.eq33"].threshold == pytest.approx(1.0 * 5.0 / (1.0 + 5.0 / 2))  # 1.4286
    assert r["prop2.W_L_pd"].status == "fail"
    lam = np.linalg.eigvalsh(C.W_L_printed(ALPHA_HOVER, 1.0, 5.0, 1.0))
    np.testing.assert_allclose(lam, [-2.52, 70.98], atol=EIG_TOL * 10)
    assert r["prop2.W_L_pd"].value == pytest.approx(lam[0], rel=1e-12)
    assert r["prop2.eq33.exact"].status == "fail"
    assert r["prop2.eq33.exact"].threshold == pytest.approx(0.789, abs=1e-3)


def test_P2_5_counterexample_33_fails_W_L_pd(vehicle):
    r = run(vehicle, gains(kpL=5.0, kdL=1.0), alpha=ALPHA_HOVER, alpha_min=ALPHA_HOVER, c1=2.0)
    assert r["prop2.eq33"].status == "fail"
    assert r["prop2.eq33"].threshold == pytest.approx(5.0 / 5.5)  # 0.909
    assert r["prop2.W_L_pd"].status == "pass"
    np.testing.assert_allclose(np.linalg.eigvalsh(C.W_L_printed(ALPHA_HOVER, 5.0, 1.0, 2.0)), [8.33, 117.0],
                               atol=0.05)
    assert r["prop2.eq33.exact"].status == "pass"
    assert r["prop2.eq33.exact"].threshold == pytest.approx(7.33, abs=5e-3)


def test_P2_2_printed_W_L_is_not_an_upper_bound(vehicle):
    """W(alpha) PD but W(alpha/2) indefinite; the exact Vdot_L at the errata's point is +3.93."""
    a, kp, kd, c1 = ALPHA_HOVER, 5.0, 1.0, 0.5
    np.testing.assert_allclose(np.linalg.eigvalsh(C.W_L_printed(a, kp, kd, c1)), [10.62, 29.40], atol=0.01)
    np.testing.assert_allclose(np.linalg.eigvalsh(C.W_L_kappa(a / 2, a, kp, kd, c1)), [-3.93, 23.69], atol=0.01)
    # Exact Vdot_L straight from (47)-(48) (chain rule, no W): z = (-0.5777, -0.8162), e_Q = 0.
    eL, edL, kappa = -0.5777, -0.8162, a / 2
    eddL = kappa * (-kp * eL - kd * edL)
    vdot = a * kp * eL * edL + edL * eddL + c1 * (edL * edL + eL * eddL)
    assert vdot == pytest.approx(3.93, abs=0.01)
    z = np.array([eL, edL])
    assert -z @ C.W_L_printed(a, kp, kd, c1) @ z == pytest.approx(-19.77, abs=0.01)  # what (50) claims
    g = gains(kpL=kp, kdL=kd)
    r = run(vehicle, g, alpha=a, alpha_min=a / 2, c1=c1)
    assert r["prop2.W_L_pd"].status == "pass" and r["prop2.eq33.exact"].status == "pass"
    assert r["prop2.W_L_pd.corrected"].status == "fail"
    assert r["prop2.W_L_pd.corrected"].value == pytest.approx(-3.93, abs=0.01)
    # W(kappa) > 0 holds only for kappa in [6.775, 11.576] for these gains.
    assert run(vehicle, g, alpha=a, alpha_min=6.80, c1=c1)["prop2.W_L_pd.corrected"].status == "pass"
    assert run(vehicle, g, alpha=a, alpha_min=6.75, c1=c1)["prop2.W_L_pd.corrected"].status == "fail"


def test_P2_4_W_LQ_norms():
    a, c1 = ALPHA_HOVER, 0.5
    assert np.linalg.norm(C.W_LQ_corrected(a, c1), 2) == pytest.approx(12.94, abs=0.01)
    assert np.linalg.norm(C.W_LQ_printed(a, c1), 2) == pytest.approx(149.8, abs=0.1)
    # The corrected W_LQ bounds the cross term (edot_L + c1 e_L) X with |X| <= alpha |e_Q|.
    rng = np.random.default_rng(1)
    zl, zq = rng.normal(size=(1000, 2)), rng.normal(size=(1000, 2))
    X = a * np.abs(zq[:, 0]) * rng.uniform(-1, 1, 1000)
    lhs = (zl[:, 1] + c1 * zl[:, 0]) * X
    rhs = np.einsum("ni,ij,nj->n", np.abs(zl), C.W_LQ_corrected(a, c1), np.abs(zq))
    assert np.all(lhs <= rhs + ATOL)


def test_P3_4_counterexamples(vehicle):
    def r3(kpx, kdx, beta, c2):
        return run(vehicle, gains(kpx=kpx, kdx=kdx), beta=beta, c2=c2)

    r = r3(4.0, 8.0, 0.0, 1.8)
    assert r["prop3.eq43"].status == "pass" and r["prop3.W_x_pd"].status == "fail"
    np.testing.assert_allclose(np.linalg.eigvalsh(C.W_x_printed(4.0, 8.0, 1.8, 0.0)), [-0.517, 13.92], atol=0.01)
    r = r3(1.0, 1.0, 0.5, 0.01)
    assert r["prop3.eq43"].status == "pass" and r["prop3.W_x_pd"].status == "fail"
    np.testing.assert_allclose(np.linalg.eigvalsh(C.W_x_printed(1.0, 1.0, 0.01, 0.5)), [-0.0287, 1.53], atol=0.01)
    r = r3(4.0, 0.5, 0.0, 0.49)
    assert r["prop3.eq43"].status == "fail" and r["prop3.W_x_pd"].status == "pass"
    assert r["prop3.eq43"].threshold == pytest.approx(0.4848, abs=1e-4)
    np.testing.assert_allclose(np.linalg.eigvalsh(C.W_x_printed(4.0, 0.5, 0.49, 0.0)), [0.00234, 1.97], atol=0.005)


def test_P3_corrected_interval_matches_pd(vehicle):
    """prop3.eq43.corrected and prop3.W_x_pd.corrected are the same condition (interval in c2)."""
    m = vehicle.total_mass
    rng = np.random.default_rng(2)
    for _ in range(40):
        kpx, kdx, beta = rng.uniform(0.2, 5.0), rng.uniform(0.2, 5.0), rng.uniform(0.0, 0.6)
        lo, hi = C._c2_interval(kpx, kdx, beta, m)
        for c2 in rng.uniform(0.001, 3.0, 5):
            pd = np.linalg.eigvalsh(C.W_x_corrected(kpx, kdx, c2, beta, m))[0] > 0
            inside = math.isfinite(lo) and lo < c2 < hi
            if math.isfinite(lo) and min(abs(c2 - lo), abs(c2 - hi)) < 1e-9:
                continue
            assert pd == inside


# --------------------------------------------------------------------------- boundaries and signs

def test_relative_1e6_failure_is_a_failure(vehicle):
    a, kp, kd = ALPHA_HOVER, 5.5, 1.25
    bound = a * kp * kd / (kp + a * kd**2 / 4)
    for c1, want in ((bound * (1 + REL), "fail"), (bound * (1 - REL), "pass")):
        r = run(vehicle, gains(kpL=kp, kdL=kd), alpha=a, alpha_min=a, c1=c1)
        assert r["prop2.eq33.exact"].status == want
        assert r["prop2.W_L_pd"].status == want  # the same condition, through eigenvalues
        assert (r["prop2.eq33.exact"].margin > 0) == (want == "pass")
    b33 = min(math.sqrt(a * kp), kp * kd / (kp + kd / 2))
    assert run(vehicle, gains(kpL=kp, kdL=kd), alpha=a, alpha_min=a, c1=b33 * (1 + REL))["prop2.eq33"].status == "fail"
    m = vehicle.total_mass
    lo, hi = C._c2_interval(0.36, 0.33, 0.0, m)
    r = run(vehicle, gains(), beta=0.0, c2=hi * (1 + REL))
    assert r["prop3.eq43.corrected"].status == "fail" and r["prop3.W_x_pd.corrected"].status == "fail"
    r = run(vehicle, gains(), beta=0.0, c2=hi * (1 - REL))
    assert r["prop3.eq43.corrected"].status == "pass" and r["prop3.W_x_pd.corrected"].status == "pass"


@pytest.mark.parametrize("bad", [dict(kpL=-5.5), dict(kdL=0.0), dict(kpQ=-1.0), dict(kpx=-0.36), dict(kdx=0.0)])
def test_nonpositive_gains_fail_not_raise(vehicle, bad):
    checks = check_conditions(vehicle, gains(**bad))
    r = by_id(checks)
    affected = {"kpL": "prop2.W_L_pd.corrected", "kdL": "prop2.W_L_pd.corrected", "kpQ": "prop1.W_Q_pd",
                "kpx": "prop3.W_x_pd.corrected", "kdx": "prop3.W_x_pd.corrected"}[next(iter(bad))]
    assert r[affected].status == "fail"
    assert all(c.status != "pass" for c in checks if c.required and c.id.startswith(affected[:5]))


def test_required_flags_and_ids(vehicle):
    r = run(vehicle, gains())
    printed = ["prop2.eq33", "prop2.W_L_pd", "prop2.M_l_pd", "prop2.M_L_pd", "prop2.eq34", "prop3.eq43",
               "prop3.W_x_pd", "prop2.eq30", "prop3.eq39"]
    corrected = ["prop2.W_L_pd.corrected", "prop2.eq33.exact", "prop2.eq34.corrected", "prop3.W_x_pd.corrected"]
    for cid in printed + corrected:
        assert cid in r
    assert not any(r[c].required for c in printed)
    assert r["prop2.W_L_pd.corrected"].required and r["prop3.W_x_pd.corrected"].required
    for cid in corrected:
        assert "P2-" in r[cid].detail or "P3-" in r[cid].detail
    for c in r.values():
        assert (c.margin > 0) == (c.status == "pass") or c.status == "info" or c.id == "prop3.eq39"
    json.dumps([c.to_dict() for c in r.values()])  # JSON-friendly (inf/NaN encoded)


def test_eq34_corrected_scale_and_printed_failure(vehicle):
    """(34) with the printed W_LQ fails at hover for the example gains; the corrected form holds, and
    s* reported in the detail is the V_Q scale that makes it hold (P2-7)."""
    r = run(vehicle, gains())
    assert r["prop2.eq34"].status == "fail"
    c = r["prop2.eq34.corrected"]
    assert c.status == "pass" and not c.required
    lam_l, lam_q, nrm = r["prop2.W_L_pd.corrected"].value, r["prop1.W_Q_pd"].value, c.threshold
    assert c.value == pytest.approx(4 * lam_l * lam_q, rel=1e-12)
    assert nrm == pytest.approx(ALPHA_HOVER**2 * (1 + derive_constants(vehicle, gains()).c1 ** 2), rel=1e-4)


# --------------------------------------------------------------------------- constants

def test_hover_constants_and_sources(vehicle):
    k = derive_constants(vehicle, gains())
    m, g = vehicle.total_mass, vehicle.gravity
    assert k.alpha == pytest.approx(m * g / (vehicle.quad_mass * vehicle.cable_length), rel=1e-12)
    assert k.alpha == pytest.approx(ALPHA_HOVER, abs=1e-4) and k.alpha_min == k.alpha
    assert k.C == pytest.approx(m * g, rel=1e-12)
    assert k.sources["alpha"].startswith("derived") and k.sources["c1"].startswith("searched")
    assert k.sources["c_Q"].startswith("searched") and k.sources["beta"].startswith("derived")
    k2 = derive_constants(vehicle, gains(), thrust_max=15.0, given={"c1": 0.4, "beta": 0.1})
    assert k2.alpha == pytest.approx(15.0 / (vehicle.quad_mass * vehicle.cable_length))
    assert k2.sources["alpha"] == "derived: thrust_max/(m_Q l)"
    assert k2.c1 == 0.4 and k2.sources["c1"] == "given" and k2.beta == 0.1
    json.dumps(k2.to_dict())


def test_searched_c_Q_and_c1_are_maximisers(vehicle):
    g = gains()
    k = derive_constants(vehicle, g, thrust_max=15.0)
    lam = lambda c: np.linalg.eigvalsh(C.W_Q(900.0, 60.0, c))[0]
    grid = np.linspace(1e-4, min(30.0, 60.0) - 1e-4, 20001)
    assert lam(k.c_Q) >= max(lam(c) for c in grid) - 1e-6
    # At thrust_max = 15 N the corrected (34) cannot hold at this V_Q scale: c1 maximises lambda_L,
    # and W(kappa) > 0 over [alpha_min, alpha] holds for it although (33) as printed fails.
    r = by_id(check_conditions(vehicle, g, k))
    assert r["prop2.W_L_pd.corrected"].status == "pass"
    assert r["prop2.eq33"].status == "fail"


def test_reference_flag_constants(vehicle):
    """C (39) over a sampled reference equals the max nominal thrust when the flag is consistent."""
    t = np.linspace(0, 2, 201)
    A, w = 0.3, 2 * np.pi * 0.4
    mq, ml, l, g = vehicle.quad_mass, vehicle.load_mass, vehicle.cable_length, vehicle.gravity
    xL = np.zeros((t.size, 7, 2))
    for k in range(7):  # derivatives of x_L = (A sin wt, 0)
        xL[:, k, 0] = A * w**k * np.sin(w * t + k * np.pi / 2)
    # Quasi-static cable (small phi): take phi_L from the load acceleration, x_Q = x_L - l p.
    Tp = -ml * (xL[:, 2, :] + np.array([0.0, g]))
    phi = np.arctan2(-Tp[:, 0], Tp[:, 1])
    p = np.stack([np.sin(phi), -np.cos(phi)], -1)
    dphi = np.gradient(phi, t)
    ddphi = np.gradient(dphi, t)
    pdd = ddphi[:, None] * np.stack([np.cos(phi), np.sin(phi)], -1) - dphi[:, None] ** 2 * p
    xQ = np.zeros((t.size, 5, 2))
    xQ[:, 2, :] = xL[:, 2, :] - l * pdd
    lhs = ml * (xL[:, 2, :] + [0, g]) + mq * (xQ[:, 2, :] + [0, g])
    f = np.linalg.norm(lhs, axis=-1)
    flag = SimpleNamespace(thrust=np.stack([f, 0 * f, 0 * f], -1), phi_L=np.stack([phi, dphi, ddphi, 0 * t, 0 * t], -1),
                           x_L=xL, x_Q=xQ)
    k = derive_constants(vehicle, gains(), reference_flag=flag)
    assert k.C == pytest.approx(f.max(), rel=1e-12)
    assert k.alpha == pytest.approx(f.max() / (mq * l)) and k.alpha_min == pytest.approx(f.min() / (mq * l))
    r = by_id(check_conditions(vehicle, gains(), k, reference_flag=flag, region={"e_L": 0.05, "edot_L": 0.1}))
    ff = np.max(np.abs(ddphi * mq * l / f))
    assert r["prop2.eq30"].value == pytest.approx(5.5 * 0.05 + 1.25 * 0.1 + ff, rel=1e-12)
    rg = by_id(check_conditions(vehicle, gains(), reference_flag=flag, given={"C": 0.999 * f.max()}))
    assert rg["prop3.eq39"].status == "fail"


def test_bad_input_raises(vehicle):
    with pytest.raises(ConfigError):
        derive_constants(vehicle, gains(), given={"alpha": 1.0, "bogus": 2.0})
    with pytest.raises(ConfigError):
        derive_constants(vehicle, gains(), given={"alpha": 5.0, "alpha_min": 6.0})
    with pytest.raises(ConfigError):
        derive_constants(vehicle, gains(), given={"beta": 1.5})
    with pytest.raises(ConfigError):
        derive_constants(vehicle, gains(), thrust_max=-1.0)
    with pytest.raises(ConfigError):
        derive_constants(vehicle, gains(), reference_flag=object())
    batch = Vehicle(quad_mass=np.array([0.5, 0.6]), load_mass=0.09, cable_length=1.0, quad_inertia=0.0023)
    with pytest.raises(ShapeError):
        derive_constants(batch, gains())


def test_matrix_builders_batch_equals_loop():
    rng = np.random.default_rng(3)
    k, a, kp, kd, c = (rng.uniform(0.5, 5.0, 7) for _ in range(5))
    batched = C.W_L_kappa(k, a, kp, kd, c)
    looped = np.stack([C.W_L_kappa(*v) for v in zip(k, a, kp, kd, c)])
    np.testing.assert_allclose(batched, looped, atol=0, rtol=0)
    assert C.W_x_corrected(kp, kd, c, 0.1, 0.59).shape == (7, 2, 2)


def test_result_records():
    with pytest.raises(ConfigError):
        CheckResult(id="x", status="ok", value=1.0, threshold=0.0, margin=1.0)
    r = CheckResult(id="x", status="fail", value=math.nan, threshold=math.inf, margin=-math.inf)
    d = json.loads(json.dumps(r.to_dict()))
    assert d["value"] is None and d["threshold"] == "inf" and d["margin"] == "-inf" and not r.passed


def test_region_record_is_accepted(vehicle):
    from slung_ctrl.params import Region

    reg = Region(load_position=0.1, load_velocity=0.1, load_angle=0.05, quad_angle=0.02)
    k = derive_constants(vehicle, gains(), region=reg)
    assert k.beta == pytest.approx(0.07) and k.sources["beta"].startswith("derived: region")
    r = by_id(check_conditions(vehicle, gains(), k, region=reg))
    assert r["prop2.eq30"].value == pytest.approx(5.5 * 0.05) and r["prop2.eq30"].status == "pass"


def test_planar_flag_C_is_max_thrust(vehicle):
    """With a real PlanarFlag, (39)'s left side is |f R e3| = f on the nominal, so C = max f."""
    from slung_ctrl.flatness import planar as flat

    t = np.linspace(0.0, 2.5, 251)
    A, w = 0.5, 2 * np.pi * 0.45
    xl = np.zeros((t.size, 7, 2))
    for k in range(7):
        xl[:, k, 0] = A * w**k * np.sin(w * t + k * np.pi / 2)
        xl[:, k, 1] = 0.2 * A * (2 * w) ** k * np.sin(2 * w * t + k * np.pi / 2)
    fl = flat.flag(xl, vehicle, t=t)
    k = derive_constants(vehicle, gains(), reference_flag=fl)
    f = fl.thrust[..., 0]
    assert k.C == pytest.approx(float(f.max()), rel=1e-10)
    assert k.alpha_min == pytest.approx(float(f.min()) / (vehicle.quad_mass * vehicle.cable_length), rel=1e-12)
    r = by_id(check_conditions(vehicle, gains(), k, reference_flag=fl))
    assert r["prop2.eq30"].status == "info" and 0 < r["prop2.eq30"].value < 1
