"""``summary.html``: the tables of ``summary.md`` plus box plots, in one self-contained file
(figures embedded as PNG), so the sweep folder can be moved or mailed with its links intact.

matplotlib is imported here only, and only its Agg canvas (``matplotlib.figure.Figure``, no
pyplot): no display is needed and no global backend is switched in the caller's process.
"""

from __future__ import annotations

import base64
import html as html_lib
import io
import math

from dancebench.report.style import BACKEND_COLOURS
from dancebench.sweep.summary_tables import CaseResult, Link, headline_text, sections, tables

PANEL_SIZE_IN = (3.4, 2.6)  # [in] one measure's box plot
COLUMNS = 3  # panels a row
DPI = 100

STYLE = """body{font-family:system-ui,sans-serif;margin:2em auto;max-width:90em;padding:0 1em;
line-height:1.4;overflow-wrap:anywhere}
table{border-collapse:collapse;margin:0.5em 0 0.3em;font-size:0.85em}td,th{border:1px solid #ccc;
padding:0.2em 0.5em;text-align:left;vertical-align:top;overflow-wrap:normal}th{background:#f3f3f3}
td a{overflow-wrap:anywhere}
img{max-width:100%;height:auto}.table-wrap{overflow-x:auto;max-width:100%;margin-bottom:1.2em}
.figure-wrap{overflow-x:auto}
.cue{display:none;font-size:0.78em;color:#8a4b00;margin:0.2em 0}
.table-wrap.scrolls+.cue{display:block}
@media (max-width:720px){body{margin:1em auto}.figure-wrap img{width:760px;max-width:none}
.figure-wrap+.cue{display:block}}"""
CUE = '<p class="cue">\u21c6 scroll sideways inside the box for more</p>'
CUE_SCRIPT = """<script>(function(){function mark(){document.querySelectorAll('.table-wrap')
.forEach(function(b){b.classList.toggle('scrolls',b.scrollWidth>b.clientWidth+1);});}
mark();window.addEventListener('resize',mark);})();</script>"""


def boxplot_png(rows: list[tuple], backends: list[str]) -> bytes | None:
    """One panel per numeric headline measure, a box per backend with every case's value on it
    (points not jittered, so the figure is the same on every run). None if nothing to plot."""
    from matplotlib.figure import Figure

    panels = [(h, per) for h, per in rows if not all(isinstance(v, bool) for b in backends
                                                     for v, _ in per[b])
              and any(v != 0 for b in backends for v, _ in per[b])]  # fmt: skip
    if not panels:
        return None
    n_rows = math.ceil(len(panels) / COLUMNS)
    n_cols = min(COLUMNS, len(panels))
    figure = Figure(figsize=(PANEL_SIZE_IN[0] * n_cols, PANEL_SIZE_IN[1] * n_rows), dpi=DPI,
                    layout="constrained")  # fmt: skip
    axes = figure.subplots(n_rows, n_cols, squeeze=False).ravel()
    for axis, (headline, per) in zip(axes, panels, strict=False):
        data = [[float(v) for v, _ in per[b]] for b in backends]
        positions = [k + 1 for k, d in enumerate(data) if d]
        axis.boxplot([d for d in data if d], positions=positions, widths=0.5)
        for k, d in enumerate(data):
            axis.plot([k + 1] * len(d), d, "o", markersize=3, alpha=0.6,
                      color=BACKEND_COLOURS.get(backends[k], "#0072B2"))
        axis.set_xticks(range(1, len(backends) + 1), backends, fontsize=8)
        axis.set_xlim(0.4, len(backends) + 0.6)
        axis.set_title(f"{headline.label} [{headline.unit}]", fontsize=9)
        axis.tick_params(axis="y", labelsize=8)
    for axis in axes[len(panels) :]:
        axis.set_visible(False)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()


def _cell(cell) -> str:
    if isinstance(cell, list):
        return "<br>".join(_cell(c) for c in cell) or "-"
    if isinstance(cell, Link):
        return f'<a href="{html_lib.escape(cell.href)}">{html_lib.escape(cell.text)}</a>'
    return html_lib.escape(str(cell))


def _table(title: str, header: list[str], rows: list[list]) -> str:
    head = "".join(f"<th>{html_lib.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_cell(c)}</td>" for c in row) + "</tr>"
                   for row in rows)  # fmt: skip
    return (f"<h2>{html_lib.escape(title[0].upper() + title[1:])}</h2>\n"
            f"<div class='table-wrap'><table><tr>{head}</tr>{body}</table></div>{CUE}\n")


def html(results: list[CaseResult]) -> str:
    parts = ["<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
             "<meta name='viewport' content='width=device-width, initial-scale=1'>"
             f"<title>Sweep summary</title><style>{STYLE}</style></head><body>\n"
             "<h1>Sweep summary</h1>\n",
             f"<p>{html_lib.escape(headline_text(results))}. Every measure of every case: "
             "<a href='summary.csv'>summary.csv</a>; the definition: "
             "<a href='sweep.json'>sweep.json</a>.</p>\n"]  # fmt: skip
    for title, backends, rows, _ in sections(results):
        png = boxplot_png(rows, backends)
        zero = [h.label for h, per in rows if all(v == 0 and not isinstance(v, bool)
                                                  for b in backends for v, _ in per[b])]
        if png is not None:
            data = base64.b64encode(png).decode("ascii")
            parts.append(f"<h2>{html_lib.escape(title[0].upper() + title[1:])}: box plots</h2>\n"
                         f"<div class='figure-wrap'><img alt='box plots, "
                         f"{html_lib.escape(title)}' src='data:image/png;base64,{data}'></div>"
                         f"{CUE}\n")  # fmt: skip
        if zero:
            parts.append(f"<p>Zero in every case, so not plotted: "
                         f"{html_lib.escape(', '.join(zero))}.</p>\n")  # fmt: skip
    parts += [_table(*table) for table in tables(results)]
    parts.append(f"{CUE_SCRIPT}</body></html>\n")
    return "".join(parts)
