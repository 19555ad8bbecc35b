"""Gain synthesis (slung_ctrl.synth): fixes a failing example, never worse, deterministic, strict input.

Budgets are small (the issue's bar is a passing gain set, not the best one); the full-budget run
from the command line is marked slow.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from slung_ctrl import HUMMINGBIRD, ConfigError, Gains, config
from slung_ctrl.params import Requirements
from slung_ctrl.synth import cli as synth_cli
from slung_ctrl.synth import core, search, settings, tracking, tuned, vector

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "hummingbird.yaml"
# The certified example's required region (1 mm / 1 mrad): the ROA certificate cannot cover the
# default 0.1 region for any gains found (best factor 0.056, examples/hummingbird.yaml), so a passing target
# needs it. The example's own failures (phase margins, separation) are what synthesis must fix.
# The default offset gate (0.1 m) is out of reach of the printed split at this vehicle (k_p^x >= 0.88
# N/m needs a ~300 rad/s attitude loop), so these searches loosen it beyond any offset within the
# default bounds (k_p^x >= 0.0036 N/m: 25 m), where it does not shape the search.
REACHABLE = """requirements:
  region: {load_position: 0.001, load_velocity: 0.001, load_angle: 0.001, quad_angle: 0.001}
  mass_error: {load_fraction: 0.1, max_offset: 100.0}
