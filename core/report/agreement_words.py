"""Cross-engine agreement said in words, from :func:`dancebench.measures.agreement.compare`'s
output.

Kinematic mode gives every engine the same joint angles, so a disagreement there is a bug
(in a backend, or in how it loads the model) and is said as one. Dynamic mode lets each
engine's contact model, solver and servo decide; the differences are the finding, said
largest first, with the engine that stands apart named when there is one.
"""

from __future__ import annotations

from typing import cast

from dancebench.measures.agreement import GRAZING_MM, KINEMATIC_TOLERANCES
from dancebench.report.headline import HEADLINE, fmt, percent

AGREE_WITHIN = 0.05  # dynamic mode: a relative spread below 5 % reads as "agree"
MAX_SENTENCES = 12  # dynamic differences said in words; the table has all of them
_LABELS = {h.key: h.label for h in HEADLINE}
# Not findings: run bookkeeping, and what every engine is given (the commanded trajectory,
# the robot's weight) rather than what it does.
_SKIP_PREFIX = ("error", "frames", "limits_commanded.", "balance.weight_N", "balance.fell")
_SKIP_SUFFIX = ("error", "first_s")


def label(key: str) -> str:
    """A measure's name for a reader: its headline label, else its metrics.json key."""
    return _LABELS.get(key, f"`{key}`")


def unit(key: str) -> str:
    """The unit a measure's name carries (``pose.eq16_mean_mm.legs`` -> mm), or ""."""
    for part in reversed(key.split(".")):
        for suffix, name in (("_mm", "mm"), ("_rad_s", "rad/s"), ("_rad", "rad"), ("_s", "s"),
                             ("_N", "N")):  # fmt: skip
            if part.endswith(suffix):
                return name
    return ""


def is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def relative_spread(values: dict) -> float | None:
    """(max - min) / max |value| of numeric ``values``; None if not all numeric or all zero."""
    numbers = [v for v in values.values() if is_number(v)]
    if len(numbers) != len(values) or not numbers:
        return None
    scale = max(abs(v) for v in numbers)
    return None if scale == 0 else (max(numbers) - min(numbers)) / scale


def outlier(values: dict) -> str | None:
    """The one backend far from all the others (its gap to the nearest is over twice the
    others' own spread), or None. Needs three backends or more."""
    if len(values) < 3 or not all(is_number(v) for v in values.values()):
        return None
    ranked = sorted(values, key=lambda b: values[b])
    for name, neighbour, rest in ((ranked[0], ranked[1], ranked[1:]),
                                  (ranked[-1], ranked[-2], ranked[:-1])):  # fmt: skip
        gap = abs(values[name] - values[neighbour])
        others = values[rest[-1]] - values[rest[0]]
        if gap > 2 * others and gap > 0:
            return name
    return None


def _shown(values: dict, key: str) -> str:
    u = unit(key)
    return ", ".join(f"{b} {fmt(v, u) if is_number(v) else v}" for b, v in values.items())


def _set_difference(key: str, values: dict) -> str | None:
    """Items some engines report and others do not (joint lists, collision pairs)."""
    sets = {b: set(v) if isinstance(v, list | dict) else None for b, v in values.items()}
    if any(s is None for s in sets.values()):
        return None
    known = cast(dict[str, set], sets)  # no None left
    everyone = set.intersection(*known.values())
    only = {}
    for item in sorted(set.union(*known.values()) - everyone):
        only[item] = [b for b, s in known.items() if item in s]
    if not only:
        return None
    said = "; ".join(f"{item} ({', '.join(by)})" for item, by in list(only.items())[:6])
    more = f"; and {len(only) - 6} more" if len(only) > 6 else ""
    return f"{label(key)}: not every engine has {said}{more}."


