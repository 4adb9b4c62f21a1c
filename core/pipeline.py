"""The shared core pipeline, from a motion-capture file to a NAO dance trajectory.

mocap -> body model (body frame) -> meter -> metrical classes -> TGA -> key-poses adapted to
NAO (eqs. 1-5) -> joint angles (eqs. 6-15), limits reported and clamped -> beat-synchronous
trajectory (sec. 3.3), plus the paper's Table 1 on the way. With ``retarget="optimised"`` the
trajectory uses the similarity-optimised angles of :mod:`core.optimise` instead of the
analytic ones; Table 1 has both either way. Every command that needs a dance
(``keyposes``, ``run``, ``sweep``) goes through :func:`prepare_dance`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from core.errors import MeterError, RetargetError
from core.meter import Meter


@dataclass(frozen=True)
class MeterOptions:
    """Where the musical meter comes from: a beat file, a bpm grid, or (neither) the motion."""

    beats: str | None = None  #: beat annotation file
    bpm: float | None = None  #: tempo [beats/min] of a regular grid
    offset_s: float | None = None  #: time of a downbeat of the bpm grid [s]
    beats_per_bar: int = 2


@dataclass(frozen=True)
class DanceInputs:
    """Everything that decides a dance: the same inputs give the same trajectory."""

    mocap: Path
    fps: float | None = None
    meter: MeterOptions = field(default_factory=MeterOptions)
    seed: int = 0
    variability: float = 1.0
    #: which joint angles the trajectory uses: "analytic" (eqs. 6-15) or "optimised"
    retarget: str = "analytic"
    #: balance-safe key-poses (core.balance_refine), then self-collision repair of the arms
    balance: bool = False
    #: self-collision repair (core.collision_repair) of every retargeted joint, without balance
    repair_collisions: bool = False


#: The retargeting methods :class:`DanceInputs` accepts.
RETARGET_METHODS = ("analytic", "optimised")


@dataclass(frozen=True)
class Dance:
    """The pipeline's products for one :class:`DanceInputs`."""

    inputs: DanceInputs
    motion: object  #: core.mocap.Motion
    meter: Meter
    tga: object  #: core.tga.TGA
    human_lengths: dict
    keyposes: object  #: core.keyposes.KeyPoses, adapted to NAO (body frame, metres)
    table: list  #: Table-1 rows (core.similarity.keypose_table)
    trajectory: object  #: core.trajectory.DanceTrajectory
    retargeting: object = None  #: core.optimise.Retargeting of the key-poses (if computed)
    balance: object = None  #: core.balance_refine.BalanceRefinement (with inputs.balance)
    collision_repair: object = None  #: core.collision_repair.CollisionRepair (if asked)


def meter_for(options: MeterOptions, motion) -> Meter:
    """The meter ``options`` ask for, over ``motion``'s duration."""
    from core.meter import estimate_meter, meter_from_beat_file, meter_from_bpm

    if options.offset_s is not None and options.bpm is None:
        raise MeterError("--offset sets the downbeat of a --bpm grid; give --bpm too")
    if options.beats is not None and options.bpm is not None:
        raise MeterError("give either --beats or --bpm, not both")
    if options.beats is not None:
        return meter_from_beat_file(options.beats, motion.duration_s, options.beats_per_bar)
    if options.bpm is not None:
        offset = 0.0 if options.offset_s is None else options.offset_s
        return meter_from_bpm(options.bpm, offset, motion.duration_s, options.beats_per_bar)
    return estimate_meter(motion, beats_per_bar=options.beats_per_bar)


def _meter_source(options: MeterOptions) -> str:
    if options.beats is not None:
        return str(options.beats)
    if options.bpm is not None:
        return f"--bpm {options.bpm:g}"
    return "the meter estimated from the motion"


def meter_record(meter: Meter) -> dict:
    """The meter as JSON data (the ``meter`` object of keyposes' and run's JSON)."""
    return {
        "source": meter.source,
        "bpm": meter.bpm,
        "offset_s": meter.offset_s,
        "beats_per_bar": meter.beats_per_bar,
        "confidence": meter.confidence,
    }


