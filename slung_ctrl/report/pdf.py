"""A :class:`~.document.Document` as a PDF (matplotlib ``PdfPages``: text pages and figure pages).

Text blocks flow over A4 pages drawn with ``Figure.text`` (tables in a monospace font,
column widths from their content; a detail column too narrow to read moves to indented lines
under its row). Each figure is a page of its own, A4 wide, with its caption in a strip below.

Text uses the PDF standard fonts (Helvetica, Courier; ``pdf.use14corefonts``): nothing to embed
or subset, which makes text pages about ten times faster to write than with embedded TrueType
(mathtext in the figures still embeds its DejaVu glyphs). Deterministic: no creation or
modification date (``CreationDate``/``ModDate`` = None) and a fixed producer string; the same
document gives the same bytes.
"""

from __future__ import annotations

import contextlib
import io
import logging
import textwrap

import matplotlib

matplotlib.use("Agg")

from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from .document import Document, FigureBlock, Heading, Para, Table  # noqa: E402

__all__ = ["render_pdf", "PAGE", "pdf_metadata"]

PAGE = (8.27, 11.69)                       # A4 portrait [in]
MARGIN = (0.55, 0.6)                       # left/right, top/bottom [in]
MONO = "monospace"                         # Courier under PDF_RC
SANS = "sans-serif"                        # Helvetica under PDF_RC
MONO_ADVANCE = 0.60                        # advance width of Courier [em]
SANS_ADVANCE = 0.54                        # mean advance of Helvetica in running text [em] (wrap estimate)
TABLE_PT = 6.3                             # table font size [pt]
BODY_PT = 8.0
STATUS_COLORS = {"pass": "#146c2e", "fail": "#b3261e", "inconclusive": "#8a5a00", "info": "#555555"}
ROW_FILL = {"fail": "#fde0dc", "inconclusive": "#fff3c4"}
MIN_WIDE = 40                              # narrower detail columns move under their row [chars]
CAPTION_PT = 7.5
#: rc settings while the PDF is drawn: the standard 14 fonts, and an ASCII minus (the standard
#: fonts' WinAnsi encoding has no U+2212).
PDF_RC = {"pdf.use14corefonts": True, "font.family": "sans-serif", "font.sans-serif": ["Helvetica"],
          "font.monospace": ["Courier"], "axes.unicode_minus": False}


@contextlib.contextmanager
def _quiet_font_manager():
    """The standard fonts come in weight "medium" only; matplotlib logs a warning for every
    "normal" text it maps to medium (the wanted choice). Silence just that logger."""
    log = logging.getLogger("matplotlib.font_manager")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        yield
    finally:
        log.setLevel(level)


def pdf_metadata(doc: Document) -> dict:
    """PDF info dictionary without dates (the reproducibility contract).

    Parameters
    ----------
    doc : Document
        The document.

    Returns
    -------
    dict
        ``Title``, ``Subject``, ``Creator``, ``Producer``; ``CreationDate`` and ``ModDate`` None.
    """
    from .. import __version__

    return {"Title": doc.title, "Subject": doc.subtitle, "Creator": f"slung-ctrl {__version__}",
            "Producer": f"matplotlib {matplotlib.__version__}", "CreationDate": None, "ModDate": None}


class _Pager:
    """Flows text lines over A4 pages of a PdfPages file."""

    def __init__(self, pdf, title: str):
        self.pdf, self.title = pdf, title
        self.page_no = 0
        self.fig: Figure | None = None
        self.y = 0.0  # [in] from the top of the page

    @property
    def width_in(self) -> float:
        return PAGE[0] - 2 * MARGIN[0]

    def chars(self, pt: float, advance: float = MONO_ADVANCE) -> int:
        return int(self.width_in * 72.0 / (pt * advance))

    def _new_page(self) -> None:
        self.flush()
        self.fig = Figure(figsize=PAGE)
        self.page_no += 1
        self.fig.text(MARGIN[0] / PAGE[0], 1 - 0.35 / PAGE[1], self.title, fontsize=6.5, color="0.4", family=SANS)
        self.fig.text(1 - MARGIN[0] / PAGE[0], 1 - 0.35 / PAGE[1], f"page {self.page_no}", fontsize=6.5, color="0.4",
                      family=SANS, ha="right")
        self.y = MARGIN[1]

    def flush(self) -> None:
        if self.fig is not None:
            self.pdf.savefig(self.fig)
            self.fig = None

    def room(self, h: float) -> None:
        """Start a new page unless ``h`` inches fit on this one."""
        if self.fig is None or self.y + h > PAGE[1] - MARGIN[1]:
            self._new_page()

    def line(self, s: str, *, pt: float, x: float = 0.0, family: str = MONO, color: str = "k",
             weight: str = "normal", advance: bool = True) -> None:
        """One line at the cursor (x in inches from the left margin)."""
        h = pt * 1.32 / 72.0
        self.room(h)
        self.fig.text((MARGIN[0] + x) / PAGE[0], 1 - (self.y + pt / 72.0) / PAGE[1], s, fontsize=pt, family=family,
                      color=color, weight=weight)
        if advance:
            self.y += h

    def rule(self, lw: float = 0.5) -> None:
        self.room(0.05)
        yy = 1 - (self.y + 0.02) / PAGE[1]
        self.fig.add_artist(Line2D([MARGIN[0] / PAGE[0], 1 - MARGIN[0] / PAGE[0]], [yy, yy], lw=lw, color="0.6",
                                   transform=self.fig.transFigure))
        self.y += 0.05

    def fill(self, h: float, color: str) -> None:
        """A background band of height h [in] from the cursor down (drawn before the text)."""
        self.fig.add_artist(Rectangle((MARGIN[0] / PAGE[0], 1 - (self.y + h) / PAGE[1]), self.width_in / PAGE[0],
                                      h / PAGE[1], transform=self.fig.transFigure, color=color, lw=0, zorder=-1))

    def space(self, h: float) -> None:
        self.y += h


