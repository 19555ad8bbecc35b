"""``slung-verify``: usage, bad input, terminal table, JSON, JUnit, atomic files, exit codes.

Formatting tests build VerifyReport records by hand (the CLI reads nothing else); the
pipeline is replaced through ``cli._verify`` only where the test is about plumbing (which
file gets verified, how exit codes combine). End-to-end tests run the real pipeline with
``--quick`` on ``examples/*.yaml`` and check the verdict each example declares in its
first line ``# expect: pass|fail|inconclusive``.
"""

from __future__ import annotations

import io
import json
import math
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from slung_ctrl import __version__, cli
from slung_ctrl import io as slung_io
from slung_ctrl.verify import output
from slung_ctrl.verify.results import (EXIT_CODES, CheckResult, LinearResult, MonteCarloResult, RegionResult, RunSettings,
                                      VerifyReport, verdict_of)

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.yaml"))
MAX_WIDTH = 110           # terminal table width promised in the README
JSON_REL = 1e-12          # JSON floats carry 12 significant digits

BASE_YAML = """\
name: {name}
vehicle:
  quad_mass: 0.5
  load_mass: 0.09
  cable_length: 1.0
  quad_inertia: 0.0023
  thrust_max: 15.0
gains:
  quad_attitude: {{kp: 900.0, kd: 60.0}}
  load_attitude: {{kp: 5.5, kd: 1.25}}
  load_position: {{kp: 0.36, kd: 0.33}}
"""


# --------------------------------------------------------------------------- helpers

def check(id, status, value=1.0, threshold=0.0, margin=1.0, unit="", detail="", required=True):
    return CheckResult(id=id, status=status, value=value, threshold=threshold, margin=margin, unit=unit,
                       detail=detail, required=required)


def make_report(name="demo", checks=None, *, certified=True, mc_failures=0, timings=None, source=None):
    checks = tuple(checks if checks is not None else [
        check("linear.hover.quad_attitude.phase_margin", "pass", 76.34541525402449, 45.0, 0.6965647834227664,
              "deg", "phase margin at crossover 61.75 rad/s; margin: relative"),
        check("linear.hover.separation.load_attitude_over_load_position", "fail", 0.9569628065276449, 3.0,
              -0.6810123978241184, "", "closed-loop bandwidth ratio load_attitude/load_position; " * 4),
        check("linear.hover.quad_attitude.gain_margin", "pass", math.inf, 6.0, math.inf, "dB"),
        check("prop3.eq40", "info", 15.0, math.nan, math.nan, "N/rad", "(40) is false as printed", required=False),
        check("prop2.eq33", "fail", 4.749513630625315, 1.1224489795918366, -3.231384870920736, "1/s",
              "(33) as printed", required=False),
        check("roa.certificate", "inconclusive", 0.0, 1.0, -1.0, "", "LMI solver failed on every box"),
        check("mc.inside", "pass", 0.0, 0.0, -0.0, "runs", "200 runs"),
    ])
    reg = {"load_position": 0.1, "load_velocity": 0.1, "load_angle": 0.1, "quad_angle": 0.1}
    region = RegionResult(status="certified" if certified else "not_certified", certified=certified, required=reg,
                          box={k: (0.123456 if certified else 0.0) for k in reg}, contains_required=certified,
                          region_factor=1.23456 if certified else 0.0, rate=0.05, detail="")
    mc = MonteCarloResult(inside={"samples": 200, "failures": mc_failures,
                                  "failure_kinds": {"rate": mc_failures, "slack": 0, "diverged": 0}})
    linear = LinearResult(points={}, separation={"x": 0.1 + 0.2}, timing=None, closed_loop_eigenvalues=[])
    settings = RunSettings(seed=0, quick=True, mc_samples=200, kernel=None, roa_budget=None,
                           requirements={"neg_zero": -0.0}, reference={}, controller={}, constants={})
    return VerifyReport(name=name, source=source or f"{name}.yaml", sha256="ab" * 32, verdict=verdict_of(checks),
                        checks=checks, region=region, monte_carlo=mc, linear=linear,
                        certificates={}, settings=settings,
                        timings=timings if timings is not None else {"linear": 1.25, "roa": 2.5},
                        versions={"slung-ctrl": __version__})


def report_with_verdict(name, verdict):
    status = {"pass": "pass", "fail": "fail", "inconclusive": "inconclusive"}[verdict]
    return make_report(name, [check("roa.certificate", status), check("prop1.W_Q_pd", "pass")])


def write_gains(folder: Path, stem: str, text: str | None = None, suffix=".yaml") -> Path:
    p = folder / f"{stem}{suffix}"
    p.write_text(text if text is not None else BASE_YAML.format(name=stem))
    return p


@pytest.fixture
def fake_pipeline(monkeypatch):
    """Replace the pipeline: the verdict of each gain set is looked up by its name."""
    verdicts: dict[str, str] = {}
    calls: list[str] = []

    def fake(config, *, quick, seed, progress):
        calls.append(config.name)
        return report_with_verdict(config.name, verdicts.get(config.name, "pass"))

    monkeypatch.setattr(cli, "_verify", fake)
    return verdicts, calls


