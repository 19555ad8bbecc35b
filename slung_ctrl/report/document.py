"""The report as a renderer-neutral document: headings, paragraphs, tables and figures.

:func:`build_document` turns a :class:`~slung_ctrl.verify.results.VerifyReport` (and the
:class:`~slung_ctrl.config.VerifyConfig` it came from) into a :class:`Document`; the HTML and
PDF renderers (:mod:`.html`, :mod:`.pdf`) walk the same blocks, so both files carry the same
content. Figures are blocks holding a zero-argument builder; they are built once by
:func:`slung_ctrl.report.render` and drawn by both renderers. Nothing here is timed or
dated: the document depends only on the report, the config, the seed and the command line.
"""

from __future__ import annotations

import platform
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..verify.output import OTHER_LABEL, check_sections, fmt_headroom, fmt_num, format_summary
from ..verify.results import VerifyReport

__all__ = ["Heading", "Para", "Table", "FigureBlock", "Document", "build_document", "sorted_checks", "check_group",
           "proposition_rows", "fmt_matrix", "STATUS_ORDER", "MATRIX_SIG", "MATRIX_ZERO"]

STATUS_ORDER = {"fail": 0, "inconclusive": 1, "pass": 2, "info": 3}
MATRIX_SIG = 4       # significant digits of matrix entries
MATRIX_ZERO = 1e-9   # entries below MATRIX_ZERO x the matrix's largest |entry| print as 0 (rounding noise)


@dataclass(frozen=True, slots=True)
class Heading:
    """Section heading; ``anchor`` is its HTML id.

    Attributes
    ----------
    level : int
        1 for a section, 2 for a subsection.
    text : str
        The heading.
    anchor : str
        HTML id ('' : derived from ``text``).
    """

    level: int
    text: str
    anchor: str = ""


@dataclass(frozen=True, slots=True)
class Para:
    """A paragraph. ``style``: "" (plain), "verdict-pass|fail|inconclusive", "why", "note" or "mono".

    Attributes
    ----------
    text : str
        The paragraph.
    style : str
        "" (plain), "verdict-pass|fail|inconclusive", "why", "note" or "mono".
    """

    text: str
    style: str = ""


@dataclass(frozen=True, slots=True)
class Table:
    """A table of strings. ``status_col`` (index) colours rows by their status cell;
    ``wide_col`` (index) is the column that wraps first in the PDF (a detail text).

    Attributes
    ----------
    columns : tuple of str
        Column headers.
    rows : tuple of tuples of str
        The cells.
    caption : str
        Caption ('' for none).
    status_col : int or None
        Index of the status column that colours rows.
    wide_col : int or None
        Index of the column that wraps first in the PDF.
    numeric : tuple of int
        Indices of right-aligned columns.
    """

    columns: tuple
    rows: tuple
    caption: str = ""
    status_col: int | None = None
    wide_col: int | None = None
    numeric: tuple = ()  # indices of right-aligned columns


@dataclass(frozen=True, slots=True)
class FigureBlock:
    """A figure: ``build()`` returns a matplotlib Figure (called once per render).

    ``inline``, when given, is ``(height_in, draw)`` with ``draw(fig, rect)`` drawing the same
    figure into a text page (rect in figure fractions): the PDF then shows it in the text flow
    (the first page) instead of on a page of its own.

    Attributes
    ----------
    key : str
        Unique key (the SVG and figure maps use it).
    title : str
        Figure title.
    caption : str
        Caption text.
    build : callable
        ``build() -> matplotlib.figure.Figure``.
    inline : (float, callable) or None
        ``(height_in, draw)`` for a figure drawn into the text flow of the PDF.
    """

    key: str
    title: str
    caption: str
    build: Callable = field(repr=False, compare=False)
    inline: tuple | None = field(default=None, repr=False, compare=False)


@dataclass(frozen=True, slots=True)
class Document:
    """The report as a renderer-neutral list of blocks (HTML and PDF render the same document).

    Attributes
    ----------
    title, subtitle : str
        Title and subtitle lines.
    blocks : tuple
        Heading, Para, Table and FigureBlock records, in order.
    """
    title: str
    subtitle: str
    blocks: tuple

    def figures(self) -> list[FigureBlock]:
        """The figure blocks, in document order.

        Returns
        -------
        list of FigureBlock
            Every :class:`FigureBlock` of ``blocks``.
        """
        return [b for b in self.blocks if isinstance(b, FigureBlock)]


# ----------------------------------------------------------------------------- helpers

def _f(x, sig: int = 4) -> str:
    return fmt_num(x, sig)


