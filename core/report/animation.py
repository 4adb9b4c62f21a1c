"""The data of the report's animated 3-D view, and of ``dancebench video``: the robot as a
stick figure, its segments coloured by the link with geometry they belong to, in the
commanded dance and in each engine's reached motion. NAO's figure is drawn by hand below;
another robot's (:func:`stick_figure`) joins its body-model labels, the root origin and the
soles' heels and toes.

:func:`animation_data` turns a run's series (``series.npz``) and metrics into plain arrays,
resampled at :data:`FPS`: per panel the world positions of :data:`POINTS` [m, z-up] and, per
frame, which links collide. :func:`payload` packs them for report.html (int16 millimetres and
uint16 link masks, base64), where :mod:`dancebench.report.player` draws them.

Placement: the commanded dance stands with its torso upright and its lowest sole on the floor
(as every engine's reset does); an engine's motion is placed by its recorded torso pose
(dynamic mode; kinematic mode has no motion of its own, so the engine's kinematic panel shows
the commanded poses with that engine's self-collisions).
"""

from __future__ import annotations

import base64
from dataclasses import dataclass

import numpy as np

from dancebench.robots import kinematics
from dancebench.robots.model import RobotModel
from dancebench.robots.nao.description import FOOT_HEIGHT
from dancebench.robots.nao.description import MODEL as NAO

FPS = 25.0  # [frames/s] of the view: smooth enough, a quarter of the data of 100 Hz

# (name, link whose frame it is in, offset in that frame [m])
_POINTS = (
    ("HEAD", "Head", (0.0, 0.0, 0.0)),
    ("NECK", "Neck", (0.0, 0.0, 0.0)),
    ("TORSO", "torso", (0.0, 0.0, 0.0)),
    ("LSH", "LBicep", (0.0, 0.0, 0.0)),
    ("RSH", "RBicep", (0.0, 0.0, 0.0)),
    ("LELB", "LForeArm", (0.0, 0.0, 0.0)),
    ("RELB", "RForeArm", (0.0, 0.0, 0.0)),
    ("LWR", "l_wrist", (0.0, 0.0, 0.0)),
    ("RWR", "r_wrist", (0.0, 0.0, 0.0)),
    ("LTIP", "l_wrist", (0.06, 0.0, 0.0)),
    ("RTIP", "r_wrist", (0.06, 0.0, 0.0)),
    ("LHIP", "LThigh", (0.0, 0.0, 0.0)),
    ("RHIP", "RThigh", (0.0, 0.0, 0.0)),
    ("LKNEE", "LTibia", (0.0, 0.0, 0.0)),
    ("RKNEE", "RTibia", (0.0, 0.0, 0.0)),
    ("LANK", "l_ankle", (0.0, 0.0, 0.0)),
    ("RANK", "r_ankle", (0.0, 0.0, 0.0)),
    ("LHEEL", "l_ankle", (-0.05, 0.0, -FOOT_HEIGHT)),
    ("RHEEL", "r_ankle", (-0.05, 0.0, -FOOT_HEIGHT)),
    ("LTOE", "l_ankle", (0.11, 0.0, -FOOT_HEIGHT)),
    ("RTOE", "r_ankle", (0.11, 0.0, -FOOT_HEIGHT)),
)
POINTS = tuple(p[0] for p in _POINTS)
#: the links with collision geometry, in bit order of the collision masks
LINKS = ("torso", "Head", "LBicep", "RBicep", "LForeArm", "RForeArm", "l_wrist", "r_wrist",
         "LThigh", "RThigh", "LTibia", "RTibia", "l_ankle", "r_ankle")  # fmt: skip
_SEGMENTS = (  # (point a, point b, link drawn)
    ("NECK", "TORSO", "torso"), ("NECK", "LSH", "torso"), ("NECK", "RSH", "torso"),
    ("TORSO", "LHIP", "torso"), ("TORSO", "RHIP", "torso"), ("LHIP", "RHIP", "torso"),
    ("NECK", "HEAD", "Head"),
    ("LSH", "LELB", "LBicep"), ("LELB", "LWR", "LForeArm"), ("LWR", "LTIP", "l_wrist"),
    ("RSH", "RELB", "RBicep"), ("RELB", "RWR", "RForeArm"), ("RWR", "RTIP", "r_wrist"),
    ("LHIP", "LKNEE", "LThigh"), ("LKNEE", "LANK", "LTibia"), ("LANK", "LHEEL", "l_ankle"),
    ("LANK", "LTOE", "l_ankle"), ("LHEEL", "LTOE", "l_ankle"),
    ("RHIP", "RKNEE", "RThigh"), ("RKNEE", "RANK", "RTibia"), ("RANK", "RHEEL", "r_ankle"),
    ("RANK", "RTOE", "r_ankle"), ("RHEEL", "RTOE", "r_ankle"),
)  # fmt: skip
#: (index a, index b, link index, left side?) of every segment drawn
SEGMENTS = tuple((POINTS.index(a), POINTS.index(b), LINKS.index(link),
                  a.startswith("L") or b.startswith("L")) for a, b, link in _SEGMENTS)  # fmt: skip


