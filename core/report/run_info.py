"""The report's closing sections: where the time went, and what the run was made from."""

from __future__ import annotations

from dancebench.report.document import Heading, Paragraph, Table, table
from dancebench.report.headline import fmt

WALL_TARGET = 1.5  # issue 6: the default run's wall time over the engines' own step time


def timing_blocks(metrics: dict, render_s: float | None) -> list:
    """Wall time against the engines' step time, and each backend's timings."""
    timings = metrics.get("timings") or {}
    wall, step = timings.get("wall_s"), timings.get("engine_step_s")
    ratio = timings.get("wall_over_engine_step")
    # a run stops its clock once the figures are drawn (write_results): this wall time is the
    # terminal's and metrics.json's
    whole = timings.get("wall_includes_report")
    when = ("the whole command, up to this report's text (its figures included); the terminal "
            "and metrics.json give the same" if whole else
            "at the end of the simulations, before this report was drawn")  # fmt: skip
    text = (f"Wall time {fmt(wall, 's')} ({when}), of which the engines' own step "
            f"functions {fmt(step, 's')} (pipeline {fmt(timings.get('pipeline_s'), 's')}); "
            f"ratio **{fmt(ratio)}** (the target, at most {WALL_TARGET}, is set for the "
            f"default run: all three engines, both modes).")  # fmt: skip
    failed = timings.get("failed_engine_s")
    if failed:
        text += (f" The ratio is over the engines that completed: the {fmt(failed, 's')} "
                 "during which only engines that failed ran are left out of the wall time, as "
                 "their step time is left out of the engines' time.")  # fmt: skip
    if render_s is not None and wall is not None and step and not whole:
        text += (
            f" Drawing this report's figures took {render_s:.2f} s, which these numbers do "
            f"not include: with it the ratio is at least {(wall + render_s) / step:.2f}."
        )
    elif render_s is not None and whole:
        text += f" Drawing the figures took {render_s:.2f} s of it."
    if not step:
        text += " No engine stepped (kinematic mode only), so there is no ratio."
    rows = []
    for name, modes in (timings.get("backends") or {}).items():
        for mode, t in modes.items():
            rows.append((name, mode, fmt(t.get("step_s")), fmt(t.get("harness_s")),
                         fmt(t.get("collision_check_s")), fmt(t.get("loop_s")),
                         t.get("steps", ""), fmt(t.get("steps_per_s")),
                         fmt(t.get("real_time_factor"))))  # fmt: skip
    blocks = [Heading(2, "Timings"), Paragraph(text)]
    if rows:
        blocks.append(table(("backend", "mode", "step [s]", "harness [s]", "self-collision "
                             "check [s]", "loop [s]", "steps", "steps/s", "real-time factor"),
                            rows, "ll" + "r" * 7))  # fmt: skip
    return blocks


def _setting_table(fairness: dict) -> Table | None:
    settings = fairness.get("backends") or {}
    if not settings:
        return None
    names = list(settings)
    keys = list(dict.fromkeys(k for s in settings.values() for k in s))
    rows = [(k, *[str(settings[n].get(k, "")) for n in names]) for k in keys]
    return table(("setting", *names), rows, "l" * (len(names) + 1))


def _music_rows(inputs: dict, meter: dict) -> list:
    """The song (with --audio) and the octave the tempo was chosen over (audio, estimated)."""
    rows = []
    audio = inputs.get("audio")
    if audio:
        rows.append(("music", f"{audio.get('path')} (sha256 {str(audio.get('sha256'))[:12]}…), "
                              f"the clip from {fmt(inputs.get('audio_offset_s') or 0.0, 's')}"))
    runner = meter.get("runner_up")
    if runner and not meter.get("candidates"):  # the meter section lists the candidates
        rows.append(("tempo runner-up", f"{fmt(runner.get('bpm'))} bpm, strength "
                                        f"{fmt(runner.get('strength'))} (chosen: "
                                        f"{fmt(meter.get('strength'))})"))
    return rows  # fmt: skip


def input_blocks(metrics: dict) -> list:
    """Inputs, meter, motion, versions and the fairness protocol as realised per engine."""
    inputs = metrics.get("inputs") or {}
    meter = metrics.get("meter") or {}
    motion = metrics.get("motion") or {}
    trajectory = metrics.get("trajectory") or {}
    mocap = inputs.get("mocap") or {}
    beats = inputs.get("beats")
    rows = [
        ("motion capture", f"{mocap.get('path', '?')} (sha256 {str(mocap.get('sha256'))[:12]}…, "
                           f"{mocap.get('bytes', '?')} bytes)"),
        ("motion", f"{motion.get('frames')} frames at {fmt(motion.get('fps'))} fps, "
                   f"{fmt(motion.get('duration_s'), 's')} ({motion.get('trimmed_frames')} "
                   "trimmed)"),
        ("skeleton", f"rig {motion.get('rig')}, unit {motion.get('unit')}, up axis "
                     f"{motion.get('up_axis')}, root translation {motion.get('root_translation')}, "
                     f"body height {fmt(motion.get('body_height_m'), 'm')}"),
        ("meter", f"{meter.get('source')}: {fmt(meter.get('bpm'))} bpm, downbeat at "
                  f"{fmt(meter.get('offset_s'), 's')}, {meter.get('beats_per_bar')} beats a bar, "
                  f"confidence {fmt(meter.get('confidence'))}"),
        ("beat file", "none" if not beats else f"{beats.get('path')} (sha256 "
                                               f"{str(beats.get('sha256'))[:12]}…)"),
        *_music_rows(inputs, meter),
        ("seed, variability", f"{inputs.get('seed')}, {inputs.get('variability')}"),
        ("trajectory", f"{trajectory.get('samples')} samples at "
                       f"{fmt(trajectory.get('rate_hz'))} Hz, "
                       f"{fmt(trajectory.get('duration_s'), 's')}"),
        ("backends, modes", f"{', '.join(inputs.get('backends', []))}; "
                            f"{', '.join(inputs.get('modes', []))}"),
    ]  # fmt: skip
    blocks = [Heading(2, "Inputs and versions"), table(("input", "value"), rows, "ll")]
    versions = metrics.get("versions") or {}
    if versions:
        blocks.append(
            table(
                ("package", "version"),
                [(k, v or "not installed") for k, v in versions.items()],
                "ll",
            )
        )
    settings = _setting_table(metrics.get("fairness") or {})
    if settings is not None:
        blocks += [Heading(3, "Fairness protocol, as each engine realised it"), settings]
    return blocks
