"""Run jobs as Ray actors, on a cluster or a local Ray instance.

``backend="ray"`` in ``parallel.run_jobs`` ends up here, and in ``evaluation.runner.run_evaluation``
through ``evaluation.ray_workers`` (which gives this module the episode jobs: nothing here
knows of episodes or imports evaluation). ``address`` names a running cluster (``ray.init(address=...)``, e.g. ``"HEAD:6379"`` or
``"auto"``); without it a local instance with ``workers`` CPUs is started for the run and shut
down after it. When Ray is already initialised in this process, that instance is used as it is
and left running.

Each worker is one actor holding one CPU. It builds what it needs once (the environment and
the agent, or runs the job initializer) and then runs one job at a time; the parent sends a
worker its next job when the last one is back, so results arrive in completion order. A worker
only gets jobs once it has started, so actors the cluster cannot place yet just wait.

A worker that dies (killed, out of memory, its node lost) loses nothing: the parent gives its
unfinished job to another worker, starts a replacement, and every job's result is handed on
exactly once. Up to ``DEATHS_PER_WORKER`` deaths per worker are tolerated; a worker whose
setup raises fails the run at once (it would fail again).

``ray`` is imported only when a Ray backend is used: without it everything else imports and
works, and asking for it raises ``RayNotInstalledError`` with the one-line install hint.
"""

from __future__ import annotations

import logging
import socket
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from contextlib import closing, contextmanager
from functools import partial
from typing import Any, TypeVar

from .errors import DreamwalkerError
from .execution import BACKENDS

J = TypeVar("J")
R = TypeVar("R")


INSTALL_HINT = "pip install 'dreamwalker[ray]'"

DEATHS_PER_WORKER = 3
"""Worker deaths tolerated in one run, per requested worker, before the run fails."""

_log = logging.getLogger(__name__)


class RayNotInstalledError(DreamwalkerError, ImportError):
    """The Ray backend was asked for but ``ray`` is not installed."""


class RayWorkerError(DreamwalkerError):
    """Ray workers could not be started, or kept dying, or the cluster cannot be reached."""


# --- choosing and connecting ----------------------------------------------------------------


