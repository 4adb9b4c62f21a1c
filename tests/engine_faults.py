"""Real engines with an injected fault, for the tests of what a run does when one breaks."""

from __future__ import annotations

from dancebench.backends.mujoco_ import MuJoCoBackend


class CrashingMuJoCo(MuJoCoBackend):
    """A real MuJoCo backend whose engine fails 0.9 s into the dynamic run."""

    name = "crashing"

    def _step(self, n):
        if self.time > 0.9:
            raise RuntimeError("simulated engine crash")
        super()._step(n)
