"""The local executor: long-lived worker processes on this machine, one task at a time each.

Why not :class:`concurrent.futures.ProcessPoolExecutor`: when one of its workers dies (an
engine segfault, the OOM killer), every pending future fails with ``BrokenProcessPool`` and
nobody knows which task killed it. Here each worker has its own pipe, so a death is the
failure of exactly the task it was running; a fresh worker takes its place and the others
carry on.

Workers are spawned (not forked: a clean interpreter, as a Ray worker is) with one BLAS/OpenMP
thread, as Ray gives its one-CPU tasks: N workers on N cores do not oversubscribe them, and
both executors compute with the same thread counts. They ignore SIGINT, so that Ctrl-C reaches
the driver alone, which stops them.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from multiprocessing.connection import wait

#: Set in workers unless the user has set them.
THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
STOP_TIMEOUT_S = 10.0  # [s] for an idle worker to exit after being told to


def _serve(conn, driver: int | None = None) -> None:
    """A worker's loop: receive ``(function, args)``, send ``(ok, value or error text)``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_driver(driver)
    while True:
        try:
            message = conn.recv()
        except EOFError:  # the driver is gone
            return
        if message is None:
            return
        function, args = message
        try:
            reply = (True, function(*args))
        except Exception as error:  # reported to the driver as this task's failure
            reply = (False, f"{type(error).__name__}: {error}")
        conn.send(reply)


def _die_with_driver(driver: int | None) -> None:
    """Have the kernel kill this worker when its driver dies (Linux), however it dies
    (SIGTERM, SIGKILL, a crash): no orphan goes on running and writing a case. (A worker's
    own engine processes, with --jobs, die with it the same way.)"""
    import ctypes

    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (AttributeError, OSError):  # not Linux: the worker ends on the pipe's EOF
        return
    if driver is not None and os.getppid() != driver:  # it died before prctl took effect
        os._exit(1)


def exit_text(code: int | None) -> str:
    """How a worker process ended, in words: ``killed by SIGKILL``, ``exit status 3``."""
    if code is not None and code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


def usable_cpus() -> int:
    """CPUs this process may run on (a taskset or cgroup cpuset can allow fewer than exist)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class _Worker:
    def __init__(self, context) -> None:
        self.conn, child = context.Pipe()
        # Not a daemon: a case may start processes of its own (--jobs). A worker dies with
        # its driver (_die_with_driver).
        self.process = context.Process(target=_serve, args=(child, os.getpid()))
        saved = {k: os.environ.get(k) for k in THREAD_ENV}
        os.environ.update({k: v for k, v in THREAD_ENV.items() if saved[k] is None})
        try:
            self.process.start()  # a spawned child copies os.environ here
        finally:
            for key, value in saved.items():
                if value is None:
                    os.environ.pop(key, None)
        child.close()


class LocalPool:
    """``workers`` processes; :meth:`map_unordered` yields results as tasks finish.

    Use as a context manager: leaving it stops the workers (at once if leaving on an error
    or an interrupt, so a Ctrl-C does not wait for running tasks).
    """

    name = "local"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, workers or usable_cpus())
        self._context = multiprocessing.get_context("spawn")
        self._all: list[_Worker] = []

    def describe(self) -> str:
        return f"{self.workers} local worker process{'es' if self.workers > 1 else ''}"

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(self, kind, error, trace) -> None:
        self.close(graceful=kind is None)

    def map_unordered(
        self, function: Callable, tasks: Iterable[tuple]
    ) -> Iterator[tuple[int, object, str | None]]:
        """Yield ``(task index, function(*task), None)`` or ``(task index, None, error)`` in
        completion order; ``error`` says what the task raised or how its worker died.
        ``function`` must be importable by name (it is pickled by reference)."""
        pending = deque(enumerate(tasks))
        idle: list[_Worker] = []
        busy: dict[_Worker, int] = {}
        while pending or busy:
            while pending and len(busy) < self.workers:
                worker = self._idle_worker(idle)
                index, args = pending.popleft()
                worker.conn.send((function, args))
                busy[worker] = index
            ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
            for worker, index in list(busy.items()):
                if worker.conn not in ready and worker.process.sentinel not in ready:
                    continue
                del busy[worker]
                try:
                    ok, value = worker.conn.recv() if worker.conn.poll() else (None, None)
                except (EOFError, OSError):
                    ok = None
                if ok is None:  # no reply: the worker died running this task
                    worker.process.join(STOP_TIMEOUT_S)
                    self._discard(worker)
                    yield index, None, f"worker process died ({exit_text(worker.process.exitcode)})"
                    continue
                idle.append(worker)
                yield (index, value, None) if ok else (index, None, value)

    def _idle_worker(self, idle: list[_Worker]) -> _Worker:
        while idle:
            worker = idle.pop()
            if worker.process.is_alive():
                return worker
            self._discard(worker)
        worker = _Worker(self._context)
        self._all.append(worker)
        return worker

    def _discard(self, worker: _Worker) -> None:
        worker.conn.close()
        if worker in self._all:
            self._all.remove(worker)

    def close(self, graceful: bool = True) -> None:
        """Stop every worker: asked to exit when idle, terminated when not ``graceful``."""
        for worker in self._all:
            if graceful:
                try:
                    worker.conn.send(None)
                except OSError:
                    pass
            else:
                worker.process.terminate()
        for worker in self._all:
            worker.process.join(STOP_TIMEOUT_S)
            if worker.process.is_alive():
                worker.process.kill()
                worker.process.join()
            worker.conn.close()
        self._all.clear()
