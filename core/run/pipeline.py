"""The shared core pipeline, from a motion-capture file to a NAO dance trajectory.

mocap -> body model (body frame) -> meter -> metrical classes -> TGA -> key-poses adapted to
NAO (eqs. 1-5) -> joint angles (eqs. 6-15), limits reported and clamped -> beat-synchronous
trajectory (sec. 3.3), plus the paper's Table 1 on the way. With ``retarget="optimised"`` the
trajectory uses the similarity-optimised angles of :mod:`dancebench.refine.optimise` instead of the
analytic ones; Table 1 has both either way. With ``dance="refined"`` (the default) the
key-poses are then refined into the dance NAO really performs with its feet
(:mod:`dancebench.stepping`: the human's steps and weight shifts at the beat, balanced by the
ZMP, collision-free); ``dance="standing"`` is the refined dance with both feet planted
(:mod:`dancebench.refine.dance`); ``dance="paper"`` plays the retargeted key-poses as the paper
does (clamped, no refinement; ``balance`` and ``repair_collisions`` are its expert
post-steps). The human's support per metrical class (:mod:`dancebench.keyposes.support`) is
part of the TGA for every dance. Every command that needs a dance (``keyposes``, ``run``,
``sweep``) goes through :func:`prepare_dance`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

from dancebench.common.errors import MeterError, RetargetError
from dancebench.common.roundoff import RoundOff
from dancebench.keyposes.adapt import adapt_to_nao
from dancebench.keyposes.support import metrical_support
from dancebench.keyposes.synthesis import segment_lengths
from dancebench.keyposes.tga import build_tga
from dancebench.meter.beats import Meter, meter_from_beat_file, meter_from_bpm, metrical_classes
from dancebench.meter.tempo import DEFAULT_BPM_RANGE, estimate_meter
from dancebench.mocap.body_model import body_points, to_body_frame
from dancebench.mocap.load import load_motion
from dancebench.mocap.support import human_support
from dancebench.refine.dance import refine_dance
from dancebench.refine.optimise import optimise_keyposes
from dancebench.refine.post_steps import refined_keyposes
from dancebench.retarget.similarity import keypose_table
from dancebench.retarget.trajectory import dance_trajectory, keypose_trajectory
from dancebench.run.choices import DANCES, RETARGET_METHODS
from dancebench.stepping.refinement import danced_keyposes, refine_stepping, stepping_trajectory

if TYPE_CHECKING:
    from dancebench.keyposes.synthesis import KeyPoses
    from dancebench.keyposes.tga import TGA
    from dancebench.mocap.load import Motion
    from dancebench.refine.balance import BalanceRefinement
    from dancebench.refine.collision_repair import CollisionRepair
    from dancebench.refine.dance import DanceRefinement
    from dancebench.refine.optimise import Retargeting
    from dancebench.retarget.trajectory import DanceTrajectory
    from dancebench.stepping.refinement import SteppingRefinement


@dataclass(frozen=True)
class MeterOptions:
    """Where the musical meter comes from: a beat file, a bpm grid, the music, or (none of
    these) the motion."""

    beats: str | None = None  #: beat annotation file
    bpm: float | None = None  #: tempo [beats/min] of a regular grid
    offset_s: float | None = None  #: time of a downbeat of the bpm grid [s]
    beats_per_bar: int = 2
    audio: str | None = None  #: the music: beats tracked in this audio file
    audio_offset_s: float | None = None  #: where the clip starts in the song [s] (default 0)
    #: admissible tempi (low, high) [beats/min] of the meter estimated from the motion
    bpm_range: tuple[float, float] | None = None
    #: another clip of the same recording (a partner's): the meter is estimated from it
    meter_from: str | None = None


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
    #: balance-safe key-poses (dancebench.refine.balance), then self-collision repair of the arms
    balance: bool = False
    #: self-collision repair (dancebench.refine.collision_repair) of every retargeted joint,
    #: without balance
    repair_collisions: bool = False
    #: rig map: None (detected), a bundled name, "auto", or a .toml path (dancebench.mocap.rigs)
    rig: str | None = None
    #: "refined" (dancebench.stepping: with steps), "standing" (dancebench.refine.dance: both
    #: feet planted) or "paper" (the retargeted key-poses as printed)
    dance: str = "refined"
    #: the humanoid (dancebench.robots.registry): "nao", or another robot's dance
    #: (dancebench.humanoid: eq. 16 solved standing, the weight shifted at the beat)
    robot: str = "nao"


#: What a run may ask for (memory and time stay bounded for any accepted input): an hour of
#: dance is 360 000 trajectory samples at 100 Hz and 3.6 M engine steps in dynamic mode.
MAX_DURATION_S = 3600.0
MAX_BEATS = 20_000  #: an hour at 333 beats/min



@dataclass(frozen=True)
class Dance:
    """The pipeline's products for one :class:`DanceInputs`."""

    inputs: DanceInputs
    motion: Motion
    meter: Meter
    tga: TGA
    human_lengths: dict
    keyposes: KeyPoses  #: adapted to NAO (body frame, metres)
    table: list  #: Table-1 rows (dancebench.retarget.similarity.keypose_table)
    trajectory: DanceTrajectory
    #: the similarity-optimised retargeting of the key-poses (if computed)
    retargeting: Retargeting | None = None
    balance: BalanceRefinement | None = None  #: with inputs.balance
    #: the collision repair (if asked)
    collision_repair: CollisionRepair | None = None
    #: dance="standing", or "refined" fallen back
    refinement: DanceRefinement | None = None
    #: the paper's clamped analytic trajectory of the same key-poses (the legs' reference)
    paper_trajectory: DanceTrajectory | None = None
    #: dance="refined"
    stepping: SteppingRefinement | None = None
    #: eq. 16 [mm] per group of what the trajectory dances at each class's key-pose instants
    #: (the stepping dance: the mean over the instants), {"arms", "legs", "total"} -> (n,)
    danced_mm: dict | None = None
    #: the robot that dances (dancebench.robots.model.RobotModel; NAO's when None)
    robot: object = None
    #: a robot other than NAO: its solved key-poses (dancebench.humanoid.solve.RobotKeyposes)
    humanoid: object = None

    @property
    def model(self):
        """The :class:`~dancebench.robots.model.RobotModel` of the robot that dances."""
        if self.robot is None:
            from dancebench.robots.nao.description import MODEL

            return MODEL
        return self.robot


