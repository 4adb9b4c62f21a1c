"""A round-off probe: the inputs of a dance perturbed at the scale of another CPU's round-off.

Another processor (another OpenBLAS kernel, numpy's SIMD or SVML paths, another thread
count) computes the same dance with different last bits. A :class:`RoundOff` makes such a
difference on purpose, where it enters the pipeline: the motion-capture positions, the
beat grid and the key-pose targets, each moved by ``size`` times a standard normal draw
(metres for positions, seconds for beat times, a relative change for the tempo). Whatever
the pipeline's discrete decisions amplify from it is what a run on another machine can
differ by; ``dancebench baseline --spread N`` measures that range and ``dancebench check``
allows it (:mod:`dancebench.golden.spread`).

The draws are seeded (``seed`` and the stage), so a probe is reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

#: [m, s, relative] the default perturbation: some hundred ulps of a position in metres, far
#: below anything a measurement could resolve, far above the last bit.
SIZE = 1e-12

_STAGES = {"positions": 1, "meter": 2, "keyposes": 3}


@dataclass(frozen=True)
class RoundOff:
    """A seeded perturbation of ``size`` (see the module docstring)."""

    seed: int
    size: float = SIZE

    def _noise(self, stage: str, shape) -> np.ndarray:
        rng = np.random.default_rng([self.seed, _STAGES[stage]])
        return self.size * rng.standard_normal(shape)

    def motion(self, motion):
        """``motion`` (a :class:`dancebench.mocap.load.Motion`) with its node positions [m]
        perturbed."""
        positions = np.asarray(motion.positions, dtype=float)
        return replace(motion, positions=positions + self._noise("positions", positions.shape))

    def meter(self, meter):
        """``meter`` (a :class:`dancebench.meter.beats.Meter`) with its beat times [s] and
        downbeat offset perturbed, and its tempo by a relative ``size``. The perturbation is
        far below any beat interval, so the beats stay in order."""
        beats = np.asarray(meter.beat_times, dtype=float)
        noise = self._noise("meter", beats.size + 2)
        return replace(meter, beat_times=beats + noise[:-2], offset_s=meter.offset_s + noise[-2],
                       bpm=meter.bpm * (1.0 + noise[-1]))  # fmt: skip

    def keyposes(self, keyposes):
        """``keyposes`` (:class:`dancebench.keyposes.synthesis.KeyPoses`) with every target
        point [m] perturbed."""
        labels = sorted(keyposes.points)
        shape = (len(labels), *np.shape(keyposes.points[labels[0]]))
        noise = self._noise("keyposes", shape)
        points = {k: np.asarray(keyposes.points[k], dtype=float) + noise[i]
                  for i, k in enumerate(labels)}  # fmt: skip
        return replace(keyposes, points={k: points[k] for k in keyposes.points})


__all__ = ["SIZE", "RoundOff"]
