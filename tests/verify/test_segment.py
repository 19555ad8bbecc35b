"""Axis segments (verify.segment): the states of a segment on one axis enter the certified set for
the TRUE closed loop (planar.rhs under cascade.control, not the expression the proof integrates),
the re-check rejects wrong claims, the union's extent reaches the JSON record and the probes, and
hostile certificate files get a clear error."""

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from slung_ctrl import config, references
from slung_ctrl.control import cascade
from slung_ctrl.models import planar
from slung_ctrl.params import Region
from slung_ctrl.verify import checks, montecarlo, roa, segment, shell

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
REGION = Region(load_position=0.1, load_velocity=0.1, load_angle=0.1, quad_angle=0.1)
TARGET_FACTOR = 0.07        # of the 0.1 box: a level the shell search reaches in a few seconds
LADDER = (1.1,)             # the segment: 1.1 x the set's load-angle extent (a few seconds)


@pytest.fixture(scope="module")
def cfg():
    return config.load(EXAMPLES / "fail-mass-error.yaml")


@pytest.fixture(scope="module")
def lim(cfg):
    return dict(split=cfg.split, thrust_max=cfg.thrust_max, thrust_min=cfg.thrust_min, moment_max=cfg.moment_max)


@pytest.fixture(scope="module")
def ldi(cfg):
    return roa.certify_hover(cfg.vehicle, cfg.gains, REGION, cfg.requirements.decay_rate, split=cfg.split,
                             thrust_max=cfg.thrust_max)


@pytest.fixture(scope="module")
def cert(cfg, ldi):
    vmax = shell.vertex_level(ldi.P, roa.region_vertices(REGION))
    return shell.certify_shell(ldi.P, TARGET_FACTOR ** 2 * vmax, ldi.rate, cfg.vehicle, cfg.gains, split=cfg.split,
                               thrust_max=cfg.thrust_max, inner=1.0, inner_tau=ldi.tau, inner_box=ldi.box_halfwidths,
                               budget=60.0)


@pytest.fixture(scope="module")
def seg(cert, cfg, lim):
    segs = segment.certify_segments(cert, (2,), cfg.vehicle, cfg.gains, ladder=LADDER, **lim)
    assert len(segs) == 1 and segs[0].certified
    return segs[0]


def _true_rhs(cfg):
    ff = cascade.nominal(references.hover(), np.array([0.0]), cfg.vehicle).take(0)

    def f(X):
        u, _ = cascade.control(X, ff, cfg.gains, cfg.vehicle, split=cfg.split)
        return planar.rhs(X, u, cfg.vehicle), planar.tension(X, u, cfg.vehicle)
    return f


