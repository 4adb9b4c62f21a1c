"""Bar charts: the headline measures per backend side by side, and Table 1 per key-pose."""

from __future__ import annotations

import numpy as np

from dancebench.report.headline import HEADLINE, PANELS, value
from dancebench.report.style import COMPARISON_COLOURS, WIDTH_IN, backend_colour, figure, key, png

MODE_SHORT = {"kinematic": "kin", "dynamic": "dyn"}


def _groups(panel: str, modes: list[str]) -> list[tuple[str, str]]:
    """(headline key, mode) of every bar group of a panel, in reading order."""
    return [(h.key, m) for h in HEADLINE if h.panel == panel for m in h.modes if m in modes]


def _label(key: str, mode: str) -> str:
    headline = next(h for h in HEADLINE if h.key == key)
    text = headline.label.replace(" (upright)", "")
    return text if headline.modes == ("dynamic",) else f"{text} ({MODE_SHORT[mode]})"


def _ticks(low: float, high: float) -> list[float]:
    """A few round tick positions covering [low, high] (explicit ticks are cheaper to draw)."""
    span = max(high - low, 1e-9)
    step = 10 ** np.floor(np.log10(span / 3))
    for factor in (1, 2, 5, 10):
        if span / (step * factor) <= 4:
            step *= factor
            break
    return list(np.arange(np.floor(low / step) * step, high + step * 0.5, step))


def measures_png(metrics: dict, backends: list[str], modes: list[str]) -> bytes | None:
    """One panel per unit (:data:`dancebench.report.headline.PANELS`): for each measure and mode a
    group of horizontal bars, one per backend. None when no backend produced measures."""
    panels = [p for p in PANELS if _groups(p, modes)]
    if not backends or not panels:
        return None
    duration = metrics.get("trajectory", {}).get("duration_s")
    rows = [len(_groups(p, modes)) for p in panels]
    # Two panels or fewer side by side; more in two rows, filled column by column.
    n_rows = 2 if len(panels) > 2 else 1
    heights = [max(rows[r::n_rows]) for r in range(n_rows)]
    fig = figure(WIDTH_IN, 0.6 + 0.6 * n_rows + 0.32 * sum(heights))
    grid = fig.add_gridspec(n_rows, 2, height_ratios=heights, hspace=0.45, wspace=0.5,
                            left=0.21, right=0.98, top=0.93 - 0.09 * (2 - n_rows),
                            bottom=0.06 + 0.06 * (2 - n_rows))  # fmt: skip
    bar = 0.8 / len(backends)
    for k, panel in enumerate(panels):
        ax = fig.add_subplot(grid[k % n_rows, k // n_rows])
        groups = _groups(panel, modes)
        low, high, missing = 0.0, 0.0, []
        for b, name in enumerate(backends):
            lengths = [value(metrics["backends"][name].get(mode), key, duration)
                       for key, mode in groups]  # fmt: skip
            y = np.arange(len(groups)) + (b - (len(backends) - 1) / 2) * bar
            shown = [0.0 if v is None else v for v in lengths]
            ax.barh(y, shown, bar * 0.92, color=backend_colour(name, backends))
            missing.append(lengths)
            low, high = min(low, *shown), max(high, *shown)
        # A missing value is said, not drawn as a zero: once per group if no backend has it.
        for g, values in enumerate(zip(*missing, strict=True)):
            for b, v in enumerate(values):
                if v is None and not all(x is None for x in values):
                    ax.text(0, g + (b - (len(backends) - 1) / 2) * bar, " n/a", va="center",
                            fontsize=8, color="#555555")  # fmt: skip
            if all(v is None for v in values):
                ax.text(0, g, " n/a (no upright frame or not measured)", va="center",
                        fontsize=8, color="#555555")  # fmt: skip
        if panel == "upright":  # few bars, and "0 s" is easy to miss: say each value
            for b, (v, *_) in enumerate(missing):
                if v is not None:
                    ax.text(v, (b - (len(backends) - 1) / 2) * bar, f" {v:.2f} s", va="center",
                            fontsize=8)  # fmt: skip
        if panel == "upright" and duration:
            ax.axvline(duration, color="#555555", lw=0.8, ls="--")
            ax.text(duration, len(groups) - 0.5, "dance length ", ha="right", va="top",
                    fontsize=8, color="#555555")  # fmt: skip
            high = max(high, duration)
        if low == high:
            high = 1.0
        ax.axvline(0, color="#555555", lw=0.6)
        ax.set_yticks(np.arange(len(groups)), [_label(key, m) for key, m in groups])
        ax.set_ylim(len(groups) - 0.5, -0.5)
        ax.set_xticks(_ticks(low, high))
        ax.set_xlim(low - 0.02 * (high - low), high + 0.02 * (high - low))
        title, unit = PANELS[panel]
        ax.set_title(f"{title} [{unit}]", loc="left", y=1.0)
    key(fig, [(n, backend_colour(n, backends)) for n in backends])
    return png(fig)


def keypose_similarity_png(rows: list[dict]) -> bytes | None:
    """The paper's Table 1 as bars: eq. 16 [mm] per key-pose of each comparison (adapted,
    neutral, non-adapted, and any further one the rows carry), arms | legs | total."""
    if not rows:
        return None
    comparisons = [k for k in rows[0] if k != "pose"]
    fig = figure(WIDTH_IN, 2.6)
    axes = fig.subplots(1, 3, gridspec_kw={"wspace": 0.22})
    fig.subplots_adjust(left=0.05, right=0.99, top=0.8, bottom=0.16)
    poses = np.array([row["pose"] for row in rows])
    bar = 0.8 / len(comparisons)
    for ax, group in zip(axes, ("arms", "legs", "total"), strict=True):
        for c, name in enumerate(comparisons):
            heights = [row[name][group] for row in rows]
            ax.bar(
                poses + (c - (len(comparisons) - 1) / 2) * bar,
                heights,
                bar * 0.92,
                color=COMPARISON_COLOURS.get(name, "#7f7f7f"),
            )
        ax.set_title(f"{group}: pose error per key-pose", y=1.0)
        ax.set_xticks(poses)
        ax.set_xlabel("key-pose")
        ax.set_yticks(_ticks(0.0, max(max(row[c][group] for c in comparisons) for row in rows)))
    axes[0].set_ylabel("mm (lower = more similar)")
    key(fig, [(c.replace("_", "-"), COMPARISON_COLOURS.get(c, "#7f7f7f")) for c in comparisons])
    return png(fig)
