"""A still stance whose CoM is a chosen distance inside its support polygon, worked out by
hand, for the tests of the dance checks' balance margins."""

from __future__ import annotations

import numpy as np


def stance_with_margin(target_m: float) -> tuple[np.ndarray, float]:
    """The fallback stance (arms by the sides, knees bent, both soles flat, STANCE apart)
    with the torso moved back over the heels until the CoM is ``target_m`` inside the
    support polygon: (pose variables (1, 19) [rad], the margin worked out by hand [m]).

    Both soles flat, the left one's origin at the origin: the polygon is the rectangle of
    SOLE_CORNERS x from the heel to the toe, y from the right sole's outer edge to the left
    one's (:func:`com_from_left_sole` gives the CoM in those axes, the torso upright). Held
    still, the ZMP is the CoM's ground point, so it is as far inside."""
    from dancebench.refine.balance import STANCE
    from dancebench.refine.dance import pose_variables, safe_stance
    from dancebench.refine.path_balance import com_from_left_sole
    from dancebench.robots.nao.description import SOLE_CORNERS

    xs, ys = [c[0] for c in SOLE_CORNERS], [c[1] for c in SOLE_CORNERS]
    heel, toe, outer = min(xs), max(xs), max(ys)

    def pose(back):
        u = safe_stance()
        u[-3] -= back  # the torso's x from the left sole [m]
        x = pose_variables(u[None])
        com = com_from_left_sole(x)[0]
        margin = min(com[0] - heel, toe - com[0], outer - com[1], com[1] - (STANCE[1] - outer))
        return x, float(margin)

    low, high = 0.0, 0.12  # the margin falls as the torso goes back (outside at 0.12 m)
    assert pose(low)[1] > target_m > pose(high)[1]
    for _ in range(60):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if pose(middle)[1] > target_m else (low, middle)
    return pose(low)
