"""Choosing the beat level: which candidate tempo a dancer would tap, and how sure to be.

Each candidate tempo (:func:`dancebench.meter.evidence.candidates`) gets a score,

    score = w . evidence + log prior(bpm),

and the candidates' probabilities are the softmax of their scores (a conditional logit: the
probability that each candidate is the beat, given that one of them is). The chosen tempo is
the most probable candidate, and its probability is the meter's ``confidence``.

- **The evidence** is :data:`dancebench.meter.evidence.FEATURES`, per candidate.
- **The weights** :data:`WEIGHTS` are fitted by maximum likelihood on a corpus of synthetic
  dances of known tempo (:mod:`dancebench.meter.calibration`: six styles x 60-180 bpm x
  noise, tempo drift, a dancer's timing and clip lengths, and movement without a beat;
  seeds 0 and 1). The fit is what
  makes the confidence a probability: on dances it has not seen (seeds 2 and 3, other tempi),
  a confidence >= 0.5 is right (+-4 %, octave-correct) at least 90 % of the time
  (``tests/test_beat_level.py``).
- **The prior** is fixed, not fitted: the beat rates of dance music, a log-normal over the
  tempo centred at :data:`PRIOR_CENTRE_BPM` with :data:`PRIOR_OCTAVES` octaves of spread,
  the geometric mean and spread of the World DanceSport Federation's tempi of its ten
  competition dances (waltz 84-90, tango 124-132, Viennese waltz 174-180, foxtrot 112-120,
  quickstep 200-208, samba 100-104, cha-cha 120-128, rumba 100-108, paso doble 120-124,
  jive 168-176 bpm; the middle of each). It decides between octaves only where the motion
  does not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dancebench.common.errors import MeterError
from dancebench.meter.evidence import (
    FEATURES,
    candidates,
    evidence,
    signals,
    spectra,
    strongest,
    with_events,
)

#: [beats/min] the span of dance tempi, where the prior is flat (module docstring)
PRIOR_SPAN_BPM = (84.0, 208.0)
#: [octaves] how fast it falls outside (a log-normal's standard deviation of log2 tempo)
PRIOR_OCTAVES = 0.392
#: The evidence's weights, fitted by ``python -m dancebench.meter.calibration`` (its output
#: pasted here; ``tests/test_beat_level.py`` checks that a fit reproduces them).
WEIGHTS = dict(zip(FEATURES, (
    2.7274, 1.7163, 2.3108, 8.3424, 1.3334, 3.6441, 4.0227, 4.4759, 1.9446, 3.2862,
    -1.0511, 6.0231, -1.5662, -0.1629, -0.7508, -2.4409,
), strict=True))  # fmt: skip
#: The score of "none of the candidates is the beat", fitted with :data:`WEIGHTS`.
NONE_SCORE = 0.2290
#: The weights for points without labels (no steps, no waist: those weights are 0), fitted
#: on the same corpus seen that way.
WEIGHTS_WITHOUT_FEET = dict(zip(FEATURES, (
    2.4676, 1.4647, -2.1653, 10.5101, 0.0000, 0.0000, 5.0123, 0.0000, 0.0000, 5.9269,
    0.0000, 0.0000, 0.0000, 0.0000, 0.0429, -1.2338,
), strict=True))  # fmt: skip
NONE_SCORE_WITHOUT_FEET = 0.2049
#: [beats/min] the band the candidates are made and measured in, whatever the range asked
ANALYSIS_BPM = (24.0, 400.0)
#: a tempo this close (relative) to the truth is right
RIGHT_WITHIN = 0.04


@dataclass(frozen=True)
class Candidate:
    """A candidate beat level.

    Attributes:
        bpm: Tempo [beats/min].
        probability: Probability (0..1) that it is the beat, among the candidates.
        score: Its score (log-odds up to a constant shared by the candidates).
        made_from: How it was made (``"velocity peak 1"``, ``"x3/4 of speed peak 2"``).
        evidence: Each of :data:`dancebench.meter.evidence.FEATURES` -> value.
    """

    bpm: float
    probability: float
    score: float
    made_from: str
    evidence: dict


@dataclass(frozen=True)
class BeatLevel:
    """The chosen tempo and the candidates it was chosen from (most probable first)."""

    bpm: float
    confidence: float
    candidates: tuple[Candidate, ...]
    periodicity: float  #: the summed speed's autocorrelation one chosen beat apart (0..1)


def log_prior(bpm) -> np.ndarray:
    """The log prior over dance tempi (module docstring): 0 over :data:`PRIOR_SPAN_BPM`."""
    octaves = np.log2(np.asarray(bpm, dtype=float))
    low, high = np.log2(PRIOR_SPAN_BPM)
    outside = np.maximum(low - octaves, 0.0) + np.maximum(octaves - high, 0.0)
    return -0.5 * (outside / PRIOR_OCTAVES) ** 2


def probabilities(matrix: np.ndarray, bpm: np.ndarray, weights,
                  none: float = NONE_SCORE) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Scores and probabilities of candidates with evidence ``matrix`` (candidates,
    features) at tempi ``bpm`` [beats/min] under ``weights`` (features,): the softmax over
    the candidates and "none of them" (score ``none``); the probabilities sum to less than 1
    by the probability that the motion has no beat among them."""
    scores = matrix @ np.asarray(weights, dtype=float) + log_prior(bpm)
    top = max(float(scores.max()), none)
    p = np.exp(scores - top)
    return scores, p / (p.sum() + np.exp(none - top))


