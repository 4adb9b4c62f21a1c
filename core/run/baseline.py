"""CI similarity regression: a baseline of similarity and violation measures, and the check.

A baseline is a JSON file ``{"schema", "made_from", "measures": {name: {"value", "better"
[, "spread"]}}}`` where ``better`` is "lower", "higher" or "false" (a flag that should stay
false, e.g. a fall) and ``spread`` is the range the measure was seen to take over repeats
perturbed at the scale of round-off (``dancebench baseline --spread N``,
:mod:`dancebench.golden.spread`; 1 for a flag that flipped). :func:`check` compares a run's
metrics.json with it: a measure *regresses* when it is worse than the baseline by more than
the tolerance, ``max(relative * |baseline|, absolute, SPREAD_FACTOR * spread)``, with the
absolute floor chosen by the measure's unit (:data:`ABSOLUTE`), and *improves* when it is
better by more than that. The baseline is golden: ``dancebench check``
fails on either (an unexplained improvement is a finding too, e.g. a time step left at an
engine's default), unless ``--allow-better``. A non-finite current value always regresses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dancebench.common.errors import DanceBenchError
from dancebench.common.files import parse_json, read_text
from dancebench.measures.agreement import flatten

SCHEMA = 1
DEFAULT_RELATIVE = 0.05
#: how many times its measured spread a measure may move on another machine. The spread is
#: the range of n = N + 1 runs (the baseline and ``--spread N`` repeats, 5 for the shipped
#: baselines): it estimates sigma ~ R / 2.33 (the mean range of 5 normal draws) from few
#: samples, and another machine's value differs from the baseline's single value by
#: sqrt(2) sigma, so a two-sided 99 % prediction bound is t(0.995, 4 dof) * sqrt(2) / 2.33
#: = 4.60 * 1.41 / 2.33 = 2.8 ranges. Measured: MuJoCo's velocity-limit frames on the
#: default dance read 12 (range 6 over 5 runs) with this machine's OpenBLAS kernel, 19 with
#: Nehalem's and 27 with Prescott's (OPENBLAS_CORETYPE): 2.5 ranges away.
SPREAD_FACTOR = 3.0
ABSOLUTE = {  # unit suffix -> absolute tolerance floor (what run-to-run noise can move)
    "_mm": 0.5,
    "_fraction": 0.01,
    "_frames": 2,
    "_mean": 0.005,  # normalised similarities
}

#: backend-mode measures kept in a baseline, with which direction is better
_BACKEND_MEASURES = {
    "pose.eq16_mean_mm.arms": "lower",
    "pose.eq16_mean_mm.legs": "lower",
    "pose.eq16_mean_mm.total": "lower",
    "pose.normalised_mean.total": "higher",
    "pose.joint_position_error_mean_mm": "lower",
    "limits_commanded.position_frames": "lower",
    "limits_commanded.velocity_frames": "lower",
    "limits_reached.position_frames": "lower",
    "limits_reached.velocity_frames": "lower",
    "self_collisions.frames": "lower",
    "balance.fell": "false",
    "balance.com_outside_fraction": "lower",
    "balance.cop_outside_fraction": "lower",
    "steps.touchdowns": "higher",
}


class BaselineError(DanceBenchError):
    """A baseline file that cannot be used (names the file and the problem)."""


def read_json(path, what: str):
    """The parsed JSON document at ``path``; a missing, unreadable, non-regular (a FIFO, a
    device), oversized, non-UTF-8, malformed or absurdly nested file raises
    :class:`BaselineError` naming the file (``what`` says what it should be)."""
    text = read_text(path, what, "json", BaselineError)
    return parse_json(text, path, what, BaselineError)


def validate_metrics(document, path: str) -> dict:
    """A run's metrics.json document, checked to have what :func:`extract` and
    :func:`make_baseline` read, each measure of the type it must have (a finite number, or
    true/false for a flag; null is a measure the run has no value for); raises
    :class:`BaselineError` naming the field."""
    from dancebench.run.benchmark import SCHEMA_VERSION

    if not isinstance(document, dict):
        raise BaselineError(
            f"{path}: not a dancebench metrics document (a JSON object with 'backends', "
            f"'trajectory' and 'inputs'), got {type(document).__name__}"
        )
    schema = document.get("schema", SCHEMA_VERSION)
    if isinstance(schema, bool) or schema != SCHEMA_VERSION:
        raise BaselineError(f"{path}: field 'schema' is {schema!r}; this dancebench reads "
                            f"metrics schema {SCHEMA_VERSION}")  # fmt: skip
    for field, kind in (("backends", dict), ("trajectory", dict), ("inputs", dict)):
        if not isinstance(document.get(field), kind):
            raise BaselineError(f"{path}: field {field!r} is missing or not an object "
                                "(not a dancebench metrics document)")  # fmt: skip
    if not isinstance(document["trajectory"].get("limit_violations"), list):
        raise BaselineError(f"{path}: field 'trajectory.limit_violations' is missing or not a list")
    for name, result in document["backends"].items():
        if not isinstance(result, dict):
            raise BaselineError(f"{path}: field 'backends.{name}' is not an object")
    rows = document.get("keyposes")
    if rows is not None and not (isinstance(rows, list) and all(isinstance(r, dict) for r in rows)):
        raise BaselineError(f"{path}: field 'keyposes' is not a list of objects")
    for name, result in document["backends"].items():
        for mode in ("kinematic", "dynamic"):
            if result.get(mode) is not None and not isinstance(result[mode], dict):
                raise BaselineError(f"{path}: field 'backends.{name}.{mode}' is not an object")
    extract(document, path)  # every measure of the type it must have
    return document


def _measure(value, better: str, field: str, source: str):
    """``value`` of the metrics field ``field`` if it has the type a measure must have (a
    finite number; true or false for a flag), None for null; otherwise raises
    :class:`BaselineError` naming the field (a string, a list or NaN is not a measure)."""
    if value is None:
        return None
    if better == "false":
        if isinstance(value, bool):
            return value
        raise BaselineError(f"{source}: field {field!r} must be true or false, got {value!r}")
    if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
        return value
    shown = repr(value) if len(repr(value)) <= 40 else f"a {type(value).__name__}"
    raise BaselineError(f"{source}: field {field!r} must be a finite number or null, got {shown}")


def _field(row: dict, key: str, where: str, source: str) -> dict:
    if not isinstance(row[key], dict):
        raise BaselineError(f"{source}: field '{where}.{key}' is not an object")
    return row[key]


def extract(metrics: dict, source: str = "the run's metrics") -> dict[str, dict]:
    """The baseline measures of a run's metrics.json document (``source`` names it in the
    error a measure of the wrong type raises, :class:`BaselineError`)."""
    out: dict[str, dict] = {}
    rows = metrics.get("keyposes") or []
    if rows:
        for group in ("arms", "legs", "total"):
            for column in ("adapted", "optimised", "danced"):
                if all(column in r for r in rows):
                    values = [_measure(_field(r, column, f"keyposes[{k}]", source).get(group),
                                       "lower", f"keyposes[{k}].{column}.{group}", source)
                              for k, r in enumerate(rows)]  # fmt: skip
                    if any(v is None for v in values):
                        continue
                    out[f"keyposes.{column}.{group}_mean_mm"] = {
                        "value": round(sum(values) / len(values), 6), "better": "lower"}
    ratio = _measure(metrics["trajectory"].get("legs_motion_ratio"), "higher",
                     "trajectory.legs_motion_ratio", source)  # fmt: skip
    if ratio is not None:
        out["trajectory.legs_motion_ratio"] = {"value": ratio, "better": "higher"}
    out["trajectory.limit_violations"] = {
        "value": len(metrics["trajectory"]["limit_violations"]), "better": "lower"
    }
    steps = metrics["trajectory"].get("steps")
    if isinstance(steps, dict) and steps.get("planned") is not None:
        planned = _measure(steps["planned"], "higher", "trajectory.steps.planned", source)
        out["trajectory.steps.planned"] = {"value": planned, "better": "higher"}
    for name, result in metrics["backends"].items():
        for mode in ("kinematic", "dynamic"):
            flat = flatten(result.get(mode) or {})
            for key, better in _BACKEND_MEASURES.items():
                value = _measure(flat.get(key), better, f"backends.{name}.{mode}.{key}", source)
                if value is not None:
                    out[f"{name}.{mode}.{key}"] = {"value": value, "better": better}
    return out


def inputs_made_from(inputs: dict) -> dict:
    """The part of a ``made_from`` that a run's ``inputs`` record decides (known before the
    run is made): its clip, seed, variability, dance, robot, every option, backends and
    modes."""
    return {
        "mocap": inputs["mocap"],
        "seed": inputs["seed"],
        "variability": inputs["variability"],
        "dance": inputs.get("dance", "paper"),
        "robot": inputs.get("robot", "nao"),
        "inputs": inputs,
        "backends": inputs["backends"],
        "modes": inputs["modes"],
    }


def made_from(metrics: dict) -> dict:
    """What a run's numbers were made from (a baseline's ``made_from``): its inputs
    (:func:`inputs_made_from`), the meter it danced to and the versions of everything
    involved."""
    inputs = metrics["inputs"]
    missing = [k for k in ("mocap", "seed", "variability", "backends", "modes") if k not in inputs]
    if missing or "meter" not in metrics or "versions" not in metrics:
        raise BaselineError("the run's metrics lack " + ", ".join(
            [f"inputs.{k}" for k in missing] + [k for k in ("meter", "versions")
                                                if k not in metrics]))  # fmt: skip
    return inputs_made_from(inputs) | {"meter": metrics["meter"], "versions": metrics["versions"]}


def make_baseline(metrics: dict) -> dict:
    """A baseline document from a run's metrics.json document."""
    return {"schema": SCHEMA, "made_from": made_from(metrics), "measures": extract(metrics)}


