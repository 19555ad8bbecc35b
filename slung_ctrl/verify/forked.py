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

A child can also be started before its input exists (``inbox=True``): it prepares what does
not depend on the input (the Monte-Carlo stage loads the compiled kernel's machine code while
the run certifies the region), then waits for the one object the parent sends
(:meth:`Forked.send`); meanwhile it may send messages back (:meth:`Channel.emit`, e.g.
progress), which :meth:`Forked.result` hands to a callback as they arrive. Child to parent,
everything goes as length-prefixed pickled frames on one pipe.
"""

from __future__ import annotations

import os
import pickle
import signal
import struct
import sys
import threading
import time
from typing import Any, Callable

__all__ = ["Forked", "Channel", "fork_safe", "FORK_ENV"]

#: Environment variable: ``0`` (or ``false``, ``no``) computes every stage in the run's own process.
FORK_ENV = "SLUNG_CTRL_FORK"
_LEN = struct.Struct("<Q")          # the length prefix of a frame
#: The parent's ends of the pipes of the children alive: a child forked later closes them, so
#: that a pipe sees its end of file when the process it belongs to closes it.
_PARENT_FDS: set[int] = set()


def _frame(obj) -> bytes:
    data = pickle.dumps(obj, pickle.HIGHEST_PROTOCOL)
    return _LEN.pack(len(data)) + data


_NO_RESULT = _frame(("r", False, 0.0, None))


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def _read_exactly(fd: int, n: int) -> bytes | None:
    chunks, got = [], 0
    while got < n:
        b = os.read(fd, min(n - got, 1 << 20))
        if not b:
            return None
        chunks.append(b)
        got += len(b)
    return b"".join(chunks)


class Channel:
    """The child's side of an ``inbox=True`` child: :meth:`recv` the parent's object, :meth:`emit` messages.

    Parameters
    ----------
    fd_in : int
        The read end of the parent's pipe to the child.
    fd_out : int
        The write end of the child's pipe to the parent.
    """

    __slots__ = ("_in", "_out")

    def __init__(self, fd_in: int, fd_out: int):
        self._in, self._out = fd_in, fd_out

    def recv(self):
        """The object the parent sends (:meth:`Forked.send`); blocks until it comes.

        Returns
        -------
        object or None
            None when the parent closed the pipe without sending (or it broke).
        """
        head = _read_exactly(self._in, _LEN.size)
        data = None if head is None else _read_exactly(self._in, _LEN.unpack(head)[0])
        os.close(self._in)
        return None if data is None else pickle.loads(data)

    def emit(self, obj) -> None:
        """Send ``obj`` to the parent now, before the result: :meth:`Forked.result`'s
        ``on_message`` gets it.

        Parameters
        ----------
        obj : object
            Picklable.
        """
        _write_all(self._out, _frame(("m", obj)))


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
    inbox : bool
        Call ``fn(channel, *args)`` with a :class:`Channel`: the child may wait for an object
        from the parent (:meth:`send`) and emit messages (default False: ``fn(*args)``).
    """

    def __init__(self, fn: Callable[..., Any], *args, inbox: bool = False):
        self.pid: int | None = None
        self.elapsed = float("nan")       # the child's own time on the stage [s], once collected
        self._fd: int | None = None
        self._inbox: int | None = None
        r, w = os.pipe()
        r_in, w_in = os.pipe() if inbox else (None, None)
        for f in (sys.stdout, sys.stderr):   # nothing of the parent's left in a buffer the child copies
            try:
                f.flush()
            except (AttributeError, OSError, ValueError):
                pass
        try:
            pid = os.fork()
        except OSError:
            for fd in (r, w, r_in, w_in):
                if fd is not None:
                    os.close(fd)
            return
        if pid == 0:                      # the child: compute, send, leave without cleanup
            payload = _NO_RESULT          # unless fn returns: an exception ends in the finally
            try:
                os.close(r)
                for fd in _PARENT_FDS:    # the other children's pipes are not this one's
                    os.close(fd)
                signal.signal(signal.SIGINT, signal.SIG_DFL)   # Ctrl-C ends it at once
                t0 = time.perf_counter()
                if inbox:
                    os.close(w_in)
                    out = fn(Channel(r_in, w), *args)
                else:
                    out = fn(*args)
                payload = _frame(("r", True, time.perf_counter() - t0, out))
            finally:
                try:
                    _write_all(w, payload)
                finally:   # leave at once: no atexit handler, no flush of the parent's
                    # buffers, no finally block of the parent's stack
                    os._exit(0)
        os.close(w)
        self.pid, self._fd = pid, r
        _PARENT_FDS.add(r)
        if inbox:
            os.close(r_in)
            self._inbox = w_in
            _PARENT_FDS.add(w_in)

    def send(self, obj) -> bool:
        """Send the ``inbox=True`` child its object (once; :meth:`Channel.recv` gets it).

        Parameters
        ----------
        obj : object
            Picklable.

        Returns
        -------
        bool
            False when it could not be sent (no child or no inbox, already sent, ``obj`` does
            not pickle, the child is gone): the caller then computes the stage itself.
        """
        if self.pid is None or self._inbox is None:
            return False
        fd, self._inbox = self._inbox, None
        _PARENT_FDS.discard(fd)
        try:
            _write_all(fd, _frame(obj))
        except (OSError, pickle.PicklingError, TypeError, AttributeError, RecursionError):
            return False
        finally:
            os.close(fd)
        return True

    def result(self, on_message: Callable[[Any], None] | None = None):
        """The child's return value, or None when there is none (no child, it died or raised).

        Waits for the child and reaps it.

        Parameters
        ----------
        on_message : callable, optional
            Called with each object the child emits (:meth:`Channel.emit`), as it arrives.

        Returns
        -------
        object or None
            ``fn(*args)`` as the child computed it.
        """
        if self.pid is None:
            return None
        try:
            while True:
                head = _read_exactly(self._fd, _LEN.size)
                data = None if head is None else _read_exactly(self._fd, _LEN.unpack(head)[0])
                if data is None:          # truncated: the child died
                    return None
                try:
                    frame = pickle.loads(data)
                except (pickle.UnpicklingError, EOFError, ValueError, AttributeError, ImportError):
                    return None
                if frame[0] == "m":
                    if on_message is not None:
                        on_message(frame[1])
                    continue
                _, ok, elapsed, out = frame
                if not ok:
                    return None
                self.elapsed = float(elapsed)
                return out
        finally:
            self._close()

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
        for name in ("_inbox", "_fd"):
            fd = getattr(self, name)
            if fd is not None:
                _PARENT_FDS.discard(fd)
                os.close(fd)
                setattr(self, name, None)
        if self.pid is not None:
            try:
                os.waitpid(self.pid, 0)
            except ChildProcessError:
                pass
            self.pid = None