def check_backend(backend: str, address: str | None = None) -> None:
    """Fail in one line before any work when ``backend`` is unknown, ``address`` is given
    without the Ray backend, or the Ray backend is asked for without ray installed."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}; got {backend!r}")
    if address is not None and backend != "ray":
        raise ValueError(f"address {address!r} is only used with backend 'ray'")
    if backend == "ray":
        import_ray()


def import_ray() -> Any:
    """The ``ray`` module; ``RayNotInstalledError`` (one line) when it is not installed."""
    try:
        import ray
    except ImportError:
        raise RayNotInstalledError(
            f"the ray backend needs ray, which is not installed: {INSTALL_HINT}"
        ) from None
    return ray


@contextmanager
def ray_session(address: str | None, num_cpus: int) -> Iterator[Any]:
    """Ray for the duration of the block (yields the ``ray`` module).

    Uses the instance already initialised in this process if there is one (left running),
    else connects to the cluster at ``address``, else starts a local instance with
    ``num_cpus`` CPUs; what it connected or started it shuts down after the block.
    """
    ray = import_ray()
    if ray.is_initialized():
        yield ray
        return
    if address is not None:
        _check_reachable(address)
    try:
        if address is None:
            ray.init(num_cpus=num_cpus, include_dashboard=False)
        else:
            ray.init(address=address)
    except (ConnectionError, RuntimeError, ValueError) as error:
        where = "a local Ray instance" if address is None else f"the Ray cluster at {address}"
        raise RayWorkerError(f"cannot start or reach {where}: {_first_line(error)}") from None
    try:
        yield ray
    finally:
        ray.shutdown()


def _check_reachable(address: str, timeout_s: float = 10.0) -> None:
    """Fail in one line when a ``host:port`` address takes no TCP connection (``ray.init``
    itself waits minutes on a wrong one); other forms (``auto``, ``ray://...``) are left to
    Ray."""
    host, _, port = address.rpartition(":")
    if not host or "/" in address or not port.isdigit():
        return
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as error:
        raise RayWorkerError(f"cannot reach the Ray cluster at {address}: {error}") from None


def _first_line(error: BaseException) -> str:
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    return lines[0] if lines else type(error).__name__


def _last_line(error: BaseException) -> str:
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    return lines[-1] if lines else type(error).__name__


# --- the worker actor -----------------------------------------------------------------------


class DreamwalkerWorker:
    """One Ray worker (made an actor with ``ray.remote`` when used): ``setup()`` runs once in
    the actor and returns the function that every job is then handed to."""

    def __init__(self, setup: Callable[[], Callable[[Any], Any]]):
        self._run = setup()

    def ready(self) -> bool:
        """Returns once the actor is built (its setup done)."""
        return True

    def run(self, job: Any) -> Any:
        """The result of one job."""
        return self._run(job)


class _ActorPool:
    """The actors of one run and their calls in flight (at most one job per actor)."""

    def __init__(self, ray: Any, setup: Callable[[], Callable[[Any], Any]], max_deaths: int):
        self._ray = ray
        self._actor_class = ray.remote(num_cpus=1, max_restarts=0)(DreamwalkerWorker)
        self._setup = setup
        self._max_deaths = max_deaths
        self._deaths = 0
        self._idle: list[Any] = []
        self._calls: dict[Any, tuple[Any, int | None]] = {}
        """Object ref -> (actor, job index); index ``None`` is the actor's ``ready`` call."""

    @property
    def running(self) -> bool:
        """Whether any job is in flight."""
        return any(index is not None for _, index in self._calls.values())

    def start_actor(self) -> None:
        """Start one actor; it takes jobs once its ``ready`` call is back."""
        actor = self._actor_class.remote(self._setup)
        self._calls[actor.ready.remote()] = (actor, None)

    def assign(self, pending: deque[int], jobs: Sequence[Any]) -> None:
        """Give the next pending job indices to idle actors."""
        while pending and self._idle:
            actor = self._idle.pop()
            index = pending.popleft()
            self._calls[actor.run.remote(jobs[index])] = (actor, index)

    def next_result(self, pending: deque[int]) -> tuple[int, Any] | None:
        """Wait for the next call to finish: ``(job index, result)`` for a job, ``None`` for an
        actor that became ready or died (its job is put back at the front of ``pending``).
        A job's own exception is raised as ``ray.get`` raises it."""
        ready, _ = self._ray.wait(list(self._calls), num_returns=1)
        actor, index = self._calls.pop(ready[0])
        try:
            value = self._ray.get(ready[0])
        except self._ray.exceptions.RayActorError as error:
            self._replace(actor, error, index)
            if index is not None:
                pending.appendleft(index)
            return None
        self._idle.append(actor)
        return None if index is None else (index, value)

    def _replace(self, actor: Any, error: Exception, index: int | None) -> None:
        """Kill a dead (or unreachable) actor and start another; raise when its setup failed
        or too many have died."""
        if getattr(error, "actor_init_failed", False):
            raise RayWorkerError(f"a Ray worker could not be built: {_last_line(error)}")
        self._deaths += 1
        if self._deaths > self._max_deaths:
            raise RayWorkerError(
                f"{self._deaths} Ray workers died in this run (the last: {_first_line(error)})"
            )
        job = "while starting" if index is None else f"running job {index}, which is re-queued"
        _log.warning("a Ray worker died %s; starting another", job)
        self._ray.kill(actor, no_restart=True)
        self.start_actor()

    def close(self) -> None:
        """Kill every actor of the run."""
        actors = self._idle + [actor for actor, _ in self._calls.values()]
        self._idle, self._calls = [], {}
        for actor in actors:
            self._ray.kill(actor, no_restart=True)


def map_unordered(
    setup: Callable[[], Callable[[J], R]],
    jobs: Sequence[J],
    workers: int,
    address: str | None = None,
) -> Iterator[tuple[int, R]]:
    """``(index, result)`` of every job, in completion order, from ``workers`` Ray actors.

    Each actor calls ``setup()`` once (``setup`` must be picklable) and hands every job it gets
    to the function that returned. A dying actor's job is re-run on another one, so every index
    comes exactly once (see the module docstring); a job's own exception is raised.
    """
    if not jobs:
        return
    count = max(1, min(workers, len(jobs)))
    with ray_session(address, num_cpus=count) as ray:
        pool = _ActorPool(ray, setup, max_deaths=DEATHS_PER_WORKER * count)
        pending = deque(range(len(jobs)))
        try:
            for _ in range(count):
                pool.start_actor()
            while pending or pool.running:
                pool.assign(pending, jobs)
                outcome = pool.next_result(pending)
                if outcome is not None:
                    pool.assign(pending, jobs)  # keep the workers busy while the caller works
                    yield outcome
        finally:
            pool.close()


# --- generic jobs (parallel.run_jobs) -------------------------------------------------------


def _job_runner(fn: Callable[[J], R], initializer: Callable[[], None] | None) -> Callable[[J], R]:
    """Worker setup for generic jobs: run ``initializer`` once, then call ``fn`` per job."""
    if initializer is not None:
        initializer()
    return fn


def run_jobs_on_ray(
    fn: Callable[[J], R],
    jobs: Sequence[J],
    workers: int,
    on_result: Callable[[J, R], Any],
    initializer: Callable[[], None] | None = None,
    address: str | None = None,
) -> None:
    """``parallel.run_jobs`` on Ray: ``on_result(job, fn(job))`` for every job, in completion
    order, with ``fn(job)`` run on ``workers`` Ray workers (``initializer`` once in each;
    ``fn``, the jobs and ``initializer`` picklable). An exception of ``fn`` is raised here."""
    setup = partial(_job_runner, fn, initializer)
    with closing(map_unordered(setup, jobs, workers, address)) as results:
        for index, result in results:
            on_result(jobs[index], result)


__all__ = [
    "BACKENDS",
    "DEATHS_PER_WORKER",
    "INSTALL_HINT",
    "DreamwalkerWorker",
    "RayNotInstalledError",
    "RayWorkerError",
    "check_backend",
    "import_ray",
    "map_unordered",
    "ray_session",
    "run_jobs_on_ray",
]
