"""A :class:`~.document.Document` as one self-contained HTML5 file.

Figures are inline SVG (:func:`.figures.to_svg`), the style sheet is inline, there is no
script and no reference to anything outside the file. Every element is closed explicitly
(no optional end tags omitted), so a strict tag-balance parser accepts it.
"""

from __future__ import annotations

import re
from html import escape

from .document import Document, FigureBlock, Heading, Para, Table

__all__ = ["render_html", "CSS"]

CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,"DejaVu Sans",sans-serif;margin:0;color:#1b1b1b;
 background:#fff;line-height:1.4;font-size:14px}
main{max-width:1180px;margin:0 auto;padding:16px 24px 40px}
h1{font-size:21px;border-bottom:2px solid #ddd;padding-bottom:4px;margin-top:34px}
h2{font-size:16px;margin-top:22px}
header h1{border:none;margin-top:8px;font-size:24px}
nav{font-size:13px;margin:8px 0 16px}
nav a{margin-right:12px;color:#1f5fa8;text-decoration:none}
table{border-collapse:collapse;margin:8px 0 4px;font-size:12px;width:100%}
caption{caption-side:top;text-align:left;font-weight:600;padding:4px 0;font-size:12.5px}
th,td{border:1px solid #d4d4d4;padding:2px 6px;vertical-align:top;text-align:left}
th{background:#f2f2f2}
td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
td.detail{font-size:11px;color:#333;min-width:260px}
tr.st-fail td{background:#fde0dc}
tr.st-inconclusive td{background:#fff3c4}
tr.st-pass td.status{color:#146c2e;font-weight:600}
tr.st-fail td.status{color:#b3261e;font-weight:700}
tr.st-inconclusive td.status{color:#8a5a00;font-weight:700}
tr.st-info td.status{color:#555}
.verdict{font-size:17px;font-weight:700;padding:10px 14px;border-radius:6px;margin:10px 0}
.verdict-pass{background:#d8f3dc;color:#0b4f1f;border:1px solid #7cc08f}
.verdict-fail{background:#fde0dc;color:#8c1d18;border:1px solid #e2897f}
.verdict-inconclusive{background:#fff3c4;color:#6b4a00;border:1px solid #e0c050}
p.why{background:#fff6f5;border-left:4px solid #b3261e;padding:6px 10px;margin:6px 0}
p.note{color:#444;font-size:13px}
p.mono{font-family:"DejaVu Sans Mono",Menlo,Consolas,monospace;font-size:12px;margin:2px 0}
figure{margin:14px 0;border:1px solid #e4e4e4;padding:6px;background:#fff}
figure svg{width:100%;height:auto;display:block}
figure#fig-summary svg{max-width:860px}
figcaption{font-size:12.5px;color:#333;margin-top:4px}
figcaption b{color:#000}
.tablewrap{overflow-x:auto}
footer{margin-top:30px;font-size:12px;color:#555;border-top:1px solid #ddd;padding-top:8px}
"""

_ANCHOR_BAD = re.compile(r"[^A-Za-z0-9_-]+")


def _anchor(s: str) -> str:
    return _ANCHOR_BAD.sub("-", s).strip("-") or "section"


def _table(t: Table) -> str:
    out = ['<div class="tablewrap"><table>']
    if t.caption:
        out.append(f"<caption>{escape(t.caption)}</caption>")
    out.append("<thead><tr>" + "".join(f"<th>{escape(str(c))}</th>" for c in t.columns) + "</tr></thead><tbody>")
    for row in t.rows:
        st = row[t.status_col] if t.status_col is not None else ""
        cls = f' class="st-{escape(st)}"' if st in ("pass", "fail", "inconclusive", "info") else ""
        cells = []
        for k, v in enumerate(row):
            c = []
            if k in t.numeric:
                c.append("num")
            if k == t.wide_col:
                c.append("detail")
            if k == t.status_col:
                c.append("status")
            attr = f' class="{" ".join(c)}"' if c else ""
            cells.append(f"<td{attr}>{escape(str(v))}</td>")
        out.append(f"<tr{cls}>" + "".join(cells) + "</tr>")
    out.append("</tbody></table></div>")
    return "\n".join(out)


def render_html(doc: Document, svgs: dict[str, str]) -> str:
    """The HTML text of ``doc``; ``svgs`` maps each figure key to its SVG fragment.

    Parameters
    ----------
    doc : Document
        The document.
    svgs : dict of str to str
        Figure key to its inline SVG.

    Returns
    -------
    str
        A self-contained HTML page.
    """
    toc = [(b.anchor or _anchor(b.text), b.text) for b in doc.blocks if isinstance(b, Heading) and b.level == 1]
    parts = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             f"<title>{escape(doc.title)}</title>", f"<style>{CSS}</style>", "</head>", "<body>", "<main>",
             "<header>", f"<h1>{escape(doc.title)}</h1>", f'<p class="note">{escape(doc.subtitle)}</p>',
             "<nav>" + "".join(f'<a href="#{escape(a)}">{escape(t)}</a>' for a, t in toc) + "</nav>", "</header>"]
    open_tag = ""
    for b in doc.blocks:
        if isinstance(b, Heading):
            a = escape(b.anchor or _anchor(b.text))
            if b.level == 1:
                if open_tag:
                    parts.append(f"</{open_tag}>")
                open_tag = "footer" if a == "reproducibility" else "section"
                parts.append(f'<{open_tag} id="{a}">')
                parts.append(f"<h1>{escape(b.text)}</h1>")
            else:
                parts.append(f'<h{b.level} id="{a}">{escape(b.text)}</h{b.level}>')
        elif isinstance(b, Para):
            if b.style.startswith("verdict"):
                parts.append(f'<p class="verdict {escape(b.style)}">{escape(b.text)}</p>')
            else:
                cls = f' class="{escape(b.style)}"' if b.style else ""
                parts.append(f"<p{cls}>{escape(b.text)}</p>")
        elif isinstance(b, Table):
            parts.append(_table(b))
        elif isinstance(b, FigureBlock):
            parts.append(f'<figure id="fig-{escape(b.key)}">')
            parts.append(svgs[b.key])
            parts.append(f"<figcaption><b>{escape(b.title)}.</b> {escape(b.caption)}</figcaption>")
            parts.append("</figure>")
        else:  # pragma: no cover - the document has no other block types
            raise TypeError(f"unknown block {type(b).__name__}")
    if open_tag:
        parts.append(f"</{open_tag}>")
    parts += ["</main>", "</body>", "</html>", ""]
    return "\n".join(parts)