AUDIO_OFFSET_ALONE = ("--audio-offset sets where the clip starts in the --audio song; give "
                      "--audio too")


BPM_RANGE_ALONE = ("--bpm-range limits the tempo estimated from the motion; it cannot be given "
                   "with --beats, --bpm or --audio")


def meter_for(options: MeterOptions, motion) -> Meter:
    """The meter ``options`` ask for, over ``motion``'s duration."""
    given = [o for o, v in (("--beats", options.beats), ("--bpm", options.bpm),
                            ("--audio", options.audio), ("--meter-from", options.meter_from))
             if v is not None]  # fmt: skip
    if options.meter_from is not None and len(given) > 1:
        raise MeterError(f"give one of --beats, --bpm, --audio and --meter-from, not "
                         f"{' and '.join(given)}")  # fmt: skip
    if options.bpm_range is not None and given and given[0] != "--meter-from":
        raise MeterError(BPM_RANGE_ALONE)
    bpm_range = options.bpm_range or DEFAULT_BPM_RANGE
    if options.meter_from is not None:
        if options.offset_s is not None or options.audio_offset_s is not None:
            raise MeterError("--offset and --audio-offset go with --bpm and --audio, not "
                             "--meter-from")  # fmt: skip
        from dancebench.common.errors import DanceBenchError
        from dancebench.meter.tempo import meter_from_clip

        try:
            other = load_motion(options.meter_from, trim_frames="auto")
        except DanceBenchError as error:
            raise MeterError(f"--meter-from: {error}") from None
        return meter_from_clip(other, motion, options.beats_per_bar, bpm_range)
    if options.offset_s is not None and options.bpm is None:
        raise MeterError("--offset sets the downbeat of a --bpm grid; give --bpm too")
    if options.beats is not None and options.bpm is not None:
        raise MeterError("give either --beats or --bpm, not both")
    if options.audio is not None:
        if options.beats is not None or options.bpm is not None:
            raise MeterError("give one of --audio, --beats and --bpm")
        from dancebench.meter.audio import meter_from_audio

        offset = 0.0 if options.audio_offset_s is None else options.audio_offset_s
        return meter_from_audio(options.audio, motion, offset_s=offset,
                                beats_per_bar=options.beats_per_bar)  # fmt: skip
    if options.audio_offset_s is not None:
        raise MeterError(AUDIO_OFFSET_ALONE)
    if options.beats is not None:
        return meter_from_beat_file(options.beats, motion.duration_s, options.beats_per_bar)
    if options.bpm is not None:
        offset = 0.0 if options.offset_s is None else options.offset_s
        return meter_from_bpm(options.bpm, offset, motion.duration_s, options.beats_per_bar)
    return estimate_meter(motion, beats_per_bar=options.beats_per_bar, bpm_range=bpm_range)


def _meter_source(options: MeterOptions) -> str:
    if options.beats is not None:
        return str(options.beats)
    if options.bpm is not None:
        return f"--bpm {options.bpm:g}"
    if options.audio is not None:
        return f"the beats of {options.audio}"
    if options.meter_from is not None:
        return f"the meter estimated from the motion of {options.meter_from}"
    return "the meter estimated from the motion"


