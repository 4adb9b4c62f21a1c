"""The report's content: every section as document blocks, from the metrics and the plots.

Sections, in order: the verdict, the measures per backend, balance, steps, joint limits,
Table 1, key-poses, the meter, cross-engine agreement, timings, inputs. A section whose data
the run lacks (one backend, one mode, a failed engine) says so instead of disappearing.
"""

from __future__ import annotations

import math

from dancebench.report import agreement_words, dance_words, robot_words, step_targets, verdict
from dancebench.report.document import Animation, Block, Bullets, Heading, Image, Paragraph, table
from dancebench.report.headline import HEADLINE, fmt, margin_text, percent, value
from dancebench.report.meter_section import meter_section
from dancebench.report.plots import Plots, measured_backends
from dancebench.report.run_info import input_blocks, timing_blocks

DYNAMIC_INTRO = (
    "Nothing forces the engines to agree in dynamic mode: each one's contact model, solver and "
    "servo realisation decide what NAO does with the same commands (see the fairness protocol "
    "under Inputs). Where they differ, most different first:"
)
GROUPS = ("arms", "legs", "total")  # Table 1's columns per comparison
MAX_VELOCITY_ROWS = 10  # velocity violations listed (the worst); the count says how many


def _image(plots: Plots, name: str) -> list:
    if name in plots.plots:
        plot = plots.plots[name]
        return [Image(plot.name, plot.title, plot.caption)]
    return [Paragraph(f"*No figure: {plots.missing.get(name, 'not drawn')}.*")]


def _not_measured(metrics: dict) -> list:
    rows = [f"**{n}** ({r['status']}): {r['reason']}" for n, r in metrics["backends"].items()
            if r["status"] != "ok"]  # fmt: skip
    return [Paragraph("Not (fully) measured:"), Bullets(tuple(rows))] if rows else []


def warning_blocks(metrics: dict) -> list:
    """The run's warnings (:mod:`dancebench.run.warnings`), each with its fix."""
    warnings = metrics.get("warnings") or []
    if not warnings:
        return []
    return [Bullets(tuple(f"**Warning**: {w['message']}. Fix: {w['fix']}." for w in warnings))]


def overview(metrics: dict) -> list:
    inputs, meter = metrics.get("inputs") or {}, metrics.get("meter") or {}
    mocap = (inputs.get("mocap") or {}).get("name", "?")
    trajectory = metrics.get("trajectory") or {}
    duration = trajectory.get("duration_s")
    backends = list(metrics["backends"])
    modes = list(inputs.get("modes", []))
    intro = (f"`{mocap}`, seed {inputs.get('seed')}, meter {meter.get('source')} at "
             f"{fmt(meter.get('bpm'))} bpm: {fmt(duration, 's')} of dance at "
             f"{fmt(trajectory.get('rate_hz'))} Hz, played by NAO in "
             f"{', '.join(backends) or 'no backend'}, {' and '.join(modes)} mode"
             f"{'s' if len(modes) > 1 else ''}.")  # fmt: skip
    if len(modes) == 1:
        intro += " Only this mode was run; the other's sections say so."
    if len(backends) == 1:
        intro += " Only one backend was run: the cross-engine comparison needs two."
    robot = robot_words.robot_name(metrics)
    dance = (Paragraph(robot_words.robot_sentence(metrics)) if robot != "nao" else
             Paragraph(dance_words.dance_sentence(
                 inputs, (metrics.get("refinement") or {}).get("method"))))  # fmt: skip
    blocks = [Heading(1, f"dancebench report: {mocap}"), *warning_blocks(metrics),
              dance, Paragraph(intro),
              Heading(2, "Can NAO dance it?"), Paragraph(verdict.overall(metrics))]  # fmt: skip
    blocks.append(Bullets(tuple(verdict.backend_sentence(n, r, duration)
                                for n, r in metrics["backends"].items())))  # fmt: skip
    rows = metrics.get("keyposes") or []
    said = [dance_words.similarity_sentence(rows, inputs),
            dance_words.legs_sentence(trajectory, inputs.get("dance"))]
    blocks += [Paragraph(t) for t in said if t]
    blocks.append(Paragraph(verdict.commanded_sentence(metrics)))
    blocks.append(Paragraph(dance_words.EQ16_DEFINITION))
    kinematic = (metrics.get("agreement") or {}).get("kinematic") or {}
    if kinematic.get("agree") is False:
        blocks.append(
            Paragraph(
                "**Warning: the engines disagree in kinematic mode, where they "
                "must agree** (see Cross-engine agreement)."
            )
        )
    return blocks


