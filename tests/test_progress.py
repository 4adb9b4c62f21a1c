"""Progress lines (issue 27): redrawn and cleared on a terminal, the time left on long work,
never "started (0/1)", -q silent and -v more detailed in logs."""

from __future__ import annotations

import io

from dancebench.common import progress as progress_module
from dancebench.common.progress import Progress, eta


class Terminal(io.StringIO):
    def isatty(self):
        return True


def clock(monkeypatch, times):
    ticks = iter(times)
    monkeypatch.setattr(progress_module.time, "perf_counter", lambda: next(ticks))


def test_the_time_left_is_the_rate_so_far():
    assert eta(10.0, 25, 100) == ", 30 s left"
    assert eta(1.0, 25, 100) == ""  # too early: the rate is noise
    assert eta(10.0, 0, 100) == "" and eta(10.0, 100, 100) == ""


def test_a_log_gets_quarters_with_the_time_left_and_verbose_gets_tenths(monkeypatch):
    log = io.StringIO()
    clock(monkeypatch, [0.0] + [4.0 * k for k in range(1, 11)])
    p = Progress(stream=log)
    p.step("mujoco dynamic")
    for done in range(1, 11):
        p.update(done * 10, 100)
    lines = log.getvalue().splitlines()
    assert lines[0] == "[dancebench] mujoco dynamic ..."
    # each quarter once, when it is passed (at 30, 50, 80 and 100 of 100)
    assert [line.split(": ")[1].split(" ")[0] for line in lines[1:]] == ["25%", "50%", "75%",
                                                                         "100%"]  # fmt: skip
    assert "(30/100, 12.0 s, 28 s left)" in lines[1] and "left" not in lines[-1]
    verbose = io.StringIO()
    clock(monkeypatch, [0.0] + [4.0 * k for k in range(1, 11)])
    p = Progress(stream=verbose, verbose=True)
    p.step("x")
    for done in range(1, 11):
        p.update(done * 10, 100)
    assert len(verbose.getvalue().splitlines()) == 11


def test_a_terminal_line_is_cleared_and_redrawn(monkeypatch):
    screen = Terminal()
    clock(monkeypatch, [0.0, 5.0, 10.0])
    p = Progress(stream=screen)
    p.step("dart kinematic")
    p.update(50, 100)
    p.update(100, 100)
    text = screen.getvalue()
    assert text.startswith("\r\x1b[2K") and text.count("\r\x1b[2K") == 2
    assert "50/100" in text and "5 s left" in text and text.endswith("\n")


def test_tasks_say_started_without_a_count_of_nothing(monkeypatch):
    log = io.StringIO()
    p = Progress(stream=log)
    p.task("mujoco", "mujoco dynamic", 0, 1)
    p.task("mujoco", "mujoco dynamic", 1, 2)
    p.task("mujoco", "mujoco dynamic", 2, 2)
    lines = log.getvalue().splitlines()
    assert lines == ["[dancebench] mujoco dynamic: started",
                     "[dancebench] mujoco dynamic: 50% (1/2)",
                     "[dancebench] mujoco dynamic: 100% (2/2)"]  # fmt: skip
    assert "(0/1)" not in log.getvalue()


def test_quiet_is_silent():
    log = Terminal()
    p = Progress(quiet=True, verbose=True, stream=log)
    p.step("x")
    p.update(1, 2)
    p.task("a", "a", 0, 1)
    p.note("result")
    assert log.getvalue() == ""
