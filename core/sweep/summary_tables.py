"""What a sweep's summary says, gathered from its case folders: the rows of ``summary.csv``
and the tables and distributions that ``summary.md`` and ``summary.html`` show
(:mod:`dancebench.sweep.summary` writes them).

- ``summary.csv``: every measure of every case, one per row (``case, clip, seed, variability,
  backend, mode, measure, value``), in definition order; the per-case status and error, each
  backend's status, the engine-free ``commanded`` balance and the cross-engine agreement.
  No timings, so two executors' sweeps give the same file byte for byte.
- ``summary.md`` / ``.html``: per mode, the distribution of each headline measure per backend
  (median, range, count; box plots in the HTML), the worst cases of each, linked to their
  report (``report.html`` when the case has one, else its ``metrics.json``); the cases with
  status, engine agreement and wall time; the failures with their errors.

Only the cases of the current definition are gathered; a case not finished is listed as
``failed`` (with its error.json) or ``missing``.
"""

from __future__ import annotations

import json
import statistics
from dataclasses import dataclass
from pathlib import Path

from dancebench.measures.agreement import flatten
from dancebench.sweep.case import ERROR_FILE, METRICS_FILE, backend_failures, case_state, read_json
from dancebench.sweep.definition import Case, number_text

COMMANDED = "commanded"  # the "backend" of the engine-free kinematic balance
PLAN = "plan"  # the "mode" of the stepping dance's plan rows of summary.csv
KEYPOSES = "keyposes"  # the "mode" of the per-case key-pose similarity rows of summary.csv
#: Table 1 columns whose mean over the key-poses a case reports: the paper's analytic angles,
#: the similarity-optimised ones, and the key-poses the trajectory danced (when recorded)
KEYPOSE_COLUMNS = ("adapted", "optimised", "danced")
GROUPS = ("arms", "legs", "total")
N_WORST = 3  # worst cases shown per backend and measure


@dataclass(frozen=True)
class Headline:
    """A measure the summary plots and ranks."""

    path: str  #: within a backend's mode block (or within kinematic_balance for COMMANDED)
    label: str
    unit: str
    worse: str  #: "high" or "low": which end is the bad one
    scale: float = 1.0  #: shown value = stored value x scale (fractions shown as %)


HEADLINES = (
    Headline("pose.eq16_mean_mm.total", "pose error (eq. 16) mean, total", "mm", "high"),
    Headline("pose.joint_position_error_max_mm", "joint position error, max", "mm", "high"),
    Headline("limits_reached.position_frames", "frames past a position limit", "frames", "high"),
    Headline("limits_reached.velocity_frames", "frames past a velocity limit", "frames", "high"),
    Headline("self_collisions.fraction", "self-colliding frames", "%", "high", 100.0),
    Headline("self_collisions.max_depth_mm", "deepest self-collision", "mm", "high"),
    Headline("balance.fell", "fell", "cases", "high"),
    Headline("balance.fall_time_s", "time of the fall", "s", "low"),
    Headline("balance.com_margin_min_mm", "CoM margin to the support, min", "mm", "low"),
    Headline("balance.cop_outside_fraction", "CoP outside the support", "%", "high", 100.0),
    Headline("balance.torso_tilt_max_rad", "torso tilt, max", "rad", "high"),
    Headline("balance.cop_margin_min_mm", "CoP margin to the support, min", "mm", "low"),
    Headline("balance.yaw_drift_deg", "turn the plan did not ask for", "deg", "high"),
    Headline("steps.touchdowns", "touchdowns matched", "steps", "low"),
    Headline("steps.timing_error_ms_max", "touchdown timing error, max", "ms", "high"),
    Headline("steps.placement_error_mm_max", "touchdown placement error, max", "mm", "high"),
)
COMMANDED_HEADLINES = (
    Headline("zmp_margin_min_mm", "ZMP margin to the support, min", "mm", "low"),
    Headline("zmp_outside_fraction", "ZMP outside the support", "%", "high", 100.0),
    Headline("com_outside_fraction", "CoM outside the support", "%", "high", 100.0),
)


