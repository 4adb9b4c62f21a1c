"""Tolerances from measurement: the range of each measure under round-off.

``dancebench baseline --spread N`` makes the run N more times with its inputs perturbed at
the scale of round-off (:class:`dancebench.common.roundoff.RoundOff`, seeds 1..N): what the
pipeline's discrete decisions and the engines amplify from the last bits is what a run on
another CPU can differ by. :func:`with_spread` stores each measure's observed range (the
largest minus the smallest value over the run and its repeats; 1 for a flag seen both true
and false) as its ``spread``, which ``dancebench check`` allows beside the relative
tolerance (:func:`dancebench.run.baseline.check`). A measure that some repeat lacks (the
dance changed its kind, e.g. fell back to standing) gets no spread and is named in the
returned notes: such a baseline is not stable, and a person should look.
"""

from __future__ import annotations

import math

#: decimals a spread is stored with (far below any measure's tolerance)
_DIGITS = 9


def with_spread(baseline: dict, repeats: list[dict]) -> tuple[dict, list[str]]:
    """``baseline`` (a baseline document) with each measure's spread over itself and the
    ``repeats`` (their :func:`dancebench.run.baseline.extract` measures), and notes naming
    the measures some repeat lacked."""
    measures, notes = {}, []
    for name, entry in baseline["measures"].items():
        values = [entry["value"]] + [r[name]["value"] for r in repeats if name in r]
        lacking = sum(name not in r for r in repeats)
        entry = dict(entry)
        if lacking:
            notes.append(f"{name}: absent in {lacking} of {len(repeats)} repeats")
        elif entry["better"] == "false":
            entry["spread"] = 1 if len(set(map(bool, values))) > 1 else 0
        else:
            finite = [float(v) for v in values if math.isfinite(float(v))]
            if len(finite) < len(values):
                notes.append(f"{name}: not a finite number in a repeat")
            entry["spread"] = round(max(finite) - min(finite), _DIGITS) if finite else 0.0
        measures[name] = entry
    return baseline | {"measures": measures}, notes


__all__ = ["with_spread"]
