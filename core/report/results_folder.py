"""Writing a run's results folder.

The folder is written beside its place (a hidden ``.<name>.*.partial`` folder) and renamed
into place when complete, ``metrics.json`` last: a folder with a ``metrics.json`` is complete,
an earlier result at the same place survives a run that fails or is interrupted, and a killed
run leaves only a hidden partial folder, which never looks complete.

Folder contents: ``metrics.json`` (everything, timings in their own block), ``metrics.csv``
(the same measures flattened: backend, mode, measure, value), ``trajectory.csv`` (time + the
robot's joint angles: NAO's 26 NAOqi joints), ``naoqi.json`` + ``play_on_nao.py`` (NAO's
dance only: for a real NAO's ``ALMotion.angleInterpolation``), ``series.npz`` (time series for
plots), ``report.md`` and ``report.html`` (when the report module is available).
"""

from __future__ import annotations

import csv
import io
import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from dancebench.common.atomic import folder_replacing, write_bytes, write_text
from dancebench.measures.agreement import flatten
from dancebench.robots.nao import JOINT_NAMES

NAOQI_RATE_HZ = 20.0  # keys per second sent to angleInterpolation (NAO interpolates between)
NAOQI_LEAD_IN_S = 1.0  # [s] time to reach the first pose from wherever the robot stands
# NAOqi drives RHipYawPitch from LHipYawPitch (one motor): only the leader is sent.
NAOQI_JOINTS = tuple(name for name in JOINT_NAMES if name != "RHipYawPitch")

PLAY_SCRIPT = '''\
"""Play a dancebench result on a real NAO (NAOqi 2.x, Python SDK `qi`).

    python play_on_nao.py ROBOT_IP [naoqi.json]

The robot wakes up, goes to StandInit, plays the dance with ALMotion.angleInterpolation
(absolute angles, times in seconds) and rests. Stay next to it: a dance that falls in
simulation may fall on the robot too (see report.md).
"""
import json
import sys

import qi

ip = sys.argv[1]
path = sys.argv[2] if len(sys.argv) > 2 else "naoqi.json"
with open(path) as handle:
    dance = json.load(handle)
session = qi.Session()
session.connect("tcp://%s:9559" % ip)
motion = session.service("ALMotion")
posture = session.service("ALRobotPosture")
motion.wakeUp()
posture.goToPosture("StandInit", 0.5)
motion.angleInterpolation(dance["names"], dance["angleLists"], dance["timeLists"], True)
motion.rest()
'''


def _json(document) -> str:
    return json.dumps(document, indent=2, sort_keys=False, allow_nan=False) + "\n"


def trajectory_csv(times: np.ndarray, q: np.ndarray, names=JOINT_NAMES) -> str:
    """``time_s`` and one column per joint (``names``, the columns of ``q``)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["time_s", *names])
    for t, row in zip(times, q, strict=True):
        writer.writerow([f"{t:.6f}", *(f"{v:.9f}" for v in row)])
    return out.getvalue()


def naoqi_document(times: np.ndarray, q: np.ndarray) -> dict:
    """``{"names", "angleLists", "timeLists"}`` for ``ALMotion.angleInterpolation``."""
    step = max(1, int(round(1.0 / (NAOQI_RATE_HZ * np.median(np.diff(times))))))
    keep = np.arange(0, len(times), step)
    key_times = [round(float(t - times[0] + NAOQI_LEAD_IN_S), 4) for t in times[keep]]
    names = list(NAOQI_JOINTS)
    columns = [JOINT_NAMES.index(n) for n in names]
    return {
        "names": names,
        "angleLists": [[round(float(q[k, c]), 6) for k in keep] for c in columns],
        "timeLists": [key_times for _ in names],
        "isAbsolute": True,
    }


def metrics_csv(metrics: dict) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["backend", "mode", "measure", "value"])
    for name, result in metrics["backends"].items():
        writer.writerow([name, "", "status", result["status"]])
        for mode in ("kinematic", "dynamic"):
            for key, value in flatten(result.get(mode) or {}).items():
                writer.writerow([name, mode, key, json.dumps(value) if isinstance(
                    value, dict | list) else value])  # fmt: skip
        for mode, block in metrics["timings"]["backends"].get(name, {}).items():
            for key, value in block.items():
                writer.writerow([name, mode, f"timing.{key}", value])
    for key, value in flatten({"kinematic_balance": metrics["kinematic_balance"]}).items():
        writer.writerow(["", "commanded", key, value])
    return out.getvalue()


def write_results(result, out_dir: str | Path, *, started: float | None = None,
                  overwrite: bool = False, run_id: str | None = None) -> Path:  # fmt: skip
    """Write ``result`` (a :class:`dancebench.run.benchmark.RunResult`) into ``out_dir``:
    into a fresh folder beside it, renamed into place only when complete (metrics.json
    last), so a run that fails or is interrupted leaves whatever was at ``out_dir`` intact.
    What is at ``out_dir`` is replaced only if it is missing, empty, reserved by ``run_id``
    or a dancebench result and ``overwrite`` (:func:`dancebench.common.atomic.folder_replacing`)."""
    out = Path(out_dir)
    with folder_replacing(out, kind="run", overwrite=overwrite, run_id=run_id) as staging:
        _write_into(result, staging, started)
    return out


def _write_into(result, out: Path, started: float | None) -> None:
    from dancebench.run.benchmark import trajectory_array

    times, q = trajectory_array(result.dance)
    if result.dance.humanoid is None:  # NAO
        write_text(out / "trajectory.csv", trajectory_csv(times, q))
        write_text(out / "naoqi.json", _json(naoqi_document(times, q)))
        write_text(out / "play_on_nao.py", PLAY_SCRIPT)
    else:
        write_text(out / "trajectory.csv",
                   trajectory_csv(times, q, result.dance.model.joint_names))  # fmt: skip
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **result.series)
    write_bytes(out / "series.npz", buffer.getvalue())
    write_text(out / "metrics.csv", metrics_csv(result.metrics))
    write_report: Callable[..., dict] | None
    try:
        from dancebench.report import write_report
    except ImportError:  # the report module is optional for a run
        write_report = None
    metrics = result.metrics

    def stop_the_clock(render_s: float | None = None) -> None:
        """The run's one wall time: the whole command up to the report's text (its figures
        included), the same in report.md, metrics.json and the terminal."""
        if render_s is not None:
            metrics["timings"]["report_s"] = round(float(render_s), 6)
        if started is not None:
            from dancebench.run.benchmark import wall_over_step

            metrics["timings"]["wall_s"] = round(time.perf_counter() - started, 6)
            metrics["timings"]["wall_over_engine_step"] = wall_over_step(metrics["timings"])
            metrics["timings"]["wall_includes_report"] = render_s is not None

    if write_report is not None:
        write_report(metrics, result.series, out, on_rendered=stop_the_clock)
    else:
        stop_the_clock()
    write_text(out / "metrics.json", _json(metrics))


def without_timings(metrics: dict) -> dict:
    """``metrics`` without its run-to-run varying block (for comparing two runs)."""
    return {k: v for k, v in metrics.items() if k != "timings"}
