"""HTML and PDF reports (``slung_ctrl.report``): content, self-containment, determinism, atomicity.

One quick verification of the passing example (``checks.run(..., quick=True)``) feeds every
test; it is rendered twice to prove byte-identical output. The figures' numbers are checked
against independent computations: the margins drawn on the Bode plots against python-control's
own evaluation of the loop, the hover tension against m_L g, the slice grid against the
certificate (every grid point inside the certified set must decay).
"""

from __future__ import annotations

import html.parser
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from slung_ctrl.errors import ConfigError

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "hummingbird-certified.yaml"
CHROMIUM = Path("/usr/bin/chromium")
VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source", "track", "wbr"}
UNIT_GAIN_ATOL = 1e-6      # |L(j w_gc)| = 1 at the reported crossover (root-finder accuracy)
PHASE_ATOL_DEG = 1e-4      # the reported phase margin = 180 + arg L(j w_gc)
IDENTITY_RTOL = 1e-12      # closed forms evaluated in floating point
REPORT_BUDGET_S = 10.0     # wall time of one report of the passing example on the 2-core box


# --------------------------------------------------------------------------- fixtures

@pytest.fixture(scope="module")
def verified():
    import warnings

    from slung_ctrl.config import load
    from slung_ctrl.verify import checks

    config = load(EXAMPLE)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")      # solver chatter
        report = checks.run(config, quick=True)
    return config, report


@pytest.fixture(scope="module")
def rendered(verified, tmp_path_factory):
    """The report written twice into two folders, and the document behind it. The second write
    is timed: the first absorbs the process's one-time costs (numba compiling the kernel's
    report-only paths on a cold cache, 30-45 s of CPU; matplotlib's font cache). Each write
    computes its own figures and simulations (write_report caches nothing across calls)."""
    from slung_ctrl import report as rep

    config, report = verified
    base = tmp_path_factory.mktemp("reports")
    files = rep.write_report(report, base / "a" / "run1", config=config, command="slung-verify test")
    t0, c0 = time.perf_counter(), time.process_time()
    files2 = rep.write_report(report, base / "run2", config=config, command="slung-verify test")
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"files": files, "files2": files2, "wall": wall, "cpu": cpu,
            "html": files.html.read_text(encoding="utf-8"), "pdf": files.pdf.read_bytes()}