MODE_NOTES = {
    "kinematic": "Kinematic mode checks the engines' models and their self-collision "
    "detection: every commanded pose is set (not driven), and the pose measures compare the "
    "commanded pose with the positions of the joint frames the engine itself reports, so an "
    "engine that loaded the model wrongly shows a pose error here.",
    "dynamic": "Dynamic mode: gravity, floor contact and servos tracking the commanded angles. "
    "Pose, limit and self-collision measures are taken over the frames while NAO is upright "
    "(before a fall; n/a when it was down from the first frame). A reached angle counts as "
    "beyond its limit when more than 0.01 rad beyond it, a reached speed when more than "
    "0.05 rad/s beyond its limit (less is the engine holding the limit); a servo overshoot is "
    "a frame beyond a velocity limit where the commanded speed is within it: the servo, not "
    "the dance, went too fast.",
}


def _measured_frames(metrics: dict, names: list[str]) -> str:
    parts = []
    for name in names:
        block = metrics["backends"][name].get("dynamic")
        if not isinstance(block, dict):
            continue
        measured, frames = block.get("frames_measured"), block.get("frames")
        text = f"{name} {measured if measured is not None else frames} of {frames}"
        stopped = block.get("stopped_after_fall_s")
        if stopped is not None and block.get("stop_reason"):
            text += f" (the engine stopped at {fmt(stopped, 's')}, after the fall)"
        elif stopped is not None:
            text += f" (replay stopped at {fmt(stopped, 's')}, 1 s after the fall)"
        parts.append(text)
    return "Frames measured (upright) of the frames simulated: " + "; ".join(parts) + "."


def measures_section(metrics: dict, plots: Plots) -> list:
    blocks = [Heading(2, "Measures per backend"), *_image(plots, "measures")]
    blocks += _not_measured(metrics)
    names = measured_backends(metrics)
    duration = (metrics.get("trajectory") or {}).get("duration_s")
    for mode in metrics["inputs"]["modes"]:
        rows = [
            (
                h.label,
                h.unit,
                *[fmt(value(metrics["backends"][n].get(mode), h.key, duration)) for n in names],
            )
            for h in HEADLINE
            if mode in h.modes
        ]
        if names:
            blocks += [Heading(3, f"{mode.capitalize()} mode"), Paragraph(MODE_NOTES[mode]),
                       table(("measure", "unit", *names), rows, "ll" + "r" * len(names))]
            if mode == "dynamic":
                blocks.append(Paragraph(_measured_frames(metrics, names)))
    if "dynamic" not in metrics["inputs"]["modes"]:
        blocks.append(Paragraph("Dynamic mode was not run: no balance, tracking or fall measures."))
    return blocks


def balance_section(metrics: dict, plots: Plots) -> list:
    blocks = [
        Heading(2, "Balance: CoM and CoP over the support polygon"),
        *_image(plots, "balance"),
    ]
    kb = metrics.get("kinematic_balance") or {}
    blocks.append(table(
        ("commanded trajectory (no engine)", "value"),
        [("ZMP margin, min", margin_text(kb.get("zmp_margin_min_mm"),
                                          kb.get("zmp_outside_fraction"), kb.get("samples"))),
         ("ZMP outside the support polygon", fmt(100 * (kb.get("zmp_outside_fraction") or 0), "%")),
         ("CoM margin, min", margin_text(kb.get("com_margin_min_mm"),
                                          kb.get("com_outside_fraction"), kb.get("samples"))),
         ("CoM outside the support polygon", fmt(100 * (kb.get("com_outside_fraction") or 0), "%")),
         ("single support", fmt(100 * (kb.get("single_support_fraction") or 0), "%"))],
    ))  # fmt: skip
    rows = []
    for name, result in metrics["backends"].items():
        dynamic = result.get("dynamic")
        b = dynamic.get("balance") if isinstance(dynamic, dict) else None
        if not b:
            continue
        down = b.get("fell") and b.get("fall_time_s") == 0  # no upright frame to measure over

        def over_upright(number, scale=1.0, down=down):
            return "n/a" if down or number is None else fmt(scale * number)

        slip = b.get("foot_slip_max_mm") or {}
        rows.append((name, f"{b['fall_time_s']:.2f}" if b.get("fell") else "no",
                     over_upright(b.get("com_margin_min_mm")),
                     over_upright(b.get("com_outside_fraction"), 100),
                     over_upright(b.get("cop_margin_min_mm")),
                     over_upright(b.get("cop_outside_fraction"), 100),
                     over_upright(b.get("double_support_fraction"), 100),
                     f"{over_upright(slip.get('left'))} / {over_upright(slip.get('right'))}",
                     f"{fmt(b.get('floor_force_mean_N'))} / {fmt(b.get('weight_N'))}",
                     fmt(None if b.get("torso_tilt_max_rad") is None
                         else math.degrees(b["torso_tilt_max_rad"]))))  # fmt: skip
    if rows:
        blocks += [Paragraph("Dynamic mode; margins, slip and support are taken over the frames "
                             "before a fall (n/a: the robot was down from the first frame)."),
                   table(("backend", "fell at [s]", "CoM margin min [mm]", "CoM outside [%]",
                          "CoP margin min [mm]", "CoP outside [%]", "double support [%]",
                          "slip L / R [mm]", "floor force / weight [N]", "tilt max [deg]"),
                         rows)]  # fmt: skip
    else:
        blocks.append(Paragraph("No dynamic run: only the commanded trajectory's balance."))
    return blocks


