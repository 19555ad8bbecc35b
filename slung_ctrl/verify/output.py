"""Writers of ``slung-verify``: terminal table, JSON, JUnit XML, progress bar.

Everything here reads :class:`~slung_ctrl.verify.results.VerifyReport` records (and the
:class:`InputError` records of inputs that could not be verified) and nothing else, so the
same report always renders to the same text and, apart from ``timings``, the same bytes.

Exit codes and their aggregation over several inputs::

    0 pass  <  1 fail  <  3 inconclusive or internal error  <  2 bad input or usage

"Worst" is the maximum by that severity (:func:`worst_exit`): a bad file hides no failure
because its own line on stderr names it, and an inconclusive answer outranks a failure
because nothing was proved either way for that file.

JSON (:func:`json_document`, :func:`write_json`): keys sorted, two-space indent, a final
newline; floats rounded to ``JSON_DIGITS`` significant digits (so that last-bit noise of a
BLAS reduction cannot change the bytes), ``-0.0`` written as ``0.0``, ``+-inf`` as the strings
``"inf"``/``"-inf"`` and NaN as ``null`` (as :func:`~slung_ctrl.verify.results.jsonable`).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
import textwrap
import threading
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import IO, Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from ..io import atomic_write
from .results import SCHEMA_VERSION, VerifyReport, jsonable

__all__ = [
    "JSON_DIGITS", "WIDTH", "EXIT_SEVERITY", "VERDICT_OF_EXIT", "InputError", "worst_exit", "unique_names", "fmt_num",
    "format_report", "format_timings", "format_overall", "check_sections", "is_printed_condition", "fmt_headroom", "stable", "json_document", "dumps_json",
    "write_json", "junit_tree", "write_junit", "ProgressBar", "progress_wanted",
]

JSON_DIGITS = 12   # significant digits of every float in the JSON output
WIDTH = 110        # terminal table width [columns]
SIG = 4            # significant digits in the terminal table

EXIT_SEVERITY = {0: 0, 1: 1, 3: 2, 2: 3}
VERDICT_OF_EXIT = {0: "pass", 1: "fail", 3: "inconclusive", 2: "invalid"}

# Units of the region keys of ``requirements.region`` (slung_ctrl.params.Region).
_REGION_UNITS = {"load_position": "m", "load_velocity": "m/s", "load_angle": "rad", "quad_angle": "rad"}


@dataclass(frozen=True, slots=True, kw_only=True)
class InputError:
    """An input that produced no report.

    Parameters
    ----------
    source : str
        The file or folder as given on the command line.
    message : str
        One line, already starting with ``source`` (bad input) or ``"internal error:"``.
    exit_code : {2, 3}
        2 for bad input or usage, 3 for an internal error.
    """

    source: str
    message: str
    exit_code: int

    @property
    def kind(self) -> str:
        """``"invalid"`` (exit code 2) or ``"internal"`` (exit code 3).
        """
        return "invalid" if self.exit_code == 2 else "internal"

    def to_dict(self) -> dict:
        """The error as JSON-ready values.

        Returns
        -------
        dict
            ``source``, ``message``, ``exit_code``, ``kind``.
        """
        return {"source": self.source, "message": self.message, "exit_code": self.exit_code, "kind": self.kind}


def unique_names(names: Iterable[str]) -> list[str]:
    """``names`` made distinct in order: a repeat of ``x`` becomes ``x-2``, ``x-3``, ... (compared
    case-insensitively, for case-insensitive file systems); deterministic by input order.

    Parameters
    ----------
    names : iterable of str
        Names in input order.

    Returns
    -------
    list of str
        The distinct names, same order.
    """
    used: set[str] = set()
    out = []
    for name in names:
        cand, k = name, 2
        while cand.casefold() in used:
            cand, k = f"{name}-{k}", k + 1
        used.add(cand.casefold())
        out.append(cand)
    return out


def worst_exit(codes: Iterable[int]) -> int:
    """The worst exit code by the severity 2 > 3 > 1 > 0 (0 when there is none).

    Parameters
    ----------
    codes : iterable of int
        Exit codes in {0, 1, 2, 3}.

    Returns
    -------
    int
        The most severe one.
    """
    return max(codes, key=EXIT_SEVERITY.__getitem__, default=0)


# --------------------------------------------------------------------------- terminal

def fmt_num(x: Any, sig: int = SIG) -> str:
    """A number with ``sig`` significant digits; ``"inf"``, ``"-inf"``, ``"nan"`` shown as such.

    ``None`` (NaN in a JSON-friendly mapping) prints ``"nan"``; ``-0.0`` prints ``"0"``.

    Parameters
    ----------
    x : number, str, bool or None
        The value (a str is shown as it is, a bool as ``yes``/``no``).
    sig : int
        Significant digits (default ``SIG``).

    Returns
    -------
    str
        The formatted number.
    """
    if x is None:
        return "nan"
    if isinstance(x, str):
        return x
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    v = float(x)
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if v == 0.0:
        return "0"
    return f"{v:.{sig}g}"


def _one_line(s: str) -> str:
    return " ".join(str(s).split())


def _row(marker, cid, status, value, threshold, headroom, unit, w_id, w_unit) -> str:
    return (f"{marker:1} {cid:<{w_id}} {status:<12} {value:>10} {threshold:>10} {headroom:>10} "
            f"{unit:<{w_unit}}").rstrip()


#: Suffixes of the corrected / exact forms of a printed condition id ``prop*.X``.
CORRECTED_SUFFIXES = (".corrected", ".exact")
PRINTED_LABEL = ("the paper's conditions as printed (Props. 1-3): never gating, several are wrong as printed "
                 "(see analysis/ERRATA.md)")
OTHER_LABEL = "not gating: corrected conditions, rate certificates and info"


def is_printed_condition(c) -> bool:
    """True for a non-gating check of a Prop. 1-3 condition exactly as printed (``prop*.X``, not
    ``.corrected``/``.exact``).

    Parameters
    ----------
    c : CheckResult
        A check.

    Returns
    -------
    bool
        Whether it is a printed condition.
    """
    return (not c.required and c.id.startswith("prop")
            and not any(c.id.endswith(suf) for suf in CORRECTED_SUFFIXES))


def check_sections(report: VerifyReport) -> tuple[list, list, list]:
    """(gating, other, printed): the required checks, failures first (fail, then inconclusive,
    then the rest in report order); the other non-gating checks; the paper's printed conditions
    (:func:`is_printed_condition`), both in report order.

    Parameters
    ----------
    report : VerifyReport
        The report.

    Returns
    -------
    gating, other, printed : lists of CheckResult
        The three sections of the terminal table.
    """
    failing = report.failing()
    seen = {id(c) for c in failing}
    gating = failing + [c for c in report.checks if c.required and id(c) not in seen]
    printed = [c for c in report.checks if is_printed_condition(c)]
    other = [c for c in report.checks if not c.required and not is_printed_condition(c)]
    return gating, other, printed


def fmt_headroom(c) -> str:
    """The absolute headroom of a check for a table: ``-`` where it has none to show (a pass/fail
    flag), ``nan`` where its value could not be computed.

    Parameters
    ----------
    c : CheckResult
        A check.

    Returns
    -------
    str
        The headroom in the check's unit, ``-`` or ``nan``.
    """
    h = c.headroom
    if h is None or (isinstance(h, float) and math.isnan(h)):
        return "nan" if math.isnan(c.value) else "-"
    return fmt_num(h)


def format_report(report: VerifyReport, *, width: int = WIDTH) -> str:
    """The terminal table of one report, in sections.

    1. The gating (required) checks: those that did not pass first (fail, then inconclusive),
       each followed by its ``detail``, then the passing ones.
    2. The other non-gating checks (corrected conditions, rate certificates, info).
    3. The paper's printed Prop. 1-3 conditions, labelled as such (several are wrong).

    Columns: required marker (``*``), id, status, value, threshold, headroom, unit. The
    headroom is absolute, in the check's unit (value - threshold, signed so that > 0 is room
    to spare); the relative margin is in the JSON. Then :func:`format_summary`. Lines stay
    within ``width`` columns (an id longer than its column gets a line of its own).

    Parameters
    ----------
    report : VerifyReport
        The report.
    width : int
        Line width [columns] (default ``WIDTH``).

    Returns
    -------
    str
        The table and its summary, newline-separated.
    """
    checks = list(report.checks)
    gating, other, printed = check_sections(report)
    failing_ids = {id(c) for c in report.failing()}
    w_unit = max([4] + [len(c.unit) for c in checks])
    fixed = 2 + 1 + 12 + 3 * 11 + 1 + w_unit       # everything but the id column
    w_id = max(8, min(max([2] + [len(c.id) for c in checks]), width - fixed))
    rule = "-" * min(width, w_id + fixed)
    lines = [f"{report.name}  ({report.source}, sha256 {report.sha256[:12]})",
             _row("", "id", "status", "value", "threshold", "headroom", "unit", w_id, w_unit), rule]

    def add(c, with_detail: bool) -> None:
        cells = (c.status, fmt_num(c.value), fmt_num(c.threshold), fmt_headroom(c), c.unit)
        marker = "*" if c.required else ""
        if len(c.id) > w_id:
            lines.append(f"{marker:1} {c.id}")
            lines.append(_row("", "", *cells, w_id, w_unit))
        else:
            lines.append(_row(marker, c.id, *cells, w_id, w_unit))
        if with_detail and c.detail:
            lines.append(textwrap.fill(_one_line(c.detail), width=width, initial_indent=" " * 6,
                                       subsequent_indent=" " * 6, break_on_hyphens=False))

    def heading(text: str) -> None:
        lines.append(rule)
        lines.extend(textwrap.wrap(text, width=width, subsequent_indent="  ", break_on_hyphens=False))

    lines.append("gating checks (* = required: these decide the verdict)")
    for k, c in enumerate(gating):
        if k and id(gating[k - 1]) in failing_ids and id(c) not in failing_ids:
            lines.append("")                       # failures, then the passing ones
        add(c, id(c) in failing_ids)
    if other:
        heading(OTHER_LABEL)
        for c in other:
            add(c, False)
    if printed:
        heading(PRINTED_LABEL)
        for c in printed:
            add(c, False)
    lines.append(rule)
    lines.append("(* = required: gates the verdict; headroom = value - threshold in the unit, > 0 is room to spare)")
    lines.extend(format_summary(report, width=width))
    return "\n".join(lines)


def format_summary(report: VerifyReport, *, width: int = WIDTH) -> list[str]:
    """Summary lines: the verdict and counts, the certified region box, Monte-Carlo failures.

    Parameters
    ----------
    report : VerifyReport
        The report.
    width : int
        Line width [columns] (default ``WIDTH``).

    Returns
    -------
    list of str
        The wrapped summary lines.
    """
    req = [c for c in report.checks if c.required]
    n = {s: sum(c.status == s for c in req) for s in ("pass", "fail", "inconclusive")}
    out = [f"verdict: {report.verdict.upper()} (exit {report.exit_code}): {n['fail']} required fail, "
           f"{n['inconclusive']} inconclusive, {n['pass']} pass of {len(req)} required "
           f"({len(report.checks) - len(req)} not required)"]
    reg = report.region
    if reg is not None:
        if reg.certified:
            box = ", ".join(f"{k} +-{fmt_num(v)} {_REGION_UNITS.get(k, '')}".rstrip() for k, v in reg.box.items())
            s = f"region: certified box {box}"
            s += f" ({fmt_num(reg.region_factor)} x required"
            s += ", contains it)" if reg.contains_required else ", does NOT contain it)"
            if reg.rate is not None:
                s += f"; rate {fmt_num(reg.rate)} 1/s"
            if reg.sampled_controller and reg.method == "sampled_lkf":
                s += f"; {reg.sampled_controller}"
            elif reg.sampled_controller:
                s += f"; {reg.sampled_controller} (the controller is sampled: inconclusive)"
            if reg.method == "shell":
                s += f"; shell certificate, level {fmt_num(reg.level)}, re-checked"
        else:
            s = f"region: not certified (status {reg.status})"
            if reg.required:
                s += "; required box " + ", ".join(f"{k} +-{fmt_num(v)} {_REGION_UNITS.get(k, '')}".rstrip()
                                                  for k, v in reg.required.items())
        out.append(s)
    inside = dict(report.monte_carlo.inside) if report.monte_carlo is not None else {}
    if inside:
        samples = inside.get("samples", 0)
        if inside.get("error"):
            s = f"monte carlo inside the certified set: did not complete ({inside['error']})"
        elif samples:
            s = f"monte carlo inside the certified set: {inside.get('failures', 'nan')} failures / {samples} runs"
            kinds = dict(inside.get("failure_kinds") or {})
            if inside.get("failures") and kinds:
                s += " (" + ", ".join(f"{k} {v}" for k, v in kinds.items()) + ")"
        else:
            s = "monte carlo inside the certified set: not run (no certified set)"
        out.append(s)
    return [textwrap.fill(s, width=width, subsequent_indent="  ", break_on_hyphens=False) for s in out]


def format_timings(report: VerifyReport, *, extra: Mapping[str, float] | None = None) -> str:
    """The time of each stage [s], then ``extra`` (e.g. the CLI's wall-clock total).

    Parameters
    ----------
    report : VerifyReport
        Supplies ``timings``.
    extra : mapping of str to float, optional
        More named times [s].

    Returns
    -------
    str
        ``timings [s]:`` and one line per stage.
    """
    items = list(dict(report.timings).items()) + list(dict(extra or {}).items())
    w = max([5] + [len(k) for k, _ in items])
    lines = ["timings [s]:"] + [f"  {k:<{w}} {fmt_num(v)}" for k, v in items]
    return "\n".join(lines)


def format_overall(outcomes: Sequence[VerifyReport | InputError]) -> str:
    """One line for several inputs: the worst verdict and the count of each outcome.

    Parameters
    ----------
    outcomes : sequence of VerifyReport or InputError
        One per input.

    Returns
    -------
    str
        The line.
    """
    codes = [o.exit_code for o in outcomes]
    worst = worst_exit(codes)
    counts = {w: 0 for w in ("pass", "fail", "inconclusive", "invalid", "internal error")}
    for o in outcomes:
        if isinstance(o, InputError):
            counts["invalid" if o.exit_code == 2 else "internal error"] += 1
        else:
            counts[o.verdict] += 1
    parts = ", ".join(f"{v} {k}" for k, v in counts.items() if v)
    return f"overall: {VERDICT_OF_EXIT[worst].upper()} (exit {worst}) over {len(outcomes)} inputs: {parts}"


# --------------------------------------------------------------------------- JSON

def stable(x: Any, digits: int = JSON_DIGITS) -> Any:
    """Plain-Python copy of ``x`` with every float rounded to ``digits`` significant digits
    (:func:`slung_ctrl.verify.results.jsonable` with rounding; unknown objects left as they are).

    Parameters
    ----------
    x : object
        The document.
    digits : int
        Significant digits (default ``JSON_DIGITS``).

    Returns
    -------
    object
        The rounded copy.
    """
    return jsonable(x, digits, strict=True)


def json_document(outcomes: Sequence[VerifyReport | InputError], *, multi: bool, timings: bool = False) -> dict:
    """The JSON document of a run.

    Parameters
    ----------
    outcomes : sequence of VerifyReport or InputError
        One per input, in command-line order.
    multi : bool
        False: exactly one report, the document is ``report.to_dict()``. True: a wrapper
        ``{"schema_version", "verdict", "exit_code", "reports": [...], "errors": [...]}``
        where ``verdict`` is the worst outcome (``"invalid"`` for exit code 2).
    timings : bool
        Include each report's ``timings`` (the only field that varies between runs).

    Returns
    -------
    dict
        The document.
    """
    reports = [o for o in outcomes if isinstance(o, VerifyReport)]
    if not multi:
        if len(outcomes) != 1 or len(reports) != 1:
            raise ValueError(f"`outcomes` must hold exactly one report when multi=False, got {len(outcomes)} "
                             f"outcomes with {len(reports)} reports.")
        return stable(reports[0].to_dict(timings=timings))
    worst = worst_exit(o.exit_code for o in outcomes)
    return stable({"schema_version": SCHEMA_VERSION, "verdict": VERDICT_OF_EXIT[worst], "exit_code": worst,
                   "reports": [r.to_dict(timings=timings) for r in reports],
                   "errors": [o.to_dict() for o in outcomes if isinstance(o, InputError)]})


def _reject(o: Any) -> Any:
    raise TypeError(f"Object of type {type(o).__name__} is not JSON serializable.")


def _dump(doc: Any, f: IO[str]) -> None:
    # json.dump with indent streams chunk by chunk: an encoder error leaves a partial
    # temporary file, which atomic_write then removes.
    json.dump(stable(doc), f, sort_keys=True, indent=2, allow_nan=False, ensure_ascii=True, default=_reject)
    f.write("\n")


def dumps_json(doc: Any) -> str:
    """The exact text :func:`write_json` writes.

    Parameters
    ----------
    doc : object
        A JSON document (e.g. from :func:`json_document`).

    Returns
    -------
    str
        Sorted, indented, rounded JSON ending in a newline.
    """
    return json.dumps(stable(doc), sort_keys=True, indent=2, allow_nan=False, ensure_ascii=True,
                      default=_reject) + "\n"


def write_json(path: str | os.PathLike, doc: Any) -> None:
    """Write ``doc`` atomically as stable JSON (see the module docstring).

    Parameters
    ----------
    path : str or PathLike
        Destination file.
    doc : object
        A JSON document.
    """
    atomic_write(path, lambda f: _dump(doc, f))


# --------------------------------------------------------------------------- JUnit

_XML_BAD = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def _x(s: Any) -> str:
    """Text safe for XML 1.0 (control characters removed)."""
    return _XML_BAD.sub("", str(s))


def _summary(c) -> str:
    unit = f" {c.unit}" if c.unit else ""
    return (f"{c.id}: {c.status}, value {fmt_num(c.value)}{unit}, threshold {fmt_num(c.threshold)}{unit}, "
            f"headroom {fmt_headroom(c)}{unit if fmt_headroom(c) not in ('-', 'nan') else ''}, "
            f"margin {fmt_num(c.margin)} (relative)")


def junit_tree(outcomes: Sequence[VerifyReport | InputError], *, timings: bool = False) -> ET.ElementTree:
    """JUnit XML: one ``<testsuite>`` per input, one ``<testcase>`` per check.

    ``classname`` is the check id up to its first dot, ``name`` the check id. A required
    check gets ``<failure>`` when it fails and ``<error>`` when inconclusive; non-required
    checks (the paper's printed conditions, info) are passing testcases whose
    ``<system-out>`` states their status, so that CI marks exactly what the exit code gates.
    An input without a report is a suite of one testcase ``input.load`` (bad input) or
    ``input.verify`` (internal error) with an ``<error>``. Suite names are unique
    (:func:`unique_names`: a repeated name gets ``-2``, ``-3``, ... in input order).

    Parameters
    ----------
    outcomes : sequence of VerifyReport or InputError
        One per input.
    timings : bool
        Include each suite's time (default False).

    Returns
    -------
    xml.etree.ElementTree.ElementTree
        The ``<testsuites>`` tree.
    """
    root = ET.Element("testsuites", name="slung-verify")
    totals = {"tests": 0, "failures": 0, "errors": 0}
    # suite names must be unique (CI tools merge suites of one name): repeats get -2, -3, ...
    names = unique_names(_x(o.source if isinstance(o, InputError) else o.name) for o in outcomes)
    for o, suite_name in zip(outcomes, names):
        if isinstance(o, InputError):
            suite = ET.SubElement(root, "testsuite", name=suite_name, tests="1", failures="0", errors="1",
                                  skipped="0")
            case = ET.SubElement(suite, "testcase", classname="input",
                                 name="input.load" if o.exit_code == 2 else "input.verify")
            ET.SubElement(case, "error", type="invalid input" if o.exit_code == 2 else "internal error",
                          message=_x(o.message)).text = _x(o.message)
            totals["tests"] += 1
            totals["errors"] += 1
            continue
        n_fail = sum(c.required and c.status == "fail" for c in o.checks)
        n_err = sum(c.required and c.status == "inconclusive" for c in o.checks)
        attrs = {"name": suite_name, "tests": str(len(o.checks)), "failures": str(n_fail), "errors": str(n_err),
                 "skipped": "0"}
        if timings and o.timings:
            attrs["time"] = f"{sum(float(v) for v in dict(o.timings).values()):.3f}"
        suite = ET.SubElement(root, "testsuite", attrs)
        props = ET.SubElement(suite, "properties")
        for k, v in (("source", o.source), ("sha256", o.sha256), ("verdict", o.verdict),
                     ("exit_code", o.exit_code), ("schema_version", SCHEMA_VERSION)):
            ET.SubElement(props, "property", name=k, value=_x(v))
        for c in o.checks:
            case = ET.SubElement(suite, "testcase", classname=_x(c.id.split(".", 1)[0]), name=_x(c.id))
            if c.required and c.status in ("fail", "inconclusive"):
                tag = "failure" if c.status == "fail" else "error"
                ET.SubElement(case, tag, type=c.status, message=_x(_summary(c))).text = _x(c.detail)
            else:
                note = "required" if c.required else "not required"
                ET.SubElement(case, "system-out").text = _x(f"{note}: {_summary(c)}. {c.detail}".strip())
        totals["tests"] += len(o.checks)
        totals["failures"] += n_fail
        totals["errors"] += n_err
    for k, v in totals.items():
        root.set(k, str(v))
    ET.indent(root)
    return ET.ElementTree(root)


def write_junit(path: str | os.PathLike, outcomes: Sequence[VerifyReport | InputError], *,
                timings: bool = False) -> None:
    """Write :func:`junit_tree` atomically (UTF-8, with an XML declaration).

    Parameters
    ----------
    path : str or PathLike
        Destination file.
    outcomes : sequence of VerifyReport or InputError
        One per input.
    timings : bool
        Include each suite's time (default False).
    """
    tree = junit_tree(outcomes, timings=timings)

    def write(f):
        tree.write(f, encoding="utf-8", xml_declaration=True)
        f.write(b"\n")

    atomic_write(path, write, binary=True)


# --------------------------------------------------------------------------- progress

def progress_wanted(stream: IO, *, disabled: bool = False, environ: Mapping[str, str] | None = None) -> bool:
    """True when a progress bar belongs on ``stream``: a TTY, not disabled, not CI, not a dumb terminal.

    Parameters
    ----------
    stream : file-like
        Where the bar would go (usually stderr).
    disabled : bool
        The user turned progress off (default False).
    environ : mapping, optional
        The environment (default ``os.environ``).

    Returns
    -------
    bool
        Whether to show the bar.
    """
    env = os.environ if environ is None else environ
    if disabled or env.get("CI", "").lower() not in ("", "0", "false") or env.get("TERM") == "dumb":
        return False
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


#: Share of a file's wall time per stage (``slung-verify --timings`` of the bundled example:
#: Monte Carlo is most of a run), for the ETA of the progress bar.
STAGE_WEIGHTS = {"reference": 0.01, "linear": 0.09, "conditions": 0.01, "roa": 0.1, "monte_carlo": 0.79}
#: The ETA is shown once this many seconds have passed and this share of the work is done.
ETA_MIN_ELAPSED = 1.0
ETA_MIN_DONE = 0.02


class ProgressBar:
    """A one-line progress bar, redrawn in place with ``\\r``; a ``progress(stage, fraction)`` callable.

    With several files it counts files ``k/N`` (:meth:`start_file`, :meth:`finish_file`; on a
    cluster several files run at once, each with its own state, :meth:`update`), the
    Monte-Carlo runs done of the file(s) running (the keyword ``runs=(done, total)``) and an
    ETA: elapsed x (1 - p) / p, p the share of the work done (finished files plus the running
    ones' stages, weighted by :data:`STAGE_WEIGHTS`). Thread-safe (a cluster's events arrive
    on another thread).

    Parameters
    ----------
    stream : text stream
        Where to draw (stderr).
    label : str
        Shown before the stage name (the input file when there are several).
    files : int
        Files of the run (1: no file count).
    clock : callable
        Seconds, monotonic (for the ETA).
    """

    def __init__(self, stream: IO, label: str = "", *, files: int = 1, clock: Callable[[], float] = time.monotonic):
        self.stream = stream
        self.label = label
        self.files = max(1, int(files))
        self._clock = clock
        self._t0 = clock()
        self._state: dict[int, tuple] = {}      # running file index -> (label, stage, fraction, runs)
        self._done = 0
        self._finished: set[int] = set()       # a late event of a finished file is dropped
        self._current = 0
        self._last: tuple | None = None
        self._drawn = 0
        self._lock = threading.RLock()

    def __call__(self, stage: str, fraction: float, *, runs: tuple[int, int] | None = None) -> None:
        self.update(self._current, stage, fraction, runs=runs)

    def start_file(self, index: int, label: str) -> None:
        """File ``index`` (0-based) starts; ``__call__`` now reports its stages.

        Parameters
        ----------
        index : int
            The file's position in the run (0-based).
        label : str
            Its name on the bar (the input file).
        """
        with self._lock:
            self._current = index
            self.label = label
            self._state[index] = (label, "", 0.0, None)

    def finish_file(self, index: int) -> None:
        """File ``index`` is done (verified or not); counted from the next update on (no redraw
        here: the caller prints the file's outcome first).

        Parameters
        ----------
        index : int
            The file's position in the run (0-based); a file finished twice counts once, and its
            later events are dropped.
        """
        with self._lock:
            self._state.pop(index, None)
            if index not in self._finished:
                self._finished.add(index)
                self._done = min(self.files, self._done + 1)

    def update(self, index: int, stage: str, fraction: float, *, runs: tuple[int, int] | None = None,
               label: str | None = None) -> None:
        """Stage ``stage`` of file ``index`` is ``fraction`` done (``runs`` Monte-Carlo runs of a total).

        Parameters
        ----------
        index : int
            The file's position in the run (0-based); ignored once the file is finished.
        stage : str
            The stage name (a key of :data:`STAGE_WEIGHTS` counts towards the ETA).
        fraction : float
            Share of the stage done, clipped to [0, 1] (NaN or not a number: 0).
        runs : (int, int), optional
            Monte-Carlo runs ``(done, total)``; None keeps the file's last count within the same stage.
        label : str, optional
            The file's name on the bar; None keeps its last one.
        """
        try:
            f = float(fraction)
        except (TypeError, ValueError):
            f = 0.0
        f = 0.0 if math.isnan(f) else min(1.0, max(0.0, f))
        with self._lock:
            if index in self._finished:
                return
            old = self._state.get(index)
            name = label if label is not None else (old[0] if old else self.label)
            if runs is None and old is not None and old[1] == stage:
                runs = old[3]
            self._state[index] = (name, stage, f, runs)
            self._draw()

    def _share(self) -> float:
        """The share of the run's work done, in [0, 1]."""
        order = list(STAGE_WEIGHTS)
        part = 0.0
        for _, stage, f, _ in self._state.values():
            if stage in STAGE_WEIGHTS:
                k = order.index(stage)
                part += sum(STAGE_WEIGHTS[s] for s in order[:k]) + STAGE_WEIGHTS[stage] * f
        return min(1.0, (self._done + part) / self.files)

    def _text(self) -> tuple[tuple, str]:
        """The line: files k/N, Monte-Carlo runs, ETA (short, first: a narrow terminal cuts the
        end), then the stage bar of the file furthest into Monte Carlo (else in its stage)."""
        running = sorted(self._state.items())
        parts = []
        if self.files > 1:
            parts.append(f"files {self._done}/{self.files}" + (f" ({len(running)} running)" if len(running) > 1 else ""))
        mc = [s[3] for _, s in running if s[3] is not None and s[1] == "monte_carlo"]
        if mc:
            parts.append(f"mc runs {sum(d for d, _ in mc)}/{sum(t for _, t in mc)}")
        elapsed = self._clock() - self._t0
        p = self._share()
        eta = None
        if elapsed >= ETA_MIN_ELAPSED and ETA_MIN_DONE <= p < 1.0:
            eta = elapsed * (1.0 - p) / p
            parts.append(f"ETA {int(eta) // 60}:{int(eta) % 60:02d}")
        if running:
            label, stage, f, _ = max((s for _, s in running), key=lambda s: (s[1] == "monte_carlo", s[2]))
            bar_w = 24 if self.files == 1 else 12
            filled = int(round(bar_w * f))
            head = f"{label}: " if label else ""
            parts.append(f"{head}{stage} [{'#' * filled}{'.' * (bar_w - filled)}] {int(round(100 * f)):3d}%")
        key = (self._done, tuple((i, s[1], int(round(100 * s[2])), s[3]) for i, s in running),
               None if eta is None else int(eta))
        return key, " | ".join(parts)

    def _draw(self) -> None:
        key, text = self._text()
        if key == self._last:
            return
        self._last = key
        cols = shutil.get_terminal_size((80, 24)).columns
        text = text[: max(10, cols - 1)]
        try:
            self.stream.write("\r" + text.ljust(self._drawn))
            self.stream.flush()
        except (OSError, ValueError):   # a broken terminal must not break verification
            return
        self._drawn = len(text)

    @contextlib.contextmanager
    def paused(self):
        """Erase the bar and hold it (no redraw from another thread) while the block prints.

        Yields
        ------
        None
            The bar is erased and its lock held for the duration of the ``with`` block.
        """
        with self._lock:
            self.close()
            yield

    def close(self) -> None:
        """Erase the bar (before the table goes to stdout); the next update draws it again."""
        with self._lock:
            if self._drawn:
                with contextlib.suppress(OSError, ValueError):
                    self.stream.write("\r" + " " * self._drawn + "\r")
                    self.stream.flush()
            self._drawn = 0
            self._last = None