class StrictHTML(html.parser.HTMLParser):
    """Every non-void element closed by its own end tag, in order; collects text and attributes."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack: list[str] = []
        self.errors: list[str] = []
        self.cells: list[str] = []
        self.attrs: list[tuple[str, str, str]] = []
        self.tags: dict[str, int] = {}
        self.doctype = None
        self._cell = None

    def handle_decl(self, decl):
        self.doctype = decl

    def handle_starttag(self, tag, attrs):
        self.tags[tag] = self.tags.get(tag, 0) + 1
        self.attrs.extend((tag, k, v or "") for k, v in attrs)
        if tag in VOID:
            return
        self.stack.append(tag)
        if tag == "td":
            self._cell = []

    def handle_startendtag(self, tag, attrs):    # <path ... /> inside SVG
        self.tags[tag] = self.tags.get(tag, 0) + 1
        self.attrs.extend((tag, k, v or "") for k, v in attrs)

    def handle_endtag(self, tag):
        if tag in VOID:
            self.errors.append(f"end tag of void element </{tag}>")
            return
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes <{self.stack[-1] if self.stack else None}>")
            return
        self.stack.pop()
        if tag == "td" and self._cell is not None:
            self.cells.append("".join(self._cell).strip())
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def parse(text: str) -> StrictHTML:
    p = StrictHTML()
    p.feed(text)
    p.close()
    return p


# --------------------------------------------------------------------------- HTML

def test_html_is_balanced_and_self_contained(rendered):
    text = rendered["html"]
    p = parse(text)
    assert p.doctype is not None and p.doctype.lower() == "doctype html"
    assert p.errors == []
    assert p.stack == []
    # nothing is fetched: no http(s) anywhere, no script, no external style sheet or image
    assert not re.search(r"https?://", text)
    assert p.tags.get("script", 0) == 0 and p.tags.get("link", 0) == 0 and p.tags.get("img", 0) == 0
    for tag, key, value in p.attrs:
        if key in ("src", "href", "xlink:href"):
            assert value.startswith("#"), (tag, key, value)
    # ids unique and every in-page reference resolves (the figures share one id space)
    ids = [v for _, k, v in p.attrs if k == "id"]
    assert len(ids) == len(set(ids))
    refs = {v[1:] for _, k, v in p.attrs if k in ("href", "xlink:href")}
    refs |= set(re.findall(r"url\(#([^)]+)\)", text))
    assert refs <= set(ids)


def n_figures(report) -> int:
    """The first-screen summary, Bode, Nyquist, step and pole figures per operating point, the
    slices and the tracking run."""
    return 1 + 4 * len(report.linear.points) + 2


def test_html_lists_every_check_and_embeds_every_figure(rendered, verified):
    config, report = verified
    p = parse(rendered["html"])
    cells = set(p.cells)
    ids = [c["id"] for c in report.to_dict()["checks"]]
    missing = [i for i in ids if i not in cells]
    assert missing == []
    # the checks table has one row per check, failing ones first
    assert p.tags["figure"] == p.tags["svg"] == p.tags["figcaption"]
    assert p.tags["figure"] == n_figures(report)
    for key in ("summary", "bode-hover", "step-hover", "poles-hover", "region-slices", "tracking"):
        assert f'id="fig-{key}"' in rendered["html"]
    assert f"verdict {report.verdict.upper()}" in rendered["html"]
    assert report.sha256 in rendered["html"]
    assert "slung-verify test" in rendered["html"]           # the command line in the footer


def test_checks_table_puts_failures_first(verified):
    from slung_ctrl.report.document import STATUS_ORDER, check_group, sorted_checks
    from slung_ctrl.verify.results import CheckResult

    _, report = verified
    ranks = [(check_group(c), STATUS_ORDER[c.status]) for c in sorted_checks(report)]
    assert ranks == sorted(ranks) and len(ranks) == len(report.checks)
    # a hand-made mix: required failures lead, then other non-passing ones, passes, info
    mk = lambda i, st, req: CheckResult(id=i, status=st, value=0, threshold=0, margin=0, required=req)  # noqa: E731
    mixed = [mk("a", "pass", True), mk("b", "fail", False), mk("c", "info", False), mk("d", "inconclusive", True),
             mk("e", "fail", True), mk("f", "inconclusive", False)]
    import dataclasses

    r = dataclasses.replace(report, checks=tuple(mixed))
    assert [c.id for c in sorted_checks(r)] == ["e", "d", "b", "f", "a", "c"]
    assert [c.id for c in sorted_checks(r)][:2] == [c.id for c in r.failing()]


def test_proposition_rows_pair_printed_and_corrected(verified):
    from slung_ctrl.report.document import proposition_rows

    _, report = verified
    rows = proposition_rows(report)
    props = {c.id for c in report.checks if c.id.startswith("prop")}
    shown = {c.id for _, a, _, b in rows for c in (a, b) if c is not None}
    assert shown == props
    for base, printed, kind, corr in rows:
        if printed is not None:
            assert printed.id == base
        if corr is not None:
            assert corr.id == f"{base}.{kind}" and kind in ("corrected", "exact")


def test_reports_are_byte_identical(rendered):
    f1, f2 = rendered["files"], rendered["files2"]
    assert f1.html.read_bytes() == f2.html.read_bytes()
    assert f1.pdf.read_bytes() == f2.pdf.read_bytes()


def test_pdf_is_a_dateless_pdf_with_every_figure(rendered, verified):
    data = rendered["pdf"]
    assert data.startswith(b"%PDF-")
    assert data.rstrip().endswith(b"%%EOF")
    assert b"/CreationDate" not in data and b"/ModDate" not in data
    pages = len(re.findall(rb"/Type /Page\b", data))
    assert pages >= n_figures(verified[1]) + 3                                 # figure pages plus text pages


def pdf_text(data: bytes) -> str:
    """The text shown by the PDF: string operands of its (Flate-compressed) content streams."""
    import zlib

    out = []
    for m in re.finditer(rb"/FlateDecode >>\s*stream\r?\n(.*?)\r?\nendstream", data, re.S):
        try:
            raw = zlib.decompress(m.group(1))
        except zlib.error:
            continue
        out.extend(re.findall(rb"\(((?:[^()\\]|\\.)*)\)\s*Tj", raw))
    unescape = lambda b: re.sub(rb"\\([()\\])", rb"\1", b)  # noqa: E731 - PDF literal strings
    return "\n".join(unescape(b).decode("latin-1") for b in out)


def test_pdf_has_the_same_checks_as_the_html(rendered, verified):
    text = pdf_text(rendered["pdf"])
    _, report = verified
    missing = [c.id for c in report.checks if c.id not in text]
    assert missing == []
    assert report.sha256 in text and "slung-verify test" in text
    assert f"{report.verdict.upper()} (exit code {report.exit_code})" in text


def test_report_time_budget(rendered):
    """The passing example's report within budget, simulations included. CPU time of this
    process: the wall time also counts the other jobs sharing the two cores (it is printed)."""
    print(f"report: wall {rendered['wall']:.2f} s, cpu {rendered['cpu']:.2f} s")
    assert rendered["cpu"] < REPORT_BUDGET_S, rendered


# --------------------------------------------------------------------------- figures' numbers

def test_bode_margins_match_the_loops(verified):
    """The margins drawn are the report's; at the reported crossover |L| = 1 and
    arg L = PM - 180 deg, evaluated by python-control itself (not by the report's polyval)."""
    from slung_ctrl.report.figures import _phase_deg, frequency_response
    from slung_ctrl.verify.linear import tier_loops

    config, report = verified
    pt = report.linear.points["hover"]
    loops = tier_loops(config.vehicle, config.gains, kappa=pt["kappa"], split=config.split)
    for name, a in pt["tiers"].items():
        L = loops[name].L
        w = np.array([a["wgc"]])
        G_ct = complex(np.asarray(L(1j * w[0])).squeeze())
        G = frequency_response(L, w)[0]
        assert abs(G - G_ct) <= 1e-12 * abs(G_ct)
        assert abs(abs(G) - 1.0) < UNIT_GAIN_ATOL
        ph = _phase_deg(frequency_response(L, np.geomspace(1e-3 * w[0], w[0], 4000)))[-1]
        assert abs((ph + 180.0) - a["pm_deg"]) < PHASE_ATOL_DEG


def test_symlog_grid_closed_form():
    from slung_ctrl.report.figures import symlog_grid

    lin, cap, n = 0.01, 5.0, 14
    g = symlog_grid(lin, cap, n)
    assert np.allclose(g, -g[::-1], rtol=0, atol=1e-15)         # symmetric
    assert np.all(np.diff(g) > 0) and np.abs(g).max() < cap
    s = np.sign(g) * np.where(np.abs(g) <= lin, np.abs(g) / lin, 1 + np.log10(np.abs(g) / lin))
    d = np.diff(s)                                              # evenly spaced in symlog units
    assert np.allclose(d, d[0], rtol=IDENTITY_RTOL)
    S = 1 + np.log10(cap / lin)
    assert np.isclose(s[-1], S * (1 - 1 / n), rtol=IDENTITY_RTOL)


def test_slice_grid_inside_the_certified_set_decays(verified):
    """The certificate promises V(e(t)) <= V(e(0)) exp(-2 rate t) from inside {V <= 1}: every
    grid point there must be classified 'decays, taut' (a soundness check of the picture)."""
    from slung_ctrl.report import figures
    from slung_ctrl.verify.checks import build_closed_loop

    config, report = verified
    assert report.region.certified
    study = figures.slice_study(report, build_closed_loop(config), n=8, horizon=4.0)
    assert study.form == "certificate" and study.rate == report.region.rate
    P = np.asarray(report.region.P)
    inside_any = 0
    for s, (i, j) in enumerate(study.axes):
        gx, gy = study.grid[s]
        X, Y = np.meshgrid(gx, gy)
        V = P[i, i] * X ** 2 + 2 * P[i, j] * X * Y + P[j, j] * Y ** 2
        inside = V <= 1.0
        inside_any += inside.sum()
        assert np.all(study.outcome[s][inside] == 0)
        assert study.outcome[s].shape == (8, 8)
    assert inside_any > 0


def test_tracking_run_hover_nominal(verified):
    """Hover nominal: T = m_L g, quadrotor at l above the load; the run ends near it."""
    from slung_ctrl.report import figures
    from slung_ctrl.verify.checks import build_closed_loop

    config, _ = verified
    v = config.vehicle
    run = figures.tracking_run(build_closed_loop(config), config.requirements.region, config.simulation.horizon)
    assert np.allclose(run.tension_ref, v.load_mass * v.gravity, rtol=IDENTITY_RTOL)
    assert np.allclose(run.x_q_ref, [0.0, v.cable_length], rtol=0, atol=1e-12)
    assert np.allclose(run.x_q[0], run.x[0, :2] + v.cable_length * np.array([-np.sin(run.x[0, 2]), np.cos(run.x[0, 2])]),
                       rtol=0, atol=1e-12)
    assert not run.slack.any()
    # e0 (a corner of the required region) lies in the certified set, so V decays at the
    # certified rate along the whole run
    reg = verified[1].region
    P, rate = np.asarray(reg.P), reg.rate
    E = run.x - run.x_ref
    V = np.einsum("ti,ij,tj->t", E, P, E)
    assert V[0] <= 1.0 and np.isclose(V[0], run.e0 @ P @ run.e0, rtol=IDENTITY_RTOL)
    assert np.all(V <= V[0] * np.exp(-2 * rate * (run.t - run.t[0])) * (1 + 1e-6) + 1e-12)
    assert abs(run.tension[-1] - v.load_mass * v.gravity) < 1e-2 * v.load_mass * v.gravity


# --------------------------------------------------------------------------- atomicity

def _boom(*a, **k):
    raise RuntimeError("injected failure")


def test_failure_half_way_leaves_nothing(verified, tmp_path, monkeypatch):
    from slung_ctrl import report as rep
    from slung_ctrl.report import figures

    config, report = verified
    monkeypatch.setattr(figures, "region_slices_figure", _boom)
    out = tmp_path / "new" / "deeper"
    with pytest.raises(RuntimeError, match="injected"):
        rep.write_report(report, out, config=config)
    assert list(tmp_path.iterdir()) == []            # not even the parent folders


def test_write_failure_keeps_the_previous_report(tmp_path, monkeypatch):
    """A failure while the files are written: a new folder never appears; an existing one
    keeps its previous report and its other files, and no temporary file stays behind."""
    from slung_ctrl import report as rep

    files = {rep.HTML_NAME: b"<!DOCTYPE html>new", rep.PDF_NAME: b"%PDF-new"}
    real = rep.write_synced
    calls = []

    def fail_second(path, data):
        calls.append(path)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        real(path, data)

    monkeypatch.setattr(rep, "write_synced", fail_second)
    with pytest.raises(OSError):
        rep._install(files, tmp_path / "fresh")
    assert list(tmp_path.iterdir()) == []

    old = tmp_path / "old"
    old.mkdir()
    (old / rep.HTML_NAME).write_bytes(b"old html")
    (old / rep.PDF_NAME).write_bytes(b"old pdf")
    (old / "notes.txt").write_bytes(b"keep me")
    calls.clear()
    with pytest.raises(OSError):
        rep._install(files, old)
    assert sorted(p.name for p in old.iterdir()) == sorted([rep.HTML_NAME, rep.PDF_NAME, "notes.txt"])
    assert (old / rep.HTML_NAME).read_bytes() == b"old html" and (old / rep.PDF_NAME).read_bytes() == b"old pdf"

    monkeypatch.setattr(rep, "write_synced", real)
    rep._install(files, old)                          # and a successful write replaces both
    assert (old / rep.HTML_NAME).read_bytes() == files[rep.HTML_NAME]
    assert (old / "notes.txt").read_bytes() == b"keep me"
    assert sorted(p.name for p in old.iterdir()) == sorted([rep.HTML_NAME, rep.PDF_NAME, "notes.txt"])


def test_report_onto_a_file_is_an_os_error(tmp_path):
    from slung_ctrl import report as rep

    f = tmp_path / "taken"
    f.write_text("x")
    with pytest.raises(NotADirectoryError):
        rep._install({rep.HTML_NAME: b""}, f)
    assert f.read_text() == "x"


FIGURE_DATA_ATOL = 1e-9   # issue 10 bar: the report's figure data are the verified loop's


@pytest.mark.parametrize("example", ["hummingbird-mass-weighted.yaml", "fail-mass-error.yaml"])
def test_figure_data_are_the_verified_loops(example):
    """Issue 10: for both splits the report's closed-loop Jacobian, region slices and tracking run
    are those of the verified loop (its split and actuator limits) to 1e-9, recomputed here from
    the config by the low-level API with every model choice named; and they are not those of the
    other split (the report once ran the paper split for a mass-weighted file: 8.3e3 apart)."""
    import dataclasses
    import warnings

    from slung_ctrl.config import load
    from slung_ctrl.control import ActuatorLimits, cascade
    from slung_ctrl.models import planar
    from slung_ctrl.report import figures
    from slung_ctrl.sim import simulate_batch
    from slung_ctrl.verify import checks, linear

    config = load(ROOT / "examples" / example)
    assert config.split == ("mass_weighted" if "weighted" in example else "paper")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        report = checks.run(config, quick=True)
    assert report.settings.controller["split"] == config.split
    ref = checks.build_reference(config.reference)
    veh, gains, split = config.vehicle, config.gains, config.split
    limits = ActuatorLimits(thrust_max=config.thrust_max, moment_max=np.inf if config.moment_max is None
                            else config.moment_max)
    loop = checks.build_closed_loop(config)             # what build_document hands the figures
    # 1. the Jacobian: the verified eigenvalues, and planar.rhs under cascade.control with the split
    J = figures.closed_loop_jacobian(loop)
    ff0 = cascade.nominal(ref, np.array([0.0]), veh).take(0)
    x_ref = ref.feedforward(np.array([0.0]), veh).state[0]
    J_own = linear.numeric_jacobian(lambda E: planar.rhs(x_ref + E, cascade.control(
        x_ref + E, ff0, gains, veh, limits=limits, split=split)[0], veh), np.zeros(8))
    np.testing.assert_allclose(J, J_own, rtol=0, atol=FIGURE_DATA_ATOL)
    eig = np.array([complex(*e) for e in report.linear.closed_loop_eigenvalues])
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(J)), eig, rtol=0, atol=FIGURE_DATA_ATOL)
    other = "paper" if split == "mass_weighted" else "mass_weighted"
    J_other = figures.closed_loop_jacobian(dataclasses.replace(loop, split=other))
    assert np.abs(J_other - J).max() > 1e3                   # the test tells the splits apart
    # 2. the slices: each run's final error is the verified loop's
    n, horizon = 4, 2.0
    required = config.requirements.region.as_dict()
    study = figures.slice_study(report, loop, required, n=n, horizon=horizon)
    E0, _, _ = figures.slice_initial_errors(report, loop, required, n=n)
    res = simulate_batch(veh, gains, ref, x_ref[None, :] + E0, horizon, figures.SLICE_DT, limits=limits, split=split,
                         record_dt=horizon / 4.0)
    Ef = res.x[:, -1] - res.x_ref[-1]
    Ef[:, 2] = np.angle(np.exp(1j * Ef[:, 2]))
    np.testing.assert_allclose(np.concatenate([f.reshape(-1, 8) for f in study.final_error]), Ef, rtol=0,
                               atol=FIGURE_DATA_ATOL)
    # 3. the tracking run: states and tension of the verified loop
    run = figures.tracking_run(loop, config.requirements.region, 5.0)
    e0 = figures.tracking_initial_error(config.requirements.region)
    one = simulate_batch(veh, gains, ref, (x_ref + e0)[None, :], 5.0, figures.TRACK_DT, limits=limits, split=split,
                         record_dt=figures.TRACK_RECORD_DT).run(0)
    np.testing.assert_allclose(run.x, one.x, rtol=0, atol=FIGURE_DATA_ATOL)
    u, _ = cascade.control(one.x, cascade.nominal(ref, one.t, veh), gains, veh, limits=limits, split=split)
    np.testing.assert_allclose(run.tension, planar.tension(one.x, u, veh), rtol=0, atol=FIGURE_DATA_ATOL)
    wrong = figures.tracking_run(dataclasses.replace(loop, split=other), config.requirements.region, 5.0)
    assert np.abs(wrong.x - run.x).max() > 1e-6