def steps_section(metrics: dict, plots: Plots) -> list:
    """The stepping dance's plan and what each engine made of it (none for other dances)."""
    steps = (metrics.get("trajectory") or {}).get("steps")
    if not isinstance(steps, dict):
        return []
    kept = steps.get("kept_ratio")
    blocks = [Heading(2, "Steps: the plan and each engine's touchdowns"), *_image(plots, "steps"),
              Paragraph(
                  f"The dancer's metrical representation makes {steps['human']} support "
                  f"changes (a foot lifting or landing) over the dance; the plan keeps "
                  f"{steps['planned']}" + (f" ({percent(kept)})" if kept is not None else "")
                  + f" in {len(steps.get('list') or [])} steps, {steps['merged']} merged into a "
                  f"longer flight, {steps.get('held', 0)} held on both feet (a single support "
                  "shorter than 0.25 s, or a touchdown off the beat grid). Touchdowns are "
                  "matched to each engine's sole contact; placement is where the foot landed "
                  "relative to the other foot, against the plan.")]  # fmt: skip
    rows = []
    for name, result in metrics["backends"].items():
        dynamic = result.get("dynamic")
        if not isinstance(dynamic, dict):
            continue
        s, b = dynamic.get("steps") or {}, dynamic.get("balance") or {}
        rows.append((name, f"{s.get('touchdowns', 0)} / {len(steps.get('list') or [])}",
                     fmt(s.get("timing_error_ms_max")), fmt(s.get("placement_error_mm_max")),
                     fmt(b.get("yaw_drift_deg")),
                     fmt(max((v for v in (b.get("foot_slip_max_mm") or {}).values()
                              if v is not None), default=None))))  # fmt: skip
    if rows:
        blocks.append(table(("backend", "touchdowns matched", "timing error max [ms]",
                             "placement error max [mm]", "turn not asked for [deg]",
                             "slip in support max [mm]"), rows))  # fmt: skip
    return blocks


def joints_section(metrics: dict, plots: Plots) -> list:
    blocks = [Heading(2, "Joint angles against their limits"), *_image(plots, "joints")]
    trajectory = metrics.get("trajectory") or {}
    clamped = trajectory.get("limit_violations") or []
    if clamped:
        blocks += [Paragraph("Key-pose angles the retargeting asked for beyond NAO's limits, "
                             "clamped before the trajectory was built:"),
                   table(("joint", "bound", "limit [rad]", "worst excess [rad]", "key-poses"),
                         [(v["joint"], v["bound"], fmt(v["limit"]), fmt(v["worst"]),
                           ", ".join(str(k + 1) for k in v.get("frames", [])))
                          for v in clamped], "llrrl")]  # fmt: skip
    else:
        blocks.append(Paragraph("No key-pose angle was beyond NAO's limits."))
    fast = sorted(trajectory.get("velocity_violations") or [],
                  key=lambda v: v["peak"] - v["limit"], reverse=True)  # fmt: skip
    if fast:
        shown = fast[:MAX_VELOCITY_ROWS]
        more = f" (the {len(shown)} worst of {len(fast)})" if len(fast) > len(shown) else ""
        blocks += [Paragraph(f"Commanded joint speeds beyond NAO's velocity limits{more}; the "
                             "servos cannot follow these:"),
                   table(("joint", "limit [rad/s]", "peak [rad/s]", "samples beyond"),
                         [(v["joint"], fmt(v["limit"]), fmt(v["peak"]),
                           v.get("n_intervals", len(v.get("intervals", []))))
                          for v in shown])]  # fmt: skip
    return blocks


