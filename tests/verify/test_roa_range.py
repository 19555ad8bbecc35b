"""The region certificate over a box of plants (#12): the plant parameters are interval
variables of the LDI, the certificate is a contraction about each plant's own equilibrium, and
it is rejected when any vertex plant's own re-check fails."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from slung_ctrl import config
from slung_ctrl.params import PLANT_PARAMETERS, PlantRange, Region
from slung_ctrl.verify import checks, interval as iv, robust, roa
from slung_ctrl.verify.closed_loop import PlantParams, hover_closed_loop, hover_closed_loop_array
from slung_ctrl.verify.montecarlo import sample_ellipsoid

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
IDENTITY_RTOL = 1e-10   # the closed-loop expression vs planar.rhs under cascade.control, / max |value|
VDOT_TOL = 1e-9         # sampled V-dot inequality, relative to |V-dot|
QUICK = checks.roa_settings(True)
#: a box whose plants share the nominal equilibrium (l and J_Q do not move it) and one whose
#: equilibria spread (0.1 g of load: e_z* in [0, 1.07] mm)
BOXES = {"length_inertia": {"cable_length": (0.9, 1.1), "quad_inertia": (0.002, 0.0026)},
         "load_mass": {"load_mass": (0.0899, 0.09)}}


@pytest.fixture(scope="module")
def cfg():
    return config.load(EXAMPLES / "hummingbird-certified.yaml")


def _box(cfg, extra):
    return PlantRange(**{**PlantRange.exact(cfg.vehicle).as_dict(), **extra})


def _limits(cfg):
    return dict(thrust_max=cfg.thrust_max, thrust_min=cfg.thrust_min, moment_max=cfg.moment_max, split=cfg.split)


@pytest.fixture(scope="module", params=sorted(BOXES))
def certified(request, cfg):
    pr = _box(cfg, BOXES[request.param])
    cert = roa.certify_hover(cfg.vehicle, cfg.gains, cfg.requirements.region, cfg.requirements.decay_rate,
                             plant=pr, **_limits(cfg), **QUICK)
    return request.param, pr, cert


def _plants(pr, n, rng):
    """The vertices of the box and n plants drawn from inside it, (k, 5)."""
    return np.concatenate([roa.plant_vertices(pr), pr.lo + (pr.hi - pr.lo) * rng.random((n, 5))])


@pytest.mark.parametrize("split", ["paper", "mass_weighted"])
def test_mismatched_closed_loop_is_the_simulated_one(cfg, split, rng):
    """hover_closed_loop with a plant equals planar.rhs(plant) under cascade.control(controller)."""
    for p in ([0.55, 0.12, 0.9, 0.0026, 1.05], [0.45, 0.06, 1.2, 0.0019, 0.93]):
        pr = PlantRange(**{k: (v, v) for k, v in zip(PLANT_PARAMETERS, p)})
        plant, kf = pr.vehicle(np.array(p), cfg.vehicle)
        f = robust._closed_loop(plant, cfg.vehicle, cfg.gains, split, kf)
        X = 0.1 * rng.standard_normal((50, 8))
        want = f(X)
        got = hover_closed_loop_array(X, cfg.vehicle, cfg.gains, split, plant=PlantParams.of_point(p, cfg.vehicle))
        assert np.abs(got - want).max() <= IDENTITY_RTOL * np.abs(want).max()


def test_box_enclosures_hold_every_plant_of_the_box(cfg, rng):
    """The interval field and Jacobian over (box of states) x (box of plants) contain the numpy
    field and the finite-difference Jacobian of plants and states drawn from them."""
    pr = _box(cfg, {"load_mass": (0.07, 0.11), "cable_length": (0.9, 1.1), "quad_inertia": (0.002, 0.0026),
                    "thrust_gain": (0.97, 1.03)})
    b = np.full(8, 2e-3)
    c = np.zeros(8)
    c[1] = 0.01
    pp = PlantParams.of_box(pr.lo, pr.hi, cfg.vehicle)
    xs = [iv.Interval(c[k] - b[k], c[k] + b[k]) for k in range(8)]
    rows = hover_closed_loop(xs, cfg.vehicle, cfg.gains, roa._IntervalOps, cfg.split, plant=pp)
    ldi = roa.interval_jacobian(b, cfg.vehicle, cfg.gains, cfg.split, plant=pp, centre=c)
    Jlo = np.min([Ac - R for Ac, R in ldi], axis=0)
    Jhi = np.max([Ac + R for Ac, R in ldi], axis=0)
    for p in _plants(pr, 20, rng):
        ppt = PlantParams.of_point(p, cfg.vehicle)
        E = c + b * (2 * rng.random((30, 8)) - 1)
        F = hover_closed_loop_array(E, cfg.vehicle, cfg.gains, cfg.split, plant=ppt)
        for k in range(8):
            r = iv.Interval.of(rows[k])
            assert np.all((r.lo <= F[:, k]) & (F[:, k] <= r.hi)), k
        h = 1e-7
        for e in E[:5]:
            J = np.stack([(hover_closed_loop_array(e + h * np.eye(8)[j], cfg.vehicle, cfg.gains, cfg.split, plant=ppt)
                           - hover_closed_loop_array(e - h * np.eye(8)[j], cfg.vehicle, cfg.gains, cfg.split,
                                                     plant=ppt)) / (2 * h) for j in range(8)], axis=1)
            slack = 1e-5 * (1.0 + np.abs(J))       # finite-difference error
            assert np.all(J >= Jlo - slack) and np.all(J <= Jhi + slack)


def test_certificate_over_the_box_holds_at_every_plant_about_its_own_equilibrium(cfg, certified, rng):
    """Falsification on the nonlinear field: for the vertex plants and plants inside the box,
    the plant's own equilibrium lies in the set, V-dot about it meets the certified rate at
    states sampled in the set, and on the set's boundary the field points inwards."""
    name, pr, cert = certified
    assert cert.certified, cert.detail
    assert cert.region_factor > 1.0 and cert.rate >= cfg.requirements.decay_rate
    assert cert.over_range["vertex_recheck"]["ok"] and cert.over_range["vertex_recheck"]["count"] == \
        2 ** len(pr.uncertain)
    P, c, lam = cert.P, cert.centre, cert.rate
    assert cert.contains(roa.region_vertices(cfg.requirements.region) * cert.region_factor * (1 - 1e-9)).all()
    for p in _plants(pr, 6, rng):
        plant, kf = pr.vehicle(p, cfg.vehicle)
        eq = robust.hover_offset(plant, cfg.vehicle, cfg.gains, split=cfg.split, thrust_gain=kf)
        e_star = eq.state
        assert cert.contains(e_star), (name, p)
        ppt = PlantParams.of_point(p, cfg.vehicle)
        E = c + np.concatenate([sample_ellipsoid(P, 300, rng), sample_ellipsoid(P, 300, rng, boundary=True)])
        F = hover_closed_loop_array(E, cfg.vehicle, cfg.gains, cfg.split, plant=ppt)
        D = E - e_star
        V = np.einsum("ki,ij,kj->k", D, P, D)
        Vdot = 2 * np.einsum("ki,ij,kj->k", D, P, F)
        assert np.all(Vdot <= -2 * lam * V + VDOT_TOL * np.abs(Vdot)), (name, p)
        Eb = E[300:] - c
        assert np.all(2 * np.einsum("ki,ij,kj->k", Eb, P, F[300:]) < 0.0)   # invariance on the boundary