def test_write_report_needs_the_verified_config(verified, tmp_path):
    """The report never reloads the YAML: without the VerifyConfig it refuses."""
    from slung_ctrl import report as rep

    _, report = verified
    with pytest.raises(TypeError, match="config"):
        rep.write_report(report, tmp_path / "r")
    with pytest.raises(ConfigError, match="VerifyConfig"):
        rep.write_report(report, tmp_path / "r", config=str(EXAMPLE))
    assert not (tmp_path / "r").exists()


def test_config_must_be_the_verified_file(verified, tmp_path):
    import dataclasses

    from slung_ctrl import report as rep

    config, report = verified
    other = dataclasses.replace(config, sha256="0" * 64)
    with pytest.raises(ConfigError, match="sha256"):
        rep.write_report(report, tmp_path / "r", config=other)
    assert not (tmp_path / "r").exists()


def test_import_is_lazy():
    """``import slung_ctrl.report`` pulls in neither matplotlib nor python-control."""
    code = ("import sys, slung_ctrl, slung_ctrl.report; "
            "bad = [m for m in ('matplotlib', 'control', 'cvxpy') if m in sys.modules]; "
            "sys.exit(1 if bad else 0)")
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    assert subprocess.run([sys.executable, "-c", code], env=env, timeout=60).returncode == 0


