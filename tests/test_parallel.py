"""Scale-out (``slung_ctrl.parallel``, ``slung-verify --workers/--scheduler``): the results do not
depend on the executor, failures are never a pass, Ctrl-C leaves no output, progress on a TTY.

The cluster tests start a real ``distributed.LocalCluster`` of 2 processes on the loopback
interface (no dashboard) once per module, and compare the JSON bytes of cluster runs with the
serial ones; they are skipped when Dask (the ``cluster`` extra) is not installed.
"""

from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from slung_ctrl import cli, parallel
from slung_ctrl.config import load
from slung_ctrl.verify import checks, montecarlo, output

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
PAIR = ("hummingbird-certified.yaml", "fail-mass-error.yaml")   # a pass with Monte Carlo, and a fail
MC_HORIZON = 0.5        # [s] the short Monte-Carlo runs of the sharding test
CLUSTER_STARTUP = 60.0  # [s] patience for the local cluster's workers


def run_cli(argv: list[str]) -> int:
    return cli.main([str(a) for a in argv])


# --------------------------------------------------------------------------- block seeding

def test_block_seeds_depend_on_seed_stream_and_index_only():
    assert [blk.size for blk in parallel.sample_blocks(2000, 0, "inside")] == [parallel.BLOCK_SIZE, 2000 - parallel.BLOCK_SIZE]
    a = parallel.sample_blocks(1000, 7, "inside", size=256)
    b = parallel.sample_blocks(300, 7, "inside", size=256)
    assert [blk.size for blk in a] == [256, 256, 256, 232] and [blk.size for blk in b] == [256, 44]
    assert a[0].rng().random(5).tolist() == b[0].rng().random(5).tolist()    # fewer blocks: same first block
    assert a[1].rng().random(5).tolist() == b[1].rng().random(5).tolist()
    # the documented construction: child STREAMS[stream] of SeedSequence(seed), then child i
    ref = np.random.SeedSequence(7).spawn(len(parallel.STREAMS))[parallel.STREAMS["inside"]].spawn(4)
    for blk, ss in zip(a, ref):
        np.testing.assert_array_equal(blk.seed.generate_state(4), ss.generate_state(4))
    others = [parallel.sample_blocks(300, 7, "range", size=256)[0], parallel.sample_blocks(300, 8, "inside", size=256)[0],
              a[1]]
    draws = {tuple(blk.rng().random(3)) for blk in [a[0], *others]}
    assert len(draws) == 4                                               # streams, seeds, blocks differ
    assert sum(blk.size for blk in parallel.sample_blocks(1, 0, "probe")) == 1
    with pytest.raises(ValueError, match="stream"):
        parallel.sample_blocks(10, 0, "outside")


class ShardedExecutor:
    """Runs the blocks in ``shards`` interleaved groups, last group first (as workers would
    finish them in any order): the results must still come out in block order."""

    def __init__(self, shards: int):
        self.workers = shards

    def map(self, fn, items, *, labels, on_done=None):
        items = list(items)
        out = [None] * len(items)
        for shard in reversed(range(self.workers)):
            for i in range(shard, len(items), self.workers):
                out[i] = fn(items[i])
                if on_done:
                    on_done(i, out[i])
        return out


@pytest.fixture(scope="module")
def certified():
    cfg = load(EXAMPLES / PAIR[0])
    loop = checks.build_closed_loop(cfg)
    cert = checks.certify(loop, cfg.requirements.region, cfg.requirements.decay_rate, **checks.roa_settings(True))
    assert cert.certified
    return cert, loop


def test_monte_carlo_does_not_depend_on_the_number_of_shards(certified):
    cert, loop = certified
    kw = dict(samples=600, horizon=MC_HORIZON, seed=3, block_size=256)
    runs = []
    serial = montecarlo.inside_check(cert, loop, **kw, on_done=runs.append)
    assert runs == [256, 256, 88] and serial["blocks"] == 3 and serial["interior"] == 300
    for shards in (2, 5):
        assert montecarlo.inside_check(cert, loop, **kw, executor=ShardedExecutor(shards)) == serial
    probe = montecarlo.probe_beyond(cert, loop, horizon=MC_HORIZON, seed=3, shell_samples=50, block_size=256)
    assert montecarlo.probe_beyond(cert, loop, horizon=MC_HORIZON, seed=3, shell_samples=50, block_size=256,
                                   executor=ShardedExecutor(2)) == probe