def meter_record(meter: Meter) -> dict:
    """The meter as JSON data (the ``meter`` object of keyposes' and run's JSON)."""
    from dancebench.meter.beat_level import relation

    runner_up = meter.runner_up
    return {
        "source": meter.source,
        "bpm": meter.bpm,
        "offset_s": meter.offset_s,
        "beats_per_bar": meter.beats_per_bar,
        "confidence": meter.confidence,
        "strength": meter.strength,
        "runner_up": None if runner_up is None else {"bpm": runner_up.bpm,
                                                      "strength": runner_up.strength},
        "candidates": [{"bpm": c.bpm, "probability": c.strength, "score": c.score,
                        "relation": relation(c.bpm, meter.bpm), "made_from": c.made_from,
                        "evidence": c.evidence} for c in meter.candidates],
        "from_clip": meter.from_clip,
        "beat_times": [float(t) for t in meter.beat_times],
        "bar_positions": [int(k) for k in meter.bar_positions],
    }  # fmt: skip


def check_bounds_motion(inputs: DanceInputs, motion) -> None:
    """Refuse (one line) a clip longer than :data:`MAX_DURATION_S`, before anything is built
    from it (its trajectory, its engine runs)."""
    from dancebench.common.errors import MocapFormatError

    duration = float(motion.duration_s)
    if duration > MAX_DURATION_S:
        rate = "--fps" if inputs.fps is not None else "the file's Frame Time"
        raise MocapFormatError(
            f"{inputs.mocap}: the clip lasts {duration:.6g} s ({motion.n_frames} frames at "
            f"{motion.fps:.6g} fps, from {rate}); a run plays at most {MAX_DURATION_S:g} s "
            "(MAX_DURATION_S): give a higher --fps or a shorter clip"
        )


def check_robot(inputs: DanceInputs) -> None:
    """Refuse (one line) an unknown ``--robot``, and the paper's dance on a robot other than
    NAO: eqs. 6-15 are NAO's kinematics."""
    from dancebench.robots.registry import robot

    robot(inputs.robot)
    if inputs.robot != "nao" and inputs.dance == "paper":
        raise RetargetError(f"--dance paper is the paper's analytic retargeting, eqs. 6-15, "
                            f"which are NAO's kinematics; --robot {inputs.robot} dances the "
                            "refined (or standing) dance, its angles solved from eq. 16")


