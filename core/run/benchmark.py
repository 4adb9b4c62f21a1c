"""The main job: one dance through every requested backend and mode, measured.

:func:`run_benchmark` returns plain data (the ``metrics.json`` document, with the run-to-run
varying numbers kept in its ``timings`` block) and the time series the report plots; writing
them is :mod:`dancebench.report.results_folder`' job. A backend that is missing, raises or diverges
is recorded with its status and reason; the other backends' results are complete regardless.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from dancebench.common.progress import Progress
from dancebench.common.roundoff import RoundOff
from dancebench.measures.agreement import compare
from dancebench.measures.recording import measures, timing
from dancebench.retarget.kinematic_balance import kinematic_balance
from dancebench.robots.nao import JOINT_NAMES
from dancebench.run.choices import MODE_CHOICES, MODES  # noqa: F401  (MODE_CHOICES: re-exported)
from dancebench.run.outcome import stopped_after_fall
from dancebench.run.pipeline import DanceInputs, meter_record, prepare_dance
from dancebench.run.provenance import file_record, versions
from dancebench.run.warnings import dance_warnings

SCHEMA_VERSION = 1


@dataclass(frozen=True)
class RunResult:
    metrics: dict  #: the metrics.json document
    series: dict  #: name -> array, for the report's plots (series.npz)
    dance: object  #: dancebench.run.pipeline.Dance


#: tempi [beats/min] at which the report's meter panel draws the motion's periodicity
PANEL_BPM = np.geomspace(30.0, 300.0, 400)
PANEL_FPS = 60.0  #: [1/s] the summed speed is stored for the panel at no more than this rate


def meter_series(motion) -> dict:
    """The report's meter panel data: ``meter.times`` [s] and ``meter.speed`` [m/s] (the
    body-frame summed speed the beats are placed by), ``meter.bpm`` and
    ``meter.periodicity`` (:func:`dancebench.meter.beat_level.periodicity`, 0..1)."""
    from dancebench.meter.beat_level import periodicity
    from dancebench.meter.tempo import movement_points, summed_speed

    positions = movement_points(motion)
    every = max(1, int(round(motion.fps / PANEL_FPS)))
    return {"meter.times": np.asarray(motion.times, dtype=float)[::every],
            "meter.speed": summed_speed(positions, motion.fps)[::every],
            "meter.bpm": PANEL_BPM,
            "meter.periodicity": periodicity(positions, motion.fps, PANEL_BPM)}  # fmt: skip


def inputs_record(inputs: DanceInputs, backend_names, modes, describe_file=file_record) -> dict:
    """What decides a run's numbers, as JSON data: the files (``describe_file`` of each), every
    option of ``inputs``, the backends and the modes."""
    from dataclasses import fields

    record = {
        "mocap": describe_file(inputs.mocap),
        "beats": describe_file(inputs.meter.beats),
        "audio": describe_file(inputs.meter.audio),
        "audio_offset_s": inputs.meter.audio_offset_s,
        "fps": inputs.fps,
        "bpm": inputs.meter.bpm,
        "offset_s": inputs.meter.offset_s,
        "beats_per_bar": inputs.meter.beats_per_bar,
        "bpm_range": None if inputs.meter.bpm_range is None else list(inputs.meter.bpm_range),
        "meter_from": describe_file(inputs.meter.meter_from),
    }
    # Every other option, so one added to DanceInputs is recorded (and keys sweep cases).
    record.update({f.name: getattr(inputs, f.name) for f in fields(inputs)
                   if f.name not in ("mocap", "fps", "meter")})  # fmt: skip
    if isinstance(inputs.rig, str) and inputs.rig.endswith(".toml"):  # a user's own map file
        record["rig"] = describe_file(inputs.rig)
    record.update(backends=list(backend_names), modes=list(modes))
    return record


def skeleton_record(motion) -> dict:
    """How the clip's skeleton was read (the ``motion`` block's rig fields; see ``dancebench
    rig``)."""
    rig = motion.rig
    height = motion.body_height_m
    return {
        "rig": None if rig is None else rig.name,
        "rig_confidence": None if rig is None else round(float(rig.confidence), 6),
        "unit": motion.unit,
        "up_axis": motion.up_axis,
        "root_translation": motion.root_translation,
        "body_height_m": None if height is None else round(float(height), 6),
    }


def trajectory_array(dance) -> tuple[np.ndarray, np.ndarray]:
    """The dance's (times (T,) [s], angles (T, n) [rad]) in its robot's joint order (NAO's
    JOINT_NAMES)."""
    angles = dance.trajectory.angles
    names = JOINT_NAMES if dance.humanoid is None else dance.model.joint_names
    return dance.trajectory.times, np.stack([angles[name] for name in names], axis=1)


def keypose_series(dance) -> dict[str, np.ndarray]:
    """The key-poses for the report's stick figures, each (n_poses, 3) [m]:
    ``keyposes.human.<LABEL>`` (adapted to NAO, body frame, CHIP at the origin) and
    ``keyposes.nao.<LABEL>`` (NAO's forward kinematics in the clamped key-pose angles the
    trajectory dances, torso frame; another robot's: ``keyposes.robot.<LABEL>``, its root
    frame); ``keyposes.times`` [s] and ``keyposes.classes`` (0-based key-pose index): when
    the trajectory reaches each key-pose."""
    from dancebench.retarget.trajectory import keypose_schedule
    from dancebench.robots.nao.labels import robot_points

    out = {f"keyposes.human.{k}": v for k, v in dance.keyposes.points.items()}
    # when each key-pose is reached (the report's timeline ticks), within the dance
    times, classes, _ = keypose_schedule(dance.meter, float(dance.trajectory.times[-1]))
    inside = (times >= 0) & (times <= dance.trajectory.times[-1] + 1e-9)
    out["keyposes.times"], out["keyposes.classes"] = times[inside], classes[inside]
    if dance.humanoid is not None:
        from dancebench.robots.labels import robot_points as model_points

        points = model_points(dance.model, dance.trajectory.keypose_angles)
        out.update({f"keyposes.robot.{k}": v for k, v in points.items()})
        return out
    nao = robot_points(dance.trajectory.keypose_angles)
    out.update({f"keyposes.nao.{k}": v for k, v in nao.items()})
    return out


def refinement_seconds(dance) -> float | None:
    """Wall time [s] of the dance's refinement (stepping, standing or the paper's post-steps;
    None for the paper's dance as printed)."""
    stepping = getattr(dance, "stepping", None)
    if stepping is not None:
        return round(float(stepping.seconds), 6)
    if dance.humanoid is not None:
        return round(float(dance.humanoid.seconds), 6)
    parts = [getattr(r, "seconds", None) for r in (dance.refinement, dance.balance,
                                                  dance.collision_repair) if r is not None]
    known = [p for p in parts if p is not None]
    return round(float(sum(known)), 6) if known else None


