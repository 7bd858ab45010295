"""One way to run independent jobs in worker processes (houses to generate, render or grow),
and torch's thread count for work in this process.

``run_jobs(fn, jobs, workers, on_result)`` calls ``fn(job)`` for every job and hands each result
to ``on_result(job, result)`` as it finishes, so callers can cache and report progress as they
go. With ``workers <= 1`` (or a single job) everything runs in this process, in order. Otherwise
the jobs run in "spawn" processes (``fn`` and the jobs must be picklable) and results arrive in
completion order. The pool fails loudly: a worker that dies raises ``BrokenProcessPool``
instead of hanging, and an interrupt or error cancels the jobs still queued. A worker whose
parent dies (a command killed with ``kill -9``, a closed terminal) exits within
``PARENT_POLL_S`` even in the middle of a job, so no orphan goes on working; a pool's workers
would otherwise wait on their job queue for ever.

With ``backend="ray"`` the jobs run on ``workers`` Ray workers instead, on the cluster at
``address`` or a local Ray instance (``ray_backend.run_jobs_on_ray``); a worker that dies there
has its job re-run on another.
"""

from __future__ import annotations

import functools
import multiprocessing
import os
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from typing import Any, TypeVar

J = TypeVar("J")
R = TypeVar("R")

PARENT_POLL_S = 1.0
"""How often (seconds) a pool worker checks that the process that started it is alive."""


def _exit_when_orphaned(parent_pid: int, poll_s: float) -> None:
    # A process whose parent dies is adopted by another (init or a subreaper): its parent id
    # changes. os._exit skips cleanup that could block on the dead parent's pipes.
    while True:
        time.sleep(poll_s)
        if os.getppid() != parent_pid:
            os._exit(1)


def watch_parent(parent_pid: int, poll_s: float = PARENT_POLL_S) -> None:
    """In a worker process: end it (exit code 1) within ``poll_s`` of its parent
    ``parent_pid`` dying, whatever it is doing (a daemon thread watches)."""
    if os.getppid() != parent_pid:
        os._exit(1)
    threading.Thread(
        target=_exit_when_orphaned, args=(parent_pid, poll_s), daemon=True, name="watch-parent"
    ).start()


def _init_worker(parent_pid: int, initializer: Callable[[], None] | None) -> None:
    watch_parent(parent_pid)
    if initializer is not None:
        initializer()


def run_jobs(
    fn: Callable[[J], R],
    jobs: Sequence[J],
    workers: int,
    on_result: Callable[[J, R], Any],
    initializer: Callable[[], None] | None = None,
    backend: str = "local",
    address: str | None = None,
) -> None:
    """Run ``fn`` over ``jobs`` (see the module docstring); ``initializer`` runs once in each
    worker process (not in this process). ``backend``: ``local`` or ``ray``; ``address``: the
    Ray cluster (``ray`` only; ``None`` starts a local Ray instance)."""
    if backend != "local" or address is not None:
        from .ray_backend import check_backend, run_jobs_on_ray

        check_backend(backend, address)
        run_jobs_on_ray(fn, jobs, workers, on_result, initializer, address)
        return
    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            on_result(job, fn(job))
        return
    context = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(
        max_workers=workers,
        mp_context=context,
        initializer=functools.partial(_init_worker, os.getpid(), initializer),
    )
    try:
        futures = {pool.submit(fn, job): job for job in jobs}
        for future in as_completed(futures):
            on_result(futures[future], future.result())
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


@contextmanager
def torch_threads(count: int) -> Iterator[None]:
    """Run the block with ``count`` torch threads, restoring the previous count after. Small
    batches (F_d, the waypoint predictor at batch 1) are no faster on two threads here, and
    many times slower when other processes compete for the cores."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(count)
    try:
        yield
    finally:
        torch.set_num_threads(before)


__all__ = ["PARENT_POLL_S", "run_jobs", "torch_threads", "watch_parent"]
