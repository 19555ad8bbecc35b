"""One stage of a verification computed in a forked child process, concurrently with the next ones.

The linear stage of a full run (:func:`slung_ctrl.verify.checks.run`) spends almost all its
time importing python-control (which imports ``scipy.signal``, ``scipy.stats`` and
``matplotlib.pyplot``: about 1.5 s of CPU), and its result is needed only when the report is
assembled. On a machine with a second core it is computed in a child process forked from the
run, while the run goes on with the conditions and the region certificate; the child sends its
result back pickled through a pipe (floats round-trip exactly, so the report is the same bytes).

Nothing is ever lost or changed by running it this way: when the child cannot be forked, dies,
or its function raises (anything at all, KeyboardInterrupt included), :meth:`Forked.result`
returns ``None`` and the caller computes the stage in its own process as it would have
without the child; an exception then comes from there, as before. The child is forked only
where that is safe (:func:`fork_safe`): on Linux, with no other Python thread alive (so that no
lock can be held by a thread that does not exist in the child), and unless
``SLUNG_CTRL_FORK=0``. Once it has written its result it leaves by ``os._exit``: no atexit
handler, no flush of buffers copied from the parent, no ``finally`` of the parent's stack.
"""

from __future__ import annotations

import os
import pickle
import signal
import sys
import threading
import time
from typing import Any, Callable

__all__ = ["Forked", "fork_safe", "FORK_ENV"]

#: Environment variable: ``0`` (or ``false``, ``no``) computes every stage in the run's own process.
FORK_ENV = "SLUNG_CTRL_FORK"
_NO_RESULT = pickle.dumps((False, 0.0, None))


def fork_safe() -> bool:
    """Whether a child may be forked here: Linux, the main thread alone, not disabled by
    ``SLUNG_CTRL_FORK=0``.

    Returns
    -------
    bool
        True when :class:`Forked` may fork.
    """
    if os.environ.get(FORK_ENV, "").strip().lower() in ("0", "false", "no"):
        return False
    return (sys.platform.startswith("linux") and hasattr(os, "fork")
            and threading.active_count() == 1 and threading.current_thread() is threading.main_thread())


class Forked:
    """``fn(*args)`` computed in a forked child; :meth:`result` collects it (or None).

    Parameters
    ----------
    fn : callable
        The stage; its return value must pickle (and not be None, which :meth:`result` returns
        when there is no result).
    *args
        Its arguments (the child sees the parent's memory as it was at the fork).
    """

    def __init__(self, fn: Callable[..., Any], *args):
        self.pid: int | None = None
        self.elapsed = float("nan")       # the child's own time on the stage [s], once collected
        self._fd: int | None = None
        r, w = os.pipe()
        try:
            pid = os.fork()
        except OSError:
            os.close(r)
            os.close(w)
            return
        if pid == 0:                      # the child: compute, send, leave without cleanup
            payload = _NO_RESULT          # unless fn returns: an exception ends in the finally
            try:
                os.close(r)
                signal.signal(signal.SIGINT, signal.SIG_DFL)   # Ctrl-C ends it at once
                t0 = time.perf_counter()
                out = fn(*args)
                payload = pickle.dumps((True, time.perf_counter() - t0, out), pickle.HIGHEST_PROTOCOL)
            finally:
                try:
                    view = memoryview(payload)
                    while view:
                        view = view[os.write(w, view):]
                finally:   # leave at once: no atexit handler, no flush of the parent's
                    # buffers, no finally block of the parent's stack
                    os._exit(0)
        os.close(w)
        self.pid, self._fd = pid, r

    def result(self):
        """The child's return value, or None when there is none (no child, it died or raised).

        Waits for the child and reaps it.

        Returns
        -------
        object or None
            ``fn(*args)`` as the child computed it.
        """
        if self.pid is None:
            return None
        chunks = []
        try:
            while True:
                b = os.read(self._fd, 1 << 20)
                if not b:
                    break
                chunks.append(b)
        finally:
            self._close()
        try:
            ok, elapsed, out = pickle.loads(b"".join(chunks))
        except (pickle.UnpicklingError, EOFError, ValueError):   # truncated: the child died
            return None
        if not ok:
            return None
        self.elapsed = float(elapsed)
        return out

    def cancel(self) -> None:
        """Kill the child (if still there) and reap it."""
        if self.pid is None:
            return
        try:
            os.kill(self.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self._close()

    def _close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        if self.pid is not None:
            try:
                os.waitpid(self.pid, 0)
            except ChildProcessError:
                pass
            self.pid = None
