"""Run episode tasks on Ray workers (``backend="ray"`` of ``runner.run_evaluation``).

The Ray machinery itself (the worker actor, replacing dead workers, connecting to a cluster) is
``dreamwalker.ray_backend``, which knows nothing of episodes; this module gives it what an
evaluation worker does: build the environment and agent once, then run one episode per job.
The local counterpart is ``workers``.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable, Iterator, Sequence
from contextlib import closing
from functools import partial
from typing import Any

from ..ray_backend import RayWorkerError, map_unordered
from .episode_run import run_episode
from .errors import EvaluationError
from .workers import MakeAgent, MakeEnv, Task


def _episode_runner(make_env: MakeEnv, make_agent: MakeAgent) -> Callable[[Task], tuple]:
    """Worker setup for episodes: one torch thread, then the environment and agent, built
    once; returns the function that runs one task."""
    try:
        import torch

        torch.set_num_threads(1)  # as the local workers: one CPU per worker
    except ImportError:  # pragma: no cover - torch is a dependency
        pass
    env = make_env()
    agent = make_agent(env)
    return partial(_run_task, env, agent)


def _run_task(env: Any, agent: Any, task: Task) -> tuple[str, Any]:
    """``("ok", record)`` of one episode, or ``("error", message with the traceback)``: an
    episode that raises fails the run, it is not re-run as a dead worker's would be."""
    episode, reference = task
    try:
        return "ok", run_episode(env, agent, episode, reference)
    except Exception:
        return "error", f"episode {episode.episode_id}:\n{traceback.format_exc()}"


def run_episode_tasks(
    tasks: Sequence[Task],
    make_env: MakeEnv,
    make_agent: MakeAgent,
    workers: int,
    address: str | None = None,
) -> Iterator[dict]:
    """Records of ``tasks`` from ``workers`` Ray workers, in completion order, each exactly
    once even when workers die; ``EvaluationError`` when an episode raises or the workers
    cannot be kept running (the records already handed on stay written)."""
    setup = partial(_episode_runner, make_env, make_agent)
    try:
        with closing(map_unordered(setup, tasks, workers, address)) as results:
            for _, (kind, payload) in results:
                if kind != "ok":
                    raise EvaluationError(f"worker failed: {payload}")
                yield payload
    except RayWorkerError as error:
        raise EvaluationError(
            f"{error}; the finished episodes are saved: run again with resume to complete"
        ) from None


__all__ = ["run_episode_tasks"]