def fmt_matrix(M) -> list[list[str]]:
    """Entries of ``M`` at ``MATRIX_SIG`` significant digits, with those below ``MATRIX_ZERO``
    times the largest |entry| shown as ``0`` (1e-16 next to 1e3 is rounding noise, not data).

    Parameters
    ----------
    M : array_like, 2-D
        The matrix.

    Returns
    -------
    list of list of str
        Formatted entries, row by row.
    """
    M = np.asarray(M, float)
    finite = np.abs(M[np.isfinite(M)])
    scale = float(finite.max()) if finite.size else 0.0
    return [[("0" if np.isfinite(v) and abs(v) <= MATRIX_ZERO * scale else _f(v, MATRIX_SIG)) for v in row]
            for row in M]


def _matrix_rows(M, names=None) -> tuple:
    M = np.asarray(M, float)
    names = names or [str(k) for k in range(M.shape[0])]
    return tuple((names[r], *cells) for r, cells in enumerate(fmt_matrix(M)))


def _kv(mapping, skip=()) -> tuple:
    rows = []
    for k, v in dict(mapping or {}).items():
        if k in skip:
            continue
        if isinstance(v, dict):
            v = ", ".join(f"{kk} {_f(vv) if not isinstance(vv, str) else vv}" for kk, vv in v.items())
        elif isinstance(v, (list, tuple)):
            v = "[" + ", ".join(_f(x) if not isinstance(x, str) else x for x in v) + "]"
        elif not isinstance(v, str):
            v = _f(v)
        rows.append((str(k), v))
    return tuple(rows)


def check_group(c) -> int:
    """0 required and not passing, 1 not required and not passing, 2 pass, 3 info.

    Parameters
    ----------
    c : CheckResult
        A check.

    Returns
    -------
    int
        The group, 0 to 3.
    """
    bad = c.status in ("fail", "inconclusive")
    return 0 if (bad and c.required) else 1 if bad else 2 if c.status == "pass" else 3


def sorted_checks(report: VerifyReport) -> list:
    """Every check, failing ones first: required checks that did not pass (fail before
    inconclusive), then the other non-passing checks, then passes, then info; report order
    within each.

    Parameters
    ----------
    report : VerifyReport
        The report.

    Returns
    -------
    list of CheckResult
        All checks, sorted.
    """
    idx = {id(c): n for n, c in enumerate(report.checks)}
    return sorted(report.checks, key=lambda c: (check_group(c), STATUS_ORDER.get(c.status, 9), idx[id(c)]))


_VARIANTS = (".corrected", ".exact")


def proposition_rows(report: VerifyReport) -> list[tuple]:
    """Rows (base id, printed check or None, variant suffix, corrected/exact check or None).

    A condition id ``prop*.X`` is the printed form; ``prop*.X.corrected`` / ``.exact`` are its
    corrected forms. One row per printed form without a correction, one per correction.

    Parameters
    ----------
    report : VerifyReport
        The report.

    Returns
    -------
    list of tuple
        (base id, printed CheckResult or None, suffix, corrected CheckResult or None).
    """
    props = [c for c in report.checks if c.id.startswith("prop")]
    by_id = {c.id: c for c in props}
    bases: list[str] = []
    for c in props:
        base = c.id
        for suf in _VARIANTS:
            if c.id.endswith(suf):
                base = c.id[: -len(suf)]
        if base not in bases:
            bases.append(base)
    rows = []
    for base in bases:
        printed = by_id.get(base)
        variants = [(suf, by_id[base + suf]) for suf in _VARIANTS if base + suf in by_id]
        if not variants:
            rows.append((base, printed, "", None))
        for suf, c in variants:
            rows.append((base, printed, suf.lstrip("."), c))
    return rows


def _cell_check(c) -> tuple:
    if c is None:
        return ("-", "", "", "")
    return (c.status, _f(c.value), _f(c.threshold), fmt_headroom(c))


def _check_rows(checks, *, detail) -> tuple:
    """Table rows (#, id, status, value, threshold, headroom, unit, detail); ``detail(c)`` says
    whether the row carries its detail text."""
    return tuple((str(k + 1), c.id, c.status, _f(c.value), _f(c.threshold), fmt_headroom(c), c.unit,
                  c.detail if detail(c) else "") for k, c in enumerate(checks))


_CHECK_COLUMNS = ("#", "check id", "status", "value", "threshold", "headroom", "unit", "detail")


# ----------------------------------------------------------------------------- sections

