"""Self-collision repair: key-poses (and the transitions between them) moved to the nearest
collision-free poses, on the shared pair list and the shared primitives.

Distance (:func:`pair_distances`): for every pair of :func:`dancebench.robots.nao.collision_pairs`,
a signed distance between the two links' primitives
(:data:`dancebench.robots.nao.description.GEOMETRY`: capsules for the trunk and limbs, boxes for
the feet, a sphere for the head), in numpy, vectorised over poses:

- capsule-capsule and capsule-sphere: the distance between the capsules' segments (a sphere's
  centre) minus the radii (exact, also when they overlap);
- capsule-box: the segment's signed distance to the box minus the radius (exact): the smallest
  of the endpoints' signed distances, the 12 segment-edge distances (a separated segment's
  nearest box point is on a face only where an endpoint or an edge does as well) and the
  signed distances at the breakpoints of the box's piecewise-linear interior distance along
  the segment (where the segment is inside, its deepest point is at one of them);
- box-box: the smallest of the vertex-to-box signed distances (both ways) and the 144
  edge-edge distances. For separated convex polyhedra the closest pair of features is a
  vertex and a face or two edges, so this is the exact distance. Two overlapping boxes have a
  vertex inside the other or an edge through it; for the latter, the signed distance of the
  middle of the edge's inside part is taken. So the value is negative exactly when the boxes
  overlap (it is then a depth estimate, not the exact penetration);
- sphere-box: the centre's signed distance to the box minus the radius (exact).

Repair (:func:`repair_collisions`): cyclic key-poses are changed as little as possible (sum of
squared joint changes over the joints allowed to move) so that every pair keeps
:data:`CLEARANCE` at every key-pose and along every transition. A transition of
:mod:`dancebench.retarget.trajectory` moves every joint on the straight joint-space segment between
its two key-poses (the sine only sets the pace), so it is sampled at :data:`PATH_SAMPLES` points of
that segment, whatever the tempo. The velocity limits between key-poses are kept as in
:mod:`dancebench.refine.optimise`. Solver: :func:`scipy.optimize.least_squares` (bounded by the
joint limits, finite-difference Jacobian with its sparsity), on the pairs that come within
:data:`WATCH` of touching; the result is checked on all pairs at :data:`CHECK_SAMPLES` points
per transition.

Positions in metres, NAO's torso frame; angles in radians.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import product

import numpy as np
from scipy import sparse
from scipy.optimize import least_squares

from dancebench.common.errors import RetargetError
from dancebench.common.rotations import cross
from dancebench.refine.variables import (
    LOWER,
    UPPER,
    VARIABLES,
    angles_of,
    before_after_similarity,
    keep_other_joints,
    step_limits,
    variables_of,
)
from dancebench.robots.nao import MIMIC, joint, joints_above
from dancebench.robots.nao.collision_pairs import collision_pairs
from dancebench.robots.nao.description import GEOMETRY
from dancebench.robots.nao.kinematics import link_poses

CLEARANCE = 0.015  # [m] the gap every pair keeps after repair (see the module docstring)
WATCH = 0.030  # [m] pairs closer than this anywhere are watched during the solve
PATH_SAMPLES = 9  # points inside each transition's segment checked during the solve
CHECK_SAMPLES = 41  # points per transition of the final check
MAX_ROUNDS = 3  # solve, check, watch the newly close pairs, solve again
MAX_NFEV = 200
#: Joints of the arms (the repair of balance-refined key-poses moves only these).
ARM_VARIABLES: tuple[str, ...] = tuple(v for v in VARIABLES if "Shoulder" in v or "Elbow" in v)
_W_CLEAR = 1e3  # per m of clearance missing, against rad of joint change
_W_STEP = 1e3  # per rad of step beyond the velocity limit

# --- geometry ----------------------------------------------------------------------------------
_SIGNS = np.array(list(product((-1.0, 1.0), repeat=3)))  # the 8 vertices of a unit box
_EDGES = np.array([(a, b) for a in range(8) for b in range(a + 1, 8)
                   if np.count_nonzero(_SIGNS[a] != _SIGNS[b]) == 1])  # fmt: skip


def _shape(link: str):
    (shape,) = GEOMETRY[link]
    return shape


_AXIS = {"x": 0, "y": 1, "z": 2}


def link_boxes(angles: Mapping[str, np.ndarray]) -> dict[str, tuple]:
    """Every collision primitive in the torso frame: ``link -> (kind, centre (n, 3) [m],
    rotation (n, 3, 3), size)``; size: half-extents (3,) [m] of a box, the radius [m] of a
    sphere, ``(radius [m], half-length [m] of the segment, axis index)`` of a capsule."""
    poses = link_poses(angles)
    out = {}
    for link in GEOMETRY:
        shape = _shape(link)
        rotation, position = poses[link]
        centre = position + rotation @ np.asarray(shape.center)
        if shape.kind == "box":
            size = np.asarray(shape.size) / 2
        elif shape.kind == "capsule":
            size = (shape.size[0], shape.size[1] / 2, _AXIS[shape.axis])
        elif shape.kind == "sphere":
            size = shape.size[0]
        else:
            raise RetargetError(f"{link}: no distance kernel for a {shape.kind}")
        out[link] = (shape.kind, centre, rotation, size)
    return out


def _segment(capsule):
    """A capsule's segment ends (n, 3) each and its radius [m]."""
    _, centre, rotation, (radius, half, axis) = capsule
    offset = rotation[:, :, axis] * half
    return centre - offset, centre + offset, radius