@dataclass(frozen=True)
class StickFigure:
    """What is drawn of a robot: ``points`` (name, link, offset [m] in the link frame),
    ``links`` (the links with geometry, in bit order of the collision masks) and
    ``segments`` (index a, index b, link index, left side?)."""

    points: tuple[tuple[str, str, tuple[float, float, float]], ...]
    links: tuple[str, ...]
    segments: tuple[tuple[int, int, int, bool], ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p[0] for p in self.points)


NAO_FIGURE = StickFigure(_POINTS, LINKS, SEGMENTS)
_LIMBS = (("NECK", "TORSO"), ("NECK", "LSH"), ("NECK", "RSH"), ("TORSO", "LHIP"),
          ("TORSO", "RHIP"), ("LHIP", "RHIP"), ("NECK", "HEAD"),
          *((f"{s}{a}", f"{s}{b}") for s in "LR"
            for a, b in (("SH", "ELB"), ("ELB", "HND"), ("HIP", "KNEE"), ("KNEE", "ANK"),
                         ("ANK", "HEEL"), ("ANK", "TOE"), ("HEEL", "TOE"))))  # fmt: skip


def stick_figure(model: RobotModel) -> StickFigure:
    """The figure of ``model`` (NAO's own for NAO): its labels, NECK the shoulders' middle
    and TORSO the root origin, each sole's heel and toe (the middle of its back and front
    edge); a segment belongs to the link with geometry its far point sits on (the link of
    a label off its origin, else the nearest ancestor with geometry)."""
    if model.name == "nao":
        return NAO_FIGURE
    parent = {j.child: j.parent for j in model.joints}
    points: list[tuple[str, str, tuple[float, float, float]]] = [
        ("TORSO", model.root_link, (0.0, 0.0, 0.0))]
    for label, (link, offset) in model.labels.items():
        points.append((label, link, offset))
    for side, foot in zip("LR", model.feet, strict=True):
        corners = np.asarray(model.sole_corners[foot])
        back, front = corners[:, 0].min(), corners[:, 0].max()
        middle_y, z = float(corners[:, 1].mean()), float(corners[0, 2])
        points += [(f"{side}HEEL", foot, (float(back), middle_y, z)),
                   (f"{side}TOE", foot, (float(front), middle_y, z))]
    points.append(("NECK", model.root_link, (0.0, 0.0, 0.0)))  # the shoulders' middle
    names = [p[0] for p in points]
    where = {name: (link, offset) for name, link, offset in points}
    links = tuple(model.geometry)

    def geometric(link: str | None) -> str:
        while link is not None and link not in model.geometry:
            link = parent.get(link)
        return link or model.root_link

    def drawn_by(name: str) -> str:
        link, offset = where[name]
        if link in model.geometry and (any(offset) or name == "HEAD"):
            return link
        return geometric(parent.get(link))

    chest = geometric(where["LSH"][0])  # the link the shoulders sit on
    segments = []
    for a, b in _LIMBS:
        if a == "NECK" and b != "HEAD" or b == "NECK":
            link = chest
        elif a == "TORSO" or (a, b) == ("LHIP", "RHIP"):
            link = model.root_link if model.root_link in model.geometry else chest
        else:
            link = drawn_by(b)
        segments.append((a, b, link))
    return StickFigure(tuple(points), links,
                       tuple((names.index(a), names.index(b), links.index(link),
                              a.startswith("L") or b.startswith("L"))
                             for a, b, link in segments if link in links))  # fmt: skip


