"""Fitting the beat level's weights on synthetic dances of known tempo, and checking them.

Two corpora of :func:`dancebench.meter.synthetic.synthetic_dance` (every style, and
movement without a beat, whose right answer is "none of the candidates"):

- **calibration** (:data:`CALIBRATION`): 60, 68, ..., 180 bpm, seeds 0 and 1;
- **held out** (:data:`HELD_OUT`): 64, 72, ..., 176 bpm, seeds 2 and 3: other tempi, other
  dancers, never seen by the fit.

Each dance draws its conditions from its own seed: sensor noise 1-6 mm, a tempo that wanders
by 0-4 %, a dancer's timing of 0-60 ms, 12-30 s, captured at 60-150 fps.

The fit maximises the likelihood that the right candidate (within 4 %) is chosen, under the
conditional logit of :mod:`dancebench.meter.beat_level` with its prior fixed, plus a small
L2 penalty (:data:`L2`) so that the weights stay moderate where the corpus separates the
candidates perfectly. Run ``python -m dancebench.meter.calibration`` to refit: it prints the
weights to paste into :data:`dancebench.meter.beat_level.WEIGHTS` and the held-out figures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dancebench.meter.beat_level import RIGHT_WITHIN, candidate_evidence, probabilities
from dancebench.meter.evidence import FEATURES, MOTION_ONLY
from dancebench.meter.synthetic import FREE, STYLES, synthetic_dance

CALIBRATION = {"tempi": tuple(range(60, 181, 8)), "seeds": (0, 1)}
HELD_OUT = {"tempi": tuple(range(64, 181, 8)), "seeds": (2, 3)}
#: the weights' L2 penalty, in units of the log-likelihood
L2 = 0.03


@dataclass(frozen=True)
class Example:
    """One corpus dance's candidates: tempi [beats/min] (candidates,), evidence
    (candidates, features), which are right (candidates,) bool, and what the dance was."""

    style: str
    bpm: float
    candidate_bpm: np.ndarray
    matrix: np.ndarray
    right: np.ndarray


def conditions(style: str, bpm: float, seed: int) -> dict:
    """The conditions one corpus dance is made under (module docstring), from its seed."""
    rng = np.random.default_rng([seed, (*STYLES, FREE).index(style), int(round(bpm * 10))])
    return {"noise_m": float(rng.choice([0.001, 0.003, 0.006])),
            "drift": float(rng.choice([0.0, 0.02, 0.04])),
            "timing_s": float(rng.choice([0.0, 0.02, 0.04, 0.06])),
            "duration_s": float(rng.choice([12.0, 20.0, 30.0])),
            "fps": float(rng.choice([60.0, 100.0, 120.0, 150.0]))}  # fmt: skip


def example(style: str, bpm: float, seed: int, feet: bool = True) -> Example:
    """The candidates and evidence of one corpus dance, as the motion meter sees them (with
    ``feet`` False, as it sees points without labels: no steps, no waist)."""
    from dancebench.meter.tempo import movement_points

    dance = synthetic_dance(style, float(bpm), seed=seed, **conditions(style, bpm, seed))
    tempi, _, matrix, _, _ = candidate_evidence(movement_points(dance.points), dance.fps,
                                                dance.points if feet else None, 1.70)  # fmt: skip
    right = np.abs(tempi / bpm - 1.0) <= RIGHT_WITHIN
    if style == FREE:  # no candidate is the beat of a motion without one
        right[:] = False
    return Example(style, float(bpm), tempi, matrix, right)


def examples(tempi, seeds, styles=(*STYLES, FREE), feet: bool = True) -> list[Example]:
    return [example(style, bpm, seed, feet) for style in styles for bpm in tempi
            for seed in seeds]  # fmt: skip


def negative_log_likelihood(weights, none: float, data: list[Example], l2: float = L2) -> float:
    """Minus the log-likelihood of the right answers (a right candidate, or none for a
    motion without a beat), plus the weights' L2 penalty."""
    total = 0.0
    for e in data:
        _, p = probabilities(e.matrix, e.candidate_bpm, weights, none)
        if e.style == FREE:
            total -= float(np.log(max(1.0 - p.sum(), 1e-300)))
        elif e.right.any():
            total -= float(np.log(max(p[e.right].sum(), 1e-300)))
    return total + l2 * float(np.dot(weights, weights))