def _dot(a, b) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


def _norm(a) -> np.ndarray:
    return np.sqrt(_dot(a, a))


def _box_sd(local: np.ndarray, half) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance of points given in a box's frame (..., 3) to the box (half-extents),
    and its gradient (..., 3) in that frame."""
    d = np.abs(local) - half
    out = np.maximum(d, 0.0)
    outside = _norm(out)
    sign = np.where(local < 0, -1.0, 1.0)
    deepest = d.argmax(axis=-1)
    inside_grad = (np.arange(3) == deepest[..., None]) * sign
    grad = np.where((outside > 0)[..., None], out / np.where(outside > 0, outside, 1.0)[..., None]
                    * sign, inside_grad)  # fmt: skip
    return outside + np.minimum(d.max(axis=-1), 0.0), grad


def _to_local(points, centre, rotation):
    return np.einsum("nij,nki->nkj", rotation, points - centre[:, None, :])


def point_box_distance(points, centre, rotation, half) -> np.ndarray:
    """Signed distance [m] of ``points`` (n, k, 3) to boxes (centre (n, 3), rotation (n, 3,
    3), half-extents (3,)): negative inside."""
    return _box_sd(_to_local(points, centre, rotation), half)[0]


def _closest_on_segments(p0, p1, q0, q1):
    """Closest points of segments p0-p1 and q0-q1 (arrays (..., 3)), elementwise (Ericson,
    *Real-Time Collision Detection* 5.1.9)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f, c, b = _dot(d1, d1), _dot(d2, d2), _dot(d2, r), _dot(d1, r), _dot(d1, d2)
    denom = a * e - b * b
    ok = denom > 1e-18
    s = np.where(ok, np.clip((b * f - c * e) / np.where(ok, denom, 1.0), 0.0, 1.0), 0.0)
    t = (b * s + f) / e
    s = np.where(t < 0.0, np.clip(-c / a, 0.0, 1.0),
                 np.where(t > 1.0, np.clip((b - c) / a, 0.0, 1.0), s))  # fmt: skip
    t = np.clip(t, 0.0, 1.0)
    return p0 + d1 * s[..., None], q0 + d2 * t[..., None]


def segment_distances(p0, p1, q0, q1) -> np.ndarray:
    """Distance [m] between segments p0-p1 and q0-q1 (arrays (..., 3)), elementwise."""
    on_p, on_q = _closest_on_segments(p0, p1, q0, q1)
    return _norm(on_p - on_q)


