"""What a reader must know before trusting a run: weak meter, thin TGA spheres.

Computed once from the dance (:func:`dance_warnings`), stored as ``metrics.json``'s top-level
``warnings`` list, printed by ``dancebench run`` and ``dancebench keyposes``, and shown at the
top of the report. Each warning is ``{"kind", "message", "fix"}`` (plain text).
"""

from __future__ import annotations

import numpy as np

#: a meter below this confidence is a guess (for the motion's estimate, the calibrated
#: probability that its tempo is right; :mod:`dancebench.meter.beat_level`)
MIN_METER_CONFIDENCE = 0.3
#: a metrical class sampled on fewer frames gives a TGA sphere (mean, RMS spread) of noise
MIN_CLASS_FRAMES = 5

_METER_FIX = ("give the beats: `--audio FILE` (the music), `--beats FILE` (annotations) or "
              "`--bpm BPM [--offset S]`")  # fmt: skip
_ESTIMATE_FIX = ("narrow the tempo to the style's with `--bpm-range LO-HI` (e.g. 150-220 for "
                 "salsa), take the meter of a partner's clip of the same recording with "
                 "`--meter-from CLIP`, or " + _METER_FIX)  # fmt: skip


def meter_warnings(confidence: float | None, source: str | None,
                   alternatives=()) -> list[dict]:  # fmt: skip
    """A warning when the meter's ``confidence`` (0-1) is below :data:`MIN_METER_CONFIDENCE`;
    ``alternatives``: the next candidate tempi [beats/min] of an estimate, named in it."""
    if confidence is None or not confidence < MIN_METER_CONFIDENCE:
        return []
    others = ", ".join(f"{bpm:.1f}" for bpm in list(alternatives)[:2])
    return [{
        "kind": "meter_confidence",
        "message": f"the {source or 'estimated'} meter has confidence {confidence:.2f} (below "
                   f"{MIN_METER_CONFIDENCE}): the beats, and so the key-poses, may be misplaced"
                   + (f" (other candidate tempi: {others} bpm)" if others else ""),
        "fix": _ESTIMATE_FIX if source in ("estimated", "clip") else _METER_FIX,
    }]  # fmt: skip


def class_frame_warnings(counts) -> list[dict]:
    """A warning when any metrical class has fewer than :data:`MIN_CLASS_FRAMES` frames."""
    counts = np.asarray(counts, dtype=int)
    thin = np.flatnonzero(counts < MIN_CLASS_FRAMES)
    if not len(thin):
        return []
    return [{
        "kind": "few_class_frames",
        "message": f"{len(thin)} of {len(counts)} metrical classes have fewer than "
                   f"{MIN_CLASS_FRAMES} frames (fewest {int(counts.min())}): their TGA spheres, "
                   "and the key-poses drawn from them, rest on too few samples",
        "fix": f"a longer clip, or the right meter ({_METER_FIX}; a wrong tempo estimate "
               "thins the classes)",
    }]  # fmt: skip


def dance_warnings(dance) -> list[dict]:
    """Every warning for a :class:`dancebench.run.pipeline.Dance`, most important first."""
    meter = dance.meter
    return [*meter_warnings(meter.confidence, meter.source,
                            [c.bpm for c in meter.candidates[1:]]),
            *class_frame_warnings(dance.tga.counts)]  # fmt: skip


def warning_lines(warnings: list[dict]) -> list[str]:
    """The warnings as terminal lines."""
    return [f"warning: {w['message']}; fix: {w['fix'].replace('`', '')}" for w in warnings]