def plan_series(dance) -> dict[str, np.ndarray]:
    """A stepping dance's plan for the report's footprints and support timeline (empty for
    any other): ``steps.foot`` (K,) 0 left / 1 right, ``steps.lift_s``, ``steps.land_s``
    (K,) [s], ``steps.end`` and ``steps.wanted`` (K, 3) world (x, y, yaw) [m, m, rad] of the
    landed foot and of where the human's landing asked for it, ``steps.start`` (2, 3) the
    feet at the start, ``steps.support`` (T,) the planned support code per sample."""
    stepping = getattr(dance, "stepping", None)
    if stepping is None or stepping.dance is None:
        return {}
    made = stepping.dance
    plan = made.plan
    steps = plan.steps
    return {
        "steps.foot": np.array([0 if s.foot == "left" else 1 for s in steps], dtype=np.int64),
        "steps.lift_s": np.array([s.lift_s for s in steps]),
        "steps.land_s": np.array([s.land_s for s in steps]),
        "steps.end": np.array([s.end for s in steps]).reshape(-1, 3),
        "steps.wanted": np.array([s.wanted or s.end for s in steps]).reshape(-1, 3),
        "steps.start": np.array([plan.start["left"], plan.start["right"]]),
        "steps.support": plan.support_at(made.times).astype(np.int64),
    }