@dataclass(frozen=True)
class Panel:
    name: str  #: "commanded" or a backend name
    label: str  #: what the reader is told it shows
    points: np.ndarray  #: (F, len(POINTS), 3) [m] world, z-up
    colliding: np.ndarray  #: (F,) uint16 bit mask over LINKS
    fall_s: float | None  #: [s] when it fell, if it did
    end_s: float  #: [s] last time recorded (earlier than the dance when the replay stopped)


@dataclass(frozen=True)
class Animation:
    times: np.ndarray  #: (F,) [s] the view's clock
    panels: tuple[Panel, ...]
    keypose_times: np.ndarray  #: [s] when a key-pose is reached
    keypose_classes: np.ndarray  #: which key-pose (0-based) at each of those times
    figure: StickFigure = NAO_FIGURE  #: what the points, links and segments are


def report_model(metrics: dict) -> RobotModel:
    """The robot a run's ``metrics`` was danced by (``inputs.robot``; NAO before it was
    recorded)."""
    from dancebench.robots.registry import robot

    return robot((metrics.get("inputs") or {}).get("robot", "nao"))


def points_at(q: np.ndarray, base_position=None, base_rotation=None,
              model: RobotModel = NAO) -> np.ndarray:  # fmt: skip
    """The figure's points (T, P, 3) [m] (NAO's :data:`POINTS`) of ``model`` in angles ``q``
    (T, n) [rad]; in the world when a torso pose is given (positions (T, 3), rotations
    (T, 3, 3)), else standing: torso upright at x = y = 0 with its lowest sole corner on the
    floor."""
    angles = dict(zip(model.joint_names, np.asarray(q).T, strict=True))
    poses = kinematics.link_poses(model, angles)
    figure = stick_figure(model)
    local = np.stack([poses[link][1] + poses[link][0] @ np.asarray(offset)
                      for _, link, offset in figure.points], axis=1)  # fmt: skip
    if figure is not NAO_FIGURE:  # another robot's neck: the shoulders' middle
        names = figure.names
        local[:, names.index("NECK")] = 0.5 * (local[:, names.index("LSH")]
                                               + local[:, names.index("RSH")])  # fmt: skip
    if base_position is None:
        base_position, base_rotation = standing_base(q, model)
    return np.asarray(base_position)[:, None, :] + np.einsum(
        "tij,tpj->tpi", np.asarray(base_rotation), local
    )


def collision_masks(series: dict, prefix: str, n: int, links=LINKS) -> np.ndarray:
    """(n,) uint16: per recorded frame, the bit mask of ``links`` (NAO's :data:`LINKS`) in a
    colliding pair."""
    masks = np.zeros(n, dtype=np.uint16)
    frames = series.get(f"{prefix}.collision_frames")
    pairs = series.get(f"{prefix}.collision_pairs")
    if frames is None or pairs is None:
        return masks
    for frame, pair in zip(np.asarray(frames), np.asarray(pairs), strict=True):
        for link in str(pair).split("|"):
            if link in links and 0 <= frame < n and links.index(link) < 16:
                masks[frame] |= np.uint16(1 << links.index(link))
    return masks


def _resample(times: np.ndarray, source_times: np.ndarray) -> np.ndarray:
    """Index into ``source_times`` of the last sample at or before each of ``times``."""
    index = np.searchsorted(source_times, times + 1e-9, side="right") - 1
    return np.clip(index, 0, len(source_times) - 1)


@dataclass(frozen=True)
class PanelState:
    """One panel's robot on the view's clock: what a renderer poses."""

    name: str
    label: str
    q: np.ndarray  #: (F, 26) [rad]
    base_position: np.ndarray  #: (F, 3) [m] torso origin, world
    base_rotation: np.ndarray  #: (F, 3, 3) torso orientation, world
    colliding: np.ndarray  #: (F,) uint16 bit mask over LINKS
    fall_s: float | None
    end_s: float


def standing_base(q: np.ndarray, model: RobotModel = NAO) -> tuple[np.ndarray, np.ndarray]:
    """Torso pose (positions (T, 3), rotations (T, 3, 3)) standing the robot upright in ``q``
    (T, n) at x = y = 0 with its lowest sole corner on the floor."""
    angles = dict(zip(model.joint_names, np.asarray(q).T, strict=True))
    lowest = np.min([c[..., 2].min(axis=1)
                     for c in kinematics.sole_corners(model, angles).values()], axis=0)
    position = np.zeros((len(lowest), 3))
    position[:, 2] = -lowest
    return position, np.broadcast_to(np.eye(3), (len(lowest), 3, 3)).copy()


