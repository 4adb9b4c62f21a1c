"""An automatic rig map for a humanoid skeleton no map file fits.

Joint names are split into lower-case tokens (``mixamorig:LeftUpLeg`` -> left, up, leg;
``lShldr`` -> l, shldr; ``Foot_L`` -> foot, l) after dropping any namespace prefix. A joint's
side comes from a left/right token (``left``, ``l``; ``right``, ``r``). The limbs are then
found from the two joints least open to doubt, the knee and the elbow, and the hierarchy
does the rest:

- knee: a ``knee``/``shin``/``calf``/``lowleg``/``lowerleg`` token, or ``leg`` without
  ``up``/``upper``; elbow: ``elbow``/``forearm``/``lowerarm``/``lowarm``/``loarm``, or
  OptiTrack Motive's ``FArm`` (``LFArm``: left, farm);
- hip / shoulder: the knee's / elbow's nearest ancestor at a distinct place (so a Mixamo
  ``LeftShoulder``, the clavicle, is passed over for ``LeftArm``, while a Biped-style
  ``LeftShoulder`` above ``LeftElbow`` is taken);
- ankle / wrist: the first descendant with an ``ankle``/``foot`` / ``wrist``/``hand`` token,
  else the first distinct descendant; foot: a ``toe``/``ball`` descendant of the ankle, else
  the ankle's first distinct child (a joint, else its End Site);
- HEAD: midway between a ``head`` joint and its tip (End Site or a ``top``/``end`` child),
  about eye level; CHIP and CSH midway between the hips and the shoulders; MSP the spine
  joint nearest halfway between them.

Twist, roll, share, helper, finger and toe-tip joints are never limb joints. The confidence is
the share of the 18 labels placed, times the share of sanity checks passed (left and right
segments of equal length within 25 %, each chain in order down the hierarchy, the shoulders on
the same sides as the hips, a standing foot's toes pointing forward).
Below :data:`MIN_CONFIDENCE` the mapper refuses, naming the labels it could not place.
"""

from __future__ import annotations

import re

import numpy as np

from dancebench.common.errors import SkeletonMapError
from dancebench.mocap.bvh import END_SITE_SUFFIX
from dancebench.mocap.labels import LABELS
from dancebench.mocap.rigs import Rig, strip_prefix

MIN_CONFIDENCE = 0.8
#: Joints closer than this share of the skeleton's size are one place (zero-length helpers).
DISTINCT_SHARE = 0.01

KNEE = {"knee", "shin", "calf", "lowleg", "lowerleg", "loleg"}
ELBOW = {"elbow", "forearm", "lowerarm", "lowarm", "loarm", "farm"}
ANKLE = {"ankle", "foot"}
WRIST = {"wrist", "hand"}
TOE = {"toe", "toes", "toebase", "ball"}
SKIP = {"twist", "roll", "share", "sharebone", "helper", "bend", "end", "nub", "tip",
        "thumb", "index", "middle", "mid", "ring", "pinky", "finger", "fingers", "eye"}  # fmt: skip
LEFT, RIGHT = {"left", "l", "lft"}, {"right", "r", "rt", "rgt"}


