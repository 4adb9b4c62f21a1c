"""An automatic rig map for a humanoid skeleton no map file fits.

Joint names are split into lower-case tokens (``mixamorig:LeftUpLeg`` -> left, up, leg;
``lShldr`` -> l, shldr; ``Foot_L`` -> foot, l) after dropping any namespace prefix. A joint's
side comes from a left/right token (``left``, ``l``; ``right``, ``r``). The limbs are then
found from the two joints least open to doubt, the knee and the elbow, and the hierarchy
does the rest:

- knee: a ``knee``/``shin``/``calf``/``lowleg``/``lowerleg`` token, or ``leg`` without
  ``up``/``upper``; elbow: ``elbow``/``forearm``/``lowerarm``/``lowarm``/``loarm``;
- hip / shoulder: the knee's / elbow's nearest ancestor at a distinct place (so a Mixamo
  ``LeftShoulder``, the clavicle, is passed over for ``LeftArm``, while a Biped-style
  ``LeftShoulder`` above ``LeftElbow`` is taken);
- ankle / wrist: the first descendant with an ``ankle``/``foot`` / ``wrist``/``hand`` token,
  else the first distinct descendant; foot: a ``toe``/``ball`` descendant of the ankle, else
  the ankle's End Site;
- HEAD: midway between a ``head`` joint and its tip (End Site or a ``top``/``end`` child),
  about eye level; CHIP and CSH midway between the hips and the shoulders; MSP the spine
  joint nearest halfway between them.

Twist, roll, share, helper, finger and toe-tip joints are never limb joints. The confidence is
the share of the 18 labels placed, times the share of sanity checks passed (left and right
segments of equal length within 25 %, the chains in order of distance from the pelvis).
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
ELBOW = {"elbow", "forearm", "lowerarm", "lowarm", "loarm"}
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
    merged = [w.lower() for w in words]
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
        self.median = np.median(positions, axis=0)  # (nodes, 3) in file axes
        size = np.ptp(self.median, axis=0).max()
        self.distinct = DISTINCT_SHARE * (size if size > 0 else 1.0)

    def usable(self, j):
        return not self.end[j] and not (SKIP & set(self.words[j]))

    def far(self, a, b):
        return np.linalg.norm(self.median[a] - self.median[b]) > self.distinct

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
        below = _descendants(self.parents, ankle)
        named = [j for j in below if not self.end[j] and TOE & set(self.words[j])]
        if named:
            return self.names[min(named, key=lambda j: len(_ancestors(self.parents, j)))]
        ends = [j for j in below if self.end[j] and self.parents[j] == ankle]
        if ends:
            return f"end({self.names[ankle]})"
        return None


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
    head = m.find({"head"}, None) if m.find({"head"}, None) is not None else None
    labels = {k: (v if isinstance(v, str) else names[v]) for k, v in found.items()}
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
    checks = _sanity(m, found)
    confidence = (len(LABELS) - len(missing)) / len(LABELS) * (sum(checks) / len(checks))
    if missing or confidence < MIN_CONFIDENCE:
        placed = f"could not place {', '.join(missing)}" if missing else "labels placed"
        raise SkeletonMapError(
            f"{source}: skeleton matches no rig map and the automatic mapper is not sure enough "
            f"(confidence {confidence:.2f} < {MIN_CONFIDENCE}): {placed}; give --rig FILE.toml"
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
    chain = set(_ancestors(m.parents, found["LSH"])) - set(_ancestors(m.parents, found["LHIP"]))
    chain = [j for j in chain if m.usable(j) or not m.end[j]]
    if not chain:
        return None
    chip = (m.median[found["LHIP"]] + m.median[found["RHIP"]]) / 2
    csh = (m.median[found["LSH"]] + m.median[found["RSH"]]) / 2
    middle = (chip + csh) / 2
    return min(chain, key=lambda j: np.linalg.norm(m.median[j] - middle))


def _sanity(m: _Mapper, found) -> list[bool]:
    """Checks that fail on a wrong assignment: equal left and right segment lengths, and each
    limb joint farther from the pelvis than the one before it."""
    def length(a, b):
        return np.linalg.norm(m.median[found[a]] - m.median[found[b]])

    checks = []
    for proximal, distal in (("HIP", "KNEE"), ("KNEE", "ANK"), ("SH", "ELB"), ("ELB", "HND")):
        keys = ("L" + proximal, "L" + distal, "R" + proximal, "R" + distal)
        if all(k in found and not isinstance(found[k], str) for k in keys):
            left, right = length(keys[0], keys[1]), length(keys[2], keys[3])
            checks.append(bool(abs(left - right) <= 0.25 * max(left, right)))
    for s in ("L", "R"):
        for chain in (("HIP", "KNEE", "ANK"), ("SH", "ELB", "HND")):
            keys = [s + c for c in chain]
            if all(k in found and not isinstance(found[k], str) for k in keys):
                ok = all(found[b] in _descendants(m.parents, found[a])
                         for a, b in zip(keys, keys[1:], strict=False))  # fmt: skip
                checks.append(ok)
    return checks or [False]