# --------------------------------------------------------------------------- browser

@pytest.mark.skipif(not CHROMIUM.exists(), reason="needs /usr/bin/chromium")
def test_renders_in_headless_chromium(rendered, verified, tmp_path):
    """Headless Chromium (offline flags: this machine has no network) renders the file: the DOM
    it builds holds every check of the verdict, and a screenshot of it is written."""
    _, report = verified
    base = [str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            f"--user-data-dir={tmp_path / 'profile'}"]
    url = rendered["files"].html.resolve().as_uri()
    dom = subprocess.run(base + ["--dump-dom", url], capture_output=True, timeout=120)
    text = dom.stdout.decode(errors="replace")
    assert "</html>" in text, dom.stderr.decode(errors="replace")[-2000:]
    missing = [c.id for c in report.checks if c.id not in text]
    assert not missing, missing
    shot = tmp_path / "shot.png"
    r = subprocess.run(base + [f"--screenshot={shot}", "--window-size=1280,2000", url], capture_output=True, timeout=120)
    assert shot.exists(), r.stderr.decode(errors="replace")[-2000:]
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 20_000


# --------------------------------------------------------------------------- CLI (slow)

@pytest.mark.slow
def test_cli_writes_the_report(tmp_path):
    from slung_ctrl import cli

    out = tmp_path / "rep"
    assert cli.main([str(EXAMPLE), "--quick", "--no-progress", "--report", str(out)]) == 0
    assert (out / "report.html").read_bytes().startswith(b"<!DOCTYPE html>")
    assert (out / "report.pdf").read_bytes().startswith(b"%PDF-")
    shutil.rmtree(out)


