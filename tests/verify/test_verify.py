"""The verification layer: interval enclosures, the closed-loop expression, tier analysis,
the region-of-attraction certificate, and the gate's refusal to pass what is not proven."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from slung_ctrl import Gains, HUMMINGBIRD, config, references
from slung_ctrl.control import cascade
from slung_ctrl.models import planar
from slung_ctrl.params import MassError, Region
from slung_ctrl.verify import checks, closed_loop, interval as iv, linear, roa

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
PASSING = EXAMPLES / "hummingbird-certified.yaml"
GAINS = Gains(quad_attitude=(3600.0, 84.0), load_attitude=(4.0, 0.8), load_position=(0.02, 0.12))
SMALL = Region(load_position=0.001, load_velocity=0.001, load_angle=0.001, quad_angle=0.001)


# ------------------------------------------------------------------ interval arithmetic

@pytest.mark.parametrize("fn,ref", [(iv.sin, np.sin), (iv.cos, np.cos), (iv.atan, np.arctan)])
def test_interval_functions_enclose_their_range(rng, fn, ref):
    for _ in range(300):
        a = rng.uniform(-8, 8)
        b = a + rng.exponential(1.0)
        out = fn(iv.Interval(a, b))
        xs = np.linspace(a, b, 2001)
        ys = ref(xs)
        assert out.lo <= ys.min() and ys.max() <= out.hi
        assert out.hi - out.lo <= (ys.max() - ys.min()) + 1e-5  # tight up to the sampling resolution


LIMITS = cascade.ActuatorLimits(thrust_max=5.75, moment_max=10.0)  # bind on about half the sampled states
CLOSED_LOOP_RTOL, CLOSED_LOOP_ATOL = 1e-12, 1e-10                   # two expressions of one closed loop


@pytest.mark.parametrize("split", cascade.SPLITS)
def test_interval_ldi_contains_the_nonlinear_closed_loop(rng, split):
    """The property the certificate uses: F(e) = A(e) e with A(e) in the interval LDI, i.e. each
    F_i(e) lies in the hull over the sector vertices of [(Ac e)_i - (R |e|)_i, (Ac e)_i + (R |e|)_i];
    and F is planar.rhs under cascade.control with the same split (limits not binding in the box)."""
    b = np.array([0.02, 0.02, 0.05, 0.05, 0.05, 0.05, 0.2, 0.5])
    ldi = roa.interval_jacobian(b, HUMMINGBIRD, GAINS, split)
    E = rng.uniform(-b, b, size=(5000, 8))
    E[:50] = b * np.sign(rng.normal(size=(50, 8)))  # corners too
    F = closed_loop.hover_closed_loop_array(E, HUMMINGBIRD, GAINS, split)
    ff = cascade.nominal(references.hover(), np.array([0.0]), HUMMINGBIRD).take(0)
    lim = cascade.ActuatorLimits(thrust_max=15.0, moment_max=5.0)
    assumed = roa.box_assumptions(b, HUMMINGBIRD, GAINS, thrust_max=lim.thrust_max, moment_max=lim.moment_max,
                                  split=split)
    assert assumed["ok"], assumed                  # the box proves the limits never bind ...
    u, d = cascade.control(E, ff, GAINS, HUMMINGBIRD, limits=lim, split=split)
    assert not (d.thrust_saturated.any() or d.moment_saturated.any())    # ... and indeed they do not
    np.testing.assert_allclose(F, planar.rhs(E, u, HUMMINGBIRD), rtol=CLOSED_LOOP_RTOL, atol=CLOSED_LOOP_ATOL)
    lo = np.min([E @ A.T - np.abs(E) @ R.T for A, R in ldi], axis=0)
    hi = np.max([E @ A.T + np.abs(E) @ R.T for A, R in ldi], axis=0)
    tol = 1e-12 * (1 + np.abs(F))
    assert np.all(F >= lo - tol) and np.all(F <= hi + tol)
    # and the enclosure is not vacuous: the horizontal and angular rows are much tighter than
    # their entries (row 5, the vertical load acceleration, is not: gravity couples the squared
    # angles into it, which the inclusion must carry as gain uncertainty, the main conservatism)
    for A, R in ldi:
        rows = [4, 6, 7]
        assert np.all(R[rows].sum(axis=1) < 0.5 * np.abs(A[rows]).sum(axis=1))


@pytest.mark.parametrize("split", cascade.SPLITS)
@pytest.mark.parametrize("limits", [None, LIMITS])
def test_closed_loop_expression_equals_model_under_cascade(rng, split, limits):
    """verify.closed_loop is an independent expression of planar.rhs(x, cascade.control(x)), for
    both splits; with actuator limits, wherever they do not bind (the certificate proves that
    they do not, :func:`roa.box_assumptions`), and where they bind the two differ."""
    ref = references.hover(position=(0.3, -0.2))
    ff = cascade.nominal(ref, np.array([0.0]), HUMMINGBIRD).take(0)
    x_ref = np.array([0.3, -0.2, 0, 0, 0, 0, 0, 0.0])
    E = rng.normal(scale=[0.3, 0.3, 0.2, 0.2, 0.3, 0.3, 0.5, 1.0], size=(256, 8))
    u, d = cascade.control(x_ref + E, ff, GAINS, HUMMINGBIRD, limits=limits, split=split)
    F = closed_loop.hover_closed_loop_array(E, HUMMINGBIRD, GAINS, split)
    want = planar.rhs(x_ref + E, u, HUMMINGBIRD)
    free = ~(d.thrust_saturated | d.moment_saturated)
    assert free.sum() > 50
    np.testing.assert_allclose(F[free], want[free], rtol=CLOSED_LOOP_RTOL, atol=CLOSED_LOOP_ATOL)
    if limits is not None:
        assert (~free).sum() > 10
        assert np.all(np.abs(F[~free] - want[~free]).max(axis=1) > 1e-6)


@pytest.mark.parametrize("split", cascade.SPLITS)
def test_closed_loop_expression_about_a_moving_reference(rng, split):
    """About a sinusoid, at several times: the error dynamics equal the model under the cascade
    minus the nominal's own derivative, and vanish at e = 0."""
    from slung_ctrl.flatness import planar as flat

    ref = references.sinusoid(amplitude=(0.3, 0.1), frequency_hz=0.3)
    t = np.array([0.0, 0.7, 1.9, 2.4])
    fl = flat.flag(ref.flat(t), HUMMINGBIRD)
    for k in range(t.size):
        nom = closed_loop.Nominal.at(fl, k)
        E = rng.normal(scale=[0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.1, 0.2], size=(64, 8))
        ff = cascade.nominal(ref, t[k:k + 1], HUMMINGBIRD).take(0)
        X = fl.state[k] + E
        u, _ = cascade.control(X, ff, GAINS, HUMMINGBIRD, split=split)
        np.testing.assert_allclose(closed_loop.hover_closed_loop_array(E, HUMMINGBIRD, GAINS, split, ref=nom),
                                   planar.rhs(X, u, HUMMINGBIRD) - fl.state_dot[k], atol=1e-10)
        assert np.abs(closed_loop.hover_closed_loop_array(np.zeros(8), HUMMINGBIRD, GAINS, split,
                                                          ref=nom)).max() < 1e-11