@pytest.fixture
def no_pipeline(monkeypatch):
    def fail(*a, **k):
        raise AssertionError("the pipeline must not run for bad input or usage errors")
    monkeypatch.setattr(cli, "_verify", fail)


def one_stderr_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, f"expected exactly one line on stderr, got {lines!r}"
    assert "Traceback" not in err
    return lines[0]


# --------------------------------------------------------------------------- usage

def test_help_exits_zero_with_usage(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: slung-verify")
    for flag in ("--json", "--junit", "--report", "--quick", "--seed", "--timings", "--no-progress", "exit codes"):
        assert flag in out


def test_version_exits_zero(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out == f"slung-verify {__version__}\n"


def test_console_script_points_at_main():
    eps = {ep.name: ep.value for ep in metadata.entry_points(group="console_scripts")}
    assert eps.get("slung-verify") == "slung_ctrl.cli:main"


@pytest.mark.parametrize("argv", [["x.yaml", "--frobnicate"], [], ["x.yaml", "--seed", "-1"],
                                  ["x.yaml", "--seed", "abc"]])
def test_usage_errors_exit_two(argv, capsys, no_pipeline):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "usage: slung-verify" in err and "Traceback" not in err


def test_output_under_a_file_is_usage_error(tmp_path, capsys, no_pipeline):
    g = write_gains(tmp_path, "ok")
    for opt in ("--json", "--junit", "--report"):
        target = tmp_path / "ok.yaml" / "sub" / "o.out"
        assert cli.main([str(g), opt, str(target)]) == 2
        line = one_stderr_line(capsys.readouterr().err)
        assert line.startswith(f"{target}: {opt}: '{g}' is not a folder"), line
    assert cli.main([str(g), "--report", str(g)]) == 2
    assert "--report must name a folder, got a file" in one_stderr_line(capsys.readouterr().err)
    assert sorted(os.listdir(tmp_path)) == ["ok.yaml"]


def test_missing_output_folders_are_created(tmp_path, fake_pipeline, capsys):
    g = write_gains(tmp_path, "ok")
    js, xml = tmp_path / "out" / "a" / "verdict.json", tmp_path / "out" / "b" / "junit.xml"
    assert cli.main([str(g), "--json", str(js), "--junit", str(xml)]) == 0
    assert json.loads(js.read_text())["name"] == "ok"
    assert ET.parse(xml).getroot().find("testsuite").get("name") == "ok"


def test_bad_input_creates_no_output_folder(tmp_path, capsys):
    bad = write_gains(tmp_path, "bad", "gains: {}\n")
    assert cli.main([str(bad), "--json", str(tmp_path / "out" / "v.json"), "--junit", str(tmp_path / "o2" / "j.xml")]) == 2
    assert sorted(os.listdir(tmp_path)) == ["bad.yaml"]


def test_shared_names_get_distinct_folders_and_suites(tmp_path, fake_pipeline, monkeypatch, capsys):
    """Two files (and a third differing only in case) named alike: report folders <name>,
    <name>-2, <name>-3 in input order, and unique JUnit suite names; the JSON keeps the names."""
    import slung_ctrl.report as rep

    for stem, name in (("a", "same"), ("b", "same"), ("c", "Same"), ("d", "same-2")):
        write_gains(tmp_path, stem, BASE_YAML.format(name=name))
    seen = []
    monkeypatch.setattr(rep, "write_report", lambda r, d, *, config: seen.append((r.name, Path(d).name)))
    xml, js = tmp_path / "j.xml", tmp_path / "v.json"
    files = [str(tmp_path / f"{s}.yaml") for s in "abcd"]
    assert cli.main(files + ["--report", str(tmp_path / "rep"), "--junit", str(xml), "--json", str(js)]) == 0
    assert seen == [("same", "same"), ("same", "same-2"), ("Same", "Same-3"), ("same-2", "same-2-2")]
    suites = [s.get("name") for s in ET.parse(xml).getroot().findall("testsuite")]
    assert suites == ["same", "same-2", "Same-3", "same-2-2"]
    assert [r["name"] for r in json.loads(js.read_text())["reports"]] == ["same", "same", "Same", "same-2"]
    assert cli.report_folders([report_with_verdict("x", "pass")] * 3) == ["x", "x-2", "x-3"]


def test_report_option(tmp_path, capsys, monkeypatch):
    g = write_gains(tmp_path, "ok")
    out = tmp_path / "reports"
    import importlib.util
    if importlib.util.find_spec("slung_ctrl.report") is None:
        monkeypatch.setattr(cli, "_verify", lambda *a, **k: pytest.fail("must not verify"))
        assert cli.main([str(g), "--report", str(out), "--json", str(tmp_path / "o.json")]) == 2
        line = one_stderr_line(capsys.readouterr().err)
        assert "not available yet" in line
        assert sorted(os.listdir(tmp_path)) == ["ok.yaml"]     # no half-written files
    else:  # once reports exist: the CLI hands each report to write_report
        import slung_ctrl.report as rep
        seen = []
        monkeypatch.setattr(rep, "write_report", lambda r, d, *, config: seen.append((r.name, Path(d), config.source)))
        monkeypatch.setattr(cli, "_verify", lambda c, **k: report_with_verdict(c.name, "pass"))
        assert cli.main([str(g), "--report", str(out)]) == 0
        assert seen == [("ok", out, str(g))]      # with the config it verified: the YAML is not reloaded


# --------------------------------------------------------------------------- bad input

BAD_INPUTS = {
    "missing": (None, "FileNotFoundError"),
    "malformed": ("vehicle: [1, 2\ngains: {", "not valid YAML"),
    "unknown_key": (BASE_YAML.format(name="u").replace("load_mass:", "load_mas:"), "vehicle.load_mas"),
    "nan_mass": (BASE_YAML.format(name="n").replace("quad_mass: 0.5", "quad_mass: .nan"), "vehicle.quad_mass"),
    "gain_fast": (BASE_YAML.format(name="f").replace("kd: 1.25", "kd: fast"), "gains.load_attitude.kd"),
    "not_utf8": (b"\xff\xfe\x00name: x".decode("latin-1"), "not UTF-8 text"),
}


@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_input_one_line_exit_two(case, tmp_path, capsys, no_pipeline):
    text, needle = BAD_INPUTS[case]
    path = tmp_path / f"{case}.yaml"
    if text is not None:
        path.write_bytes(text.encode("latin-1") if case == "not_utf8" else text.encode())
    assert cli.main([str(path), "--json", str(tmp_path / "o.json"), "--junit", str(tmp_path / "o.xml")]) == 2
    cap = capsys.readouterr()
    line = one_stderr_line(cap.err)
    assert line.startswith(str(path)), line
    assert needle in line
    assert cap.out == ""
    assert not (tmp_path / "o.json").exists() and not (tmp_path / "o.xml").exists()


def test_bad_input_line_names_file_line_and_value(tmp_path, capsys, no_pipeline):
    path = write_gains(tmp_path, "f", BASE_YAML.format(name="f").replace("kd: 1.25", "kd: fast"))
    assert cli.main([str(path)]) == 2
    line = one_stderr_line(capsys.readouterr().err)
    assert line == f"{path}:10: gains.load_attitude.kd must be a finite number, got 'fast'."


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_mutated_gain_files_never_crash(data, tmp_path, capsys, fake_pipeline):
    """Any edit of a valid file either verifies (exit 0 here) or gives one line, exit 2."""
    text = BASE_YAML.format(name="m")
    i = data.draw(st.integers(0, len(text)), label="position")
    n = data.draw(st.integers(0, 12), label="deleted")
    pieces = st.sampled_from(list(":{}[]-,.#'\" \n\tabekx019") + [".nan", ".inf", "1e999", "null", "&a", "*a"])
    ins = "".join(data.draw(st.lists(pieces, max_size=6), label="inserted"))
    path = tmp_path / "m.yaml"
    path.write_text(text[:i] + ins + text[i + n:])
    code = cli.main([str(path)])
    err = capsys.readouterr().err
    assert code in (0, 2), err
    if code == 2:
        assert one_stderr_line(err).startswith(str(path))
    else:
        assert err == ""


@pytest.mark.parametrize("kind", ["empty", "only_other_files"])
def test_empty_folder_exit_two(kind, tmp_path, capsys, no_pipeline):
    d = tmp_path / "gains"
    d.mkdir()
    if kind == "only_other_files":
        (d / "notes.txt").write_text("x")
        write_gains(d, ".hidden")
    assert cli.main([str(d)]) == 2
    line = one_stderr_line(capsys.readouterr().err)
    assert line.startswith(str(d)) and "no *.yaml" in line


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root reads every folder")
def test_unreadable_folder_exit_two(tmp_path, capsys, no_pipeline):
    d = tmp_path / "locked"
    d.mkdir()
    write_gains(d, "a")
    d.chmod(0)
    try:
        assert cli.main([str(d)]) == 2
        line = one_stderr_line(capsys.readouterr().err)
        assert line.startswith(str(d)) and "PermissionError" in line
    finally:
        d.chmod(0o755)


def test_bad_input_in_a_real_process_has_no_traceback(tmp_path):
    path = write_gains(tmp_path, "n", BASE_YAML.format(name="n").replace("quad_mass: 0.5", "quad_mass: .nan"))
    proc = subprocess.run([sys.executable, "-m", "slung_ctrl.cli", str(path)], capture_output=True, text=True,
                          timeout=60, env={**os.environ, "SLUNG_DEBUG": ""})
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert one_stderr_line(proc.stderr).startswith(f"{path}:3: vehicle.quad_mass")


def test_internal_error_one_line_exit_three(tmp_path, capsys, monkeypatch):
    g = write_gains(tmp_path, "ok")

    def boom(*a, **k):
        raise RuntimeError("solver exploded\nsecond line")
    monkeypatch.setattr(cli, "_verify", boom)
    monkeypatch.delenv("SLUNG_DEBUG", raising=False)
    assert cli.main([str(g), "--json", str(tmp_path / "o.json")]) == 3
    line = one_stderr_line(capsys.readouterr().err)
    assert line == f"internal error: {g}: RuntimeError: solver exploded second line"
    assert not (tmp_path / "o.json").exists()
    monkeypatch.setenv("SLUNG_DEBUG", "1")
    assert cli.main([str(g)]) == 3
    err = capsys.readouterr().err
    assert "Traceback" in err and err.rstrip().splitlines()[-1].startswith("internal error:")


# --------------------------------------------------------------------------- terminal table

def test_fmt_num_four_significant_digits_and_non_finite():
    cases = {28.74181120873996: "28.74", 80022.73927481752: "8.002e+04", 1.0099942079039902e-07: "1.01e-07",
             -0.3612930842502231: "-0.3613", 0.0: "0", -0.0: "0", 60.0: "60",
             math.inf: "inf", -math.inf: "-inf", math.nan: "nan"}
    for x, s in cases.items():
        assert output.fmt_num(x) == s, x
    assert output.fmt_num(None) == "nan"
    # 4 significant digits: the printed number is within half a unit in the 4th digit
    for x in (1.0 / 3.0, 12345.678, 9.99949e-3):
        assert abs(float(output.fmt_num(x)) - x) <= 5e-4 * abs(x)


def test_table_lists_every_check_failing_required_first(capsys):
    r = make_report()
    text = output.format_report(r)
    lines = text.splitlines()
    assert all(len(ln) <= MAX_WIDTH for ln in lines), max(lines, key=len)
    pos = {c.id: next(i for i, ln in enumerate(lines) if c.id in ln.split()) for c in r.checks}
    failing = ["linear.hover.separation.load_attitude_over_load_position", "roa.certificate"]
    others = [c.id for c in r.checks if c.id not in failing]
    assert pos[failing[0]] < pos[failing[1]] < min(pos[i] for i in others)   # fail before inconclusive
    # the failing checks' details follow them; passing checks carry none
    assert "LMI solver failed on every box" in lines[pos["roa.certificate"] + 1]
    assert "phase margin at crossover" not in text
    row = lines[pos["linear.hover.quad_attitude.phase_margin"]].split()
    # the headroom column is absolute, in the unit: 76.35 - 45 = 31.35 deg (the margin 0.6966 is relative)
    assert row == ["*", "linear.hover.quad_attitude.phase_margin", "pass", "76.35", "45", "31.35", "deg"]
    assert lines[pos["prop3.eq40"]].split() == ["prop3.eq40", "info", "15", "nan", "-", "N/rad"]
    assert lines[pos["linear.hover.quad_attitude.gain_margin"]].split()[3:6] == ["inf", "6", "inf"]
    assert lines[pos["prop2.eq33"]].split()[2:] == ["4.75", "1.122", "-3.627", "1/s"]   # smaller is better
    assert lines[pos["roa.certificate"]].split()[3:] == ["0", "1", "-"]               # a flag has no distance
    # the printed conditions have their own section, after the gating and the other checks
    head = next(i for i, ln in enumerate(lines) if ln.startswith("the paper's conditions as printed"))
    assert "several are wrong" in lines[head] and pos["prop2.eq33"] > head
    assert max(pos[c.id] for c in r.checks if c.required) < head
    summary = text[text.index("(* = required"):]
    assert "verdict: FAIL (exit 1)" in summary and "1 required fail, 1 inconclusive" in summary
    assert "load_position +-0.1235 m" in summary and "1.235 x required" in summary
    assert "0 failures / 200 runs" in summary


def test_table_long_id_gets_own_line():
    long_id = "linear." + "x" * 120
    text = output.format_report(make_report(checks=[check(long_id, "pass", 2.0)]))
    lines = text.splitlines()
    i = next(i for i, ln in enumerate(lines) if long_id in ln)
    assert lines[i].split() == ["*", long_id]
    assert lines[i + 1].split() == ["pass", "2", "0", "2"]
    assert all(len(ln) <= MAX_WIDTH for ln in lines if long_id not in ln)


def test_summary_uncertified_region_and_mc_failures():
    r = make_report(certified=False, mc_failures=3)
    summary = "\n".join(output.format_summary(r))
    assert "region: not certified (status not_certified)" in summary
    assert "required box load_position +-0.1 m" in summary
    assert "3 failures / 200 runs (rate 3, slack 0, diverged 0)" in summary


def test_cli_prints_table_and_timings(tmp_path, capsys, monkeypatch):
    g = write_gains(tmp_path, "ok")
    monkeypatch.setattr(cli, "_verify", lambda c, **k: make_report(c.name, timings={"linear": 1.25, "roa": 2.5}))
    assert cli.main([str(g), "--timings"]) == 1        # a required fail outranks an inconclusive
    cap = capsys.readouterr()
    assert cap.err == ""                                # not a TTY: no progress bar
    assert "verdict: FAIL (exit 1)" in cap.out
    assert re.search(r"^  linear\s+1\.25$", cap.out, re.M) and re.search(r"^  roa\s+2\.5$", cap.out, re.M)
    assert cli.main([str(g)]) == 1
    assert "timings" not in capsys.readouterr().out


# --------------------------------------------------------------------------- JSON

def test_json_fields_and_stable_bytes(tmp_path, monkeypatch):
    g = write_gains(tmp_path, "ok")
    times = iter([{"linear": 1.0}, {"linear": 7.0}, {"linear": 3.0}])
    monkeypatch.setattr(cli, "_verify", lambda c, **k: make_report(c.name, timings=next(times)))
    a, b, c = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "c.json"
    cli.main([str(g), "--json", str(a)])
    cli.main([str(g), "--json", str(b)])
    cli.main([str(g), "--json", str(c), "--timings"])
    assert a.read_bytes() == b.read_bytes()              # timings differ, bytes do not
    doc = json.loads(a.read_text())
    for key in ("schema_version", "verdict", "checks", "region", "monte_carlo", "exit_code"):
        assert key in doc
    assert "timings" not in doc
    assert doc["verdict"] == "fail" and doc["exit_code"] == 1
    for item in doc["checks"]:
        assert {"id", "status", "value", "threshold", "margin", "detail", "unit", "required"} <= set(item)
    by_id = {item["id"]: item for item in doc["checks"]}
    assert by_id["prop3.eq40"]["threshold"] is None                      # NaN -> null
    assert by_id["linear.hover.quad_attitude.gain_margin"]["value"] == "inf"
    assert math.copysign(1.0, by_id["mc.inside"]["margin"]) == 1.0       # -0.0 -> 0.0
    assert doc["linear"]["separation"]["x"] == 0.3                       # 12 significant digits
    assert doc["settings"]["requirements"]["neg_zero"] == 0.0
    text = a.read_text()
    assert text == json.dumps(json.loads(text), sort_keys=True, indent=2) + "\n"   # sorted, canonical
    full = json.loads(c.read_text())
    assert full.pop("timings") == {"linear": 3.0}
    assert full == doc                                   # timings is the only extra field


def test_stable_rounds_to_twelve_digits_only():
    x = 0.28467126535904386
    y = output.stable(x)
    assert y != x and abs(y - x) <= JSON_REL * abs(x)
    assert output.stable(x * (1 + 4e-16)) == y          # last-bit noise does not change the bytes
    assert output.stable([1, True, None, "s", (2.5,)]) == [1, True, None, "s", [2.5]]


def test_multi_json_document(tmp_path, fake_pipeline, capsys):
    verdicts, _ = fake_pipeline
    verdicts.update({"a": "pass", "b": "fail"})
    files = [write_gains(tmp_path, s) for s in ("a", "b")]
    bad = write_gains(tmp_path, "c", "vehicle: 3\n")
    out = tmp_path / "all.json"
    assert cli.main([*map(str, files), str(bad), "--json", str(out)]) == 2
    doc = json.loads(out.read_text())
    assert doc["verdict"] == "invalid" and doc["exit_code"] == 2
    assert [r["name"] for r in doc["reports"]] == ["a", "b"]
    assert [r["verdict"] for r in doc["reports"]] == ["pass", "fail"]
    assert len(doc["errors"]) == 1 and doc["errors"][0]["source"] == str(bad)
    assert doc["errors"][0]["message"].startswith(str(bad)) and doc["errors"][0]["exit_code"] == 2
    assert "overall: INVALID (exit 2) over 3 inputs: 1 pass, 1 fail, 1 invalid" in capsys.readouterr().out


# --------------------------------------------------------------------------- JUnit

def test_junit_structure_matches_statuses(tmp_path, monkeypatch):
    g1, g2 = write_gains(tmp_path, "one"), write_gains(tmp_path, "two")
    reports = {"one": make_report("one"), "two": report_with_verdict("two", "pass")}
    monkeypatch.setattr(cli, "_verify", lambda c, **k: reports[c.name])
    out = tmp_path / "junit.xml"
    assert cli.main([str(g1), str(g2), "--junit", str(out)]) == 1
    root = ET.parse(out).getroot()
    assert root.tag == "testsuites"
    suites = root.findall("testsuite")
    assert [s.get("name") for s in suites] == ["one", "two"]
    for suite, rep in zip(suites, reports.values()):
        cases = suite.findall("testcase")
        assert [c.get("name") for c in cases] == [c.id for c in rep.checks]
        assert int(suite.get("tests")) == len(rep.checks)
        n_fail = n_err = 0
        for case, chk in zip(cases, rep.checks):
            assert case.get("classname") == chk.id.split(".")[0]
            fail, err = case.find("failure"), case.find("error")
            if chk.required and chk.status == "fail":
                assert fail is not None and err is None and chk.id in fail.get("message")
                n_fail += 1
            elif chk.required and chk.status == "inconclusive":
                assert err is not None and fail is None
                n_err += 1
            else:   # passing or not required: a passing testcase that states its status
                assert fail is None and err is None
                assert f"{chk.id}: {chk.status}" in case.find("system-out").text
        assert (int(suite.get("failures")), int(suite.get("errors"))) == (n_fail, n_err)
    assert (n_fail, n_err) == (0, 0) and int(suites[0].get("failures")) == 1 and int(suites[0].get("errors")) == 1
    assert int(root.get("tests")) == sum(len(r.checks) for r in reports.values())


def test_junit_bad_input_suite_and_control_characters(tmp_path):
    rep = make_report("x\x01y", [check("a.b", "fail", detail="bell\x07 <&> ok")])
    bad = output.InputError(source="bad.yaml", message="bad.yaml:3: vehicle.quad_mass must be > 0", exit_code=2)
    out = tmp_path / "j.xml"
    output.write_junit(out, [rep, bad])
    root = ET.parse(out).getroot()           # parses: control characters were removed
    s1, s2 = root.findall("testsuite")
    assert s1.get("name") == "xy" and s1.find("testcase/failure").text == "bell <&> ok"
    case = s2.find("testcase")
    assert case.get("name") == "input.load" and case.find("error").get("message").startswith("bad.yaml:3")


# --------------------------------------------------------------------------- exit codes

@pytest.mark.parametrize("verdicts, bad, expected", [
    (["pass", "pass"], False, 0),
    (["pass", "fail"], False, 1),
    (["fail", "inconclusive", "pass"], False, 3),
    (["inconclusive", "pass"], True, 2),
    (["pass"], True, 2),
])
def test_exit_code_is_worst_over_files(verdicts, bad, expected, tmp_path, fake_pipeline, capsys):
    table, calls = fake_pipeline
    files = []
    for i, v in enumerate(verdicts):
        table[f"g{i}"] = v
        files.append(str(write_gains(tmp_path, f"g{i}")))
    if bad:
        files.insert(0, str(write_gains(tmp_path, "bad", "gains: {}\n")))
    assert cli.main(files) == expected
    assert calls == [f"g{i}" for i in range(len(verdicts))]        # the bad file did not stop the others
    out = capsys.readouterr().out
    assert out.count("verdict: ") == len(verdicts)                  # one table per verified file


def test_worst_exit_order():
    assert output.worst_exit([]) == 0
    assert output.worst_exit([0, 1]) == 1
    assert output.worst_exit([1, 3, 0]) == 3
    assert output.worst_exit([3, 2, 1]) == 2
    assert [EXIT_CODES[v] for v in ("pass", "fail", "inconclusive")] == [0, 1, 3]


def test_folder_expands_to_sorted_yaml_files(tmp_path, fake_pipeline):
    _, calls = fake_pipeline
    d = tmp_path / "set"
    d.mkdir()
    write_gains(d, "b", suffix=".yml")
    write_gains(d, "a")
    write_gains(d, "c", suffix=".YAML")
    write_gains(d, ".hidden")
    (d / "readme.txt").write_text("not gains")
    (d / "sub.yaml").mkdir()
    single = write_gains(tmp_path, "z")
    assert cli.main([str(single), str(d)]) == 0
    assert calls == ["z", "a", "b", "c"]


# --------------------------------------------------------------------------- atomic files

def test_atomic_write_leaves_nothing_when_writer_raises(tmp_path):
    target = tmp_path / "out.json"
    seen = []

    def writer(f):
        f.write("{" * 1000)
        f.flush()
        seen.extend(os.listdir(tmp_path))        # the partial data lives in a temporary file here
        raise RuntimeError("half-way")

    with pytest.raises(RuntimeError):
        slung_io.atomic_write(target, writer)
    assert len(seen) == 1 and seen[0] != "out.json"
    assert os.listdir(tmp_path) == []
    target.write_text("OLD")
    with pytest.raises(RuntimeError):
        slung_io.atomic_write(target, writer)
    assert os.listdir(tmp_path) == ["out.json"] and target.read_text() == "OLD"
    slung_io.atomic_write(target, lambda f: f.write("NEW"))
    assert target.read_text() == "NEW" and os.listdir(tmp_path) == ["out.json"]
    umask = os.umask(0)
    os.umask(umask)
    assert (target.stat().st_mode & 0o777) == (0o666 & ~umask)


class _Unencodable:
    """An object the JSON encoder rejects: raises after earlier keys were streamed."""


def test_cli_json_encoder_failure_keeps_old_file(tmp_path, monkeypatch, capsys):
    g = write_gains(tmp_path, "ok")
    monkeypatch.setattr(cli, "_verify", lambda c, **k: make_report(c.name))
    real = VerifyReport.to_dict

    def poisoned(self, *, timings=True):
        d = real(self, timings=timings)
        d["zzz_last"] = _Unencodable()           # sorted last: the rest is already written
        return d

    monkeypatch.setattr(VerifyReport, "to_dict", poisoned)
    out = tmp_path / "out.json"
    out.write_text("OLD")
    assert cli.main([str(g), "--json", str(out)]) == 3
    err = capsys.readouterr().err
    assert one_stderr_line(err).startswith(f"internal error: writing {out}: TypeError")
    assert out.read_text() == "OLD"
    assert sorted(os.listdir(tmp_path)) == ["ok.yaml", "out.json"]


# --------------------------------------------------------------------------- progress

class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_only_on_a_tty_outside_ci():
    assert output.progress_wanted(_Tty(), environ={})
    assert not output.progress_wanted(_Tty(), disabled=True, environ={})
    assert not output.progress_wanted(_Tty(), environ={"CI": "true"})
    assert not output.progress_wanted(_Tty(), environ={"TERM": "dumb"})
    assert not output.progress_wanted(io.StringIO(), environ={})


def test_progress_bar_draws_clamps_and_erases():
    s = _Tty()
    bar = output.ProgressBar(s, label="a.yaml")
    bar("roa", 0.42)
    assert s.getvalue().startswith("\ra.yaml: roa [") and s.getvalue().endswith(" 42%")
    bar("roa", 0.42)
    n = len(s.getvalue())
    assert len(s.getvalue()) == n                       # no redraw without change
    bar("roa", 7.0)
    assert s.getvalue().endswith("100%")
    bar("roa", math.nan)
    assert s.getvalue().endswith("  0%")
    bar.close()
    assert s.getvalue().endswith("\r")


def test_cli_progress_on_tty_stays_off_stdout(tmp_path, monkeypatch, capsys):
    g = write_gains(tmp_path, "ok")

    def fake(c, *, quick, seed, progress):
        assert progress is not None
        progress("linear", 0.5)
        return report_with_verdict(c.name, "pass")
    monkeypatch.setattr(cli, "_verify", fake)
    monkeypatch.setattr(output, "progress_wanted", lambda stream, disabled=False: not disabled)
    assert cli.main([str(g)]) == 0
    cap = capsys.readouterr()
    assert "linear [" in cap.err and " 50%" in cap.err and "%" not in cap.out
    monkeypatch.setattr(cli, "_verify", lambda c, *, quick, seed, progress: (
        report_with_verdict(c.name, "pass") if progress is None else pytest.fail("bar despite --no-progress")))
    assert cli.main([str(g), "--no-progress"]) == 0


# --------------------------------------------------------------------------- end to end

def expected_verdict(path: Path) -> str:
    first = path.read_text().splitlines()[0] if path.read_text() else ""
    m = re.fullmatch(r"#\s*expect:\s*(pass|fail|inconclusive)\s*", first)
    assert m, f"{path.name} must start with '# expect: pass|fail|inconclusive', got {first!r}"
    return m.group(1)


def _has_pipeline() -> bool:
    import importlib.util
    return importlib.util.find_spec("slung_ctrl.verify.checks") is not None


needs_pipeline = pytest.mark.skipif(not _has_pipeline(), reason="slung_ctrl.verify.checks not written yet")


def test_examples_declare_verdict_and_load():
    assert EXAMPLES, "examples/*.yaml missing"
    from slung_ctrl.config import load
    for path in EXAMPLES:
        expected_verdict(path)
        load(path)


# the README recipe test below checks the --quick verdicts of these two in the default suite
RECIPE_EXAMPLES = ("fail-unstable.yaml", "hummingbird-certified.yaml")


@needs_pipeline
@pytest.mark.parametrize("whole", [False, pytest.param(True, marks=pytest.mark.slow)], ids=["others", "examples"])
def test_examples_quick_verdicts(tmp_path, capsys, monkeypatch, whole):
    """The real pipeline on examples/ (one folder run): each file's declared verdict and exit code.
    The default suite runs a copy of the folder without RECIPE_EXAMPLES, -m slow examples/ itself."""
    import shutil

    files = EXAMPLES if whole else [p for p in EXAMPLES if p.name not in RECIPE_EXAMPLES]
    assert whole or len(files) == len(EXAMPLES) - len(RECIPE_EXAMPLES)
    folder = ROOT / "examples"
    if not whole:
        (tmp_path / "examples").mkdir()
        for p in files:
            shutil.copy(p, tmp_path / "examples" / p.name)
        monkeypatch.chdir(tmp_path)     # (a relative folder: the table's long paths wrap as for examples/)
        folder = Path("examples")
    want = [expected_verdict(p) for p in files]
    js, xml = tmp_path / "r.json", tmp_path / "r.xml"
    code = cli.main([str(folder), "--quick", "--json", str(js), "--junit", str(xml)])
    cap = capsys.readouterr()
    doc = json.loads(js.read_text())
    got = [(Path(r["source"]).name, r["verdict"]) for r in doc["reports"]]
    assert got == [(p.name, w) for p, w in zip(files, want)], cap.out
    assert doc["errors"] == []
    assert code == output.worst_exit(EXIT_CODES[w] for w in want) == doc["exit_code"]
    assert cap.err == ""                            # no warnings, no progress bar outside a TTY
    assert all(len(ln) <= MAX_WIDTH or len(ln.split()) <= 2 for ln in cap.out.splitlines())  # long ids wrap
    for w in want:
        assert f"verdict: {w.upper()} (exit {EXIT_CODES[w]})" in cap.out
    suites = ET.parse(xml).getroot().findall("testsuite")
    assert [len(s.findall("testcase")) for s in suites] == [len(r["checks"]) for r in doc["reports"]]
    for r in doc["reports"]:
        assert r["settings"]["quick"] is True
        assert {"id", "status", "value", "threshold", "margin", "detail"} <= set(r["checks"][0])


@pytest.mark.slow
@needs_pipeline
def test_example_json_is_reproducible_with_seed(tmp_path):
    path = EXAMPLES[0]
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert cli.main([str(path), "--quick", "--seed", "7", "--json", str(a)]) == \
        cli.main([str(path), "--quick", "--seed", "7", "--json", str(b), "--no-progress"])
    assert a.read_bytes() == b.read_bytes()
    assert json.loads(a.read_text())["settings"]["seed"] == 7


@pytest.mark.slow
@needs_pipeline
@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_examples_full_run(path, tmp_path, capsys):
    want = expected_verdict(path)
    assert cli.main([str(path), "--json", str(tmp_path / "r.json"), "--timings"]) == EXIT_CODES[want]
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["verdict"] == want and doc["settings"]["quick"] is False and "timings" in doc


# --------------------------------------------------------------------------- the README's CI recipe

def readme_ci_command() -> list[str]:
    """The `slung-verify ...` line of the README's GitHub Actions job, split as a shell would."""
    import shlex

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    m = re.search(r"^\s*run: (slung-verify [^\n#]+)$", text, re.M)
    assert m, "the README's CI job has no `run: slung-verify ...` line"
    return shlex.split(m.group(1))


def _run_readme_recipe(tmp_path, extra: list[str], files: list[Path]):
    """The README's command in a fresh folder holding `gains/` = a copy of ``files`` from
    examples/ (and nothing else: no out/ folder), as the console script would run it."""
    import shutil

    argv = readme_ci_command()
    assert argv[0] == "slung-verify" and "gains/" in argv
    (tmp_path / "gains").mkdir()
    for f in files:
        shutil.copy(f, tmp_path / "gains" / f.name)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "CI": "true"}
    code = "import sys; from slung_ctrl.cli import main; sys.exit(main(sys.argv[1:]))"
    p = subprocess.run([sys.executable, "-c", code, *argv[1:], *extra], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=3000)
    return argv, p


def _check_recipe_outputs(tmp_path, argv, p, files):
    want = [expected_verdict(f) for f in files]
    assert p.returncode == output.worst_exit(EXIT_CODES[w] for w in want), p.stderr
    assert p.stderr == "", p.stderr
    out = {a: tmp_path / argv[argv.index(a) + 1] for a in ("--json", "--junit", "--report")}
    doc = json.loads(out["--json"].read_text())
    assert [r["verdict"] for r in doc["reports"]] == want and doc["errors"] == []
    suites = [s.get("name") for s in ET.parse(out["--junit"]).getroot().findall("testsuite")]
    assert len(suites) == len(files) == len(set(suites))
    folders = cli.report_folders([report_with_verdict(r["name"], "pass") for r in doc["reports"]])
    assert sorted(os.listdir(out["--report"])) == sorted(folders)
    for folder in folders:
        assert (out["--report"] / folder / "report.html").read_bytes().startswith(b"<!DOCTYPE html>")
        assert (out["--report"] / folder / "report.pdf").read_bytes().startswith(b"%PDF-")


@needs_pipeline
def test_readme_ci_recipe_on_a_copy_of_examples_quick(tmp_path):
    """The README's CI command line on a copy of two examples (one passing, one failing) in an
    empty folder (out/ missing), with --quick appended to keep the default suite short; the
    slow test runs it as written on all of examples/."""
    files = [ROOT / "examples" / "hummingbird-certified.yaml", ROOT / "examples" / "fail-unstable.yaml"]
    assert sorted(f.name for f in files) == sorted(RECIPE_EXAMPLES)
    argv, p = _run_readme_recipe(tmp_path, ["--quick"], files)
    _check_recipe_outputs(tmp_path, argv, p, sorted(files))


@pytest.mark.slow
@needs_pipeline
def test_readme_ci_recipe_as_written(tmp_path):
    argv, p = _run_readme_recipe(tmp_path, [], EXAMPLES)
    _check_recipe_outputs(tmp_path, argv, p, EXAMPLES)


# --------------------------------------------------------------------------- headroom

def test_headroom_is_absolute_and_signed_by_the_good_side():
    from slung_ctrl.verify.results import headroom_of

    assert headroom_of(18.08, 6.0, (18.08 - 6.0) / 6.0) == pytest.approx(12.08)       # larger is better, dB
    assert headroom_of(4.0, 6.0, (4.0 - 6.0) / 6.0) == pytest.approx(-2.0)
    assert headroom_of(0.02, 0.05, (0.05 - 0.02) / 0.05) == pytest.approx(0.03)       # smaller is better, m
    assert headroom_of(0.08, 0.05, (0.05 - 0.08) / 0.05) == pytest.approx(-0.03)
    assert headroom_of(-0.1, 0.0, 0.1) == pytest.approx(0.1)                          # max real eig < 0
    assert headroom_of(math.inf, 6.0, math.inf) == math.inf
    assert headroom_of(0.0, 0.0, -0.0) == 0.0                                         # 0 failures of 0 allowed
    assert math.isnan(headroom_of(1.0, 1.0, 1.0)) and math.isnan(headroom_of(0.0, 1.0, -1.0))   # flags
    assert math.isnan(headroom_of(math.nan, 1.0, -math.inf))
    c = CheckResult(id="x", status="pass", value=0.1, threshold=0.2, margin=0.2, headroom=0.01)
    assert c.headroom == 0.01                                                          # given (an interval)
    d = c.to_dict()
    assert d["headroom"] == 0.01 and d["margin"] == 0.2                               # both in the JSON


def test_json_has_headroom_beside_the_relative_margin(tmp_path, monkeypatch):
    g = write_gains(tmp_path, "ok")
    monkeypatch.setattr(cli, "_verify", lambda c, **k: make_report(c.name))
    out = tmp_path / "r.json"
    cli.main([str(g), "--json", str(out)])
    by_id = {c["id"]: c for c in json.loads(out.read_text())["checks"]}
    pm = by_id["linear.hover.quad_attitude.phase_margin"]
    assert pm["margin"] == pytest.approx(0.696564783423, rel=JSON_REL)
    assert pm["headroom"] == pytest.approx(76.34541525402449 - 45.0, rel=JSON_REL)
    assert by_id["roa.certificate"]["headroom"] is None                                # NaN -> null
