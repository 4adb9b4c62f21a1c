"""What a joint's position channels mean: added to its OFFSET, or restating it.

BVH files disagree. The CC rig's root channels are relative to its OFFSET (0, 105.21, 0) cm
(add them); LaFAN1 and Bandai-Namco give every joint six channels whose positions are the
OFFSET again, constant (adding them doubles every bone). A non-root joint whose position
channels stay within :data:`RESTATE_TOLERANCE` of its OFFSET over the clip restates it: its
OFFSET is then dropped and the channels alone place it. Every other joint adds them, which
is the format's own rule. The same holds for a root whose channels never move (Bandai-Namco's
all-zero ``joint_Root``): the joint that really carries the translation is below it.
"""

from __future__ import annotations

import numpy as np

from dancebench.mocap.bvh import POSITION_CHANNELS, BvhFile

#: Relative to the bone length (and at least 1e-6 file units): exporters print 6 digits.
RESTATE_TOLERANCE = 1e-3


def restated_offsets(bvh: BvhFile) -> np.ndarray:
    """Per node, True when its position channels restate its OFFSET (see the module).

    A non-root joint whose channels restate its OFFSET has the OFFSET dropped; so has a root
    (the values are the same either way).

    Returns:
        Shape (nodes,), bool. Joints whose channels move are never restating.
    """
    result = np.zeros(len(bvh.names), dtype=bool)
    for j, channels in enumerate(bvh.channels):
        columns = [bvh.channel_start[j] + k for k, c in enumerate(channels)
                   if c in POSITION_CHANNELS]  # fmt: skip
        if not columns:
            continue
        axes = ["XYZ".index(c[0]) for c in channels if c in POSITION_CHANNELS]
        values = bvh.motion[:, columns]
        offset = bvh.offsets[j, axes]
        tolerance = RESTATE_TOLERANCE * max(float(np.linalg.norm(bvh.offsets[j])), 1e-3)
        result[j] = bool(np.abs(values - offset).max() <= tolerance)
    return result


def moving_translations(bvh: BvhFile, restated: np.ndarray) -> list[int]:
    """Nodes whose position channels are real translation (not a restated OFFSET)."""
    return [j for j, channels in enumerate(bvh.channels)
            if not restated[j] and any(c in POSITION_CHANNELS for c in channels)]  # fmt: skip