def load_baseline(document: dict, path: str) -> dict[str, dict]:
    """The measures of a parsed baseline file, validated."""
    if not isinstance(document, dict) or document.get("schema") != SCHEMA:
        raise BaselineError(f"{path}: not a dancebench baseline (schema {SCHEMA} expected)")
    measures = document.get("measures")
    if not isinstance(measures, dict) or not measures:
        raise BaselineError(f"{path}: field 'measures' is missing or empty")
    for name, entry in measures.items():
        if not (isinstance(entry, dict) and "value" in entry and
                entry.get("better") in ("lower", "higher", "false")):  # fmt: skip
            raise BaselineError(f"{path}: measure {name!r} needs 'value' and 'better' "
                                "(lower, higher or false)")  # fmt: skip
        value = entry["value"]
        numeric = isinstance(value, int | float) and not isinstance(value, bool)
        if entry["better"] == "false" and not isinstance(value, bool):
            raise BaselineError(f"{path}: measure {name!r}: value must be true or false, "
                                f"got {value!r}")  # fmt: skip
        if entry["better"] != "false" and not (numeric and math.isfinite(value)):
            raise BaselineError(f"{path}: measure {name!r}: value must be a finite number, "
                                f"got {value!r}")  # fmt: skip
        spread = entry.get("spread", 0.0)
        if isinstance(spread, bool) or not isinstance(spread, int | float) or not (
                math.isfinite(spread) and spread >= 0):  # fmt: skip
            raise BaselineError(f"{path}: measure {name!r}: spread must be a finite number "
                                f">= 0, got {spread!r}")  # fmt: skip
    return measures