def keypose_section(metrics: dict, plots: Plots) -> list:
    rows = metrics.get("keyposes") or []
    blocks = [Heading(2, "Similarity per key-pose (the paper's Table 1)")]
    if not rows:
        return blocks + [Paragraph("The run has no key-pose table.")]
    comparisons = [k for k in rows[0] if k != "pose"]
    columns = [(c, g) for c in comparisons for g in GROUPS]
    header = ["pose"] + [f"{c.replace('_', '-')} {g}" for c, g in columns]
    body = [[str(r["pose"])] + [fmt(r[c][g]) for c, g in columns] for r in rows]
    mean = {c: {g: sum(r[c][g] for r in rows) / len(rows) for g in GROUPS} for c in comparisons}
    body.append(["mean"] + [fmt(mean[c][g]) for c, g in columns])
    text = (
        "Pose error (eq. 16, defined under Can NAO dance it?) in mm between each adapted "
        "key-pose and NAO's pose: from the angles extracted from it (adapted, the paper's "
        "method), NAO's neutral pose (neutral), and the angles extracted from the key-pose "
        "synthesised without adaptation (non-adapted). Lower is closer."
    )
    if robot_words.robot_name(metrics) != "nao":
        text = robot_words.keypose_text(metrics)
    elif "danced" in comparisons:
        text += (" Danced: the key-poses the trajectory actually dances, after every "
                 "refinement of this run (see the top of the report).")  # fmt: skip
    else:
        column = dance_words.danced_column(rows, metrics.get("inputs") or {})
        text += (" The trajectory dances key-poses refined after these (balance, collision "
                 "repair), which this table does not have." if column is None else
                 f" The trajectory dances the {column.replace('_', '-')} key-poses.")
    if "optimised" in comparisons:
        text += (
            " Optimised: angles chosen to minimise eq. 16 itself within NAO's joint and "
            "velocity limits (`dancebench.refine.optimise`), beyond the paper."
        )
    if "danced" in comparisons and "adapted" in mean:
        text += (
            " Danced: the key-poses the trajectory plays "
            f"(dance: {metrics['inputs'].get('dance', 'paper')})"
            f"{_refinement_words(metrics, mean)}."
        )
    if "adapted" in mean and "neutral" in mean and mean["adapted"]["total"] > 0:
        gain = mean["neutral"]["total"] / mean["adapted"]["total"] - 1
        text += (
            f" The neutral pose is {percent(gain)} further away than the adapted one on "
            "average (the paper, on its Samba data: about 135 %)."
        )
    if "non_adapted" in mean:
        better = sum(r["adapted"]["total"] < r["non_adapted"]["total"] for r in rows)
        text += f" Adapted beats non-adapted on {better} of {len(rows)} key-poses (total)."
    return blocks + [
        Paragraph(text),
        table(header, body),
        *_image(plots, "keypose_similarity"),
        Heading(2, "Key-poses"),
        *_image(plots, "keyposes"),
    ]


def _refinement_words(metrics: dict, mean: dict) -> str:
    """What the refinement cost or gained against the adapted (and optimised) columns, and
    any self-collision it left."""
    danced = mean["danced"]["total"]
    words = f"; total {fmt(danced - mean['adapted']['total'])} mm against adapted"
    if "optimised" in mean:
        words += f", {fmt(danced - mean['optimised']['total'])} mm against optimised"
    left = ((metrics.get("refinement") or {}).get("collisions_left") or {})
    if left.get("pairs"):
        words += (f"; self-collision left at key-poses {', '.join(map(str, left['keyposes']))}"
                  f" ({', '.join(left['pairs'])}, {fmt(left['depth_mm'])} mm short)")
    return words