def _verdict_section(report: VerifyReport, figs) -> list:
    """The first screen: the verdict, the gating checks (failures first, with their details)
    and the summary figure of their margins."""
    req = [c for c in report.checks if c.required]
    n = {s: sum(c.status == s for c in req) for s in ("pass", "fail", "inconclusive")}
    gating, other, printed = check_sections(report)
    failing = {id(c) for c in report.failing()}
    out = [Heading(1, "Verdict", "verdict"),
           Para(f"{report.verdict.upper()} (exit code {report.exit_code}): {n['fail']} required check(s) fail, "
                f"{n['inconclusive']} inconclusive, {n['pass']} pass of {len(req)} required; "
                f"{len(report.checks) - len(req)} further checks are reported and never gate.",
                f"verdict-{report.verdict}")]
    for line in format_summary(report, width=10_000)[1:]:      # the region and Monte-Carlo lines
        out.append(Para(line, "mono"))
    out.append(Table(_CHECK_COLUMNS, _check_rows(gating, detail=lambda c: id(c) in failing),
                     caption=f"The {len(gating)} gating checks (required: they decide the verdict), those that did "
                             "not pass first, with their details. Headroom: value - threshold in the check's unit, "
                             "signed so that > 0 is room to spare (threshold - value where smaller is better); "
                             "the relative margin is in the JSON.",
                     status_col=2, wide_col=7, numeric=(0, 3, 4, 5)))
    out.append(figs.block_from("summary", "Gating checks at a glance",
                               "One bar per gating check, in the order of the table above: its margin (the JSON "
                               "'margin', > 0 passes; relative for most checks, each check's detail states its "
                               "scale) clipped to +-2, coloured by status; on the right the status and the absolute "
                               "headroom in the check's unit.", _summary_builder(report), _summary_inline(report)))
    if other or printed:
        out.append(Para(f"Not gating: {len(other)} corrected conditions, rate certificates and info checks "
                        f"(section '{OTHER_LABEL[0].upper() + OTHER_LABEL[1:]}') and the paper's {len(printed)} "
                        "printed Prop. 1-3 conditions (their own section: several are wrong as printed).", "note"))
    return out


def _summary_inline(report: VerifyReport) -> tuple:
    from .summary import draw_gating, figure_height

    return figure_height(report), lambda fig, rect: draw_gating(fig, rect, report)


def _summary_builder(report: VerifyReport):
    def build():
        from .summary import gating_figure

        return gating_figure(report)
    return build


def _other_section(report: VerifyReport) -> list:
    _, other, _ = check_sections(report)
    if not other:
        return []
    return [Heading(1, OTHER_LABEL[0].upper() + OTHER_LABEL[1:], "not-gating"),
            Table(_CHECK_COLUMNS, _check_rows(other, detail=lambda c: True),
                  caption="Reported, never gating: the corrected and exact forms of the Prop. 1-3 conditions "
                          "(necessary, not sufficient: only the region certificate, re-checked, gates), the Prop. "
                          "1-2 rate certificates and info.", status_col=2, wide_col=7, numeric=(0, 3, 4, 5))]


def _details_section(report: VerifyReport) -> list:
    gating, _, _ = check_sections(report)
    return [Heading(1, "Gating checks: details", "gating-details"),
            Table(_CHECK_COLUMNS, _check_rows(gating, detail=lambda c: True),
                  caption="Every gating check with its detail (the formula and how the margin is scaled).",
                  status_col=2, wide_col=7, numeric=(0, 3, 4, 5))]