@dataclass(frozen=True)
class Comparison:
    name: str
    baseline: object
    current: object
    better: str
    tolerance: float
    verdict: str  #: "ok", "improved", "regressed" or "missing"

    @property
    def change(self):
        if isinstance(self.current, bool) or isinstance(self.baseline, bool):
            return None
        if isinstance(self.current, int | float) and isinstance(self.baseline, int | float):
            return self.current - self.baseline
        return None


def _absolute(name: str) -> float:
    # a group of a measure (``...eq16_mean_mm.arms``) has the measure's unit
    parts = name.split(".")
    if len(parts) > 1 and parts[-1] in ("arms", "legs", "total"):
        name = ".".join(parts[:-1])
    for suffix, floor in ABSOLUTE.items():
        if name.endswith(suffix):
            return floor
    return 0.0


def check(
    baseline: dict[str, dict], current: dict[str, dict], relative: float = DEFAULT_RELATIVE
) -> list[Comparison]:
    """Every baseline measure against the current run's: verdict "regressed" (worse beyond
    the tolerance, or not a finite number), "improved" (better beyond it), "ok" or
    "missing". The tolerance is ``max(relative * |baseline|, the unit's absolute floor,
    SPREAD_FACTOR * the measure's stored spread)``."""
    out = []
    for name, entry in sorted(baseline.items()):
        value, better = entry["value"], entry["better"]
        if name not in current:
            out.append(Comparison(name, value, None, better, 0.0, "missing"))
            continue
        now = current[name]["value"]
        spread = float(entry.get("spread", 0.0))
        if better == "false":
            # a flag seen to flip under round-off (spread 1) is either way on another machine
            verdict = "ok" if spread >= 1 else "regressed" if (now and not value) else (
                "improved" if (value and not now) else "ok")
            out.append(Comparison(name, value, now, better, spread, verdict))
            continue
        tolerance = max(relative * abs(value), _absolute(name), SPREAD_FACTOR * spread)
        if isinstance(now, bool) or not isinstance(now, int | float) or not math.isfinite(now):
            out.append(Comparison(name, value, now, better, tolerance, "regressed"))
            continue
        worse = now - value if better == "lower" else value - now
        verdict = "regressed" if worse > tolerance else ("improved" if -worse > tolerance
                                                         else "ok")  # fmt: skip
        out.append(Comparison(name, value, now, better, tolerance, verdict))
    return out


#: how each verdict is listed by :func:`format_comparisons`
SECTIONS = (("worse", ("regressed", "missing")), ("better", ("improved",)), ("unchanged", ("ok",)))


def format_comparisons(rows: list[Comparison], *, everything: bool = False) -> str:
    """Plain-text tables: the measures that got worse (or are missing), then those that got
    better, each under its own heading; with ``everything`` also those within tolerance."""
    blocks = []
    for title, verdicts in SECTIONS:
        shown = [r for r in rows if r.verdict in verdicts]
        if shown and (everything or title != "unchanged"):
            blocks.append(f"{title} ({len(shown)}):\n" + _table(shown))
    return "\n\n".join(blocks)


def _table(shown: list[Comparison]) -> str:
    width = max(len(r.name) for r in shown)
    lines = [f"{'measure':<{width}}  {'baseline':>12}  {'current':>12}  {'change':>10}  "
             f"{'allowed':>9}  verdict"]  # fmt: skip
    for r in shown:
        change = "" if r.change is None else f"{r.change:+.4g}"
        lines.append(
            f"{r.name:<{width}}  {_cell(r.baseline):>12}  {_cell(r.current):>12}  "
            f"{change:>10}  {r.tolerance:>9.4g}  {r.verdict}"
        )
    return "\n".join(lines)


def _cell(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)
