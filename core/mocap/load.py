"""Motion capture in the project's frame: node positions in metres, z-up, with times.

:func:`load_motion` reads a BVH file (:mod:`dancebench.mocap.bvh`), runs forward kinematics over all
frames at once (:mod:`dancebench.mocap.skeleton_fk`), turns Y-up into z-up, scales to metres and
optionally trims the rest-pose ramp some conversions put in front of the dance.

Unit scale, in order of precedence:

1. ``height_m`` given: scale so the dancer's body height is ``height_m``.
2. ``unit`` given (``m``, ``cm``, ``mm``, ``in``, ``ft``): use it.
3. The rig map declares a unit (``cc_base``: centimetres): use it.
4. The rig map says ``arbitrary`` (``daz_cmu``, whose numbers were rescaled by 1/128):
   normalise to :data:`DEFAULT_HEIGHT_M`.

Body height is estimated from the motion, so it needs no upright rest pose (the CC rig's
zero pose is folded): per frame, HEAD (eye level) above the lowest of LANK, RANK, LFOOT,
RFOOT; the 95th percentile over frames, which picks out upright moments of a dance that
mostly bends; divided by :data:`EYE_HEIGHT_RATIO`. It is good to a few per cent, not better:
foot joints sit some centimetres above the sole.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dancebench.common.errors import DanceBenchError, SkeletonMapError
from dancebench.mocap.bvh import read_bvh
from dancebench.mocap.rigs import Rig, resolve_rig
from dancebench.mocap.skeleton_fk import bvh_world_positions, y_up_to_z_up

METRES_PER_UNIT = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}
DEFAULT_HEIGHT_M = 1.70
# Eye height over stature of an adult, Drillis & Contini (1966) as tabulated in Winter,
# "Biomechanics and Motor Control of Human Movement", Fig. 4.1.
EYE_HEIGHT_RATIO = 0.936
# Auto-trim: a leading frame is rest-pose ramp if its jump to the next frame exceeds this many
# times the clip's median jump (the salsa ramps jump 3-14x; dancing frames rarely exceed 3x).
RAMP_JUMP_RATIO = 2.0
RAMP_MAX_FRAMES = 30  # a longer "ramp" is the dance itself starting fast: trim nothing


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
        trimmed_frames: Leading frames dropped.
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
    """Leading frames that jump like a rest-pose ramp (see :data:`RAMP_JUMP_RATIO`).

    Args:
        positions: Shape (frames, nodes, 3); node 0 is the root.
    """
    relative = positions - positions[:, :1]  # the root's travel is not a pose change
    jumps = np.linalg.norm(np.diff(relative, axis=0), axis=2).max(axis=1)
    if jumps.size == 0:
        return 0
    fast = jumps > RAMP_JUMP_RATIO * np.median(jumps)
    run = int(np.argmin(fast)) if not fast.all() else fast.size
    return 0 if run >= RAMP_MAX_FRAMES else run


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
    """Load a BVH clip as node positions in metres, z-up.

    Args:
        path: BVH file.
        fps: Frame rate [1/s] overriding the header's
            (:attr:`dancebench.mocap.bvh.BvhFile.frame_rate`).
        unit: The file's length unit (``m``, ``cm``, ``mm``, ``in``, ``ft``), overriding the rig's.
        height_m: Scale to this body height [m] instead (takes precedence over ``unit``).
        trim_frames: None (keep all), a number of leading frames to drop, or ``"auto"`` to
            drop the rest-pose ramp detected by :func:`ramp_frames`.
        rig: Rig map (object, bundled name or TOML path); None detects it from the joints.

    Raises:
        MocapFormatError: the file is malformed (``"<file>:<line>: <problem>"``).
        SkeletonMapError: units or height are needed from a rig map and none fits.
        DanceBenchError: an option is out of range, or trimming would leave no frames.
    """
    path = str(path)
    _check_options(path, fps, unit, height_m, trim_frames)
    bvh = read_bvh(path)
    raw = y_up_to_z_up(bvh_world_positions(bvh))
    try:
        rig_map = resolve_rig(bvh.names, rig, path)
    except SkeletonMapError:
        if height_m is not None or unit is None or rig is not None:
            raise
        rig_map = None  # the caller gave the unit: the skeleton needs no map to load
    n_trim = ramp_frames(raw) if trim_frames == "auto" else (trim_frames or 0)
    if n_trim >= bvh.n_frames:
        raise DanceBenchError(f"{path}: trim_frames={n_trim} leaves none of {bvh.n_frames} frames")
    raw = raw[n_trim:]
    if height_m is None and unit is None and rig_map.unit != "arbitrary":
        unit = rig_map.unit
    if height_m is None and unit is None:
        height_m = DEFAULT_HEIGHT_M
    if height_m is not None:
        feet = [
            rig_map.evaluate(label, bvh.names, raw) for label in ("LANK", "RANK", "LFOOT", "RFOOT")
        ]
        measured = body_height(rig_map.evaluate("HEAD", bvh.names, raw), feet)
        if not measured > 0:
            raise SkeletonMapError(
                f"{path}: rig map {rig_map.name} puts HEAD no higher than the feet; "
                "cannot normalise the height (is the file Y-up?)"
            )
        scale = height_m / measured
    else:
        scale = METRES_PER_UNIT[unit]
    positions = raw * scale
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
    )