def fit(data: list[Example], l2: float = L2, features=FEATURES) -> tuple[np.ndarray, float]:
    """(weights (features,), none score) maximising the corpus likelihood (module
    docstring); the features not in ``features`` keep weight 0."""
    from scipy.optimize import minimize

    used = np.array([name in features for name in FEATURES])

    def objective(x):
        full = np.zeros(len(FEATURES))
        full[used] = x[:-1]
        return negative_log_likelihood(full, float(x[-1]), data, l2)

    result = minimize(objective, np.zeros(int(used.sum()) + 1), method="L-BFGS-B",
                      options={"maxiter": 3000, "gtol": 1e-8})  # fmt: skip
    weights = np.zeros(len(FEATURES))
    weights[used] = result.x[:-1]
    return weights, float(result.x[-1])


@dataclass(frozen=True)
class Outcome:
    """The chosen tempo of each example [beats/min], whether it was right (never, for a
    motion without a beat), its confidence (the chosen candidate's probability), and whether
    the motion had a beat."""

    chosen: np.ndarray
    right: np.ndarray
    confidence: np.ndarray
    has_beat: np.ndarray

    @property
    def accuracy(self) -> float:
        """Share of the dances with a beat whose tempo was right."""
        return float(self.right[self.has_beat].mean())

    def right_share(self, at_least: float = 0.0) -> float:
        """Share of the examples (with a beat or not) with confidence >= ``at_least`` that
        are right (NaN if none)."""
        keep = self.confidence >= at_least
        return float(self.right[keep].mean()) if keep.any() else float("nan")


def outcome(data: list[Example], weights, none: float) -> Outcome:
    chosen, right, confidence = [], [], []
    for e in data:
        _, p = probabilities(e.matrix, e.candidate_bpm, weights, none)
        k = int(np.argmax(p))
        chosen.append(e.candidate_bpm[k])
        right.append(bool(e.right[k]))
        confidence.append(float(p[k]))
    return Outcome(np.array(chosen), np.array(right), np.array(confidence),
                   np.array([e.style != FREE for e in data]))  # fmt: skip


def corpora(feet: bool = True) -> tuple[list[Example], list[Example]]:
    """(calibration, held out) examples, made in two processes."""
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(2) as pool:
        styles = (*STYLES, FREE)
        calibration = pool.submit(examples, CALIBRATION["tempi"], CALIBRATION["seeds"],
                                  styles, feet)  # fmt: skip
        held_out = pool.submit(examples, HELD_OUT["tempi"], HELD_OUT["seeds"], styles, feet)
        return calibration.result(), held_out.result()


def summary(name: str, o: Outcome) -> str:
    free = ~o.has_beat
    return (f"{name}: {o.accuracy:.1%} right of {int(o.has_beat.sum())} dances with a beat; "
            f"confidence >= 0.5 on {(o.confidence >= 0.5).mean():.0%} of all, right "
            f"{o.right_share(0.5):.1%}; < 0.3 on {(o.confidence[o.has_beat] < 0.3).mean():.0%}"
            f" with a beat, {(o.confidence[free] < 0.3).mean():.0%} without")


def main() -> None:
    for feet, suffix in ((True, ""), (False, "_WITHOUT_FEET")):
        calibration, held_out = corpora(feet)
        weights, none = fit(calibration, features=FEATURES if feet else MOTION_ONLY)
        print(f"WEIGHTS{suffix} = dict(zip(FEATURES, (")
        print("    " + " ".join(f"{w:.4f}," for w in weights))
        print("), strict=True))")
        print(f"NONE_SCORE{suffix} = {none:.4f}")
        print(summary("  calibration", outcome(calibration, weights, none)))
        print(summary("  held out", outcome(held_out, weights, none)))


if __name__ == "__main__":
    main()