def panel_states(metrics: dict, series: dict, fps: float = FPS):
    """``(clock (F,) [s], [PanelState])``: the commanded dance, then each engine's motion
    (dynamic mode when recorded, else kinematic), resampled at ``fps``. None without a
    trajectory."""
    if "times" not in series or "q_commanded" not in series or not len(series["times"]):
        return None
    model = report_model(metrics)
    links = stick_figure(model).links
    times_cmd = np.asarray(series["times"])
    q_cmd = np.asarray(series["q_commanded"])
    clock = np.arange(0.0, float(times_cmd[-1]) + 1e-9, 1.0 / fps)
    at = _resample(clock, times_cmd)
    names = [n for n in metrics.get("backends", {}) if f"{n}.kinematic.times" in series
             or f"{n}.dynamic.times" in series]  # fmt: skip
    kinematic = next((n for n in names if f"{n}.kinematic.times" in series), None)
    commanded_masks = (collision_masks(series, f"{kinematic}.kinematic", len(times_cmd), links)
                       if kinematic else np.zeros(len(times_cmd), np.uint16))  # fmt: skip
    label = "commanded" + (f" (self-collisions as {kinematic} detects them)" if kinematic else "")
    panels = [PanelState("commanded", label, q_cmd[at], *standing_base(q_cmd[at], model),
                         commanded_masks[at], None, float(times_cmd[-1]))]  # fmt: skip
    for name in names:
        mode = "dynamic" if f"{name}.dynamic.times" in series else "kinematic"
        prefix = f"{name}.{mode}"
        source = np.asarray(series[f"{prefix}.times"])
        if not len(source):
            continue
        index = _resample(clock, source)
        q = np.asarray(series[f"{prefix}.q"])[index]
        if mode == "dynamic":
            base = (np.asarray(series[f"{prefix}.base_position"])[index],
                    np.asarray(series[f"{prefix}.base_rotation"])[index])  # fmt: skip
        else:
            base = standing_base(q, model)
        block = metrics["backends"][name].get(mode) if mode == "dynamic" else None
        balance = (block or {}).get("balance") or {}
        fall = balance.get("fall_time_s") if balance.get("fell") else None
        panels.append(PanelState(name, f"{name}, {mode} mode", q, *base,
                                 collision_masks(series, prefix, len(source), links)[index], fall,
                                 float(source[-1])))  # fmt: skip
    return clock, panels


def animation_data(metrics: dict, series: dict, fps: float = FPS) -> Animation | None:
    """The view's panels from a run's ``metrics`` and ``series`` (None without a trajectory)."""
    states = panel_states(metrics, series, fps)
    if states is None:
        return None
    clock, panels = states
    model = report_model(metrics)
    drawn = tuple(Panel(p.name, p.label, points_at(p.q, p.base_position, p.base_rotation,
                                                   model),
                        p.colliding, p.fall_s, p.end_s) for p in panels)  # fmt: skip
    kp_times = np.asarray(series.get("keyposes.times", np.zeros(0)), dtype=float)
    kp_classes = np.asarray(series.get("keyposes.classes", np.zeros(0)), dtype=int)
    return Animation(clock, drawn, kp_times, kp_classes, stick_figure(model))


def _b64(array: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(array).astype("<" + array.dtype.str[1:])
                            .tobytes()).decode("ascii")  # fmt: skip


def payload(animation: Animation) -> dict:
    """JSON-ready data for report.html's player (points as int16 mm, masks as uint16)."""
    return {
        "fps": FPS if len(animation.times) < 2
        else round(1.0 / float(animation.times[1] - animation.times[0]), 6),
        "frames": int(len(animation.times)),
        "points": list(animation.figure.names),
        "links": list(animation.figure.links),
        "segments": [list(map(int, s[:3])) + [bool(s[3])] for s in animation.figure.segments],
        "keyposes": [[round(float(t), 4), int(c) + 1] for t, c in
                     zip(animation.keypose_times, animation.keypose_classes, strict=True)],
        "panels": [{
            "name": p.name,
            "label": p.label,
            "fall_s": p.fall_s,
            "end_s": round(p.end_s, 6),
            "points": _b64(np.round(p.points * 1e3).clip(-32767, 32767).astype(np.int16)),
            "colliding": _b64(p.colliding.astype(np.uint16)),
        } for p in animation.panels],
    }  # fmt: skip