def _vehicle_section(report: VerifyReport, config) -> list:
    v, g = config.vehicle, config.gains
    kap = v.hover_thrust / (v.quad_mass * v.cable_length)
    veh = (("m_Q", "quadrotor mass", _f(v.quad_mass, 6), "kg"),
           ("m_L", "load mass", _f(v.load_mass, 6), "kg"),
           ("l", "cable length", _f(v.cable_length, 6), "m"),
           ("J_Q", "quadrotor roll inertia (planar)", _f(v.planar_inertia, 6), "kg m^2"),
           ("g", "gravity", _f(v.gravity, 6), "m/s^2"),
           ("(m_Q + m_L) g", "hover thrust", _f(v.hover_thrust, 6), "N"),
           ("kappa", "f/(m_Q l) at hover", _f(kap, 6), "1/s^2"),
           ("f_max", "thrust limit", _f(config.thrust_max) if config.thrust_max is not None else "none", "N"),
           ("f_min", "thrust floor", _f(config.thrust_min) if config.thrust_min is not None else "none", "N"),
           ("M_max", "moment limit", _f(config.moment_max) if config.moment_max is not None else "none", "N m"))
    gains = (("quadrotor attitude", "(25)", _f(g.quad_attitude[0], 6), _f(g.quad_attitude[1], 6)),
             ("load attitude", "(29)", _f(g.load_attitude[0], 6), _f(g.load_attitude[1], 6)),
             ("load position", "(35)-(37)", _f(g.load_position[0], 6), _f(g.load_position[1], 6)))
    req = config.requirements
    reqs = (("phase margin", _f(req.phase_margin_deg), "deg"), ("gain margin", _f(req.gain_margin_db), "dB"),
            ("tier separation", _f(req.tier_separation), ""), ("decay rate", _f(req.decay_rate), "1/s"),
            *((f"region.{k}", _f(val), {"load_position": "m", "load_velocity": "m/s"}.get(k, "rad"))
              for k, val in req.region.as_dict().items()))
    ref = (("kind", config.reference.kind), *((str(k), str(val)) for k, val in dict(config.reference.params).items()))
    return [Heading(1, "Vehicle and gains", "vehicle"),
            Para(f"Gain set '{report.name}' from {report.source} (sha256 {report.sha256})."),
            Table(("symbol", "quantity", "value", "unit"), veh, caption="Vehicle (SI units).", numeric=(2,)),
            Table(("tier", "equation", "k_p", "k_d"), gains, caption="Cascade gains.", numeric=(2, 3)),
            Table(("reference", "value"), ref, caption="Reference motion."),
            Table(("requirement", "value", "unit"), reqs, caption="Requirements of the gate.", numeric=(1,))]


def _linear_section(report: VerifyReport, config, loops_at: dict, figs) -> list:
    lin = report.linear
    out = [Heading(1, "Linear analysis of the tiers", "linear"),
           Para("Each tier's loop L is broken at its own command with the inner tiers closed (small-angle "
                "linearisation, slung_ctrl.verify.linear); T is its command response. Gain margins are exact "
                "root-locus margins; the figures are recomputed from the same transfer functions.")]
    if lin is None:
        return out
    for label, pt in lin.points.items():
        tiers = dict(pt.get("tiers") or {})
        rows = []
        for name, a in tiers.items():
            poles = "; ".join(f"{_f(re)}{'+' if im >= 0 else '-'}{_f(abs(im))}j" for re, im in a.get("poles", []))
            rows.append((name, "yes" if a.get("stable") else "NO", _f(a.get("pm_deg")), _f(a.get("wgc")),
                         _f(a.get("gm_db")), _f(a.get("gm_up")), _f(a.get("gm_down")), _f(a.get("wpc")),
                         _f(a.get("delay_margin")), _f(a.get("bandwidth")), poles))
        out.append(Heading(2, f"Operating point '{label}' (kappa = {_f(pt.get('kappa'), 6)} 1/s^2)", f"linear-{label}"))
        out.append(Table(("tier", "stable", "PM [deg]", "w_gc [rad/s]", "GM [dB]", "gain up x", "gain down x",
                          "w_pc [rad/s]", "delay margin [s]", "bandwidth [rad/s]", "closed-loop poles [1/s]"),
                         tuple(rows), caption="Margins and closed-loop figures per tier.", wide_col=10,
                         numeric=tuple(range(2, 10))))
        shape_rows = []
        for name, a in tiers.items():
            ls = dict(a.get("loop_shape") or {})
            d = dict(ls.get("disk") or {})
            shape_rows.append((name, _f(d.get("alpha")), _f(d.get("gain_db")), _f(d.get("phase_deg")), _f(d.get("w")),
                               _f(ls.get("ms")), _f(ls.get("mt")), _f(a.get("delay_margin"))))
        if any(r[1] != _f(None) for r in shape_rows):
            timing = lin.timing
            cap = "Loop shapes per tier: balanced disk margin (skew 0), sensitivity peaks, delay margin."
            if timing:
                cap += (f" Sampled controller {_f(timing.get('rate_hz'))} Hz, latency {_f(timing.get('delay_s'))} s, "
                        f"effective delay {_f(timing.get('effective_delay_s'))} s (latency + T/2 of the hold), in "
                        "every tier where f and M reach the plant.")
            out.append(Table(("tier", "disk alpha", "disk GM [dB]", "disk PM [deg]", "w worst [rad/s]", "Ms", "Mt",
                              "delay margin [s]"), tuple(shape_rows), caption=cap, numeric=tuple(range(1, 8))))
        sep = dict(lin.separation.get(label) or {})
        if sep:
            out.append(Table(("bandwidth ratio", "value", "required"),
                             tuple((k, _f(v), _f(config.requirements.tier_separation)) for k, v in sep.items()),
                             caption="Time-scale separation between consecutive tiers.", numeric=(1, 2)))
        loops = loops_at.get(label)
        if loops is not None:
            kap = _f(pt.get("kappa"), 6)
            out.append(figs.block(f"bode-{label}", f"Bode plots at '{label}'",
                                  "Magnitude and phase of each tier's loop L (|T| dashed); phase margin (PM) at the "
                                  "gain crossover and gain margin (GM) at the phase crossover marked with the "
                                  "report's values; the triangle marks the -3 dB bandwidth of T.",
                                  "bode_figure", loops, tiers, title=f"Bode plots of the tier loops, {label} (kappa {kap})"))
            out.append(figs.block(f"nyquist-{label}", f"Nyquist plots at '{label}'",
                                  "Each tier's loop L(jw) with the -1 point and the region the balanced disk margin "
                                  "keeps it out of (shaded, from the report's disk gain interval); the dot marks the "
                                  "worst frequency.",
                                  "nyquist_figure", loops, tiers, title=f"Nyquist plots of the tier loops, {label}"))
            out.append(figs.block(f"step-{label}", f"Step responses at '{label}'",
                                  "Unit-step response of each tier's command response T with the 2 % band.",
                                  "step_figure", loops, title=f"Step responses of the tiers, {label} (kappa {kap})"))
            out.append(figs.block(f"poles-{label}", f"Pole map at '{label}'",
                                  "Closed-loop poles of each tier (circles) and eigenvalues of the full 8-state "
                                  "closed-loop Jacobian at the reference's start (crosses); right: zoom on the slow "
                                  "poles with damping-ratio rays.",
                                  "pole_figure", loops, lin.closed_loop_eigenvalues,
                                  title=f"Pole map, {label}"))
    if lin.range:
        rng = dict(lin.range)
        out.append(figs.block("range-margins", "Margins across the vehicle range",
                              f"Hover margins of each tier and the steady load offset for the {len(rng['points'])} "
                              f"plants analysed over the box {rng['box']} (grid, vertices and the finer search near "
                              "the worst grid point), nominal controller; required values dashed.",
                              "range_margins_figure", rng,
                              dict(report.settings.requirements) if report.settings is not None else {},
                              title="Margins across the vehicle range"))
    eig = lin.closed_loop_eigenvalues or []
    if eig:
        s = ", ".join(f"{_f(re)}{'+' if im >= 0 else '-'}{_f(abs(im))}j" for re, im in eig)
        txt = f"Eigenvalues of the 8-state closed-loop Jacobian (finite differences of the nonlinear model): {s}."
        if lin.jacobian_vs_analytic is not None:
            txt += f" Largest difference from the analytic hover matrix: {_f(lin.jacobian_vs_analytic)}."
        out.append(Para(txt))
    return out


