"""The loop-shape gate (#12 part 2) and the sampled controller's linear analysis (#12 part 3)."""

from pathlib import Path

import numpy as np
import pytest

from slung_ctrl import ConfigError, config
from slung_ctrl.verify import checks, linear, loopshape, sampled

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
CERTIFIED = (EXAMPLES / "fail-mass-error.yaml").read_text()  # the gains the figures were measured on (paper split)
DISK_TOL = 1e-9          # exact loop shape vs python-control on a grid holding the worst frequency
SAMPLED_REL_TOL = 0.02   # the bar: 1 kHz, zero delay, within 2 % of the continuous loop
ATTITUDE_HOLD_REL_TOL = 0.05  # the attitude tier's figures at 1 kHz: the hold's w_c T/2 costs ~4 % of its PM


def _lin(text, source="g.yaml"):
    from slung_ctrl.flatness import planar as flat

    cfg = config.loads(text, source)
    loop = checks.build_closed_loop(cfg)
    t = np.linspace(0, 1, 3)
    flag = flat.flag(loop.reference.flat(t), cfg.vehicle, t=t)
    rows, out = checks._linear_checks(cfg, loop, flag)
    return cfg, loop, {r.id: r for r in rows}, out


def _with(text, requirements="", controller=""):
    if requirements:
        text = text.replace("requirements:\n", "requirements:\n" + requirements)
    if controller:
        text += f"controller: {controller}\n"
    return text


def test_loop_shape_rows_are_info_without_requirements():
    _, _, rows, out = _lin(CERTIFIED)
    for tier in ("quad_attitude", "load_attitude", "load_position", "load_position_vertical"):
        for key in ("disk_gain_margin", "disk_phase_margin", "sensitivity_peak", "comp_sensitivity_peak",
                    "delay_margin"):
            r = rows[f"linear.hover.{tier}.{key}"]
            assert r.status == "info" and not r.required and np.isfinite(r.value)
        assert out["points"]["hover"]["tiers"][tier]["loop_shape"]["disk"]["alpha"] > 0
    assert out["timing"] is None


def test_gate_json_disk_margins_equal_python_control_per_tier():
    ct = pytest.importorskip("control")
    cfg, loop, _, out = _lin(CERTIFIED)
    loops = linear.tier_loops(loop.vehicle, loop.gains, split=loop.split)
    for tier, tl in loops.items():
        js = out["points"]["hover"]["tiers"][tier]["loop_shape"]
        w = js["disk"]["w"]
        grid = np.logspace(-3, 5, 4001)
        if isinstance(w, float) and w > 0:
            grid = np.unique(np.concatenate([grid, [w]]))
        alpha, gdb, pdeg = ct.disk_margins(tl.L, grid, skew=0.0)
        np.testing.assert_allclose(js["disk"]["alpha"], float(alpha), rtol=DISK_TOL)
        np.testing.assert_allclose(js["disk"]["gain_db"], float(gdb), rtol=DISK_TOL)
        np.testing.assert_allclose(js["disk"]["phase_deg"], float(pdeg), rtol=DISK_TOL)
        # Ms from python-control's frequency response: never above the exact peak, equal at its frequency
        S = 1 / (1 + tl.L)
        assert np.abs(S(1j * grid)).max() <= js["ms"] * (1 + DISK_TOL)
        if isinstance(js["ms_w"], float):
            np.testing.assert_allclose(abs(S(1j * js["ms_w"])), js["ms"], rtol=DISK_TOL)


