"""The region certificate's SDP solved without cvxpy (:mod:`slung_ctrl.verify.conic_replay`): a
stored replay of cvxpy's compiled problem gives cvxpy's solves to the bit, the certificate is the
same bytes, a replay that cannot answer hands the solve back to cvxpy, and a damaged or stale
store is never used."""

from __future__ import annotations

import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from slung_ctrl.config import load
from slung_ctrl.verify import checks, conic_replay, roa

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "hummingbird-certified.yaml"


@pytest.fixture
def store(tmp_path, monkeypatch):
    """A private store of replays (not the package's __pycache__), enabled."""
    monkeypatch.setattr(conic_replay, "_DIR", tmp_path)
    monkeypatch.delenv(conic_replay.CACHE_ENV, raising=False)
    return tmp_path


def _certify():
    cfg = load(EXAMPLE)
    loop = checks.build_closed_loop(cfg)
    return checks.certify(loop, cfg.requirements.region, cfg.requirements.decay_rate, **checks.roa_settings(False))


def _bytes(cert) -> bytes:
    return pickle.dumps({k: getattr(cert, k) for k in ("status", "P", "tau", "rate", "region_factor", "box_halfwidths",
                                                       "recheck", "solver", "solver_status", "detail")})


def _solves(monkeypatch) -> list:
    """The arguments of every SDP solve of the example's certificate."""
    calls = []
    orig = roa._Sdp.solve

    def spy(self, *a):
        calls.append(a)
        return orig(self, *a)

    monkeypatch.setattr(roa._Sdp, "solve", spy)
    _certify()
    monkeypatch.setattr(roa._Sdp, "solve", orig)
    return calls


def test_the_replay_gives_cvxpys_solves_to_the_bit(store, monkeypatch):
    calls = _solves(monkeypatch)          # the first cvxpy solve captured the replay
    assert len(list(store.glob("roa-ldi-*.pkl"))) == 1
    assert len(calls) > 10
    by_cvxpy = roa._Sdp(2)
    assert by_cvxpy.replay is not None    # stored: a fresh SDP replays...
    by_cvxpy.replay = None                # ...unless made to use cvxpy
    by_cvxpy._captures = None
    by_cvxpy._build()
    replayed = roa._Sdp(2)
    assert replayed.prob is None
    statuses = set()
    for args in calls:
        a, b = by_cvxpy.solve(*args), replayed.solve(*args)
        assert pickle.dumps(a) == pickle.dumps(b)
        statuses.add(a[4])
    assert replayed.prob is None          # cvxpy was never needed
    assert "optimal" in statuses


def test_the_certificate_is_the_same_bytes_with_or_without_the_replay(store, monkeypatch):
    monkeypatch.setenv(conic_replay.CACHE_ENV, "0")
    want = _certify()
    assert not list(store.glob("*.pkl"))  # disabled: nothing stored
    monkeypatch.delenv(conic_replay.CACHE_ENV)
    first = _certify()                    # captures
    assert roa.sdp_replay_ready()
    again = _certify()                    # replays
    assert _bytes(want) == _bytes(first) == _bytes(again)


def test_a_solve_the_replay_cannot_answer_goes_to_cvxpy(store, monkeypatch):
    _certify()
    want = _certify()
    monkeypatch.setattr(conic_replay.Replay, "solve", lambda self, values: None)   # "cvxpy would raise"
    got = _certify()
    assert _bytes(got) == _bytes(want)


def test_a_damaged_or_stale_store_is_not_used(store, monkeypatch):
    _certify()
    (path,) = store.glob("roa-ldi-*.pkl")
    key = path.stem
    assert conic_replay.load(key) is not None
    path.write_bytes(b"not a pickle")
    assert conic_replay.load(key) is None
    rep = roa._Sdp(2)                     # cvxpy again; the next solve stores it anew
    assert rep.replay is None and rep.prob is not None
    other = store / "roa-ldi-0000.pkl"    # a replay stored under another key
    _certify()
    other.write_bytes(path.read_bytes())
    assert conic_replay.load("roa-ldi-0000") is None
    assert conic_replay.cache_key("roa-ldi", (Path(roa.__file__),), (2, 0)) == key
    assert conic_replay.cache_key("roa-ldi", (Path(roa.__file__),), (4, 0)) != key


