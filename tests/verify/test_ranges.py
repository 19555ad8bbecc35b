"""Vehicle ranges (#12 part 1): parsing, the linear loops of a mismatched plant against the
numeric Jacobian of the nonlinear closed loop, the box's points, and the verdict over a box
against its vertex vehicles verified one at a time."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from slung_ctrl import Gains, Vehicle, config
from slung_ctrl.models import planar
from slung_ctrl.params import PLANT_PARAMETERS, PlantRange
from slung_ctrl.verify import checks, robust
from slung_ctrl.verify.montecarlo import plant_batch

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
NOMINAL = Vehicle(quad_mass=0.5, load_mass=0.09, cable_length=1.0, quad_inertia=0.0023)
GAINS_OF = {"paper": Gains(quad_attitude=(900.0, 60.0), load_attitude=(5.5, 1.25), load_position=(0.36, 0.33)),
            "mass_weighted": Gains(quad_attitude=(4801.0, 72.74), load_attitude=(10.95, 1.423),
                                   load_position=(0.9671, 1.052))}
POLE_RTOL = 1e-8      # tier-loop poles vs eigenvalues of the O(h^4) finite-difference Jacobian, / max |eig|
IDENTITY_TOL = 1e-12
RANK = {"pass": 0, "inconclusive": 1, "fail": 2}


def _with(text: str, key: str, new: str) -> str:
    lines = text.splitlines(keepends=True)
    for i, ln in enumerate(lines):
        if ln.strip().startswith(f"{key}:"):
            indent = ln[: len(ln) - len(ln.lstrip())]
            lines[i] = f"{indent}{key}: {new}\n"
            return "".join(lines)
    raise AssertionError(key)


# ------------------------------------------------------------------ parsing

def test_ranges_parse_into_a_plant_range_and_the_controller_keeps_the_nominal():
    text = (EXAMPLES / "hummingbird-robust.yaml").read_text()
    assert config.loads(text).plant is None
    t = _with(text, "load_mass", "{nominal: 0.09, range: [0.05, 0.15]}")
    t = _with(t, "quad_inertia", "{nominal: 0.0023, range: [0.002, 0.003]}")
    t = t.replace("  gravity: 9.81\n", "  gravity: 9.81\n  thrust_gain: {nominal: 1, range: [0.9, 1.1]}\n")
    cfg = config.loads(t)
    assert cfg.vehicle == NOMINAL
    assert cfg.plant == PlantRange(quad_mass=(0.5, 0.5), load_mass=(0.05, 0.15), cable_length=(1.0, 1.0),
                                   quad_inertia=(0.002, 0.003), thrust_gain=(0.9, 1.1))
    assert cfg.plant.uncertain == ("load_mass", "quad_inertia", "thrust_gain")
    assert checks.build_closed_loop(cfg).plant == cfg.plant
    # a single point that excludes the nominal; a plain thrust gain is a point
    c = config.loads(_with(text, "load_mass", "{nominal: 0.09, range: [0.15, 0.15]}"))
    assert c.vehicle.load_mass == 0.09 and c.plant.load_mass == (0.15, 0.15) and c.plant.uncertain == ()
    c = config.loads(text.replace("  gravity: 9.81\n", "  gravity: 9.81\n  thrust_gain: 0.95\n"))
    assert c.plant.thrust_gain == (0.95, 0.95)


@pytest.mark.parametrize("value,message", [
    ("{nominal: 0.09, range: [0.15, 0.05]}", "vehicle.load_mass.range must have lo <= hi"),
    ("{nominal: 0.09, range: [0, 0.05]}", "vehicle.load_mass.range must be > 0"),
    ("{nominal: 0.09, range: [.nan, 0.1]}", "vehicle.load_mass.range must be a finite number"),
    ("{nominal: 0.09, range: [.inf, .inf]}", "vehicle.load_mass.range must be a finite number"),
    ("{nominal: 0.09, range: [0.1]}", "vehicle.load_mass.range must be a list"),
    ("{nominal: 0.09}", "vehicle.load_mass.range is required"),
    ("{range: [0.1, 0.2]}", "vehicle.load_mass.nominal is required"),
    ("{nominal: -1, range: [0.1, 0.2]}", "vehicle.load_mass.nominal must be > 0"),
    ("{nominal: 0.09, range: [0.1, 0.2], spread: 1}", "vehicle.load_mass.spread: unknown key"),
])
def test_bad_ranges_are_one_line_errors_naming_file_line_and_key(value, message):
    text = (EXAMPLES / "hummingbird-robust.yaml").read_text()
    line = next(i for i, ln in enumerate(text.splitlines(), 1) if ln.strip().startswith("load_mass:"))
    with pytest.raises(config.ConfigError) as err:
        config.loads(_with(text, "load_mass", value), source="g.yaml")
    msg = str(err.value)
    assert msg.startswith(f"g.yaml:{line}: ") and message in msg and "\n" not in msg


def test_thrust_gain_nominal_must_be_one():
    text = (EXAMPLES / "hummingbird-robust.yaml").read_text()
    with pytest.raises(config.ConfigError, match="vehicle.thrust_gain.nominal must be 1"):
        config.loads(text.replace("  gravity: 9.81\n", "  gravity: 9.81\n  thrust_gain: {nominal: 1.1, range: [1, 1.2]}\n"))


# ------------------------------------------------------------------ linear loops of a mismatched plant

PLANTS = [({}, 1.0), ({"load_mass": 0.15, "quad_mass": 0.45, "cable_length": 0.7, "quad_inertia": 0.003}, 1.1),
          ({"load_mass": 0.05}, 0.9), ({"quad_inertia": 0.0015, "cable_length": 1.4}, 1.0)]


@pytest.mark.parametrize("split", ["paper", "mass_weighted"])
@pytest.mark.parametrize("plant_kw,kf", PLANTS)
def test_mismatched_loops_have_the_poles_of_the_nonlinear_closed_loop(split, plant_kw, kf):
    """The closed-loop poles of the horizontal and vertical tier-3 loops (which hold the inner
    tiers) are the eigenvalues of the numeric Jacobian of planar.rhs(plant) under
    cascade.control(nominal) at the mismatched equilibrium; and the inner tiers' loops are
    the ones of that plant (kappa', J_Q ratio)."""
    plant = dataclasses.replace(NOMINAL, **plant_kw)
    gains = GAINS_OF[split]
    loops, eq = robust.mismatched_loops(plant, NOMINAL, gains, split=split, thrust_gain=kf, backend="numpy")
    J, _ = robust.mismatched_jacobian(plant, NOMINAL, gains, split=split, thrust_gain=kf)
    ev = np.sort_complex(np.linalg.eigvals(J))
    poles = np.sort_complex(np.concatenate([np.roots(loops["load_position"].T_den),
                                            np.roots(loops["load_position_vertical"].T_den)]))
    assert np.abs(ev - poles).max() <= POLE_RTOL * np.abs(ev).max()
    # the tier-1 loop: s^2 + (J/J') (k_d s + k_p)
    r = NOMINAL.quad_inertia / plant.quad_inertia
    np.testing.assert_allclose(loops["quad_attitude"].T_den, [1.0, r * gains.quad_attitude[1], r * gains.quad_attitude[0]],
                               rtol=IDENTITY_TOL)


@pytest.mark.parametrize("split", ["paper", "mass_weighted"])
def test_matched_plant_loops_are_the_nominal_loops(split):
    from slung_ctrl.verify import linear

    gains = GAINS_OF[split]
    loops, _ = robust.mismatched_loops(NOMINAL, NOMINAL, gains, split=split, backend="numpy")
    ref = linear.tier_loops(NOMINAL, gains, split=split, backend="numpy")
    for k in ref:
        np.testing.assert_allclose(loops[k].L_den, ref[k].L_den, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(loops[k].L_num, ref[k].L_num, rtol=1e-9, atol=1e-12)


def test_thrust_gain_folds_into_the_masses():
    rng = np.random.default_rng(0)
    X = 0.3 * rng.standard_normal((16, 8))
    u = np.abs(rng.standard_normal((16, 2))) * 5.0
    pr = PlantRange(quad_mass=(0.5, 0.5), load_mass=(0.09, 0.09), cable_length=(1.0, 1.0),
                    quad_inertia=(0.0023, 0.0023), thrust_gain=(0.8, 1.2))
    pts = np.tile(pr.lo, (16, 1))
    pts[:, 4] = np.linspace(0.8, 1.2, 16)
    veh = plant_batch(pr, pts, NOMINAL)
    a = planar.rhs(X, u * np.stack([pts[:, 4], np.ones(16)], axis=1), NOMINAL)
    np.testing.assert_allclose(planar.rhs(X, u, veh), a, rtol=1e-12, atol=1e-12)


def test_box_grid_holds_every_vertex_and_the_refinement_stays_in_the_box():
    pr = PlantRange(quad_mass=(0.4, 0.6), load_mass=(0.05, 0.15), cable_length=(1.0, 1.0),
                    quad_inertia=(0.002, 0.003), thrust_gain=(1.0, 1.0))
    grid = robust.range_grid(pr)
    assert grid.shape == (27, len(PLANT_PARAMETERS))
    for v in np.stack(np.meshgrid(*[[lo, hi] for lo, hi in zip(pr.lo[[0, 1, 3]], pr.hi[[0, 1, 3]])],
                                  indexing="ij"), -1).reshape(-1, 3):
        assert np.any(np.all(np.isclose(grid[:, [0, 1, 3]], v, rtol=0, atol=1e-15), axis=1))
    fine = robust.refine_grid(pr, grid[0])
    assert np.all(fine >= pr.lo - 1e-15) and np.all(fine <= pr.hi + 1e-15) and len(fine) == 8


# ------------------------------------------------------------------ the gate over a box

def _verdict_and_checks(text, quick=True):
    from slung_ctrl.verify import output

    rep = checks.run(config.loads(text), quick=quick)
    doc = output.json_document([rep], multi=False)   # strict JSON (no NaN/inf) with the range record
    assert ("range" in doc["linear"]) == (config.loads(text).plant is not None)
    got = {c.id: c for c in rep.checks}
    # a region row passes under a range only on the certificate over the box, re-checked at every vertex
    if any(c.status == "pass" for k, c in got.items() if k.startswith("roa.")):
        assert rep.region.over_range["vertex_recheck"]["ok"] and "box of plants" in got["roa.certificate"].detail
    return rep.verdict, got


def test_single_point_range_gates_its_offset_and_the_region_never_passes():
    """A 0.15 kg plant under a controller that believes 0.09 kg: the range offset row is that
    plant's hover offset (closed form 0.06 g / k_p^x); the region rows are not passes."""
    text = _with((EXAMPLES / "hummingbird-robust.yaml").read_text(), "load_mass", "{nominal: 0.09, range: [0.15, 0.15]}")
    cfg = config.loads(text)
    lin, _ = checks._linear_checks(cfg, checks.build_closed_loop(cfg), None, quick=True)
    got = {c.id: c for c in lin}
    kp = cfg.gains.load_position[0]
    assert got["linear.range.hover.offset"].value == pytest.approx(0.06 * 9.81 / kp, rel=1e-9)
    assert got["linear.range.hover.offset"].status == "fail" and got["linear.range.hover.offset"].required
    assert not got["linear.hover.load_attitude.phase_margin"].required
    assert got["linear.range.hover.load_attitude.phase_margin"].required
    assert "load_mass" not in got["linear.range.hover.offset"].detail  # no uncertain parameter: "the single plant"


def _range_bar(path: Path, quick: bool, horizon: float | None = None):
    text = path.read_text()
    if horizon is not None:     # shorter Monte-Carlo runs (the same runs for the box and its vertices)
        text = _with(text, "simulation", f"{{samples: 2000, horizon: {horizon}, seed: 0}}")
    verdicts = {}
    for rng in ("[0.05, 0.15]", "[0.05, 0.05]", "[0.15, 0.15]"):
        verdicts[rng], got = _verdict_and_checks(_with(text, "load_mass", f"{{nominal: 0.09, range: {rng}}}"), quick)
    box = verdicts.pop("[0.05, 0.15]")
    assert RANK[box] >= max(RANK[v] for v in verdicts.values()), (path.name, box, verdicts)
    return box, verdicts


def test_box_verdict_is_never_better_than_its_vertices():
    # the verdicts come from the linear and region rows; 1 s Monte-Carlo runs (not --quick's 5 s)
    # keep the default suite short, the slow test below runs every example as written
    box, vertices = _range_bar(EXAMPLES / "hummingbird-robust.yaml", quick=True, horizon=1.0)
    assert box in ("fail", "inconclusive")


@pytest.mark.slow
@pytest.mark.parametrize("quick", [True, False], ids=["quick", "full"])
@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.yaml")), ids=lambda p: p.name)
def test_box_verdict_is_never_better_than_its_vertices_on_every_example(path, quick):
    """The bar on every example: load_mass {nominal 0.09, range [0.05, 0.15]} against its two
    vertex vehicles [0.05, 0.05] and [0.15, 0.15] verified one at a time (``-s`` prints them)."""
    box, vertices = _range_bar(path, quick=quick)
    print(f"\n{path.name} ({'quick' if quick else 'full'}): box {box}; vertices {vertices}")


def test_range_figure_plots_the_verified_margins():
    """The report's range figure draws, per tier, the phase margins that the verification
    computed for each plant of the box (worst plant first), and the offsets; the range record is
    JSON."""
    import json

    from slung_ctrl.report import figures

    text = _with((EXAMPLES / "hummingbird-robust.yaml").read_text(), "load_mass", "{nominal: 0.09, range: [0.05, 0.15]}")
    cfg = config.loads(text)
    _, lin = checks._linear_checks(cfg, checks.build_closed_loop(cfg), None, quick=True)
    rng = json.loads(json.dumps(lin["range"]))
    assert rng["uncertain"] == ["load_mass"] and len(rng["points"]) == 3 + 1 and rng["grid_points"] == 3
    req = {"phase_margin_deg": 45.0, "gain_margin_db": 6.0, "mass_error": {"load_fraction": 0.1, "max_offset": 0.1}}
    fig = figures.range_margins_figure(rng, req, title="t")
    pm_ax, _, off_ax = fig.axes[:3]
    pts = sorted(rng["points"], key=lambda r: r["min_margin"])
    want = [r["values"]["hover.load_attitude.phase_margin"] for r in pts]
    line = next(ln for ln in pm_ax.get_lines() if ln.get_label() == figures.TIER_LABELS["load_attitude"])
    np.testing.assert_allclose(line.get_ydata(), want, rtol=IDENTITY_TOL)
    np.testing.assert_allclose(off_ax.get_lines()[0].get_ydata(), [r["values"]["hover.offset"] for r in pts],
                               rtol=IDENTITY_TOL)
    assert rng["worst"]["hover.offset"]["parameters"]["load_mass"] == 0.15


@pytest.mark.slow
def test_a_passing_box_is_no_better_than_its_vertices():
    """The bar where the box can pass (its certificate over the range holds): cable_length
    {nominal 1.0, range [0.9, 1.1]} on hummingbird-certified.yaml against the vertex vehicles
    [0.9, 0.9] and [1.1, 1.1] verified one at a time (quick mode)."""
    text = (EXAMPLES / "hummingbird-certified.yaml").read_text()
    verdicts = {}
    for rng in ("[0.9, 1.1]", "[0.9, 0.9]", "[1.1, 1.1]"):
        verdicts[rng], got = _verdict_and_checks(_with(text, "cable_length", f"{{nominal: 1.0, range: {rng}}}"), True)
    box = verdicts.pop("[0.9, 1.1]")
    print(f"\nhummingbird-certified.yaml, cable_length: box {box}; vertices {verdicts}")
    assert RANK[box] >= max(RANK[v] for v in verdicts.values()), (box, verdicts)
