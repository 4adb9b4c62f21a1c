"""Where a loaded dancer stands: up axis, root translation convention, size, floor.

Kernels over node positions of shape (frames, nodes, 3); no files here.

- Up axis (:func:`up_axis`): the file axis along which the head stands above the feet in most
  frames (BVH is usually Y-up, some exporters write Z-up), turned to z-up by a proper
  rotation (:func:`to_z_up`), never a mirror.
- Root translation (:func:`choose_root_translation`): some exporters write the root's world
  position into its channels while its OFFSET holds the rest height as well (Mixamo), others
  write the channels relative to the OFFSET (Character Creator). Of the two readings, the one
  that puts the lowest foot nearer the floor (height 0) over the clip is the file's.
- Units (:func:`unit_from_height`): for a rig that does not declare them, the unit of
  :data:`METRES_PER_UNIT` that makes the body an adult's height.
- Ground (:func:`ground_shift`): the dance is put on the floor: the lowest sole (the lowest
  node of the feet) at height 0 on median over the frames.
"""

from __future__ import annotations

import numpy as np

#: Length units a rig or the user may declare [m per unit]. "asf" is the CMU ASF files' unit,
#: (1/0.45) inch, which the cgspeed BVH releases keep.
METRES_PER_UNIT = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048,
                   "asf": 0.0254 / 0.45}  # fmt: skip
#: Adult body heights a unit guessed from the body's size may give [m].
PLAUSIBLE_HEIGHT_M = (1.2, 2.2)
TYPICAL_HEIGHT_M = 1.70

#: Proper rotations taking each file up axis to z-up, as index maps with signs:
#: ``new[i] = sign[i] * old[axis[i]]``. "+Y" is the usual BVH turn (x, y, z) -> (z, x, y).
_TO_Z_UP = {
    "+Y": ((2, 0, 1), (1, 1, 1)),
    "-Y": ((2, 0, 1), (1, -1, -1)),
    "+Z": ((0, 1, 2), (1, 1, 1)),
    "-Z": ((0, 1, 2), (1, -1, -1)),
    "+X": ((1, 2, 0), (1, 1, 1)),
    "-X": ((1, 2, 0), (-1, 1, -1)),
}


def up_axis(head: np.ndarray, feet: np.ndarray) -> str:
    """The file axis pointing from the feet to the head ("+Y", "-Z", ...).

    Args:
        head: HEAD per frame, shape (frames, 3), file axes.
        feet: A point between the feet per frame, shape (frames, 3), file axes.
    """
    rise = np.median(head - feet, axis=0)
    axis = int(np.argmax(np.abs(rise)))
    return ("+" if rise[axis] >= 0 else "-") + "XYZ"[axis]


def to_z_up(points: np.ndarray, axis: str) -> np.ndarray:
    """Points in file axes with up ``axis`` turned to z-up (proper rotation). Shape kept."""
    order, sign = _TO_Z_UP[axis]
    return points[..., list(order)] * np.array(sign, dtype=float)


def choose_root_translation(lowest_added: np.ndarray, lowest_absolute: np.ndarray) -> str:
    """"offset" (channels added to the root OFFSET) or "absolute" (channels replace it).

    Args:
        lowest_added, lowest_absolute: Height of the lowest foot per frame under each
            reading (any unit, z-up). Shape (frames,).
    """
    added, absolute = abs(np.median(lowest_added)), abs(np.median(lowest_absolute))
    return "absolute" if absolute < added else "offset"


def unit_from_height(height_units: float) -> str | None:
    """The unit that makes ``height_units`` an adult's height, or None if none does."""
    best, best_error = None, np.inf
    for unit, metres in METRES_PER_UNIT.items():
        height = height_units * metres
        error = abs(np.log(height / TYPICAL_HEIGHT_M)) if height > 0 else np.inf
        if PLAUSIBLE_HEIGHT_M[0] <= height <= PLAUSIBLE_HEIGHT_M[1] and error < best_error:
            best, best_error = unit, error
    return best


def ground_shift(sole_heights: np.ndarray) -> float:
    """Height to subtract so the lowest sole is on the floor on median.

    Args:
        sole_heights: Per frame, the height of the lowest node of the feet. Shape (frames,).
    """
    return float(np.median(sole_heights))
