"""A humanoid as data: the one form every robot of dancebench is described in.

A :class:`RobotModel` holds a robot's kinematic tree, limits, inertials, collision primitives,
sole frames and provenance. The numpy kinematics (:mod:`dancebench.robots.kinematics`), the
URDF every engine loads (:mod:`dancebench.robots.urdf`) and the shared self-collision pairs
(:mod:`dancebench.robots.pairs`) are generated from it, for NAO and every other robot alike.

Frames: every link frame is its parent joint's frame (URDF convention) and, with all joints
at zero, parallel to the root link's frame: x forward, y to the robot's left, z up when the
robot stands upright. A vendor file whose joints carry an origin rotation R0 is re-expressed in
such frames on import: the child frame turned by R0^T is fixed to the same body, its joint
axis becomes R0 @ axis, and positions of the joint origins are the vendor's own (the vendor
comparison test checks them). Lengths in metres, angles in radians, masses in kilograms,
inertias in kg m^2 about the centre of mass, in the link frame.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

from dancebench.common.errors import RobotModelError


@dataclass(frozen=True)
class Joint:
    """A revolute joint. ``origin`` [m] is the child frame's position in the parent frame
    (no rotation: see the module docstring); ``axis`` is a unit vector in the parent/child
    frame; ``lower``/``upper`` [rad], ``velocity`` [rad/s], ``effort`` [N m]."""

    name: str
    parent: str
    child: str
    origin: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float
    upper: float
    velocity: float
    effort: float


@dataclass(frozen=True)
class Inertial:
    """Mass [kg], centre of mass [m] in the link frame, inertia (ixx, ixy, ixz, iyy, iyz, izz)
    [kg m^2] about the centre of mass, axes of the link frame."""

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class Shape:
    """A collision primitive in its link's frame.

    kind: "box" (``size`` = full extents x, y, z [m]), "capsule" (``size`` = (radius, length
    of the segment between its end spheres' centres) [m], the segment along ``axis`` "x", "y"
    or "z"), "cylinder" (``size`` = (radius, length) [m], axis as a capsule's), or "sphere"
    (``size`` = (radius,)).
    ``center`` [m] is the primitive's centre in the link frame.
    """

    kind: str
    size: tuple[float, ...]
    center: tuple[float, float, float]
    axis: str = "z"


@dataclass(frozen=True)
class FixedFrame:
    """A frame rigidly attached to ``parent`` at ``origin`` [m] (identity rotation)."""

    name: str
    parent: str
    origin: tuple[float, float, float]


@dataclass(frozen=True)
class Provenance:
    """Where a robot's numbers come from: ``licence`` (SPDX), the PyPI ``package`` and its
    ``version``, the ``file`` inside it and that file's ``sha256``."""

    licence: str
    package: str
    version: str
    file: str
    sha256: str

    @property
    def source(self) -> str:
        """``package==version:file``, one line for listings."""
        return f"{self.package}=={self.version}:{self.file}"


SOLE_FRAMES = ("LSole", "RSole")  #: every robot's sole frames, left first
PYBULLET_SOLVERS = ("si", "dantzig")  #: the values of ``RobotModel.pybullet_solver``


@dataclass(frozen=True)
class RobotModel:
    """One humanoid (module docstring). ``joints`` are in tree order (a joint's parent link
    is the root or the child of an earlier joint); ``feet`` are the (left, right) links
    whose bottom faces are the soles, ``fixed_frames`` the sole frames ``LSole``/``RSole``
    on them and ``sole_corners`` each foot's four sole corners [m] in its link frame.
    ``mimic`` maps a joint that copies another to the one it copies (one motor).
    ``neutral`` is the standing pose [rad] (joints not named are at 0)."""

    name: str
    title: str
    root_link: str
    joints: tuple[Joint, ...]
    inertials: dict[str, Inertial]
    geometry: dict[str, tuple[Shape, ...]]
    fixed_frames: tuple[FixedFrame, ...]
    feet: tuple[str, str]
    sole_corners: dict[str, tuple[tuple[float, float, float], ...]]
    provenance: Provenance
    mimic: dict[str, str] = field(default_factory=dict)
    neutral: dict[str, float] = field(default_factory=dict)
    urdf_name: str = ""  #: the robot's name in its URDF (default ``<name>_dancebench``)
    #: kv [N m s/rad] of MuJoCo's position actuators (kp = kv / tau) on the (legs, upper
    #: body): what the servo law needs to hold this robot's weight (``backends.fairness``)
    servo_damping: tuple[float, float] = (3.0, 1.0)
    #: PyBullet's constraint solver for this robot (``backends.fairness``): ``si``, its
    #: sequential impulse (50 iterations), or ``dantzig``, its direct MLCP solver (the
    #: Dantzig LCP solver DART runs), for a robot the iterations leave unconverged
    pybullet_solver: str = "si"
    #: where each body-model label sits: label -> (link, offset [m] in the link frame);
    #: CSH and CHIP are the midpoints of the shoulders and of the hips
    #: (:func:`dancebench.robots.labels.robot_points`)
    labels: dict[str, tuple[str, tuple[float, float, float]]] = field(default_factory=dict)

    @cached_property
    def leg_joints(self) -> frozenset[str]:
        """The joints between the root and a foot."""
        of_child = {j.child: j for j in self.joints}
        out = set()
        for link in self.feet:
            while link in of_child:
                out.add(of_child[link].name)
                link = of_child[link].parent
        return frozenset(out)

    def __hash__(self) -> int:  # models are compared by name (one model per name)
        return hash(self.name)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, RobotModel) and other.name == self.name

    @property
    def robot_name(self) -> str:
        """The robot's name in the files generated from it (URDF, MJCF)."""
        return self.urdf_name or f"{self.name}_dancebench"

    @cached_property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @cached_property
    def frame_names(self) -> tuple[str, ...]:
        """The frames every backend's ``frame_positions`` reports: each joint's, then the
        soles'."""
        return self.joint_names + tuple(f.name for f in self.fixed_frames)

    @cached_property
    def total_mass(self) -> float:
        """[kg]"""
        return sum(i.mass for i in self.inertials.values())

    def joint(self, name: str) -> Joint:
        for j in self.joints:
            if j.name == name:
                return j
        raise RobotModelError(
            f"unknown {self.name.upper()} joint {name!r}; known joints: "
            f"{', '.join(self.joint_names)}"
        )

    def limits(self) -> dict[str, tuple[float, float, float, float]]:
        """``{joint name: (lower [rad], upper [rad], velocity [rad/s], effort [N m])}``."""
        return {j.name: (j.lower, j.upper, j.velocity, j.effort) for j in self.joints}


def _floats(values) -> tuple[float, ...]:
    return tuple(float(v) for v in values)


def load_model(path: Path) -> RobotModel:
    """A :class:`RobotModel` from its JSON file (the form ``robots/<name>/model.json`` is in;
    the keys are this module's field names). Raises :class:`RobotModelError` naming the file
    and the field on a malformed file."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
        joints = tuple(
            Joint(j["name"], j["parent"], j["child"], _floats(j["origin"]),  # type: ignore[arg-type]
                  _floats(j["axis"]), float(j["lower"]), float(j["upper"]),  # type: ignore[arg-type]
                  float(j["velocity"]), float(j["effort"]))
            for j in data["joints"]
        )  # fmt: skip
        model = RobotModel(
            name=data["name"],
            title=data["title"],
            root_link=data["root_link"],
            joints=joints,
            inertials={
                link: Inertial(float(i["mass"]), _floats(i["com"]), _floats(i["inertia"]))  # type: ignore[arg-type]
                for link, i in data["inertials"].items()
            },
            geometry={
                link: tuple(Shape(s["kind"], _floats(s["size"]), _floats(s["center"]),  # type: ignore[arg-type]
                                  s.get("axis", "z")) for s in shapes)
                for link, shapes in data["geometry"].items()
            },  # fmt: skip
            fixed_frames=tuple(
                FixedFrame(f["name"], f["parent"], _floats(f["origin"]))  # type: ignore[arg-type]
                for f in data["fixed_frames"]
            ),
            feet=(data["feet"][0], data["feet"][1]),
            sole_corners={
                link: tuple(_floats(c) for c in corners)  # type: ignore[misc]
                for link, corners in data["sole_corners"].items()
            },
            provenance=Provenance(**data["provenance"]),
            mimic=dict(data.get("mimic", {})),
            neutral={k: float(v) for k, v in data.get("neutral", {}).items()},
            servo_damping=tuple(float(v) for v in data.get("servo_damping", (3.0, 1.0))),  # type: ignore[arg-type]
            pybullet_solver=str(data.get("pybullet_solver", "si")),
            labels={label: (str(link), _floats(offset))  # type: ignore[misc]
                    for label, (link, offset) in data.get("labels", {}).items()},
        )
    except (OSError, ValueError, KeyError, TypeError, IndexError) as exc:
        raise RobotModelError(f"{path}: malformed robot model ({type(exc).__name__}: {exc})") \
            from None
    check_model(model, str(path))
    return model


def check_model(model: RobotModel, where: str) -> None:
    """Raise :class:`RobotModelError` if ``model`` is not a tree in order, names an unknown
    link, or has a limit, mass or sole that cannot be."""
    links = {model.root_link}
    for j in model.joints:
        if j.parent not in links:
            raise RobotModelError(f"{where}: joint {j.name}: parent {j.parent!r} not yet defined")
        if not (j.lower < j.upper and j.velocity > 0 and j.effort > 0):
            raise RobotModelError(f"{where}: joint {j.name}: impossible limits")
        links.add(j.child)
    for group, names in (("inertials", model.inertials), ("geometry", model.geometry),
                         ("sole_corners", model.sole_corners)):  # fmt: skip
        unknown = set(names) - links
        if unknown:
            raise RobotModelError(f"{where}: {group}: unknown links {sorted(unknown)}")
    if any(not i.mass > 0 for i in model.inertials.values()):
        raise RobotModelError(f"{where}: inertials: a mass is not positive")
    if tuple(f.name for f in model.fixed_frames) != SOLE_FRAMES:
        raise RobotModelError(f"{where}: fixed_frames must be {SOLE_FRAMES}")
    if tuple(f.parent for f in model.fixed_frames) != model.feet:
        raise RobotModelError(f"{where}: the sole frames must sit on the feet {model.feet}")
    for foot in model.feet:
        if len(model.sole_corners.get(foot, ())) != 4:
            raise RobotModelError(f"{where}: sole_corners: {foot} needs 4 corners")
    unknown_links = {link for link, _ in model.labels.values()} - links
    if unknown_links:
        raise RobotModelError(f"{where}: labels: unknown links {sorted(unknown_links)}")
    unknown = (set(model.mimic) | set(model.mimic.values()) | set(model.neutral)) - set(
        model.joint_names
    )
    if unknown:
        raise RobotModelError(f"{where}: mimic/neutral name unknown joints {sorted(unknown)}")
    if model.pybullet_solver not in PYBULLET_SOLVERS:
        raise RobotModelError(f"{where}: pybullet_solver {model.pybullet_solver!r} is not one "
                              f"of {', '.join(PYBULLET_SOLVERS)}")
