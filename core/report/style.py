"""Shared look of the report's figures: colours, sizes, and the PNG encoder.

matplotlib is imported here, lazily, and nowhere else in the package's import path: a run that
never writes a report never pays for it. Figures are built on :class:`matplotlib.figure.Figure`
directly (no pyplot: no global figure registry, no GUI backend, nothing to close) and drawn
by the Agg canvas. Every figure has a fixed layout (no tight/constrained layout passes), a
modest DPI and few axes: each axes costs tens of milliseconds to draw, and the whole report
has to fit in about a second of the run.
"""

from __future__ import annotations

import io

DPI = 96  # [dots/inch] screen resolution: WIDTH_IN wide is 960 pixels, the page's width
WIDTH_IN = 10.0  # [inch] every figure's width; heights vary
BACKEND_COLOURS = {"pybullet": "#1f77b4", "mujoco": "#d62728", "dart": "#2ca02c"}
OTHER_COLOURS = ("#9467bd", "#8c564b", "#e377c2", "#7f7f7f")
COMMANDED_COLOUR = "#222222"
HUMAN_COLOURS = ("#1f4e9c", "#7fa7e0")  # left, right side of the adapted human key-pose
NAO_COLOURS = ("#c2410c", "#f4a261")  # left, right side of NAO's key-pose
COMPARISON_COLOURS = {"adapted": "#1f77b4", "neutral": "#9e9e9e", "non_adapted": "#ff7f0e",
                      "optimised": "#2ca02c", "danced": "#9467bd"}  # fmt: skip
RC = {
    "font.size": 8,
    "axes.titlesize": 9,
    "axes.labelsize": 8,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "legend.fontsize": 7,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "path.simplify_threshold": 0.5,  # fewer vertices to rasterise on dense time series
    # Glyph hinting is a third of the cost of every label (about 3 ms a label with hinting on
    # matplotlib 3.11's text layout); at screen size unhinted text reads the same.
    "text.hinting": "none",
}


def backend_colour(name: str, order: list[str]) -> str:
    """The fixed colour of a known engine, else one from a spare cycle by position."""
    if name in BACKEND_COLOURS:
        return BACKEND_COLOURS[name]
    return OTHER_COLOURS[order.index(name) % len(OTHER_COLOURS)]


def rc_context():
    """The report's matplotlib settings for a ``with`` block (the caller's are restored)."""
    import matplotlib

    return matplotlib.rc_context(RC)


def figure(width_in: float, height_in: float):
    """A new :class:`~matplotlib.figure.Figure` of the given size [inch] (build and draw it
    inside :func:`rc_context`)."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width_in, height_in), dpi=DPI)


def key(fig, entries: list[tuple[str, str]], *, y: float = 0.985, right: float = 0.99) -> None:
    """A one-line colour key at the figure's top right: ``entries`` are (label, colour).

    Coloured text instead of :meth:`Figure.legend`: a legend costs about as much to draw as
    a whole axes, and the report has a budget of about a second.
    """
    char = 0.08 / fig.get_figwidth()  # a little over one 8-pt character, as a figure fraction
    x = right
    for label, colour in reversed(entries):
        fig.text(x, y, f"\u25a0 {label}", color=colour, ha="right", va="top", fontsize=8)
        x -= (len(label) + 4) * char


def png(fig) -> bytes:
    """``fig`` drawn by Agg and encoded as PNG."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buffer = io.BytesIO()
    # zlib level 1: a third larger than the default 6 and noticeably faster to encode
    fig.savefig(
        buffer, format="png", dpi=DPI, metadata={"Software": None}, pil_kwargs={"compress_level": 1}
    )
    return buffer.getvalue()
