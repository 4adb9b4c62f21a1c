"""The headline measures the report compares across backends, and how to read them.

One table (:data:`HEADLINE`) drives both the bar chart and the Markdown/HTML tables, so a
measure is added in one place. Values come from ``metrics["backends"][name][mode]`` (the
:mod:`dancebench.measures.recording` document); a few are derived (time upright, worst foot slip,
tilt in degrees, frame counts as percentages), see :func:`value`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Headline:
    key: str  #: dotted path into a mode's measures, or a derived name (see :func:`value`)
    label: str  #: what a person reads
    unit: str  #: unit of :func:`value`'s result
    panel: str  #: which bar-chart panel it goes in (panels group measures of one unit)
    modes: tuple[str, ...] = ("kinematic", "dynamic")
    better: str = "lower"  #: "lower" or "higher" is better (for the reader; no ranking is done)


HEADLINE: tuple[Headline, ...] = (
    Headline("pose.eq16_mean_mm.total", "pose error total, mean", "mm", "similarity"),
    Headline("pose.eq16_mean_mm.arms", "pose error arms, mean", "mm", "similarity"),
    Headline("pose.eq16_mean_mm.legs", "pose error legs, mean", "mm", "similarity"),
    Headline(
        "pose.joint_position_error_mean_mm", "joint position error, mean", "mm", "similarity"
    ),  # fmt: skip
    Headline(
        "pose.normalised_mean.total",
        "normalised similarity, total",
        "1 = exact",
        "normalised",
        better="higher",
    ),  # fmt: skip
    Headline("self_collisions.percent", "frames in self-collision", "%", "frames"),
    Headline("limits_reached.position_percent", "frames beyond position limits", "%", "frames"),
    Headline("limits_reached.velocity_percent", "frames beyond velocity limits", "%", "frames"),
    Headline("limits_reached.velocity_overshoot_percent", "of which servo overshoot", "%",
             "frames", ("dynamic",)),
    Headline("self_collisions.max_depth_mm", "deepest self-penetration", "mm", "depth"),
    Headline("balance.upright_s", "time upright", "s", "upright", ("dynamic",), "higher"),
    Headline(
        "balance.com_margin_min_mm",
        "CoM margin, min (upright)",
        "mm",
        "balance",
        ("dynamic",),
        "higher",
    ),  # fmt: skip
    Headline(
        "balance.cop_margin_min_mm",
        "CoP margin, min (upright)",
        "mm",
        "balance",
        ("dynamic",),
        "higher",
    ),  # fmt: skip
    Headline("balance.foot_slip_worst_mm", "foot slip, worst foot", "mm", "balance", ("dynamic",)),
    Headline("balance.torso_tilt_max_deg", "torso tilt, max", "deg", "tilt", ("dynamic",)),
)

PANELS = {  # panel -> (title, unit) of the bar chart's axes, in drawing order
    "similarity": ("Pose error (eq. 16, mean) and joint position error", "mm"),
    "frames": ("Frames with a problem", "% of frames"),
    "balance": ("Balance (dynamic)", "mm"),
    "upright": ("Time upright (dynamic)", "s"),
}


_ANY_TIME = ("balance.upright_s", "balance.torso_tilt_max_deg")  # meaningful after a fall too


def _path(block: dict, dotted: str):
    node = block
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _percent(count, frames) -> float | None:
    if count is None or not frames:
        return None
    return 100.0 * count / frames


def value(block: dict | None, key: str, duration_s: float | None = None) -> float | None:
    """The value of headline ``key`` in one mode's measures ``block``, or None.

    Derived keys: ``balance.upright_s`` (fall time, or ``duration_s`` if the robot stood),
    ``balance.foot_slip_worst_mm`` (the larger foot), ``balance.torso_tilt_max_deg``, and
    ``*_percent`` (a frame count as a percentage of the run's frames).
    """
    if not block:
        return None
    frames = block.get("frames")
    balance = block.get("balance") or {}
    down = balance.get("fell") and balance.get("fall_time_s") == 0
    if down and key.startswith("balance.") and key not in _ANY_TIME:
        return None  # down from the first frame: no upright frame to take a margin or slip over
    if key == "balance.upright_s":
        if "fell" not in balance:
            return None
        return balance["fall_time_s"] if balance["fell"] else duration_s
    if key == "balance.foot_slip_worst_mm":
        slip = _path(block, "balance.foot_slip_max_mm") or {}
        sides = [v for v in slip.values() if v is not None]
        return max(sides) if sides else None
    if key == "balance.torso_tilt_max_deg":
        tilt = _path(block, "balance.torso_tilt_max_rad")
        return None if tilt is None else math.degrees(tilt)
    if key == "self_collisions.percent":
        fraction = _path(block, "self_collisions.fraction")
        return None if fraction is None else 100.0 * fraction
    if key.endswith("_percent"):  # of the frames measured (upright), as the counts are
        measured = block.get("frames_measured", frames)
        return _percent(_path(block, key.replace("_percent", "_frames")), measured)
    found = _path(block, key)
    return float(found) if isinstance(found, int | float) and not isinstance(found, bool) else None


def percent(fraction: float | None) -> str:
    """A fraction as a percentage, ``n/a`` for None: whole percent, but never "0 %" or
    "100 %" for a share that is not exactly that (0.4 % reads as 0.4 %, not 0 %)."""
    if fraction is None:
        return "n/a"
    value = 100 * fraction
    if value == 0 or value == 100 or 1 <= value <= 99:
        return f"{value:.0f} %"
    return f"{value:.2g} %" if value < 1 else f"{value:.3g} %"


#: [mm] a margin this far outside the support polygon is not a distance worth printing (a
#: ZMP metres away: the paper's dance as printed): it reads "outside", with its share
FAR_OUTSIDE_MM = -100.0


def margin_text(margin_mm: float | None, outside_fraction: float | None,
                samples: int | None = None) -> str:  # fmt: skip
    """A support-polygon margin [mm] for a person: the margin while it is a distance on the
    scale of the feet; far outside (< :data:`FAR_OUTSIDE_MM`), "outside" with how often (of
    ``samples``, when given, else as a share)."""
    if margin_mm is None or margin_mm >= FAR_OUTSIDE_MM:
        return fmt(margin_mm, "mm")
    if samples:
        count = int(round((outside_fraction or 0.0) * samples))
        return f"outside, in {count} of {samples} samples"
    return f"outside, {percent(outside_fraction)} of the time"


def fmt(number: float | None, unit: str = "") -> str:
    """A number for a table cell: about 3 significant digits, ``n/a`` for None."""
    if number is None or (isinstance(number, float) and not math.isfinite(number)):
        return "n/a"
    magnitude = abs(number)
    if magnitude == 0:
        text = "0"
    elif magnitude >= 100:
        text = f"{number:.0f}"
    elif magnitude >= 10:
        text = f"{number:.1f}"
    elif magnitude >= 1:
        text = f"{number:.2f}"
    else:
        text = f"{number:.3g}"
    return f"{text} {unit}".strip() if unit and unit not in ("1 = exact",) else text