@pytest.mark.parametrize("shell_samples", [20, 50, 100])
def test_probe_blocks_hold_the_shells_then_the_rays(certified, shell_samples):
    """Blocks that end inside the shells, straddle them or hold rays only: together, every
    shell run on its scaled boundary, then every ray once, in order."""
    cert, loop = certified
    job = montecarlo._probe_job(cert, loop, MC_HORIZON, 2e-3, shell_samples, montecarlo.SHELLS)
    n = montecarlo.probe_runs(shell_samples)
    E0 = np.concatenate([montecarlo._probe_starts(job, b) for b in parallel.sample_blocks(n, 3, "probe", size=256)])
    n_shell = len(montecarlo.SHELLS) * shell_samples
    assert E0.shape == (n, 8) and n - n_shell == job.rays.shape[0] == 8 * len(montecarlo.RAY_MULTIPLES) * 2
    np.testing.assert_array_equal(E0[n_shell:], job.rays)
    V = np.einsum("bi,ij,bj->b", E0[:n_shell], cert.P, E0[:n_shell])
    np.testing.assert_allclose(V, (job.scales * (1.0 - 1e-9)) ** 2, rtol=1e-12)   # radius 1 - 1e-9, scaled


def test_a_failing_block_is_inconclusive_never_a_pass(certified):
    cert, loop = certified

    class Failing(parallel.SerialExecutor):
        def map(self, fn, items, *, labels, on_done=None):
            return super().map(_boom, items, labels=labels, on_done=on_done)

    cfg = load(EXAMPLES / PAIR[0])
    report = checks.run(cfg, quick=True, executor=Failing())
    mc = next(c for c in report.checks if c.id == "mc.inside")
    assert mc.status == "inconclusive" and mc.required
    assert "Monte-Carlo (inside) block 0 (runs 0-199 of 200) failed" in mc.detail and "disk on fire" in mc.detail
    assert report.verdict == "inconclusive" and report.exit_code == 3
    assert "did not complete" in "\n".join(output.format_summary(report))


def _boom(item):
    raise OSError("disk on fire")


# --------------------------------------------------------------------------- without Dask