def test_requirements_gate_both_ways():
    _, _, rows, _ = _lin(CERTIFIED)
    ms = rows["linear.hover.quad_attitude.sensitivity_peak"].value
    pdeg = min(rows[f"linear.hover.{t}.disk_phase_margin"].value for t in
               ("quad_attitude", "load_attitude", "load_position", "load_position_vertical"))
    dmin = min(rows[f"linear.hover.{t}.delay_margin"].value for t in
               ("quad_attitude", "load_attitude", "load_position", "load_position_vertical"))
    worst_ms = max(rows[f"linear.hover.{t}.sensitivity_peak"].value for t in
                   ("quad_attitude", "load_attitude", "load_position", "load_position_vertical"))
    assert ms >= 1.0
    ok = (f"  disk_margin: {{phase_deg: {pdeg * 0.999}}}\n  sensitivity_peak: {worst_ms * 1.001}\n"
          f"  delay_margin: {dmin * 0.999}\n")
    _, _, rows_ok, _ = _lin(_with(CERTIFIED, ok))
    gate = [r for r in rows_ok.values() if r.id.endswith(("disk_phase_margin", ".sensitivity_peak", "delay_margin"))]
    assert gate and all(r.required and r.status == "pass" for r in gate)
    assert all(not r.required for r in rows_ok.values() if r.id.endswith("disk_gain_margin"))  # gain_db not given
    bad = (f"  disk_margin: {{phase_deg: {pdeg * 1.001}, gain_db: 1}}\n  sensitivity_peak: {worst_ms * 0.999}\n"
           f"  delay_margin: {dmin * 1.001}\n")
    _, _, rows_bad, _ = _lin(_with(CERTIFIED, bad))
    for key in ("disk_phase_margin", ".sensitivity_peak", "delay_margin"):
        assert sum(r.status == "fail" for r in rows_bad.values() if r.id.endswith(key)) >= 1, key
    assert all(r.status == "pass" and r.required for r in rows_bad.values() if r.id.endswith("disk_gain_margin"))


@pytest.mark.parametrize("req,key,what", [
    ("  disk_margin: {phase: 30}\n", "requirements.disk_margin.phase", "unknown key (did you mean 'phase_deg'?)"),
    ("  disk_margin: {}\n", "requirements.disk_margin", "needs gain_db or phase_deg"),
    ("  disk_margin: {phase_deg: 120}\n", "requirements.disk_margin.phase_deg", "must be <= 90"),
    ("  disk_margin: {gain_db: -1}\n", "requirements.disk_margin.gain_db", "must be > 0"),
    ("  sensitivity_peak: 0.9\n", "requirements.sensitivity_peak", "must be > 1"),
    ("  delay_margin: fast\n", "requirements.delay_margin", "must be a finite number"),
])
def test_requirement_errors_name_file_line_and_key(req, key, what):
    text = _with(CERTIFIED, req)
    with pytest.raises(ConfigError) as exc:
        config.loads(text, "gains.yaml")
    msg = str(exc.value)
    line = next(i + 1 for i, s in enumerate(text.splitlines()) if s == req.rstrip("\n"))
    assert msg.startswith(f"gains.yaml:{line}: {key}"), msg
    assert what in msg and "\n" not in msg


@pytest.mark.parametrize("ctl,key,what", [
    ("{rate_hz: 0}", "controller.rate_hz", "must be > 0"),
    ("{rate_hz: 500, delay_s: -0.001}", "controller.delay_s", "must be >= 0"),
    ("{rate_hz: 500, pade_order: 9}", "controller.pade_order", "1..8"),
    ("{delay_s: 0.003}", "controller.delay_s", "needs controller.rate_hz"),
    ("{rate: 500}", "controller.rate", "unknown key"),
])
def test_controller_timing_errors(ctl, key, what):
    with pytest.raises(ConfigError) as exc:
        config.loads(_with(CERTIFIED, controller=ctl), "gains.yaml")
    msg = str(exc.value)
    assert key in msg and what in msg and msg.startswith("gains.yaml:"), msg


def test_controller_timing_is_carried_by_the_spec():
    cfg = config.loads(_with(CERTIFIED, controller="{split: paper, rate_hz: 500, delay_s: 0.003}"), "g.yaml")
    assert cfg.timing.rate_hz == 500.0 and cfg.timing.delay_s == 0.003 and cfg.timing.pade_order == 4
    assert checks.build_closed_loop(cfg).timing == cfg.timing
    assert config.loads(CERTIFIED, "g.yaml").timing is None