def _inside_middles(p0, p1, centre, rotation, half):
    """The middle (n, k, 3) of the part of each segment (n, k, 3) inside the box, and whether
    there is one (n, k) (slab clipping)."""
    a = _to_local(p0, centre, rotation)
    d = _to_local(p1, centre, rotation) - a
    moving = np.abs(d) > 1e-15
    safe = np.where(moving, d, 1.0)
    t1, t2 = (-half - a) / safe, (half - a) / safe
    within = np.abs(a) <= half  # a segment parallel to a slab is in it or never
    low = np.where(moving, np.minimum(t1, t2), np.where(within, -np.inf, np.inf))
    high = np.where(moving, np.maximum(t1, t2), np.where(within, np.inf, -np.inf))
    enter, leave = np.maximum(low.max(axis=-1), 0.0), np.minimum(high.min(axis=-1), 1.0)
    hits = enter < leave
    t = np.where(hits, 0.5 * (np.minimum(enter, 1.0) + np.maximum(leave, 0.0)), 0.0)
    return p0 + (p1 - p0) * t[..., None], hits


def _point_candidates(points, box, flip: bool):
    """Candidates from points (n, k, 3) of one primitive against ``box`` of the other:
    distance (n, k), witness (n, k, 3) and the world gradient of the distance with respect to
    moving the first primitive (n, k, 3)."""
    _, centre, rotation, half = box
    sd, grad = _box_sd(_to_local(points, centre, rotation), half)
    grad = np.einsum("nij,nkj->nki", rotation, grad)
    return sd, points, -grad if flip else grad


def _box_box(box_a, box_b):
    """Distance (n,), witness points on A and B (n, 3) each and the unit direction g (n, 3)
    with d(distance) = g . (velocity of A at its witness - velocity of B at its witness)."""
    (_, ca, ra, ha), (_, cb, rb, hb) = box_a, box_b
    va = ca[:, None, :] + np.einsum("nij,kj->nki", ra, _SIGNS * ha)  # (n, 8, 3)
    vb = cb[:, None, :] + np.einsum("nij,kj->nki", rb, _SIGNS * hb)
    ea0, ea1 = va[:, _EDGES[:, 0]], va[:, _EDGES[:, 1]]  # (n, 12, 3)
    eb0, eb1 = vb[:, _EDGES[:, 0]], vb[:, _EDGES[:, 1]]
    n = len(ca)
    on_a, on_b = _closest_on_segments(ea0[:, :, None], ea1[:, :, None], eb0[:, None],
                                      eb1[:, None])  # fmt: skip
    on_a, on_b = on_a.reshape(n, -1, 3), on_b.reshape(n, -1, 3)
    gap = on_a - on_b
    edge = _norm(gap)
    toward = ca - cb  # any direction will do where two edges touch
    edge_dir = np.where((edge > 1e-12)[..., None], gap / np.maximum(edge, 1e-12)[..., None],
                        toward[:, None] / _norm(toward)[:, None, None])  # fmt: skip
    mids_a, hit_a = _inside_middles(ea0, ea1, cb, rb, hb)
    mids_b, hit_b = _inside_middles(eb0, eb1, ca, ra, ha)
    parts = [
        _point_candidates(va, box_b, False) + (None,),
        _point_candidates(vb, box_a, True) + (None,),
        (edge, on_a, edge_dir, on_b),
        _point_candidates(mids_a, box_b, False) + (None,),
        _point_candidates(mids_b, box_a, True) + (None,),
    ]
    distance = np.concatenate([p[0] if k not in (3, 4) else np.where(
        (hit_a, hit_b)[k - 3], p[0], np.inf) for k, p in enumerate(parts)], axis=1)  # fmt: skip
    witness_a = np.concatenate([p[1] for p in parts], axis=1)
    witness_b = np.concatenate([p[1] if p[3] is None else p[3] for p in parts], axis=1)
    direction = np.concatenate([p[2] for p in parts], axis=1)
    best = distance.argmin(axis=1)
    rows = np.arange(n)
    return distance[rows, best], witness_a[rows, best], witness_b[rows, best], direction[rows, best]