@dataclass(frozen=True)
class CaseResult:
    case: Case
    state: str  #: "finished", "failed" or "missing"
    metrics: dict | None
    error: str | None
    link: str  #: relative: report.html, else metrics.json; error.json if failed; the folder


@dataclass(frozen=True)
class Link:
    text: str
    href: str


def gather(out_dir: Path, cases: list[Case]) -> list[CaseResult]:
    """Each case's state and documents, read from its folder."""
    results = []
    for case in cases:
        folder = Path(out_dir) / case.folder
        state = case_state(out_dir, case)
        metrics = read_json(folder / METRICS_FILE) if state in ("finished", "failed") else None
        error = None
        if state == "failed":  # a backend failed in metrics.json, or the case in error.json
            error = backend_failures(metrics) or (read_json(folder / ERROR_FILE) or {}).get("error")
            if backend_failures(metrics) is None:
                metrics = None
        if metrics is not None:
            page = "report.html" if (folder / "report.html").is_file() else METRICS_FILE
        else:
            page = ERROR_FILE if state == "failed" else ""
        results.append(CaseResult(case, state if state in ("finished", "failed") else "missing",
                                  metrics, error, f"{case.folder}/{page}"))  # fmt: skip
    return results


def keypose_means(metrics: dict | None) -> dict[str, dict[str, float]]:
    """``{column: {group: mean pose error [mm]}}`` over a case's key-poses (Table 1), for the
    :data:`KEYPOSE_COLUMNS` every row has."""
    rows = (metrics or {}).get("keyposes") or []
    return {c: {g: round(sum(r[c][g] for r in rows) / len(rows), 6) for g in GROUPS}
            for c in KEYPOSE_COLUMNS if rows and all(isinstance(r.get(c), dict) for r in rows)}


def _cell(value):
    return json.dumps(value) if isinstance(value, dict | list) else value


def summary_rows(results: list[CaseResult]) -> list[list]:
    """The rows of summary.csv, header first."""
    rows: list[list] = [["case", "clip", "seed", "variability", "backend", "mode", "measure",
                         "value"]]  # fmt: skip
    for result in results:
        inputs = result.case.inputs
        head = [result.case.folder, Path(inputs.mocap).name, inputs.seed,
                number_text(inputs.variability)]  # fmt: skip
        rows.append([*head, "", "", "case.status", result.state])
        if inputs.robot != "nao":
            rows.append([*head, "", "", "case.robot", inputs.robot])
        if result.error is not None:
            rows.append([*head, "", "", "case.error", result.error])
        metrics = result.metrics
        if metrics is None:
            continue
        for name, block in metrics["backends"].items():
            rows.append([*head, name, "", "status", block["status"]])
            if block.get("reason"):
                rows.append([*head, name, "", "reason", block["reason"]])
            for mode in result.case.modes:
                for key, value in flatten(block.get(mode) or {}).items():
                    rows.append([*head, name, mode, key, _cell(value)])
        for key, value in flatten(metrics["kinematic_balance"]).items():
            rows.append([*head, "", COMMANDED, key, _cell(value)])
        for key, value in step_counts(metrics).items():
            rows.append([*head, "", PLAN, f"steps.{key}", _cell(value)])
        for column, means in keypose_means(metrics).items():
            for group, value in means.items():
                rows.append([*head, "", KEYPOSES, f"{column}.{group}_mean_mm", value])
        for mode, block in metrics["agreement"].items():
            rows.append([*head, "", mode, "agreement.agree", _cell(block.get("agree"))])
    return rows


def step_counts(metrics: dict | None) -> dict:
    """A stepping dance's plan counts (``trajectory.steps`` without its list); {} for a dance
    without steps."""
    steps = ((metrics or {}).get("trajectory") or {}).get("steps")
    if not isinstance(steps, dict):
        return {}
    return {k: v for k, v in steps.items() if k != "list"} | {"steps": len(steps.get("list")
                                                                          or [])}