def _proposition_section(report: VerifyReport) -> list:
    rows = []
    for base, printed, kind, corr in proposition_rows(report):
        p, c = _cell_check(printed), _cell_check(corr)
        detail = " | ".join(x.detail for x in (printed, corr) if x is not None)
        unit = next((x.unit for x in (printed, corr) if x is not None and x.unit), "")
        rows.append((base, *p, kind or "-", *c, unit, detail))
    out = [Heading(1, "The paper's printed conditions (Props. 1-3): not gating, several wrong", "propositions"),
           Para("The gain conditions of Propositions 1-3 exactly as printed in the paper (id prop*.*), several of "
                "which are wrong as printed (see analysis/ERRATA.md; errata ids in the details), next to their "
                "corrected or exact forms (id suffix .corrected / .exact). None of them gates the verdict: a "
                "printed condition that fails says nothing about these gains, and the corrected Prop. 3 chain is "
                "necessary, not sufficient.", "note"),
           Table(("condition", "printed: status", "value", "threshold", "headroom", "form",
                  "corrected: status", "value", "threshold", "headroom", "unit", "detail"), tuple(rows),
                 caption="Printed versus corrected conditions (status columns coloured: the corrected one). "
                         "Headroom: absolute, in the unit, > 0 is room to spare.",
                 status_col=6, wide_col=11, numeric=(2, 3, 4, 7, 8, 9))]
    consts = dict(report.settings.constants) if report.settings is not None else {}
    if consts:
        src = dict(consts.get("sources") or {})
        out.append(Table(("constant", "value", "source"),
                         tuple((k, _f(v, 6), src.get(k, "")) for k, v in consts.items() if k != "sources"),
                         caption="Proof constants used by the conditions.", wide_col=2, numeric=(1,)))
    return out


