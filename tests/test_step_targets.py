"""The report's stepping targets (issue 22) judged from metrics worked out by hand: each target
holds or not exactly at its bound, and a missed one says why."""

from __future__ import annotations

import copy

from dancebench.report.document import Bullets
from dancebench.report.step_targets import missed, step_targets, targets_section


def metrics() -> dict:
    """A run whose every target holds with a little to spare."""
    engine = {"status": "ok", "dynamic": {
        "balance": {"fell": False, "fall_time_s": None, "cop_margin_min_mm": 5.2,
                    "foot_slip_max_mm": {"left": 0.5, "right": 9.9}, "yaw_drift_deg": -4.9,
                    "double_support_fraction": 0.8},
        "steps": {"touchdowns": 2, "timing_error_ms_max": 29.0, "placement_error_mm_max": 9.0},
        "self_collisions": {"frames": 0},
        "limits_commanded": {"position_frames": 0, "velocity_frames": 0}}}  # fmt: skip
    return {
        "backends": {"pybullet": engine, "mujoco": copy.deepcopy(engine)},
        "refinement": {"zmp_margin_min_mm": 16.0},
        "trajectory": {"legs_motion_ratio": 0.51, "steps": {
            "human": 10, "planned": 8, "kept_ratio": 0.8, "merged": 1, "held": 1,
            "list": [{"foot": "left"}, {"foot": "right"}]}},
        "keyposes": [{"adapted": {"arms": 10.0, "legs": 20.0, "total": 30.0},
                      "danced": {"arms": 12.0, "legs": 18.0, "total": 30.0}},
                     {"adapted": {"arms": 10.0, "legs": 20.0, "total": 30.0},
                      "danced": {"arms": 10.0, "legs": 20.0, "total": 29.0}}],
        "meter": {"bpm": 120.0},
    }  # fmt: skip


def test_every_target_holds_just_inside_its_bound():
    targets = step_targets(metrics())
    assert targets and not missed(targets)
    names = {t.name for t in targets}
    assert {"CoP margin min [mm]", "turn not asked for [deg]", "danced eq. 16 mean [mm]",
            "legs motion ratio", "support changes kept", "single support (share of the time)",
            "touchdown timing error max [ms]"} <= names  # fmt: skip
    assert sum(t.engine == "mujoco" for t in targets) == sum(t.engine == "pybullet"
                                                             for t in targets)  # fmt: skip


def test_each_target_is_missed_just_beyond_its_bound():
    cases = [
        (("backends", "mujoco", "dynamic", "balance", "cop_margin_min_mm"), 4.9,
         "CoP margin min [mm]"),
        (("backends", "mujoco", "dynamic", "balance", "yaw_drift_deg"), -5.1,
         "turn not asked for [deg]"),
        (("backends", "mujoco", "dynamic", "balance", "double_support_fraction"), 0.86,
         "single support (share of the time)"),
        (("backends", "mujoco", "dynamic", "steps", "timing_error_ms_max"), 30.5,
         "touchdown timing error max [ms]"),
        (("backends", "mujoco", "dynamic", "steps", "placement_error_mm_max"), 10.1,
         "touchdown placement error max [mm]"),
        (("backends", "mujoco", "dynamic", "steps", "touchdowns"), 1, "touchdowns matched"),
        (("trajectory", "legs_motion_ratio"), 0.49, "legs motion ratio"),
        (("trajectory", "steps", "kept_ratio"), 0.79, "support changes kept"),
    ]  # fmt: skip
    for path, value, name in cases:
        m = metrics()
        node = m
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
        failing = missed(step_targets(m))
        assert [(t.engine, t.name) for t in failing] == [
            ("mujoco" if path[0] == "backends" else None, name)], (path, failing)
        assert failing[0].why


def test_a_fall_slip_and_the_eq16_target():
    m = metrics()
    m["backends"]["pybullet"]["dynamic"]["balance"].update(fell=True, fall_time_s=3.2)
    m["backends"]["pybullet"]["dynamic"]["balance"]["foot_slip_max_mm"]["left"] = 10.5
    m["keyposes"][1]["danced"]["total"] = 31.5  # mean 30.75 > 30
    failing = {(t.engine, t.name): t for t in missed(step_targets(m))}
    assert set(failing) == {("pybullet", "falls"), ("pybullet", "slip in support max [mm]"),
                            (None, "danced eq. 16 mean [mm]")}  # fmt: skip
    assert "3.2 s" in failing[("pybullet", "falls")].why
    assert failing[(None, "danced eq. 16 mean [mm]")].measured == 30.75
    assert "legs -1 mm, arms +1 mm" in failing[(None, "danced eq. 16 mean [mm]")].why


def test_a_cop_short_of_its_margin_blames_the_engine_only_when_the_command_had_margin():
    m = metrics()
    m["backends"]["mujoco"]["dynamic"]["balance"]["cop_margin_min_mm"] = 2.0
    assert "engine's own" in missed(step_targets(m))[0].why
    m["refinement"]["zmp_margin_min_mm"] = 3.0
    assert "commanded motion itself" in missed(step_targets(m))[0].why


def test_a_cop_short_of_its_margin_names_when_and_the_plan_event_before_it():
    """The minimum's time against the plan worked out by hand: the last event at or before
    it (a touchdown at 1.0 s, not the lift at 1.2 s after it; the lift exactly at 0.9 s when
    it is 0.9 s), in ms."""
    m = metrics()
    m["trajectory"]["steps"]["list"] = [
        {"foot": "left", "lift_s": 0.5, "land_s": 1.0},
        {"foot": "right", "lift_s": 1.2, "land_s": 1.5}]  # fmt: skip
    balance = m["backends"]["mujoco"]["dynamic"]["balance"]
    balance.update(cop_margin_min_mm=2.0, cop_margin_min_s=1.07)
    why = missed(step_targets(m))[0].why
    assert why.endswith("at 1.07 s, 70 ms after the left foot's touchdown (planned at 1.00 s)")
    balance["cop_margin_min_s"] = 1.2
    assert missed(step_targets(m))[0].why.endswith("0 ms after the right foot's lift-off "
                                                   "(planned at 1.20 s)")  # fmt: skip
    balance["cop_margin_min_s"] = 0.3  # before any step: the time alone
    assert missed(step_targets(m))[0].why.endswith("at 0.30 s")


def test_no_targets_for_a_dance_without_steps_and_the_section_lists_the_misses():
    m = metrics()
    m["trajectory"]["steps"] = None
    assert step_targets(m) == [] and targets_section(m) == []
    m = metrics()
    m["trajectory"]["legs_motion_ratio"] = 0.2
    blocks = targets_section(m)
    bullets = [b for b in blocks if isinstance(b, Bullets)]
    assert len(bullets) == 1 and "legs motion ratio" in bullets[0].items[0]
