"""What a reader must know before trusting a run: weak meter, thin TGA spheres.

Computed once from the dance (:func:`dance_warnings`), stored as ``metrics.json``'s top-level
``warnings`` list, printed by ``dancebench run`` and ``dancebench keyposes``, and shown at the
top of the report. Each warning is ``{"kind", "message", "fix"}`` (plain text).
"""

from __future__ import annotations

import numpy as np

#: an estimated meter below this confidence (speed autocorrelation at one beat) is a guess
MIN_METER_CONFIDENCE = 0.3
#: a metrical class sampled on fewer frames gives a TGA sphere (mean, RMS spread) of noise
MIN_CLASS_FRAMES = 5

_METER_FIX = ("give the beats: `--audio FILE` (the music), `--beats FILE` (annotations) or "
              "`--bpm BPM [--offset S]`")  # fmt: skip


def meter_warnings(confidence: float | None, source: str | None) -> list[dict]:
    """A warning when the meter's ``confidence`` (0-1) is below :data:`MIN_METER_CONFIDENCE`."""
    if confidence is None or not confidence < MIN_METER_CONFIDENCE:
        return []
    return [{
        "kind": "meter_confidence",
        "message": f"the {source or 'estimated'} meter has confidence {confidence:.2f} (below "
                   f"{MIN_METER_CONFIDENCE}): the beats, and so the key-poses, may be misplaced",
        "fix": _METER_FIX,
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
    return [*meter_warnings(meter.confidence, meter.source),
            *class_frame_warnings(dance.tga.counts)]  # fmt: skip


def warning_lines(warnings: list[dict]) -> list[str]:
    """The warnings as terminal lines."""
    return [f"warning: {w['message']}; fix: {w['fix'].replace('`', '')}" for w in warnings]