def test_1khz_zero_delay_agrees_with_the_continuous_loop():
    """Same verdict, every margin within 2 %, except the attitude PM, which loses the hold's exact
    w_c T/2 (tests/verify/test_sampled.py shows the exact ZOH discretisation loses the same)."""
    _, _, cont, _ = _lin(CERTIFIED)
    _, loop, samp, out = _lin(_with(CERTIFIED, controller="{rate_hz: 1000, delay_s: 0}"))
    assert out["timing"]["rate_hz"] == 1000.0
    assert [r.id for r in cont.values()] == [r.id for r in samp.values()]
    for rid, c in cont.items():
        s = samp[rid]
        assert (s.status == "fail") == (c.status == "fail"), rid
        if not np.isfinite(c.value) or rid.endswith((".stable", "max_real_eig", "mass_error_offset")):
            continue
        if rid == "linear.hover.quad_attitude.phase_margin":
            wc = float(cont[rid].detail.split("crossover ")[1].split(" ")[0])
            hold_cost = np.degrees(wc * loop.timing.period / 2)
            assert abs((c.value - s.value) - hold_cost) < 0.05 * hold_cost, (c.value, s.value, hold_cost)
            continue
        if ".quad_attitude." in rid or "quad_attitude_over" in rid:
            # the attitude tier's other figures carry the same hold cost (about 4 % of its PM):
            # measured 2.5 % (disk PM) to 4.4 % (Ms), its bandwidth ratio 2.2 %
            assert abs(s.value - c.value) <= ATTITUDE_HOLD_REL_TOL * abs(c.value), (rid, c.value, s.value)
            continue
        assert abs(s.value - c.value) <= SAMPLED_REL_TOL * abs(c.value), (rid, c.value, s.value)


def test_1khz_zero_delay_agrees_within_2_percent_where_the_hold_costs_less():
    """The bar itself, on a loop whose attitude crossover lets it hold: the hold's phase lag at
    crossover is w_c T / 2 (41.2 rad/s: 1.18 deg of a 76.3 deg PM, 1.5 %), so at 1 kHz every
    linear figure of every tier stays within 2 % and every verdict agrees. (At w_c = 89 rad/s, as
    in the shipped hummingbird gains, the same lag is 5 % of the PM: the test above.)"""
    text = (EXAMPLES / "fail-slow-inner.yaml").read_text()
    _, _, cont, _ = _lin(text)
    _, loop, samp, _ = _lin(_with(text, controller="{rate_hz: 1000, delay_s: 0}"))
    wc = float(cont["linear.hover.quad_attitude.phase_margin"].detail.split("crossover ")[1].split(" ")[0])
    assert np.degrees(wc * loop.timing.period / 2) < SAMPLED_REL_TOL * cont["linear.hover.quad_attitude.phase_margin"].value
    compared = 0
    for rid, c in cont.items():
        s = samp[rid]
        assert (s.status == "fail") == (c.status == "fail"), rid
        if not np.isfinite(c.value) or rid.endswith((".stable", "max_real_eig", "mass_error_offset")):
            continue
        assert abs(s.value - c.value) <= SAMPLED_REL_TOL * abs(c.value), (rid, c.value, s.value)
        compared += 1
    assert compared >= 20, compared


def test_100hz_10ms_fails_the_attitude_tier():
    _, _, rows, out = _lin(_with(CERTIFIED, controller="{rate_hz: 100, delay_s: 0.010}"))
    pm, st = rows["linear.hover.quad_attitude.phase_margin"], rows["linear.hover.quad_attitude.stable"]
    assert pm.status == "fail" or st.status == "fail"
    assert "100 Hz" in pm.detail and "effective delay 15 ms" in pm.detail
    assert out["timing"]["effective_delay_s"] == pytest.approx(0.015)


