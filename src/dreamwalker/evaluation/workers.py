"""Run episode tasks serially in this process or in spawned worker processes.

Workers are ``multiprocessing`` processes started with "spawn": ``make_env`` and ``make_agent``
must be picklable (top-level functions or ``functools.partial`` of them), and the worker entry
point is a top-level function of this module. Each worker builds its environment and agent
once and reuses them for all its episodes, with one torch thread; it stops by itself when its parent dies, and the
parent fails the run when a worker dies.
"""

from __future__ import annotations

import multiprocessing
import queue
import traceback
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

from ..data.schema import Episode
from ..protocols import Agent, NavigationEnv
from .episode_run import run_episode
from .errors import EvaluationError

MakeEnv = Callable[[], NavigationEnv]
MakeAgent = Callable[[NavigationEnv], Agent]

_POLL_S = 0.5
"""How often (seconds) the parent checks its workers and a worker its parent while waiting."""

Task = tuple[Episode, "np.ndarray | None"]


def _run_serial(tasks: Sequence[Task], make_env: MakeEnv, make_agent: MakeAgent) -> Iterator[dict]:
    """Records of ``tasks`` run in this process with one environment and agent."""
    env = make_env()
    agent = make_agent(env)
    for episode, reference in tasks:
        yield run_episode(env, agent, episode, reference)


def _worker_main(
    make_env: MakeEnv, make_agent: MakeAgent, tasks: Any, results: Any, threads: int = 1
) -> None:
    """Worker process: build env and agent once, then run tasks until the ``None`` sentinel.

    Sends ``("ok", record)``, ``("error", message)`` per task, or ``("fatal", message)`` if the
    env or agent cannot be built. Stops by itself, before its next task, when its parent has
    died (a killed run leaves no orphan working on).
    """
    parent = multiprocessing.parent_process()
    try:
        import torch

        # One thread per worker by default: the workers already fill the cores, and torch's
        # small ops slow down many times over when its threads compete for them.
        torch.set_num_threads(threads)
    except ImportError:  # pragma: no cover - torch is a dependency
        pass
    try:
        env = make_env()
        agent = make_agent(env)
    except Exception:
        results.put(("fatal", traceback.format_exc()))
        return
    while parent is None or parent.is_alive():
        try:
            task = tasks.get(timeout=_POLL_S)
        except queue.Empty:
            continue
        if task is None:
            return
        episode, reference = task
        try:
            results.put(("ok", run_episode(env, agent, episode, reference)))
        except Exception:
            message = f"episode {episode.episode_id}:\n{traceback.format_exc()}"
            results.put(("error", message))
    results.cancel_join_thread()  # nobody will read what is left in the pipe


def _check_workers(processes: Sequence[Any]) -> None:
    """Raise if a worker ended abnormally (killed, crashed)."""
    for process in processes:
        if process.exitcode not in (None, 0):
            raise EvaluationError(
                f"worker process {process.pid} died (exit code {process.exitcode}); "
                "the finished episodes are saved: run again with resume to complete"
            )
    if all(p.exitcode is not None for p in processes):
        raise EvaluationError("all workers exited before every episode was done")


def _stop_workers(processes: Sequence[Any]) -> None:
    """Terminate any worker still running and wait for all of them."""
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=5.0)


def _run_parallel(
    tasks: Sequence[Task], make_env: MakeEnv, make_agent: MakeAgent, workers: int, threads: int = 1
) -> Iterator[dict]:
    """Records of ``tasks`` from ``workers`` spawned processes of ``threads`` torch threads
    each, in completion order."""
    context = multiprocessing.get_context("spawn")
    task_queue, result_queue = context.Queue(), context.Queue()
    count = min(workers, len(tasks))
    processes = [
        context.Process(
            target=_worker_main,
            args=(make_env, make_agent, task_queue, result_queue, threads),
            daemon=True,
        )
        for _ in range(count)
    ]
    for process in processes:
        process.start()
    try:
        for task in tasks:
            task_queue.put(task)
        for _ in processes:
            task_queue.put(None)
        for _ in range(len(tasks)):
            yield _next_result(result_queue, processes)
    finally:
        _stop_workers(processes)
        task_queue.cancel_join_thread()  # tasks left unsent after a failure are dropped


def _next_result(result_queue: Any, processes: Sequence[Any]) -> dict:
    """The next ``ok`` record from the workers; raise on an error or a dead worker."""
    while True:
        try:
            kind, payload = result_queue.get(timeout=_POLL_S)
        except queue.Empty:
            _check_workers(processes)
            continue
        if kind == "ok":
            return payload
        raise EvaluationError(f"worker failed: {payload}")


__all__ = ["MakeAgent", "MakeEnv", "Task"]