def prepare_dance(inputs: DanceInputs, *, with_table: bool = True,
                  roundoff: RoundOff | None = None) -> Dance:
    """Run the core pipeline on ``inputs`` (raises a DanceBenchError on bad input).

    The optimised retargeting is computed when the trajectory or the table needs it.
    ``roundoff`` perturbs the motion, the meter and the key-pose targets at the scale of
    another CPU's round-off (:mod:`dancebench.common.roundoff`; ``baseline --spread``).
    """
    if inputs.retarget not in RETARGET_METHODS:
        raise RetargetError(
            f"unknown retargeting {inputs.retarget!r}; choose one of {', '.join(RETARGET_METHODS)}"
        )
    if inputs.dance not in DANCES:
        raise RetargetError(f"unknown dance {inputs.dance!r}; choose one of {', '.join(DANCES)}")
    if inputs.dance != "paper" and (inputs.balance or inputs.repair_collisions):
        raise RetargetError(
            "--balance and --repair-collisions are post-steps of --dance paper; the refined "
            f"dance ({inputs.dance}) is balanced and collision-free by construction"
        )
    check_robot(inputs)
    motion = load_motion(inputs.mocap, fps=inputs.fps, trim_frames="auto", rig=inputs.rig)
    check_bounds_motion(inputs, motion)
    if roundoff is not None:
        motion = roundoff.motion(motion)
    world = body_points(motion)
    body = to_body_frame(world)
    meter = meter_for(inputs.meter, motion)
    if roundoff is not None:
        meter = roundoff.meter(meter)
    if len(meter.beat_times) > MAX_BEATS:
        raise MeterError(f"{_meter_source(inputs.meter)}: {len(meter.beat_times)} beats; a "
                         f"dance has at most {MAX_BEATS} (MAX_BEATS): give a slower --bpm or "
                         "fewer beats")  # fmt: skip
    try:
        classes, n_classes = metrical_classes(meter, motion.times)
    except MeterError as error:  # say which meter: the grid is the user's choice
        raise MeterError(f"{_meter_source(inputs.meter)}: {error}") from None
    tga = build_tga(body, classes, n_classes, variability=inputs.variability)
    human = human_support(world, motion.times, motion.body_height_m)
    tga = replace(tga, support=metrical_support(human, world, meter, classes, n_classes))
    lengths = segment_lengths(body)
    if inputs.robot != "nao":
        return _humanoid_dance(inputs, motion, meter, tga, lengths, roundoff)
    keyposes = adapt_to_nao(tga, lengths, inputs.seed)
    if roundoff is not None:
        keyposes = roundoff.keyposes(keyposes)
    duration = float(motion.times[-1])
    retargeting = None
    if with_table or inputs.retarget == "optimised" or inputs.dance != "paper":
        retargeting = optimise_keyposes(keyposes, meter, duration)
    optimised = None if retargeting is None else retargeting.angles
    table = keypose_table(tga, lengths, inputs.seed, optimised=optimised) if with_table else []
    paper = dance_trajectory(keyposes, meter, duration)
    if inputs.retarget == "optimised":
        assert retargeting is not None  # optimised above (retarget "optimised")
        trajectory = keypose_trajectory(retargeting.angles, meter, duration)
    else:
        trajectory = paper
    balance = repair = refinement = stepping = danced = None
    # the refinements start from the similarity-optimised angles whatever --retarget says:
    # the problem is not convex and that start measured 13-30 % closer than the analytic
    if inputs.dance == "refined":
        assert retargeting is not None  # optimised above (a dance other than "paper")
        stepping = refine_stepping(retargeting.angles, keyposes, tga, meter, duration)
        refinement = stepping.standing  # fallen back to standing: its refinement
        if stepping.dance is not None:
            danced, keypose_angles = danced_keyposes(stepping.dance, keyposes.points, meter,
                                                     duration)  # fmt: skip
            trajectory = stepping_trajectory(stepping.dance, keypose_angles)
        else:
            assert refinement is not None  # no stepping dance: it fell back to standing
            trajectory = keypose_trajectory(refinement.angles, meter, duration)
    if inputs.dance == "standing":
        assert retargeting is not None  # optimised above (a dance other than "paper")
        refinement = refine_dance(retargeting.angles, keyposes.points, meter, duration)
        trajectory = keypose_trajectory(refinement.angles, meter, duration)
    if inputs.balance or inputs.repair_collisions:
        angles, balance, repair = refined_keyposes(
            trajectory.keypose_angles, keyposes.points, meter, duration, balance=inputs.balance
        )
        trajectory = keypose_trajectory(angles, meter, duration, trajectory.limit_violations)
    if danced is None:
        danced = danced_scores(keyposes.points, trajectory.keypose_angles)
    if with_table:
        table = with_danced(table, danced)
    return Dance(inputs, motion, meter, tga, lengths, keyposes, table, trajectory, retargeting,
                 balance, repair, refinement, paper, stepping, danced)  # fmt: skip


def _humanoid_dance(inputs: DanceInputs, motion, meter, tga, lengths, roundoff) -> Dance:
    """The :class:`Dance` of a robot other than NAO (:mod:`dancebench.humanoid`): its
    key-poses solved standing; the refined dance steps with them (:mod:`dancebench.stepping`,
    the upper body the solved key-poses'), and stands where no stepping dance passes its
    check, as ``--dance standing`` does."""
    from dancebench.humanoid.dance import robot_dance, robot_table
    from dancebench.robots.registry import robot
    from dancebench.stepping.robot import stepping_robot

    model = robot(inputs.robot)
    duration = float(motion.times[-1])
    keyposes, solved, trajectory = robot_dance(model, tga, lengths, meter, duration,
                                               inputs.seed, roundoff)  # fmt: skip
    stepping = danced = None
    if inputs.dance == "refined":
        stepping = refine_stepping(solved.angles, keyposes, tga, meter, duration,
                                   robot=stepping_robot(model))  # fmt: skip
        if stepping.dance is not None:
            danced, keypose_angles = danced_keyposes(stepping.dance, keyposes.points, meter,
                                                     duration)  # fmt: skip
            trajectory = stepping_trajectory(stepping.dance, keypose_angles)
    table = robot_table(solved)
    if danced is not None:
        table = with_danced(table, danced)
    return Dance(inputs, motion, meter, tga, lengths, keyposes, table, trajectory,
                 stepping=stepping, danced_mm=solved.eq16_mm if danced is None else danced,
                 robot=model, humanoid=solved)  # fmt: skip


def danced_scores(target, keypose_angles) -> dict:
    """Eq. 16 [mm] per group (n,) of the key-poses a trajectory plays against the adapted
    human key-poses (``target``, label -> (n, 3) [m])."""
    from dancebench.retarget.similarity import similarity
    from dancebench.robots.nao.labels import robot_points

    return similarity(target, robot_points(keypose_angles))


def with_danced(table: list, danced: dict) -> list:
    """Table-1 rows with ``danced``: eq. 16 [mm] of what the trajectory dances at each
    key-pose (:attr:`Dance.danced_mm`)."""
    return [row | {"danced": {g: float(v[i]) for g, v in danced.items()}}
            for i, row in enumerate(table)]  # fmt: skip
