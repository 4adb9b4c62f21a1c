"""Reference-pose frames in front of a dance, found so they can be dropped.

Conversions put a pose that is not part of the dance in front of it: cgspeed's synthetic
T-pose in frame 0, Perfume's reference frame, the Daz release's ramp from a rest pose over
its first few frames, or a frame of all-zero joint rotations. All of them jump to the next
frame far more than the dance ever moves between two frames, so the rule is one: leading
frames whose pose change to the next frame exceeds :data:`JUMP_RATIO` times the clip's
median, plus leading frames with every joint rotation zero (the rig's rest pose) even when
the dance starts near it.
"""

from __future__ import annotations

import numpy as np

from dancebench.mocap.bvh import ROTATION_CHANNELS, BvhFile

# A leading frame is reference pose if its jump to the next frame exceeds this many times the
# clip's median jump (the salsa ramps jump 3-14x, cgspeed's T-pose > 50x; dancing frames
# rarely exceed 3x).
JUMP_RATIO = 2.0
MAX_FRAMES = 30  # a longer "ramp" is the dance itself starting fast: trim nothing
ZERO_POSE_DEG = 1e-3


def zero_pose_frames(bvh: BvhFile) -> int:
    """Leading frames in which every non-root rotation channel is zero [deg]."""
    columns = [bvh.channel_start[j] + k for j, channels in enumerate(bvh.channels) if j > 0
               for k, c in enumerate(channels) if c in ROTATION_CHANNELS]  # fmt: skip
    if not columns:
        return 0
    zero = np.abs(bvh.motion[:, columns]).max(axis=1) <= ZERO_POSE_DEG
    run = int(np.argmin(zero)) if not zero.all() else 0  # an all-zero clip is its own dance
    return run if run <= MAX_FRAMES else 0


def jump_frames(positions: np.ndarray) -> int:
    """Leading frames that jump like a reference pose or a ramp from one.

    Args:
        positions: Shape (frames, nodes, 3); node 0 is the root.
    """
    relative = positions - positions[:, :1]  # the root's travel is not a pose change
    jumps = np.linalg.norm(np.diff(relative, axis=0), axis=2).max(axis=1)
    if jumps.size == 0:
        return 0
    fast = jumps > JUMP_RATIO * np.median(jumps)
    run = int(np.argmin(fast)) if not fast.all() else fast.size
    return 0 if run >= MAX_FRAMES else run


def reference_frames(bvh: BvhFile, positions: np.ndarray) -> int:
    """Leading frames to drop: zero-pose frames, then the jump rule on what follows."""
    zero = zero_pose_frames(bvh)
    return zero + jump_frames(positions[zero:])