def test_segment_states_enter_the_set_for_the_true_loop(seg, cert, cfg, rng):
    """4,000 states of the segment (half in its outer 5 %), the true loop by RK4 to the proof's
    entry time: every one is inside the certified set then, with the cable taut all the way."""
    assert seg.extent == pytest.approx(LADDER[0] * cert.axis_extent()[2])
    n = 4000
    mag = np.concatenate([rng.uniform(seg.start, seg.extent, n // 2),
                          rng.uniform(0.95 * seg.extent, seg.extent, n // 2)])
    E = np.zeros((n, 8))
    E[:, 2] = mag * rng.choice([-1.0, 1.0], n)
    f = _true_rhs(cfg)
    dt = 1e-4
    for _ in range(int(math.ceil(seg.margins["entry_time"] / dt))):
        k1, t1 = f(E)
        assert np.all(t1 > 0.0)
        k2, _ = f(E + 0.5 * dt * k1)
        k3, _ = f(E + 0.5 * dt * k2)
        k4, _ = f(E + dt * k3)
        E = E + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    V = np.einsum("ki,ij,kj->k", E, cert.P, E) / cert.level
    assert V.max() < 1.0
    # and a state beyond the segment is not in the set at once: the claim says something
    e = np.zeros(8)
    e[2] = seg.extent
    assert e @ cert.P @ e > cert.level


def test_segment_recheck_and_wrong_claims(seg, cert, cfg, lim):
    assert seg.recheck(cert.P, cert.level, cfg.vehicle, cfg.gains, **lim)["ok"]
    # tube radii below the pieces' own initial error (so below what the bounds need), a longer
    # segment with the same pieces and tube, a set that is not the one the pieces enter (level
    # 30 % lower): all rejected
    eps0 = (seg.extent - seg.start) / (2 * seg.pieces) * np.linalg.norm(np.linalg.cholesky(cert.P / cert.level)[2])
    tiny = dataclasses.replace(seg, tube=np.full_like(seg.tube, 0.5 * eps0))
    rec = tiny.recheck(cert.P, cert.level, cfg.vehicle, cfg.gains, **lim)
    assert not rec["ok"] and "tube" in rec["why"]
    assert not dataclasses.replace(seg, extent=1.5 * seg.extent).recheck(cert.P, cert.level, cfg.vehicle, cfg.gains,
                                                                         **lim)["ok"]
    rec = seg.recheck(cert.P, 0.7 * cert.level, cfg.vehicle, cfg.gains, **lim)
    assert not rec["ok"] and rec["why"]
    # a segment whose start is outside the set
    assert not dataclasses.replace(seg, start=1.05 * cert.axis_extent()[2]).recheck(
        cert.P, cert.level, cfg.vehicle, cfg.gains, **lim)["ok"]


def test_union_reaches_the_certificate_json_recheck_and_probes(seg, cert, ldi, cfg, lim):
    c = dataclasses.replace(cert, axis_sets=(seg,))
    ext = c.union_axis_extent()
    assert ext[2] == seg.extent > cert.axis_extent()[2] and np.array_equal(np.delete(ext, 2),
                                                                           np.delete(cert.axis_extent(), 2))
    back = shell.ShellCertificate.from_dict(json.loads(json.dumps(c.to_dict())))
    assert len(back.axis_sets) == 1 and np.array_equal(back.axis_sets[0].tube, seg.tube)
    chk = shell.recheck(back, cfg.vehicle, cfg.gains, **lim)
    assert chk["ok"], chk["why"]
    assert chk["segment_boxes"] > 0
    bad = dataclasses.replace(back, axis_sets=(dataclasses.replace(seg, extent=1.5 * seg.extent),))
    chk = shell.recheck(bad, cfg.vehicle, cfg.gains, **lim)
    assert not chk["ok"] and "axis segment" in chk["why"]
    assert shell.region_fields(cert, REGION)["axis_sets"] is None
    f = shell.region_fields(back, REGION)
    assert f["union_axis_extent"]["e_L"] == seg.extent and f["axis_sets"][0]["axis"] == "e_L"
    assert f["axis_extent"]["e_L"] == cert.axis_extent()[2] and shell.region_fields(cert, REGION)["union_axis_extent"] is None
    assert f["axis_sets"][0]["set_extent"] == cert.axis_extent()[2]
    # the gate's region record (RegionResult) carries the union and the segments
    region = checks.ShellRegion(shell=back, ldi=ldi, region_factor=1.0, recheck={"ok": True}, detail="shell")
    assert region.axis_extent()[2] == seg.extent
    from slung_ctrl.verify.results import RegionResult

    _, rec = checks.roa_checks_from(region, cfg.requirements)
    res = RegionResult.from_mapping(rec)
    assert res.union_axis_extent["e_L"] == seg.extent and res.axis_sets[0]["extent"] == seg.extent
    assert res.axis_extent["e_L"] == cert.axis_extent()[2]   # the set's own: its points have V <= level
    # the probes' rays start from the union's extent
    job = montecarlo._probe_job(region, None, 1.0, 1e-3, 1, (1.25,))
    rays = job.rays.reshape(8, len(montecarlo.RAY_MULTIPLES), 2, 8)
    assert rays[2, 0, 0, 2] == seg.extent and rays[0, 0, 0, 0] == cert.axis_extent()[0]


def test_hostile_axis_sets_get_a_clear_error(seg, cert):
    d = dataclasses.replace(cert, axis_sets=(seg,)).to_dict()
    too_many = dict(d, axis_sets=[d["axis_sets"][0]] * (segment.SEGMENT_MAX + 1))
    with pytest.raises(ValueError, match="at most"):
        shell.ShellCertificate.from_dict(too_many)
    for key, value, match in (("axis", 9, "axis"), ("pieces", 10 ** 6, "pieces"), ("kind", "ellipsoid", "segment"),
                              ("tube", [1.0, float("nan")], "tube"), ("extent", -1.0, "range"),
                              ("step", 1e-12, "range")):
        bad = dict(d, axis_sets=[dict(d["axis_sets"][0], **{key: value})])
        with pytest.raises(ValueError, match=match):
            shell.ShellCertificate.from_dict(bad)
    costly = dict(d["axis_sets"][0], pieces=399, tube=[0.02] * 3000)      # 2.4 million boxes to re-check
    with pytest.raises(ValueError, match="boxes"):
        shell.ShellCertificate.from_dict(dict(d, axis_sets=[costly]))
    with pytest.raises(ValueError, match="axis_sets"):
        shell.ShellCertificate.from_dict(dict(d, axis_sets="segment"))
    # segments on a nested inner proof are refused (the union is the outer proof's)
    with pytest.raises(ValueError, match="outer proof"):
        shell.ShellCertificate.from_dict(dict(d, axis_sets=[], inner_cert=d))


def test_no_work_no_segment(cert, cfg, lim):
    w = shell.Work(cells=0, deadline=math.inf)
    assert segment.certify_segments(cert, (2,), cfg.vehicle, cfg.gains, work=w, ladder=LADDER, **lim) == ()
    # a budget smaller than one pass proves nothing, and the work spent stays within it
    w = shell.Work(cells=3 * 1000, deadline=math.inf)
    assert segment.certify_segments(cert, (2,), cfg.vehicle, cfg.gains, work=w, ladder=LADDER, **lim) == ()
    assert w.used <= w.cells
