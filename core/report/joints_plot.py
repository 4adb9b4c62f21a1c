"""Joint angles against their limits over time, every joint in one glance.

Each joint gets a horizontal band whose bottom edge is its lower limit and top edge its upper
limit, so "at a limit" reads the same for every joint whatever its range. Two axes (head and
arms | legs) instead of 26: each axes costs tens of milliseconds to draw.
"""

from __future__ import annotations

import numpy as np

from dancebench.report.style import COMMANDED_COLOUR, WIDTH_IN, backend_colour, figure, key, png
from dancebench.robots.model import RobotModel
from dancebench.robots.nao.description import MODEL as NAO

BAND = 0.76  # height of a joint's [lower, upper] band; the rest is the gap to the next joint
MAX_POINTS = 700  # samples drawn per line (a 12-inch figure has fewer pixels than that)


def _columns(model: RobotModel = NAO) -> tuple[list[str], list[str]]:
    """(head and arms, legs): the joints between the root and a foot are the legs'."""
    names = model.joint_names
    legs = [n for n in names if n in model.leg_joints]
    return [n for n in names if n not in legs], legs


def _scaled(q: np.ndarray, lower: float, upper: float, row: int) -> np.ndarray:
    """Angles [rad] -> band coordinates: the lower limit at ``-row``, the upper at ``-row+BAND``."""
    return -row + BAND * (q - lower) / (upper - lower)


def joints_png(times: np.ndarray, q_commanded: np.ndarray, reached: dict[str, tuple],
               backends: list[str], model: RobotModel = NAO) -> bytes:  # fmt: skip
    """Commanded angles (black) and each backend's dynamic-mode reached angles, ``reached``:
    ``{backend: (times (T,), q (T, n))}``, in limit-normalised bands, of ``model``'s joints."""
    from matplotlib.collections import LineCollection

    limits = model.limits()
    names_all = model.joint_names
    fig = figure(WIDTH_IN, 7.2)
    axes = fig.subplots(1, 2, gridspec_kw={"wspace": 0.2})
    fig.subplots_adjust(left=0.1, right=0.99, top=0.93, bottom=0.06)
    step = max(1, len(times) // MAX_POINTS)
    sources = [(f"{b} dynamic", backend_colour(b, backends), 0.7, reached[b])
               for b in backends if b in reached]  # fmt: skip
    sources.append(("commanded", COMMANDED_COLOUR, 0.8, (times, q_commanded)))
    for ax, names in zip(axes, _columns(model), strict=True):
        edges = [[(times[0], y), (times[-1], y)] for row in range(len(names))
                 for y in (-row, -row + BAND)]  # fmt: skip
        # One LineCollection per source: 13 joints in one artist instead of 13 Line2D each.
        for _, colour, width, (t, q) in sources:
            lines = [np.column_stack([t[::step], _scaled(q[::step, names_all.index(name)],
                                      *limits[name][:2], row)])
                     for row, name in enumerate(names)]  # fmt: skip
            ax.add_collection(LineCollection(lines, colors=colour, linewidths=width))
        ax.add_collection(LineCollection(edges, colors="#b00000", linewidths=0.6,
                                         linestyles="--"))  # fmt: skip
        # The limits go in the tick label (one text per joint, not three).
        labels = [f"{n}\n[{limits[n][0]:+.2f}, {limits[n][1]:+.2f}]" for n in names]
        ax.set_yticks(-np.arange(len(names)) + BAND / 2, labels)
        ax.set_ylim(-len(names) + 1 - 0.15, BAND + 0.15)
        ax.set_xlim(times[0], times[-1])
        ax.set_xlabel("time [s]")
        ax.tick_params(axis="y", length=0)
        ax.spines["left"].set_visible(False)
    axes[0].set_title("Head and arms", loc="left", y=1.0)
    axes[1].set_title("Legs", loc="left", y=1.0)
    key(fig, [(label, colour) for label, colour, _, _ in sources])
    return png(fig)
