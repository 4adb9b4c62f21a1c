"""Key-pose synthesis from the TGA spheres (paper eq. 1).

One key-pose per metrical class: starting at the anchor CHIP, every joint is placed one
segment length from its parent, in a random direction that lands inside the joint's TGA
sphere, ``p_j = p_{j-1} + l_{j-1,j} v'  with  p_j in T_j`` (eq. 1). Segment lengths are
never broken; the spheres are what gives way when they cannot all be met.

Directions. The directions from ``p_{j-1}`` whose end point at distance ``l`` lies in the
sphere (centre ``o``, radius ``r``, ``d = |o - p_{j-1}|``) form a spherical cap about the
direction to ``o`` with half-angle ``alpha``, ``cos(alpha) = (l^2 + d^2 - r^2) / (2 l d)``.
The paper draws a random rotation of the base vector and keeps it if the point lands in the
sphere; drawing uniformly on that cap is the same distribution without rejections, so every
draw satisfies eq. 1.

Attempts and fallback. Up to ``attempts`` such directions are drawn per joint and class; the
first whose point leaves every child's sphere reachable at the child's segment length is
kept (a look-ahead the paper does not make: without it a chain can paint itself into a
corner and end outside its spheres). If none does, the attempt whose children miss their
spheres by the least is kept. If the joint's own sphere is out of reach (``|l - d| > r``),
the direction to the sphere's centre is used: the point at distance ``l`` nearest to it.
:attr:`KeyPoses.inside` records, per joint and class, whether the point is in its sphere.

Reproducibility: each joint draws from its own stream ``default_rng([seed, index])`` (index
in :data:`dancebench.mocap.body_model.LABELS`), so the same seed gives the same key-poses, and a
joint draws the same numbers whatever the other joints do (which makes the adapted and the
non-adapted synthesis of :mod:`dancebench.retarget.similarity` comparable draw for draw).

Positions are metres in the body-centred frame of the TGA (:mod:`dancebench.mocap.body_model`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from dancebench.common.errors import RetargetError
from dancebench.mocap.labels import LABELS

ANCHOR = "CHIP"
#: Parent of every joint in the human body model: the five chains from the anchor CHIP
#: (spine CHIP-MSP-CSH-HEAD, two arms from CSH, two legs from CHIP), parents first.
PARENT: dict[str, str] = {
    "MSP": "CHIP", "CSH": "MSP", "HEAD": "CSH",
    "LSH": "CSH", "LELB": "LSH", "LHND": "LELB",
    "RSH": "CSH", "RELB": "RSH", "RHND": "RELB",
    "LHIP": "CHIP", "LKNEE": "LHIP", "LANK": "LKNEE", "LFOOT": "LANK",
    "RHIP": "CHIP", "RKNEE": "RHIP", "RANK": "RKNEE", "RFOOT": "RANK",
}  # fmt: skip
DEFAULT_ATTEMPTS = 64
_TOLERANCE = 1e-9  # [m] a point this close outside a sphere counts as inside


@dataclass(frozen=True)
class KeyPoses:
    """Synthesised key-poses, one per metrical class.

    Attributes:
        points: Label -> position [m] in the body frame, shape (n_classes, 3).
        inside: Label -> whether the point lies in its (possibly translated) TGA sphere,
            shape (n_classes,). The anchor is always inside.
    """

    points: dict[str, np.ndarray]
    inside: dict[str, np.ndarray]

    @property
    def n_poses(self) -> int:
        return next(iter(self.points.values())).shape[0]


def children(parent: Mapping[str, str]) -> dict[str, list[str]]:
    """Label -> its children in the tree ``parent``."""
    out: dict[str, list[str]] = {}
    for child, p in parent.items():
        out.setdefault(p, []).append(child)
    return out


def descendants(label: str, parent: Mapping[str, str]) -> list[str]:
    """Every label below ``label`` in the tree ``parent`` (not ``label`` itself)."""
    below, out = children(parent), []
    stack = list(below.get(label, ()))
    while stack:
        node = stack.pop()
        out.append(node)
        stack.extend(below.get(node, ()))
    return out


def segment_lengths(
    points: Mapping[str, np.ndarray], parent: Mapping[str, str] = PARENT
) -> dict[str, float]:
    """Length [m] of the segment from each joint's parent to it: the median over frames.

    A rig is rigid, but labels built from several nodes (CSH, MSP) and retargeted rigs vary
    by millimetres; the median ignores the odd bad frame.
    """
    return {
        child: float(np.median(np.linalg.norm(np.asarray(points[child]) - points[p], axis=-1)))
        for child, p in parent.items()
    }


def reach_cap(base, centre, radius, length):
    """The cap of directions from ``base`` that land a segment of ``length`` in a sphere.

    Args:
        base: Segment start [m], shape (n, 3).
        centre, radius: The sphere [m], shapes (n, 3) and (n,).
        length: Segment length [m], scalar or (n,).

    Returns:
        axis: Unit direction to the centre, (n, 3) (+z where base is the centre).
        cos_alpha: Cosine of the cap's half-angle, clipped to [-1, 1], (n,).
        reachable: Whether the cap is not empty, ``|length - d| <= radius``, (n,).
    """
    offset = np.asarray(centre, dtype=float) - base
    d = np.linalg.norm(offset, axis=1)
    axis = np.where(d[:, None] > 0, offset / np.where(d > 0, d, 1.0)[:, None], [0.0, 0.0, 1.0])
    length = np.broadcast_to(np.asarray(length, dtype=float), d.shape)
    # 1 - cos(alpha) in the half-angle form: no cancellation when the cap is a point
    with np.errstate(divide="ignore", invalid="ignore"):
        versine = (np.square(radius) - (length - d) ** 2) / (2.0 * length * d)
    cos_alpha = np.where(d > 0, 1.0 - versine, np.where(length <= radius, -1.0, 1.0))
    reachable = np.abs(length - d) <= np.asarray(radius) + _TOLERANCE
    return axis, np.clip(np.nan_to_num(cos_alpha, nan=1.0), -1.0, 1.0), reachable


def perpendicular_basis(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (n, 3) that make a right-handed orthonormal basis with ``axis``."""
    helper = np.where(np.abs(axis[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    return e1, np.cross(axis, e1)


def sample_cap(rng: np.random.Generator, axis, cos_alpha, attempts: int) -> np.ndarray:
    """Directions uniform on each cap (equal area), shape (n, attempts, 3)."""
    n = axis.shape[0]
    cos_gamma = 1.0 - rng.random((n, attempts)) * (1.0 - cos_alpha[:, None])
    sin_gamma = np.sqrt(np.clip(1.0 - cos_gamma**2, 0.0, None))
    phi = 2.0 * np.pi * rng.random((n, attempts))
    e1, e2 = perpendicular_basis(axis)
    return (
        cos_gamma[..., None] * axis[:, None]
        + (sin_gamma * np.cos(phi))[..., None] * e1[:, None]
        + (sin_gamma * np.sin(phi))[..., None] * e2[:, None]
    )


def sphere_miss(points, centre, radius) -> np.ndarray:
    """How far [m] ``points`` (..., 3) lie outside a sphere; 0 inside."""
    return np.maximum(np.linalg.norm(points - centre, axis=-1) - radius, 0.0)


def draw_segment(
    rng: np.random.Generator,
    base: np.ndarray,
    sphere: tuple[np.ndarray, np.ndarray],
    length,
    lookahead: Sequence[tuple[np.ndarray, np.ndarray, float]] = (),
    attempts: int = DEFAULT_ATTEMPTS,
) -> tuple[np.ndarray, np.ndarray]:
    """One joint of every key-pose by eq. 1 (see the module docstring for the rules).

    Args:
        rng: Random stream of this joint.
        base: The parent's positions [m], (n, 3).
        sphere: This joint's TGA centres (n, 3) and radii (n,) [m].
        length: Segment length [m].
        lookahead: (centres, radii, length) of each child, which should stay reachable.
        attempts: Directions drawn per key-pose.

    Returns:
        points: (n, 3) [m], exactly ``length`` from ``base``.
        inside: (n,) whether each point lies in its sphere.
    """
    centre, radius = sphere
    axis, cos_alpha, reachable = reach_cap(base, centre, radius, length)
    candidates = base[:, None] + length * sample_cap(rng, axis, cos_alpha, attempts)
    miss = np.zeros(candidates.shape[:2])
    for child_centre, child_radius, child_length in lookahead:
        gap = np.linalg.norm(candidates - child_centre[:, None], axis=2)
        miss += np.maximum(np.abs(child_length - gap) - child_radius[:, None], 0.0)
    ok = miss <= _TOLERANCE
    # first attempt that keeps every child reachable, else the one that misses least
    choice = np.where(ok.any(axis=1), np.argmax(ok, axis=1), np.argmin(miss, axis=1))
    chosen = candidates[np.arange(base.shape[0]), choice]
    points = np.where(reachable[:, None], chosen, base + length * axis)
    return points, sphere_miss(points, centre, radius) <= _TOLERANCE


def label_rng(seed: int, label: str) -> np.random.Generator:
    """The random stream of one joint (see the module docstring)."""
    return np.random.default_rng([int(seed), LABELS.index(label)])


def spheres(tga) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Writable copies of a TGA's centres and radii by label: {label: (n_classes, 3)}, (n,)."""
    centres = {k: np.array(tga.centres[:, i]) for i, k in enumerate(tga.labels)}
    radii = {k: np.array(tga.radii[:, i]) for i, k in enumerate(tga.labels)}
    return centres, radii


def check_tree(labels: Sequence[str], lengths: Mapping[str, float], parent: Mapping[str, str]):
    """Raise :class:`RetargetError` unless every joint of ``parent`` has a sphere and a length."""
    needed = set(parent) | set(parent.values())
    if missing := sorted(needed - set(labels)):
        raise RetargetError(f"TGA lacks label(s) {', '.join(missing)}")
    if missing := sorted(set(parent) - set(lengths)):
        raise RetargetError(f"no segment length for {', '.join(missing)}")
    if bad := sorted(k for k in parent if not (np.isfinite(lengths[k]) and lengths[k] > 0)):
        raise RetargetError(f"segment lengths must be > 0 m: {', '.join(bad)}")


def synthesise(
    tga,
    lengths: Mapping[str, float],
    seed: int = 0,
    *,
    attempts: int = DEFAULT_ATTEMPTS,
    parent: Mapping[str, str] = PARENT,
) -> KeyPoses:
    """Key-poses of every metrical class by eq. 1, without morphological adaptation.

    Args:
        tga: A :class:`dancebench.keyposes.tga.TGA` (centres/radii in metres, body frame).
        lengths: Child label -> segment length [m] from its parent (:func:`segment_lengths`).
        seed: Seed of the random streams.
        attempts: Directions drawn per joint and class (>= 1).
        parent: The tree to walk; the anchor is the one parent that is not a child.

    Raises:
        RetargetError: a label or length is missing, or attempts < 1.
    """
    if attempts < 1:
        raise RetargetError(f"attempts must be >= 1, got {attempts!r}")
    check_tree(tga.labels, lengths, parent)
    centres, radii = spheres(tga)
    below = children(parent)
    anchor = next(k for k in parent.values() if k not in parent)
    points = {anchor: centres[anchor].copy()}
    inside = {anchor: np.ones(tga.n_classes, dtype=bool)}
    for label, up in parent.items():
        ahead = [(centres[c], radii[c], lengths[c]) for c in below.get(label, ())]
        points[label], inside[label] = draw_segment(
            label_rng(seed, label), points[up], (centres[label], radii[label]),
            lengths[label], ahead, attempts,
        )  # fmt: skip
    return KeyPoses(points, inside)


__all__ = [
    "ANCHOR", "DEFAULT_ATTEMPTS", "KeyPoses", "PARENT", "descendants", "draw_segment",
    "reach_cap", "sample_cap", "segment_lengths", "synthesise",
]  # fmt: skip