def values(results: list[CaseResult], mode: str, backend: str, path: str) -> list[tuple]:
    """``(value, CaseResult)`` of one measure over the finished cases (None values left out)."""
    out = []
    for result in results:
        if result.metrics is None:
            continue
        if backend == COMMANDED:
            block = result.metrics["kinematic_balance"]
        else:
            block = (result.metrics["backends"].get(backend) or {}).get(mode) or {}
        value = flatten(block).get(path)
        if isinstance(value, bool | int | float):
            out.append((value, result))
    return out


def worst(entries: list[tuple], worse: str, n: int = N_WORST) -> list[tuple]:
    """The ``n`` worst ``(value, result)`` entries; ties keep definition order."""
    return sorted(entries, key=lambda e: -e[0] if worse == "high" else e[0])[:n]


def worst_cell(entries: list[tuple], worse: str) -> list | str:
    """Links to the worst cases, or ``all <value>`` when no case is worse than another."""
    if not entries:
        return "-"
    if len({v for v, _ in entries}) == 1 and len(entries) > 1:
        return f"all {show(entries[0][0])}"
    return [Link(f"{show(v)}: {r.case.folder}", r.link) for v, r in worst(entries, worse)]


def show(value) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    return f"{value:.4g}"


def distribution_text(entries: list[tuple]) -> str:
    numbers = [v for v, _ in entries]
    if not numbers:
        return "-"
    if all(isinstance(v, bool) for v in numbers):
        return f"{sum(numbers)} of {len(numbers)}"
    return (f"{show(statistics.median(numbers))} ({show(min(numbers))} to {show(max(numbers))}),"
            f" n={len(numbers)}")  # fmt: skip


def sections(results: list[CaseResult]) -> list[tuple[str, list[str], list[tuple], str]]:
    """Per mode, then the commanded trajectory: ``(title, backends, rows, mode)`` with rows
    ``(headline, {backend: [(value, result)]})`` for the measures that have values."""
    modes = list(dict.fromkeys(m for r in results for m in r.case.modes))
    backends = list(dict.fromkeys(b for r in results for b in r.case.backends))
    out = []

    def scaled(h: Headline, entries: list[tuple]) -> list[tuple]:
        return [(v if isinstance(v, bool) else v * h.scale, r) for v, r in entries]

    for mode in modes:
        rows = [(h, {b: scaled(h, values(results, mode, b, h.path)) for b in backends})
                for h in HEADLINES]  # fmt: skip
        out.append((f"{mode} mode", backends, [r for r in rows if any(r[1].values())], mode))
    rows = [(h, {COMMANDED: scaled(h, values(results, "", COMMANDED, h.path))})
            for h in COMMANDED_HEADLINES]  # fmt: skip
    out.append(("commanded trajectory (no engine)", [COMMANDED],
                [r for r in rows if any(r[1].values())], COMMANDED))  # fmt: skip
    return out


def tables(results: list[CaseResult]) -> list[tuple[str, list[str], list[list]]]:
    """Every table of summary.md/.html as ``(title, header, rows)``; cells are text or
    :class:`Link`, or lists of them (shown one a line)."""
    out: list[tuple[str, list[str], list[list]]] = []
    for title, backends, rows, _ in sections(results):
        if not rows:
            continue
        header = ["measure", *backends]
        out.append((f"{title}: distributions", header,
                    [[f"{h.label} [{h.unit}]", *(distribution_text(per[b]) for b in backends)]
                     for h, per in rows]))  # fmt: skip
        out.append((f"{title}: worst cases", header, [
            [f"{h.label} [{h.unit}]", *(worst_cell(per[b], h.worse) for b in backends)]
            for h, per in rows]))  # fmt: skip
    modes = list(dict.fromkeys(m for r in results for m in r.case.modes))
    means = [keypose_means(r.metrics) for r in results]
    columns = [c for c in KEYPOSE_COLUMNS if any(c in m for m in means)]
    if columns:
        out.append(("key-pose similarity: distributions (mean pose error over a case's "
                    "key-poses, eq. 16; seeds and variabilities change it)",
                    ["Table 1 column", *GROUPS],
                    [[f"{c} [mm]", *(distribution_text([(m[c][g], None) for m in means
                                                        if c in m]) for g in GROUPS)]
                     for c in columns]))  # fmt: skip
    out += robot_tables(results)
    case_rows = []
    stepping = any(step_counts(r.metrics) for r in results)
    for r, m in zip(results, means, strict=True):
        agree = [_agree_text(r, mode) for mode in modes]
        wall = r.metrics["timings"].get("wall_s") if r.metrics else None
        similarity = [show(m[c]["total"]) if c in m else "-" for c in columns]
        counts = step_counts(r.metrics)
        steps = ([f"{counts['steps']} ({counts['planned']} of {counts['human']} changes, "
                  f"{counts['merged']} merged, {counts.get('held', 0)} held)" if counts
                  else "-"] if stepping else [])  # fmt: skip
        case_rows.append([Link(r.case.folder, r.link), r.state, *similarity, *steps, *agree,
                          "-" if wall is None else f"{wall:.1f}"])  # fmt: skip
    out.append(("cases", ["case", "status", *(f"key-poses {c} total [mm]" for c in columns),
                          *(["steps planned"] if stepping else []),
                          *(f"{m}: engines agree" for m in modes), "wall [s]"],
                case_rows))  # fmt: skip
    failed = [[r.case.folder, r.error or ""] for r in results if r.state == "failed"]
    if failed:
        out.append(("failed cases (run the sweep again to retry them)", ["case", "error"], failed))
    return out


