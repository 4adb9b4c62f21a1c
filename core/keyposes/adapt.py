"""Morphological adaptation of the TGA key-poses to NAO (paper sec. 3.2, eqs. 2-5, Fig. 2).

Three steps, each a pure function vectorised over the metrical classes:

(a) :func:`resize_segments` (eq. 2): every segment gets NAO's length. The child's sphere
    centre moves along the parent->child centre line to ``redim`` times its distance,
    ``redim = l' / l``, its radius is scaled by ``redim``, and the same translation is
    carried down the chain, so the centres keep their relations. The anchor stays put.
(b) :func:`remove_middle_joint` (Fig. 2): NAO has no middle spine joint MSP. CSH is put on
    the spherical cap where CSH's sphere meets the sphere of radius ``l(CHIP,MSP) +
    l(MSP,CSH)`` about CHIP, at the point whose segment from CHIP passes nearest MSP's
    centre. If they do not meet, CSH's sphere (and everything above it) is first moved along
    the line from CHIP until its centre is at that radius.
(c) :func:`collinear_pair` (eqs. 3-5): NAO's hips are one straight line through CHIP, and so
    are its shoulders through CSH. One random direction places both sides; the paper
    applies this to the hips, and NAO's shoulders are just as rigid, so it is applied to the
    shoulders too.

:func:`adapt_to_nao` runs them, with eq. 1 (:mod:`dancebench.keyposes.synthesis`) for every
other joint.

Choices where the paper leaves room, each in the function that makes it:

- Eq. 2's typo: the printed system reuses the names ``d`` and ``r`` for the new values and
  the text calls the new distance ``bd``; the intent (new distance = redim x old) is used.
- Fig. 2 and Sec. (b): the "search for a point in C" is solved in closed form: the segment
  from CHIP nearest a point is the one whose direction is nearest (in angle) to that point's
  direction, so the answer is that direction projected onto the cap.
- The anchor special case of (b) (moving CHIP inside its own sphere) does not arise: CHIP
  is the origin of the body frame, so its TGA sphere has radius 0.
- Eq. 2 needs NAO lengths for CHIP->MSP and MSP->CSH, which NAO lacks: NAO's CHIP->CSH
  (185 mm) is split in the dancer's proportion, so that the radius of (b) is NAO's.

Positions are metres in the TGA's body frame (:mod:`dancebench.mocap.body_model`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from dancebench.common.errors import RetargetError
from dancebench.keyposes.synthesis import (
    DEFAULT_ATTEMPTS,
    PARENT,
    KeyPoses,
    check_tree,
    children,
    descendants,
    draw_segment,
    label_rng,
    perpendicular_basis,
    reach_cap,
    sample_cap,
    sphere_miss,
    spheres,
)
from dancebench.robots.nao.labels import robot_points

REMOVED_JOINT = "MSP"
#: NAO's tree: the human one with MSP removed (CSH hangs from CHIP).
NAO_PARENT: dict[str, str] = {
    k: ("CHIP" if k == "CSH" else p) for k, p in PARENT.items() if k != REMOVED_JOINT
}
#: Pairs made collinear through their common parent (c): (side a, side b).
COLLINEAR = (("LHIP", "RHIP"), ("LSH", "RSH"))
_TOLERANCE = 1e-9  # [m]


def nao_segment_lengths(human_lengths: Mapping[str, float]) -> dict[str, float]:
    """NAO's length [m] of every segment of :data:`dancebench.keyposes.synthesis.PARENT`.

    From NAO's neutral pose (:func:`dancebench.robots.nao.labels.robot_points`); CHIP->MSP and
    MSP->CSH split NAO's CHIP->CSH in the proportion of ``human_lengths``.
    """
    neutral = {k: v[0] for k, v in robot_points({}).items()}
    out = {
        child: float(np.linalg.norm(neutral[child] - neutral[p])) for child, p in NAO_PARENT.items()
    }
    spine = out.pop("CSH")
    lower, upper = human_lengths["MSP"], human_lengths["CSH"]
    out["MSP"] = spine * lower / (lower + upper)
    out["CSH"] = spine * upper / (lower + upper)
    return {k: out[k] for k in PARENT}


def resize_segments(
    centres: Mapping[str, np.ndarray],
    radii: Mapping[str, np.ndarray],
    old_lengths: Mapping[str, float],
    new_lengths: Mapping[str, float],
    parent: Mapping[str, str] = PARENT,
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Eq. 2: sphere centres and radii for new segment lengths.

    For each child j of parent i (parents first), ``redim = l'_ij / l_ij`` and
    ``o'_j = o'_i + redim (o_j - o_i)``, ``r'_j = redim r_j``. Writing the new centre from the
    parent's new centre is the translation of the whole chain below (Fig. 1, "trans").

    Args:
        centres: Label -> (n_classes, 3) [m]. radii: Label -> (n_classes,) [m].
        old_lengths, new_lengths: Child label -> segment length [m].
        parent: The tree; labels outside it are returned unchanged.

    Returns:
        New (centres, radii), same keys; the anchor's are unchanged.
    """
    new_centres = {k: np.array(v, dtype=float) for k, v in centres.items()}
    new_radii = {k: np.array(v, dtype=float) for k, v in radii.items()}
    for child, p in parent.items():
        redim = new_lengths[child] / old_lengths[child]
        new_centres[child] = new_centres[p] + redim * (centres[child] - centres[p])
        new_radii[child] = redim * np.asarray(radii[child], dtype=float)
    return new_centres, new_radii


