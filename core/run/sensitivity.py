"""Engine-settings sensitivity: one dance, dynamic mode, every engine under several settings.

Each engine plays the dance under its protocol settings (1 ms), at time steps of 0.5 and 2 ms,
and with each of its documented alternative contact settings
(:data:`dancebench.backends.fairness.ALTERNATIVES`, given to the backend as options of
``dancebench.backends.make``). For every measure the result says each engine's spread over
its settings, and whether a difference between two engines *persists*: every setting of one
engine gives a value beyond every setting of the other (by more than the measure's noise
floor), so no setting studied here explains it away. Otherwise the difference is within what
the settings alone move, i.e. configuration, not a physics disagreement we can claim.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import combinations

from dancebench.common.progress import Progress
from dancebench.measures.agreement import flatten
from dancebench.run.benchmark import inputs_record, trajectory_array
from dancebench.run.pipeline import DanceInputs, prepare_dance
from dancebench.run.provenance import versions

TIMESTEPS = (0.5e-3, 1e-3, 2e-3)  # [s]
#: the measures tabulated (flattened names of dancebench.measures.recording.measures)
MEASURES = (
    "balance.fell",
    "balance.fall_time_s",
    "balance.foot_slip_max_mm.left",
    "balance.foot_slip_max_mm.right",
    "balance.com_margin_min_mm",
    "balance.cop_margin_min_mm",
    "balance.torso_tilt_max_rad",
    "balance.double_support_fraction",
    "pose.eq16_mean_mm.total",
    "pose.joint_position_error_mean_mm",
    "limits_reached.velocity_frames",
    "limits_reached.velocity_worst_rad_s",
    "self_collisions.fraction",
)
#: differences smaller than this are noise, whatever the settings say (by unit suffix)
_FLOOR = {"_mm": 1.0, "_s": 0.02, "_rad": 0.01, "_rad_s": 0.1, "_frames": 3, "_fraction": 0.01}


def settings_cases(engine: str, robot: str = "nao") -> list[tuple[str, float, dict]]:
    """``(setting name, time step [s], backend options)`` of every case one engine plays
    with ``robot`` (its registry name)."""
    from dancebench.backends.fairness import DEFAULT_TIMESTEP, alternatives
    from dancebench.robots.registry import robot as robot_model

    cases: list[tuple[str, float, dict]] = [("protocol", DEFAULT_TIMESTEP, {})]
    cases += [(f"dt_{1e3 * dt:g}ms", dt, {}) for dt in TIMESTEPS if dt != DEFAULT_TIMESTEP]
    cases += [(name, DEFAULT_TIMESTEP, dict(options))
              for name, options in alternatives(engine, robot_model(robot)).items()]  # fmt: skip
    return cases


def play_case(engine: str, timestep: float, options: dict, times, q, robot: str = "nao") -> dict:
    """One dynamic replay of ``robot`` (its registry name): ``{"status", "reason",
    "settings", "measures": {name: value}}``."""
    from dancebench import backends
    from dancebench.backends.replay import play
    from dancebench.measures.recording import measures
    from dancebench.robots.registry import robot as robot_model

    try:
        backend = backends.make(engine, timestep=timestep, robot=robot_model(robot), **options)
    except Exception as error:  # a setting the engine refuses is a finding, not a crash
        return {"status": "failed", "reason": f"{type(error).__name__}: {error}",
                "settings": None, "measures": {}}  # fmt: skip
    with backend:
        recording = play(backend, times, q, "dynamic")
        flat = flatten(measures(recording))
    return {
        "status": "ok" if recording.error is None else "failed",
        "reason": recording.error,
        "settings": recording.settings,
        "measures": {name: flat.get(name) for name in MEASURES},
    }


def _job(args):
    return play_case(*args)


def run_sensitivity(
    inputs: DanceInputs,
    engines: Sequence[str],
    *,
    progress: Progress | None = None,
    jobs: int = 1,
) -> dict:
    """The sensitivity document (JSON-ready): inputs, every case's measures, per measure
    and engine the spread over settings, and which cross-engine differences persist."""
    progress = progress or Progress(quiet=True)
    progress.step("pipeline: mocap, meter, TGA, key-poses, trajectory")
    dance = prepare_dance(inputs, with_table=False)
    times, q = trajectory_array(dance)
    tasks = [(engine, name, dt, options) for engine in engines
             for name, dt, options in settings_cases(engine, inputs.robot)]  # fmt: skip
    progress.step(f"{len(tasks)} dynamic replays of {times[-1]:.1f} s, {jobs} at a time")
    arguments = [(engine, dt, options, times, q, inputs.robot) for engine, _, dt, options in tasks]
    if jobs > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("fork")) as pool:
            played = list(pool.map(_job, arguments))
    else:
        played = []
        for k, args in enumerate(arguments):
            progress.update(k, len(arguments))
            played.append(_job(args))
    cases: dict[str, dict] = {}
    for (engine, name, dt, options), result in zip(tasks, played, strict=True):
        cases.setdefault(engine, {})[name] = {"timestep_s": dt, "options": options, **result}
    return {
        "inputs": inputs_record(inputs, engines, ("dynamic",)),
        "versions": versions(),
        "cases": cases,
        "spread": spreads(cases),
        "persisting": persisting_differences(cases),
    }


def _floor(measure: str) -> float:
    """The noise floor of ``measure``, by the unit of its innermost named part
    ("balance.foot_slip_max_mm.left" is in mm)."""
    for part in reversed(measure.split(".")):
        for suffix in sorted(_FLOOR, key=len, reverse=True):
            if part.endswith(suffix):
                return _FLOOR[suffix]
    return 0.0


def _values(cases_of_engine: dict, measure: str) -> list:
    return [c["measures"].get(measure) for c in cases_of_engine.values()
            if c["status"] == "ok" and c["measures"].get(measure) is not None]  # fmt: skip


def spreads(cases: dict) -> dict:
    """``{measure: {engine: {"min", "max", "spread"}}}`` over each engine's settings (for a
    flag: the fraction of settings where it is true)."""
    out: dict = {}
    for measure in MEASURES:
        for engine, of_engine in cases.items():
            values = _values(of_engine, measure)
            if not values:
                continue
            if isinstance(values[0], bool):
                entry = {"true_fraction": round(sum(values) / len(values), 6)}
            else:
                low, high = float(min(values)), float(max(values))
                entry = {"min": low, "max": high, "spread": round(high - low, 9)}
            out.setdefault(measure, {})[engine] = entry
    return out


def persisting_differences(cases: dict) -> list[dict]:
    """Differences between two engines that no setting removes: every value of one beyond
    every value of the other by more than the noise floor (a flag: different under every
    setting). One entry per (measure, engine pair)."""
    out = []
    for measure in MEASURES:
        for a, b in combinations(sorted(cases), 2):
            va, vb = _values(cases[a], measure), _values(cases[b], measure)
            if not va or not vb:
                continue
            if isinstance(va[0], bool):
                if len(set(va)) == 1 and len(set(vb)) == 1 and va[0] != vb[0]:
                    out.append({"measure": measure, "engines": [a, b], "gap": None})
                continue
            floor = _floor(measure)
            gap = max(min(va) - max(vb), min(vb) - max(va))
            if gap > floor and math.isfinite(gap):
                higher = a if min(va) > max(vb) else b
                out.append({"measure": measure, "engines": [a, b], "higher": higher,
                            "gap": round(gap, 9)})  # fmt: skip
    return out


__all__ = ["MEASURES", "TIMESTEPS", "persisting_differences", "play_case", "run_sensitivity",
           "settings_cases", "spreads"]  # fmt: skip