def tokens(name: str) -> list[str]:
    """Lower-case word tokens of a joint name (prefix dropped, camelCase and digits split)."""
    name = strip_prefix(name)
    words = re.findall(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+", name)
    # OptiTrack Motive's LUArm / LFArm: the side letter glued to the capital of U(pper)/F(ore)
    # reads as one capital run "LF" + "Arm"; split it into the side and the segment.
    split: list[str] = []
    for w in words:
        if split and len(split[-1]) == 2 and split[-1][0] in "LR" and split[-1][1] in "UF" \
                and w == "Arm":  # fmt: skip
            split[-1:] = [split[-1][0], split[-1][1] + w]
        else:
            split.append(w)
    merged = [w.lower() for w in split]
    # "UpLeg", "LowerArm", "ForeArm", "ToeBase" are one concept each
    joined, skip = [], False
    for a, b in zip(merged, merged[1:] + [""], strict=True):
        if skip:
            skip = False
            continue
        if a + b in KNEE | ELBOW | TOE | {"upleg", "upperleg", "uparm", "upperarm", "headtop"}:
            joined.append(a + b)
            skip = True
        else:
            joined.append(a)
    return joined


def side(words: list[str]) -> str | None:
    """ "L", "R" or None from a name's tokens."""
    if LEFT & set(words):
        return "L"
    if RIGHT & set(words):
        return "R"
    return None


def _descendants(parents, node):
    out, frontier = [], [node]
    while frontier:
        children = [j for j, p in enumerate(parents) if p in frontier]
        out.extend(children)
        frontier = children
    return sorted(out)


def _ancestors(parents, node):
    out = []
    while parents[node] >= 0:
        node = parents[node]
        out.append(node)
    return out


class _Mapper:
    def __init__(self, names, parents, positions):
        self.names, self.parents = list(names), list(parents)
        self.words = [tokens(n.split("/")[0]) for n in names]
        self.end = [END_SITE_SUFFIX in n for n in names]
        step = max(1, positions.shape[0] // 200)  # distances are rigid: a sample will do
        self.positions = np.asarray(positions, dtype=float)[::step]  # file axes
        extent = self.positions - self.positions[:, :1]
        size = np.linalg.norm(extent, axis=2).max()
        self.distinct = DISTINCT_SHARE * (size if size > 0 else 1.0)

    def distance(self, a, b) -> float:
        """Median over frames of the distance between two nodes (file units)."""
        return float(np.median(np.linalg.norm(self.positions[:, a] - self.positions[:, b], axis=1)))

    def usable(self, j):
        return not self.end[j] and not (SKIP & set(self.words[j]))

    def far(self, a, b):
        return self.distance(a, b) > self.distinct

    def find(self, keys, where, exclude=()):
        """Shallowest usable joint of side ``where`` with a token in ``keys``."""
        hits = [j for j in range(len(self.names)) if self.usable(j) and j not in exclude
                and side(self.words[j]) == where and keys & set(self.words[j])]  # fmt: skip
        return min(hits, key=lambda j: len(_ancestors(self.parents, j))) if hits else None

    def knee(self, where):
        hits = [j for j in range(len(self.names)) if self.usable(j)
                and side(self.words[j]) == where
                and (KNEE & set(self.words[j]) or ("leg" in self.words[j]
                     and not {"up", "upper", "upleg", "upperleg"} & set(self.words[j])))]
        return min(hits, key=lambda j: len(_ancestors(self.parents, j))) if hits else None

    def proximal(self, joint):
        for a in _ancestors(self.parents, joint):
            if self.far(a, joint):
                return a
        return None

    def distal(self, joint, keys):
        below = [j for j in _descendants(self.parents, joint) if self.usable(j)]
        named = [j for j in below if keys & set(self.words[j]) and self.far(j, joint)]
        pool = named or [j for j in below if self.far(j, joint)]
        return min(pool, key=lambda j: len(_ancestors(self.parents, j))) if pool else None

    def toe(self, ankle):
        """The foot's node index: a toe joint, else the ankle's first distinct child joint
        (SMPL's "left_foot" below "left_ankle"), else the ankle's End Site."""
        below = _descendants(self.parents, ankle)
        named = [j for j in below if self.usable(j) and TOE & set(self.words[j])]
        if named:
            return min(named, key=lambda j: len(_ancestors(self.parents, j)))
        children = [j for j in below if self.parents[j] == ankle and self.far(j, ankle)]
        joints = [j for j in children if self.usable(j)]
        ends = [j for j in children if self.end[j]]
        return (joints or ends or [None])[0]

    def expression(self, node):
        if self.end[node]:
            return f"end({self.names[self.parents[node]]})"
        return self.names[node]


def auto_rig(names, parents, positions, source: str = "skeleton") -> Rig:
    """Map a skeleton onto the 18 labels from its names and hierarchy (module docstring).

    Args:
        names: Node names (End Sites ``"<joint>/end"``).
        parents: Parent index per node.
        positions: Node positions in file axes, shape (frames, nodes, 3).

    Raises:
        SkeletonMapError: confidence below :data:`MIN_CONFIDENCE`; names the labels not placed.
    """
    m = _Mapper(names, parents, positions)
    found: dict[str, int | str] = {}
    for s in ("L", "R"):
        knee, elbow = m.knee(s), m.find(ELBOW, s)
        if knee is not None:
            found[s + "KNEE"] = knee
            if (hip := m.proximal(knee)) is not None:
                found[s + "HIP"] = hip
            if (ankle := m.distal(knee, ANKLE)) is not None:
                found[s + "ANK"] = ankle
                if (toe := m.toe(ankle)) is not None:
                    found[s + "FOOT"] = toe
        if elbow is not None:
            found[s + "ELB"] = elbow
            if (shoulder := m.proximal(elbow)) is not None:
                found[s + "SH"] = shoulder
            if (wrist := m.distal(elbow, WRIST)) is not None:
                found[s + "HND"] = wrist
    head = m.find({"head"}, None)
    labels = {k: m.expression(v) for k, v in found.items()}
    if head is not None:
        labels["HEAD"] = _head_expression(m, head)
    if "LHIP" in labels and "RHIP" in labels:
        labels["CHIP"] = f"mid({labels['LHIP']}, {labels['RHIP']})"
    if "LSH" in labels and "RSH" in labels:
        labels["CSH"] = f"mid({labels['LSH']}, {labels['RSH']})"
    if "CHIP" in labels and "CSH" in labels:
        if (spine := _mid_spine(m, found)) is not None:
            labels["MSP"] = names[spine]
    missing = [label for label in LABELS if label not in labels]
    checks = _sanity(m, found, head)
    passed = sum(checks.values()) / len(checks) if checks else 0.0
    confidence = (len(LABELS) - len(missing)) / len(LABELS) * passed
    if missing or confidence < MIN_CONFIDENCE:
        failed = [name for name, ok in checks.items() if not ok]
        placed = "; ".join(
            ([f"could not place {', '.join(missing)}"] if missing else [])
            + ([f"failed checks: {', '.join(failed)}"] if failed else [])
        )
        raise SkeletonMapError(
            f"{source}: the automatic mapper is not sure enough (confidence "
            f"{confidence:.2f} < {MIN_CONFIDENCE}): {placed}; give --rig FILE.toml"
        )
    return Rig(
        name="auto",
        path="",
        description=f"automatic map from names and hierarchy (confidence {confidence:.2f})",
        unit="auto",
        labels={label: labels[label] for label in LABELS},
        confidence=float(confidence),
    )


def _head_expression(m: _Mapper, head: int) -> str:
    below = _descendants(m.parents, head)
    eyes = {side(m.words[j]): j for j in below if "eye" in m.words[j] and not m.end[j]}
    if eyes.keys() >= {"L", "R"}:
        return f"mid({m.names[eyes['L']]}, {m.names[eyes['R']]})"
    tips = [j for j in below if m.parents[j] == head and (m.end[j] or {"top", "headtop", "end"}
            & set(m.words[j])) and m.far(j, head)]  # fmt: skip
    if not tips:
        return m.names[head]
    tip = tips[0]
    if m.end[tip]:
        return f"mid({m.names[head]}, end({m.names[head]}))"
    return f"mid({m.names[head]}, {m.names[tip]})"


def _mid_spine(m: _Mapper, found) -> int | None:
    """The joint between the pelvis and the shoulders nearest halfway between CHIP and CSH."""
    spine = set(_ancestors(m.parents, found["LSH"])) - set(_ancestors(m.parents, found["LHIP"]))
    chain = [j for j in spine if m.usable(j) or not m.end[j]]
    if not chain:
        return None
    p = m.positions
    middle = sum(p[:, found[k]] for k in ("LHIP", "RHIP", "LSH", "RSH")) / 4
    return min(chain, key=lambda j: np.median(np.linalg.norm(p[:, j] - middle, axis=1)))


def _sanity(m: _Mapper, found, head) -> dict[str, bool]:
    """Checks that fail on a wrong assignment: equal left and right segment lengths; each limb
    joint below the one before it; the shoulders on the hips' sides; the toes forward."""
    checks: dict[str, bool] = {}
    for proximal, distal in (("HIP", "KNEE"), ("KNEE", "ANK"), ("SH", "ELB"), ("ELB", "HND")):
        keys = ("L" + proximal, "L" + distal, "R" + proximal, "R" + distal)
        if all(k in found for k in keys):
            left = m.distance(found[keys[0]], found[keys[1]])
            right = m.distance(found[keys[2]], found[keys[3]])
            checks[f"{proximal}-{distal} left = right"] = bool(
                abs(left - right) <= 0.25 * max(left, right)
            )
    for s in ("L", "R"):
        for chain in (("HIP", "KNEE", "ANK"), ("SH", "ELB", "HND")):
            joints = [s + c for c in chain]
            if all(k in found for k in joints):
                ok = all(found[b] in _descendants(m.parents, found[a])
                         for a, b in zip(joints, joints[1:], strict=False))  # fmt: skip
                checks[f"{'-'.join(joints)} in order"] = ok
    if head is not None and {"LHIP", "RHIP", "LANK", "RANK"} <= found.keys():
        p = m.positions
        up = p[:, head] - (p[:, found["LANK"]] + p[:, found["RANK"]]) / 2
        up /= np.linalg.norm(up, axis=1, keepdims=True)
        left = p[:, found["LHIP"]] - p[:, found["RHIP"]]
        left -= np.sum(left * up, axis=1, keepdims=True) * up
        forward = np.cross(left, up)  # x = y cross z in the body frame
        if {"LSH", "RSH"} <= found.keys():
            across = np.sum((p[:, found["LSH"]] - p[:, found["RSH"]]) * left, axis=1)
            checks["shoulders on the hips' sides"] = bool(np.median(across) > 0)
        # a standing foot points forward (a raised one may point anywhere: a pirouette's)
        height = {s: np.sum(p[:, found[s + "ANK"]] * up, axis=1) for s in ("L", "R")}
        for s, other in (("L", "R"), ("R", "L")):
            stands = height[s] <= height[other]
            if s + "FOOT" in found and stands.any():
                toes = np.sum((p[:, found[s + "FOOT"]] - p[:, found[s + "ANK"]]) * forward, axis=1)
                checks[f"{s}FOOT forward"] = bool(np.median(toes[stands]) > 0)
    return checks