def _wrap(s: str, width: int) -> list[str]:
    s = " ".join(str(s).split())
    if not s:
        return [""]
    return textwrap.wrap(s, width=max(4, width), break_long_words=True, break_on_hyphens=False) or [""]


def _widths(t: Table, total: int) -> tuple[list[int], bool]:
    """Column widths [chars] and whether the wide column moves under its row."""
    nat = [max([len(str(c))] + [len(str(r[k])) for r in t.rows]) for k, c in enumerate(t.columns)]
    nat = [min(w, 64) for w in nat]
    gaps = len(nat) - 1
    below = False
    if t.wide_col is not None:
        rest = sum(w for k, w in enumerate(nat) if k != t.wide_col) + gaps
        if total - rest >= MIN_WIDE or nat[t.wide_col] <= total - rest:
            nat[t.wide_col] = min(nat[t.wide_col], total - rest) if total - rest > 0 else nat[t.wide_col]
        else:
            below = True
            nat[t.wide_col] = 0
    cols = [k for k in range(len(nat)) if not (below and k == t.wide_col)]
    while sum(nat[k] for k in cols) + len(cols) - 1 > total:
        k = max(cols, key=lambda c: nat[c])
        if nat[k] <= 6:
            break
        nat[k] -= 1
    return nat, below


def _table(p: _Pager, t: Table) -> None:
    """A table in monospace: one text object per printed line (plus the coloured status cell)."""
    pt = TABLE_PT
    cw = pt * MONO_ADVANCE / 72.0   # [in] per character
    lh = pt * 1.3 / 72.0
    total = p.chars(pt)
    widths, below = _widths(t, total)
    cols = [k for k in range(len(t.columns)) if not (below and k == t.wide_col)]
    xs, x = {}, 0
    for k in cols:
        xs[k] = x
        x += widths[k] + 1

    def compose(cells: dict, numeric: tuple, skip: int | None) -> list[str]:
        n = max(len(v) for v in cells.values())
        out = []
        for r in range(n):
            buf = ""
            for k in cols:
                s = cells[k][r] if r < len(cells[k]) and k != skip else ""
                s = s.rjust(widths[k]) if k in numeric else s.ljust(widths[k])
                buf = buf.ljust(xs[k]) + s
            out.append(buf.rstrip())
        return out

    def header():
        lines = compose({k: _wrap(t.columns[k], widths[k]) for k in cols}, (), None)
        p.room(len(lines) * lh + 0.05)
        for s in lines:
            p.line(s, pt=pt, weight="bold", advance=False)
            p.y += lh
        p.rule(0.4)

    if t.caption:
        for s in _wrap(t.caption, p.chars(CAPTION_PT, SANS_ADVANCE)):
            p.line(s, pt=CAPTION_PT, family=SANS, weight="bold")
    header()
    top_page = p.page_no
    for row in t.rows:
        cells = {k: _wrap(row[k], widths[k]) if k not in t.numeric else [str(row[k])[: max(widths[k], 1)]]
                 for k in cols}
        lines = compose(cells, t.numeric, t.status_col)
        extra = _wrap(row[t.wide_col], total - 6) if below and str(row[t.wide_col]).strip() else []
        h = (len(lines) + len(extra)) * lh + 0.01
        p.room(h)
        if p.page_no != top_page:       # continued on a new page: repeat the header
            header()
            top_page = p.page_no
        st = row[t.status_col] if t.status_col is not None else ""
        if st in ROW_FILL:
            p.fill(h, ROW_FILL[st])
        y0 = p.y
        for s in lines:
            if s:
                p.line(s, pt=pt, advance=False)
            p.y += lh
        if t.status_col is not None and t.status_col in cols:
            p.y, y1 = y0, p.y
            p.line(str(st), pt=pt, x=xs[t.status_col] * cw, color=STATUS_COLORS.get(st, "k"), weight="bold",
                   advance=False)
            p.y = y1
        for s in extra:
            p.line(s, pt=pt - 0.5, x=6 * cw, color="0.3", advance=False)
            p.y += lh
        p.y += 0.01
    p.space(0.12)