def _sphere_box(sphere, box, sphere_first: bool):
    _, centre, _, radius = sphere
    sd, points, grad = _point_candidates(centre[:, None], box, False)
    g = grad[:, 0] if sphere_first else -grad[:, 0]
    return sd[:, 0] - radius, points[:, 0], points[:, 0], g


def _unit(gap, fallback):
    """``gap`` (..., 3) normalised; ``fallback`` (..., 3) where the gap vanishes (any
    direction will do where two axes touch)."""
    length = _norm(gap)[..., None]
    safe = fallback / np.maximum(_norm(fallback), 1e-300)[..., None]
    return np.where(length > 1e-12, gap / np.maximum(length, 1e-12), safe)


def _capsule_capsule(capsule_a, capsule_b):
    p0, p1, ra = _segment(capsule_a)
    q0, q1, rb = _segment(capsule_b)
    on_a, on_b = _closest_on_segments(p0, p1, q0, q1)
    gap = on_a - on_b
    g = _unit(gap, capsule_a[1] - capsule_b[1] + [0.0, 0.0, 1e-9])
    return _norm(gap) - ra - rb, on_a, on_b, g


def _point_on_segment(point, p0, p1):
    """The point of segment p0-p1 (n, 3) nearest ``point`` (n, 3)."""
    d = p1 - p0
    t = np.clip(_dot(point - p0, d) / np.maximum(_dot(d, d), 1e-300), 0.0, 1.0)
    return p0 + d * t[..., None]


def _sphere_capsule(sphere, capsule, sphere_first: bool):
    _, centre, _, radius = sphere
    p0, p1, r = _segment(capsule)
    on = _point_on_segment(centre, p0, p1)
    gap = centre - on if sphere_first else on - centre
    g = _unit(gap, (centre - capsule[1]) * (1.0 if sphere_first else -1.0) + [0, 0, 1e-9])
    a, b = (centre, on) if sphere_first else (on, centre)
    return _norm(gap) - radius - r, a, b, g


def _breakpoints(p0, p1, centre, rotation, half):
    """Points (n, 15, 3) of segments p0-p1 where the box's interior signed distance,
    max_i (|x_i| - h_i) along the segment, has a kink: two terms equal (12) or a coordinate
    crossing 0 (3), clipped to the segment."""
    a = _to_local(p0[:, None], centre, rotation)[:, 0]  # (n, 3)
    d = _to_local(p1[:, None], centre, rotation)[:, 0] - a
    ts = []
    for i, j in ((0, 1), (0, 2), (1, 2)):
        for si in (-1.0, 1.0):
            for sj in (-1.0, 1.0):
                den = si * d[:, i] - sj * d[:, j]
                num = half[i] - half[j] - si * a[:, i] + sj * a[:, j]
                ts.append(np.where(np.abs(den) > 1e-15, num / np.where(np.abs(den) > 1e-15,
                                                                       den, 1.0), 0.0))  # fmt: skip
    for i in range(3):
        ts.append(np.where(np.abs(d[:, i]) > 1e-15, -a[:, i] / np.where(
            np.abs(d[:, i]) > 1e-15, d[:, i], 1.0), 0.0))  # fmt: skip
    t = np.clip(np.stack(ts, axis=1), 0.0, 1.0)  # (n, 15)
    return p0[:, None] + (p1 - p0)[:, None] * t[..., None]


