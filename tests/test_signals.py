"""Ctrl-C and SIGTERM: workers end with their run, one line, nothing complete-looking left
(issue 12, item 9). Real processes, real signals."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dancebench.data import clips

SHORT = next(c for c in clips() if "05_03" in c.name)
DEADLINE_S = 120  # only a hung test fails on it; nothing here measures speed


def group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def children(pid: int) -> set[int]:
    out: set[int] = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        text = (task / "children").read_text().split()
        out.update(int(p) for p in text)
    return out


def alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
    except (FileNotFoundError, IndexError):
        return False


def wait_for(condition, what: str) -> None:
    deadline = time.monotonic() + DEADLINE_S
    while not condition():
        assert time.monotonic() < deadline, what
        time.sleep(0.05)


@pytest.mark.slow  # a long run: in the slow set CI runs once
@pytest.mark.parametrize("jobs", ["1", "2"])
def test_ctrl_c_during_a_run_stops_it_with_one_line_and_exit_130(tmp_path, jobs):
    out = tmp_path / "run"
    command = [sys.executable, "-m", "dancebench", "run", "--mocap", str(SHORT), "--mode",
               "dynamic", "--backends", "pybullet,dart", "--jobs", jobs, "--out", str(out)]
    run = subprocess.Popen(command, start_new_session=True, stderr=subprocess.PIPE, text=True,
                           env={**os.environ, "PYTHONUNBUFFERED": "1"})  # fmt: skip
    lines = []
    while not any("dynamic" in line for line in lines):  # an engine is playing the dance
        line = run.stderr.readline()
        assert line, "".join(lines)
        lines.append(line)
    os.killpg(run.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole group
    rest = run.stderr.read()
    assert run.wait(DEADLINE_S) == 130, rest
    run.stderr.close()
    assert "Traceback" not in rest and "KeyboardInterrupt" not in rest, rest
    assert rest.strip().splitlines()[-1] == "dancebench: interrupted; nothing was written"
    # the engine workers are gone with it, and nothing is left that looks like a result
    wait_for(lambda: not group_alive(run.pid), "engine workers outlived the run")
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == []


def test_sigterm_of_a_sweep_driver_ends_its_workers(tmp_path):
    out = tmp_path / "sweep"
    command = [sys.executable, "-m", "dancebench", "sweep", "--clips", SHORT.stem, "--seeds",
               "0-7", "--mode", "dynamic", "--backends", "pybullet", "--workers", "2", "--out",
               str(out), "--quiet"]  # fmt: skip
    driver = subprocess.Popen(command, start_new_session=True, stderr=subprocess.DEVNULL)
    wait_for(lambda: (out / "sweep.json").exists(), "the sweep did not start")
    wait_for(lambda: len(children(driver.pid)) >= 2, "no workers")
    workers = children(driver.pid)
    time.sleep(1.0)  # the workers are into their first cases (each takes seconds)
    finished = sorted(out.glob("*/*/metrics.json"))
    driver.terminate()
    driver.wait(DEADLINE_S)
    wait_for(lambda: not any(alive(p) for p in workers), "workers outlived their driver")
    # an orphan would have gone on and finished the case it was running
    assert sorted(out.glob("*/*/metrics.json")) == finished
    try:  # the multiprocessing resource tracker ends when the last of them has
        wait_for(lambda: not group_alive(driver.pid), "processes of the sweep are left")
    finally:
        if group_alive(driver.pid):
            os.killpg(driver.pid, signal.SIGKILL)