"""
TEST_BUDGET = {"linear": 90, "roa": 2}     # enough to pass from the example (measured: 70 and 2 used)
DET_BUDGET = {"linear": 30, "roa": 1}
PM_ATOL = 1e-6          # closed-form phase margin vs python-control's [relative margin]
BW_RTOL = 1e-5          # closed-form -3 dB bandwidth vs python-control's (a bisection)
FLAT_ATOL = 1e-9        # structural-limit argument vs an independent sympy derivation


def failing_text(budget=TEST_BUDGET, extra: str = "") -> str:
    return (EXAMPLE.read_text() + REACHABLE
            + f"synthesis:\n  budget: {{linear: {budget['linear']}, roa: {budget['roa']}}}\n" + extra)


@pytest.fixture(scope="module")
def synthesised():
    """One quick synthesis from the failing example (module-scoped: about 10 s of CPU)."""
    text = failing_text()
    cfg, st = settings.loads(text, source="hummingbird.yaml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = core.synthesise(cfg, st, quick=True)
    return text, cfg, st, res


# --------------------------------------------------------------------------- the bars

def test_start_fails_phase_margin_and_separation(synthesised):
    _, _, _, res = synthesised
    failed = {c.id for c in res.before.checks if c.required and c.status == "fail"}
    assert res.before.verdict == "fail"
    assert any(i.endswith("phase_margin") for i in failed)
    assert any(".separation." in i for i in failed)


def test_synthesis_from_failing_example_passes_the_gate(synthesised):
    _, cfg, st, res = synthesised
    assert res.passed and not res.unreachable
    assert all(c.status == "pass" for c in res.after.checks if c.required)
    assert st.contains(res.gains)
    m, which = res.margin_after
    assert m > 0.0, which
    # the inner-loop bandwidth cap holds (python-control's bandwidth of the tier-1 command response)
    from slung_ctrl.verify import linear
    bw1 = linear.analyse(cfg.vehicle, res.gains, split=cfg.split).points["hover"][1]["quad_attitude"].analysis.bandwidth
    assert bw1 <= st.inner_bandwidth_max


def test_margins_never_worse_than_start(synthesised):
    _, _, _, res = synthesised
    assert res.margin_after[0] >= res.margin_before[0]
    assert res.search.best.score >= res.search.start.score
    # the driver's rule on real reports: a candidate verified worse than the start is rejected
    assert core.keep_start(res.after, res.before) and not core.keep_start(res.before, res.after)


def test_search_never_worse_than_start_from_a_passing_start():
    text = (ROOT / "examples" / "hummingbird-certified.yaml").read_text() + "synthesis:\n  budget: {linear: 12, roa: 2}\n"
    cfg, st = settings.loads(text, source="certified.yaml")
    r = search.optimise(search.Problem(cfg, st, quick=True))
    assert r.best.stage == "roa" and r.best.score >= r.start.score
    assert r.start.stage == "roa" or r.start.score <= r.best.score   # certified, or dominated by its bound


# under -m slow: tests/test_parallel.py::test_synthesis_computed_ahead_makes_the_same_search runs the
# same seeded search from this example and target twice (serial, and computed ahead) in the default
# suite and compares the gains, the history and the counts
@pytest.mark.slow
def test_deterministic_same_seed_same_gains():
    cfg, st = settings.loads(failing_text(DET_BUDGET), source="h.yaml")
    runs = [search.optimise(search.Problem(cfg, st, quick=True)) for _ in range(2)]
    a, b = (vector.gains_to_vector(r.best.gains, log=False) for r in runs)
    np.testing.assert_array_equal(a, b)
    assert runs[0].history == runs[1].history
    assert (runs[0].n_linear, runs[0].n_roa) == (runs[1].n_linear, runs[1].n_roa)


def test_tuned_file_holds_the_gains_and_says_what_was_done(synthesised, tmp_path):
    text, cfg, st, res = synthesised
    out = tuned.write_tuned(tmp_path / "tuned.yaml", text, res)
    doc = out.read_text()
    assert doc.splitlines()[0] == "# expect: pass"
    assert "to maximise the smallest" in doc and "before" in doc and "after" in doc
    assert "#   smallest" in doc
    back = config.load(out)                       # the strict loader accepts it (synthesis: commented out)
    want = res.tuned_config
    assert back.gains == want.gains
    assert (back.vehicle, back.requirements, back.reference, back.thrust_max) == \
           (want.vehicle, want.requirements, want.reference, want.thrust_max)
    assert back.name == f"{cfg.name}-synth"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]   # no temporary left


# --------------------------------------------------------------------------- margins vs closed forms

def _pd_double_integrator(kp, kd):
    """Closed forms for L = (kd s + kp) / s^2: crossover w_c, phase margin [deg]; and the -3 dB
    bandwidth of T = kp / (s^2 + kd s + kp)."""
    wc = math.sqrt((kd**2 + math.sqrt(kd**4 + 4 * kp**2)) / 2)
    pm = math.degrees(math.atan2(kd * wc, kp))
    # |T| = -3 dB (python-control's drop, 10^(-3/20)):  (kp - w^2)^2 + kd^2 w^2 = 10^0.3 kp^2
    b = kd**2 - 2 * kp
    w2 = (-b + math.sqrt(b * b + 4 * kp**2 * (10**0.3 - 1))) / 2
    return pm, math.sqrt(w2)


def _hover_loop(gains, split="paper", thrust_max=None, thrust_min=None, moment_max=None):
    """The closed-loop spec of HUMMINGBIRD at hover with these gains."""
    from slung_ctrl import references
    from slung_ctrl.control import Cascade

    return Cascade(gains=gains, vehicle=HUMMINGBIRD, reference=references.hover(), split=split,
                   thrust_max=thrust_max, thrust_min=thrust_min, moment_max=moment_max, timing=None, plant=None)


@pytest.mark.parametrize("split", ["paper", "mass_weighted"])
def test_linear_margins_match_closed_forms(split):
    """Tier 1 and the vertical loop do not depend on the split: the same closed forms for both."""
    g = Gains(quad_attitude=(2500.0, 70.0), load_attitude=(4.0, 1.0), load_position=(0.05, 0.2))
    req = Requirements()
    cap = 120.0
    m = search.linear_margins(_hover_loop(g, split), req, inner_bandwidth_max=cap)
    pm1, bw1 = _pd_double_integrator(2500.0, 70.0)
    mass = HUMMINGBIRD.total_mass
    pmz, _ = _pd_double_integrator(0.05 / mass, 0.2 / mass)
    assert m["linear.hover.quad_attitude.phase_margin"] == pytest.approx((pm1 - 45) / 45, abs=PM_ATOL)
    assert m["linear.hover.load_position_vertical.phase_margin"] == pytest.approx((pmz - 45) / 45, abs=PM_ATOL)
    assert m["_inner_bandwidth"] == pytest.approx(bw1, rel=BW_RTOL)
    assert m["synth.inner_bandwidth"] == pytest.approx((cap - bw1) / bw1, rel=BW_RTOL)
    # hover closed loop: the eigenvalue margin is -max Re / decay_rate
    assert m["linear.closed_loop.max_real_eig"] == pytest.approx(-m["_max_real_eig"] / req.decay_rate)


def test_score_is_the_weighted_minimum():
    m = {"linear.hover.load_attitude.phase_margin": 0.3,
         "linear.hover.separation.load_attitude_over_load_position": 0.2,
         "roa.contains_region": 0.5, "_max_real_eig": -1.0}
    assert search.score_of(m, {}) == (pytest.approx(0.2), "linear.hover.separation.load_attitude_over_load_position")
    assert search.score_of(m, {"separation": 2.0}) == (pytest.approx(0.3), "linear.hover.load_attitude.phase_margin")
    assert search.score_of(m, {"region": 0.1})[0] == pytest.approx(0.05)
    m["linear.hover.load_position.gain_margin"] = float("nan")   # an unstable loop scores below every number
    assert search.score_of(m, {})[0] <= -1.0


# --------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("bound, words", [
    ("[]", "[low, high]"), ("[5.0]", "[low, high]"), ("[10.0, 1.0]", "inverted"), ("[2.0, 2.0]", "empty"),
    ("[0.0, 1.0]", "low end > 0"), ("[-1.0, 1.0]", "low end > 0"), ("fast", "finite number")])
def test_bad_bounds_one_line_error(bound, words, tmp_path):
    text = failing_text() + f"  bounds:\n    load_attitude: {{kp: {bound}}}\n"
    with pytest.raises(ConfigError) as e:
        settings.loads(text, source="g.yaml")
    msg = str(e.value)
    assert "\n" not in msg and words in msg and "synthesis.bounds.load_attitude.kp" in msg
    lineno = text.splitlines().index(f"    load_attitude: {{kp: {bound}}}") + 1
    assert msg.startswith(f"g.yaml:{lineno}:")


@pytest.mark.parametrize("bounds, words", [
    (((2.0, 1.0),) + ((1.0, 2.0),) * 5, "inverted"), (((0.0, 1.0),) + ((1.0, 2.0),) * 5, "low end > 0"),
    (((3.0, 3.0),) * 6, "nothing to search"), (((1.0, 2.0),) * 5, "6 pairs"), ((),  "6 pairs")])
def test_bad_bounds_in_the_api(bounds, words):
    with pytest.raises(ConfigError, match=words):
        settings.SynthesisSettings(bounds=bounds)


@pytest.mark.parametrize("extra, key", [
    ("  weights: {region: -1}\n", "synthesis.weights.region"),
    ("  weights: {speed: 1}\n", "synthesis.weights.speed"),
    ("  inner_bandwidth_max: 0\n", "synthesis.inner_bandwidth_max"),
    ("  objective: fastest\n", "synthesis.objective"),
    ("  sed: 1\n", "synthesis.sed")])
def test_bad_synthesis_keys(extra, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        settings.loads(failing_text() + extra, source="g.yaml")


@pytest.mark.parametrize("value", ["-1", "1.5", "many"])
def test_bad_shell_budget(value):
    text = failing_text().replace("roa: 2}", f"roa: 2, shell: {value}}}")
    assert f"shell: {value}" in text
    with pytest.raises(ConfigError, match=r"synthesis\.budget\.shell"):
        settings.loads(text, source="g.yaml")


def test_errors_outside_the_section_keep_their_line():
    text = failing_text().replace("cable_length: 1.0", "cable_length: -1.0")
    with pytest.raises(ConfigError) as e:
        settings.loads(text, source="g.yaml")
    assert str(e.value).startswith(f"g.yaml:{text.splitlines().index('  cable_length: -1.0       # l [m]') + 1}:")


@pytest.mark.parametrize("kind", ["missing_folder", "folder", "parent_is_file"])
def test_unwritable_output_one_line_exit_2_nothing_written(kind, tmp_path, capsys):
    src = tmp_path / "g.yaml"
    src.write_text(failing_text())
    (tmp_path / "f.txt").write_text("x")
    out = {"missing_folder": tmp_path / "no" / "t.yaml", "folder": tmp_path,
           "parent_is_file": tmp_path / "f.txt" / "t.yaml"}[kind]
    before = sorted(p.name for p in tmp_path.iterdir())
    with pytest.raises(ConfigError):
        synth_cli.synth_file(src, out, quick=True)
    assert synth_cli.main([str(src), "-o", str(out), "--quick"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "output" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_unreachable_target_one_line_exit_2_nothing_written(tmp_path, capsys):
    """The default 0.1 region of examples/hummingbird.yaml: no certificate within a small budget."""
    src = tmp_path / "g.yaml"
    src.write_text(EXAMPLE.read_text() + "synthesis:\n  budget: {linear: 24, roa: 1}\n")
    out = tmp_path / "tuned.yaml"
    out.write_text("old\n")
    assert synth_cli.main([str(src), "-o", str(out), "--quick", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unreachable target" in err[0] and "at roa." in err[0]
    assert out.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.yaml", "tuned.yaml"]


def test_format_gain_round_trips_through_yaml():
    import yaml
    for v in (900.0, 5208.0, 0.01024, 1e-5, 2.5e-7, 123400.0, 7.0, 900.123456789, 1.0 / 3.0, 1.234567e-9):
        for x in (v, vector.round_sig(np.array([v]))[0]):
            assert yaml.safe_load(tuned.format_gain(x)) == x


# --------------------------------------------------------------------------- the structural limit

def test_structural_limit_matches_independent_flatness():
    """sin(phi_Q - phi_L) of the flat nominal of a load sinusoid, from a sympy derivation of
    (1), (22)-(24) (p = -a/|a|, x_Q = x_L - l p, F = m_Q (xddot_Q + g e3) + m_L a), against the
    library's flatness map; and the limit where its maximum reaches 1."""
    veh = HUMMINGBIRD
    t, w, ax, az = sp.symbols("t w a_x a_z", real=True)
    g, mq, ml, l = veh.gravity, veh.quad_mass, veh.load_mass, veh.cable_length
    xl = sp.Matrix([ax * sp.sin(w * t), az * sp.sin(w * t)])
    a = xl.diff(t, 2) + sp.Matrix([0, g])
    p = -a / sp.sqrt(a.dot(a))
    xq = xl - l * p
    F = mq * (xq.diff(t, 2) + sp.Matrix([0, g])) + ml * a
    # p = [sin phi_L, -cos phi_L], F/|F| = [-sin phi_Q, cos phi_Q]: p x F/|F| = sin(phi_L - phi_Q)
    s = -(p[0] * F[1] - p[1] * F[0]) / sp.sqrt(F.dot(F))
    fn = sp.lambdify((t, w, ax, az), s, "numpy")
    for amp, f in (((0.5, 0.4), 0.5), ((0.25, 0.2), 0.6), ((0.5, 0.0), 0.45)):
        tt = np.linspace(0.0, 1.0 / f, 801)
        want = fn(tt, 2 * np.pi * f, *amp)
        got = tracking.asin_argument(veh, amp, f, tt)
        np.testing.assert_allclose(got, want, rtol=0, atol=FLAT_ATOL)
    lim = tracking.structural_limit(veh, (0.5, 0.4))
    tt = np.linspace(0.0, 1.0 / lim, 4001)
    # below the limit max |sin| < 1; just above it the nominal needs |phi_Q - phi_L| > 90 deg
    assert np.max(np.abs(fn(tt, 2 * np.pi * (lim - 1e-3), 0.5, 0.4))) < 1.0
    assert tracking.max_relative_angle(veh, (0.5, 0.4), lim + 1e-3) > np.pi / 2
    assert 0.55 < lim < 0.58


