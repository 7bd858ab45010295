"""Drive one episode with an agent in an environment and build its JSONL record.

The record is plain JSON: ``episode_id, scene_id, stopped, metrics, trajectory`` (positions in
metres rounded to mm), ``actions, seconds``, and ``agent_info`` when the agent reports on its
episode (an ``episode_info()`` method, e.g. Dreamwalker's planning time). ``metrics`` is ``None`` on a split without goals.
Agents that keep ``distance_traces`` (``F_d`` at each decision) get them back labelled with the
true distances, as ``distance_probe`` (``evaluation.distance_probe``), where the goal is known.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..actions import MAX_EPISODE_ACTIONS, Action
from ..data.schema import Episode, GroundTruth
from ..metrics import EpisodeMetrics, compute_episode_metrics
from ..protocols import Agent, NavigationEnv
from .distance_probe import label_traces
from .errors import EvaluationError


def reference_path(
    episode: Episode, ground_truth: Mapping[str, GroundTruth] | None
) -> np.ndarray | None:
    """nDTW reference ``[R, 3]``: the ground truth's dense locations when given (as VLN-CE),
    else the episode's ``reference_path``, else ``None``."""
    if ground_truth is not None:
        gt = ground_truth.get(str(episode.episode_id))
        if gt is not None and gt.locations:
            return np.asarray(gt.locations, dtype=np.float64)
    if episode.reference_path:
        return np.asarray(episode.reference_path, dtype=np.float64)
    return None


def _drive(env: NavigationEnv, agent: Agent, episode: Episode) -> list[int]:
    """Run ``episode`` to its end; return the actions taken.

    The agent sees the episode without its goal and reference path unless it declares itself
    ``privileged`` (the oracle); the environment always gets the whole episode, for measures.
    """
    agent.reset(episode if getattr(agent, "privileged", False) else episode.public())
    observations = env.reset(episode)
    actions: list[int] = []
    while not env.episode_over:
        if len(actions) > MAX_EPISODE_ACTIONS:
            raise EvaluationError(
                f"episode {episode.episode_id}: the environment did not end the episode "
                f"after {len(actions)} actions"
            )
        action = int(agent.act(observations))
        actions.append(action)
        result = env.step(action)
        observations = result.observations
        if result.done:
            break
    return actions


def _episode_metrics(
    env: NavigationEnv,
    episode: Episode,
    positions: np.ndarray,
    actions: Sequence[int],
    reference: np.ndarray | None,
) -> EpisodeMetrics | None:
    """Metrics of a finished episode, or ``None`` on a split without goals."""
    if episode.goal_position is None:
        return None
    goal = np.asarray(episode.goal_position, dtype=np.float64)
    start_geodesic = episode.geodesic_distance
    if start_geodesic is None:
        start_geodesic = env.geodesic_distance(positions[0], goal)
    return compute_episode_metrics(
        positions,
        stopped=bool(actions) and actions[-1] == Action.STOP,
        goal=goal,
        reference_path=reference,
        start_geodesic_m=float(start_geodesic),
        geodesic_fn=env.geodesic_distance,
        steps=len(actions),
    )


def run_episode(
    env: NavigationEnv, agent: Agent, episode: Episode, reference: np.ndarray | None
) -> dict[str, Any]:
    """Run one episode and return its JSONL record (plain JSON types)."""
    start = time.perf_counter()
    actions = _drive(env, agent, episode)
    positions = np.asarray(env.trajectory(), dtype=np.float64)
    metrics = _episode_metrics(env, episode, positions, actions, reference)
    info = getattr(agent, "episode_info", None)
    extra: dict[str, Any] = {} if info is None else {"agent_info": info()}
    traces = getattr(agent, "distance_traces", None)
    if traces and episode.goal_position is not None:
        goal = np.asarray(episode.goal_position, dtype=np.float64)
        floor_y = float(episode.start_position[1])
        extra["distance_probe"] = label_traces(traces, env.geodesic_distance, goal, floor_y)
    return {
        "episode_id": episode.episode_id,
        "scene_id": episode.scene_id,
        "stopped": bool(actions) and actions[-1] == Action.STOP,
        "metrics": None if metrics is None else metrics.to_dict(),
        "trajectory": np.round(positions, 3).tolist(),
        "actions": [int(a) for a in actions],
        "seconds": round(time.perf_counter() - start, 4),
        **extra,
    }


__all__ = ["reference_path", "run_episode"]