def _certificate_section(report: VerifyReport) -> list:
    from ..verify.roa import STATE_NAMES

    out = [Heading(1, "Certificates", "certificates"),
           Para("Lyapunov certificates found by an SDP solver and re-checked with numpy (a solver status is "
                "never trusted: only the re-check certifies). Re-check margins are relative eigenvalue margins.")]
    for kind, cert in dict(report.certificates).items():
        cert = dict(cert)
        out.append(Heading(2, f"Certificate {kind}", f"cert-{kind}"))
        rows = [("status", str(cert.get("status", "pass" if cert.get("certified") else "inconclusive"))),
                ("certified (re-check passed)", "yes" if cert.get("certified") else "no"),
                ("decay rate [1/s]", _f(cert.get("rate"), 6)),
                ("level", _f(cert.get("level"), 6)),
                ("solver", str(cert.get("solver", ""))),
                ("solver status (reported only)", str(cert.get("solver_status", "")))]
        if "recheck_margin" in cert:
            rows.append(("re-check margin", _f(cert["recheck_margin"], 6)))
        for k, v in dict(cert.get("recheck") or {}).items():
            rows.append((f"re-check: {k}", _f(v, 6) if not isinstance(v, str) else v))
        for k, v in dict(cert.get("extra") or {}).items():
            rows.append((f"extra: {k}", _f(v, 6) if not isinstance(v, (str, dict, list)) else str(v)))
        P = cert.get("P")
        if P is not None:
            ev = np.linalg.eigvalsh(0.5 * (np.asarray(P, float) + np.asarray(P, float).T))
            rows.append(("eig(P) min / max", f"{_f(ev.min(), 6)} / {_f(ev.max(), 6)}"))
            rows.append(("cond(P)", _f(ev.max() / ev.min(), 6) if ev.min() > 0 else "not PD"))
        rows.append(("detail", str(cert.get("detail", ""))))
        out.append(Table(("field", "value"), tuple(rows), caption=f"Certificate {kind}.", status_col=None, wide_col=1))
        if P is not None:
            P = np.asarray(P, float)
            names = list(STATE_NAMES) if P.shape[0] == 8 else [f"z{k + 1}" for k in range(P.shape[0])]
            out.append(Table(("P", *names), _matrix_rows(P, names),
                             caption=f"P of V(z) = z^T P z for {kind} ({P.shape[0]}x{P.shape[0]}).",
                             numeric=tuple(range(1, P.shape[0] + 1))))
    return out


