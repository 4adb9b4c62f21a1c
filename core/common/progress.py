"""Progress of long steps: a bar on a terminal, plain lines otherwise, nothing when quiet."""

from __future__ import annotations

import sys
import time


class Progress:
    """Reports ``done / total`` of a named step to ``stream`` (stderr by default).

    On a terminal it redraws one bar line; elsewhere (CI logs, pipes) it prints a line at
    every quarter, so logs stay short and readable.
    """

    def __init__(self, quiet: bool = False, stream=None) -> None:
        self.quiet = quiet
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._label, self._start, self._last_quarter = "", 0.0, -1
        self._tasks: dict[str, tuple] = {}
        self._quarters: dict[tuple, int] = {}

    def step(self, label: str) -> None:
        """Start a new step called ``label``."""
        self._label, self._start, self._last_quarter = label, time.perf_counter(), -1
        if not self.quiet and not self.tty:
            print(f"[dancebench] {label} ...", file=self.stream, flush=True)

    def update(self, done: int, total: int) -> None:
        if self.quiet or total <= 0:
            return
        elapsed = time.perf_counter() - self._start
        if self.tty:
            width = 30
            filled = int(width * done / total)
            bar = "#" * filled + "-" * (width - filled)
            end = "\n" if done >= total else ""
            print(f"\r{self._label:<32} [{bar}] {done}/{total} {elapsed:5.1f} s", end=end,
                  file=self.stream, flush=True)  # fmt: skip
            return
        quarter = 4 * done // total
        if quarter > self._last_quarter and quarter in (1, 2, 3, 4):
            self._last_quarter = quarter
            print(f"[dancebench] {self._label}: {25 * quarter}% ({done}/{total}, "
                  f"{elapsed:.1f} s)", file=self.stream, flush=True)  # fmt: skip

    def task(self, name: str, label: str, done: int, total: int) -> None:
        """Progress of one of several tasks running at once (the engines of a run)."""
        if self.quiet or total <= 0:
            return
        self._tasks[name] = (label, done, total)
        if self.tty:
            parts = [f"{label} {100 * d // t:3d}%" if label != "done" else f"{n} done"
                     for n, (label, d, t) in self._tasks.items()]  # fmt: skip
            print("\r" + " | ".join(parts)[:150], end="", file=self.stream, flush=True)
            if all(label == "done" for label, _, _ in self._tasks.values()):
                print(file=self.stream, flush=True)
            return
        quarter = 4 * done // total
        key = (name, label)
        if label != "done" and quarter > self._quarters.get(key, -1) and quarter in (0, 2, 4):
            self._quarters[key] = quarter
            state = "started" if quarter == 0 else f"{25 * quarter}%"
            print(f"[dancebench] {label}: {state} ({done}/{total})", file=self.stream,
                  flush=True)  # fmt: skip

    def note(self, message: str) -> None:
        """A one-off line (a result, a warning)."""
        if not self.quiet:
            print(f"[dancebench] {message}", file=self.stream, flush=True)
