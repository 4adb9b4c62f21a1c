"""A humanoid's dance from the TGA: adapted key-poses, solved angles, the beat trajectory.

:func:`robot_dance` is the pipeline's step for a robot other than NAO
(:func:`dancebench.run.pipeline.prepare_dance` with ``robot`` set): eqs. 1-5 with the robot's
lengths (:func:`dancebench.humanoid.adapt.adapt_to_robot`), the key-poses solved from eq. 16
standing, balanced through the transitions (:func:`dancebench.humanoid.solve.solve_keyposes`),
and sec. 3.3's sine interpolation on the beat grid
(:func:`dancebench.retarget.trajectory.keypose_trajectory`). Its Table 1 has the two
comparisons that need no analytic retargeting: the robot in its neutral pose and in the
key-pose it dances.
"""

from __future__ import annotations

import numpy as np

from dancebench.humanoid.adapt import adapt_to_robot
from dancebench.humanoid.solve import RobotKeyposes, solve_keyposes
from dancebench.refine.dance import spacing_range
from dancebench.retarget.trajectory import DanceTrajectory, keypose_trajectory
from dancebench.robots.model import RobotModel


def robot_dance(model: RobotModel, tga, human_lengths, meter, duration_s: float, seed: int,
                roundoff=None):  # fmt: skip
    """(key-poses adapted to ``model``, :class:`RobotKeyposes`, :class:`DanceTrajectory`) of
    the dancer's TGA on ``meter`` over ``duration_s`` [s]. ``roundoff`` perturbs the adapted
    key-poses (``baseline --spread``), as NAO's."""
    keyposes = adapt_to_robot(model, tga, human_lengths, seed)
    if roundoff is not None:
        keyposes = roundoff.keyposes(keyposes)
    solved = solve_keyposes(model, keyposes.points, spacing_range(meter, duration_s)[:, 0])
    trajectory = keypose_trajectory(solved.angles, meter, duration_s, robot=model)
    return keyposes, solved, trajectory


def robot_table(solved: RobotKeyposes) -> list[dict]:
    """Table-1 rows of a robot without the analytic retargeting: eq. 16 [mm] per group of its
    neutral pose and of the key-pose it dances, per key-pose (``pose`` counts from 1)."""
    def groups(scores, k):
        return {g: float(v[k]) for g, v in scores.items()}

    n = len(next(iter(solved.eq16_mm.values())))
    return [{"pose": k + 1, "neutral": groups(solved.neutral_eq16_mm, k),
             "danced": groups(solved.eq16_mm, k)} for k in range(n)]  # fmt: skip


def robot_refinement_record(solved: RobotKeyposes, trajectory: DanceTrajectory) -> dict:
    """metrics.json ``refinement`` of a humanoid's dance (method ``humanoid``)."""
    def mean(scores):
        return {g: round(float(np.mean(v)), 3) for g, v in scores.items()}

    return {
        "method": "humanoid",
        "eq16_neutral_mm": mean(solved.neutral_eq16_mm),
        "eq16_after_mm": mean(solved.eq16_mm),
        "closer_than_neutral": int(np.sum(solved.eq16_mm["total"]
                                          < solved.neutral_eq16_mm["total"])),
        "keyposes": int(len(solved.eq16_mm["total"])),
        "com_offset_max_mm": round(1e3 * float(np.linalg.norm(solved.com_offset_m,
                                                              axis=1).max()), 3),
        "feet_error_max_mm": round(1e3 * solved.feet_error_m, 6),
        "zmp_margin_min_mm": round(1e3 * solved.zmp_margin_m, 3),
        "zmp_margin_target_mm": round(1e3 * solved.zmp_margin_target_m, 3),
        "foot_share_min": round(solved.foot_share, 6),
        "turning_max_Nm": round(solved.turning_Nm, 6),
        "turning_limit_Nm": round(solved.turning_limit_Nm, 6),
        "clearance_min_mm": round(1e3 * solved.clearance_min_m, 3),
        "step_excess_max_rad": round(solved.step_excess_rad, 9),
        "velocity_violations": len(trajectory.velocity_violations),
    }  # fmt: skip
