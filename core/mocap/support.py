"""The human's support: which feet are on the floor in each frame, the steps, the squats.

The leg task models of Nakaoka et al. (IJRR 2007: STAND, STEP, SQUAT) read off the motion
capture, as the stepping dance needs them (:mod:`dancebench.stepping`):

- **A foot is on the floor** when its lowest point is near the floor and it is not moving
  over it: the lower of its ankle's and its toe's (``FOOT``) heights above where each of them
  rests (the 10th percentile of that point over the clip, of the lower foot: one person, one
  pair of shoes) below :data:`CONTACT_ON` and its horizontal speed below :data:`SPEED_ON`
  (a planted foot stands still); it has left the floor above :data:`CONTACT_OFF` or
  :data:`SPEED_OFF`; in between it keeps its last state (hysteresis: a foot rolling over its
  toe does not flicker). Thresholds are for a 1.70 m dancer and scale with the body's height
  (``Motion.body_height_m``). A contact or flight shorter than :data:`MIN_PHASE_S` is noise
  and joins its neighbours.
- **Support** per frame: :data:`NONE` (flight), :data:`LEFT`, :data:`RIGHT` or :data:`BOTH`
  (bits: 1 the left foot down, 2 the right).
- **Steps**: every flight of a foot that ends on the floor, ``lift_s``, ``land_s``, and where it
  lands relative to the other foot: ``dx_m``, ``dy_m`` in the other foot's frame (its ankle
  over the floor, x along its heading) and ``dtheta_rad``, the turn of the landed foot from the
  other's heading, in the human's metres; and where it lands relative to the pelvis
  (``pelvis_x_m``, ``pelvis_y_m`` of its ankle from the mid-hip ``CHIP`` over the floor, x the
  pelvis' forward direction, square to the hip line; ``pelvis_yaw_rad`` its heading from the
  pelvis'). A foot's *heading* is its heel-to-toe direction less its toe-out (the median angle,
  over the frames it stands on the floor, between it and the pelvis' forward direction): feet
  at ease side by side have the same heading, as NAO's parallel feet do.
- **Squats**: the minima of the waist height (the mid-hip ``CHIP``) deeper than
  :data:`SQUAT_DEPTH` below the neighbouring maxima.

Positions in metres, world frame z-up with the floor at z = 0 (:mod:`dancebench.mocap.load`),
times in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NONE, LEFT, RIGHT, BOTH = 0, 1, 2, 3  #: support codes (bit 1: left foot down, bit 2: right)
NAMES = {NONE: "none", LEFT: "left", RIGHT: "right", BOTH: "both"}
REFERENCE_HEIGHT_M = 1.70  #: [m] the dancer the thresholds below are for
CONTACT_ON = 0.025  #: [m] a foot lower than this over its rest height may be on the floor
CONTACT_OFF = 0.045  #: [m] a foot higher than this has left it
SPEED_ON = 0.45  #: [m/s] a foot slower than this over the floor may be planted
SPEED_OFF = 0.9  #: [m/s] a foot faster than this is not
MIN_PHASE_S = 0.06  #: [s] shorter contacts or flights are merged into their neighbours
REST_PERCENTILE = 10.0  #: the height a point rests at: this percentile of its heights
SQUAT_DEPTH = 0.03  #: [m] a waist minimum this far under its neighbouring maxima is a squat
SMOOTH_S = 0.05  #: [s] speeds are taken over this window (marker jitter)


@dataclass(frozen=True)
class Step:
    """One step: ``foot`` ("left" or "right") leaves the floor at ``lift_s`` and lands at
    ``land_s`` [s], ``dx_m``, ``dy_m`` [m] from the other foot in its frame, turned by
    ``dtheta_rad`` [rad] from its heading (counter-clockwise positive), having lifted its
    lowest point ``height_m`` [m] over its rest height at most."""

    foot: str
    lift_s: float
    land_s: float
    dx_m: float
    dy_m: float
    dtheta_rad: float
    height_m: float = 0.0
    pelvis_x_m: float = 0.0
    pelvis_y_m: float = 0.0
    pelvis_yaw_rad: float = 0.0

    def record(self) -> dict:
        return {"foot": self.foot, "lift_s": round(self.lift_s, 6),
                "land_s": round(self.land_s, 6), "dx_m": round(self.dx_m, 6),
                "dy_m": round(self.dy_m, 6), "dtheta_rad": round(self.dtheta_rad, 6),
                "height_m": round(self.height_m, 6)}  # fmt: skip

    def pelvis_pose(self) -> np.ndarray:
        """(x, y, yaw) of the landed foot in the pelvis' frame over the floor [m, m, rad]."""
        return np.array([self.pelvis_x_m, self.pelvis_y_m, self.pelvis_yaw_rad])


