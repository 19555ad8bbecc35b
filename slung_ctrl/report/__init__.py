"""HTML and PDF verification reports of a :class:`~slung_ctrl.verify.results.VerifyReport`.

``slung-verify gains.yaml --report DIR`` calls :func:`write_report`, which writes

* ``DIR/report.html``: one self-contained HTML5 file (inline CSS, figures as inline SVG, no
  script, no network reference);
* ``DIR/report.pdf``: the same content (text pages and one page per figure).

Both are deterministic: the same report, config, seed and command line give the same bytes
(no timestamps; matplotlib's SVG ids salted per figure, PDF without dates). Both are built
in memory first and then written atomically, so a failure leaves no half-written report.

matplotlib (Agg backend) is imported only when a report is rendered: ``import slung_ctrl``
and ``import slung_ctrl.report`` stay fast.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shlex
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..errors import ConfigError
from ..io import fsync_dir, umask_mode, write_synced

__all__ = ["write_report", "render", "ReportFiles", "HTML_NAME", "PDF_NAME"]

HTML_NAME = "report.html"
PDF_NAME = "report.pdf"


@dataclass(frozen=True, slots=True)
class ReportFiles:
    """Paths of a written report.

    Attributes
    ----------
    folder : Path
        The report folder.
    html, pdf : Path
        ``folder / "report.html"`` and ``folder / "report.pdf"``.
    """

    folder: Path
    html: Path
    pdf: Path


def _file_sha256(path: str) -> str:
    try:
        with open(path, "rb") as f:
            return hashlib.sha256(f.read()).hexdigest()
    except OSError as exc:
        return f"unreadable ({exc.__class__.__name__})"


def _config_for(report, config):
    """``config`` checked to be the VerifyConfig ``report`` verified (same SHA-256). The YAML is
    never reloaded: the file may have changed since, and the figures must show the very
    controller that was verified (:func:`slung_ctrl.verify.checks.build_closed_loop` of it)."""
    from ..config import VerifyConfig

    if not isinstance(config, VerifyConfig):
        raise ConfigError(f"`config` must be the VerifyConfig the report verified, got {type(config).__name__}.")
    if config.sha256 != report.sha256:
        raise ConfigError(f"`config` must be the gains file the report verified (sha256 {report.sha256[:12]}), "
                          f"got {config.source} with sha256 {config.sha256[:12]}; re-run the verification.")
    return config


def render(report, *, config, command: str | None = None) -> dict[str, bytes]:
    """The report files in memory: ``{"report.html": bytes, "report.pdf": bytes}``.

    Parameters
    ----------
    report : VerifyReport
    config : VerifyConfig
        The configuration ``report`` verified (required; the YAML is not reloaded). The
        figures' data come from its closed-loop spec.
    command : str, optional
        The command line shown in the footer (default: ``sys.argv``, shell-quoted).

    Returns
    -------
    dict of str to bytes
        ``"report.html"`` and ``"report.pdf"`` to their content.

    Raises
    ------
    ConfigError
        ``config`` is not the configuration that was verified.
    """
    import matplotlib

    from . import document, figures, html, pdf

    config = _config_for(report, config)
    cmd = shlex.join(sys.argv) if command is None else str(command)
    with matplotlib.rc_context(figures.RC):
        doc = document.build_document(report, config, command=cmd, file_hash=_file_sha256(report.source))
        built, svgs = {}, {}
        for block in doc.figures():
            fig = block.build()
            built[block.key] = fig
            svgs[block.key] = figures.to_svg(fig, block.key)   # before the PDF re-lays the figure out
        text = html.render_html(doc, svgs)
        pdf_bytes = pdf.render_pdf(doc, built)
    return {HTML_NAME: text.encode("utf-8"), PDF_NAME: pdf_bytes}


def _install(files: dict[str, bytes], out: Path) -> None:
    """Put ``files`` into the folder ``out`` atomically.

    A new folder is filled under a temporary name next to it and renamed into place. An
    existing folder keeps its other files: each file goes to a temporary name inside it first
    and all are renamed over their targets only once every one is written.
    """
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(20, "--report must name a folder, got a file", str(out))
    created = []                      # parents made here, removed again on failure
    for parent in reversed(out.parents):
        if not parent.exists():
            created.append(parent)
    for parent in created:
        parent.mkdir()
    try:
        if not out.exists():
            tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
            try:
                for name, data in files.items():
                    write_synced(tmp / name, data)
                os.chmod(tmp, umask_mode(0o777))
                os.rename(tmp, out)
            except BaseException:
                for name in files:
                    with contextlib.suppress(OSError):
                        (tmp / name).unlink()
                with contextlib.suppress(OSError):
                    tmp.rmdir()
                raise
            fsync_dir(out.parent)
            return
        temps = {}
        try:
            for name, data in files.items():
                fd, t = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=out)
                os.close(fd)
                temps[name] = Path(t)
                write_synced(temps[name], data)
            for name, t in temps.items():
                os.replace(t, out / name)
        except BaseException:
            for t in temps.values():
                with contextlib.suppress(OSError):
                    t.unlink()
            raise
        fsync_dir(out)
    except BaseException:
        for parent in reversed(created):
            with contextlib.suppress(OSError):
                parent.rmdir()
        raise


def write_report(report, out_dir, *, config, command: str | None = None) -> ReportFiles:
    """Write ``report.html`` and ``report.pdf`` of ``report`` into the folder ``out_dir``.

    Everything is rendered in memory first; the folder (and any missing parent) appears only
    once both files are complete, and an exception at any point leaves no report files
    behind (an existing folder keeps its previous report). See :func:`render` for the
    parameters.

    Parameters
    ----------
    report : VerifyReport
        The gate's report.
    out_dir : str or Path
        The report folder (created with its parents when missing).
    config : VerifyConfig
        The configuration ``report`` verified.
    command : str, optional
        The command line shown in the footer (default: ``sys.argv``, shell-quoted).

    Returns
    -------
    ReportFiles
        The written paths.
    """
    out = Path(out_dir)
    files = render(report, config=config, command=command)
    _install(files, out)
    return ReportFiles(folder=out, html=out / HTML_NAME, pdf=out / PDF_NAME)
