"""Durable file writing, shared by the CLI, the report and synthesis.

:func:`atomic_write` writes a file so that a reader sees either the old file or the complete
new one (temporary file in the same folder, fsync, :func:`os.replace`, fsync of the folder);
:func:`write_synced` writes a new file and fsyncs it (the report fills a temporary folder with
it, then renames the folder); :func:`umask_mode` and :func:`fsync_dir` are their pieces. New
files get the mode an ordinary ``open`` would give (0666 less the umask; an existing file keeps
its own). Standard library only.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from pathlib import Path
from typing import IO, Callable

__all__ = ["atomic_write", "write_synced", "umask_mode", "fsync_dir"]


def umask_mode(base: int) -> int:
    """``base`` (e.g. 0o666 for a file, 0o777 for a folder) less the process umask, as ``open`` gives.

    Parameters
    ----------
    base : int
        Permission bits before the umask.

    Returns
    -------
    int
        ``base & ~umask``.
    """
    umask = os.umask(0)
    os.umask(umask)
    return base & ~umask


def fsync_dir(folder: Path) -> None:
    """Make a rename or creation in ``folder`` durable (POSIX; a no-op where not possible).

    Parameters
    ----------
    folder : Path
        The folder whose entries changed (an ``OSError`` on opening or syncing it is ignored).
    """
    with contextlib.suppress(OSError, AttributeError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _new_file_mode(path: Path) -> int:
    """The mode an ordinary ``open(path, "w")`` would give: keep an existing file's, else 0666 & ~umask."""
    with contextlib.suppress(OSError):
        return stat.S_IMODE(path.stat().st_mode)
    return umask_mode(0o666)


def atomic_write(path: str | os.PathLike, write: Callable[[IO], None], *, binary: bool = False) -> None:
    """Write a file so that readers see either the old file or the complete new one.

    ``write(f)`` fills a temporary file in the same folder; it is flushed, fsynced and moved
    over ``path`` with :func:`os.replace`. If ``write`` (or anything else) raises, the
    temporary file is removed and ``path`` is left as it was.

    Parameters
    ----------
    path : str or path-like
        The file to (re)place; its folder must exist.
    write : callable
        ``write(f)`` writes the content to the open temporary file ``f``.
    binary : bool
        Open ``f`` in binary mode; else text, UTF-8, ``"\\n"`` line ends.
    """
    path = Path(path)
    folder = path.parent
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        with (os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", encoding="utf-8", newline="\n")) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _new_file_mode(path))
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    fsync_dir(folder)                     # make the rename itself durable


def write_synced(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` (not atomically), fsync it and give it mode 0666 less the umask.

    For files inside a temporary folder or under a temporary name that the caller renames into
    place afterwards (``slung_ctrl.report``).

    Parameters
    ----------
    path : Path
        The file to create or overwrite.
    data : bytes
        Its whole content.

    Raises
    ------
    OSError
        The file cannot be written.
    """
    with open(path, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.chmod(path, umask_mode(0o666))