def kinematic_sentences(result: dict) -> list[str]:
    """What kinematic-mode agreement says: one sentence if all agree, else each failure."""
    names = result.get("backends", [])
    if result.get("agree") is None:
        return [f"Only {', '.join(names) or 'no backend'} ran in kinematic mode: nothing to "
                "compare."]  # fmt: skip
    measures = result["measures"]
    if result["agree"]:
        depth = max((e.get("spread") or 0.0 for k, e in measures.items()
                     if k.endswith("max_depth_mm")), default=0.0)  # fmt: skip
        text = (f"All {len(names)} engines ({', '.join(names)}) agree on all {len(measures)} "
                f"kinematic measures within tolerance (lengths {KINEMATIC_TOLERANCES['_mm']} mm, "
                f"penetration depth {KINEMATIC_TOLERANCES['max_depth_mm']} mm, everything else "
                "exactly): the same poses, self-collision frames and pairs, and limit "
                "violations.")  # fmt: skip
        if depth > 0:
            text += (
                f" Penetration depths differ by up to {fmt(depth, 'mm')}: engines measure "
                "a deep box-box overlap differently, which the tolerance allows."
            )
        for contact in result.get("grazing") or []:
            frames = ", ".join(f"{b} {n}" for b, n in contact["frames"].items())
            text += (f" `{contact['pair']}` grazes ({fmt(contact['depth_mm'], 'mm')} deep at "
                     f"most; frames: {frames}): under the {GRAZING_MM} mm at which engines' "
                     "narrow phases stop agreeing on a touch, counted as agreement.")  # fmt: skip
        for key, entry in measures.items():
            if entry.get("judged_by"):
                text += (f" {label(key)} differs by {entry['spread']:.3g}, yet every engine "
                         f"reached the target within {KINEMATIC_TOLERANCES['_mm']} mm of eq. 16 "
                         "at every frame: that group barely leaves the neutral pose, which the "
                         "normalised form divides by, so eq. 16 judges it.")  # fmt: skip
        return [text]
    out = [
        "**The engines disagree in kinematic mode**, where they are given the same joint "
        "angles and must agree: a backend, or the model it loaded, is wrong. Disagreeing:"
    ]
    for key, entry in measures.items():
        if entry.get("agree") is False and not key.endswith("error"):
            spread = entry.get("spread")
            extra = "" if spread is None else f" (spread {fmt(spread, unit(key))})"
            out.append(f"{label(key)}: {_shown(entry['values'], key)}{extra}.")
    return out


def dynamic_sentences(result: dict) -> list[str]:
    """Where dynamic-mode engines differ, in words, most different first."""
    names = result.get("backends", [])
    if len(names) < 2:
        return [f"Only {', '.join(names) or 'no backend'} ran in dynamic mode: nothing to "
                "compare."]  # fmt: skip
    measures = result["measures"]
    out = []
    fell = measures.get("balance.fell", {}).get("values", {})
    if len(set(fell.values())) > 1:
        times = measures.get("balance.fall_time_s", {}).get("values", {})
        down = [f"{b} (at {fmt(times.get(b), 's')})" for b, v in fell.items() if v]
        up = [b for b, v in fell.items() if not v]
        out.append(
            f"**Fall**: {', '.join(down)} {'falls' if len(down) == 1 else 'fall'} while "
            f"{', '.join(up)} {'stays' if len(up) == 1 else 'stay'} upright."
        )
    elif fell and all(fell.values()):
        times = measures.get("balance.fall_time_s", {}).get("values", {})
        out.append(
            f"**Every engine's NAO falls** (at {_shown(times, 'fall_time_s')}), so most "
            "differences below are in how each engine's robot lies and moves on the "
            "floor, not in how it dances."
        )
    ranked: list[tuple[float, str, dict]] = []
    agreeing: list[tuple[float, str, dict]] = []
    for key, entry in measures.items():
        if key.startswith(_SKIP_PREFIX) or key.endswith(_SKIP_SUFFIX):
            continue
        values = entry["values"]
        spread = relative_spread(values)
        if spread is not None:
            (agreeing if spread < AGREE_WITHIN else ranked).append((spread, key, values))
        elif not all(is_number(v) for v in values.values()):
            if len({repr(v) for v in values.values()}) > 1:
                text = _set_difference(key, values)
                out.append(text or f"{label(key)} differs: {_shown(values, key)}.")
    for spread, key, values in sorted(ranked, reverse=True)[:MAX_SENTENCES]:
        apart = outlier(values)
        tail = f"; {apart} stands apart" if apart else ""
        out.append(f"{label(key)}: {_shown(values, key)} (they differ by {percent(spread)} of "
                   f"the largest{tail}).")  # fmt: skip
    if len(ranked) > MAX_SENTENCES:
        out.append(f"{len(ranked) - MAX_SENTENCES} smaller differences are in the table.")
    if agreeing:
        out.append("Within 5 % of each other: " + ", ".join(label(k) for _, k, _ in agreeing) + ".")
    return out
