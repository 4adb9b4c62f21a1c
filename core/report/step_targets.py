"""The stepping dance's targets (issue 22), each against what this run measured: which hold,
and for those that do not, why - from the run's own numbers.

In every engine: no fall, no self-collision frame, no commanded limit frame, the CoP
:data:`COP_MARGIN_MM` inside the feet, slip in support within :data:`SLIP_MM`, the turn the
plan did not ask for within :data:`YAW_DEG`, single support for at least
:data:`SINGLE_SUPPORT` of the time where the dancer steps, touchdowns within
:data:`TIMING_MS` and :data:`PLACEMENT_MM` of the plan. Across the dance: the danced key-poses'
eq. 16 no further from the human than the paper's adapted ones, the legs moving at least
:data:`LEGS_RATIO` as much as in the paper's dance, :data:`KEPT_RATIO` of the dancer's
support changes kept. Pure functions of metrics.json.
"""

from __future__ import annotations

from dataclasses import dataclass

COP_MARGIN_MM = 5.0
SLIP_MM = 10.0
YAW_DEG = 5.0
SINGLE_SUPPORT = 0.15
TIMING_MS = 30.0
PLACEMENT_MM = 10.0
LEGS_RATIO = 0.5
KEPT_RATIO = 0.8
MIN_SINGLE_S = 0.25  # [s] the plan's shortest single support (dancebench.stepping.plan)
MIN_DOUBLE_S = 0.10  # [s] ... and double support between steps


@dataclass(frozen=True)
class Target:
    """One target on one engine (or across the dance: ``engine`` None)."""

    engine: str | None
    name: str
    wanted: str
    measured: float | int | None
    holds: bool | None  #: None: not measured (the engine did not run, no steps)
    why: str = ""


def _num(value) -> float | None:
    return None if value is None else float(value)


def _after_event(t: float, steps: list) -> str:
    """", 70 ms after the right foot's lift-off": the plan's last lift or touchdown at or
    before ``t`` [s] (``trajectory.steps.list``), "" when there is none."""
    events = [(float(s[key]), s["foot"], what) for s in steps
              for key, what in (("lift_s", "lift-off"), ("land_s", "touchdown"))
              if s.get(key) is not None and float(s[key]) <= t + 1e-9]  # fmt: skip
    if not events:
        return ""
    at, foot, what = max(events)
    return f", {1e3 * (t - at):.0f} ms after the {foot} foot's {what} (planned at {at:.2f} s)"


