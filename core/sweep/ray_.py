"""The Ray executor: each task is a one-CPU Ray task, on a local Ray or a cluster.

Only this module imports ``ray`` (named ``ray_`` so it cannot shadow it), and only when a
:class:`RayPool` is made: without Ray, ``--executor ray`` is a one-line error with the fix.

- ``address=None`` starts a new local Ray (``address="local"``: it never joins a cluster
  someone else started on this machine), with ``workers`` CPUs if given;
- ``address="auto"`` joins the cluster this machine belongs to, any other address that one;
- if Ray is already initialised in this process (a test, a notebook), that instance is used
  and left running.

On a cluster every node needs dancebench installed and the clips and the sweep folder at the
same paths (a shared file system): a task reads its clip and writes its case folder itself,
and refuses a clip whose SHA-256 differs from the planned one.

Tasks have ``max_retries=0``: Ray does not retry on its own. A task whose worker or node
was lost (a node leaving the cluster, a crashed worker process) is submitted again, up to
:data:`RESUBMITS` times, and runs on a node that is still there; after that it is reported as
that task's failure, as in the local executor, and a re-run of the sweep retries it. A case
that its lost worker had already finished is not written again
(:func:`dancebench.sweep.case.run_case` skips a finished case).
"""

from __future__ import annotations

import logging
import os
import uuid
from collections import deque
from collections.abc import Callable, Iterable, Iterator

from dancebench.common.errors import DanceBenchError

INSTALL = "pip install 'dancebench[ray]'"
RESUBMITS = 3  #: times a task whose worker or node was lost is submitted again


#: Ray (>= 2.52) reads its cluster token from this variable, else from ~/.ray/auth_token,
#: which it generates and saves on a first ray.init: a local sweep would write outside --out
TOKEN_VARIABLE = "RAY_AUTH_TOKEN"


def _session_token() -> str | None:
    """A token for the local cluster this sweep starts, in the environment its processes
    inherit (so Ray saves none in the home folder); None if the user set one."""
    if os.environ.get(TOKEN_VARIABLE) or os.environ.get("RAY_AUTH_TOKEN_PATH"):
        return None
    token = uuid.uuid4().hex
    os.environ[TOKEN_VARIABLE] = token
    return token


def import_ray():
    try:
        import ray
    except ImportError as error:
        raise DanceBenchError(
            f"--executor ray: Ray is not installed ({error}); fix: {INSTALL}"
        ) from error
    return ray


def _call(function: Callable, *args):
    """The Ray task: ``function(*args)``. Ray only takes Python functions as tasks; through
    this one any picklable callable runs, as in the local pool."""
    return function(*args)


class RayPool:
    """Ray tasks behind the same interface as :class:`dancebench.sweep.local.LocalPool`.

    ``workers``, if given, caps the tasks in flight (and sizes a local Ray it starts)."""

    name = "ray"

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        self.ray = import_ray()
        self.address, self.workers = address, workers
        self._started = False
        self._running: dict = {}
        self._token: str | None = None

    def describe(self) -> str:
        """Where the tasks run (call inside the ``with``)."""
        cpus = self.ray.cluster_resources().get("CPU", 0)
        where = "Ray" if self.address is None else f"the Ray cluster at {self.address}"
        return f"{where} ({cpus:g} CPUs)"

    def __enter__(self) -> RayPool:
        ray = self.ray
        if ray.is_initialized():
            return self
        try:
            if self.address is None:
                self._token = _session_token()
                ray.init(address="local", num_cpus=self.workers, include_dashboard=False,
                         logging_level=logging.WARNING)  # fmt: skip
            else:
                ray.init(address=self.address, logging_level=logging.WARNING)
        except Exception as error:  # ConnectionError, RuntimeError, ...: all say "no Ray here"
            if self._token is not None:
                os.environ.pop(TOKEN_VARIABLE, None)
                self._token = None
            where = "start a local Ray" if self.address is None else f"join {self.address!r}"
            raise DanceBenchError(f"--address: cannot {where}: {type(error).__name__}: "
                                  f"{error}") from error  # fmt: skip
        self._started = True
        return self

    def __exit__(self, kind, error, trace) -> None:
        for ref in self._running:  # an interrupt or error: do not leave tasks behind
            self.ray.cancel(ref, force=True)
        self._running.clear()
        if self._started:
            self.ray.shutdown()
            self._started = False
        if self._token is not None:
            os.environ.pop(TOKEN_VARIABLE, None)
            self._token = None

    def map_unordered(
        self, function: Callable, tasks: Iterable[tuple]
    ) -> Iterator[tuple[int, object, str | None]]:
        """As :meth:`dancebench.sweep.local.LocalPool.map_unordered`."""
        ray = self.ray
        remote = ray.remote(num_cpus=1, max_retries=0)(_call)
        errors = ray.exceptions
        lost = (errors.NodeDiedError, errors.WorkerCrashedError, errors.ObjectLostError)
        pending = deque(enumerate(tasks))
        arguments = dict(pending)
        resubmitted = dict.fromkeys(arguments, 0)
        limit = self.workers or len(pending) or 1
        running = self._running
        while pending or running:
            while pending and len(running) < limit:
                index, args = pending.popleft()
                running[remote.remote(function, *args)] = index
            done, _ = ray.wait(list(running), num_returns=1)
            for ref in done:
                index = running.pop(ref)
                try:
                    value = ray.get(ref)
                except errors.RayTaskError as error:  # the function raised
                    cause = error.cause
                    yield index, None, f"{type(cause).__name__}: {cause}"
                except lost as error:  # its worker or node is gone: run it elsewhere
                    if resubmitted[index] < RESUBMITS:
                        resubmitted[index] += 1
                        pending.appendleft((index, arguments[index]))
                        continue
                    yield index, None, f"Ray: {type(error).__name__}: {error}"
                except errors.RayError as error:
                    yield index, None, f"Ray: {type(error).__name__}: {error}"
                else:
                    yield index, value, None
