"""Every analysis/ script runs, and reproduces what it claims."""

import importlib.util
from pathlib import Path

import pytest

ANALYSIS = Path(__file__).resolve().parents[1] / "analysis"


def load(rel: str):
    path = ANALYSIS / rel
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_fig3_open_loop_follows_plan():
    """Issue bar: open-loop simulation with the flatness feedforward follows the plan to < 1e-6 m over 5 s."""
    out = load("fig3_openloop3d.py").run(dt=2e-3, plot=False)
    assert out["duration_s"] >= 5.0
    assert out["max_load_deviation_m"] < 1e-6
    assert out["max_quad_deviation_m"] < 1e-6


def test_fig3_writes_figure():
    mod = load("fig3_openloop3d.py")
    assert mod.main(["--dt", "5e-3"]) == 0
    assert (mod.REPORTS / "fig3_openloop3d.png").stat().st_size > 10_000


@pytest.mark.parametrize("script,args", [("bench/bench_trajectory.py", ["--repeats", "1"]),
                                         pytest.param("bench/bench_ranges.py", ["--repeats", "1", "--quick"],
                                                      marks=pytest.mark.slow),
                                         pytest.param("bench/bench_workers.py", ["--mode", "quick", "--files", "2"],
                                                      marks=pytest.mark.slow)])
def test_bench_scripts_run(script, args):
    assert load(script).main(args) == 0


def test_bench_rhs_runs():
    """The script runs, and the batched call beats the Python loop it replaces by a wide margin
    (a lost vectorisation would show here; the absolute rate is the benchmark's business)."""
    out = load("bench/bench_rhs.py").main()
    assert out["rate"] > 20 * out["loop_rate"]
