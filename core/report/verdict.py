"""The report's opening answer: can NAO dance it, engine by engine, and why not.

A backend "dances it" when, in dynamic mode, NAO stays upright for the whole dance without a
self-collision; everything else the measures show (tracking error, limits, margins) is said
but does not decide. The commanded trajectory's own balance (no engine involved) comes with
it, since a trajectory whose ZMP leaves the feet cannot be danced by any engine.
"""

from __future__ import annotations

from dancebench.report.headline import FAR_OUTSIDE_MM, fmt, percent

#: [deg] a turn of the base the plan did not ask for, beyond this, is said (a stand that turns
#: 42 degrees on the spot is not "upright" and nothing more)
TURN_WORTH_SAYING_DEG = 5.0


def backend_sentence(name: str, result: dict, duration_s: float | None) -> str:
    """One line about one backend: its status, then what its dynamic run shows."""
    status, reason = result.get("status"), result.get("reason")
    if status == "unavailable":
        return f"**{name}**: not run, unavailable: {reason}"
    head = f"**{name}**: " + (f"failed ({reason}); " if status == "failed" else "")
    dynamic = result.get("dynamic")
    if not isinstance(dynamic, dict):
        kinematic = result.get("kinematic")
        if isinstance(kinematic, dict) and kinematic.get("pose"):
            pose = kinematic["pose"]["eq16_mean_mm"]["total"]
            return head + (
                f"kinematic mode only: its model reaches the commanded poses within a pose "
                f"error of {fmt(pose, 'mm')}; no dynamic run, so balance is not known."
            )
        return head + "no measures."
    parts = []
    balance = dynamic.get("balance") or {}
    if balance.get("fell"):
        when = balance.get("fall_time_s")
        parts.append("falls at the very first frame of the dance (it went down while settling "
                     "into the first pose)" if when == 0 else f"falls at {fmt(when, 's')}"
                     + (f" of {fmt(duration_s, 's')}" if duration_s else ""))  # fmt: skip
        if dynamic.get("stop_reason"):
            parts.append(f"the engine stopped at {fmt(dynamic.get('stopped_after_fall_s'), 's')}"
                         f", after the fall ({dynamic['stop_reason']}): a fallen robot "
                         "flailing, measured up to there, not an engine failure")  # fmt: skip
    elif balance:
        parts.append(
            f"stays upright for the whole dance; CoM margin at least "
            f"{fmt(balance.get('com_margin_min_mm'), 'mm')}"
        )
    turn = balance.get("yaw_drift_deg")
    if isinstance(turn, int | float) and abs(turn) > TURN_WORTH_SAYING_DEG:
        parts.append(f"turns {fmt(abs(turn), 'deg')} {'left' if turn > 0 else 'right'} on the "
                     "spot that the dance did not ask for")  # fmt: skip
    frames = dynamic.get("frames_measured", dynamic.get("frames")) or 0
    while_up = "" if not balance.get("fell") else " while upright"
    if not frames:
        parts.append("no upright frame, so no pose, limit or self-collision measure")
    collisions = dynamic.get("self_collisions") or {}
    if collisions.get("frames"):
        parts.append(
            f"self-collides in {_frames(collisions['frames'], frames)}{while_up} "
            f"(deepest {fmt(collisions.get('max_depth_mm'), 'mm')})"
        )
    limits = dynamic.get("limits_reached") or {}
    if limits.get("position_frames"):
        parts.append(f"goes beyond a position limit by more than 0.01 rad in "
                     f"{_frames(limits['position_frames'], frames)}{while_up} (worst "
                     f"{limits['position_worst_joint']}, "
                     f"{fmt(limits['position_worst_rad'], 'rad')} beyond)")  # fmt: skip
    overshoot = limits.get("velocity_overshoot_frames")
    if overshoot:
        parts.append(f"its servos overshoot a velocity limit the command stays within in "
                     f"{_frames(overshoot, frames)}{while_up} (a servo overshoot, not the "
                     "dance asking too much)")  # fmt: skip
    pose = (dynamic.get("pose") or {}).get("eq16_mean_mm", {})
    if pose:
        parts.append(f"tracks the commanded poses{while_up} with a pose error of "
                     f"{fmt(pose.get('total'), 'mm')} (total, mean)")  # fmt: skip
    danced = balance and not balance.get("fell") and not collisions.get("frames")
    verdict = "dances it: " if danced else "does not dance it: "
    return head + verdict + "; ".join(parts) + "."


