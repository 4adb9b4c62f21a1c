"""The stepping dance's figure: footprints from above, and which feet are on the floor over time.

Top: where the feet land, in the world's floor plane [mm]: the plan's soles at the start and
after each step (grey outlines, the left foot's darker), where the human's landings asked for
them before the robot's footstep range clipped them (``+``), and each engine's soles where they
touched down (coloured outlines, read :data:`dancebench.measures.steps.SETTLE_S` after each
matched touchdown). Bottom: the support timeline, one band per foot for the plan and for each
engine's dynamic run (a foot is on the floor as :mod:`dancebench.measures.steps` detects a
touchdown: its force, or its sole at the floor).
"""

from __future__ import annotations

import numpy as np

from dancebench.measures.steps import TOUCH_FRACTION, TOUCH_HEIGHT
from dancebench.report.style import COMMANDED_COLOUR, WIDTH_IN, backend_colour, figure, key, png
from dancebench.robots import kinematics
from dancebench.robots.model import RobotModel
from dancebench.stepping.footsteps import outline
from dancebench.stepping.robot import stepping_robot

_FEET = ("left", "right")
MAX_FOOTPRINTS = 40  #: footprints drawn per source (more is a smear)


def _engine_feet(series: dict, name: str, model: RobotModel):
    """Times (T,), each foot's world pose (T, 2, 3) and on-floor flags (T, 2) of an engine's
    dynamic run, or None."""
    prefix = f"{name}.dynamic."
    if prefix + "q" not in series or not len(series[prefix + "q"]):
        return None
    q = np.asarray(series[prefix + "q"])
    rotation = np.asarray(series[prefix + "base_rotation"])
    position = np.asarray(series[prefix + "base_position"])
    angles = dict(zip(model.joint_names, q.T, strict=True))
    poses = kinematics.link_poses(model, angles)
    corners = kinematics.sole_corners(model, angles)
    feet = np.zeros((len(q), 2, 3))
    down = np.zeros((len(q), 2), bool)
    weight = model.total_mass * 9.81
    force = np.asarray(series[prefix + "foot_force"])
    for j, (link, sole) in enumerate((f.parent, f.name) for f in model.fixed_frames):
        r = rotation @ poses[link][0]
        p = position + np.einsum("tij,tj->ti", rotation, poses[link][1])
        feet[:, j, :2], feet[:, j, 2] = p[:, :2], np.arctan2(r[:, 1, 0], r[:, 0, 0])
        low = position[:, None, 2] + np.einsum("tj,tkj->tk", rotation[:, 2, :], corners[sole])
        down[:, j] = (force[:, j] > TOUCH_FRACTION * weight) | (low.min(axis=1) <= TOUCH_HEIGHT)
    return np.asarray(series[prefix + "times"]), feet, down


def _bands(ax, times, down, row: int, colour: str) -> None:
    for j in range(2):
        on = down[:, j].astype(np.int8)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], on, [0]])))
        spans = [(times[a], times[min(b, len(times)) - 1] - times[a])
                 for a, b in zip(edges[::2], edges[1::2], strict=True)]  # fmt: skip
        ax.broken_barh(spans, (row * 3 + (1 - j) + 0.1, 0.8), facecolors=colour,
                       alpha=1.0 if j == 0 else 0.55)  # fmt: skip


def steps_png(metrics: dict, series: dict, engines: list[str]) -> bytes | None:
    """The figure of the module docstring; None when the run's dance does not step."""
    from matplotlib.collections import PolyCollection

    if "steps.support" not in series or not len(series.get("steps.foot", [])):
        return None
    from dancebench.report.animation import report_model

    model = report_model(metrics)
    robot = stepping_robot(model)
    backends = list(metrics["backends"])
    fig = figure(WIDTH_IN, 6.0)
    top = fig.add_axes((0.07, 0.42, 0.9, 0.5))
    low = fig.add_axes((0.07, 0.07, 0.9, 0.26))
    foot = np.asarray(series["steps.foot"])
    ends, wanted = np.asarray(series["steps.end"]), np.asarray(series["steps.wanted"])
    start = np.asarray(series["steps.start"])
    planned = [outline(start[j], f, robot) for j, f in enumerate(_FEET)]
    planned += [outline(ends[k], _FEET[foot[k]], robot)
                for k in range(min(len(ends), MAX_FOOTPRINTS))]  # fmt: skip
    top.add_collection(PolyCollection([p * 1e3 for p in planned], facecolors="none",
                                      edgecolors="#888888", linewidths=0.8))  # fmt: skip
    top.plot(1e3 * wanted[:MAX_FOOTPRINTS, 0], 1e3 * wanted[:MAX_FOOTPRINTS, 1], "+",
             color=COMMANDED_COLOUR, ms=6)  # fmt: skip
    land = np.asarray(series["steps.land_s"])
    entries = [("plan", "#888888"), ("human's landing, scaled (+)", COMMANDED_COLOUR)]
    rows = [("plan", np.asarray(series["times"]), np.stack(
        [(np.asarray(series["steps.support"]) & bit) > 0 for bit in (1, 2)], axis=1),
        "#888888")]  # fmt: skip
    for name in engines:
        found = _engine_feet(series, name, model)
        if found is None:
            continue
        times, feet, down = found
        colour = backend_colour(name, backends)
        drawn = []
        for k in range(min(len(land), MAX_FOOTPRINTS)):
            i = int(np.searchsorted(times, land[k] + 0.05))
            if i < len(times) and down[i, foot[k]]:
                drawn.append(outline(feet[i, foot[k]], _FEET[foot[k]], robot) * 1e3)
        top.add_collection(PolyCollection(drawn, facecolors="none", edgecolors=colour,
                                          linewidths=0.8, linestyles="--"))  # fmt: skip
        entries.append((name, colour))
        rows.append((name, times, down, colour))
    top.set_aspect("equal", adjustable="datalim")
    top.autoscale_view()
    top.set_xlabel("x [mm]")
    top.set_ylabel("y [mm]")
    top.set_title(f"footprints (first {min(len(land), MAX_FOOTPRINTS)} steps)", loc="left")
    for row, (_, times, down, colour) in enumerate(rows):
        _bands(low, times, down, row, colour)
    low.set_yticks([3 * r + 1 for r in range(len(rows))], [r[0] for r in rows])
    low.set_ylim(0, 3 * len(rows))
    low.set_xlabel("time [s]")
    low.set_title("on the floor: left (dark), right (light)", loc="left")
    key(fig, entries)
    return png(fig)


__all__ = ["MAX_FOOTPRINTS", "steps_png"]
