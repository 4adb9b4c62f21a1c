"""Progress of long steps: a bar on a terminal, plain lines otherwise, nothing when quiet."""

from __future__ import annotations

import sys
import time

#: an estimate of the time left is shown once a step has run this long [s] (before, the rate
#: is noise)
ETA_AFTER_S = 2.0
_CLEAR = "\r\x1b[2K"  # carriage return, then erase the line: a shorter redraw leaves nothing


def eta(elapsed: float, done: int, total: int) -> str:
    """``", 12 s left"`` (the time left at the rate so far [s]); "" before
    :data:`ETA_AFTER_S`, with nothing done yet, or when finished."""
    if elapsed < ETA_AFTER_S or done <= 0 or done >= total:
        return ""
    return f", {elapsed * (total - done) / done:.0f} s left"


class Progress:
    """Reports ``done / total`` of a named step to ``stream`` (stderr by default).

    On a terminal it clears and redraws one line, with the time left on long steps;
    elsewhere (CI logs, pipes) it prints a line at every quarter (every tenth with
    ``verbose``), so logs stay short and readable. ``quiet``: nothing at all.
    """

    def __init__(self, quiet: bool = False, stream=None, verbose: bool = False) -> None:
        self.quiet = quiet
        self.verbose = verbose and not quiet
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
            print(f"{_CLEAR}{self._label:<32} [{bar}] {done}/{total} {elapsed:5.1f} s"
                  f"{eta(elapsed, done, total)}", end=end, file=self.stream,
                  flush=True)  # fmt: skip
            return
        parts = 10 if self.verbose else 4
        part = parts * done // total
        if part > self._last_quarter and 1 <= part <= parts:
            self._last_quarter = part
            print(f"[dancebench] {self._label}: {100 * part // parts}% ({done}/{total}, "
                  f"{elapsed:.1f} s{eta(elapsed, done, total)})", file=self.stream,
                  flush=True)  # fmt: skip

    def task(self, name: str, label: str, done: int, total: int) -> None:
        """Progress of one of several tasks running at once (the engines of a run)."""
        if self.quiet or total <= 0:
            return
        self._tasks[name] = (label, done, total)
        if self.tty:
            parts = [f"{label} {100 * d // t:3d}%" if label != "done" else f"{n} done"
                     for n, (label, d, t) in self._tasks.items()]  # fmt: skip
            print(_CLEAR + " | ".join(parts)[:150], end="", file=self.stream, flush=True)
            if all(label == "done" for label, _, _ in self._tasks.values()):
                print(file=self.stream, flush=True)
            return
        quarter = 4 * done // total
        key = (name, label)
        shown = (0, 1, 2, 3, 4) if self.verbose else (0, 2, 4)
        if label != "done" and quarter > self._quarters.get(key, -1) and quarter in shown:
            self._quarters[key] = quarter
            # "started", not "started (0/1)": a count of nothing done says nothing
            state = "started" if quarter == 0 else f"{25 * quarter}% ({done}/{total})"
            print(f"[dancebench] {label}: {state}", file=self.stream, flush=True)

    def note(self, message: str) -> None:
        """A one-off line (a result, a warning)."""
        if not self.quiet:
            print(f"[dancebench] {message}", file=self.stream, flush=True)
