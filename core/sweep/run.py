"""Running a sweep: skip the finished cases, run the others on an executor, then summarise.

Both executors run the same task, :func:`dancebench.sweep.case.run_case`, which writes its own case
folder; the driver only reports progress, records the failures of workers that died, and
writes ``sweep.json`` (the definition and its cases, at the start) and the summary (at the
end, also after Ctrl-C; a sweep killed outright gets it on its next run).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from dancebench.common.atomic import open_result_folder, write_into_result
from dancebench.common.errors import DanceBenchError
from dancebench.common.ownership import MARKER, check_resumable_folder
from dancebench.common.progress import Progress
from dancebench.sweep.case import case_state, record_failure, run_case
from dancebench.sweep.definition import SweepDefinition

SCHEMA_VERSION = 1
EXECUTORS = ("local", "ray")


@dataclass
class SweepOutcome:
    """What one ``run_sweep`` call did, per case folder."""

    out_dir: Path
    #: folder -> "skipped" (finished before), "ok", "failed" or "not run" (interrupted)
    states: dict[str, str] = field(default_factory=dict)
    interrupted: bool = False

    def count(self, state: str) -> int:
        return sum(1 for s in self.states.values() if s == state)


def make_pool(executor: str, workers: int | None = None, address: str | None = None):
    """The executor's pool (Ray is imported here, so a missing Ray fails before any work)."""
    if workers is not None and workers < 1:
        raise DanceBenchError(f"--workers must be at least 1, got {workers}")
    if executor == "local":
        if address is not None:
            raise DanceBenchError("--address is for --executor ray")
        from dancebench.sweep.local import LocalPool

        return LocalPool(workers)
    if executor == "ray":
        from dancebench.sweep.ray_ import RayPool

        return RayPool(address, workers)
    raise DanceBenchError(f"--executor: unknown {executor!r}; known: {', '.join(EXECUTORS)}")


def check_jobs(executor: str, jobs: int) -> None:
    """``jobs`` engine processes per case: at least 1, and more only on the local executor
    (they are forked, and a Ray worker process is multi-threaded: forking it is unsafe)."""
    if jobs < 1:
        raise DanceBenchError(f"--jobs must be at least 1, got {jobs}")
    if jobs > 1 and executor != "local":
        raise DanceBenchError(
            f"--jobs {jobs}: more than one engine process per case is for --executor local; "
            "on Ray, give the cluster more CPUs instead"
        )


def time_left(done: int, total: int, elapsed_s: float) -> float | None:
    """Estimated seconds until ``total`` cases are done, from the rate so far (which already
    counts the parallel workers); None before the first case is done."""
    if done <= 0:
        return None
    return elapsed_s / done * (total - done)