def _figure_page(p: _Pager, fig: Figure, block: FigureBlock) -> None:
    """The figure as a page: A4 wide, its caption in a strip added below the axes."""
    from .figures import relayout

    p.flush()
    w, h = fig.get_size_inches()
    chars = int((w - 2 * MARGIN[0]) * 72.0 / (CAPTION_PT * SANS_ADVANCE))
    lines = _wrap(f"{block.title}. {block.caption}", chars)
    strip = (len(lines) * CAPTION_PT * 1.35 + 16) / 72.0
    relayout(fig, strip)
    H = fig.get_size_inches()[1]
    fig.text(MARGIN[0] / w, (strip - 6 / 72.0) / H, "\n".join(lines), fontsize=CAPTION_PT, family=SANS, va="top",
             linespacing=1.35)
    p.page_no += 1
    fig.text(1 - MARGIN[0] / w, 1 - 0.12 / H, f"page {p.page_no}", fontsize=6.5, color="0.4", ha="right", va="top",
             family=SANS)
    p.pdf.savefig(fig)


def _inline_figure(p: _Pager, block: FigureBlock) -> None:
    """A figure drawn into the text flow (``block.inline``), its caption below it."""
    h, draw = block.inline
    lines = _wrap(f"{block.title}. {block.caption}", p.chars(CAPTION_PT, SANS_ADVANCE))
    cap_h = len(lines) * CAPTION_PT * 1.32 / 72.0
    p.room(h + cap_h + 0.1)
    fig = p.fig
    W, H = fig.get_size_inches()
    left = MARGIN[0] - 0.3                      # the figure's own margins hold its tick labels
    draw(fig, (left / W, 1 - (p.y + h) / H, (W - 2 * left) / W, h / H))
    p.y += h + 0.04
    for s in lines:
        p.line(s, pt=CAPTION_PT, family=SANS, color="0.2")
    p.space(0.08)


def render_pdf(doc: Document, figures: dict) -> bytes:
    """The PDF bytes of ``doc``; ``figures`` maps each figure key to its built Figure.

    The figures are re-laid-out for their page (a caption strip is added), so render the
    HTML from them first.

    Parameters
    ----------
    doc : Document
        The document.
    figures : dict of str to Figure
        Figure key to its built matplotlib Figure.

    Returns
    -------
    bytes
        The PDF.
    """
    from matplotlib.backends.backend_pdf import PdfPages

    buf = io.BytesIO()
    with matplotlib.rc_context(PDF_RC), _quiet_font_manager(), PdfPages(buf, metadata=pdf_metadata(doc)) as pdf:
        p = _Pager(pdf, doc.title)
        p.room(1.0)
        p.line(doc.title, pt=15, family=SANS, weight="bold")
        for s in _wrap(doc.subtitle, p.chars(BODY_PT, SANS_ADVANCE)):
            p.line(s, pt=BODY_PT, family=SANS, color="0.3")
        p.space(0.1)
        for b in doc.blocks:
            if isinstance(b, Heading):
                pt = 12.5 if b.level == 1 else 9.5
                p.room(0.6)             # no heading alone at the foot of a page
                p.space(0.12 if b.level == 1 else 0.06)
                p.line(b.text, pt=pt, family=SANS, weight="bold")
                if b.level == 1:
                    p.rule(0.8)
            elif isinstance(b, Para):
                if b.style.startswith("verdict"):
                    st = b.style.split("-", 1)[1]
                    lines = _wrap(b.text, p.chars(10.5, SANS_ADVANCE))
                    h = len(lines) * 10.5 * 1.32 / 72.0 + 0.08
                    p.room(h)
                    p.fill(h, {"pass": "#d8f3dc", "fail": "#fde0dc"}.get(st, "#fff3c4"))
                    p.space(0.04)
                    for s in lines:
                        p.line(s, pt=10.5, family=SANS, weight="bold", color=STATUS_COLORS.get(st, "k"))
                    p.space(0.08)
                    continue
                mono = b.style == "mono"
                pt = 7.0 if mono else BODY_PT
                fam = MONO if mono else SANS
                color = {"why": "#8c1d18", "note": "0.3"}.get(b.style, "k")
                for s in _wrap(b.text, p.chars(pt, MONO_ADVANCE if mono else SANS_ADVANCE)):
                    p.line(s, pt=pt, family=fam, color=color)
                p.space(0.06)
            elif isinstance(b, Table):
                _table(p, b)
            elif isinstance(b, FigureBlock) and b.inline is not None:
                _inline_figure(p, b)
            elif isinstance(b, FigureBlock):
                _figure_page(p, figures[b.key], b)
            else:  # pragma: no cover
                raise TypeError(f"unknown block {type(b).__name__}")
        p.flush()
    return buf.getvalue()