@dataclass(frozen=True)
class HumanSupport:
    """The human's support over a clip (module docstring).

    Attributes:
        times: Frame times (F,) [s].
        state: Support code per frame (F,) int.
        on_floor: (F, 2) bool, left and right foot.
        height: (F, 2) [m] each foot's lowest point over its rest height.
        speed: (F, 2) [m/s] each foot's horizontal speed.
        steps: The steps, in the order they land.
        squats: Times [s] of the waist's squat minima.
        scale: Body height over :data:`REFERENCE_HEIGHT_M` (the thresholds' factor).
        toe_out: Each foot's toe-out [rad] ("left", "right"; counter-clockwise positive).
    """

    times: np.ndarray
    state: np.ndarray
    on_floor: np.ndarray
    height: np.ndarray
    speed: np.ndarray
    steps: tuple[Step, ...]
    squats: np.ndarray
    scale: float
    toe_out: dict | None = None

    def fractions(self) -> dict[str, float]:
        """Share of the frames in each support state."""
        n = max(len(self.state), 1)
        return {NAMES[c]: round(float(np.sum(self.state == c)) / n, 6) for c in NAMES}


def _hysteresis(on: np.ndarray, off: np.ndarray) -> np.ndarray:
    """True from each frame where ``on`` holds until the next where ``off`` holds (the first
    frames take the first decisive state; a frame that is neither keeps the last)."""
    decided = np.where(on, 1, np.where(off, 0, -1))
    index = np.where(decided >= 0, np.arange(len(decided)), -1)
    last = np.maximum.accumulate(index)
    first = int(np.argmax(decided >= 0)) if (decided >= 0).any() else 0
    last = np.where(last < 0, first, last)
    return decided[last] == 1 if (decided >= 0).any() else np.zeros(len(on), bool)


def _runs(flags: np.ndarray) -> list[tuple[int, int, bool]]:
    """Maximal runs ``(start, stop, value)`` of a boolean array."""
    if len(flags) == 0:
        return []
    edges = np.flatnonzero(np.diff(flags.astype(np.int8))) + 1
    starts = np.concatenate([[0], edges])
    stops = np.concatenate([edges, [len(flags)]])
    return [(int(a), int(b), bool(flags[a])) for a, b in zip(starts, stops, strict=True)]


def debounce(flags: np.ndarray, min_frames: int) -> np.ndarray:
    """``flags`` with every inner run shorter than ``min_frames`` flipped to its neighbours'
    value, shortest first (the clip's first and last runs are kept: they may be cut short)."""
    flags = np.array(flags, dtype=bool)
    while True:
        runs = _runs(flags)
        inner = [(b - a, a, b) for a, b, _ in runs[1:-1] if b - a < min_frames]
        if not inner:
            return flags
        _, a, b = min(inner)
        flags[a:b] = ~flags[a]