def test_uncertified_margin_is_graded_below_every_certificate():
    """No certificate: a margin in (-2, -1) that rises with the linear score (the compass search
    climbs out of an uncertifiable basin); any certificate, however small, scores above it."""
    from slung_ctrl.verify.roa import RoaCertificate

    none = RoaCertificate("not_certified")
    small = RoaCertificate("certified", region_factor=1e-6)
    req = Requirements()
    graded = [search.region_margins(none, req, s)["roa.certificate"] for s in (-50.0, -3.0, 0.0, 0.5, 40.0)]
    assert all(-2.0 < g < -1.0 for g in graded)
    assert all(a < b for a, b in zip(graded, graded[1:]))
    assert search.region_margins(small, req)["roa.contains_region"] > max(graded)


def test_no_sdp_where_the_linearisation_is_too_slow():
    """The LDI contains the hover linearisation, so a decay slower than the required rate rules
    the certificate out: scored without an SDP and without spending budget.roa."""
    cfg, st = settings.loads((ROOT / "examples" / "fail-unstable.yaml").read_text(), source="fail-unstable.yaml")
    prob = search.Problem(cfg, st, quick=True)
    slow = np.array([3600.0, 84.0, 4.0, 0.8, 0.02, 0.0005])       # k_d^x tiny: unstable tier 3
    ev = prob.full(slow)
    assert ev.margins["synth.linear_decay"] < 0 and prob.n_roa == 0
    assert ev.certificate.status == "not_certified" and -2.0 < ev.margins["roa.certificate"] < -1.0