def test_without_dask_workers_is_a_usage_error_and_serial_runs(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(parallel, "dask_available", lambda: False)
    monkeypatch.delenv(parallel.SCHEDULER_ENV, raising=False)
    assert run_cli([EXAMPLES / PAIR[0], "--quick", "--workers", "2", "--json", tmp_path / "a.json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--workers needs Dask" in err[0] and "slung-ctrl[cluster]" in err[0]
    assert not (tmp_path / "a.json").exists()
    monkeypatch.setenv(parallel.SCHEDULER_ENV, "tcp://127.0.0.1:1")
    assert run_cli([EXAMPLES / PAIR[0], "--quick"]) == 2
    assert "$DASK_SCHEDULER_ADDRESS needs Dask" in capsys.readouterr().err
    assert run_cli([EXAMPLES / PAIR[0], "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "exclude each other" in capsys.readouterr().err
    monkeypatch.delenv(parallel.SCHEDULER_ENV)
    assert run_cli(["synth", EXAMPLES / "hummingbird.yaml", "-o", tmp_path / "t.yaml", "--workers", "2"]) == 2
    assert "--workers needs Dask" in capsys.readouterr().err and not (tmp_path / "t.yaml").exists()


# --------------------------------------------------------------------------- files on a cluster

def test_file_plan_runs_the_longest_first_and_shards_only_the_last_files():
    rank, shard = parallel.file_plan([1.0, None, 3.0, 3.0, 2.0], workers=2)
    assert rank == {2: 0, 3: 1, 4: 2, 0: 3}                 # longest first, ties in input order; None not run
    assert shard == {0}                                      # the last workers - 1 files shard their blocks
    assert parallel.file_plan([5.0, 4.0, 3.0], workers=3)[1] == {1, 2}
    assert parallel.file_plan([1.0], workers=2) == ({0: 0}, {0})   # fewer files than workers: all shard
    assert parallel.file_plan([1.0, 2.0], workers=1)[1] == set()   # one worker: nobody to shard to
    assert parallel.file_plan([None, None], workers=2) == ({}, set())


def test_file_work_counts_monte_carlo_runs_and_steps():
    import dataclasses

    from slung_ctrl.params import PlantRange

    certified = load(EXAMPLES / "hummingbird-certified.yaml")
    boxed = dataclasses.replace(certified, plant=PlantRange.exact(certified.vehicle))   # mc.range runs as well
    assert cli._file_work(certified, quick=False) == certified.simulation.samples * certified.simulation.horizon / checks.MC_DT
    assert cli._file_work(certified, quick=True) == checks.QUICK["mc_samples"] * checks.QUICK["mc_horizon"] / checks.MC_DT
    assert cli._file_work(boxed, quick=False) == 2.0 * cli._file_work(certified, quick=False)


# --------------------------------------------------------------------------- progress

class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_counts_files_runs_and_shows_an_eta(monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")
    now = [0.0]
    s = _Tty()
    bar = output.ProgressBar(s, files=4, clock=lambda: now[0])
    bar.start_file(0, "a.yaml")
    bar("linear", 0.0)
    assert s.getvalue().endswith("files 0/4 | a.yaml: linear [............]   0%")
    now[0] = 10.0
    bar.finish_file(0)
    bar.update(1, "monte_carlo", 0.5, runs=(1000, 2000), label="b.yaml")
    bar.update(2, "roa", 1.0, label="c.yaml")
    bar.update(0, "monte_carlo", 1.0, label="a.yaml")                   # late event of a finished file: dropped
    text = s.getvalue().rsplit("\r", 1)[-1]
    # done: 1 file + b (0.21 + 0.79 / 2) + c (0.11 + 0.1) of 4 -> p = 0.45375, ETA = 10 (1 - p) / p = 12.04 s
    assert text == "files 1/4 (2 running) | mc runs 1000/2000 | ETA 0:12 | b.yaml: monte_carlo [######......]  50%"
    bar.close()
    assert s.getvalue().endswith("\r")


# --------------------------------------------------------------------------- on a cluster

@pytest.fixture(scope="module")
def cluster():
    pytest.importorskip("distributed", reason="Dask is not installed (the `cluster` extra)")
    import dask
    from distributed import Client, LocalCluster

    with dask.config.set({"distributed.worker.daemon": False}):
        lc = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=None, silence_logs=50)
    client = Client(lc)
    client.wait_for_workers(2, timeout=CLUSTER_STARTUP)
    yield client
    client.close()
    lc.close()


@pytest.fixture(scope="module")
def serial_json(tmp_path_factory):
    """The serial run's JSON bytes of the pair of examples (--quick)."""
    d = tmp_path_factory.mktemp("serial")
    assert run_cli([*(EXAMPLES / f for f in PAIR), "--quick", "--json", d / "pair.json"]) == 1
    return {"pair": (d / "pair.json").read_bytes()}


def test_engine_is_serial_by_default_or_names_the_scheduler(monkeypatch):
    monkeypatch.delenv(parallel.SCHEDULER_ENV, raising=False)
    address = "tcp://127.0.0.1:8786"
    args = cli.build_parser().parse_args([str(EXAMPLES / PAIR[0])])
    assert cli._engine(args) == (None, None)                               # serial by default
    monkeypatch.setenv(parallel.SCHEDULER_ENV, address)
    assert cli._engine(args) == (address, None)                            # the environment variable alone
    assert cli._engine(cli.build_parser().parse_args([str(EXAMPLES / PAIR[0]), "--workers", "2"])) == ("local", None)


# the default suite compares the JSON bytes of a --workers 2 run of the pair with the serial ones
# (test_local_cluster_workers_and_ctrl_c_leaves_no_output); --scheduler ADDRESS runs under -m slow
@pytest.mark.slow
def test_cluster_json_bytes_equal_the_serial_run(cluster, serial_json, tmp_path, monkeypatch):
    monkeypatch.delenv(parallel.SCHEDULER_ENV, raising=False)
    address = cluster.cluster.scheduler_address
    assert run_cli([*(EXAMPLES / f for f in PAIR), "--quick", "--json", tmp_path / "c.json", "--scheduler", address]) == 1
    assert (tmp_path / "c.json").read_bytes() == serial_json["pair"]
    args = cli.build_parser().parse_args([str(EXAMPLES / PAIR[0])])
    assert cli._engine(args) == (None, None)                               # serial by default
    monkeypatch.setenv(parallel.SCHEDULER_ENV, address)
    assert cli._engine(args) == (address, None)                            # the environment variable alone
    assert cli._engine(cli.build_parser().parse_args([str(EXAMPLES / PAIR[0]), "--workers", "2"])) == ("local", None)


def test_cluster_task_failure_is_named_and_inconclusive(cluster):
    ex = parallel.DaskExecutor(cluster, workers=2, retries=1)
    blocks = parallel.sample_blocks(300, 0, "inside", size=256)
    with pytest.raises(parallel.ShardError, match=r"test block 1 \(runs 256-299 of 300\) failed on the cluster "
                                                  r"\(after 1 retries\): OSError: disk on fire"):
        ex.map(_boom_second, blocks, labels=[b.label("test") for b in blocks])
    assert ex.map(_size, blocks, labels=["x", "y"]) == [256, 44]

    class Failing(parallel.DaskExecutor):
        def map(self, fn, items, *, labels, on_done=None):
            return super().map(_boom, items, labels=labels, on_done=on_done)

    report = checks.run(load(EXAMPLES / PAIR[0]), quick=True, executor=Failing(cluster, retries=1))
    mc = next(c for c in report.checks if c.id == "mc.inside")
    assert mc.status == "inconclusive" and "failed on the cluster (after 1 retries): OSError: disk on fire" in mc.detail
    assert report.verdict == "inconclusive" and report.exit_code == 3


def _boom_second(block):
    if block.index == 1:
        raise OSError("disk on fire")
    return block.size


def _size(block):
    return block.size


def test_local_cluster_workers_and_ctrl_c_leaves_no_output(serial_json, tmp_path):
    pytest.importorskip("distributed", reason="Dask is not installed (the `cluster` extra)")
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    env.pop(parallel.SCHEDULER_ENV, None)
    code = "import sys; from slung_ctrl.cli import main; sys.exit(main(sys.argv[1:]))"
    out = tmp_path / "w.json"
    done = subprocess.run([sys.executable, "-c", code, *(str(EXAMPLES / f) for f in PAIR), "--quick", "--workers", "2",
                           "--json", str(out)], env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 1, done.stderr
    assert out.read_bytes() == serial_json["pair"]
    # full mode runs long enough to be interrupted while the cluster works
    out2 = tmp_path / "int.json"
    p = subprocess.Popen([sys.executable, "-c", code, str(EXAMPLES / PAIR[0]), "--workers", "2", "--json", str(out2)],
                         env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(8.0)
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=120)
    assert p.returncode == cli.EXIT_INTERRUPTED, stderr
    assert "interrupted: the cluster's tasks were cancelled; no output files were written." in stderr
    assert not out2.exists() and list(tmp_path.glob(".int.json*")) == []


# --------------------------------------------------------------------------- synthesis

# the failing example with the reachable target of tests/synth/test_synth.py, a small budget
SYNTH_TARGET = """requirements:
  region: {load_position: 0.001, load_velocity: 0.001, load_angle: 0.001, quad_angle: 0.001}
  mass_error: {load_fraction: 0.1, max_offset: 100.0}
synthesis:
  budget: {linear: 40, roa: 3}
"""


def _synth_problem(executor=None):
    from slung_ctrl.synth import search, settings

    text = (EXAMPLES / "hummingbird.yaml").read_text() + SYNTH_TARGET
    cfg, st = settings.loads(text, source="hummingbird.yaml")
    return search.Problem(cfg, st, quick=True, executor=executor)


def _search_outcome(problem):
    from slung_ctrl.synth import search

    res = search.optimise(problem)
    return search.gains_to_vector(res.best.gains, log=False).tolist(), res.history, res.n_linear, res.n_roa


@dataclass(frozen=True)
class CountingExecutor(parallel.SerialExecutor):
    """Serial, but claims two workers (so synthesis computes ahead) and counts the tasks."""
    calls: list = field(default_factory=list)

    def map(self, fn, items, *, labels, on_done=None):
        self.calls.append(len(items))
        return super().map(fn, items, labels=labels, on_done=on_done)


@pytest.fixture(scope="module")
def serial_search():
    return _search_outcome(_synth_problem())


def test_synthesis_computed_ahead_makes_the_same_search(serial_search):
    ex = CountingExecutor(workers=2)
    assert _search_outcome(_synth_problem(ex)) == serial_search
    assert serial_search[3] == 3 and ex.calls and all(n == 2 for n in ex.calls)       # certificates were computed ahead, two at a time


@pytest.mark.slow
def test_synthesis_on_the_cluster_makes_the_same_search(cluster, serial_search):
    assert _search_outcome(_synth_problem(parallel.DaskExecutor(cluster, workers=2))) == serial_search