# --------------------------------------------------------------------------- first screen and sections

def _section(html_text: str, anchor: str) -> str:
    i = html_text.index(f'id="{anchor}"')
    j = html_text.find("<section", i + 1)
    return html_text[i: j if j > 0 else len(html_text)]


def test_first_screen_is_verdict_gating_checks_and_one_figure(rendered, verified):
    """The verdict section holds the banner, the gating checks (and nothing else) and the summary
    figure; the printed conditions have their own section, labelled as the paper's, several wrong."""
    _, report = verified
    first = _section(rendered["html"], "verdict")
    p = parse(first.split(">", 1)[1].rsplit("</section>", 1)[0])
    assert first.count("<figure") == 1 and 'id="fig-summary"' in first
    assert first.index("verdict verdict-") < first.index("<table") < first.index("<figure")
    cells = p.cells
    gating = [c.id for c in report.checks if c.required]
    shown = [x for x in cells if x in {c.id for c in report.checks}]
    assert sorted(shown) == sorted(gating)                        # gating checks only
    assert not any(x.startswith("prop") for x in shown)
    pm = next(c for c in report.checks if c.id == "linear.hover.quad_attitude.phase_margin")
    row = cells[cells.index(pm.id) - 1: cells.index(pm.id) + 6]
    assert row[5] == output_fmt(pm.value - pm.threshold) and row[6] == "deg"   # absolute headroom, its unit
    printed = _section(rendered["html"], "propositions")
    assert "The paper&#x27;s printed conditions" in printed and "several" in printed and "ERRATA" in printed


