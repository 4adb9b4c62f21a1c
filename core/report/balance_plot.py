"""CoM and CoP over the support polygon: a top view per run, and the margins over time."""

from __future__ import annotations

import numpy as np

from dancebench.report.balance_traces import BalanceTrace
from dancebench.report.style import COMMANDED_COLOUR, WIDTH_IN, backend_colour, figure, key, png

POLYGON_EVERY_S = 0.4  # [s] draw one support polygon this often (more is a smear)
MARGIN_FLOOR_MM = -200.0  # margins below this are drawn at it (a fallen robot's are metres)
#: [mm] the top view shows the support polygons and this much around them (a ZMP metres away,
#: the paper's dance as printed, would otherwise shrink the feet to a dot); what lies beyond
#: is counted in the panel
VIEW_MARGIN_MM = 150.0


def _colour(trace: BalanceTrace, backends: list[str]) -> str:
    if trace.label == "commanded":
        return COMMANDED_COLOUR
    return backend_colour(trace.label.split()[0], backends)


def _upright(trace: BalanceTrace) -> np.ndarray:
    if trace.fall_time_s is None:
        return np.ones(len(trace.times), dtype=bool)
    return trace.times < trace.fall_time_s


def _top_view(ax, trace: BalanceTrace, colour: str) -> None:
    from matplotlib.collections import PolyCollection

    times = trace.times
    step = max(1, int(round(POLYGON_EVERY_S / max(float(np.median(np.diff(times))), 1e-9))))
    drawn = [trace.polygons[k] * 1e3 for k in range(0, len(times), step)
             if len(trace.polygons[k]) >= 3]  # fmt: skip
    if drawn:
        ax.add_collection(PolyCollection(drawn, facecolors="none", edgecolors="#999999",
                                         linewidths=0.5))  # fmt: skip
    upright = _upright(trace)
    com, pressure = trace.com_xy * 1e3, trace.pressure_xy * 1e3
    ax.plot(com[upright, 0], com[upright, 1], color=colour, lw=1.1)
    ax.plot(pressure[upright, 0], pressure[upright, 1], color=colour, lw=0.7, ls=":")
    if not upright.all():  # after the fall, faint: where the body ended up, not balance
        ax.plot(com[~upright, 0], com[~upright, 1], color="#aaaaaa", lw=0.8)
        first = int(np.argmin(upright))
        ax.plot(*com[first], marker="x", color="black", ms=7, mew=1.5, ls="none")
    ax.plot(*com[0], marker="o", color=colour, ms=4, ls="none")
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    if drawn:
        feet = np.concatenate(drawn)
        low, high = feet.min(axis=0) - VIEW_MARGIN_MM, feet.max(axis=0) + VIEW_MARGIN_MM
        points = np.concatenate([com[upright], pressure[upright]])
        points = points[np.isfinite(points).all(axis=1)]
        beyond = int(np.sum(((points < low) | (points > high)).any(axis=1)))
        if beyond:
            ax.set_aspect("equal", adjustable="box")  # fixed limits: the box gives way
            ax.set_xlim(low[0], high[0])
            ax.set_ylim(low[1], high[1])
            ax.text(0.02, 0.02, f"{beyond} samples beyond the view", transform=ax.transAxes,
                    fontsize=7, color="#555555",
                    bbox={"facecolor": "white", "edgecolor": "none", "pad": 1.0})  # fmt: skip
    fell = "" if upright.all() else f", fell at {trace.fall_time_s:.2f} s"
    ax.set_title(trace.label + fell, y=1.0)
    ax.set_xlabel("x [mm]")
    ax.locator_params(nbins=4)


def balance_png(traces: list[BalanceTrace], backends: list[str]) -> bytes | None:
    """Top row: each run's CoM and CoP (ZMP for the commanded trajectory) in the horizontal
    plane over sampled support polygons. Bottom: signed margins [mm] over time, all runs."""
    if not traces:
        return None
    fig = figure(WIDTH_IN, 5.6)
    columns = max(len(traces), 3)  # one lone top view would otherwise fill the width
    grid = fig.add_gridspec(2, columns, height_ratios=(1.5, 1.0), hspace=0.35, wspace=0.25,
                            left=0.06, right=0.99, top=0.91, bottom=0.08)  # fmt: skip
    for k, trace in enumerate(traces):
        ax = fig.add_subplot(grid[0, k])
        _top_view(ax, trace, _colour(trace, backends))
        if k == 0:
            ax.set_ylabel("y [mm]")
    ax = fig.add_subplot(grid[1, :])
    lowest = 0.0
    for trace in traces:
        colour, upright = _colour(trace, backends), _upright(trace)
        for margin, style in ((trace.com_margin, "-"), (trace.pressure_margin, ":")):
            shown = np.where(np.isfinite(margin), np.maximum(margin * 1e3, MARGIN_FLOOR_MM), np.nan)
            shown[~upright] = np.nan
            if np.isfinite(shown).any():
                lowest = min(lowest, float(np.nanmin(shown)))
            ax.plot(trace.times, shown, color=colour, ls=style, lw=0.9)
        if trace.fall_time_s is not None:
            ax.axvline(trace.fall_time_s, color=colour, lw=0.8, ls="--")
    ax.axhline(0, color="black", lw=0.6)
    ax.set_ylim(max(MARGIN_FLOOR_MM, lowest - 20.0) * 1.05, None)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("margin [mm], + inside")
    ax.set_title("Signed distance to the support polygon's edge while upright (gaps: no foot on "
                 "the floor; dashed vertical: fall)", y=1.0)  # fmt: skip
    ax.locator_params(axis="y", nbins=5)
    key(fig, [(t.label, _colour(t, backends)) for t in traces])
    return png(fig)
