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


class FlailingMuJoCo(MuJoCoBackend):
    """A real MuJoCo backend whose joints "diverge" once its torso is lower than ``below``
    [m] (NAO on the floor): what MuJoCo and DART did with a fallen NAO on a clip outside the
    bundle (an elbow at 296 rad/s, issue 27)."""

    name = "flailing"
    below = 0.2

    def _step(self, n):
        from dancebench.common.errors import SimulationDiverged

        super()._step(n)
        height = float(self._state().base_position[2])
        if self.time > 0.05 and height < self.below:
            raise SimulationDiverged(f"{self.name}: LElbowRoll at 296 rad/s, or the base at "
                                     f"296 (> 200) at t={self.time:.3f} s")  # fmt: skip


class FaultyMuJoCo(MuJoCoBackend):
    """A real MuJoCo backend that fails 100 poses into the kinematic run and at its first
    dynamic step (before any frame is recorded)."""

    name = "faulty"

    def __init__(self, **options) -> None:
        self._poses = 0
        super().__init__(**options)

    def _set_joint_positions(self, q) -> None:
        from dancebench.common.errors import EngineError

        self._poses += 1
        if self._poses > 100:
            raise EngineError(f"{self.name}: simulated failure at pose {self._poses}")
        super()._set_joint_positions(q)

    def _step(self, n):
        raise RuntimeError("simulated crash at the first step")


class UnloadableMuJoCo(MuJoCoBackend):
    """A MuJoCo backend whose engine cannot even load its model."""

    name = "unloadable"

    def __init__(self, **options) -> None:
        raise RuntimeError("simulated model that does not load")


class InlinePool:
    """The sweep's executor interface, running each task in this process (so that a
    monkeypatched backend reaches the cases; the real pools spawn fresh interpreters)."""

    name = "inline"

    def __init__(self, *args) -> None:
        pass

    def describe(self) -> str:
        return "this process"

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        pass

    def map_unordered(self, function, tasks):
        for index, args in enumerate(tasks):
            yield index, function(*args), None
