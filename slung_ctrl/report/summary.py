"""The report's first-screen figure: every gating check at a glance.

Drawn from the :class:`~slung_ctrl.verify.results.VerifyReport` alone (no physics is re-run):
one bar per required check, in the order of the gating table (failures first), its length the
check's ``margin`` (> 0 passes; relative for most checks, see each check's detail) clipped to
``+-MARGIN_CLIP``, its colour the status, and its label the status with the absolute headroom
in the check's unit.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from ..verify.output import check_sections, fmt_headroom
from ..verify.results import VerifyReport
from .figures import new_figure

__all__ = ["gating_figure", "draw_gating", "figure_height", "MARGIN_CLIP", "STATUS_COLOURS"]

MARGIN_CLIP = 2.0    # bars end at +-2 (a relative margin of 200 %); longer ones get an arrow
STATUS_COLOURS = {"pass": "#2e8b57", "fail": "#c0392b", "inconclusive": "#d4a017", "info": "#888888"}
ROW_IN = 0.165       # [in] per check


def gating_figure(report: VerifyReport) -> Figure:
    """Horizontal bars of the required checks' margins, labelled with status and headroom.

    Parameters
    ----------
    report : VerifyReport
        The report.

    Returns
    -------
    matplotlib.figure.Figure
        The bar chart.
    """
    gating, _, _ = check_sections(report)
    fig, axs = new_figure(figure_height(report), 1, 1, _title(report), left=LEFT_IN, right=RIGHT_IN, top=0.42,
                       bottom=0.42)
    _draw(axs[0, 0], gating)
    return fig


def figure_height(report: VerifyReport) -> float:
    """Height [in] of the figure (it grows with the number of gating checks).

    Parameters
    ----------
    report : VerifyReport
        The report.

    Returns
    -------
    float
        Height [in].
    """
    return 0.95 + ROW_IN * max(1, sum(c.required for c in report.checks))


def draw_gating(fig: Figure, rect: tuple, report: VerifyReport) -> None:
    """The same bars drawn into ``fig`` (a PDF text page) inside ``rect`` = (left, bottom, width,
    height) in figure fractions, the title above them.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The page.
    rect : (float, float, float, float)
        (left, bottom, width, height) in figure fractions.
    report : VerifyReport
        The report.
    """
    gating, _, _ = check_sections(report)
    W, H = fig.get_size_inches()
    x0, y0, w, h = rect
    ax = fig.add_axes((x0 + LEFT_IN / W, y0 + 0.42 / H, w - (LEFT_IN + RIGHT_IN) / W, h - 0.84 / H))
    ax.set_title(_title(report), fontsize=8.5)
    _draw(ax, gating)


LEFT_IN, RIGHT_IN = 3.3, 1.55     # [in] room for the check ids and the headroom labels


def _title(report: VerifyReport) -> str:
    return f"Gating checks of '{report.name}': verdict {report.verdict.upper()} (exit {report.exit_code})"


def _draw(ax, gating) -> None:
    y = np.arange(len(gating))[::-1].astype(float)
    for yk, c in zip(y, gating):
        m = c.margin
        col = STATUS_COLOURS.get(c.status, "#888888")
        if math.isnan(m):
            ax.plot([0.0], [yk], marker="x", color=col, ms=5, mew=1.2)
        else:
            w = float(np.clip(m, -MARGIN_CLIP, MARGIN_CLIP))
            ax.barh(yk, w, height=0.62, color=col, alpha=0.85, lw=0)
            if abs(m) > MARGIN_CLIP:
                ax.plot([w], [yk], marker=">" if m > 0 else "<", color=col, ms=5)
            if w == 0.0:
                ax.plot([0.0], [yk], marker="o", color=col, ms=3.5)
        h = fmt_headroom(c)
        unit = f" {c.unit}" if c.unit and h not in ("-", "nan") else ""
        sign = "+" if h not in ("-", "nan", "inf") and not h.startswith("-") and h != "0" else ""
        ax.text(1.02, yk, f"{c.status}  {sign}{h}{unit}", transform=ax.get_yaxis_transform(), va="center",
                ha="left", fontsize=6.5, color=col if c.status != "pass" else "0.15")
    ax.axvline(0.0, color="0.2", lw=0.8)
    ax.set_xlim(-MARGIN_CLIP * 1.08, MARGIN_CLIP * 1.08)
    ax.set_ylim(-0.7, len(gating) - 0.3)
    ax.set_yticks(y)
    ax.set_yticklabels([c.id for c in gating], fontsize=6.5)
    ax.grid(axis="y", visible=False)
    ax.set_xlabel(f"margin (> 0 passes; relative for most checks), clipped to +-{MARGIN_CLIP:g}")
    ax.text(1.02, 1.0, "status  headroom", transform=ax.transAxes, va="bottom", ha="left", fontsize=6.5,
            weight="bold")
