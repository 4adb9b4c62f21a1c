"""The Python API: load a clip, make the dance, play it in the engines, read the metrics,
write the report. The same pipeline as ``dancebench run``, with the same numbers.

    import dancebench

    dance = dancebench.make_dance("cmu_05_03_modern_dance_cc", dance="paper")
    result = dancebench.play(dance, backends=["mujoco"], modes=["kinematic"])
    result.metrics["backends"]["mujoco"]["kinematic"]["pose"]["eq16_mean_mm"]["total"]
    dancebench.write_report(result, "results/api-example")

Every error is a :class:`dancebench.DanceBenchError` (a subclass per kind: a clip that is not
there, a malformed file, a bad meter option, a missing engine), with the one-line message the
command line prints.
"""

from __future__ import annotations

from pathlib import Path
from typing import cast

from dancebench.common.errors import DanceBenchError


def load_clip(clip, *, fps: float | None = None, rig: str | None = None):
    """The motion of a BVH clip (:class:`dancebench.mocap.load.Motion`: metres, z-up):
    ``clip`` a path or a bundled clip's name (``dancebench.data.clips()``); ``fps`` overrides
    the file's rate [1/s]; ``rig`` a bundled rig map, ``"auto"`` or a map file."""
    from dancebench.data import clip_path
    from dancebench.mocap.load import load_motion

    return load_motion(clip_path(clip), fps=fps, trim_frames="auto", rig=rig)


def make_dance(clip, *, dance: str = "refined", seed: int = 0, variability: float = 1.0,
               bpm: float | None = None, offset_s: float | None = None, beats=None,
               audio=None, bpm_range: tuple[float, float] | None = None, meter_from=None,
               beats_per_bar: int = 2, retarget: str = "analytic", fps: float | None = None,
               rig: str | None = None):  # fmt: skip
    """The dance of ``clip`` (a path or a bundled clip's name), as ``dancebench run``
    makes it: a :class:`dancebench.run.pipeline.Dance` (``meter``, ``keyposes``, ``table``
    (Table 1), ``trajectory`` (``times`` [s], ``angles``: joint -> (T,) [rad])). The options
    are ``run``'s (``--dance``, ``--seed``, ``--bpm``/``--offset``, ``--beats``, ``--audio``,
    ``--bpm-range``, ``--meter-from``, ...); by default the meter is estimated from the
    motion."""
    from dancebench.data import clip_path
    from dancebench.run.pipeline import DanceInputs, MeterOptions, prepare_dance

    def text(value):
        return None if value is None else str(value)

    partner = None if meter_from is None else clip_path(meter_from)
    # a list is taken too
    bpm_pair = None if bpm_range is None else cast("tuple[float, float]", tuple(bpm_range))
    meter = MeterOptions(beats=text(beats), bpm=bpm, offset_s=offset_s,
                         beats_per_bar=beats_per_bar, audio=text(audio),
                         bpm_range=bpm_pair,
                         meter_from=text(partner))  # fmt: skip
    inputs = DanceInputs(mocap=clip_path(clip), fps=fps, meter=meter, seed=seed,
                         variability=variability, retarget=retarget, rig=rig,
                         dance=dance)  # fmt: skip
    return prepare_dance(inputs)


def play(dance, backends=None, modes=("kinematic", "dynamic"), *, jobs: int = 1):
    """``dance`` (:func:`make_dance`'s) played in ``backends`` (default: every available
    one) in ``modes``, measured: a :class:`dancebench.run.benchmark.RunResult` whose
    ``metrics`` is the metrics.json document (README: every field) and ``series`` the time
    series."""
    from dancebench import backends as registry
    from dancebench.run.benchmark import run_benchmark
    from dancebench.run.inputs import backend_names

    if not hasattr(dance, "inputs") or not hasattr(dance, "trajectory"):
        raise DanceBenchError(f"play: expected the dance make_dance() returns, got "
                              f"{type(dance).__name__}")  # fmt: skip
    names = ([n for n, reason in registry.available().items() if reason is None]
             if backends is None else backend_names(",".join(backends)))  # fmt: skip
    unknown = [m for m in modes if m not in ("kinematic", "dynamic")]
    if unknown or not modes:
        raise DanceBenchError(f"play: modes must be kinematic and/or dynamic, got {list(modes)}")
    return run_benchmark(dance.inputs, names, list(modes), jobs=jobs, dance=dance)


def write_report(result, out, *, overwrite: bool = False) -> Path:
    """``result`` (:func:`play`'s) as a results folder at ``out``: report.md, report.html,
    metrics.json, series.npz and the rest, written atomically (an earlier dancebench result
    there is replaced only with ``overwrite``). Returns the folder."""
    from dancebench.report.results_folder import write_results

    if not hasattr(result, "metrics") or not hasattr(result, "series"):
        raise DanceBenchError(f"write_report: expected the result play() returns, got "
                              f"{type(result).__name__}")  # fmt: skip
    return write_results(result, out, overwrite=overwrite)


__all__ = ["load_clip", "make_dance", "play", "write_report"]