def _agreement_table(result: dict):
    names = result.get("backends", [])
    rows = []
    for key, entry in result.get("measures", {}).items():
        values = entry["values"]
        cells = []
        for b in names:
            v = values.get(b)
            if isinstance(v, dict):
                cells.append(f"{len(v)} pairs")
            elif isinstance(v, list):
                cells.append(", ".join(map(str, v)) or "none")
            elif isinstance(v, bool):
                cells.append("yes" if v else "no")
            elif v is None:
                cells.append("none")
            else:
                cells.append(fmt(v) if agreement_words.is_number(v) else str(v))
        spread = entry.get("spread")
        agrees = {True: "yes", False: "**no**", None: ""}[entry.get("agree")]
        if entry.get("agree") is None:
            relative = agreement_words.relative_spread(values)
            agrees = "" if relative is None else percent(relative)
        rows.append((f"`{key}`", *cells, "" if spread is None else fmt(spread), agrees))
    return rows


def agreement_section(metrics: dict) -> list:
    blocks: list[Block] = [Heading(2, "Cross-engine agreement")]
    agreement = metrics.get("agreement") or {}
    if not agreement:
        return blocks + [Paragraph("No agreement data in this run.")]
    for mode, result in agreement.items():
        words = (agreement_words.kinematic_sentences(result) if mode == "kinematic"
                 else agreement_words.dynamic_sentences(result))  # fmt: skip
        blocks.append(Heading(3, f"{mode.capitalize()} mode"))
        if mode == "kinematic" or len(words) == 1:
            blocks.append(Paragraph(words[0]))
            words = words[1:]
        else:
            blocks.append(Paragraph(DYNAMIC_INTRO))
        if words:
            blocks.append(Bullets(tuple(words)))
        names = result.get("backends", [])
        if len(names) >= 2:
            last = "agrees" if mode == "kinematic" else "relative spread"
            blocks.append(table(("measure", *names, "spread", last), _agreement_table(result),
                                "l" + "r" * (len(names) + 2)))  # fmt: skip
    return blocks


def watch_section(animation: dict | None) -> list:
    blocks = [Heading(2, "Watch NAO dance")]
    if animation is None:
        return blocks + [Paragraph("The run has no trajectory to show.")]
    return blocks + [Paragraph(
        "Left, the commanded dance (torso held upright, lowest sole on the floor); then what "
        "each engine's NAO did with it (dynamic mode, placed by its recorded torso pose; "
        "kinematic mode when that is all the run has). `dancebench video` renders the same as "
        "an MP4."), Animation(animation)]  # fmt: skip


def report_blocks(metrics: dict, plots: Plots, render_s: float | None,
                  animation: dict | None = None) -> list:
    """Every block of the report, in order; ``animation``: the 3-D view's payload. The
    report of a robot other than NAO names it wherever it says NAO
    (:func:`dancebench.report.robot_words.renamed`)."""
    robot = robot_words.robot_name(metrics)
    if robot != "nao":
        from dancebench.robots.registry import robot as model

        files = ("`metrics.json`: every measure (timings in their own block); `metrics.csv`: "
                 "the same, flat", "`series.npz`: the time series these figures are drawn from",
                 f"`trajectory.csv`: time and the {len(model(robot).joints)} commanded joint "
                 "angles", "`plots/*.png`: the figures of report.md; report.html embeds them")
        return robot_words.renamed(_blocks(metrics, plots, render_s, animation, files),
                                   model(robot).title)  # fmt: skip
    return _blocks(metrics, plots, render_s, animation)


def _blocks(metrics: dict, plots: Plots, render_s: float | None, animation: dict | None,
            files: tuple[str, ...] | None = None) -> list:
    return [
        *overview(metrics),
        *watch_section(animation),
        *measures_section(metrics, plots),
        *balance_section(metrics, plots),
        *steps_section(metrics, plots),
        *step_targets.targets_section(metrics),
        *joints_section(metrics, plots),
        *keypose_section(metrics, plots),
        *meter_section(metrics, plots),
        *agreement_section(metrics),
        *timing_blocks(metrics, render_s),
        *input_blocks(metrics),
        Heading(2, "Files in this folder"),
        Bullets(files or (
            "`metrics.json`: every measure (timings in their own block); `metrics.csv`: "
            "the same, flat",
            "`series.npz`: the time series these figures are drawn from",
            "`trajectory.csv`: time and the 26 commanded NAOqi joint angles",
            "`naoqi.json` + `play_on_nao.py`: the dance for a real NAO",
            "`plots/*.png`: the figures of report.md; report.html embeds them",
        )),  # fmt: skip
    ]