def _round(value, digits: int = 6):
    return None if value is None else round(float(value), digits)


def leg_record(dance) -> dict:
    """``legs_motion_ratio`` and ``single_support_kept`` of the played trajectory against the
    paper's clamped analytic trajectory of the same key-poses."""
    from dancebench.retarget.leg_motion import legs_motion_ratio, single_support_kept

    if dance.paper_trajectory is None:  # another robot: no analytic trajectory to compare
        return {"legs_motion_ratio": None, "single_support_kept": None}
    played, paper = dance.trajectory.angles, dance.paper_trajectory.angles
    return {"legs_motion_ratio": _round(legs_motion_ratio(played, paper)),
            "single_support_kept": _round(single_support_kept(played, paper))}  # fmt: skip


def steps_record(dance) -> dict | None:
    """metrics.json ``trajectory.steps`` (:meth:`dancebench.stepping.plan.StepPlan.record`) of a
    stepping dance; None for a dance that does not step."""
    stepping = getattr(dance, "stepping", None)
    if stepping is None or stepping.dance is None:
        return None
    return stepping.dance.plan.record()


def commanded_balance(dance, times, q) -> dict:
    """metrics.json ``kinematic_balance``: of a stepping dance on its floating base
    (:func:`dancebench.stepping.check.commanded_balance`), of any other with the torso upright
    over the lowest sole (:func:`dancebench.retarget.kinematic_balance.kinematic_balance`)."""
    if steps_record(dance) is not None:
        from dancebench.stepping.check import commanded_balance as stepping_balance

        return stepping_balance(times, q, dance.model)
    return kinematic_balance(times, q, dance.model)


def refinement_record(dance) -> dict | None:
    """What the refinement (``dance: refined``) or the expert post-steps (``paper`` with
    balance/repair) did and left: eq. 16 before/after (mean mm), the checked margins, and any
    self-collision left (pairs, depth, key-poses). None for the paper dance as printed."""
    def mean(scores):
        return {g: round(float(np.mean(v)), 3) for g, v in scores.items()}

    stepping = getattr(dance, "stepping", None)
    if dance.humanoid is not None and (stepping is None or stepping.dance is None):
        from dancebench.humanoid.dance import robot_refinement_record

        record = robot_refinement_record(dance.humanoid, dance.trajectory)
        if stepping is not None:  # it stood where no stepping dance passed its check
            record.update(fallbacks=list(stepping.fallbacks),
                          first_check_failures=stepping.first_failures())
        return record
    if stepping is not None and stepping.dance is not None:
        c = stepping.check
        # the key-poses the stepping dance starts from: NAO's eq. 16-optimal retargeting,
        # another robot's key-poses solved standing
        before = (dance.retargeting if dance.humanoid is None else dance.humanoid).eq16_mm
        return {
            "method": "stepping",
            "eq16_before_mm": mean(before),
            "eq16_after_mm": mean(dance.danced_mm),
            "feasible": c.ok,
            "fallbacks": list(stepping.fallbacks),
            "first_check_failures": stepping.first_failures(),
            "zmp_margin_min_mm": round(1e3 * c.zmp_margin_m, 3),
            "reference_margin_min_mm": round(1e3 * c.reference_margin_m, 3),
            "clearance_min_mm": round(1e3 * c.clearance_m, 3),
            "single_support_fraction": round(c.single_support_fraction, 6),
            "swing_tilt_max_rad": round(float(stepping.dance.swing_tilt.max()), 6),
            "collisions_left": {"pairs": list(c.pairs_left), "keyposes": [],
                                "depth_mm": round(1e3 * max(0.0, -c.clearance_m), 3)},
        }  # fmt: skip
    r = dance.refinement
    if r is not None:
        c = r.check
        return {
            "method": "refined" if stepping is None else "standing",
            **({} if stepping is None else {"fallbacks": list(stepping.fallbacks),
                                            "first_check_failures":
                                                stepping.first_failures()}),
            "eq16_before_mm": mean(r.start_eq16_mm),
            "eq16_after_mm": mean(r.eq16_mm),
            "shrink": r.shrink,
            "solved_feasible": r.solved_check.ok,
            "feasible": c.ok,
            "zmp_margin_min_mm": round(1e3 * c.zmp_margin_m, 3),
            "com_margin_min_mm": round(1e3 * c.com_margin_m, 3),
            "clearance_min_mm": round(1e3 * c.clearance_m, 3),
            "collisions_left": _left(c.pairs_left, c.colliding_keyposes, c.clearance_m),
        }
    repair = dance.collision_repair
    if repair is None and dance.balance is None:
        return None
    method = "balance" if dance.balance is not None else "repair-collisions"
    out: dict[str, object] = {"method": method}
    if repair is not None:
        out["clearance_min_mm"] = round(1e3 * repair.min_distance_m, 3)
        out["collisions_left"] = _left(repair.pairs_after, repair.colliding_after,
                                       repair.min_distance_m, overlap=True)  # fmt: skip
    return out