# --------------------------------------------------------------------------- slow: the command line

@pytest.mark.slow
def test_cli_full_budget_writes_a_file_that_slung_verify_passes(tmp_path):
    from slung_ctrl import cli

    src = tmp_path / "g.yaml"
    src.write_text(EXAMPLE.read_text() + REACHABLE)
    out = tmp_path / "tuned.yaml"
    assert synth_cli.main([str(src), "-o", str(out), "--no-progress"]) == 0
    assert cli.main([str(out), "--no-progress"]) == 0


@pytest.mark.slow
def test_chirp_study_runs_and_reaches_the_structural_limit():
    import importlib.util
    path = ROOT / "analysis" / "synth_chirp_study.py"
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.main(["--quick", "--no-plot"])
    lim = out["structural_limit_hz"]
    assert 0.55 < lim["fig7:A40"] < 0.58 and 0.53 < lim["x-only:A40"] < 0.56
    for name in ("margins", "tracking"):
        rec = out["sets"][name]
        assert rec["gate"] == "pass"
        assert rec["fig7:A40.A"]["f_tracked_hz"] >= lim["fig7:A40"] - mod.LIMIT_SLACK
        assert rec["fig7:A40/2.A"]["f_tracked_hz"] >= mod.HALF_TARGET


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fail-slow-inner", "fail-phase-margin", "fail-unstable"])
def test_synthesis_from_each_failing_example_passes(tmp_path, name):
    """The issue's bar: from every failing example (as bundled, default synthesis settings) the
    tuned file passes the gate, and its smallest margin is above the start's. Not
    fail-region-too-large: since issue 11 it asks for 6 cm, beyond the shell certificate's reach
    in its budget and far beyond the LDI certificate that synthesis scores with."""
    from slung_ctrl import cli

    src = ROOT / "examples" / f"{name}.yaml"
    assert cli.main([str(src), "--quick", "--no-progress"]) == 1
    out = tmp_path / "tuned.yaml"
    assert synth_cli.main([str(src), "-o", str(out), "--quick", "--no-progress"]) == 0
    assert cli.main([str(out), "--quick", "--no-progress"]) == 0
    header = out.read_text().split("\nname:")[0]
    assert "before" in header and "after" in header