def test_sampled_controller_passes_only_on_the_sampled_certificate():
    """1 kHz passes every linear check; the region rows are the sampled loop's own certificate
    (:mod:`slung_ctrl.verify.sampled_roa`, input delay h in [0, 1] ms), never the continuous
    one, and on it the verdict passes (it was inconclusive while only the continuous loop had a
    certificate)."""
    # the offset gate (which these old gains fail) is lifted: the verdict is the certificate's
    # (1 s Monte-Carlo runs: their verdict is not what is checked here, only that they ran sampled)
    text = CERTIFIED.replace("simulation: {samples: 2000, horizon: 20.0, seed: 0}", "simulation: {samples: 2000, horizon: 1.0, seed: 0}")
    assert text != CERTIFIED
    cfg = config.loads(_with(text, "  mass_error: {max_offset: 100}\n", controller="{rate_hz: 1000, delay_s: 0}"),
                       "g.yaml")
    rep = checks.run(cfg, quick=True)
    roa = [c for c in rep.checks if c.id.startswith("roa.")]
    assert roa and all(c.status == "pass" and "continuous loop only" not in c.detail for c in roa)
    assert "sampled loop (1000 Hz" in next(c for c in roa if c.id == "roa.certificate").detail
    assert rep.region.method == "sampled_lkf" and rep.region.timing["h_max_s"] == pytest.approx(0.001)
    assert rep.region.lyapunov_P is not None and "sampled loop" in rep.region.sampled_controller
    assert rep.verdict == "pass"
    assert rep.settings.controller["timing"]["rate_hz"] == 1000.0
    assert rep.linear.timing["delay_s"] == 0.0
    mc = next(c for c in rep.checks if c.id == "mc.inside")
    assert "sampled controller (1000 Hz" in mc.detail


def test_nyquist_disk_touches_each_tier_loop_at_the_worst_frequency():
    """The report's exclusion disk is the image of the disk gain interval under f -> -1/f:
    every L(jw) stays outside it and touches it at the worst frequency."""
    pytest.importorskip("matplotlib")
    from slung_ctrl.report.figures import disk_exclusion, frequency_response, nyquist_figure

    _, loop, _, out = _lin(CERTIFIED)
    tiers = out["points"]["hover"]["tiers"]
    loops = linear.tier_loops(loop.vehicle, loop.gains, split=loop.split)
    for name, tl in loops.items():
        d = tiers[name]["loop_shape"]["disk"]
        c, r = disk_exclusion(d["gamma_min"], d["gamma_max"])
        w = np.geomspace(1e-3, 1e5, 20001)
        dist = np.abs(frequency_response(tl.L, w) - c)
        assert dist.min() >= r * (1 - 1e-9), name
        if isinstance(d["w"], float) and d["w"] > 0:
            assert abs(abs(frequency_response(tl.L, np.array([d["w"]]))[0] - c) - r) <= 1e-7 * r, name
    fig = nyquist_figure(loops, tiers, title="t")
    assert len([ax for ax in fig.axes if ax.get_visible()]) == 4


def test_quick_linear_stage_with_loop_shapes_and_timing_needs_no_python_control():
    import subprocess
    import sys

    code = ("import sys, numpy as np\n"
            "from slung_ctrl import config\n"
            "from slung_ctrl.verify import checks\n"
            "from slung_ctrl.flatness import planar as flat\n"
            f"cfg = config.loads(open({str(EXAMPLES / 'fail-mass-error.yaml')!r}).read() + "
            "'controller: {rate_hz: 500, delay_s: 0.003}\\n', 'g.yaml')\n"
            "loop = checks.build_closed_loop(cfg)\n"
            "t = np.linspace(0, 1, 3)\n"
            "rows, out = checks._linear_checks(cfg, loop, flat.flag(loop.reference.flat(t), cfg.vehicle, t=t), True)\n"
            "assert any(r.id.endswith('disk_phase_margin') for r in rows)\n"
            "print('control' in sys.modules)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "False", r.stderr
