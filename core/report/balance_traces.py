"""Balance traces for the report: CoM and CoP against the support polygon, frame by frame.

The measures (:mod:`dancebench.measures.recording`) keep only minima and fractions; the report
draws the whole story, rebuilt from the run's series with the measures' own rules (feet in contact
as :func:`dancebench.measures.recording.feet_in_contact` decides, CoP smoothed over the same
window). Positions in metres, world frame (z up) for a dynamic run; for the commanded
trajectory, the torso frame with the torso held upright and the lowest sole on the floor, as
:func:`dancebench.retarget.kinematic_balance.kinematic_balance` does. Pure functions on arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dancebench.common import balance
from dancebench.measures.recording import FEET, feet_in_contact, smoothing_window
from dancebench.robots import kinematics
from dancebench.robots.model import RobotModel
from dancebench.robots.nao.description import MODEL as NAO

# The margin plot needs no more points than it has pixels, and convex hulls are a Python loop
# per frame: the traces are computed on every k-th frame to stay within the report's budget.
MAX_MARGIN_FRAMES = 400


@dataclass(frozen=True)
class BalanceTrace:
    """One run's balance over time, on frames ``times`` (T,) [s]."""

    label: str  #: e.g. "mujoco dynamic", "commanded"
    times: np.ndarray  #: (T,) [s]
    com_xy: np.ndarray  #: (T, 2) [m] ground projection of the centre of mass
    pressure_xy: np.ndarray  #: (T, 2) [m] smoothed CoP (dynamic) or whole-body ZMP (commanded)
    pressure_name: str  #: "CoP" or "ZMP"
    polygons: list  #: T convex hulls (H, 2) [m]; empty (0, 2) when no foot is on the floor
    com_margin: np.ndarray  #: (T,) [m] signed, positive inside; -inf without a polygon
    pressure_margin: np.ndarray  #: (T,) [m] the same for the CoP / ZMP
    fall_time_s: float | None  #: when the robot fell (dynamic), None if it did not


def _angles(q: np.ndarray, model: RobotModel = NAO) -> dict[str, np.ndarray]:
    return dict(zip(model.joint_names, np.asarray(q).T, strict=True))


def _stride(n: int) -> int:
    return max(1, -(-n // MAX_MARGIN_FRAMES))


def dynamic_trace(series: dict, name: str, fall_time_s: float | None,
                  model: RobotModel = NAO) -> BalanceTrace | None:  # fmt: skip
    """The trace of backend ``name``'s dynamic run from the run's ``series``; None without one."""
    prefix = f"{name}.dynamic."
    if prefix + "times" not in series or len(series[prefix + "times"]) == 0:
        return None
    times = np.asarray(series[prefix + "times"])
    window = smoothing_window(times)
    keep = slice(None, None, _stride(len(times)))
    torso = kinematics.sole_corners(model, _angles(np.asarray(series[prefix + "q"]), model))
    rotation = np.asarray(series[prefix + "base_rotation"])
    position = np.asarray(series[prefix + "base_position"])
    corners = np.stack(
        [position[:, None] + np.einsum("tij,tkj->tki", rotation, torso[f]) for f in FEET], axis=1
    )  # (T, feet, 4, 3), world
    in_contact = feet_in_contact(np.asarray(series[prefix + "foot_force"]), corners, window,
                                 model.total_mass)  # fmt: skip
    cop = balance.smooth(series[prefix + "cop"], window)[:, :2]
    times, in_contact, cop, corners = times[keep], in_contact[keep], cop[keep], corners[keep]
    com = np.asarray(series[prefix + "com"])[keep, :2]
    # Support and margins only while upright: a fallen robot's "support" is its back.
    upright = len(times) if fall_time_s is None else int(np.searchsorted(times, fall_time_s))
    polygons = []
    if upright:
        polygons = balance.support_polygons(corners[:upright], in_contact[:upright])
    polygons += [np.empty((0, 2))] * (len(times) - upright)
    return BalanceTrace(
        label=f"{name} dynamic",
        times=times,
        com_xy=com,
        pressure_xy=cop,
        pressure_name="CoP",
        polygons=polygons,
        com_margin=balance.margins(com, polygons),
        pressure_margin=balance.margins(cop, polygons),
        fall_time_s=fall_time_s,
    )


def commanded_trace(times: np.ndarray, q: np.ndarray, model: RobotModel = NAO) -> BalanceTrace:
    """The commanded trajectory's CoM and whole-body ZMP (torso upright, lowest sole on the
    floor; :func:`dancebench.retarget.kinematic_balance.commanded_zmp`, the one metrics.json's
    ``kinematic_balance`` reports): what any engine would face before physics has a say."""
    from dancebench.retarget.kinematic_balance import commanded_zmp, floor_contact

    times, q = np.asarray(times), np.asarray(q)
    angles = _angles(q, model)
    corners, floor, on_floor = floor_contact(angles, model)
    com = kinematics.com_position(model, angles).reshape(len(times), 3)
    zmp = commanded_zmp(times, angles, floor, on_floor, model)  # needs every frame
    keep = slice(None, None, _stride(len(times)))
    polygons = balance.support_polygons(corners[keep], on_floor[keep])
    return BalanceTrace(
        label="commanded",
        times=times[keep],
        com_xy=com[keep, :2],
        pressure_xy=zmp[keep],
        pressure_name="ZMP",
        polygons=polygons,
        com_margin=balance.margins(com[keep, :2], polygons),
        pressure_margin=balance.margins(zmp[keep], polygons),
        fall_time_s=None,
    )


def stepping_trace(times: np.ndarray, q: np.ndarray, model: RobotModel = NAO) -> BalanceTrace:
    """The commanded trajectory of a stepping dance of ``model``: its CoM and whole-body ZMP on
    the floating base the commanded angles make with the floor
    (:func:`dancebench.stepping.check.commanded_motion`, world frame), against the soles on
    the floor."""
    from dancebench.stepping.check import commanded_motion

    times, q = np.asarray(times), np.asarray(q)
    base, com, zmp = commanded_motion(times, q, model)
    keep = slice(None, None, _stride(len(times)))
    polygons = balance.support_polygons(base.corners[keep], base.on_floor[keep])
    return BalanceTrace(
        label="commanded",
        times=times[keep],
        com_xy=com[keep, :2],
        pressure_xy=zmp[keep],
        pressure_name="ZMP",
        polygons=polygons,
        com_margin=balance.margins(com[keep, :2], polygons),
        pressure_margin=balance.margins(zmp[keep], polygons),
        fall_time_s=None,
    )