def test_mass_error_requirement_enters_the_score():
    """requirements.mass_error (by default 10 %, 0.1 m) adds (max_offset - dm_L g / k_p^x) /
    max_offset to the margins (closed form of slung_ctrl.verify.checks.mass_error_offset), and
    nothing when it is None."""
    from slung_ctrl.params import MassError
    from slung_ctrl.verify.checks import mass_error_offset

    req = Requirements(mass_error=None)
    g = Gains(quad_attitude=(3600.0, 84.0), load_attitude=(4.0, 0.8), load_position=(0.3, 0.6))
    assert Requirements().mass_error == MassError(load_fraction=0.1, max_offset=0.1)
    plain = search.linear_margins(_hover_loop(g), req, inner_bandwidth_max=100.0)
    assert "linear.hover.mass_error_offset" not in plain
    me = MassError(load_fraction=0.1, max_offset=0.1)
    m = search.linear_margins(_hover_loop(g), dataclasses.replace(req, mass_error=me), inner_bandwidth_max=100.0)
    want = (0.1 - 0.1 * HUMMINGBIRD.load_mass * HUMMINGBIRD.gravity / 0.3) / 0.1
    assert m["linear.hover.mass_error_offset"] == pytest.approx(want, rel=1e-12)
    assert mass_error_offset(HUMMINGBIRD, g, 0.1) == pytest.approx(0.1 * 0.09 * 9.81 / 0.3, rel=1e-12)
    assert search.group_of("linear.hover.mass_error_offset") == "stability"