def output_fmt(x):
    from slung_ctrl.verify.output import fmt_num

    return fmt_num(x)


def test_gating_table_puts_failures_first():
    import dataclasses

    from slung_ctrl.verify.output import check_sections
    from slung_ctrl.verify.results import CheckResult, VerifyReport

    mk = lambda i, st, req: CheckResult(id=i, status=st, value=1, threshold=0, margin=1, required=req)  # noqa: E731
    checks = (mk("a", "pass", True), mk("prop2.eq33", "fail", False), mk("d", "inconclusive", True),
              mk("e", "fail", True), mk("prop2.eq33.exact", "pass", False), mk("cert.prop1.rate", "pass", False))
    r = VerifyReport(name="m", source="m.yaml", sha256="0" * 64, verdict="fail", checks=checks)
    gating, other, printed = check_sections(r)
    assert [c.id for c in gating] == ["e", "d", "a"]
    assert [c.id for c in other] == ["prop2.eq33.exact", "cert.prop1.rate"]
    assert [c.id for c in printed] == ["prop2.eq33"]
    del dataclasses


def test_matrices_hide_rounding_noise():
    from slung_ctrl.report.document import MATRIX_ZERO, fmt_matrix

    M = np.array([[1234.5678, 3e-14, -2.0e-5], [3e-14, 2.1234567, np.inf], [-1e-300, 0.0, -0.5]])
    assert fmt_matrix(M) == [["1235", "0", "-2e-05"], ["0", "2.123", "inf"], ["0", "0", "-0.5"]]
    assert 3e-14 < MATRIX_ZERO * 1234.5678 < 2e-5
