"""Balance geometry shared by refinement, measures and reports: support polygons, margins,
centre of pressure, kinematic ZMP, falls.

Pure functions on numpy arrays, vectorised over frames where the geometry allows. Positions in
metres, z-up; the horizontal plane is xy. A *margin* is the signed distance from a point to
the support polygon's boundary: positive inside, negative outside [m].
"""

from __future__ import annotations

import numpy as np

GRAVITY = 9.81  # [m/s^2]
FALL_TILT = np.radians(50.0)  # [rad] torso z axis this far from vertical = fallen
FALL_HEIGHT_RATIO = 0.6  # torso origin below this fraction of its standing height = fallen
#: of the weight: a foot (dynamic mode) or the floor (the commanded ZMP) carrying less than
#: this is not in contact
CONTACT_FRACTION = 0.02


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (H, 2) of 2-D ``points`` (N, 2) (Andrew's monotone chain)."""
    pts = np.unique(np.asarray(points, dtype=float), axis=0)
    if len(pts) <= 2:
        return pts

    def half(sequence) -> list[np.ndarray]:
        chain: list[np.ndarray] = []
        for p in sequence:
            while len(chain) >= 2 and _cross(chain[-2], chain[-1], p) <= 0:
                chain.pop()
            chain.append(p)
        return chain

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def signed_margin(point: np.ndarray, hull: np.ndarray) -> float:
    """Signed distance [m] from 2-D ``point`` to the boundary of convex polygon ``hull``
    (counter-clockwise): positive inside, negative outside; -inf for an empty polygon."""
    if len(hull) == 0 or not np.isfinite(point).all():
        return -np.inf
    if len(hull) == 1:
        return -float(np.linalg.norm(point - hull[0]))
    a, b = hull, np.roll(hull, -1, axis=0)
    edge = b - a
    length = np.linalg.norm(edge, axis=1)
    t = np.clip(np.einsum("ij,ij->i", point - a, edge) / np.maximum(length**2, 1e-300), 0, 1)
    distance = float(np.linalg.norm(a + t[:, None] * edge - point, axis=1).min())
    if len(hull) < 3:
        return -distance
    inside = np.all(edge[:, 0] * (point[1] - a[:, 1]) - edge[:, 1] * (point[0] - a[:, 0]) >= 0)
    return distance if inside else -distance


def margins(points: np.ndarray, polygons: list[np.ndarray]) -> np.ndarray:
    """Signed margins (T,) [m] of 2-D ``points`` (T, 2) in ``polygons`` (T hulls),
    vectorised over frames (:func:`signed_margin` is the one-point reference): distances of
    ``points`` (T, 2) to convex ``polygons`` (T hulls (H, 2), counter-clockwise), positive
    inside, -inf without a polygon or a finite point.

    Hulls are padded to a common size by repeating their last vertex: the zero-length edges
    this adds pass the inside test and are never nearer than the vertex they sit on.
    """
    points = np.asarray(points, dtype=float)
    out = np.full(len(points), -np.inf)
    size = max((len(h) for h in polygons), default=0)
    if size == 0:
        return out
    a = np.zeros((len(polygons), size, 2))
    count = np.array([len(h) for h in polygons])
    for k, hull in enumerate(polygons):
        if len(hull):
            a[k, : len(hull)], a[k, len(hull) :] = hull, hull[-1]
    b = np.concatenate([a[:, 1:], a[:, :1]], axis=1)
    # the wrap-around edge of a padded hull runs from the repeated last vertex to the first
    last = np.maximum(count - 1, 0)
    rows = np.arange(len(polygons))
    b[rows, last] = a[rows, 0]
    edge, rel = b - a, points[:, None, :] - a
    t = np.clip(np.einsum("tij,tij->ti", rel, edge) / np.maximum(
        np.einsum("tij,tij->ti", edge, edge), 1e-300), 0.0, 1.0)  # fmt: skip
    distance = np.linalg.norm(rel - t[..., None] * edge, axis=2).min(axis=1)
    inside = np.all(edge[..., 0] * rel[..., 1] - edge[..., 1] * rel[..., 0] >= 0, axis=1)
    signed = np.where(inside & (count >= 3), distance, -distance)
    valid = (count > 0) & np.isfinite(points).all(axis=1)
    out[valid] = signed[valid]
    return out


def support_polygons(sole_corners: np.ndarray, in_contact: np.ndarray) -> list[np.ndarray]:
    """Convex hulls (xy) of the sole corners of the feet in contact, per frame.

    ``sole_corners`` (T, feet, 4, 3) [m]; ``in_contact`` (T, feet) bool. A frame whose
    corners in contact are those of the frame before within a nanometre (a planted foot)
    reuses its hull.
    """
    hulls: list[np.ndarray] = []
    previous = None
    for corners, contact in zip(sole_corners, in_contact, strict=True):
        pts = corners[contact].reshape(-1, 3)[:, :2]
        # (np.allclose(rtol=0, atol=1e-9) without its per-call overhead, ~10x: NaN not close)
        if previous is not None and pts.shape == previous.shape and bool(
                (np.abs(pts - previous) <= 1e-9).all()):  # fmt: skip
            hulls.append(hulls[-1])
            continue
        hulls.append(convex_hull(pts) if len(pts) else np.empty((0, 2)))
        previous = pts
    return hulls


def centre_of_pressure(points: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """Centre of pressure (3,) [m] of contact ``points`` (K, 3) with normal ``forces`` (K,) [N];
    NaN without force."""
    total = float(np.sum(forces))
    if total <= 0.0:
        return np.full(3, np.nan)
    return (forces[:, None] * points).sum(axis=0) / total


def smooth(values: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average over ``window`` frames along axis 0, ignoring NaN frames.

    Per-step centres of pressure from rigid contacts jump between corners; a short window
    (tens of milliseconds) shows where the pressure really is.
    """
    values = np.asarray(values, dtype=float)
    if window <= 1 or len(values) == 0:
        return values.copy()
    valid = np.isfinite(values)
    filled = np.where(valid, values, 0.0).reshape(len(values), -1)
    counted = valid.reshape(len(values), -1).astype(float)
    # Window sums from cumulative sums, clipped at both ends: unlike np.convolve(..., "same")
    # this keeps every frame when the signal is shorter than the window (a robot that fell
    # in its first samples). Frame k averages k - before ... k + after, as "same" centres it.
    after = (window - 1) // 2
    before = window - 1 - after
    k = np.arange(len(values))
    high = np.minimum(k + after + 1, len(values))
    low = np.maximum(k - before, 0)

    def window_sums(x: np.ndarray) -> np.ndarray:
        cumulative = np.concatenate((np.zeros((1, x.shape[1])), np.cumsum(x, axis=0)))
        return cumulative[high] - cumulative[low]

    sums, counts = window_sums(filled), window_sums(counted)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(counts > 0.5, sums / np.maximum(counts, 1.0), np.nan)
    return out.reshape(values.shape)


def cart_table_zmp(com: np.ndarray, times: np.ndarray, floor_z: np.ndarray | float) -> np.ndarray:
    """Zero-moment point (T, 2) [m] of the cart-table model from a CoM trajectory (T, 3) [m].

    p = c_xy - (c_z - floor_z) / g * c_xy'' with the CoM acceleration by finite differences.
    """
    com = np.asarray(com, dtype=float)
    if len(com) < 3:
        return com[:, :2].copy()
    acceleration = np.gradient(np.gradient(com[:, :2], times, axis=0), times, axis=0)
    height = com[:, 2] - np.asarray(floor_z, dtype=float)
    return com[:, :2] - (height / GRAVITY)[:, None] * acceleration


def torso_tilt(base_rotation: np.ndarray) -> np.ndarray:
    """Angle (T,) [rad] between the torso's z axis and the world's vertical."""
    return np.arccos(np.clip(np.asarray(base_rotation)[:, 2, 2], -1.0, 1.0))


def fall_index(base_rotation: np.ndarray, base_height: np.ndarray, standing_height: float):
    """First frame at which the robot has fallen, or None.

    Fallen: torso tilt beyond ``FALL_TILT`` (50 deg), or torso origin below
    ``FALL_HEIGHT_RATIO`` (60 %) of its standing height.
    """
    fallen = (torso_tilt(base_rotation) > FALL_TILT) | (
        np.asarray(base_height) < FALL_HEIGHT_RATIO * standing_height
    )
    hits = np.flatnonzero(fallen)
    return int(hits[0]) if len(hits) else None


def foot_slip(sole_centres: np.ndarray, in_contact: np.ndarray) -> np.ndarray:
    """Largest horizontal travel (feet,) [m] of each sole centre during one contact phase.

    ``sole_centres`` (T, feet, 3), ``in_contact`` (T, feet): a foot that stays on the floor
    should not move; anything it does move while loaded is slip.
    """
    worst = np.zeros(sole_centres.shape[1])
    for foot in range(sole_centres.shape[1]):
        start = None
        for k, contact in enumerate(in_contact[:, foot]):
            if contact and start is None:
                start = k
            elif contact:
                travel = np.linalg.norm(sole_centres[k, foot, :2] - sole_centres[start, foot, :2])
                worst[foot] = max(worst[foot], travel)
            else:
                start = None
    return worst
