"""The gate's region evidence in full mode (issue 11): the LDI certificate first; when its set
misses ``requirements.region`` the shell certificate grows it, and it counts only when its
proof contains the region and passes the independent re-check. Out of budget the LDI result
stands (never inconclusive, never a pass beyond what was proved). The Monte-Carlo check and the
report sample the set actually certified, {e^T P e <= level}."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from slung_ctrl import cli, config
from slung_ctrl.params import Region
from slung_ctrl.verify import checks, roa, shell
from slung_ctrl.verify.closed_loop import HOVER
from slung_ctrl.verify.montecarlo import sample_ellipsoid

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
# beyond the LDI's set (2.1 mm for these gains), a level the shell reaches in a few seconds
SHELL_REGION = Region(load_position=0.004, load_velocity=0.004, load_angle=0.004, quad_angle=0.004)
BUDGET = 60.0       # [s] generous: the search stops once the target (1.01 x the region) is proved


@pytest.fixture(scope="module")
def setup():
    cfg = config.load(EXAMPLES / "fail-mass-error.yaml")
    cfg = dataclasses.replace(cfg, requirements=dataclasses.replace(cfg.requirements, region=SHELL_REGION))
    loop = checks.build_closed_loop(cfg)
    ldi = checks.certify(loop, SHELL_REGION, cfg.requirements.decay_rate)
    return cfg, loop, ldi


@pytest.fixture(scope="module")
def grown(setup):
    cfg, loop, ldi = setup
    return checks.shell_region(loop, ldi, cfg.requirements, HOVER, BUDGET)


def by_id(chks):
    return {c.id: c for c in chks}


def test_ldi_misses_the_region_so_the_shell_applies(setup):
    cfg, loop, ldi = setup
    assert ldi.certified and ldi.region_factor < 1.0
    assert checks.shell_applies(cfg, loop, ldi)


def test_shell_proof_that_contains_the_region_passes_as_method_shell(setup, grown):
    cfg, loop, ldi = setup
    cert, attempt = grown
    assert isinstance(cert, checks.ShellRegion) and cert.certified
    assert attempt["recheck"]["ok"] and attempt["recheck"]["cells"] == cert.shell.cells["proved"]
    chks, region = checks.roa_checks_from(cert, cfg.requirements, shell_attempt=attempt)
    c = by_id(chks)
    assert c["roa.certificate"].status == "pass" and c["roa.contains_region"].status == "pass"
    assert c["roa.contains_region"].value > 1.0
    assert region["method"] == "shell" and region["contains_required"]
    # the record's set {e^T P e <= level} is the shell's, beyond the LDI's level 1
    P, level = np.asarray(region["P"]), region["level"]
    assert level > region["inner_level"] == 1.0
    np.testing.assert_array_equal(P, cert.shell.P)
    for k in ("proved", "split", "undecided"):
        assert isinstance(region["cells"][k], int)
    assert region["cells"]["proved"] > 0 and region["proof_time"] > 0
    t = np.sqrt(level / np.max(np.einsum("ki,ij,kj->k", roa.region_vertices(SHELL_REGION), P,
                                          roa.region_vertices(SHELL_REGION))))
    assert region["region_factor"] == pytest.approx(t, rel=1e-9)


def test_monte_carlo_samples_the_certified_shell_set(grown, rng):
    """The certificate handed to the Monte-Carlo check has P / level: its unit sublevel set is
    exactly the shell's {e^T P e <= level}, and its boundary is the shell's boundary."""
    cert, _ = grown
    E = sample_ellipsoid(cert.P, 2000, rng, boundary=True)
    V = np.einsum("ki,ij,kj->k", E, cert.shell.P, E)
    np.testing.assert_allclose(V, cert.shell.level, rtol=1e-6)
    # the axis extents (the probes' rays) are the certified region's: the set's, or an axis
    # segment's where one reaches further (verify.segment)
    np.testing.assert_allclose(cert.axis_extent(), cert.shell.union_axis_extent(), rtol=1e-12)
    assert np.all(cert.axis_extent() >= cert.shell.axis_extent())
    assert cert.rate == cert.shell.rate


def test_out_of_budget_keeps_the_ldi_result_with_a_detail(setup):
    """Budget 0: nothing beyond the LDI's set is proved; the LDI's verdict stands (fail, not
    inconclusive) and the detail says how far the shell got."""
    cfg, loop, ldi = setup
    cert, attempt = checks.shell_region(loop, ldi, cfg.requirements, HOVER, 0.0)
    assert cert is ldi
    chks, region = checks.roa_checks_from(cert, cfg.requirements, shell_attempt=attempt)
    c = by_id(chks)
    assert c["roa.certificate"].status == "pass"
    assert c["roa.contains_region"].status == "fail"
    assert "shell proof" in c["roa.contains_region"].detail
    assert region["method"] == "ldi" and region["level"] == 1.0 and region["shell_attempt"]["budget"] == 0.0


def test_failed_recheck_is_not_counted(setup, grown, monkeypatch):
    """A proof whose re-check fails leaves the LDI result, and the detail says so."""
    cfg, loop, ldi = setup
    monkeypatch.setattr(shell, "recheck", lambda *a, **k: {"ok": False, "why": "forced by the test"})
    cert, attempt = checks.shell_region(loop, ldi, cfg.requirements, HOVER, BUDGET)
    assert cert is ldi
    chks, _ = checks.roa_checks_from(cert, cfg.requirements, shell_attempt=attempt)
    c = by_id(chks)["roa.contains_region"]
    assert c.status == "fail" and "FAILED its re-check" in c.detail


def test_quick_mode_and_a_covering_ldi_do_not_run_the_shell(setup):
    cfg, loop, ldi = setup
    covered = dataclasses.replace(ldi, region_factor=1.5)
    assert not checks.shell_applies(cfg, loop, covered)
    assert not checks.shell_applies(cfg, loop, dataclasses.replace(ldi, status="not_certified"))


def test_cli_roa_budget_is_passed_through_and_validated(tmp_path, monkeypatch, capsys):
    g = EXAMPLES / "fail-mass-error.yaml"
    seen = {}

    monkeypatch.setattr(cli, "_verify", lambda c, *, quick, seed, progress, **o: (seen.update(o), _pass(c))[1])
    assert cli.main([str(g), "--roa-budget", "7.5", "--no-progress"]) == 0
    assert seen == {"roa_budget": 7.5}
    seen.clear()
    assert cli.main([str(g), "--no-progress"]) == 0
    assert seen == {}
    for bad in ("-1", "nan", "inf", "abc"):
        assert cli.main([str(g), "--roa-budget", bad]) == 2
    assert "--roa-budget" in capsys.readouterr().err


def _pass(cfg):
    from slung_ctrl.verify.results import CheckResult, VerifyReport

    chk = CheckResult(id="roa.certificate", status="pass", value=1.0, threshold=1.0, margin=0.0, unit="", detail="",
                      required=True)
    return VerifyReport(name=cfg.name, source=cfg.source, sha256=cfg.sha256, verdict="pass", checks=(chk,))


def test_given_proof_is_rechecked_instead_of_searching(setup, grown):
    cfg, loop, ldi = setup
    cert, _ = grown
    given = {"gains_sha256": cfg.sha256, "proof": json.dumps(cert.shell.to_dict())}
    out, attempt = checks.shell_region(loop, ldi, cfg.requirements, HOVER, BUDGET, given=given, given_only=True,
                                       sha256=cfg.sha256)
    assert isinstance(out, checks.ShellRegion) and attempt["given"] == "ok" and attempt["search_time"] == 0.0
    assert out.shell.level == cert.shell.level
    assert checks._given_check(out, attempt, False, True).status == "pass"


def test_given_proof_for_other_gains_or_a_wrong_level_is_reported(setup, grown):
    """A proof for another gains file, or one whose claimed level is raised, does not count;
    with --certificate-only the gate fails (no search), otherwise the search runs again."""
    cfg, loop, ldi = setup
    cert, _ = grown
    d = cert.shell.to_dict()
    other = {"gains_sha256": "0" * 64, "proof": d}
    out, attempt = checks.shell_region(loop, ldi, cfg.requirements, HOVER, BUDGET, given=other, given_only=True,
                                       sha256=cfg.sha256)
    assert out is ldi and "another gains file" in attempt["given"]
    c = checks._given_check(out, attempt, False, True)
    assert c.status == "fail" and c.required
    raised = {"gains_sha256": cfg.sha256, "proof": dict(d, level=1.5 * d["level"])}
    out, attempt = checks.shell_region(loop, ldi, cfg.requirements, HOVER, BUDGET, given=raised, given_only=True,
                                       sha256=cfg.sha256)
    assert out is ldi and "FAILED its re-check" in attempt["given"]
    out, attempt = checks.shell_region(loop, ldi, cfg.requirements, HOVER, BUDGET, given=raised, sha256=cfg.sha256)
    assert isinstance(out, checks.ShellRegion) and attempt["given"].endswith("searched again")
    assert checks._given_check(out, attempt, False, False).status == "info"


def test_cli_certificate_options(tmp_path, monkeypatch, capsys):
    g = EXAMPLES / "fail-mass-error.yaml"
    seen = {}
    monkeypatch.setattr(cli, "_verify", lambda c, *, quick, seed, progress, **o: (seen.update(o), _pass(c))[1])
    assert cli.main([str(g), "--certificate-only", "--no-progress"]) == 2
    bad = tmp_path / "p.json"
    bad.write_text("{not json")
    assert cli.main([str(g), "--certificate", str(bad), "--no-progress"]) == 2
    assert cli.main([str(g), "--certificate", str(tmp_path / "missing.json"), "--no-progress"]) == 2
    assert cli.main([str(g), str(g), "--certificate-out", str(tmp_path / "o.json"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "--certificate-only needs" in err and "not a JSON proof" in err and "cannot read" in err
    good = tmp_path / "good.json"
    good.write_text('{"gains_sha256": "x", "proof": {}}')
    assert cli.main([str(g), "--certificate", str(good), "--certificate-only", "--no-progress"]) == 0
    assert seen["certificate"] == {"gains_sha256": "x", "proof": {}} and seen["certificate_only"] is True
    out = tmp_path / "proof.json"
    assert cli.main([str(g), "--certificate-out", str(out), "--no-progress"]) == 0
    assert not out.exists() and "not written" in capsys.readouterr().err


def test_report_figures_use_the_certified_level():
    """The report's region slices test decay on {e^T P e <= level}: P / level for a shell region."""
    from types import SimpleNamespace

    from slung_ctrl.report import figures

    from slung_ctrl.verify.results import RegionResult

    P = np.diag(np.arange(1.0, 9.0))

    def region(level, method):
        return RegionResult(status="certified", certified=True, required={}, box={}, contains_required=True,
                            region_factor=1.0, rate=0.05, detail="", P=P.tolist(), level=level, method=method)

    rep = SimpleNamespace(region=region(4.0, "shell"), settings=None)
    Pf, rate, form = figures.decay_test_form(rep, None, {})
    assert form == "certificate" and rate == 0.05
    np.testing.assert_allclose(Pf, P / 4.0)
    rep = SimpleNamespace(region=region(1.0, "ldi"), settings=None)
    np.testing.assert_allclose(figures.decay_test_form(rep, None, {})[0], P)     # LDI: level 1


