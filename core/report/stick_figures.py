"""Key-poses as stick figures: the adapted human key-pose beside NAO's, like the paper's Fig. 5.

Both skeletons are drawn with CHIP (the centre of the hips) at the origin: the human key-pose
lives in the body frame (origin CHIP, heading removed), NAO's in its torso frame (upright).
Frontal view: the viewer faces the dancer, so the dancer's left (+y) is on the viewer's right;
lateral view: seen from the dancer's right, so forward (+x) is to the viewer's right. One axes
per view with every pose along it, since each axes costs tens of milliseconds to draw.
"""

from __future__ import annotations

import numpy as np

from dancebench.keyposes.adapt import NAO_PARENT
from dancebench.report.style import HUMAN_COLOURS, NAO_COLOURS, WIDTH_IN, figure, key, png

PAIR_GAP = 0.27  # [m] between the human and NAO skeleton of one pose
POSE_GAP = 0.64  # [m] between consecutive poses
VIEWS = (("frontal", 1), ("lateral", 0))  # name, body axis drawn to the viewer's right


def keypose_points(series: dict, who: str) -> dict[str, np.ndarray] | None:
    """``{label: (n_poses, 3)}`` [m], CHIP at the origin, for ``who`` = "human" or "nao"."""
    prefix = f"keyposes.{who}."
    points = {k[len(prefix) :]: np.asarray(v) for k, v in series.items() if k.startswith(prefix)}
    if "CHIP" not in points:
        return None
    return {label: p - points["CHIP"] for label, p in points.items()}


def _segments(points: dict[str, np.ndarray], pose: int, axis: int, shift: float):
    """Left-side and right-side/centre segments [(x, z), (x, z)] of one pose in one view."""
    left: list[list[tuple[float, float]]] = []
    right: list[list[tuple[float, float]]] = []
    for child, parent in NAO_PARENT.items():
        if child not in points or parent not in points:
            continue
        a, b = points[parent][pose], points[child][pose]
        segment = [(shift + a[axis], a[2]), (shift + b[axis], b[2])]
        (left if child.startswith("L") else right).append(segment)
    return left, right


def stick_figures_png(human: dict[str, np.ndarray], robot: dict[str, np.ndarray]) -> bytes:
    """Frontal (top) and lateral (bottom) views of every key-pose: human left, NAO right."""
    from matplotlib.collections import LineCollection

    n = next(iter(human.values())).shape[0]
    fig = figure(WIDTH_IN, 2.9)
    axes = fig.subplots(2, 1, gridspec_kw={"hspace": 0.12})
    fig.subplots_adjust(left=0.01, right=0.99, top=0.82, bottom=0.02)
    for ax, (view, axis) in zip(axes, VIEWS, strict=True):
        for points, colours, offset in ((human, HUMAN_COLOURS, 0.0),
                                        (robot, NAO_COLOURS, PAIR_GAP)):  # fmt: skip
            left, right = [], []
            for pose in range(n):
                l_seg, r_seg = _segments(points, pose, axis, pose * POSE_GAP + offset)
                left += l_seg
                right += r_seg
            ax.add_collection(LineCollection(left, colors=colours[0], linewidths=1.8))
            ax.add_collection(LineCollection(right, colors=colours[1], linewidths=1.8))
            heads = points.get("HEAD")
            if heads is not None:
                ax.scatter(
                    np.arange(n) * POSE_GAP + offset + heads[:, axis],
                    heads[:, 2],
                    s=28,
                    color=colours[1],
                    edgecolors=colours[0],
                    zorder=3,
                )
        ax.set_aspect("equal")
        ax.set_xlim(-0.25, (n - 1) * POSE_GAP + PAIR_GAP + 0.25)
        ax.set_ylim(-0.36, 0.3)
        ax.set_xticks([])
        ax.set_yticks([])
        for spine in ax.spines.values():
            spine.set_visible(False)
        ax.text(-0.24, 0.27, view, fontsize=8, style="italic", va="top")
        if view == "frontal":
            for pose in range(n):
                ax.text(pose * POSE_GAP + PAIR_GAP / 2, 0.3, f"key-pose {pose + 1}", ha="center",
                        va="bottom", fontsize=8)  # fmt: skip
    key(
        fig,
        [
            ("human, adapted (left side dark)", HUMAN_COLOURS[0]),
            ("NAO (left side dark)", NAO_COLOURS[0]),
        ],
    )
    return png(fig)