def project_on_cap(direction, axis, cos_alpha) -> np.ndarray:
    """The unit vector of the cap ``{u : u . axis >= cos_alpha}`` nearest in angle to
    ``direction`` (all (n, 3), unit; cos_alpha (n,))."""
    along = np.sum(direction * axis, axis=1)
    across = direction - along[:, None] * axis
    norm = np.linalg.norm(across, axis=1)
    # exactly opposite the cap: every boundary point is as near; take a fixed one
    fallback, _ = perpendicular_basis(axis)
    across = np.where(
        norm[:, None] > 1e-12, across / np.where(norm > 0, norm, 1.0)[:, None], fallback
    )
    sin_alpha = np.sqrt(np.clip(1.0 - cos_alpha**2, 0.0, None))
    boundary = cos_alpha[:, None] * axis + sin_alpha[:, None] * across
    return np.where((along >= cos_alpha)[:, None], direction, boundary)


def remove_middle_joint(base, middle_centre, end_centre, end_radius, length):
    """Fig. 2: the end of a segment from ``base`` that replaces two, nearest the middle joint.

    Args:
        base: Position of joint j [m], (n, 3).
        middle_centre: Sphere centre of the removed joint j+1 [m], (n, 3).
        end_centre, end_radius: Sphere of joint j+2 [m], (n, 3) and (n,).
        length: ``l(j, j+1) + l(j+1, j+2)`` [m], the new segment's length.

    Returns:
        end: Position of j+2 [m], (n, 3), exactly ``length`` from ``base`` and in the
            (translated) sphere of j+2, with the segment ``base -> end`` as near
            ``middle_centre`` as that allows.
        translation: [m] (n, 3) applied to j+2's sphere (and to be applied to everything
            after it in the chain); 0 where the spheres already met.
    """
    base = np.asarray(base, dtype=float)
    end_centre = np.asarray(end_centre, dtype=float)
    axis, cos_alpha, reachable = reach_cap(base, end_centre, end_radius, length)
    # no intersection: slide the sphere along base->centre until its centre is at `length`
    distance = np.linalg.norm(end_centre - base, axis=1)
    translation = np.where(reachable[:, None], 0.0, (length - distance)[:, None] * axis)
    axis, cos_alpha, _ = reach_cap(base, end_centre + translation, end_radius, length)
    towards = np.asarray(middle_centre, dtype=float) - base
    norm = np.linalg.norm(towards, axis=1, keepdims=True)
    towards = np.where(norm > 0, towards / np.where(norm > 0, norm, 1.0), axis)
    return base + length * project_on_cap(towards, axis, cos_alpha), translation


def collinear_pair(
    rng: np.random.Generator,
    base: np.ndarray,
    sphere_a: tuple[np.ndarray, np.ndarray],
    length_a: float,
    sphere_b: tuple[np.ndarray, np.ndarray],
    length_b: float,
    attempts: int = DEFAULT_ATTEMPTS,
):
    """Eqs. 3-5: two segments from ``base`` along one line, ``a = base + l_a v``,
    ``b = base - l_b v``.

    Up to ``attempts`` directions ``v`` are drawn on a's cap, so each satisfies eq. 3
    (a in its sphere); the first that also puts b in its sphere (eq. 4) is kept. If none
    does, the one that puts b nearest its sphere is kept, b is computed by eq. 5, and the
    translation from b's sphere centre to b is returned, for the rest of b's chain. If a's
    sphere is out of reach, ``v`` points to its centre (as in
    :func:`dancebench.keyposes.synthesis.draw_segment`).

    Returns:
        a, b: Positions [m], (n, 3).
        translation: [m] (n, 3) for b's sphere and its chain; 0 where eq. 4 held.
        collinear_in_spheres: (n,) whether eq. 4 held.
    """
    (centre_a, radius_a), (centre_b, radius_b) = sphere_a, sphere_b
    axis, cos_alpha, reachable = reach_cap(base, centre_a, radius_a, length_a)
    v = sample_cap(rng, axis, cos_alpha, attempts)
    v = np.where(reachable[:, None, None], v, axis[:, None])
    b = base[:, None] - length_b * v
    miss = sphere_miss(b, centre_b[:, None], radius_b[:, None])
    ok = (miss <= _TOLERANCE) & reachable[:, None]
    choice = np.where(ok.any(axis=1), np.argmax(ok, axis=1), np.argmin(miss, axis=1))
    rows = np.arange(base.shape[0])
    v, b = v[rows, choice], b[rows, choice]
    held = ok[rows, choice]
    translation = np.where(held[:, None], 0.0, b - centre_b)
    return base + length_a * v, b, translation, held