def _engine_targets(name: str, result: dict, metrics: dict) -> list[Target]:
    dynamic = result.get("dynamic")
    if result.get("status") != "ok" or not isinstance(dynamic, dict):
        return [Target(name, "measured", "the engine ran", None, None,
                       f"{result.get('status')}: {result.get('reason')}")]  # fmt: skip
    balance, steps = dynamic.get("balance") or {}, dynamic.get("steps") or {}
    refinement = metrics.get("refinement") or {}
    commanded = _num(refinement.get("zmp_margin_min_mm"))
    plan = (metrics.get("trajectory") or {}).get("steps") or {}
    out = []
    fell = bool(balance.get("fell"))
    out.append(Target(name, "falls", "0", int(fell), not fell,
                      f"fell at {balance.get('fall_time_s')} s" if fell else ""))  # fmt: skip
    collisions = (dynamic.get("self_collisions") or {}).get("frames", 0)
    out.append(Target(name, "self-collision frames", "0", collisions, collisions == 0))
    limits = dynamic.get("limits_commanded") or {}
    commanded_frames = limits.get("position_frames", 0) + limits.get("velocity_frames", 0)
    out.append(Target(name, "commanded limit frames", "0", commanded_frames,
                      commanded_frames == 0))  # fmt: skip
    cop = _num(balance.get("cop_margin_min_mm"))
    why = ""
    if cop is not None and cop < COP_MARGIN_MM:
        why = (f"the commanded whole-body ZMP stays {commanded:.1f} mm inside (the check): "
               "the engine's own contact and servo dynamics take the CoP closer"
               if commanded is not None and commanded >= COP_MARGIN_MM else
               "the commanded motion itself comes this close")  # fmt: skip
        when = _num(balance.get("cop_margin_min_s"))
        if when is not None:
            why += f", at {when:.2f} s{_after_event(when, plan.get('list') or [])}"
    out.append(Target(name, "CoP margin min [mm]", f">= {COP_MARGIN_MM:g}", cop,
                      None if cop is None else cop >= COP_MARGIN_MM, why))  # fmt: skip
    slips = [v for v in (balance.get("foot_slip_max_mm") or {}).values() if v is not None]
    slip = max(slips) if slips else None
    out.append(Target(name, "slip in support max [mm]", f"<= {SLIP_MM:g}", slip,
                      None if slip is None else slip <= SLIP_MM,
                      "the plan holds every support sole still: the engine's feet slide"))
    yaw = _num(balance.get("yaw_drift_deg"))
    out.append(Target(name, "turn not asked for [deg]", f"|.| <= {YAW_DEG:g}", yaw,
                      None if yaw is None else abs(yaw) <= YAW_DEG,
                      "the engine's NAO pivots on its soles; `dancebench sensitivity` tells "
                      "whether its contact settings decide it"))  # fmt: skip
    if plan.get("human"):
        double = _num(balance.get("double_support_fraction"))
        single = None if double is None else 1.0 - double
        out.append(Target(name, "single support (share of the time)",
                          f">= {SINGLE_SUPPORT:g}", single,
                          None if single is None else single >= SINGLE_SUPPORT,
                          "the plan held or merged the dancer's steps (below)"))  # fmt: skip
    if plan.get("list"):
        timing = _num(steps.get("timing_error_ms_max"))
        out.append(Target(name, "touchdown timing error max [ms]", f"<= {TIMING_MS:g}", timing,
                          None if timing is None else timing <= TIMING_MS,
                          "the swing sole comes down at rest, about 1 mm in its last 30 ms: "
                          "a sole tracked a millimetre high touches down that much later"))
        placement = _num(steps.get("placement_error_mm_max"))
        out.append(Target(name, "touchdown placement error max [mm]", f"<= {PLACEMENT_MM:g}",
                          placement, None if placement is None else placement <= PLACEMENT_MM,
                          "the foot slid or bounced at touchdown"))  # fmt: skip
        matched = steps.get("touchdowns", 0)
        out.append(Target(name, "touchdowns matched", f"{len(plan['list'])}", matched,
                          matched == len(plan["list"]),
                          "a planned touchdown had no sole contact within 0.15 s"))
    return out