def _capsule_box(capsule, box, capsule_first: bool):
    p0, p1, radius = _segment(capsule)
    _, cb, rb, hb = box
    vb = cb[:, None, :] + np.einsum("nij,kj->nki", rb, _SIGNS * hb)
    eb0, eb1 = vb[:, _EDGES[:, 0]], vb[:, _EDGES[:, 1]]  # (n, 12, 3)
    on_s, on_e = _closest_on_segments(p0[:, None], p1[:, None], eb0, eb1)
    gap = on_s - on_e
    edge = _norm(gap)
    edge_dir = _unit(gap, (p0 + p1)[:, None] / 2 - cb[:, None] + [0.0, 0.0, 1e-9])
    points = np.concatenate([np.stack([p0, p1], axis=1), _breakpoints(p0, p1, cb, rb, hb)],
                            axis=1)  # fmt: skip
    sd, witness, grad = _point_candidates(points, box, False)
    distance = np.concatenate([sd, edge], axis=1)
    on_capsule = np.concatenate([witness, on_s], axis=1)
    on_box = np.concatenate([witness, on_e], axis=1)
    direction = np.concatenate([grad, edge_dir], axis=1)
    best = distance.argmin(axis=1)
    rows = np.arange(len(cb))
    d, wa, wb, g = (distance[rows, best] - radius, on_capsule[rows, best], on_box[rows, best],
                    direction[rows, best])  # fmt: skip
    return (d, wa, wb, g) if capsule_first else (d, wb, wa, -g)


def _pair(boxes, a: str, b: str):
    box_a, box_b = boxes[a], boxes[b]
    kinds = (box_a[0], box_b[0])
    if kinds == ("sphere", "sphere"):
        raise RetargetError(f"no sphere-sphere distance for pair {a}-{b}")
    if kinds == ("capsule", "capsule"):
        return _capsule_capsule(box_a, box_b)
    if kinds == ("sphere", "capsule"):
        return _sphere_capsule(box_a, box_b, True)
    if kinds == ("capsule", "sphere"):
        return _sphere_capsule(box_b, box_a, False)
    if kinds == ("capsule", "box"):
        return _capsule_box(box_a, box_b, True)
    if kinds == ("box", "capsule"):
        return _capsule_box(box_b, box_a, False)
    if box_a[0] == "sphere":
        return _sphere_box(box_a, box_b, True)
    if box_b[0] == "sphere":
        return _sphere_box(box_b, box_a, False)
    return _box_box(box_a, box_b)


def primitive_distance(box_a, box_b) -> np.ndarray:
    """Signed distance (n,) [m] between two primitives in the form of :func:`link_boxes`
    (negative: overlapping); any two kinds but two spheres."""
    return _pair({"a": box_a, "b": box_b}, "a", "b")[0]


def _bound(box) -> float:
    """Radius [m] of the primitive's bounding sphere about its centre."""
    if box[0] == "box":
        return float(np.linalg.norm(box[3]))
    if box[0] == "capsule":
        return float(box[3][0] + box[3][1])
    return float(box[3])


def pair_distances(
    angles: Mapping[str, np.ndarray],
    pairs: Sequence[tuple[str, str]] | None = None,
    *,
    exact_below: float = np.inf,
) -> np.ndarray:
    """Signed distance (n, pairs) [m] between the primitives of each pair (module docstring);
    ``pairs`` default :func:`dancebench.robots.nao.collision_pairs`. Negative = overlapping.

    ``exact_below``: in a pose where a pair's bounding spheres are farther apart than this,
    the pair gets that lower bound (the gap between the spheres) instead of the exact
    distance (a distance above ``exact_below`` is then only known to be above it; the exact
    kernels run on the other poses alone).
    """
    pairs = collision_pairs() if pairs is None else pairs
    boxes = link_boxes(angles)
    out = []
    for a, b in pairs:
        gap = _norm(boxes[a][1] - boxes[b][1]) - _bound(boxes[a]) - _bound(boxes[b])
        near = gap <= exact_below
        if near.all():
            out.append(_pair(boxes, a, b)[0])
        elif not near.any():
            out.append(gap)
        else:
            some = {k: (boxes[k][0], boxes[k][1][near], boxes[k][2][near], boxes[k][3])
                    for k in (a, b)}  # fmt: skip
            distance = gap.copy()
            distance[near] = _pair(some, a, b)[0]
            out.append(distance)
    return np.stack(out, axis=1)