def duration_text(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def sweep_record(definition: SweepDefinition, cases) -> dict:
    return {"schema": SCHEMA_VERSION, "definition": definition.record(),
            "cases": [{"folder": c.folder, "key": c.key, "identity": c.identity}
                      for c in cases]}  # fmt: skip


def run_sweep(
    definition: SweepDefinition,
    out_dir: str | Path,
    *,
    executor: str = "local",
    workers: int | None = None,
    address: str | None = None,
    jobs: int = 1,
    progress: Progress | None = None,
    summary: bool = True,
    overwrite: bool = False,
) -> SweepOutcome:
    """Run the cases of ``definition`` that ``out_dir`` does not hold finished, on
    ``executor`` (``local`` or ``ray``, ``workers`` cases at once, each playing ``jobs``
    engines at once), then write the summary (``summary=False``: not).

    A dancebench sweep folder that holds another sweep (its ``sweep.json`` defines a
    different one) is refused unless ``overwrite`` (then its cases are replaced one by one as
    the new ones complete); a folder that is not a dancebench sweep is refused always
    (:func:`dancebench.common.atomic.open_result_folder`)."""
    check_jobs(executor, jobs)
    progress = progress or Progress(quiet=True)
    # refuses what is not a dancebench sweep; a symlink is followed (written through)
    out = check_resumable_folder(Path(out_dir), "--out", "sweep").path.resolve()
    if not overwrite:
        check_same_sweep(out, definition)
    cases = definition.cases()
    before = {case.folder: case_state(out, case) for case in cases}
    todo = [case for case in cases if before[case.folder] != "finished"]
    outcome = SweepOutcome(out, {case.folder: "skipped" if before[case.folder] == "finished"
                                 else "not run" for case in cases})  # fmt: skip
    pool = make_pool(executor, workers, address)
    record = json.dumps(sweep_record(definition, cases), indent=2) + "\n"
    try:
        if not todo:  # no pool to start (a local Ray takes seconds)
            open_result_folder(out, kind="sweep")
            write_into_result(out, "sweep.json", record)
            progress.note(_plan_text(len(cases), before, None, out))
        else:
            with pool:  # Ray starts, or joins its cluster, here: before anything is written
                open_result_folder(out, kind="sweep")
                write_into_result(out, "sweep.json", record)
                progress.note(_plan_text(len(cases), before, pool.describe(), out))
                _run(pool, [(case, str(out), jobs) for case in todo], outcome, progress)
    except KeyboardInterrupt:
        outcome.interrupted = True
        progress.note(f"interrupted: {outcome.count('not run')} cases not run; the same command "
                      "again runs them")  # fmt: skip
    if summary and (out / MARKER).exists():  # not when interrupted before it was opened
        from dancebench.sweep.summary import write_summary

        write_summary(out, cases)
    return outcome


def check_same_sweep(out: Path, definition: SweepDefinition) -> None:
    """Refuse (one line) a sweep folder that holds a sweep other than this one."""
    from dancebench.sweep.case import read_json
    from dancebench.sweep.definition import same_definition

    document = read_json(out / "sweep.json")
    if document is None:
        if not out.is_dir() or not [p for p in out.iterdir() if p.name != MARKER]:
            return  # just opened
        raise DanceBenchError(f"--out: {out} holds a sweep without a readable sweep.json; "
                              "give --overwrite to use it anyway, or another "
                              "folder")  # fmt: skip
    if not isinstance(document, dict) or not same_definition(document.get("definition") or {},
                                                            definition.record()):  # fmt: skip
        raise DanceBenchError(f"--out: {out} holds a different sweep (its sweep.json defines "
                              "other clips, seeds, variabilities, backends, modes or options); "
                              "give --overwrite to replace it, or another folder")  # fmt: skip


def _run(pool, tasks: list[tuple], outcome: SweepOutcome, progress: Progress) -> None:
    """Run ``tasks`` (``run_case`` arguments) on ``pool``, reporting each as it ends."""
    started = time.perf_counter()
    for done, (index, value, error) in enumerate(pool.map_unordered(run_case, tasks), start=1):
        case, out = tasks[index][:2]
        if error is not None:  # the worker itself died or could not run the task
            record_failure(Path(out) / case.folder, case, error)
            value = {"status": "failed", "error": error, "wall_s": None}
        outcome.states[case.folder] = value["status"]
        text = f"{done}/{len(tasks)} {case.folder}: {value['status']}"
        if value["wall_s"] is not None:
            text += f" in {value['wall_s']:.1f} s"
        if value["error"]:
            text += f" ({value['error']})"
        left = time_left(done, len(tasks), time.perf_counter() - started)
        if done < len(tasks) and left is not None:
            text += f"; about {duration_text(left)} left"
        progress.note(text)


def _plan_text(total: int, before: dict, where: str | None, out: Path) -> str:
    counts = {s: sum(1 for v in before.values() if v == s) for s in
              ("finished", "failed", "incomplete", "new")}  # fmt: skip
    todo = total - counts["finished"]
    text = f"sweep {out}: {total} cases, {counts['finished']} finished before (skipped)"
    if counts["failed"]:
        text += f", {counts['failed']} failed before (retried)"
    if counts["incomplete"]:
        text += f", {counts['incomplete']} incomplete"
    return text + (f"; running {todo} on {where}" if todo else "; nothing to run")