def _dance_targets(metrics: dict) -> list[Target]:
    out = []
    rows = metrics.get("keyposes") or []
    if rows and all("danced" in r and "adapted" in r for r in rows):
        mean = {c: {g: sum(r[c][g] for r in rows) / len(rows) for g in ("arms", "legs", "total")}
                for c in ("danced", "adapted")}  # fmt: skip
        danced, adapted = mean["danced"]["total"], mean["adapted"]["total"]
        legs = mean["danced"]["legs"] - mean["adapted"]["legs"]
        arms = mean["danced"]["arms"] - mean["adapted"]["arms"]
        why = (f"legs {legs:+.0f} mm, arms {arms:+.0f} mm against adapted: the synthesised "
               "key-poses (eq. 1 draws each joint inside its sphere on its own) point the "
               "feet every which way, which the paper's angles follow with the feet in the "
               "air (it falls); NAO's soles stay flat on the floor and its steps within its "
               "footstep range")  # fmt: skip
        out.append(Target(None, "danced eq. 16 mean [mm]", f"<= adapted {adapted:.0f}", danced,
                          danced <= adapted, why))  # fmt: skip
    ratio = _num((metrics.get("trajectory") or {}).get("legs_motion_ratio"))
    if ratio is not None:
        out.append(Target(None, "legs motion ratio", f">= {LEGS_RATIO:g}", ratio,
                          ratio >= LEGS_RATIO,
                          "the paper's clamped trajectory swings the legs to every key-pose's "
                          "foot directions (and falls); the stepping dance moves them to step, "
                          "lean and bounce"))  # fmt: skip
    plan = (metrics.get("trajectory") or {}).get("steps")
    if isinstance(plan, dict) and plan.get("kept_ratio") is not None:
        meter = metrics.get("meter") or (metrics.get("inputs") or {}).get("meter") or {}
        bpm = meter.get("bpm")
        tempo = f" at {bpm:.0f} bpm (a half-beat {30.0 / bpm:.2f} s)" if bpm else ""
        why = (f"{plan.get('merged', 0)} merged, {plan.get('held', 0)} held: the dancer "
               f"changes support faster{tempo} than NAO's single support (>= "
               f"{MIN_SINGLE_S:g} s) and double support (>= {MIN_DOUBLE_S:g} s) allow, or "
               "the refinement held steps to pass its check (refinement.fallbacks)")
        out.append(Target(None, "support changes kept", f">= {KEPT_RATIO:g}",
                          float(plan["kept_ratio"]), plan["kept_ratio"] >= KEPT_RATIO, why))
    return out


def step_targets(metrics: dict) -> list[Target]:
    """Every target of the module docstring against ``metrics`` (a run's metrics.json); empty
    for a dance without steps (standing, paper)."""
    if not isinstance((metrics.get("trajectory") or {}).get("steps"), dict):
        return []
    out = []
    for name, result in (metrics.get("backends") or {}).items():
        out += _engine_targets(name, result, metrics)
    return out + _dance_targets(metrics)


def missed(targets: list[Target]) -> list[Target]:
    """The targets that do not hold (measured and failing)."""
    return [t for t in targets if t.holds is False]


def _shown(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.3g}" if abs(value) < 10 else f"{value:.0f}"
    return str(value)


def _verdict(target: Target) -> str:
    return {True: "ok", False: "MISSED", None: "not measured"}[target.holds]


def targets_section(metrics: dict) -> list:
    """The report's blocks: every target, where it holds, and why not where it does not."""
    from dancebench.report.document import Bullets, Heading, Paragraph, table

    targets = step_targets(metrics)
    if not targets:
        return []
    engines = list(dict.fromkeys(t.engine for t in targets if t.engine is not None))
    names = list(dict.fromkeys(t.name for t in targets if t.engine is not None))
    cell = {(t.engine, t.name): t for t in targets}
    rows = []
    for name in names:
        wanted = next(t.wanted for t in targets if t.name == name)
        row = [name, wanted]
        for engine in engines:
            t = cell.get((engine, name))
            row.append("-" if t is None else f"{_shown(t.measured)} {_verdict(t)}")
        rows.append(tuple(row))
    across = [(t.name, t.wanted, f"{_shown(t.measured)} {_verdict(t)}")
              for t in targets if t.engine is None]  # fmt: skip
    failing = missed(targets)
    blocks = [Heading(2, "The stepping dance's targets"),
              Paragraph(f"{len(targets) - len(failing)} of {len(targets)} targets hold"
                        + (": every one." if not failing else "; where one does not, why:")),
              table(("target", "wanted", *engines), rows)]  # fmt: skip
    if across:
        blocks.append(table(("across the dance", "wanted", "measured"), across))
    if failing:
        blocks.append(Bullets(tuple(f"**{t.name}**{' in ' + t.engine if t.engine else ''}: "
                                    f"{_shown(t.measured)} ({t.wanted}): {t.why}"
                                    for t in failing)))  # fmt: skip
    return blocks


__all__ = ["Target", "missed", "step_targets", "targets_section"]
