"""Motion capture in the project's frame: node positions in metres, z-up, with times.

:func:`load_motion` reads a BVH file (:mod:`dancebench.mocap.bvh`), picks the rig map that
explains its skeleton best or maps it automatically (:mod:`dancebench.mocap.rigs`,
:mod:`dancebench.mocap.auto_rig`), runs forward kinematics over all frames at once
(:mod:`dancebench.mocap.skeleton_fk`) with each joint's position channels read as the file
means them (:mod:`dancebench.mocap.channels`), turns the file's up axis into z, tells an
absolute root translation from one added to the root OFFSET by where the feet are, drops
reference-pose frames in front of the dance (:mod:`dancebench.mocap.reference_pose`), scales
to metres and puts the dance on the floor (:mod:`dancebench.mocap.placement`).

Unit scale, in order of precedence:

1. ``height_m`` given: scale so the dancer's body height is ``height_m``.
2. ``unit`` given (``m``, ``cm``, ``mm``, ``in``, ``ft``, ``asf``): use it.
3. The rig map declares a unit (``cc_base``: centimetres; ``cgspeed_mb``: CMU's ASF unit).
4. The rig map says ``auto`` (Mixamo, the automatic mapper): the unit that makes the body an
   adult's height; if none does, as 5.
5. The rig map says ``arbitrary`` (``daz_cmu``, whose numbers were rescaled by 1/128):
   normalise to :data:`DEFAULT_HEIGHT_M`.

Body height is estimated from the motion, so it needs no upright rest pose (the CC rig's
zero pose is folded): per frame, HEAD (eye level) above the lowest of LANK, RANK, LFOOT,
RFOOT; the 95th percentile over frames, which picks out upright moments of a dance that
mostly bends; divided by :data:`EYE_HEIGHT_RATIO`. It is good to a few per cent, not better:
foot joints sit some centimetres above the sole.

The dance is grounded: the lowest node of the feet (LANK, RANK and everything below them)
is at height 0 on median over the frames, whatever the file's floor.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dancebench.common.errors import DanceBenchError, SkeletonMapError
from dancebench.mocap.auto_rig import auto_rig
from dancebench.mocap.bvh import read_bvh
from dancebench.mocap.channels import moving_translations, restated_offsets
from dancebench.mocap.placement import (
    METRES_PER_UNIT,
    choose_root_translation,
    ground_shift,
    to_z_up,
    unit_from_height,
    up_axis,
)
from dancebench.mocap.reference_pose import jump_frames, reference_frames
from dancebench.mocap.rigs import NO_MAP_ADVICE, Rig, resolve_rig
from dancebench.mocap.skeleton_fk import bvh_local_motion, forward_kinematics

DEFAULT_HEIGHT_M = 1.70
# Eye height over stature of an adult, Drillis & Contini (1966) as tabulated in Winter,
# "Biomechanics and Motor Control of Human Movement", Fig. 4.1.
EYE_HEIGHT_RATIO = 0.936
FEET = ("LANK", "RANK", "LFOOT", "RFOOT")


@dataclass(frozen=True)
class Motion:
    """Node positions of a captured motion.

    Attributes:
        path: Source file.
        joint_names: Node names (BVH joints and ``"<joint>/end"`` End Sites).
        positions: World positions [m], z-up, x the file's +Z (the dancer's usual facing).
            Shape (frames, nodes, 3). Read-only.
        fps: Frame rate [1/s].
        times: Time of each frame [s]. Trimmed frames keep their original times, so
            ``times[0] = trimmed_frames / fps`` and a beat file for the whole clip still fits.
        parents: Parent index of each node, -1 for the root.
        rig: The rig map that fits the skeleton (given or detected), or None if the caller
            gave the unit and no map fits; :func:`dancebench.mocap.body_model.body_points` uses it.
        metres_per_unit: Scale applied to the file's numbers.
        trimmed_frames: Leading frames dropped (reference pose, ramp, or asked for).
        up_axis: The file's up axis ("+Y" for most BVH), turned to z.
        unit: Where the scale came from: a unit name, "height" (``height_m`` or an
            arbitrary-unit rig normalised to :data:`DEFAULT_HEIGHT_M`).
        root_translation: "offset" (root channels added to the root OFFSET) or "absolute".
        restated_offsets: Joints whose position channels restate their OFFSET.
        ground_shift_m: Height taken off so the lowest sole is on the floor on median [m].
        body_height_m: Body height found in the motion [m] (None without a rig map).
    """

    path: str
    joint_names: tuple[str, ...]
    positions: np.ndarray
    fps: float
    times: np.ndarray
    parents: tuple[int, ...]
    rig: Rig | None
    metres_per_unit: float
    trimmed_frames: int
    up_axis: str = "+Y"
    unit: str = ""
    root_translation: str = "offset"
    restated_offsets: tuple[str, ...] = ()
    ground_shift_m: float = 0.0
    body_height_m: float | None = None

    @property
    def n_frames(self) -> int:
        return self.positions.shape[0]

    @property
    def duration_s(self) -> float:
        """End of the last frame from the start of the file [s] (frames x frame time)."""
        return (self.trimmed_frames + self.n_frames) / self.fps

    def joint(self, name: str) -> np.ndarray:
        """Positions of one node [m]. Shape (frames, 3)."""
        return self.positions[:, self.joint_names.index(name)]


def body_height(head: np.ndarray, feet: list[np.ndarray]) -> float:
    """Body height [input units] from HEAD and foot points, shapes (frames, 3), z-up."""
    lowest = np.min([foot[:, 2] for foot in feet], axis=0)
    return float(np.percentile(head[:, 2] - lowest, 95)) / EYE_HEIGHT_RATIO


def ramp_frames(positions: np.ndarray) -> int:
    """Leading frames that jump like a rest-pose ramp (:func:`reference_pose.jump_frames`)."""
    return jump_frames(positions)


def _check_options(path, fps, unit, height_m, trim_frames):
    if fps is not None and not (np.isfinite(fps) and fps > 0):
        raise DanceBenchError(f"{path}: fps must be a positive number, got {fps!r}")
    if unit is not None and unit not in METRES_PER_UNIT:
        raise DanceBenchError(f"{path}: unit {unit!r} is not one of {', '.join(METRES_PER_UNIT)}")
    if height_m is not None and not (np.isfinite(height_m) and 0.3 <= height_m <= 3.0):
        raise DanceBenchError(f"{path}: height_m must be between 0.3 and 3.0 m, got {height_m!r}")
    if trim_frames is not None and trim_frames != "auto":
        if isinstance(trim_frames, bool) or not isinstance(trim_frames, int) or trim_frames < 0:
            raise DanceBenchError(
                f"{path}: trim_frames must be None, 'auto' or a count >= 0, got {trim_frames!r}"
            )


def load_motion(
    path: str | Path,
    *,
    fps: float | None = None,
    unit: str | None = None,
    height_m: float | None = None,
    trim_frames: int | str | None = None,
    rig: Rig | str | Path | None = None,
) -> Motion:
    """Load a BVH clip as node positions in metres, z-up, on the floor.

    Args:
        path: BVH file.
        fps: Frame rate [1/s] overriding the header's
            (:attr:`dancebench.mocap.bvh.BvhFile.frame_rate`).
        unit: The file's length unit (:data:`METRES_PER_UNIT`), overriding the rig's.
        height_m: Scale to this body height [m] instead (takes precedence over ``unit``).
        trim_frames: None (keep all), a number of leading frames to drop, or ``"auto"`` to
            drop the reference-pose frames :func:`reference_pose.reference_frames` finds.
        rig: Rig map (object, bundled name, TOML path, or "auto" for the automatic mapper);
            None picks the bundled map that explains the skeleton best, else maps it
            automatically.

    Raises:
        MocapFormatError: the file is malformed (``"<file>:<line>: <problem>"``).
        SkeletonMapError: no map fits and the automatic mapper refuses (unless ``unit`` is
            given without ``height_m``: then the motion loads without a map, Y-up, unplaced).
        DanceBenchError: an option is out of range, or trimming would leave no frames.
    """
    path = str(path)
    _check_options(path, fps, unit, height_m, trim_frames)
    bvh = read_bvh(path)
    restated = restated_offsets(bvh)
    offsets = np.where(restated[:, None], 0.0, bvh.offsets)
    translations, rotations = bvh_local_motion(bvh)
    raw = forward_kinematics(bvh.parents, offsets, translations, rotations)
    rig_map = _rig_for(bvh, raw, rig, unit, height_m, path)
    axis, root_mode, shift = "+Y", "offset", None
    if rig_map is not None:
        feet = np.mean([rig_map.evaluate(label, bvh.names, raw) for label in FEET], axis=0)
        axis = up_axis(rig_map.evaluate("HEAD", bvh.names, raw), feet)
        raw, root_mode = _root_translation(bvh, rig_map, offsets, translations, rotations,
                                           raw, axis, restated)  # fmt: skip
    raw = to_z_up(raw, axis)
    n_trim = reference_frames(bvh, raw) if trim_frames == "auto" else int(trim_frames or 0)
    if n_trim >= bvh.n_frames:
        raise DanceBenchError(f"{path}: trim_frames={n_trim} leaves none of {bvh.n_frames} frames")
    raw = raw[n_trim:]
    scale, source, measured = _scale(path, bvh, rig_map, raw, unit, height_m)
    positions = raw * scale
    if rig_map is not None:
        shift = ground_shift(_sole_heights(bvh, rig_map, positions))
        positions[..., 2] -= shift
    positions.setflags(write=False)
    rate = float(fps) if fps is not None else bvh.frame_rate
    times = (n_trim + np.arange(positions.shape[0])) / rate
    times.setflags(write=False)
    return Motion(
        path=path,
        joint_names=bvh.names,
        positions=positions,
        fps=rate,
        times=times,
        parents=bvh.parents,
        rig=rig_map,
        metres_per_unit=float(scale),
        trimmed_frames=int(n_trim),
        up_axis=axis,
        unit=source,
        root_translation=root_mode,
        restated_offsets=tuple(n for n, r in zip(bvh.names, restated, strict=True) if r),
        ground_shift_m=0.0 if shift is None else float(shift),
        body_height_m=None if measured is None else float(measured * scale),
    )


def _rig_for(bvh, raw, rig, unit, height_m, path) -> Rig | None:
    if isinstance(rig, str) and rig == "auto":
        return auto_rig(bvh.names, bvh.parents, raw, path)
    try:
        return resolve_rig(bvh.names, rig, path)
    except SkeletonMapError as no_map:
        if rig is not None:
            raise
        try:
            return auto_rig(bvh.names, bvh.parents, raw, path)
        except SkeletonMapError as refused:
            if height_m is None and unit is not None:
                return None  # the caller gave the unit: the skeleton needs no map to load
            # the automatic mapper's refusal ends with its own advice (--rig FILE.toml)
            tried = str(no_map).removesuffix(f"; {NO_MAP_ADVICE}")
            raise SkeletonMapError(f"{tried}; {str(refused).removeprefix(path + ': ')}") from None


def _root_translation(bvh, rig_map, offsets, translations, rotations, raw, axis, restated):
    """Positions with the root translation read as the file means it, and which reading."""
    movers = moving_translations(bvh, restated)
    if not movers or not np.any(offsets[movers[0]]):
        return raw, "offset"
    if bvh.parents[movers[0]] < 0:  # the root's OFFSET moves every node alike
        other = raw - offsets[movers[0]]
    else:
        absolute = offsets.copy()
        absolute[movers[0]] = 0.0
        other = forward_kinematics(bvh.parents, absolute, translations, rotations)

    def lowest(positions):
        up = to_z_up(positions, axis)
        return np.min([rig_map.evaluate(label, bvh.names, up)[:, 2] for label in FEET], axis=0)

    mode = choose_root_translation(lowest(raw), lowest(other))
    return (other, mode) if mode == "absolute" else (raw, mode)


def _scale(path, bvh, rig_map, raw, unit, height_m):
    """(metres per file unit, where it came from, body height in file units or None)."""
    measured = None
    if rig_map is not None:
        feet = [rig_map.evaluate(label, bvh.names, raw) for label in FEET]
        measured = body_height(rig_map.evaluate("HEAD", bvh.names, raw), feet)
        if height_m is not None or unit is None:
            if not measured > 0:
                raise SkeletonMapError(
                    f"{path}: rig map {rig_map.name} puts HEAD no higher than the feet; "
                    "cannot measure the body's height"
                )
    if height_m is not None:
        return height_m / measured, "height", measured
    if unit is None and rig_map.unit == "auto":
        unit = unit_from_height(measured)
    elif unit is None and rig_map.unit != "arbitrary":
        unit = rig_map.unit
    if unit is None:
        return DEFAULT_HEIGHT_M / measured, "height", measured
    return METRES_PER_UNIT[unit], unit, measured


def _sole_heights(bvh, rig_map, positions) -> np.ndarray:
    """Per frame, the height of the lowest node of the feet (ankles and all below them)."""
    feet: set[int] = set()
    for label in FEET:
        feet.update(rig_map.label_nodes(label, bvh.names))
    for j, parent in enumerate(bvh.parents):
        if parent in feet:
            feet.add(j)
    return positions[:, sorted(feet), 2].min(axis=1)