def candidate_evidence(positions, fps, feet=None, body_height_m=None,
                       bpm_range=(40.0, 240.0)):  # fmt: skip
    """(bpm (candidates,), made_from, evidence (candidates, features), signals, spectra) of a
    motion (:func:`dancebench.meter.evidence.signals`'s arguments).

    Raises:
        MeterError: no candidate in ``bpm_range`` (a clip too short for it, or no rhythm).
    """
    s = signals(positions, fps)
    sp = spectra(s)
    # Candidates are made and measured over a wide band, the same for every range and, in
    # frames, for every frame rate (so a clip played faster gets the same candidates and the
    # same relative evidence); only then is the range applied.
    longest = 2.0 / s.frames  # [cycles/frame] a beat fits twice in the clip
    low = max(ANALYSIS_BPM[0] / 60.0 / fps, longest)
    high = min(ANALYSIS_BPM[1] / 60.0 / fps, 0.5)
    made = candidates(s, sp, low, high) if low < high else []
    s = with_events(s, strongest(sp, low, high), feet, body_height_m)
    freqs = np.array([f for f, _ in made])
    bpm = freqs * 60.0 * fps
    inside = (bpm >= bpm_range[0]) & (bpm <= bpm_range[1])
    if not inside.any():
        raise MeterError(f"the movement shows no tempo in {bpm_range[0]:g}-{bpm_range[1]:g} "
                         "bpm (too short or too still to estimate one); give the meter: "
                         "--bpm BPM, --beats FILE or --audio FILE")  # fmt: skip
    matrix = evidence(s, sp, freqs)[inside]
    return bpm[inside], [m for (_, m), keep in zip(made, inside, strict=True) if keep], matrix, \
        s, sp  # fmt: skip


def choose_beat_level(positions, fps, feet=None, body_height_m=None,
                      bpm_range=(40.0, 240.0), weights=None,
                      none: float = NONE_SCORE) -> BeatLevel:  # fmt: skip
    """The beat level of a motion (module docstring).

    Args:
        positions: Body-frame points (frames, points, 3) [m]
            (:func:`dancebench.meter.tempo.movement_points`).
        fps: Frame rate [1/s].
        feet: Body-model labels in the world (for the steps and the waist), or None.
        body_height_m: The dancer's height [m] (scales the step detector).
        bpm_range: Admissible tempi [beats/min].
        weights: The evidence's weights in :data:`FEATURES` order (default :data:`WEIGHTS`,
            or :data:`WEIGHTS_WITHOUT_FEET` without ``feet``), and ``none`` the score of
            no beat (used with ``weights``).
    """
    bpm, made, matrix, s, sp = candidate_evidence(positions, fps, feet, body_height_m, bpm_range)
    if weights is None:
        table = WEIGHTS if feet is not None else WEIGHTS_WITHOUT_FEET
        weights = [table[k] for k in FEATURES]
        none = NONE_SCORE if feet is not None else NONE_SCORE_WITHOUT_FEET
    scores, p = probabilities(matrix, bpm, weights, none)
    order = np.argsort(-p, kind="stable")
    found = tuple(Candidate(float(bpm[k]), float(p[k]), float(scores[k]), made[k],
                            {name: float(v) for name, v in zip(FEATURES, matrix[k],
                                                                 strict=True)})
                  for k in order)  # fmt: skip
    best = found[0]
    lag = 60.0 / best.bpm * fps
    periodicity = float(np.interp(lag, np.arange(s.frames), sp.speed_acf)) if lag < s.frames - 1 \
        else 0.0  # fmt: skip
    return BeatLevel(best.bpm, best.probability, found, float(np.clip(periodicity, 0.0, 1.0)))


def periodicity(positions, fps, bpm) -> np.ndarray:
    """The motion's periodicity at tempi ``bpm`` [beats/min]: the power of the body-frame
    velocities (:func:`dancebench.meter.evidence.spectra`) there, relative to its largest
    value over ``bpm`` (0..1): the line the report's meter panel draws."""
    s = signals(positions, fps)
    sp = spectra(s)
    power = np.interp(np.asarray(bpm, dtype=float) / 60.0 / fps, sp.freqs, sp.velocity_power)
    return power / power.max() if power.max() > 0 else power


def relation(bpm: float, chosen: float) -> str:
    """``bpm`` as a simple fraction of ``chosen`` ("1", "1/2", "3/4", "2", ...; "other")."""
    from fractions import Fraction

    ratio = bpm / chosen
    simple = Fraction(ratio).limit_denominator(4)
    return str(simple) if abs(float(simple) / ratio - 1) <= RIGHT_WITHIN else "other"


__all__ = ["ANALYSIS_BPM", "NONE_SCORE", "NONE_SCORE_WITHOUT_FEET", "PRIOR_OCTAVES",
           "PRIOR_SPAN_BPM", "RIGHT_WITHIN", "WEIGHTS", "WEIGHTS_WITHOUT_FEET", "BeatLevel",
           "Candidate", "candidate_evidence", "choose_beat_level", "log_prior", "periodicity",
           "probabilities", "relation"]