def robot_tables(results: list[CaseResult]) -> list[tuple[str, list[str], list[list]]]:
    """The robots side by side (a sweep with more than one): per robot its cases, the
    danced key-poses' pose error (eq. 16, mean over key-poses and cases; also per metre of
    the robot's standing height, the paper's scale), how many key-poses beat the robot's
    neutral pose, and per backend the dynamic falls and the smallest CoP margin; last,
    in how many cases the engines agree."""
    from dancebench.robots.registry import robot, standing_height

    robots = list(dict.fromkeys(r.case.inputs.robot for r in results))
    if len(robots) < 2:
        return []
    backends = list(dict.fromkeys(b for r in results for b in r.case.backends))
    rows = []
    for name in robots:
        mine = [r for r in results if r.case.inputs.robot == name and r.metrics is not None]
        tables_1 = [row for r in mine for row in (r.metrics or {}).get("keyposes") or []]
        danced = [row["danced"]["total"] for row in tables_1]
        beats = sum(row["danced"]["total"] < row["neutral"]["total"] for row in tables_1)
        height = standing_height(robot(name))
        cells = [name, str(len(mine)),
                 show(statistics.mean(danced)) if danced else "-",
                 show(statistics.mean(danced) / height) if danced else "-",
                 f"{beats} of {len(danced)}"]  # fmt: skip
        for backend in backends:
            fell = [v for v, r in values(mine, "dynamic", backend, "balance.fell")]
            margin = [v for v, r in values(mine, "dynamic", backend, "balance.cop_margin_min_mm")]
            cells.append(f"{sum(fell)} of {len(fell)} fell, CoP >= {show(min(margin))} mm"
                         if fell and margin else "-")  # fmt: skip
        agree = [((r.metrics or {}).get("agreement", {}).get("dynamic") or {}).get("agree")
                 for r in mine]
        cells.append(f"{sum(a is True for a in agree)} of {len(agree)}")
        rows.append(cells)
    header = ["robot", "cases", "danced pose error total [mm]", "per m of height [mm/m]",
              "key-poses closer than neutral", *(f"{b} dynamic" for b in backends),
              "dynamic: engines agree"]  # fmt: skip
    return [("robots side by side", header, rows)]


def _agree_text(result: CaseResult, mode: str) -> str:
    if result.metrics is None:
        return "-"
    agree = (result.metrics["agreement"].get(mode) or {}).get("agree")
    return {True: "yes", False: "no", None: "-"}[agree]


def headline_text(results: list[CaseResult]) -> str:
    counts = {s: sum(1 for r in results if r.state == s) for s in ("finished", "failed",
                                                                   "missing")}  # fmt: skip
    text = f"{len(results)} cases: {counts['finished']} finished, {counts['failed']} failed"
    if counts["missing"]:
        text += f", {counts['missing']} not run yet (run the same command again)"
    return text
