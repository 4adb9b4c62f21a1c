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
# Okabe & Ito's colour-blind-safe palette (2008): blue, vermillion and bluish green stay three
# distinct colours under deuteranopia and protanopia (tab:red and tab:green both become olive).
OKABE_ITO = {"black": "#000000", "orange": "#E69F00", "sky": "#56B4E9", "green": "#009E73",
             "yellow": "#F0E442", "blue": "#0072B2", "vermillion": "#D55E00",
             "purple": "#CC79A7"}  # fmt: skip
BACKEND_COLOURS = {"pybullet": OKABE_ITO["blue"], "mujoco": OKABE_ITO["vermillion"],
                   "dart": OKABE_ITO["green"]}  # fmt: skip
OTHER_COLOURS = (OKABE_ITO["purple"], OKABE_ITO["orange"], OKABE_ITO["sky"], "#7f7f7f")
COMMANDED_COLOUR = "#222222"
HUMAN_COLOURS = (OKABE_ITO["blue"], OKABE_ITO["sky"])  # left, right side of the human key-pose
NAO_COLOURS = (OKABE_ITO["vermillion"], OKABE_ITO["orange"])  # left, right side of NAO's
COMPARISON_COLOURS = {"adapted": OKABE_ITO["blue"], "neutral": "#9e9e9e",
                      "non_adapted": OKABE_ITO["orange"], "optimised": OKABE_ITO["green"],
                      "danced": OKABE_ITO["purple"]}  # fmt: skip
RC = {
    # at 960 px a figure's 9-pt text is 12 px; on a phone report.html shows it 760 px wide
    # (scrolling sideways), so it never drops below 9 px
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "legend.fontsize": 8,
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
