"""Cross-engine agreement: where the backends' measures differ, and by how much.

In kinematic mode every engine is given the same joint angles, so they must agree: same poses
(similarity within 0.01 mm), same self-collision frames and pairs, same limit violations.
Penetration depths are the exception that is allowed: engines measure the depth of a deep
box-box overlap differently (within ``DEPTH_TOLERANCE_MM``). In dynamic mode nothing forces
agreement; the spreads are reported as they are, and the largest ones are said in words.
"""

from __future__ import annotations

from collections.abc import Mapping

KINEMATIC_TOLERANCES = {  # measure-name suffix -> allowed spread across engines
    "_mm": 0.01,
    "max_depth_mm": 3.0,
    # 1 - s / s(neutral): 0.01 mm of eq. 16 over a neutral-pose distance of ~100 mm or more
    "normalised_mean": 1e-4,
}
DEPTH_TOLERANCE_MM = KINEMATIC_TOLERANCES["max_depth_mm"]


def flatten(tree: Mapping, prefix: str = "") -> dict[str, object]:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}`` (lists and strings are leaves)."""
    out: dict[str, object] = {}
    for key, value in tree.items():
        name = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, Mapping) and not (name.endswith(".pairs") or key == "pairs"):
            out.update(flatten(value, name))
        else:
            out[name] = value
    return out


def _tolerance(name: str) -> float:
    # a group of a measure (``pose.eq16_mean_mm.arms``) has the measure's unit
    parts = name.split(".")
    measure = parts[-2] if len(parts) > 1 and parts[-1] in ("arms", "legs", "total") else name
    if measure.endswith("max_depth_mm"):
        return KINEMATIC_TOLERANCES["max_depth_mm"]
    if measure.endswith("_mm"):
        return KINEMATIC_TOLERANCES["_mm"]
    if measure.endswith("normalised_mean"):
        return KINEMATIC_TOLERANCES["normalised_mean"]
    return 0.0


def compare(per_backend: Mapping[str, Mapping], mode: str) -> dict:
    """Agreement of one mode's measures across backends.

    Returns ``{"backends": [...], "measures": {name: {"values": {backend: v}, "spread": s,
    "agree": bool}}, "disagreements": [sentences], "agree": bool}``. ``agree`` is judged
    against the kinematic tolerances in kinematic mode and left None in dynamic mode.
    """
    flat = {name: flatten(m) for name, m in per_backend.items() if m is not None}
    names = sorted(flat)
    result: dict = {"backends": names, "measures": {}, "disagreements": []}
    if len(names) < 2:
        result["agree"] = None
        return result
    keys = sorted(set().union(*(f.keys() for f in flat.values())))
    for key in keys:
        values = {b: flat[b].get(key) for b in names}
        numbers = [v for v in values.values() if isinstance(v, int | float) and
                   not isinstance(v, bool)]  # fmt: skip
        entry: dict = {"values": values}
        if len(numbers) == len(names):
            entry["spread"] = round(max(numbers) - min(numbers), 9)
            same = entry["spread"] <= _tolerance(key)
        else:
            same = len({repr(v) for v in values.values()}) == 1
        entry["agree"] = same if mode == "kinematic" else None
        result["measures"][key] = entry
        if not same and not key.endswith(("error", "first_s")):
            result["disagreements"].append(_sentence(key, values, entry.get("spread")))
    if mode == "kinematic":
        result["agree"] = all(e["agree"] for k, e in result["measures"].items()
                              if not k.endswith("error"))  # fmt: skip
    else:
        result["agree"] = None
    return result


def _sentence(key: str, values: Mapping[str, object], spread) -> str:
    shown = ", ".join(f"{b} {_show(v)}" for b, v in values.items())
    if spread is None:
        return f"{key}: {shown}"
    return f"{key}: {shown} (spread {_show(spread)})"


def _show(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k}: {v}" for k, v in value.items()) + "}"
    return str(value)