def _region_section(report: VerifyReport, figs, study_builder) -> list:
    from ..verify.roa import STATE_NAMES

    reg, mc = report.region, report.monte_carlo
    out = [Heading(1, "Certified region and Monte Carlo", "region")]
    if reg is not None:
        req, box = reg.required, reg.box
        out.append(Para(f"Certificate status: {reg.status}; certified rate "
                        f"{_f(reg.rate)} 1/s; region factor {_f(reg.region_factor)} "
                        f"({'contains' if reg.contains_required else 'does NOT contain'} the required region). "
                        f"{reg.detail}"))
        out.append(Table(("region key", "required (+-)", "certified box (+-)"),
                         tuple((k, _f(req.get(k)), _f(box.get(k))) for k in req),
                         caption="Required box of initial deviations and the largest certified box (rates zero).",
                         numeric=(1, 2)))
    if reg is not None and reg.axis_extent:
        ax, pr = dict(reg.axis_extent), dict(reg.projection_extent or {})
        bw = list(reg.box_halfwidths or [])
        emp = dict(mc.empirical_axis_extent or {}) if mc is not None else {}
        cons = dict(mc.conservatism or {}) if mc is not None else {}
        un = dict(reg.union_axis_extent or {})
        rows = tuple((n, _f(ax.get(n)), _f(pr.get(n)), _f(bw[k]) if k < len(bw) else "")
                     + ((_f(un.get(n)),) if un else ())
                     + (_f(emp.get(n)) if emp else "not run", _f(cons.get(n)) if cons else "not run")
                     for k, n in enumerate(STATE_NAMES))
        head = (("error", "axis extent", "projection extent", "interval box half-width")
                + (("with axis segments",) if un else ()) + ("empirical axis extent", "conservatism (emp./cert.)"))
        seg = (" \"with axis segments\" is the certified region's extent on each axis alone, the set's or an axis "
               "segment's (states proved to enter the set by validated integration); the conservatism is over it."
               if un else "")
        out.append(Table(head, rows,
                         caption="Extent of the certified set {e^T P e <= 1} per error coordinate (SI units); the "
                                 "empirical extents come from the probes beyond the set (full runs only)." + seg,
                         numeric=tuple(range(1, len(head)))))
    if reg is not None and reg.assumptions:
        out.append(Table(("assumption on the box", "value"), _kv(reg.assumptions),
                         caption="What the interval model assumes on the box, checked.", wide_col=1))
    inside = dict(mc.inside) if mc is not None else {}
    if inside:
        out.append(Table(("Monte Carlo inside the certified set", "value"),
                         _kv(inside, skip=("failed_initial_errors",)),
                         caption="Runs started inside the certified set (half on its boundary).", wide_col=1))
        for k, e in enumerate(inside.get("failed_initial_errors") or []):
            out.append(Para(f"failing initial error {k + 1}: " + ", ".join(f"{n} {_f(v, 6)}" for n, v in e.items()),
                            "why"))
    shells = (mc.shells if mc is not None else None) or []
    if shells:
        out.append(Table(("shell scale", "samples", "converged fraction"),
                         tuple((_f(s.get("scale")), _f(s.get("samples")), _f(s.get("converged_fraction")))
                               for s in shells),
                         caption="Probes on scaled boundaries of the certified set.", numeric=(0, 1, 2)))
    study = study_builder()
    rule = (f"An initial error 'decays' when the run did not diverge and V(e(T)) <= V(e(0)) exp(-2 x {_f(study.rate)} "
            f"x {study.horizon:g}) at T = {study.horizon:g} s")
    rule += {"certificate": " with V the certificate's form and its certified rate.",
             "linearisation": " with V the Lyapunov function of the closed-loop Jacobian A at the start "
                              "(A^T P + P A = -I; no certificate exists) and the rate it guarantees the "
                              "linearisation, 1/(2 lambda_max(P)).",
             "region box": " with V a diagonal form scaled by the required region and the required rate "
                           "(no certificate exists and the Jacobian is not Hurwitz)."}[study.form]
    g = study.outcome[0].shape
    out.append(figs.block("region-slices", "Certified region on 2D slices",
                          f"{rule} Green: decays with the cable taut; orange: decays after the cable went slack; "
                          f"red: does not decay at that rate; black: diverged. Dash-dotted: the empirical boundary "
                          f"(the contour between decaying and other grid points; absent when every point decays). "
                          f"Solid blue: the certified set on the slice; dashed: its projection onto the slice; "
                          f"purple: the required region. A {g[0]} x {g[1]} grid per slice (the other six errors "
                          f"zero), evenly spaced in the symlog axes: linear inside the certified extent, "
                          f"logarithmic out to the physical caps of the Monte-Carlo probes; RK4 step {study.dt:g} s.",
                          "region_slices_figure", study))
    rows = []
    for s, counts in enumerate(study.counts()):
        i, j = study.axes[s]
        rows.append((f"{STATE_NAMES[i]} - {STATE_NAMES[j]}", *(str(v) for v in counts.values()),
                     f"{_f(np.max(np.abs(study.grid[s][0])))} / {_f(np.max(np.abs(study.grid[s][1])))}"))
    from .figures import OUTCOMES

    out.append(Table(("slice", *(v[0] for v in OUTCOMES.values()), "grid extent (x / y)"), tuple(rows),
                     caption=f"Outcome counts of the {study.runs_per_slice} runs per slice.",
                     numeric=tuple(range(1, len(OUTCOMES) + 1))))
    return out


def _tracking_section(figs, run_builder, config) -> list:
    from ..sim.batch import Status
    from ..verify.roa import STATE_NAMES

    run = run_builder()
    flags = [s.name.lower() for s in Status if run.status & s] or ["none"]
    e_end = run.x[-1] - run.x_ref[-1]
    taut = ~run.slack
    rows = (("reference", config.reference.kind),
            ("initial error", ", ".join(f"{n} {_f(v)}" for n, v in zip(STATE_NAMES, run.e0) if v)),
            ("horizon / RK4 step", f"{_f(run.t[-1])} s / {_f(run.dt)} s"),
            ("status flags", ", ".join(flags)),
            ("final load position error", f"{_f(np.hypot(e_end[0], e_end[1]))} m"),
            ("max |swing angle|", f"{_f(np.degrees(np.max(np.abs(run.x[:, 2]))))} deg"),
            ("min tension while taut", f"{_f(run.tension[taut].min()) if taut.any() else 'nan'} N"),
            ("samples slack", str(int(run.slack.sum()))))
    return [Heading(1, "Tracking", "tracking"),
            Para("One closed-loop run of the reference from the all-positive corner of the required region "
                 "(rates zero), on the hybrid planar model with the cascade controller."),
            Table(("run", "value"), rows, caption="Tracking run summary.", wide_col=1),
            figs.block("tracking", "Tracking of the reference",
                       "Load path and quadrotor path in the plane (axes not to scale), swing and roll angles, and "
                       "the cable tension (recomputed from the recorded states with the same controller).",
                       "tracking_figure", run, title=f"Tracking the '{config.reference.kind}' reference")]