@pytest.mark.slow
def test_synthesis_meets_a_mass_error_requirement(tmp_path):
    """From the mass-weighted example (offset 0.29 m for a 10 % heavier load) with a 10 cm bound:
    the tuned file passes, its k_p^x holds the offset below 10 cm."""
    from slung_ctrl import cli

    text = (ROOT / "examples" / "hummingbird-mass-weighted.yaml").read_text()
    text = text.replace("{kp: 0.9136, kd: 1.002}", "{kp: 0.3, kd: 0.6}", 1)   # the set before the offset gate
    text = text.replace("simulation:", "  mass_error: {load_fraction: 0.1, max_offset: 0.1}\nsimulation:", 1)
    text = text.replace(": 0.008 ", ": 0.002 ")
    text += "synthesis:\n  bounds:\n    load_position: {kp: [0.9, 9.0], kd: [0.3, 6.0]}\n"
    src = tmp_path / "g.yaml"
    src.write_text(text)
    assert cli.main([str(src), "--quick", "--no-progress"]) == 1
    out = tmp_path / "tuned.yaml"
    assert synth_cli.main([str(src), "-o", str(out), "--quick", "--no-progress"]) == 0
    assert cli.main([str(out), "--quick", "--no-progress"]) == 0
    cfg = config.load(out)
    assert 0.1 * cfg.vehicle.load_mass * cfg.vehicle.gravity / cfg.gains.load_position[0] < 0.1


def test_actuator_margins_come_from_the_spec():
    """linear_margins reads the actuator limits and the split from the closed-loop spec: the
    thrust margin is (f_max - max f) / f_max over the region's vertices, f from the spec's split."""
    from slung_ctrl.verify.closed_loop import NUMPY_OPS, hover_quantities
    from slung_ctrl.verify.roa import region_vertices

    req = Requirements()
    g = Gains(quad_attitude=(3600.0, 84.0), load_attitude=(4.0, 0.8), load_position=(0.3, 0.6))
    assert "synth.thrust_max" not in search.linear_margins(_hover_loop(g), req, inner_bandwidth_max=100.0)
    V = region_vertices(req.region)
    for split in ("paper", "mass_weighted"):
        m = search.linear_margins(_hover_loop(g, split, thrust_max=6.0, moment_max=0.5), req, inner_bandwidth_max=100.0)
        f = np.asarray(hover_quantities([V[:, i] for i in range(8)], HUMMINGBIRD, g, NUMPY_OPS, split).f)
        assert m["synth.thrust_max"] == pytest.approx((6.0 - f.max()) / 6.0, rel=1e-12)
        assert "synth.moment_max" in m and "synth.thrust_min" not in m


# --------------------------------------------------------------------------- the shell stage (issue 11)

def _beyond_ldi_text(shell: int) -> str:
    """hummingbird-certified.yaml asking for 9 mm / mm/s / mrad: beyond its LDI certificate's
    6.6 mm at any gains near it, within the shell certificate's reach (0.35 x the 0.1 box)."""
    text = (ROOT / "examples" / "hummingbird-certified.yaml").read_text()
    for key in ("load_position", "load_velocity", "load_angle", "quad_angle"):
        text, n = __import__("re").subn(rf"({key}): 0\.006\b", r"\1: 0.009", text)
        assert n == 1, key
    return text + f"synthesis:\n  budget: {{linear: 12, roa: 2, shell: {shell}}}\n"


def test_shell_stage_scores_finalists_with_the_gates_shell_certificate():
    """A region beyond the LDI certificate's reach: the LDI stage's best score is < 0 (its region
    margin binds: no candidate passes), and the shell stage's finalist passes it with the gate's
    own evidence, a shell certificate that contains the region and passed its independent
    re-check."""
    from slung_ctrl.verify.checks import ShellRegion

    cfg, st = settings.loads(_beyond_ldi_text(1), source="certified-9mm.yaml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = core.synthesise(cfg, st, quick=False, verify=False, roa_budget=30.0).search
    ldi_stage = [score for stage, score in res.history if stage == "roa"]
    assert ldi_stage and max(ldi_stage) < 0
    best = res.best
    assert best.stage == "shell" and best.score >= 0.0 and res.history[-1] == ("shell", best.score)
    assert isinstance(best.certificate, ShellRegion) and best.certificate.recheck["ok"]
    assert best.margins["roa.contains_region"] == pytest.approx(best.certificate.region_factor - 1.0)
    assert best.certificate.region_factor > 1.0


@pytest.mark.slow
def test_shell_stage_finalist_passes_the_gates_final_run():
    """The gate's final (full) run of the shell stage's winner reaches the same region: the shell
    budget is work, so the same search gives the same level, and the gate passes."""
    cfg, st = settings.loads(_beyond_ldi_text(1), source="certified-9mm.yaml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = core.synthesise(cfg, st, quick=False, roa_budget=30.0)
    assert res.passed
    region = res.after.region
    assert region.method == "shell"
    assert region.region_factor == pytest.approx(res.search.best.certificate.region_factor, rel=1e-12)
