"""The meter panel: the motion's periodicity, the candidate tempi, and the beat grid chosen.

Top: the power of the body's velocities against tempo (log scale, 0..1 of its largest), with
each candidate tempo of the motion meter as a stem as tall as its probability of being the
beat (:mod:`dancebench.meter.beat_level`); the chosen one is drawn in colour. Bottom: the
body's summed speed over the clip, with the beats (thin lines) and the downbeats (thick) of
the meter the dance was made to, whatever its source.
"""

from __future__ import annotations

import numpy as np

from dancebench.report.style import COMMANDED_COLOUR, OKABE_ITO, WIDTH_IN, figure, key, png

CHOSEN = OKABE_ITO["vermillion"]
OTHER = "#888888"


def meter_png(metrics: dict, series: dict) -> bytes | None:
    """The figure of the module docstring; None when the series have no meter data."""
    if "meter.times" not in series or not len(series["meter.times"]):
        return None
    meter = metrics.get("meter") or {}
    fig = figure(WIDTH_IN, 5.0)
    top = fig.add_axes((0.07, 0.57, 0.9, 0.33))
    low = fig.add_axes((0.07, 0.1, 0.9, 0.33))
    bpm, power = np.asarray(series["meter.bpm"]), np.asarray(series["meter.periodicity"])
    top.plot(bpm, power, color=COMMANDED_COLOUR, lw=1.0)
    top.set_xscale("log")
    ticks = [t for t in (30, 40, 60, 80, 100, 120, 160, 200, 240, 300)
             if bpm.min() <= t <= bpm.max()]  # fmt: skip
    top.set_xticks(ticks, [str(t) for t in ticks])
    top.set_xlim(bpm.min(), bpm.max())
    top.set_ylim(0, 1.05)
    top.set_xlabel("tempo [bpm]")
    top.set_ylabel("periodicity / probability")
    candidates = meter.get("candidates") or []
    for k, c in enumerate(candidates):
        colour = CHOSEN if k == 0 else OTHER
        top.vlines(c["bpm"], 0, c["probability"], colors=colour, lw=2.0 if k == 0 else 1.2)
        top.plot([c["bpm"]], [c["probability"]], "o", color=colour, ms=4)
        if k < 4:
            top.annotate(f"{c['bpm']:.0f} ({c['relation']})", (c["bpm"], c["probability"]),
                         textcoords="offset points", xytext=(3, 3), fontsize=8,
                         color=colour)  # fmt: skip
    title = f"{meter.get('source')} meter: {meter.get('bpm', float('nan')):.1f} bpm, " \
        f"confidence {meter.get('confidence', float('nan')):.2f}"  # fmt: skip
    top.set_title(title + ("" if candidates else " (no candidates: not estimated from the "
                                                 "motion)"), loc="left")  # fmt: skip
    times, speed = np.asarray(series["meter.times"]), np.asarray(series["meter.speed"])
    low.plot(times, speed, color=COMMANDED_COLOUR, lw=0.8)
    beats = np.asarray(meter.get("beat_times") or [], dtype=float)
    per_bar = int(meter.get("beats_per_bar") or 1)
    positions = meter.get("bar_positions")
    if beats.size:
        down = (np.asarray(positions) == 0 if positions is not None and len(positions) ==
                beats.size else np.arange(beats.size) % per_bar == 0)  # fmt: skip
        low.vlines(beats[~down], 0, 1, transform=low.get_xaxis_transform(), colors=CHOSEN,
                   lw=0.5, alpha=0.6)  # fmt: skip
        low.vlines(beats[down], 0, 1, transform=low.get_xaxis_transform(), colors=CHOSEN,
                   lw=1.6)  # fmt: skip
    low.set_xlim(times[0], times[-1])
    low.set_xlabel("time [s]")
    low.set_ylabel("summed speed [m/s]")
    low.set_title(f"the beat grid over the motion ({per_bar} beats a bar)", loc="left")
    key(fig, [("chosen tempo, beats, downbeats", CHOSEN), ("other candidates", OTHER),
              ("motion", COMMANDED_COLOUR)])  # fmt: skip
    return png(fig)