#: legs moving less than this fraction of the paper's dance (legs_motion_ratio) are "almost
#: still": the dance is then danced with the arms
LEGS_STILL = 0.5
TURN_NOTED_DEG = 5.0  #: [deg] a turn the plan did not ask for that the verdict names


def _frames(count: int, of: int) -> str:
    """``count`` frames of ``of`` as words and a percentage that agree with each other."""
    return f"{count} of {of} frames ({percent(count / of)})" if of else f"{count} frames"


def overall(metrics: dict) -> str:
    """One sentence over every backend with a dynamic run."""
    dynamic = {n: r["dynamic"] for n, r in metrics["backends"].items()
               if isinstance(r.get("dynamic"), dict)}  # fmt: skip
    if not dynamic:
        return (
            "No backend ran in dynamic mode, so this run cannot say whether NAO keeps its "
            "balance; the kinematic results say whether it can reach the poses."
        )
    upright = [n for n, d in dynamic.items() if not (d.get("balance") or {}).get("fell")]
    clean = [n for n in upright if not (dynamic[n].get("self_collisions") or {}).get("frames")]
    if clean:
        inputs = metrics.get("inputs") or {}
        dances: dict[str | None, str] = {"refined": "the refined dance",
                                         "standing": "the standing dance"}  # fmt: skip
        what = dances.get(
            inputs.get("dance"), "the refined dance" if inputs.get("balance") or inputs.get(
                "retarget") == "optimised" or inputs.get("repair_collisions") else "it")
        text = f"NAO dances {what} upright and without self-collision in {', '.join(clean)}."
        turned = [f"{n} {abs(t):.0f} deg" for n, t in
                  ((n, (dynamic[n].get("balance") or {}).get("yaw_drift_deg")) for n in clean)
                  if isinstance(t, float) and abs(t) >= TURN_NOTED_DEG]  # fmt: skip
        if turned:
            text += (" It turns on the spot where the plan does not ask it to: "
                     + ", ".join(turned) + ".")  # fmt: skip
        steps = (metrics.get("trajectory") or {}).get("steps")
        ratio = (metrics.get("trajectory") or {}).get("legs_motion_ratio")
        if isinstance(steps, dict) and steps.get("planned"):
            text += (f" It steps at the beat: {steps['planned']} of the dancer's "
                     f"{steps['human']} support changes kept.")  # fmt: skip
        elif isinstance(ratio, float) and ratio < LEGS_STILL:
            text += (f" But its legs move only {percent(ratio)} as much as in the paper's "
                     "dance: it stands on both feet and dances mostly with its arms.")
        elif inputs.get("balance"):
            text += (" The legs were changed for balance (both soles on the floor), so this "
                     "says little about the human dance's leg movement; see the similarity "
                     "below.")  # fmt: skip
        return text
    if upright:
        return (
            f"NAO stays upright in {', '.join(upright)} but collides with itself; in no "
            "engine does it dance cleanly."
        )
    return "**No engine keeps NAO upright through this dance.**"


def _worst(margin_mm: float | None) -> str:
    """The worst margin [mm], or "far outside" where it is no distance on the feet's scale."""
    if margin_mm is not None and margin_mm < FAR_OUTSIDE_MM:
        return "far outside: more than 100 mm beyond the soles"
    return fmt(margin_mm, "mm")


def commanded_sentence(metrics: dict) -> str:
    """The commanded trajectory's balance and limits, before any engine."""
    kb = metrics.get("kinematic_balance") or {}
    trajectory = metrics.get("trajectory") or {}
    clamped = trajectory.get("limit_violations") or []
    fast = trajectory.get("velocity_violations") or []
    text = (f"The commanded trajectory itself (torso held upright, lowest sole on the floor, no "
            f"engine): its whole-body ZMP is outside the support polygon "
            f"{percent(kb.get('zmp_outside_fraction'))} of the time (at worst "
            f"{_worst(kb.get('zmp_margin_min_mm'))}), the CoM projection "
            f"{percent(kb.get('com_outside_fraction'))}; it stands on one foot "
            f"{percent(kb.get('single_support_fraction'))} of the time.")  # fmt: skip
    if clamped:
        text += f" {len(clamped)} key-pose angle bounds were exceeded and clamped to NAO's limits"
        text += f"; {len(fast)} joints exceed their velocity limit." if fast else "."
    elif fast:
        text += f" {len(fast)} joints exceed their velocity limit."
    return text