def prepare_dance(inputs: DanceInputs, *, with_table: bool = True) -> Dance:
    """Run the core pipeline on ``inputs`` (raises a DanceBenchError on bad input).

    The optimised retargeting is computed when the trajectory or the table needs it.
    """
    from core.adapt import adapt_to_nao
    from core.body_model import body_points, to_body_frame
    from core.keyposes import segment_lengths
    from core.meter import metrical_classes
    from core.mocap import load_motion
    from core.similarity import keypose_table
    from core.tga import build_tga
    from core.trajectory import dance_trajectory

    if inputs.retarget not in RETARGET_METHODS:
        raise RetargetError(
            f"unknown retargeting {inputs.retarget!r}; choose one of {', '.join(RETARGET_METHODS)}"
        )
    motion = load_motion(inputs.mocap, fps=inputs.fps, trim_frames="auto")
    body = to_body_frame(body_points(motion))
    meter = meter_for(inputs.meter, motion)
    try:
        classes, n_classes = metrical_classes(meter, motion.times)
    except MeterError as error:  # say which meter: the grid is the user's choice
        raise MeterError(f"{_meter_source(inputs.meter)}: {error}") from None
    tga = build_tga(body, classes, n_classes, variability=inputs.variability)
    lengths = segment_lengths(body)
    keyposes = adapt_to_nao(tga, lengths, inputs.seed)
    duration = float(motion.times[-1])
    retargeting = None
    if with_table or inputs.retarget == "optimised":
        from core.optimise import optimise_keyposes

        retargeting = optimise_keyposes(keyposes, meter, duration)
    optimised = None if retargeting is None else retargeting.angles
    table = keypose_table(tga, lengths, inputs.seed, optimised=optimised) if with_table else []
    if inputs.retarget == "optimised":
        trajectory = keypose_trajectory(retargeting.angles, meter, duration)
    else:
        trajectory = dance_trajectory(keyposes, meter, duration)
    balance = repair = None
    if inputs.balance or inputs.repair_collisions:
        angles, balance, repair = refined_keyposes(
            trajectory.keypose_angles, keyposes.points, meter, duration, balance=inputs.balance
        )
        trajectory = keypose_trajectory(angles, meter, duration, trajectory.limit_violations)
    return Dance(inputs, motion, meter, tga, lengths, keyposes, table, trajectory, retargeting,
                 balance, repair)  # fmt: skip


def refined_keyposes(keypose_angles, target, meter: Meter, duration_s: float, *, balance: bool):
    """Key-poses refined for the engines: with ``balance``, balance-safe
    (:func:`core.balance_refine.refine_balance`) and then free of self-collisions by moving
    the arms only (the legs hold the balance); without, free of self-collisions by moving
    every retargeted joint. Moving the arms shifts the CoM a little, so a balance-safe result
    is refined and checked again (up to :data:`REFINE_ROUNDS` times) until both hold.

    Returns: (angles, BalanceRefinement or None, CollisionRepair).
    """
    from core.balance_refine import refine_balance
    from core.collision_repair import ARM_VARIABLES, collides, repair_collisions
    from core.optimise import VARIABLES, keypose_spacing

    spacing = keypose_spacing(meter, duration_s)
    if not balance:
        repair = repair_collisions(keypose_angles, spacing, joints=VARIABLES, target=target)
        return repair.angles, None, repair
    begin = time.perf_counter()
    first = refine_balance(keypose_angles, spacing, target=target)
    refined, repair = first, None
    for _ in range(REFINE_ROUNDS):
        if repair is not None and not collides(refined.angles):
            break
        repair = repair_collisions(refined.angles, spacing, joints=ARM_VARIABLES, target=target)
        refined = refine_balance(repair.angles, spacing, target=target)
    else:
        if collides(refined.angles):
            raise RetargetError(
                f"no balance-safe, collision-free key-poses after {REFINE_ROUNDS} rounds"
            )
    # the balance report runs from the retargeted key-poses to the final ones
    report = replace(refined, start=first.start, start_eq16_mm=first.start_eq16_mm,
                     seconds=time.perf_counter() - begin)  # fmt: skip
    return refined.angles, report, repair


REFINE_ROUNDS = 3


def keypose_trajectory(keypose_angles, meter: Meter, duration_s: float, asked=()):
    """A :class:`core.trajectory.DanceTrajectory` through key-pose angles that are already
    within the joint limits (optimised or refined ones); ``asked``: the limit violations of
    what they were made from (none for the optimiser's)."""
    from core.limits import velocity_violations
    from core.trajectory import DEFAULT_RATE_HZ, DanceTrajectory, build_trajectory

    times, angles = build_trajectory(keypose_angles, meter, duration_s, DEFAULT_RATE_HZ)
    return DanceTrajectory(
        times=times,
        angles=angles,
        keypose_angles={k: np.array(v) for k, v in keypose_angles.items()},
        limit_violations=tuple(asked),
        velocity_violations=tuple(velocity_violations(times, angles)),
        rate_hz=DEFAULT_RATE_HZ,
    )
