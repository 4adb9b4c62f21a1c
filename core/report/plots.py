"""Every figure of the report, as PNG bytes, from the run's metrics and series.

A figure whose data the run does not have (no dynamic mode, no key-poses in the series, no
backend with measures) is left out, and :func:`render_plots` says why in ``missing``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dancebench.report.balance_traces import (
    BalanceTrace,
    commanded_trace,
    dynamic_trace,
    stepping_trace,
)


@dataclass(frozen=True)
class Plot:
    name: str  #: file stem under plots/ and the HTML anchor
    title: str
    caption: str
    png: bytes


@dataclass(frozen=True)
class Plots:
    plots: dict[str, Plot]  #: name -> plot, in report order
    missing: dict[str, str] = field(default_factory=dict)  #: name -> why it is not drawn


def measured_backends(metrics: dict) -> list[str]:
    """Backends with at least one mode's measures (a backend that failed in one mode may
    still have the other's)."""
    return [n for n, r in metrics["backends"].items()
            if any(isinstance(r.get(m), dict) for m in ("kinematic", "dynamic"))]  # fmt: skip


def dynamic_backends(metrics: dict, series: dict) -> list[str]:
    return [n for n in metrics["backends"] if f"{n}.dynamic.times" in series and
            isinstance(metrics["backends"][n].get("dynamic"), dict)]  # fmt: skip


def render_plots(metrics: dict, series: dict) -> Plots:
    """Draw every figure the run's data allows (matplotlib imported here, on first use)."""
    from dancebench.report import (
        balance_plot,
        bars,
        joints_plot,
        meter_plot,
        steps_plot,
        stick_figures,
    )
    from dancebench.report.style import rc_context

    backends = list(metrics["backends"])
    from dancebench.report.animation import report_model

    model = report_model(metrics)
    measured = measured_backends(metrics)
    dynamic = dynamic_backends(metrics, series)
    modes = list(metrics["inputs"]["modes"])
    plots: dict[str, Plot] = {}
    missing: dict[str, str] = {}

    def add(name, title, caption, data, why_not):
        if data is None:
            missing[name] = why_not
        else:
            plots[name] = Plot(name, title, caption, data)

    with rc_context():
        add(
            "measures",
            "Measures per backend",
            "Each group is one measure in one mode "
            "(kin = kinematic, dyn = dynamic), one bar per backend; n/a: not measured.",
            bars.measures_png(metrics, measured, modes),
            "no backend produced measures",
        )
        stepping = isinstance((metrics.get("trajectory") or {}).get("steps"), dict)
        traces: list[BalanceTrace | None] = [
            stepping_trace(series["times"], series["q_commanded"], model) if stepping
            else commanded_trace(series["times"], series["q_commanded"], model)]
        for name in dynamic:
            balance = metrics["backends"][name]["dynamic"].get("balance") or {}
            traces.append(dynamic_trace(series, name, balance.get("fall_time_s"), model))
        add(
            "balance",
            "CoM and CoP over the support polygon",
            "Top, the horizontal plane: grey outlines are the support polygon (the soles of "
            f"the feet in contact) every {balance_plot.POLYGON_EVERY_S:g} s; solid line the CoM "
            "ground projection, dotted the CoP (for the commanded trajectory the whole-body ZMP: "
            "of a stepping dance on the floating base its angles make with the floor, in the "
            "world frame; of a standing one with the torso held upright, in the torso frame; "
            "dynamic runs in the world frame); o the "
            "start, x the fall, grey the CoM after it. Bottom: the signed margins to the "
            "polygon's edge while upright, positive inside.",
            balance_plot.balance_png([t for t in traces if t is not None], backends),
            "no trajectory",
        )
        add(
            "steps",
            "Steps: footprints and support over time",
            "Top, the floor from above [mm]: grey, the plan's soles at the start and after "
            "each step; +, where the dancer's landing asked for the foot before NAO's footstep "
            "range clipped it; dashed, each engine's soles where they touched down. Bottom: "
            "which feet are on the floor over time, the plan's and each engine's.",
            steps_plot.steps_png(metrics, series, dynamic),
            "the dance does not step",
        )
        reached = {n: (np.asarray(series[f"{n}.dynamic.times"]),
                       np.asarray(series[f"{n}.dynamic.q"])) for n in dynamic}  # fmt: skip
        add("joints", "Joint angles against their limits",
            "Each joint's band spans its lower (bottom) to upper (top) limit, the red dashed "
            "lines; [lower, upper] in rad under its name. Black: commanded (kinematic mode "
            "reaches exactly these); colours: what each engine reached in dynamic mode."
            if reached else "Each joint's "
            "band spans its lower (bottom) to upper (top) limit, [lower, upper] in rad under its "
            "name: the commanded angles (kinematic mode reaches exactly these; no dynamic run).",
            joints_plot.joints_png(np.asarray(series["times"]), np.asarray(series["q_commanded"]),
                                   reached, backends, model), "no trajectory")  # fmt: skip
        rows = metrics.get("keyposes") or []
        add(
            "keypose_similarity",
            "Similarity per key-pose (Table 1)",
            "Pose error (eq. 16) [mm] between each adapted key-pose and NAO's pose from the "
            "extracted angles (adapted), NAO's neutral pose (neutral), and the angles extracted "
            "from key-poses synthesised without adaptation (non-adapted). Lower is more similar."
            if model.name == "nao" else "Pose error (eq. 16) [mm] between each key-pose "
            "adapted to the robot and the robot in its neutral pose (neutral) and in the "
            "key-pose it dances (danced). Lower is more similar.",
            bars.keypose_similarity_png(rows),
            "the run has no key-pose table",
        )
        human = stick_figures.keypose_points(series, "human")
        robot = stick_figures.keypose_points(series, "nao" if model.name == "nao" else "robot")
        add(
            "keyposes",
            "Key-poses: adapted human pose beside NAO's",
            "Each pair: the adapted human key-pose (blue) and NAO in the "
            + ("clamped" if model.name == "nao" else "solved") + " angles it dances (orange), "
            "hips centre at the origin; darker lines are the left side."
            + (" The stepping dance plays each key-pose many times, each a little different: "
               "NAO is drawn at the played instant closest to Table 1's danced mean."
               if isinstance((metrics.get("trajectory") or {}).get("steps"), dict) else ""),
            None
            if human is None or robot is None
            else stick_figures.stick_figures_png(human, robot),
            "the series have no key-poses (keyposes.human.*, keyposes.nao.*)",
        )
        add(
            "meter",
            "The meter: the motion's periodicity, the candidate tempi, the beat grid",
            "Top: the power of the body's velocities against tempo (0-1 of its largest), and "
            "each candidate tempo of the motion meter as a stem as tall as its probability of "
            "being the beat, labelled with its relation to the chosen one (coloured). "
            "Bottom: the body's summed speed, with the beats (thin) and downbeats (thick) of "
            "the meter the dance was made to.",
            meter_plot.meter_png(metrics, series),
            "the series have no meter data (meter.*)",
        )
    return Plots(plots, missing)