def test_the_capture_refuses_a_problem_it_cannot_replay_exactly(store):
    cp = pytest.importorskip("cvxpy")
    x = cp.Variable(2)
    p = cp.Parameter(2)
    prob = cp.Problem(cp.Minimize(p @ x), [x >= 0, cp.sum(x) == 1])   # the objective has a parameter
    p.value = np.array([1.0, 2.0])
    prob.solve(solver=cp.CLARABEL)
    assert conic_replay.Replay.capture("k", prob, {"p": p}, {"x": x}, {}) is None


def test_a_run_with_the_replay_does_not_import_cvxpy(store):
    """The certificate of a fresh process with a stored replay never imports cvxpy."""
    _certify()
    code = ("import sys; from slung_ctrl.verify import conic_replay; from pathlib import Path; "
            f"conic_replay._DIR = Path({str(store)!r}); "
            "from slung_ctrl.config import load; from slung_ctrl.verify import checks; "
            f"cfg = load({str(EXAMPLE)!r}); loop = checks.build_closed_loop(cfg); "
            "c = checks.certify(loop, cfg.requirements.region, cfg.requirements.decay_rate, "
            "**checks.roa_settings(False)); print(c.status, 'cvxpy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         env={**__import__("os").environ, "PYTHONPATH": str(ROOT)})
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["certified", "False"]


def _plain_grid(scales, evaluate, commit, bound):
    """The grid of :func:`roa._search_scale` without pruning: every box solved, in increasing s."""
    vals = []
    for s in scales:
        t, cand = evaluate(s)
        commit(t, cand)
        vals.append(t)
    return vals


@pytest.mark.parametrize("quick", [False, True], ids=["full", "quick"])
def test_the_pruned_grid_certifies_what_the_plain_grid_does_with_fewer_sdps(monkeypatch, quick):
    """The region certificate's box search skips boxes whose factor bound is below a larger box's
    factor: the same certificate (every field but the SDP count), fewer SDPs."""
    cfg = load(EXAMPLE)
    loop = checks.build_closed_loop(cfg)

    def certify():
        return checks.certify(loop, cfg.requirements.region, cfg.requirements.decay_rate,
                              **checks.roa_settings(quick))

    pruned = certify()
    monkeypatch.setattr(roa, "_pruned_grid", _plain_grid)
    plain = certify()
    keys = ("status", "P", "tau", "rate", "region_factor", "box_halfwidths", "recheck", "solver", "solver_status",
            "assumptions")
    assert pickle.dumps([getattr(pruned, k) for k in keys]) == pickle.dumps([getattr(plain, k) for k in keys])
    n = [int(c.detail.split(" SDPs")[0].split()[-1]) for c in (pruned, plain)]
    assert n[0] < n[1]


def test_the_pruned_grid_skips_only_boxes_below_a_larger_ones_value_and_commits_in_order():
    scales = np.array([1.0, 2.0, 4.0, 8.0, 16.0])
    true_t = {1.0: 0.1, 2.0: 0.2, 4.0: 0.45, 8.0: -np.inf, 16.0: -np.inf}
    solved, committed = [], []

    def evaluate(s):
        solved.append(s)
        return true_t[s], ("cand", s)

    vals = roa._pruned_grid(scales, evaluate, lambda t, c: committed.append(c), lambda s: 0.11 * s)
    # bounds 0.11, 0.22, 0.44, ...: 2 and 1 are below 0.45 / 1.01, 4 is not skipped (nothing larger is finite)
    assert solved == [16.0, 8.0, 4.0]
    assert vals == [-np.inf, -np.inf, 0.45, -np.inf, -np.inf]
    assert committed == [None, None, ("cand", 4.0), ("cand", 8.0), ("cand", 16.0)]
    assert int(np.argmax(vals)) == int(np.argmax([true_t[s] for s in scales]))
