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

from dancebench.sweep.summary_tables import CaseResult, Link, headline_text, sections, tables

PANEL_SIZE_IN = (3.4, 2.6)  # [in] one measure's box plot
COLUMNS = 3  # panels a row
DPI = 100

STYLE = """body{font-family:sans-serif;margin:2em;max-width:90em}
table{border-collapse:collapse;margin:0.5em 0 1.5em}td,th{border:1px solid #ccc;
padding:0.2em 0.5em;text-align:left;vertical-align:top}th{background:#f3f3f3}
img{max-width:100%}"""


def boxplot_png(rows: list[tuple], backends: list[str]) -> bytes | None:
    """One panel per numeric headline measure, a box per backend with every case's value on it
    (points not jittered, so the figure is the same on every run). None if nothing to plot."""
    from matplotlib.figure import Figure

    panels = [(h, per) for h, per in rows if not all(isinstance(v, bool) for b in backends
                                                     for v, _ in per[b])]  # fmt: skip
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
            axis.plot([k + 1] * len(d), d, "o", markersize=3, alpha=0.5, color="tab:blue")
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
            f"<table><tr>{head}</tr>{body}</table>\n")  # fmt: skip


def html(results: list[CaseResult]) -> str:
    parts = ["<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>Sweep summary</title>"
             f"<style>{STYLE}</style></head><body>\n<h1>Sweep summary</h1>\n",
             f"<p>{html_lib.escape(headline_text(results))}. Every measure of every case: "
             "<a href='summary.csv'>summary.csv</a>; the definition: "
             "<a href='sweep.json'>sweep.json</a>.</p>\n"]  # fmt: skip
    for title, backends, rows, _ in sections(results):
        png = boxplot_png(rows, backends)
        if png is not None:
            data = base64.b64encode(png).decode("ascii")
            parts.append(f"<h2>{html_lib.escape(title[0].upper() + title[1:])}: box plots</h2>\n"
                         f"<img alt='box plots, {html_lib.escape(title)}' "
                         f"src='data:image/png;base64,{data}'>\n")  # fmt: skip
    parts += [_table(*table) for table in tables(results)]
    parts.append("</body></html>\n")
    return "".join(parts)
