"""The reports a person reads: ``report.md`` and a self-contained ``report.html``.

:func:`write_report` is called by :func:`dancebench.report.results_folder.write_results` with the
run's metrics (the ``metrics.json`` document) and series (``series.npz``'s arrays). It draws the
figures (:mod:`dancebench.report.plots`, matplotlib on Agg, imported only here), builds the
document once (:mod:`dancebench.report.sections`) and renders it twice
(:mod:`dancebench.report.markdown`, :mod:`dancebench.report.html`). Every file is written
atomically; figures go to ``plots/*.png`` for report.md, and report.html carries them as data URIs.

Module map: ``headline`` (the measures compared, and number formatting), ``balance_traces``
(CoM/CoP/support polygons from the series), ``style`` (matplotlib set-up), ``bars``,
``balance_plot``, ``joints_plot``, ``stick_figures`` (one kind of figure each), ``plots``
(all figures), ``verdict`` and ``agreement_words`` (what the numbers say, in words),
``sections`` and ``run_info`` (the content), ``document``, ``markdown``, ``html`` (format).
"""

from __future__ import annotations

import time
from pathlib import Path

from dancebench.common.atomic import write_bytes, write_text

REPORT_MD = "report.md"
REPORT_HTML = "report.html"


def write_report(metrics: dict, series: dict, out_dir: str | Path, on_rendered=None) -> dict:
    """Write report.md, report.html and plots/*.png into ``out_dir``.

    ``on_rendered(render_s)``, if given, is called once the figures are drawn and before the
    text is: the run stops its clock there (``timings.wall_s``), so that the report, the
    terminal and metrics.json give one wall time.

    Returns ``{"markdown", "html", "plots", "render_s"}``: the paths written and the time
    [s] the figures took (stated in the report too; see its Timings section).
    """
    from dancebench.report.animation import animation_data, payload
    from dancebench.report.html import render_html
    from dancebench.report.markdown import PLOTS_DIR, render_markdown
    from dancebench.report.plots import render_plots
    from dancebench.report.sections import report_blocks

    out = Path(out_dir)
    start = time.perf_counter()
    plots = render_plots(metrics, series)
    render_s = time.perf_counter() - start
    if on_rendered is not None:
        on_rendered(render_s)
    animation = animation_data(metrics, series)
    blocks = report_blocks(metrics, plots, render_s,
                           None if animation is None else payload(animation))
    plot_dir = out / PLOTS_DIR
    for name in plots.missing:  # a figure this run cannot draw must not show a former run's
        (plot_dir / f"{name}.png").unlink(missing_ok=True)
    written = [write_bytes(plot_dir / f"{p.name}.png", p.png) for p in plots.plots.values()]
    markdown = write_text(out / REPORT_MD, render_markdown(blocks))
    html = write_text(out / REPORT_HTML, render_html(blocks, {n: p.png for n, p in
                                                              plots.plots.items()}))  # fmt: skip
    return {"markdown": markdown, "html": html, "plots": written, "render_s": render_s}


__all__ = ["REPORT_HTML", "REPORT_MD", "write_report"]