def pair_distances_and_jacobian(
    x: np.ndarray, pairs: Sequence[tuple[str, str]], moving: Sequence[str]
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`pair_distances` at variables ``x`` (n, 19) and its derivatives (n, pairs, m)
    [m/rad] with respect to the variables ``moving`` (names of :data:`VARIABLES`): the
    witness points' velocities along the separating direction."""
    angles = angles_of(x)
    poses = link_poses(angles)
    boxes = link_boxes(angles)
    column = {v: k for k, v in enumerate(moving)}
    n = len(x)
    distances, jac = np.zeros((n, len(pairs))), np.zeros((n, len(pairs), len(moving)))

    def velocity(link, point):  # (n, 3, m)
        out = np.zeros((n, 3, len(moving)))
        for name in joints_above(link):
            variable = MIMIC.get(name, name)
            if variable in column:
                j = joint(name)
                rotation, origin = poses[j.child]
                axis = rotation @ (np.asarray(j.axis) / np.linalg.norm(j.axis))
                out[:, :, column[variable]] += cross(axis, point - origin)
        return out

    for k, (a, b) in enumerate(pairs):
        d, on_a, on_b, g = _pair(boxes, a, b)
        distances[:, k] = d
        jac[:, k] = np.einsum("nc,ncm->nm", g, velocity(a, on_a) - velocity(b, on_b))
    return distances, jac


# --- repair ------------------------------------------------------------------------------------


def transition_poses(x: np.ndarray, samples: int) -> np.ndarray:
    """Variables (n, samples, 19) of ``samples`` points strictly inside each cyclic transition
    k -> k+1 of key-poses ``x`` (n, 19): the joint-space segment the trajectory follows."""
    s = (np.arange(samples) + 1.0) / (samples + 1.0)
    nxt = np.roll(x, -1, axis=0)
    return x[:, None, :] + (nxt - x)[:, None, :] * s[None, :, None]


def path_clearance(x: np.ndarray, samples: int, pairs=None) -> tuple[np.ndarray, np.ndarray]:
    """Signed distances at the key-poses (n, pairs) and along the transitions (n, samples,
    pairs) [m]."""
    n = len(x)
    on_path = transition_poses(x, samples).reshape(-1, x.shape[1])
    d = pair_distances(angles_of(np.concatenate([x, on_path])), pairs, exact_below=WATCH)
    return d[:n], d[n:].reshape(n, samples, -1)


@dataclass(frozen=True)
class CollisionRepair:
    """What the repair changed.

    Attributes:
        angles: All 26 joints -> (n,) [rad], collision-free key-poses and transitions.
        start: The key-poses before repair, same form.
        colliding_before / colliding_after: Key-poses whose pose or outgoing transition had
            an overlapping pair, before and after (tuples of indices).
        pairs_before: Pairs that overlapped anywhere before, as "a|b".
        pairs_after: Pairs still overlapping somewhere after (the repair could not separate
            them: the best poses found are returned, not an error).
        min_distance_m: Smallest signed distance over all pairs, key-poses and transitions
            after repair (checked at CHECK_SAMPLES points per transition).
        eq16_mm / start_eq16_mm: eq. 16 against the adapted key-poses (if given), per group.
        seconds: Wall time [s].
    """

    angles: dict[str, np.ndarray]
    start: dict[str, np.ndarray]
    colliding_before: tuple[int, ...]
    colliding_after: tuple[int, ...]
    pairs_before: tuple[str, ...]
    pairs_after: tuple[str, ...]
    min_distance_m: float
    eq16_mm: dict[str, np.ndarray]
    start_eq16_mm: dict[str, np.ndarray]
    seconds: float


def _colliding(x: np.ndarray, pairs) -> tuple[np.ndarray, np.ndarray]:
    """Per key-pose, whether it or its outgoing transition overlaps; and the pair mask."""
    at, along = path_clearance(x, CHECK_SAMPLES, pairs)
    worst = np.minimum(at, along.min(axis=1))  # (n, pairs)
    return (worst < 0).any(axis=1), worst


def collides(angles: Mapping[str, np.ndarray]) -> bool:
    """Whether any pair overlaps at a key-pose or along a transition of cyclic key-poses
    (joint -> (n,) [rad]), checked at :data:`CHECK_SAMPLES` points per transition."""
    return bool(_colliding(np.clip(variables_of(angles), LOWER, UPPER), collision_pairs())[0].any())


class _Problem:
    """Residuals and sparse Jacobian of the repair of all key-poses at once."""

    def __init__(self, start, moving, spacing, pairs):
        self.start, self.moving, self.pairs = start, moving, pairs
        self.names = [VARIABLES[k] for k in moving]
        self.n = len(start)
        self.limit = step_limits(spacing)[:, moving]
        self.s = (np.arange(PATH_SAMPLES) + 1.0) / (PATH_SAMPLES + 1.0)
        self._key, self._value = None, None

    def variables(self, flat):
        x = self.start.copy()
        x[:, self.moving] = flat.reshape(self.n, -1)
        return x

    def _evaluate(self, flat):
        if self._key is not None and np.array_equal(flat, self._key):
            return self._value
        n, m, p, k = self.n, len(self.moving), len(self.pairs), PATH_SAMPLES
        x = self.variables(flat)
        configs = np.concatenate([x, transition_poses(x, k).reshape(-1, x.shape[1])])
        d, jac = pair_distances_and_jacobian(configs, self.pairs, self.names)
        short = np.maximum(CLEARANCE - d, 0.0)
        active = -_W_CLEAR * jac * (short > 0)[..., None]  # (configs, p, m)
        moved = x[:, self.moving]
        step = np.roll(moved, -1, axis=0) - moved
        over = np.maximum(np.abs(step) - self.limit, 0.0)
        values = np.concatenate([(moved - self.start[:, self.moving]).ravel(),
                                 _W_CLEAR * short.ravel(), _W_STEP * over.ravel()])  # fmt: skip
        cols = np.arange(m)
        rows, cols_, vals = [np.arange(n * m)], [np.arange(n * m)], [np.ones(n * m)]
        # key-pose clearances: rows (pose, pair), columns of that pose
        r0 = n * m
        rows.append(r0 + np.repeat(np.arange(n * p), m))
        cols_.append((np.arange(n)[:, None, None] * m + cols).repeat(p, axis=1).ravel())
        vals.append(active[:n].ravel())
        # transition clearances: (pose, sample, pair), on poses k (1 - s) and k + 1 (s)
        r1 = r0 + n * p
        along = active[n:].reshape(n, k, p, m)
        here = (np.arange(n)[:, None, None, None] * m + cols) + np.zeros((1, k, p, 1), int)
        there = (
            ((np.arange(n) + 1) % n)[:, None, None, None] * m + cols + np.zeros((1, k, p, 1), int)
        )
        row = r1 + np.repeat(np.arange(n * k * p), m)
        weight = self.s[None, :, None, None]
        rows += [row, row]
        cols_ += [here.ravel(), there.ravel()]
        vals += [(along * (1.0 - weight)).ravel(), (along * weight).ravel()]
        # velocity: step k = moved[k+1] - moved[k]
        r2 = r1 + n * k * p
        g = _W_STEP * np.sign(step) * (over > 0)
        row = r2 + np.arange(n * m)
        rows += [row, row]
        cols_ += [np.arange(n * m), (((np.arange(n) + 1) % n)[:, None] * m + cols).ravel()]
        vals += [-g.ravel(), g.ravel()]
        matrix = sparse.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols_))),
            shape=(len(values), n * m),
        )
        self._key, self._value = flat.copy(), (values, matrix)
        return self._value

    def residuals(self, flat):
        return self._evaluate(flat)[0]

    def jacobian(self, flat):
        return self._evaluate(flat)[1]