def test_certificate_over_the_box_is_rejected_when_a_vertex_recheck_fails(cfg, certified, monkeypatch):
    """The bar: a certificate proved for a narrower box fails the vertex re-check over a wider
    one (naming the vertex), and certify_hover returns inconclusive when any vertex fails."""
    name, pr, cert = certified
    wide = dataclasses.replace(pr, **{k: (pr.lo[i] * 0.6, pr.hi[i] * 1.5) for i, k in enumerate(PLANT_PARAMETERS)
                                      if k in pr.uncertain})
    chk = roa.recheck_vertices(cert, cfg.vehicle, cfg.gains, wide, **_limits(cfg))
    assert not chk["ok"] and chk["count"] == 2 ** len(pr.uncertain)
    assert any(k in chk["why"] for k in pr.uncertain)
    assert any(not v["ok"] for v in chk["vertices"])
    # the same certificate passes over its own box
    assert roa.recheck_vertices(cert, cfg.vehicle, cfg.gains, pr, **_limits(cfg))["ok"]
    if name != "length_inertia":
        return
    real = roa.recheck_vertices
    monkeypatch.setattr(roa, "recheck_vertices", lambda c, v, g, p, **kw: real(c, v, g, wide, **kw))
    rejected = roa.certify_hover(cfg.vehicle, cfg.gains, cfg.requirements.region, cfg.requirements.decay_rate,
                                 plant=pr, **_limits(cfg), **QUICK)
    assert rejected.status == "inconclusive" and "REJECTED" in rejected.detail


def test_single_point_box_at_the_nominal_is_no_better_than_the_nominal_certificate(cfg):
    """The range certificate of the one nominal plant (its secant sector is wider than the
    nominal's sector from 0) covers at most what the nominal certificate covers (same search)."""
    pr = PlantRange.exact(cfg.vehicle)
    a = roa.certify_hover(cfg.vehicle, cfg.gains, cfg.requirements.region, cfg.requirements.decay_rate,
                          **_limits(cfg), **QUICK)
    b = roa.certify_hover(cfg.vehicle, cfg.gains, cfg.requirements.region, cfg.requirements.decay_rate,
                          plant=pr, **_limits(cfg), **QUICK)
    assert a.certified and b.certified
    assert np.abs(b.centre).max() < 1e-12
    assert b.region_factor <= a.region_factor * (1 + 1e-6)