def _left(pairs, keyposes, distance_m: float, overlap: bool = False) -> dict:
    """Self-collision left: pairs ("a|b"), key-poses (1-based, as Table 1) and the depth [mm]
    below the clearance (or below touching, for the repair's overlap check)."""
    from dancebench.refine.dance import CLEARANCE

    short = (0.0 if overlap else CLEARANCE) - distance_m
    return {"pairs": list(pairs), "keyposes": [k + 1 for k in keyposes],
            "depth_mm": round(1e3 * short, 3) if pairs else 0.0}  # fmt: skip


def _violations(items) -> list[dict]:
    out = []
    for v in items:
        record = {k: getattr(v, k) for k in v.__dataclass_fields__}
        for key in ("frames", "intervals"):
            if key in record:
                record[f"n_{key}"] = len(record[key])
                record[key] = list(record[key])[:50]  # the first ones; the count says how many
        out.append({k: (round(x, 9) if isinstance(x, float) else x) for k, x in record.items()})
    return out


def step_schedule(dance):
    """The step plan of a stepping dance as the measures take it
    (:class:`dancebench.measures.steps.StepSchedule`); None for a dance without one."""
    from dancebench.measures.steps import StepSchedule

    stepping = getattr(dance, "stepping", None)
    if stepping is None or stepping.dance is None:
        return None
    made = stepping.dance
    return StepSchedule(made.plan.support_at(made.times),
                        tuple((s.foot, s.land_s, (s.dx_m, s.dy_m, s.dtheta_rad))
                              for s in made.plan.steps), made.base_yaw)  # fmt: skip


def _play(name: str, modes: Sequence[str], times, q, progress: Progress, schedule=None,
          robot: str = "nao"):  # fmt: skip
    """Run one backend with ``robot`` (its registry name) in each mode: (status, reason,
    {mode: measures}, {mode: timing}, {mode: recording})."""
    from dancebench import backends
    from dancebench.backends.replay import play
    from dancebench.common.errors import BackendNotFound
    from dancebench.robots import registry

    try:
        engine = backends.make(name, robot=None if robot == "nao" else registry.robot(robot))
    except BackendNotFound as missing:
        return "unavailable", str(missing), {}, {}, {}
    except Exception as error:  # an engine that cannot even load its model
        return "failed", f"{type(error).__name__}: {error}", {}, {}, {}
    status, reason, out, timings, recordings = "ok", None, {}, {}, {}
    with engine:
        for mode in modes:
            progress.step(f"{name} {mode}")
            try:
                recording = play(engine, times, q, mode, progress=progress.update)
            except Exception as error:  # an engine crash must not end the whole run
                status, reason = "failed", f"{mode}: {type(error).__name__}: {error}"
                continue
            try:
                block, seconds = measures(recording, schedule), timing(recording)
            except Exception as error:  # a mode that cannot be measured fails only itself
                status, reason = "failed", f"{mode}: measures: {type(error).__name__}: {error}"
                continue
            if recording.error is not None:
                recorded: np.ndarray | list[float] = (
                    recording.times[: len(recording.q)] if len(recording.q) else [])
                stop = stopped_after_fall(recording.error, block,
                                          float(recorded[-1]) if len(recorded) else None)
                if stop is None:  # stopped while NAO was up: the engine failed
                    status, reason = "failed", f"{mode}: {recording.error}"
                else:  # a fallen robot flailing: a result, measured up to the stop
                    block["stopped_after_fall_s"], block["stop_reason"] = stop["at_s"], \
                        stop["reason"]  # fmt: skip
            if mode == "dynamic":
                block.setdefault("stop_reason", None)
            out[mode], timings[mode], recordings[mode] = block, seconds, recording
    return status, reason, out, timings, recordings