def test_moving_reference_certificate_holds_along_the_reference(rng):
    """A certificate about a small sinusoid: at sampled times of the reference and sampled states
    of the set, the TRUE closed loop has Vdot <= -2 rate V."""
    from slung_ctrl.flatness import planar as flat
    from slung_ctrl.verify.montecarlo import sample_ellipsoid

    ref = references.sinusoid(amplitude=(0.05, 0.02), frequency_hz=0.2)
    g = Gains(quad_attitude=(3600.0, 84.0), load_attitude=(4.0, 0.8), load_position=(0.3, 0.6))
    T = np.linspace(0.0, 5.0, 501)
    fl = flat.flag(ref.flat(T), HUMMINGBIRD, t=T)
    nom = closed_loop.Nominal.enclosing(fl, 0.01)
    c = roa.certify_hover(HUMMINGBIRD, g, SMALL, 0.05, thrust_max=15.0, split="mass_weighted", ref=nom)
    assert c.certified and c.recheck["ok"]
    for k in rng.choice(T.size, 12, replace=False):
        E = np.concatenate([sample_ellipsoid(c.P, 2000, rng), sample_ellipsoid(c.P, 2000, rng, boundary=True)])
        ff = cascade.nominal(ref, T[k:k + 1], HUMMINGBIRD).take(0)
        X = fl.state[k] + E
        u, _ = cascade.control(X, ff, g, HUMMINGBIRD, split="mass_weighted")
        Ed = planar.rhs(X, u, HUMMINGBIRD) - fl.state_dot[k]
        V = np.einsum("ki,ij,kj->k", E, c.P, E)
        Vdot = 2 * np.einsum("ki,ij,kj->k", E, c.P, Ed)
        assert np.all(Vdot + 2 * c.rate * V <= 1e-12 * V.max())


