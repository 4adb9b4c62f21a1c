"""Cross-engine agreement: where the backends' measures differ, and by how much.

In kinematic mode every engine is given the same joint angles, so they must agree: same poses
(similarity within 0.01 mm), same self-collision frames and pairs, same limit violations.
Two exceptions are allowed: engines measure the depth of a deep box-box overlap differently
(within ``DEPTH_TOLERANCE_MM``), and a grazing contact (no deeper than ``GRAZING_MM``) may be
reported by one engine's narrow phase and not another's (``grazing``, named in the report).
A normalised similarity is judged by eq. 16 where every engine reached the target within the
pose tolerance at every frame (:func:`_normalised_within_pose_tolerance`).
In dynamic mode nothing forces agreement; the spreads are reported as they are, and the
largest ones are said in words.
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
#: [mm] a self-contact no deeper than this is grazing: one engine's narrow phase reports it,
#: another's does not (0.09-0.24 mm were seen). Where engines differ only by such contacts,
#: their self-collision measures agree within tolerance, and the contacts are named.
GRAZING_MM = 0.5
_COLLISIONS = "self_collisions."


def flatten(tree: Mapping, prefix: str = "") -> dict[str, object]:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}`` (lists and strings are leaves)."""
    out: dict[str, object] = {}
    for key, value in tree.items():
        name = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, Mapping) and key not in ("pairs", "pair_depth_mm"):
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
    grazing = grazing_contacts(flat, names) if mode == "kinematic" else None
    if grazing:
        result["grazing"] = grazing
    for key in keys:
        if key.endswith(".pair_depth_mm"):  # the depths behind ``pairs``, read just above
            continue
        values = {b: flat[b].get(key) for b in names}
        numbers = [v for v in values.values() if isinstance(v, int | float) and
                   not isinstance(v, bool)]  # fmt: skip
        entry: dict = {"values": values}
        if len(numbers) == len(names):
            entry["spread"] = round(max(numbers) - min(numbers), 9)
            same = entry["spread"] <= _tolerance(key)
        else:
            same = len({repr(v) for v in values.values()}) == 1
        if not same and _normalised_within_pose_tolerance(key, flat, names):
            same, entry["judged_by"] = True, _eq16_max_key(key)
        if not same and grazing and key.startswith(_COLLISIONS) and \
                key != _COLLISIONS + "max_depth_mm":  # fmt: skip
            same = True  # they differ only by grazing contacts (result["grazing"])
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


def _eq16_max_key(key: str) -> str:
    return key.replace("normalised_mean", "eq16_max_mm")


def _normalised_within_pose_tolerance(key: str, flat: Mapping[str, Mapping],
                                      names: list[str]) -> bool:  # fmt: skip
    """Whether ``key`` is a normalised similarity whose eq. 16 is within the pose tolerance
    (:data:`KINEMATIC_TOLERANCES` ``_mm``) at every frame in every engine.

    The normalised form divides eq. 16 by the target's own eq. 16 from the neutral pose. Where
    a group barely leaves neutral (a standing G1's legs: thousandths of a mm), 0.0005 mm of eq. 16,
    a twentieth of the tolerance, reads 0.82 where an exact engine reads 1. The engines
    agree on that pose; its normalised form is ill-conditioned, so eq. 16 judges it.
    """
    if "normalised_mean" not in key:
        return False
    worst = [flat[b].get(_eq16_max_key(key)) for b in names]
    return all(isinstance(v, int | float) and not isinstance(v, bool) and
               0.0 <= v <= KINEMATIC_TOLERANCES["_mm"] for v in worst)  # fmt: skip


def grazing_contacts(flat: Mapping[str, Mapping], names: list[str]) -> list[dict] | None:
    """Where the engines' self-collision pairs differ only by grazing contacts (each pair they
    count differently no deeper than :data:`GRAZING_MM` in any engine): ``[{"pair",
    "depth_mm", "frames": {backend: n}}]``, possibly empty; None where a deeper contact
    differs (a real disagreement)."""
    pairs = {b: flat[b].get(_COLLISIONS + "pairs") or {} for b in names}
    depths = {b: flat[b].get(_COLLISIONS + "pair_depth_mm") or {} for b in names}
    out = []
    for pair in sorted(set().union(*(p.keys() for p in pairs.values()))):
        counts = {b: int(pairs[b].get(pair, 0)) for b in names}
        if len(set(counts.values())) == 1:
            continue
        deepest = max(float(depths[b].get(pair, 0.0) or 0.0) for b in names)
        if deepest > GRAZING_MM or not all(pair in depths[b] for b in names if counts[b]):
            return None
        out.append({"pair": pair, "depth_mm": round(deepest, 6), "frames": counts})
    return out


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