@pytest.mark.slow
def test_full_run_with_a_shell_region_writes_and_rechecks_its_proof(tmp_path):
    """End to end (about 90 s): the old certified gains (fail-mass-error.yaml) asked for 2 cm / 20 mrad, beyond
    the LDI's 3.8 mm: full mode passes with region.method "shell" (search measured 37 s of 180 s,
    re-check 4 s), writes the proof, and --certificate-only re-checks it without searching."""

    text = (EXAMPLES / "fail-mass-error.yaml").read_text()
    for k in ("load_position: 0.001", "load_velocity: 0.001", "load_angle: 0.001", "quad_angle: 0.001"):
        assert k in text
        text = text.replace(k, k.replace("0.001", "0.02 "))
    # the offset gate of issue 12 fails these gains (4.4 m): loosened so that the region decides
    text = text.replace("requirements:\n", "requirements:\n  mass_error: {load_fraction: 0.1, max_offset: 10.0}\n", 1)
    g = tmp_path / "g.yaml"
    g.write_text(text)
    proof, js = tmp_path / "proof.json", tmp_path / "r.json"
    assert cli.main([str(g), "--no-progress", "--json", str(js), "--certificate-out", str(proof)]) == 0
    region = json.loads(js.read_text())["region"]
    assert region["method"] == "shell" and region["level"] > 1.0 and region["region_factor"] > 1.0
    written = json.loads(proof.read_text())
    assert json.loads(written["proof"])["level"] == pytest.approx(region["level"], rel=1e-11)  # JSON: 12 digits
    # the report's copy is the same exact proof (JSON text, not rounded to the report's 12 digits)
    assert json.loads(js.read_text())["certificates"]["roa"]["proof"] == written
    assert cli.main([str(g), "--no-progress", "--json", str(js), "--certificate", str(proof),
                     "--certificate-only"]) == 0
    doc = json.loads(js.read_text())
    assert {c["id"]: c["status"] for c in doc["checks"]}["roa.given_proof"] == "pass"
    assert "no search" in doc["region"]["detail"]