def _smoothed_speed(xy: np.ndarray, times: np.ndarray, window: int) -> np.ndarray:
    velocity = np.gradient(xy, times, axis=0) if len(times) > 1 else np.zeros_like(xy)
    speed = np.linalg.norm(velocity, axis=1)
    if window <= 1:
        return speed
    kernel = np.ones(window) / window
    padded = np.pad(speed, (window // 2, window - 1 - window // 2), mode="edge")
    return np.convolve(padded, kernel, mode="valid")


def _in_frame(vector: np.ndarray, heading: float) -> np.ndarray:
    """A floor vector (2,) in the frame whose x axis points along ``heading`` [rad]."""
    c, s = np.cos(heading), np.sin(heading)
    return np.array([c * vector[0] + s * vector[1], -s * vector[0] + c * vector[1]])


def _heading(ankle: np.ndarray, toe: np.ndarray) -> np.ndarray:
    d = toe[..., :2] - ankle[..., :2]
    return np.arctan2(d[..., 1], d[..., 0])


def wrap(angle):
    """Angle(s) wrapped into (-pi, pi] [rad]."""
    return np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2 * np.pi)


def human_support(points: dict[str, np.ndarray], times: np.ndarray,
                  body_height_m: float | None = None) -> HumanSupport:  # fmt: skip
    """The support of a motion (module docstring).

    Args:
        points: Body-model labels (:func:`dancebench.mocap.body_model.body_points`) in the
            world [m], z-up, floor z = 0; needs LANK, RANK, LFOOT, RFOOT, LHIP, RHIP, CHIP.
        times: Frame times (F,) [s].
        body_height_m: The dancer's height [m] (scales the thresholds; default 1.70 m).
    """
    times = np.asarray(times, dtype=float)
    scale = (body_height_m or REFERENCE_HEIGHT_M) / REFERENCE_HEIGHT_M
    rate = 1.0 / float(np.median(np.diff(times))) if len(times) > 1 else 1.0
    window = max(1, int(round(SMOOTH_S * rate)))
    ankles = {s: np.asarray(points[f"{s}ANK"], dtype=float) for s in "LR"}
    toes = {s: np.asarray(points[f"{s}FOOT"], dtype=float) for s in "LR"}
    rest_ankle = min(np.percentile(ankles[s][:, 2], REST_PERCENTILE) for s in "LR")
    rest_toe = min(np.percentile(toes[s][:, 2], REST_PERCENTILE) for s in "LR")
    min_frames = max(1, int(round(MIN_PHASE_S * rate)))
    height, speed, down = [], [], []
    for s in "LR":
        h = np.minimum(ankles[s][:, 2] - rest_ankle, toes[s][:, 2] - rest_toe)
        v = _smoothed_speed(0.5 * (ankles[s][:, :2] + toes[s][:, :2]), times, window)
        on = (h < CONTACT_ON * scale) & (v < SPEED_ON * scale)
        off = (h > CONTACT_OFF * scale) | (v > SPEED_OFF * scale)
        down.append(debounce(_hysteresis(on, off), min_frames))
        height.append(h)
        speed.append(v)
    on_floor = np.stack(down, axis=1)
    state = on_floor[:, 0] * LEFT + on_floor[:, 1] * RIGHT
    hips = np.asarray(points["LHIP"])[:, :2] - np.asarray(points["RHIP"])[:, :2]
    pelvis = np.arctan2(-hips[:, 0], hips[:, 1])  # forward: the hip line turned clockwise
    headings, toe_out = {}, {}
    for k, s in enumerate("LR"):
        raw = _heading(ankles[s], toes[s])
        planted = on_floor[:, k] if on_floor[:, k].any() else np.ones(len(times), bool)
        toe_out[s] = float(np.median(wrap(raw - pelvis)[planted]))
        headings[s] = raw - toe_out[s]
    chip = np.asarray(points["CHIP"])[:, :2]
    steps = []
    for k, side in enumerate("LR"):
        other = "R" if side == "L" else "L"
        for a, b, value in _runs(on_floor[:, k]):
            if value or a == 0 or b == len(times):  # a flight seen whole, ending on the floor
                continue
            rel = _in_frame(ankles[side][b, :2] - ankles[other][b, :2], headings[other][b])
            own = _in_frame(ankles[side][b, :2] - chip[b], pelvis[b])
            steps.append(Step("left" if side == "L" else "right", float(times[a]),
                              float(times[b]), float(rel[0]), float(rel[1]),
                              float(wrap(headings[side][b] - headings[other][b])),
                              float(height[k][a:b].max()), float(own[0]), float(own[1]),
                              float(wrap(headings[side][b] - pelvis[b]))))
    steps.sort(key=lambda step: (step.land_s, step.foot))
    return HumanSupport(times, state.astype(int), on_floor, np.stack(height, axis=1),
                        np.stack(speed, axis=1), tuple(steps),
                        squat_times(np.asarray(points["CHIP"])[:, 2], times, scale),
                        float(scale), {"left": toe_out["L"], "right": toe_out["R"]})  # fmt: skip


def squat_times(waist_z: np.ndarray, times: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """Times [s] of the minima of the waist height (F,) [m] at least :data:`SQUAT_DEPTH`
    (times ``scale``) under the maxima either side (scipy's peak prominence)."""
    from scipy.signal import find_peaks

    if len(waist_z) < 3:
        return np.zeros(0)
    found, _ = find_peaks(-np.asarray(waist_z, dtype=float), prominence=SQUAT_DEPTH * scale)
    return np.asarray(times, dtype=float)[found]


def class_support(state: np.ndarray, class_index: np.ndarray, n_classes: int,
                  height: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
    """The support of each metrical class (n_classes,): the most frequent state over the
    class's frames (``class_index`` (F,), -1 outside every class). A flight frame counts for
    the single support of its lower foot (NAO does not jump: the foot nearer the floor is the
    one it would be standing on); ties go to both feet, then the left, then the right. A class
    without frames is both."""
    state = np.asarray(state, dtype=int).copy()
    if height is not None:
        flight = state == NONE
        state[flight] = np.where(height[flight, 0] <= height[flight, 1], LEFT, RIGHT)
    out = np.full(n_classes, BOTH, dtype=int)
    for c in range(n_classes):
        votes = state[np.asarray(class_index) == c]
        if len(votes):
            counts = [np.sum(votes == code) for code in (BOTH, LEFT, RIGHT, NONE)]
            out[c] = (BOTH, LEFT, RIGHT, NONE)[int(np.argmax(counts))]
    return out


__all__ = ["BOTH", "LEFT", "NAMES", "NONE", "RIGHT", "HumanSupport", "Step", "class_support",
           "debounce", "human_support", "squat_times", "wrap"]  # fmt: skip