_SERIES_FIELDS = ("times", "q", "com", "cop", "foot_force", "base_position", "base_rotation")
# Heaviest first, so that with two workers the slowest engine starts at once.
_COST_ORDER = ("pybullet", "dart", "mujoco")


def _engine_job(name: str, modes: Sequence[str], times, q, progress, schedule=None,
                robot: str = "nao") -> tuple:  # fmt: skip
    """One backend in every mode, reduced to picklable results: (status, reason, measures,
    timings, {mode: (settings, series)})."""
    status, reason, out, timings, recordings = _play(name, modes, times, q, progress, schedule,
                                                     robot)  # fmt: skip
    reduced = {
        mode: (rec.settings, {**{f: getattr(rec, f) for f in _SERIES_FIELDS},
                              **collision_series(rec.self_collisions)})
        for mode, rec in recordings.items()
    }  # fmt: skip
    return status, reason, out, timings, reduced


def collision_series(collisions) -> dict[str, np.ndarray]:
    """Per-frame self-collisions as two flat arrays for series.npz (no pickles):
    ``collision_frames`` (K,) int, the 0-based frame of each colliding pair, and
    ``collision_pairs`` (K,) str, ``"link_a|link_b"``."""
    frames = [k for k, found in enumerate(collisions) for _ in found]
    pairs = [f"{a}|{b}" for found in collisions for a, b, _ in found]
    return {"collision_frames": np.asarray(frames, dtype=np.int64),
            "collision_pairs": np.asarray(pairs, dtype=str)}  # fmt: skip


def covered(intervals) -> float:
    """Total length [s] of the union of ``(start, end)`` intervals."""
    total, reach = 0.0, -np.inf
    for start, end in sorted(intervals):
        if end > reach:
            total += end - max(start, reach)
            reach = end
    return total


def failed_engine_s(spans: dict, per_backend: dict) -> float:
    """Wall time [s] during which only engines that did not complete (status not ok) ran:
    ``spans`` are each backend's job ``(start, end)`` [s]. Sequential or in parallel, the rest
    of the wall time is the pipeline, the completed engines and the harness."""
    done = [span for n, span in spans.items() if per_backend[n]["status"] == "ok"]
    return max(0.0, covered(spans.values()) - covered(done))


def wall_over_step(timings: dict) -> float | None:
    """The run's wall time over the engines' own step time, over the engines that completed:
    ``(wall_s - failed_engine_s) / engine_step_s`` (None when no completed engine stepped)."""
    step = timings.get("engine_step_s")
    if not step:
        return None
    return round((timings["wall_s"] - timings.get("failed_engine_s", 0.0)) / step, 6)


#: a worker process's channel back to the parent's progress display (the multiprocessing
#: queue _worker_init sets; None in the parent)
_QUEUE: Any = None


def _worker_init(queue, parent: int) -> None:
    import signal

    global _QUEUE
    _QUEUE = queue
    # Ctrl-C reaches the whole foreground process group: the run alone handles it, by
    # terminating its workers at once (see _play_in_processes).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with(parent)


def _die_with(parent: int) -> None:
    """Have the kernel kill this worker when the run that started it dies (Linux), so a
    killed run leaves no engine processes behind."""
    import ctypes
    import os
    import signal

    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (AttributeError, OSError):  # not Linux: the workers end when their pipe does
        return
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)