def test_gate_passes_the_region_over_a_box_when_proved(cfg):
    """End to end (--quick): l and J_Q ranges, the roa rows pass on the certificate over the box
    and mc.range checks the rate about each plant's own equilibrium."""
    text = (EXAMPLES / "hummingbird-certified.yaml").read_text()
    text = text.replace("  cable_length: 1.0 ", "  cable_length: {nominal: 1.0, range: [0.9, 1.1]} ")
    text = text.replace("  quad_inertia: 0.0023 ", "  quad_inertia: {nominal: 0.0023, range: [0.002, 0.0026]} ")
    # 2 s Monte-Carlo runs instead of --quick's 5 s (the gate's wiring is checked here; the rate
    # about each plant's own equilibrium is sampled on the set by the falsification test above)
    text = text.replace("simulation: {samples: 2000, horizon: 20.0, seed: 0}", "simulation: {samples: 2000, horizon: 2.0, seed: 0}")
    c = config.loads(text)
    assert c.plant is not None and set(c.plant.uncertain) == {"cable_length", "quad_inertia"}
    assert c.simulation.horizon == 2.0
    rep = checks.run(c, quick=True)
    got = {x.id: x for x in rep.checks}
    for k in ("roa.certificate", "roa.decay_rate", "roa.contains_region", "mc.inside", "mc.range"):
        assert got[k].status == "pass" and got[k].required, (k, got[k].detail)
    assert "box of plants" in got["roa.certificate"].detail
    assert rep.region.over_range["vertex_recheck"]["ok"]
    assert rep.monte_carlo.range["rate_about_own_equilibrium"]
    assert rep.verdict == "pass"


@pytest.mark.parametrize("edit,words", [
    (("  load_mass: 0.09 ", "  load_mass: {nominal: 0.09, range: [0.05, 1.2]} "),
     ["m_L = 1.2 kg", "16.677 N", "thrust_max = 15 N", ":11:"]),
    (("  thrust_max: 15.0 ", "  thrust_max: 15.0\n  thrust_gain: {nominal: 1, range: [0.35, 1.1]}\n  # "),
     ["k_f = 0.35", "16.5369 N", "thrust_max = 15 N", ":16:"]),
    (("  thrust_max: 15.0 ", "  thrust_max: 15.0\n  thrust_min: 3.0\n  thrust_gain: {nominal: 1, range: [0.9, 2.1]}\n  # "),
     ["k_f = 2.1", "m_L = 0.09 kg", "2.75614 N", "thrust_min = 3 N", ":17:"]),
])
def test_every_vertex_vehicle_must_hover_within_the_thrust_limits(edit, words):
    """Hover feasibility at the box corners: a one-line input error naming the vertex vehicle,
    its hover thrust (m_Q + m_L) g / k_f and the limit."""
    text = (EXAMPLES / "hummingbird-certified.yaml").read_text().replace(*edit)
    with pytest.raises(config.ConfigError) as exc:
        config.loads(text, source="ex.yaml")
    msg = str(exc.value)
    assert "\n" not in msg and "cannot hover" in msg
    for w in words:
        assert w in msg, (w, msg)


def test_loop_shape_rows_are_the_worst_over_the_box_and_name_the_plant(cfg):
    """linear.range.*.disk_*/sensitivity_peak/delay_margin are the worst over the box's points
    (each recomputed here from that plant's own mismatched loops), name the worst parameters,
    gate under their requirements and demote the nominal rows to information."""
    from slung_ctrl.verify import loopshape

    text = (EXAMPLES / "hummingbird-certified.yaml").read_text()
    text = text.replace("  load_mass: 0.09 ", "  load_mass: {nominal: 0.09, range: [0.05, 0.15]} ")
    text = text.replace("  gain_margin_db: 6\n", "  gain_margin_db: 6\n  disk_margin: {gain_db: 4, phase_deg: 25}\n"
                                                 "  sensitivity_peak: 2.0\n")
    c = config.loads(text)
    loop = checks.build_closed_loop(c)
    lin, out = checks._linear_checks(c, loop, None, quick=True)
    got = {x.id: x for x in lin}
    pts = out["range"]["points"]
    for tier in ("quad_attitude", "load_attitude", "load_position"):
        ms, dpm = [], []
        for r in pts:
            p = np.array([r["parameters"][k] for k in PLANT_PARAMETERS])
            plant, kf = c.plant.vehicle(p, c.vehicle)
            loops, _ = robust.mismatched_loops(plant, c.vehicle, c.gains, split=c.split, thrust_gain=kf,
                                               backend="numpy")
            ls = loopshape.loop_shape(loops[tier].L_num, loops[tier].L_den)
            ms.append(ls.ms)
            dpm.append(ls.disk.phase_deg)
        row = got[f"linear.range.hover.{tier}.sensitivity_peak"]
        assert row.required and row.value == pytest.approx(max(ms), rel=1e-12)
        assert "load_mass=" in row.detail
        row = got[f"linear.range.hover.{tier}.disk_phase_margin"]
        assert row.required and row.value == pytest.approx(min(dpm), rel=1e-12) and row.threshold == 25
        assert not got[f"linear.hover.{tier}.sensitivity_peak"].required
        assert not got[f"linear.range.hover.{tier}.comp_sensitivity_peak"].required
        assert got[f"linear.range.hover.{tier}.delay_margin"].status == "info"   # no delay_margin requirement