def _footer(report: VerifyReport, *, command: str, file_hash: str) -> list:
    from importlib import metadata

    versions = dict(report.versions)
    for pkg in ("matplotlib",):
        try:
            versions.setdefault(pkg, metadata.version(pkg))
        except metadata.PackageNotFoundError:  # pragma: no cover - matplotlib draws this report
            versions.setdefault(pkg, "not installed")
    versions.setdefault("python", platform.python_version())
    st = report.settings
    rows = (("slung-ctrl and solvers", ", ".join(f"{k} {v}" for k, v in versions.items())),
            ("seed", str(None if st is None else st.seed)),
            ("quick mode", "yes" if st is not None and st.quick else "no"),
            ("Monte-Carlo samples", str(None if st is None else st.mc_samples)),
            ("command line", command),
            ("input file", report.source),
            ("input sha256 (verified)", report.sha256),
            ("input sha256 (file now)", file_hash))
    return [Heading(1, "Reproducibility", "reproducibility"),
            Table(("item", "value"), rows, caption="Everything the numbers depend on (timings are left out so "
                                                  "that the same input and seed give the same bytes).", wide_col=1)]


class _FigureFactory:
    """Makes FigureBlocks whose builder looks the figure function up in :mod:`.figures` when
    called (so a replaced function is the one that runs)."""

    def __init__(self):
        self.n = 0

    def block_from(self, key: str, heading: str, caption: str, build: Callable, inline=None) -> FigureBlock:
        """A figure from a zero-argument builder (one that is not in :mod:`.figures`)."""
        self.n += 1
        return FigureBlock(key=key, title=f"Figure {self.n}. {heading}", caption=caption, build=build, inline=inline)

    def block(self, key: str, heading: str, caption: str, func: str, *args, **kw) -> FigureBlock:
        from . import figures

        self.n += 1
        return FigureBlock(key=key, title=f"Figure {self.n}. {heading}", caption=caption,
                           build=lambda: getattr(figures, func)(*args, **kw))


def build_document(report: VerifyReport, config, *, command: str = "", file_hash: str = "") -> Document:
    """The report as a :class:`Document` (runs the slice and tracking simulations).

    Parameters
    ----------
    report : VerifyReport
    config : VerifyConfig
        The configuration the report was computed from (vehicle, gains, reference).
    command : str
        The command line shown in the reproducibility footer.
    file_hash : str
        SHA-256 of the input file as it is now (shown next to the verified one).

    Returns
    -------
    Document
        The report's blocks.
    """
    from ..verify import linear
    from ..verify.checks import build_closed_loop
    from . import figures

    loop = build_closed_loop(config)   # the spec the verification evaluated (same config, same sha256)
    points = report.linear.points if report.linear is not None else {}
    if loop.timing is not None:      # the spec's sampled controller: the same hold and latency as the linear stage
        from ..verify.sampled import actuator as _hold

        hold = _hold(loop.timing)
    else:
        hold = None
    loops_at = {label: linear.tier_loops(loop.vehicle, loop.gains, kappa=float(pt["kappa"]), split=loop.split,
                                         actuator=hold)
                for label, pt in points.items() if pt.get("kappa") is not None}
    cache: dict = {}

    def study():
        if "study" not in cache:
            required = dict((report.region.required if report.region is not None else None)
                            or config.requirements.region.as_dict())
            cache["study"] = figures.slice_study(report, loop, required)
        return cache["study"]

    def run():
        if "run" not in cache:
            cache["run"] = figures.tracking_run(loop, config.requirements.region, config.simulation.horizon,
                                                dt=max(config.simulation.dt, figures.TRACK_DT))
        return cache["run"]

    figs = _FigureFactory()
    blocks = [*_verdict_section(report, figs), *_vehicle_section(report, config),
              *_linear_section(report, config, loops_at, figs), *_details_section(report), *_other_section(report),
              *_proposition_section(report), *_certificate_section(report), *_region_section(report, figs, study),
              *_tracking_section(figs, run, config), *_footer(report, command=command, file_hash=file_hash)]
    return Document(title=f"slung-verify report: {report.name}",
                    subtitle=f"verdict {report.verdict.upper()}; {report.source} (sha256 {report.sha256[:12]})",
                    blocks=tuple(blocks))