# ------------------------------------------------------------------ linear analysis

def test_gain_margin_closed_form():
    """L = K/(s(s+1)(s+2)) is stable for 0 < K < 6: with K = 5 the gain margin is 6/5."""
    ok, lo, hi, w = linear.gain_margin_interval(np.array([5.0]), np.polymul([1, 1, 0], [1, 2]))
    assert ok and lo == 0.0 and abs(hi - 1.2) < 1e-9 and abs(w - np.sqrt(2)) < 1e-9
    ok, *_ = linear.gain_margin_interval(np.array([7.0]), np.polymul([1, 1, 0], [1, 2]))
    assert not ok


@pytest.mark.parametrize("backend", ["control", "numpy"])
def test_pd_double_integrator_phase_margin(backend):
    kp, kd = 900.0, 60.0
    a = linear.analyse_loop([kd, kp], [1, 0, 0], [kp], [1, kd, kp], backend=backend)
    wc = np.sqrt((kd**2 + np.sqrt(kd**4 + 4 * kp**2)) / 2)  # |kd j w + kp| = w^2
    assert abs(a.wgc - wc) < 1e-6 * wc
    assert abs(a.pm_deg - np.degrees(np.arctan2(kd * wc, kp))) < 1e-6
    assert a.gm_up == np.inf


@pytest.mark.parametrize("split", ["paper", "mass_weighted"])
@pytest.mark.parametrize("g", [GAINS, Gains(quad_attitude=(100, 20), load_attitude=(4, 1), load_position=(0.02, 0.095)),
                               Gains(quad_attitude=(900, 60), load_attitude=(5.5, 1.25), load_position=(0.36, 0.33))])
