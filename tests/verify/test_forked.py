"""The forked stages of a full run (:mod:`slung_ctrl.verify.forked`): the child's result is the
in-process one to the byte, and a child that gives none (raises, dies, is cancelled) leaves the
run to compute the stage itself, with the same report."""

from __future__ import annotations

import os
import pickle
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from slung_ctrl.config import load
from slung_ctrl.verify import checks, forked, output

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "hummingbird-certified.yaml"
CHEAP = ROOT / "examples" / "fail-unstable.yaml"       # a quick run of ~1 s

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the stages fork on Linux only")


def _json(report) -> str:
    return output.dumps_json(output.json_document([report], multi=False))


def _boom(*args):
    raise ValueError(f"no {len(args)}")


def _interrupt():
    raise KeyboardInterrupt


def _die():
    os._exit(7)


def _stages():
    cfg = load(EXAMPLE)
    loop = checks.build_closed_loop(cfg)
    return cfg, loop, None   # hover: the linear and conditions stages do not read the flag


def test_the_child_returns_what_the_function_returns():
    child = forked.Forked(np.linspace, 0.0, 1.0, 7)
    got = child.result()
    assert np.array_equal(got, np.linspace(0.0, 1.0, 7)) and got.dtype == float
    assert child.elapsed >= 0.0 and child.pid is None      # reaped
    child.cancel()                                         # a no-op once collected


@pytest.mark.parametrize("fn, args", [(_boom, ("x",)), (_interrupt, ()), (_die, ())], ids=["raises", "interrupt", "dies"])
def test_a_child_without_a_result_gives_none(fn, args):
    child = forked.Forked(fn, *args)
    pid = child.pid
    assert pid is not None
    assert child.result() is None
    with pytest.raises(ChildProcessError):                 # reaped: no zombie left
        os.waitpid(pid, os.WNOHANG)


def test_cancel_kills_and_reaps_the_child():
    import time

    child = forked.Forked(time.sleep, 60.0)
    pid = child.pid
    child.cancel()
    assert child.pid is None and child.result() is None
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)


def test_fork_safe_needs_the_main_thread_alone_and_not_disabled(monkeypatch):
    monkeypatch.setattr(threading, "active_count", lambda: 1)
    assert forked.fork_safe()
    monkeypatch.setenv(forked.FORK_ENV, "0")
    assert not forked.fork_safe()
    monkeypatch.delenv(forked.FORK_ENV)
    monkeypatch.setattr(threading, "active_count", lambda: 2)
    assert not forked.fork_safe()


def test_the_full_mode_stages_from_the_child_are_the_in_process_ones():
    """python-control's linear stage and the rate certificates (full mode), pickled back: the same bytes."""
    cfg, loop, flag = _stages()
    child = forked.Forked(checks._concurrent_stages, cfg, loop, flag, False)
    got = child.result()
    assert got is not None
    lin, cond, own = got
    assert set(own) == {"linear", "conditions"} and all(v >= 0.0 for v in own.values())
    want_lin = checks._linear_checks(cfg, loop, flag, False)
    want_cond = checks._condition_checks(cfg, loop, flag, False)
    assert pickle.dumps(lin) == pickle.dumps(want_lin)
    assert pickle.dumps(cond) == pickle.dumps(want_cond)
    assert any(c.id == "cert.prop1.rate" for c in cond[0])   # full mode's certificates were computed


@pytest.mark.parametrize("fn", ["stages", "fails"])
def test_the_run_gives_the_same_report_with_a_child_or_without(monkeypatch, fn):
    """run() with the child forced (here in --quick, to be cheap): its result, or the stages
    recomputed in the run when it has none, give the report of the run without a child."""
    cfg = load(CHEAP)
    monkeypatch.setenv("SLUNG_CTRL_KERNEL", "numpy")
    want = checks.run(cfg, quick=True)
    target = checks._concurrent_stages if fn == "stages" else _boom
    monkeypatch.setattr(checks, "_fork_concurrent", lambda cfg, loop, flag, quick: forked.Forked(target, cfg, loop,
                                                                                                 flag, quick))
    got = checks.run(cfg, quick=True)
    assert _json(got) == _json(want)
    assert "concurrent (wait)" in got.timings and list(got.timings)[:4] == ["reference", "linear", "conditions", "roa"]