def adapt_to_nao(
    tga,
    human_lengths: Mapping[str, float],
    seed: int = 0,
    *,
    attempts: int = DEFAULT_ATTEMPTS,
    robot_lengths: Mapping[str, float] | None = None,
) -> KeyPoses:
    """Key-poses of every metrical class, adapted to NAO's morphology (or another robot's:
    ``robot_lengths``, its length [m] of every segment of ``PARENT``, as
    :func:`dancebench.humanoid.adapt.segment_lengths` gives them).

    Eq. 2 resizes the spheres to :func:`nao_segment_lengths`; then, from the anchor, CSH by
    the MSP removal, the hip and shoulder pairs by eqs. 3-5, every other joint by eq. 1, each
    joint from its own random stream (:func:`dancebench.keyposes.synthesis.label_rng`).

    Args:
        tga: A :class:`dancebench.keyposes.tga.TGA` of the dancer (body frame, metres).
        human_lengths: The dancer's segment lengths [m]
            (:func:`dancebench.keyposes.synthesis.segment_lengths`).
        seed: Seed of the random streams.
        attempts: Directions drawn per joint and class.

    Returns:
        Key-poses with the labels of :data:`NAO_PARENT` (no MSP), NAO's segment lengths.

    Raises:
        RetargetError: a label or length is missing, or attempts < 1.
    """
    if attempts < 1:
        raise RetargetError(f"attempts must be >= 1, got {attempts!r}")
    check_tree(tga.labels, human_lengths, PARENT)
    lengths = nao_segment_lengths(human_lengths) if robot_lengths is None else robot_lengths
    centres, radii = resize_segments(*spheres(tga), human_lengths, lengths)
    below = children(NAO_PARENT)
    anchor = "CHIP"
    n = tga.n_classes
    points = {anchor: centres[anchor].copy()}
    inside = {anchor: np.ones(n, dtype=bool)}

    def translate(label: str, shift: np.ndarray) -> None:
        for k in (label, *descendants(label, NAO_PARENT)):
            centres[k] = centres[k] + shift

    def place(label: str) -> None:
        ahead = [(centres[c], radii[c], lengths[c]) for c in below.get(label, ())]
        points[label], inside[label] = draw_segment(
            label_rng(seed, label), points[NAO_PARENT[label]], (centres[label], radii[label]),
            lengths[label], ahead, attempts,
        )  # fmt: skip

    pairs = dict(COLLINEAR)
    for label, up in NAO_PARENT.items():
        if label in points:  # the second side of a collinear pair
            continue
        if label == "CSH":
            points["CSH"], shift = remove_middle_joint(
                points[up], centres[REMOVED_JOINT], centres["CSH"], radii["CSH"],
                lengths[REMOVED_JOINT] + lengths["CSH"],
            )  # fmt: skip
            translate("CSH", shift)
            inside["CSH"] = sphere_miss(points["CSH"], centres["CSH"], radii["CSH"]) <= _TOLERANCE
        elif label in pairs:
            other = pairs[label]
            points[label], points[other], shift, _ = collinear_pair(
                label_rng(seed, label), points[up], (centres[label], radii[label]),
                lengths[label], (centres[other], radii[other]), lengths[other], attempts,
            )  # fmt: skip
            translate(other, shift)
            for k in (label, other):
                inside[k] = sphere_miss(points[k], centres[k], radii[k]) <= _TOLERANCE
        else:
            place(label)
    order = (anchor, *NAO_PARENT)
    return KeyPoses({k: points[k] for k in order}, {k: inside[k] for k in order})


__all__ = [
    "COLLINEAR", "NAO_PARENT", "REMOVED_JOINT", "adapt_to_nao", "collinear_pair",
    "nao_segment_lengths", "project_on_cap", "remove_middle_joint", "resize_segments",
]  # fmt: skip