class _QueueProgress:
    """Progress events of a worker, sent to the parent."""

    def __init__(self, name: str) -> None:
        self.name, self.label = name, ""

    def step(self, label: str) -> None:
        self.label = label
        _QUEUE.put((self.name, label, 0, 1))

    def update(self, done: int, total: int) -> None:
        _QUEUE.put((self.name, self.label, done, total))


def _worker_job(name, modes, times, q, schedule=None, robot="nao"):
    return _engine_job(name, modes, times, q, _QueueProgress(name), schedule, robot)


def _play_in_processes(names, modes, times, q, progress: Progress, jobs: int, origin: float,
                       schedule=None, robot: str = "nao"):  # fmt: skip
    """Each backend in a worker process of its own, ``jobs`` at a time. One executor per
    backend, so an engine that kills its process fails only itself. Returns the results and
    each backend's ``(start, end)`` [s after ``origin``, a perf_counter time]."""
    import multiprocessing
    import os
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool
    from queue import Empty

    context = multiprocessing.get_context("fork")  # workers inherit the loaded modules
    queue = context.Queue()
    waiting = sorted(names, key=lambda n: _COST_ORDER.index(n) if n in _COST_ORDER else -1)
    progress.step(f"engines: {', '.join(waiting)}, {min(jobs, len(waiting))} at a time")
    results: dict = {}
    running: dict = {}
    begun: dict = {}
    spans: dict = {}
    try:
        while waiting or running:
            while waiting and len(running) < jobs:
                name = waiting.pop(0)
                executor = ProcessPoolExecutor(1, mp_context=context, initializer=_worker_init,
                                               initargs=(queue, os.getpid()))  # fmt: skip
                running[executor.submit(_worker_job, name, modes, times, q, schedule,
                                        robot)] = (  # fmt: skip
                    name, executor)  # fmt: skip
                begun[name] = time.perf_counter() - origin
            done, _ = wait(running, timeout=0.25, return_when=FIRST_COMPLETED)
            try:
                while True:
                    progress.task(*queue.get_nowait())
            except Empty:
                pass
            for future in done:
                name, executor = running[future]
                spans[name] = (begun[name], time.perf_counter() - origin)
                try:
                    results[name] = future.result()
                except BrokenProcessPool:
                    results[name] = ("failed", "the engine's process died (crashed)", {}, {}, {})
                except Exception as error:
                    results[name] = ("failed", f"{type(error).__name__}: {error}", {}, {}, {})
                executor.shutdown(wait=True)
                del running[future]  # only now: an interrupt in shutdown still stops it below
                progress.task(name, "done", 1, 1)
    finally:
        for _, executor in running.values():  # only on an error or an interrupt
            _stop_at_once(executor)
    return results, spans


def _stop_at_once(executor) -> None:
    """End a worker mid-engine-run: ``shutdown`` alone would wait for the running job, and
    the interpreter's exit joins the workers too. The executor's manager thread is joined
    last: left running, it closes its wake-up pipe while the interpreter's exit hook writes
    to it (Python 3.11's concurrent.futures has no lock there), and a Ctrl-C then ended
    with an ``OSError: Bad file descriptor`` traceback, now and then."""
    processes = list((getattr(executor, "_processes", None) or {}).values())
    for process in processes:
        process.terminate()
    executor.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.join(5.0)
        if process.is_alive():
            process.kill()
            process.join(5.0)
    manager = getattr(executor, "_executor_manager_thread", None)
    if manager is not None:
        manager.join(5.0)


