"""One case in its worker: run it, write its folder; and what a case folder says on resume.

A case folder is a ``dancebench run`` results folder
(:func:`dancebench.report.results_folder.write_results`,
``metrics.json`` last). A case that raises leaves ``error.json`` instead (its key, identity,
error and traceback), and no ``metrics.json``. States, as resume sees them:

- ``finished``: ``metrics.json`` is there and its inputs give this case's key: skipped;
- ``failed``: ``error.json`` for this key, or a ``metrics.json`` in which a backend failed:
  run again (a failure may be transient, such as a worker killed for memory, or fixed since;
  a deterministic one just fails again);
- ``incomplete``: a folder without either (a killed run, or results of other inputs): run;
- ``new``: no folder: run.
"""

from __future__ import annotations

import glob
import json
import os
import shutil
import socket
import time
import traceback
from pathlib import Path

from dancebench.common.atomic import write_into_result
from dancebench.common.errors import DanceBenchError
from dancebench.sweep.definition import Case, identity_from_record, identity_key

ERROR_FILE = "error.json"
METRICS_FILE = "metrics.json"


def read_json(path: Path) -> dict | None:
    """The JSON document at ``path``, or None if it is missing or unreadable."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def finished_key(folder: Path) -> str | None:
    """The key of the finished case in ``folder`` (from its metrics.json), if any."""
    metrics = read_json(folder / METRICS_FILE)
    if metrics is None:  # no metrics.json
        return None
    try:
        return identity_key(identity_from_record(metrics["inputs"]))
    except (TypeError, KeyError):  # one of another schema
        return None


def backend_failures(metrics: dict | None) -> str | None:
    """The backends of a results document that failed, with their reasons, as one line
    (None when none failed): a case whose backend failed is a failed case."""
    if metrics is None:
        return None
    try:
        per = metrics["backends"]
        failed = [f"{name}: {r.get('reason')}" for name, r in per.items()
                  if r.get("status") == "failed"]  # fmt: skip
    except (TypeError, KeyError, AttributeError):
        return None
    return "backend failed: " + "; ".join(failed) if failed else None


def case_state(out_dir: Path, case: Case) -> str:
    """``finished``, ``failed``, ``incomplete`` or ``new`` (see the module docstring)."""
    folder = Path(out_dir) / case.folder
    if finished_key(folder) == case.key:
        if backend_failures(read_json(folder / METRICS_FILE)) is not None:
            return "failed"  # complete results, but a backend failed: retried on resume
        return "finished"
    error = read_json(folder / ERROR_FILE)
    if error is not None and error.get("key") == case.key:
        return "failed"
    return "incomplete" if folder.exists() else "new"


def record_failure(
    folder: Path,
    case: Case,
    error: str,
    trace: str | None = None,
    wall_s: float | None = None,
    where: dict | None = None,
) -> None:
    """Write ``error.json`` for ``case`` (atomically; the worker's, or the driver's for a
    worker that died)."""
    document = {"key": case.key, "folder": case.folder, "identity": case.identity,
                "error": error, "traceback": trace, "wall_s": wall_s, **(where or {})}  # fmt: skip
    write_into_result(folder, ERROR_FILE, json.dumps(document, indent=2) + "\n", kind="run")


def _check_inputs(case: Case) -> None:
    """The files must be the ones the sweep was planned with (they may have changed since, or
    differ on another machine of a cluster)."""
    from dancebench.run.provenance import sha256

    for name, path in (("mocap", case.inputs.mocap), ("beats", case.inputs.meter.beats),
                       ("audio", case.inputs.meter.audio)):  # fmt: skip
        expected = case.identity[name]
        if path is not None and sha256(path) != expected["sha256"]:
            raise DanceBenchError(
                f"{path}: the file changed since the sweep was planned (sha256 "
                f"{expected['sha256'][:12]}...); run the sweep again"
            )


def run_case(case: Case, out_dir: str, jobs: int = 1) -> dict:
    """Run ``case`` and write its folder under ``out_dir``; never raises for the case's own
    errors (they go to error.json). Returns ``{"folder", "status", "error", "wall_s",
    "host", "pid"}``, status ``ok`` or ``failed``.

    ``jobs`` = 1 (the sweep's default) plays the engines one at a time in this worker: the
    sweep runs cases in parallel, and one engine instance per worker process is the plan
    for the cores. More plays them in processes of their own
    (:func:`dancebench.run.benchmark.run_benchmark`; the numbers are the same)."""
    from dancebench.report.results_folder import write_results
    from dancebench.run.benchmark import run_benchmark

    started = time.perf_counter()
    folder = Path(out_dir) / case.folder
    where = {"host": socket.gethostname(), "pid": os.getpid()}
    if case_state(Path(out_dir), case) == "finished":
        # Finished meanwhile (by a worker that was lost after writing it, before its answer
        # arrived): a case is written once.
        return {"folder": case.folder, "status": "ok", "error": None, "wall_s": 0.0, **where}
    # The folder is replaced only when the new results are complete (write_results): until
    # then it says what it said before (a failed or incomplete case, never a finished one).
    # One worker runs a case at a time: a partial folder of it is a killed worker's.
    for stale in folder.parent.glob(f".{glob.escape(folder.name)}.*.partial"):
        shutil.rmtree(stale, ignore_errors=True)
    try:
        _check_inputs(case)
        result = run_benchmark(case.inputs, case.backends, case.modes, jobs=jobs)
        # overwrite: the sweep's own folder was checked to hold nothing but dancebench's
        write_results(result, folder, started=started, overwrite=True)
    except Exception as error:  # a case's failure is recorded, and the sweep goes on
        wall_s = round(time.perf_counter() - started, 6)
        message = f"{type(error).__name__}: {error}"
        record_failure(folder, case, message, traceback.format_exc(), wall_s, where)
        return {"folder": case.folder, "status": "failed", "error": message, "wall_s": wall_s,
                **where}  # fmt: skip
    wall_s = round(time.perf_counter() - started, 6)
    failures = backend_failures(result.metrics)
    return {"folder": case.folder, "status": "failed" if failures else "ok", "error": failures,
            "wall_s": wall_s, **where}  # fmt: skip
