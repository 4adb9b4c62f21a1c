"""The summary of a sweep: ``summary.csv``, ``summary.md`` and ``summary.html`` (box plots),
written atomically from :mod:`dancebench.sweep.summary_tables`."""

from __future__ import annotations

import csv
import io
from pathlib import Path

from dancebench.common.atomic import write_into_result
from dancebench.sweep.definition import Case
from dancebench.sweep.summary_html import html
from dancebench.sweep.summary_tables import (
    CaseResult,
    Link,
    gather,
    headline_text,
    summary_rows,
    tables,
)


def _md_cell(cell) -> str:
    if isinstance(cell, list):
        return "<br>".join(_md_cell(c) for c in cell) or "-"
    if isinstance(cell, Link):
        return f"[{cell.text}]({cell.href})"
    return str(cell).replace("|", "\\|").replace("\n", " ")


def markdown(results: list[CaseResult]) -> str:
    lines = ["# Sweep summary", "", headline_text(results) + ".", "",
             "Every measure of every case: [summary.csv](summary.csv); the definition: "
             "[sweep.json](sweep.json); box plots: [summary.html](summary.html).", ""]  # fmt: skip
    for title, header, rows in tables(results):
        lines += [f"## {title[0].upper()}{title[1:]}", "", "| " + " | ".join(header) + " |",
                  "|" + "---|" * len(header)]  # fmt: skip
        lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in rows]
        lines.append("")
    return "\n".join(lines)


def summary_csv(results: list[CaseResult]) -> str:
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows(summary_rows(results))
    return out.getvalue()


def write_summary(out_dir: str | Path, cases: list[Case]) -> list[CaseResult]:
    """Write summary.csv, summary.md and summary.html into ``out_dir`` (each atomically)."""
    out = Path(out_dir)
    results = gather(out, cases)
    write_into_result(out, "summary.csv", summary_csv(results))
    write_into_result(out, "summary.md", markdown(results))
    write_into_result(out, "summary.html", html(results))
    return results