def run_benchmark(
    inputs: DanceInputs,
    backend_names: Sequence[str],
    modes: Sequence[str] = MODES,
    *,
    progress: Progress | None = None,
    jobs: int = 1,
    roundoff: RoundOff | None = None,
    dance=None,
) -> RunResult:
    """The dance of ``inputs`` through ``backend_names`` in ``modes``, measured.

    ``jobs`` > 1 plays the backends in that many worker processes at once (one engine
    instance per process). The numbers do not depend on it; an engine that crashes its
    process is then recorded as failed instead of ending the run. ``roundoff`` perturbs the
    dance's inputs at the scale of round-off (:func:`prepare_dance`; ``baseline --spread``).
    ``dance``: the :class:`dancebench.run.pipeline.Dance` of ``inputs``, already prepared
    (the Python API's :func:`dancebench.play`); made here when None.
    """
    progress = progress or Progress(quiet=True)
    start = time.perf_counter()
    progress.step("pipeline: mocap, meter, TGA, key-poses, trajectory")
    if dance is None:
        dance = prepare_dance(inputs, roundoff=roundoff)
    pipeline_s = time.perf_counter() - start
    times, q = trajectory_array(dance)
    progress.note(
        f"{inputs.mocap.name}: meter {dance.meter.source} {dance.meter.bpm:.1f} bpm, "
        f"{len(times)} samples over {times[-1]:.2f} s"
    )
    per_backend, timings, series = {}, {}, {"times": times, "q_commanded": q}
    series.update(keypose_series(dance))
    series.update(plan_series(dance))
    series.update(meter_series(dance.motion))
    settings = {}
    schedule = step_schedule(dance)
    if jobs > 1 and len(backend_names) > 1:
        played, spans = _play_in_processes(backend_names, modes, times, q, progress, jobs, start,
                                           schedule, inputs.robot)  # fmt: skip
    else:
        played, spans = {}, {}
        for name in backend_names:
            begun = time.perf_counter() - start
            played[name] = _engine_job(name, modes, times, q, progress, schedule, inputs.robot)
            spans[name] = (begun, time.perf_counter() - start)
    for name in backend_names:
        status, reason, out, run_timings, recordings = played[name]
        per_backend[name] = {"status": status, "reason": reason, **out}
        timings[name] = run_timings
        for mode, (rec_settings, rec_series) in recordings.items():
            settings[name] = rec_settings
            series.update({f"{name}.{mode}.{key}": value for key, value in rec_series.items()})
        progress.note(f"{name}: {status}" + (f" ({reason})" if reason else ""))
    agreement = {
        mode: compare({n: r[mode] for n, r in per_backend.items() if mode in r}, mode)
        for mode in modes
    }
    engine_step_s = sum(t[m]["step_s"] for n, t in timings.items() for m in t
                        if per_backend[n]["status"] == "ok")  # fmt: skip
    wall_s = time.perf_counter() - start
    trajectory = dance.trajectory
    metrics = {
        "schema": SCHEMA_VERSION,
        "inputs": inputs_record(inputs, backend_names, modes),
        "versions": versions(),
        "meter": meter_record(dance.meter),
        "motion": {
            "frames": dance.motion.n_frames,
            "fps": dance.motion.fps,
            "duration_s": round(float(dance.motion.duration_s), 9),
            "trimmed_frames": dance.motion.trimmed_frames,
            **skeleton_record(dance.motion),
        },
        "fairness": {"backends": settings},
        "keyposes": dance.table,
        "trajectory": {
            "rate_hz": trajectory.rate_hz,
            "samples": len(times),
            "duration_s": round(float(times[-1]), 9),
            "limit_violations": _violations(trajectory.limit_violations),
            "velocity_violations": _violations(trajectory.velocity_violations),
            **leg_record(dance),
            "steps": steps_record(dance),
        },
        "refinement": refinement_record(dance),
        "kinematic_balance": commanded_balance(dance, times, q),
        "warnings": dance_warnings(dance),
        "backends": per_backend,
        "agreement": agreement,
        "timings": {
            "pipeline_s": round(pipeline_s, 6),
            "refinement_s": refinement_seconds(dance),
            "wall_s": round(wall_s, 6),
            "engine_step_s": round(engine_step_s, 6),
            "failed_engine_s": round(failed_engine_s(spans, per_backend), 6),
            "wall_over_engine_step": None,
            "backends": timings,
        },
    }
    metrics["timings"]["wall_over_engine_step"] = wall_over_step(metrics["timings"])
    return RunResult(metrics, series, dance)