def repair_collisions(
    keypose_angles: Mapping[str, np.ndarray],
    spacing_s: np.ndarray,
    *,
    joints: Sequence[str] = VARIABLES,
    target: Mapping[str, np.ndarray] | None = None,
) -> CollisionRepair:
    """The nearest collision-free versions of cyclic key-poses (module docstring).

    Args:
        keypose_angles: NAOqi joint -> (n,) [rad], within the joint limits.
        spacing_s: Time from key-pose k to k+1 [s], (n,) (velocity limits).
        joints: The variables (of :data:`dancebench.refine.optimise.VARIABLES`) the repair may move;
            :data:`ARM_VARIABLES` keeps balance-refined legs as they are.
        target: The adapted key-poses (label -> (n, 3) [m]) to report eq. 16 against.

    A collision left after :data:`MAX_ROUNDS` rounds is reported (``colliding_after``,
    ``pairs_after``, ``min_distance_m``), not raised: valid input always gives a dance.

    Raises:
        RetargetError: unknown joints.
    """
    begin = time.perf_counter()
    unknown = sorted(set(joints) - set(VARIABLES))
    if unknown:
        raise RetargetError(f"cannot move {', '.join(unknown)}; choose from {VARIABLES}")
    start = np.clip(variables_of(keypose_angles), LOWER, UPPER)
    n = len(start)
    spacing = np.broadcast_to(np.asarray(spacing_s, dtype=float), (n,)).copy()
    moving = np.array([VARIABLES.index(v) for v in joints])
    all_pairs = collision_pairs()
    hit_before, worst = _colliding(start, all_pairs)
    pairs_before = tuple(f"{a}|{b}" for (a, b), d in zip(all_pairs, worst.min(axis=0),
                                                         strict=True) if d < 0)  # fmt: skip
    problem = None
    x, watched = start, set()
    for _ in range(MAX_ROUNDS):
        _, worst = _colliding(x, all_pairs)
        nearest = worst.min(axis=0)
        if not (nearest < 0).any():
            break
        close = {pair for pair, d in zip(all_pairs, nearest, strict=True) if d < WATCH}
        if problem is not None and not close - watched:
            break  # nothing new to watch: another round would find the same answer
        watched |= close
        problem = _Problem(start, moving, spacing, sorted(watched))
        lower, upper = np.tile(LOWER[moving], n), np.tile(UPPER[moving], n)
        flat = np.clip(x[:, moving].ravel(), lower, upper)
        result = least_squares(problem.residuals, flat, jac=problem.jacobian,
                               bounds=(lower, upper), method="trf", tr_solver="lsmr",
                               max_nfev=MAX_NFEV)  # fmt: skip
        x = problem.variables(result.x)
    hit_after, worst = _colliding(x, all_pairs)
    angles, start_angles = angles_of(x), angles_of(start)
    keep_other_joints(angles, start_angles, keypose_angles)
    scores = before_after_similarity(target, angles, start_angles)
    return CollisionRepair(
        angles=angles,
        start=start_angles,
        colliding_before=tuple(int(k) for k in np.flatnonzero(hit_before)),
        colliding_after=tuple(int(k) for k in np.flatnonzero(hit_after)),
        pairs_before=pairs_before,
        pairs_after=tuple(f"{a}|{b}" for (a, b), d in zip(all_pairs, worst.min(axis=0),
                                                          strict=True) if d < 0),  # fmt: skip
        min_distance_m=float(worst.min()),
        eq16_mm=scores[0],
        start_eq16_mm=scores[1],
        seconds=time.perf_counter() - begin,
    )


__all__ = [
    "ARM_VARIABLES", "CLEARANCE", "CollisionRepair", "collides", "link_boxes", "pair_distances",
    "path_clearance", "point_box_distance", "repair_collisions", "segment_distances",
    "transition_poses",
]  # fmt: skip
