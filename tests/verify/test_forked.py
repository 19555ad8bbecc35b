"""The forked stages of a full run (:mod:`slung_ctrl.verify.forked`): the child's result is the
in-process one to the byte, and a child that gives none (raises, dies, is cancelled) leaves the
run to compute the stage itself, with the same report."""

from __future__ import annotations

import os
import pickle
import subprocess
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


def _echo_twice(channel, k):
    """An inbox child: emits two messages, then returns what it was sent, times k."""
    channel.emit(("started", k))
    got = channel.recv()
    channel.emit(("got", got))
    return None if got is None else [k * v for v in got]


def test_an_inbox_child_gets_the_sent_object_and_its_messages_arrive_in_order():
    child = forked.Forked(_echo_twice, 3, inbox=True)
    assert child.send([1.5, 2.0])
    assert not child.send([0.0])                           # once only
    seen = []
    assert child.result(on_message=seen.append) == [4.5, 6.0]
    assert seen == [("started", 3), ("got", [1.5, 2.0])]
    assert child.pid is None


def _close_inbox(child) -> None:
    """What the parent's exit does to the pipe: the child's recv() then sees its end of file."""
    fd, child._inbox = child._inbox, None
    forked._PARENT_FDS.discard(fd)
    os.close(fd)


def test_an_inbox_child_that_is_never_sent_anything_ends_when_cancelled_or_closed():
    child = forked.Forked(_echo_twice, 2, inbox=True)
    child.cancel()
    assert child.pid is None and not child.send([1.0]) and child.result() is None
    child = forked.Forked(_echo_twice, 2, inbox=True)
    _close_inbox(child)
    assert child.result() is None                          # it ended: recv() gave None


def test_a_later_child_does_not_hold_an_earlier_childs_inbox_open():
    """The first child sees its end of file although a second one was forked after it."""
    import time

    first = forked.Forked(_echo_twice, 1, inbox=True)
    second = forked.Forked(time.sleep, 0.0)
    _close_inbox(first)
    assert first.result() is None                          # would hang if `second` held the pipe
    second.result()


def test_an_unpicklable_object_is_not_sent_and_the_child_ends():
    child = forked.Forked(_echo_twice, 1, inbox=True)
    assert not child.send(lambda: 0)
    assert child.result() is None


def _openmp_started() -> bool:
    """Whether numba's threads run in this process (GNU OpenMP then ends a forked child that uses them)."""
    par = sys.modules.get("numba.np.ufunc.parallel")
    return bool(getattr(par, "_is_initialized", False))


def test_the_forked_monte_carlo_gives_the_in_process_checks():
    """The full mode's Monte Carlo from its forked child (warmed up, then sent the certificate),
    with its progress forwarded: the in-process checks and record, to the byte."""
    pytest.importorskip("numba")
    cfg, loop, _ = _stages()
    cert = checks.certify(loop, cfg.requirements.region, cfg.requirements.decay_rate)
    seed = cfg.simulation.seed
    from_child_possible = not _openmp_started()
    child = forked.Forked(checks._monte_carlo_child, cfg, loop, False, seed, True, inbox=True)
    assert child.pid is not None
    events = []
    assert child.send(cert)
    if not from_child_possible:
        # numba's OpenMP threads ran in this process before (another test file on this worker):
        # the child could only fall back, so the test runs in a fresh interpreter instead
        child.cancel()
        if os.environ.get("SLUNG_CTRL_TEST_FRESH"):
            pytest.fail("numba's threads started in a fresh interpreter before the fork")
        r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-n", "0", "-p", "no:cacheprovider",
                            f"{__file__}::test_the_forked_monte_carlo_gives_the_in_process_checks"],
                           env={**os.environ, "SLUNG_CTRL_TEST_FRESH": "1"}, capture_output=True, text=True,
                           timeout=600)
        # one run that passed (".", not "s": the project's pytest settings print no summary line)
        assert r.returncode == 0 and r.stdout.lstrip().startswith(". "), r.stdout[-2000:] + r.stderr[-2000:]
        return
    got = checks._monte_carlo_via(child, cfg, cert, loop, False, seed,
                                  lambda stage, frac, **kw: events.append((stage, frac, kw)))
    want = checks._monte_carlo(cfg, cert, loop, False, seed, None)
    assert pickle.dumps(got) == pickle.dumps(want)
    assert child.elapsed >= 0.0                            # the child's result, not the fallback
    assert events and events[-1][1] == 1.0 and all(e[0] == "monte_carlo" and "runs" in e[2] for e in events)