def test_tier_loops_match_the_full_linearisation(g, split):
    """The horizontal cascade closed loop (all tiers) has exactly the eigenvalues of the hover
    matrix's horizontal block; the vertical loop those of its vertical block."""
    A = linear.hover_state_matrix(HUMMINGBIRD, g, split)
    loops = linear.tier_loops(HUMMINGBIRD, g, split=split)
    hor = [0, 2, 3, 4, 6, 7]
    np.testing.assert_allclose(np.sort_complex(loops["load_position"].analysis.poles),
                               np.sort_complex(np.linalg.eigvals(A[np.ix_(hor, hor)])), rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(np.sort_complex(loops["load_position_vertical"].analysis.poles),
                               np.sort_complex(np.linalg.eigvals(A[np.ix_([1, 5], [1, 5])])), rtol=1e-9)
    # and the analytic matrix is the Jacobian of the nonlinear closed loop
    J = linear.numeric_jacobian(lambda E: closed_loop.hover_closed_loop_array(E, HUMMINGBIRD, g, split), np.zeros(8))
    np.testing.assert_allclose(J, A, atol=1e-6)
    # and the simulator's controller gives the same linearisation
    ff = cascade.nominal(references.hover(), np.array([0.0]), HUMMINGBIRD).take(0)
    J2 = linear.numeric_jacobian(
        lambda E: planar.rhs(E, cascade.control(E, ff, g, HUMMINGBIRD, split=split)[0], HUMMINGBIRD), np.zeros(8))
    np.testing.assert_allclose(J2, A, atol=1e-6)
    # and the spec's Jacobian (the verification's and the report's), with limits that do not
    # bind at hover, is that same one
    for lim in ((None, None), (15.0, 1.0)):
        loop = cascade.Cascade(gains=g, vehicle=HUMMINGBIRD, reference=references.hover(), split=split,
                               thrust_max=lim[0], thrust_min=None, moment_max=lim[1], timing=None, plant=None)
        np.testing.assert_array_equal(linear.closed_loop_jacobian(loop), J2)


@pytest.mark.parametrize("split", ["paper", "mass_weighted"])
def test_numpy_margins_equal_python_control(split):
    """--quick computes margins and bandwidths from polynomial roots; python-control agrees."""
    for g in (GAINS, Gains(quad_attitude=(900, 60), load_attitude=(5.5, 1.25), load_position=(0.36, 0.33)),
              Gains(quad_attitude=(400, 40), load_attitude=(4.0, 0.4), load_position=(0.02, 0.12))):
        a = linear.tier_loops(HUMMINGBIRD, g, split=split, backend="control")
        b = linear.tier_loops(HUMMINGBIRD, g, split=split, backend="numpy")
        for k in a:
            x, y = a[k].analysis, b[k].analysis
            for f in ("pm_deg", "wgc", "bandwidth", "gm_db"):
                u, v = getattr(x, f), getattr(y, f)
                same_nonfinite = (np.isinf(u) and np.isinf(v)) or (np.isnan(u) and np.isnan(v))
                assert same_nonfinite or abs(u - v) <= 1e-6 * max(1.0, abs(u)), (k, f, u, v)


# ------------------------------------------------------------------ certificate

@pytest.fixture(scope="module")
def certificate():
    return roa.certify_hover(HUMMINGBIRD, GAINS, SMALL, 0.05, thrust_max=15.0, split="paper")


def test_certificate_found_and_rechecked(certificate):
    c = certificate
    assert c.certified and c.region_factor >= 1.0 and c.rate >= 0.05
    assert c.recheck["ok"] and c.recheck["lmi_margin"] > roa.RECHECK_REL_MARGIN
    assert c.assumptions["ok"] and c.assumptions["tension_min"] > 0
    # the level set lies in the interval box, and the region's vertices in the level set
    assert np.all(c.projection_extent() <= c.box_halfwidths * (1 + 1e-9))
    assert np.all(c.contains(c.region_factor * roa.region_vertices(SMALL) * (1 - 1e-9)))


def test_certificate_holds_for_the_true_dynamics(certificate, rng):
    """Solver-independent: sampled states of the certified set, the TRUE closed loop
    (planar.rhs under cascade.control), Vdot <= -2 rate V at every sample."""
    c = certificate
    from slung_ctrl.verify.montecarlo import sample_ellipsoid

    E = np.concatenate([sample_ellipsoid(c.P, 20000, rng), sample_ellipsoid(c.P, 20000, rng, boundary=True)])
    ff = cascade.nominal(references.hover(), np.array([0.0]), HUMMINGBIRD).take(0)
    u, diag = cascade.control(E, ff, GAINS, HUMMINGBIRD, limits=cascade.ActuatorLimits(thrust_max=15.0),
                              split="paper")
    assert not diag.thrust_saturated.any()
    Ed = planar.rhs(E, u, HUMMINGBIRD)
    V = np.einsum("ki,ij,kj->k", E, c.P, E)
    Vdot = 2 * np.einsum("ki,ij,kj->k", E, c.P, Ed)
    assert np.all(Vdot + 2 * c.rate * V <= 1e-12 * V.max())
    assert np.all(planar.tension(E, u, HUMMINGBIRD) > 0)


def test_recheck_rejects_a_perturbed_certificate(certificate):
    c = certificate
    b = c.box_halfwidths
    ldi_z = roa.scale_ldi(roa.interval_jacobian(b, HUMMINGBIRD, GAINS, "paper"), b)
    Pz = c.P * b[None, :] * b[:, None]
    vz = roa.region_vertices(SMALL) / b
    good = roa.recheck(Pz, c.tau, ldi_z, c.rate, np.ones(8), vz, c.region_factor)
    assert good["ok"]
    assert not roa.recheck(Pz, c.tau, ldi_z, c.rate * 3 + 1.0, np.ones(8), vz, c.region_factor)["ok"]
    assert not roa.recheck(Pz, c.tau, ldi_z, c.rate, np.ones(8), vz, c.region_factor * 1.01 + 1)["ok"]
    bad = Pz.copy()
    bad[7, 7] *= 0.5
    assert not roa.recheck(bad, c.tau, ldi_z, c.rate, np.ones(8), vz, c.region_factor)["ok"]


def test_unstable_gains_are_never_certified(rng):
    n_unstable = 0
    for _ in range(30):
        g = Gains(quad_attitude=(rng.uniform(-50, 4000), rng.uniform(-10, 120)),
                  load_attitude=(rng.uniform(-1, 6), rng.uniform(-0.5, 1.5)),
                  load_position=(rng.uniform(-0.05, 0.4), rng.uniform(-0.2, 0.4)))
        split = cascade.SPLITS[n_unstable % 2]
        if np.max(np.linalg.eigvals(linear.hover_state_matrix(HUMMINGBIRD, g, split)).real) >= 0:
            n_unstable += 1
            assert not roa.certify_hover(HUMMINGBIRD, g, SMALL, 0.0, split=split, rounds=1, n_grid=3).certified
    assert n_unstable >= 5


# ------------------------------------------------------------------ the gate

def _linear_only(cfg):
    from slung_ctrl.flatness import planar as flat

    loop = checks.build_closed_loop(cfg)
    t = np.linspace(0, 1, 3)
    flag = flat.flag(loop.reference.flat(t), cfg.vehicle, t=t)
    return checks._linear_checks(cfg, loop, flag)[0]


def test_no_false_pass_at_a_relative_1e6_margin():
    """A requirement set just above what the gains achieve fails; just below, it passes."""
    cfg = config.load(PASSING)
    base = {c.id: c for c in _linear_only(cfg)}
    pm = min(c.value for k, c in base.items() if k.endswith(".phase_margin"))
    sep = min(c.value for k, c in base.items() if ".separation." in k)
    for field, value in (("phase_margin_deg", pm), ("tier_separation", sep)):
        for factor, expect in ((1 + 1e-6, "fail"), (1 - 1e-6, "pass")):
            req = dataclasses.replace(cfg.requirements, **{field: value * factor})
            got = _linear_only(dataclasses.replace(cfg, requirements=req))
            assert checks.verdict_of(got) == expect, (field, factor)


def test_region_and_rate_checks_at_a_relative_1e6_margin(certificate):
    """A certificate whose region factor or rate misses the requirement by 1e-6 fails the gate."""
    from slung_ctrl.params import Requirements

    c = certificate
    for factor, expect in ((1 - 1e-6, "fail"), (1 + 1e-6, "pass")):
        cert = dataclasses.replace(c, region_factor=factor)
        got = {k.id: k for k in checks.roa_checks_from(cert, Requirements(region=SMALL, decay_rate=c.rate))[0]}
        assert got["roa.contains_region"].status == expect
        req = Requirements(region=SMALL, decay_rate=c.rate / factor)
        got = {k.id: k for k in checks.roa_checks_from(c, req)[0]}
        assert got["roa.decay_rate"].status == expect
    for status in ("not_certified", "inconclusive"):
        got = checks.roa_checks_from(roa.RoaCertificate(status), Requirements())[0]
        assert all(k.status == ("fail" if status == "not_certified" else "inconclusive") for k in got)
        assert checks.verdict_of(got) != "pass"


@pytest.mark.slow
def test_monte_carlo_inside_passing_example_10000_runs():
    """Issue bar: zero failures over at least 10,000 samples inside the certified set."""
    cfg = config.load(PASSING)
    cfg = dataclasses.replace(cfg, simulation=dataclasses.replace(cfg.simulation, samples=10000))
    from slung_ctrl.verify import montecarlo

    loop = checks.build_closed_loop(cfg)
    cert = checks.certify(loop, cfg.requirements.region, cfg.requirements.decay_rate)
    out = montecarlo.inside_check(cert, loop, samples=10000, horizon=cfg.simulation.horizon, seed=0)
    assert out["samples"] >= 10000 and out["failures"] == 0


MASS_OFFSET_RTOL = 1e-4    # settled simulation vs the closed form (residual transient ~e^-16)


@pytest.mark.parametrize("split,gains", [
    ("paper", Gains(quad_attitude=(900.0, 60.0), load_attitude=(5.5, 1.25), load_position=(0.36, 0.33))),
    ("mass_weighted", Gains(quad_attitude=(3600.0, 84.0), load_attitude=(4.0, 0.8), load_position=(0.3, 0.6)))])
def test_mass_error_offset_matches_a_mismatched_plant(split, gains):
    """The load 10 % heavier than the controller assumes: the cascade settles with the load
    dm_L g / k_p^x below the reference (both splits), no horizontal offset, cable vertical."""
    from slung_ctrl.sim import simulate_batch

    plant = dataclasses.replace(HUMMINGBIRD, load_mass=1.1 * HUMMINGBIRD.load_mass)
    ref = references.hover((0.0, 1.0))
    x0 = np.zeros((1, 8))
    x0[0, planar.ZL] = 1.0
    res = simulate_batch(plant, gains, ref, x0, 60.0, 0.01, controller_vehicle=HUMMINGBIRD, split=split)
    want = checks.mass_error_offset(HUMMINGBIRD, gains, 0.1)
    xf = res.x_final[0]
    assert xf[planar.ZL] - 1.0 == pytest.approx(-want, rel=MASS_OFFSET_RTOL)
    assert abs(xf[planar.XL]) < 1e-9 and abs(xf[planar.PHI_L]) < 1e-9 and abs(xf[planar.PHI_Q]) < 1e-9


def test_mass_error_requirement_gates_by_default(tmp_path):
    """Absent: the default {load_fraction: 0.1, max_offset: 0.1} gates; the offset is the hover
    equilibrium of the mismatched plant, equal to the closed form dm_L g / k_p^x; the verdict
    flips at the offset (relative 1e-6 either side). requirements.mass_error None: info only."""
    cfg = config.load(PASSING)
    assert cfg.requirements.mass_error == MassError(load_fraction=0.1, max_offset=0.1)
    c = {c.id: c for c in _linear_only(cfg)}["linear.hover.mass_error_offset"]
    off = checks.mass_error_offset(cfg.vehicle, cfg.gains, 0.1)
    assert c.required and c.status == "pass" and c.value == pytest.approx(off, rel=1e-9)
    for factor, expect in ((1 + 1e-6, "pass"), (1 - 1e-6, "fail")):
        req = dataclasses.replace(cfg.requirements, mass_error=MassError(load_fraction=0.1, max_offset=off * factor))
        got = {c.id: c for c in _linear_only(dataclasses.replace(cfg, requirements=req))}
        c = got["linear.hover.mass_error_offset"]
        assert c.required and c.status == expect
    req = dataclasses.replace(cfg.requirements, mass_error=None)
    info = {c.id: c for c in _linear_only(dataclasses.replace(cfg, requirements=req))}["linear.hover.mass_error_offset"]
    assert info.status == "info" and not info.required
    # the soft position loop that passed before this default (k_p^x = 0.02 N/m): 4.41 m, fails
    soft = dataclasses.replace(cfg, gains=dataclasses.replace(cfg.gains, load_position=(0.02, 0.12)))
    c = {c.id: c for c in _linear_only(soft)}["linear.hover.mass_error_offset"]
    assert c.status == "fail" and c.value == pytest.approx(0.009 * 9.81 / 0.02, rel=1e-9)
    # the YAML key, strict; either key may be left at its default
    text = PASSING.read_text().replace("requirements:\n", "requirements:\n  mass_error: {load_fraction: 0.2, max_offset: 0.5}\n", 1)
    assert config.loads(text).requirements.mass_error == MassError(load_fraction=0.2, max_offset=0.5)
    bad = text.replace("max_offset: 0.5", "max_offset: -1")
    with pytest.raises(config.ConfigError, match="requirements.mass_error.max_offset"):
        config.loads(bad)
    assert config.loads(text.replace(", max_offset: 0.5", "")).requirements.mass_error == MassError(load_fraction=0.2)


@pytest.mark.parametrize("example", ["hummingbird-certified.yaml", "hummingbird-mass-weighted.yaml"])
def test_build_closed_loop_is_the_verified_config(example):
    """The one closed-loop spec of a gains file: its vehicle, gains, split, limits and reference."""
    cfg = config.load(EXAMPLES / example)
    loop = checks.build_closed_loop(cfg)
    assert isinstance(loop, cascade.Cascade)
    assert (loop.vehicle, loop.gains, loop.split) == (cfg.vehicle, cfg.gains, cfg.split)
    assert (loop.thrust_max, loop.thrust_min, loop.moment_max) == (cfg.thrust_max, cfg.thrust_min, cfg.moment_max)
    assert loop.limits == cascade.ActuatorLimits(thrust_max=cfg.thrust_max, moment_max=np.inf)
    assert loop.reference == checks.build_reference(cfg.reference)
    with pytest.raises(dataclasses.FrozenInstanceError):
        loop.split = "paper"
