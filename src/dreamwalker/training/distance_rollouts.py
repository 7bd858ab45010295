"""Training graphs from the agent's own walks (DAgger) for ``F_d``.

The graphs of ``distance_data`` are grown along the reference path, so ``F_d`` never sees the
graphs an agent builds for itself: off the path, around and past the goal, after stopping too
late or turning back. Here the greedy agent (``planning.agents.GreedyAgent``, with the current
``F_d``) walks the training episodes in the real environment, and at each decision, with
probability ``expert_probability``, the **expert's** choice replaces its own:

- the expert knows the true geodesic distance of every graph node to the goal (training only:
  this collector is privileged, the agents it trains are not);
- it stops where it stands when that is within the success radius; else it goes to the
  selectable candidate nearest the goal if that is nearer than where it stands; else it goes
  back to the visited node nearest the goal and stops there.

Every decision's graph is recorded with every node labelled by its true distance (NaN when
unknown), the graph the agent really had at that decision. A node is counted once per graph
state it really adds: its **weight** is 1 only if something within ``hops`` edges of it (the
graph network's receptive field) changed since the previous recorded graph of the episode (a
new node, a node newly visited, or new features), else 0, so the dozens of later graphs that
repeat an unchanged corner of the map do not outweigh the decisions that made it.

Each episode is one "path" row of the ``DistanceSamples`` with its own instruction (the agent's
walk depends on it). Houses run in worker processes and are cached one ``.npz`` per house.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..data.schema import Episode
from ..errors import OffNavigableError
from ..execution import ExecutionConfig
from ..metrics import SUCCESS_DISTANCE_M
from ..planning.agents import GreedyAgent
from ..planning.waypoint_agent import Decision
from ..training_configs import DaggerConfig
from ..world_model.graph import EnvironmentGraph, GraphArrays
from .distance_data import cached_house_samples, path_rng
from .distance_samples import DistanceSamples
from .run_options import Checkpoints

if TYPE_CHECKING:
    from ..config import Config


def changed_weights(previous: GraphArrays | None, current: GraphArrays, hops: int) -> np.ndarray:
    """``[N]`` float32: 1 for nodes of ``current`` within ``hops`` edges of a node that is new
    or changed (visited flag, position or features) since ``previous``, else 0; all 1 without
    ``previous``."""
    n = len(current.visited_mask)
    if previous is None:
        return np.ones(n, np.float32)
    m = len(previous.visited_mask)
    changed = np.zeros(n, bool)
    changed[m:] = True
    k = min(m, n)
    changed[:k] |= previous.visited_mask[:k] != current.visited_mask[:k]
    changed[:k] |= np.any(previous.positions[:k] != current.positions[:k], axis=1)
    changed[:k] |= np.any(previous.features[:k] != current.features[:k], axis=1)
    reached = changed.copy()
    source, target = current.edge_index
    for _ in range(hops):
        grown = reached.copy()
        grown[target[reached[source]]] = True
        if (grown == reached).all():
            break
        reached = grown
    return reached.astype(np.float32)


class ExpertMixedGreedy(GreedyAgent):
    """The greedy agent whose choice the expert replaces with probability ``expert_probability``
    (see the module docstring); it records every decision's graph, labels and weights."""

    def __init__(self, *args, expert_probability: float, hops: int, **kwargs):
        super().__init__(*args, **kwargs)
        self.expert_probability = float(expert_probability)
        self.hops = int(hops)
        self.true_distance: Callable[[np.ndarray], float] | None = None
        self.rng = np.random.default_rng(0)
        self.recorded: list[tuple[GraphArrays, np.ndarray, np.ndarray]] = []
        self.expert_decisions = 0

    def start(self, true_distance: Callable[[np.ndarray], float], rng) -> None:
        """Before ``reset``: the episode's true-distance function (world ``[3]`` -> m) and rng."""
        self.true_distance = true_distance
        self.rng = rng
        self.recorded = []
        self.expert_decisions = 0

    def labels(self, graph: EnvironmentGraph) -> np.ndarray:
        assert self.true_distance is not None
        return np.array(
            [self.true_distance(self.world_point(graph, n)) for n in range(graph.num_nodes)],
            dtype=np.float32,
        )

    def decide(self, graph: EnvironmentGraph) -> Decision:
        own = super().decide(graph)
        labels = self.labels(graph)
        arrays = graph.arrays()
        previous = self.recorded[-1][0] if self.recorded else None
        self.recorded.append((arrays, labels, changed_weights(previous, arrays, self.hops)))
        if self.rng.random() >= self.expert_probability:
            return own
        self.expert_decisions += 1
        return self.expert(graph, labels)

    def expert(self, graph: EnvironmentGraph, labels: np.ndarray) -> Decision:
        here = float(labels[graph.current])
        if np.isfinite(here) and here < SUCCESS_DISTANCE_M:
            return Decision(graph.current, stop=True)
        options = [(float(labels[c]), c) for c in self.selectable_candidates(graph)]
        options = [(d, c) for d, c in options if np.isfinite(d)]
        if options and (min(options)[0] < here or not np.isfinite(here)):
            return Decision(min(options)[1])
        visited = [(float(labels[v]), v) for v in graph.visited_ids if np.isfinite(labels[v])]
        return Decision(min(visited)[1] if visited else graph.current, stop=True)


def _episodes_to_walk(episodes: Sequence[Episode], config: DaggerConfig) -> list[Episode]:
    """The first ``episodes_per_path`` episodes of each path (of the first ``max_paths``)."""
    by_path: dict[int, list[Episode]] = {}
    for episode in episodes:
        by_path.setdefault(episode.trajectory_id, []).append(episode)
    paths = sorted(by_path)
    if config.max_paths is not None:
        paths = paths[: config.max_paths]
    keep = {p for p in paths}
    out = []
    for episode in episodes:
        members = by_path[episode.trajectory_id]
        if episode.trajectory_id in keep and members.index(episode) < config.episodes_per_path:
            out.append(episode)
    return out


def house_rollouts(
    env, agent: ExpertMixedGreedy, episodes: Sequence[Episode], config: DaggerConfig, tag: str
) -> DistanceSamples:
    """Walk ``episodes`` (one house) with ``agent`` in ``env``; their recorded graphs. ``tag``
    seeds the expert's coin per episode (with ``config.data_seed``)."""
    from ..evaluation.episode_run import run_episode

    graphs, weights, texts, owners, ids = [], [], [], [], []
    for row, episode in enumerate(episodes):
        goal = np.asarray(episode.goal_position, dtype=np.float64)
        cache: dict[tuple[float, float], float] = {}

        def true_distance(point: np.ndarray, goal=goal, cache=cache) -> float:
            key = (round(float(point[0]), 3), round(float(point[2]), 3))
            if key not in cache:
                try:
                    d = float(env.geodesic_distance(point, goal))
                except OffNavigableError:
                    d = math.inf
                cache[key] = d if math.isfinite(d) else math.nan
            return cache[key]

        agent.start(true_distance, path_rng(config.data_seed, f"{tag}:{episode.episode_id}"))
        run_episode(env, agent, episode, None)
        for step, (arrays, labels, w) in enumerate(agent.recorded):
            graphs.append((arrays, labels, row, step))
            weights.append(w)
        texts.append(episode.instruction.instruction_text)
        owners.append(row)
        ids.append(f"{episode.episode_id}")
    dim = agent.distance.feature_dim
    return DistanceSamples.from_graphs(graphs, ids, texts, owners, dim, weights)


def _job(args) -> tuple[str, DistanceSamples]:
    (scene_id, episodes, world, env_config, agent_config, scene_dir, checkpoints, config,
     probability, tag) = args  # fmt: skip
    from ..checkpoint_kinds import load
    from ..evaluation.agents import make_eval_env

    preset = checkpoints.preset
    env = make_eval_env(world, env_config, scene_dir, "predicted", checkpoints.segmenter, preset)
    distance = load("distance", checkpoints.distance, preset)
    predictor = load("waypoints", checkpoints.waypoints, preset)
    agent = ExpertMixedGreedy(
        distance,
        predictor,
        agent_config.loop,
        stop_radius_m=agent_config.greedy.stop_radius_m,
        patience=agent_config.greedy.patience,
        stop_probability=agent_config.greedy.stop_probability,
        expert_probability=probability,
        hops=distance.config.network.num_layers,
    )
    return scene_id, house_rollouts(env, agent, episodes, config, tag)


def build_rollout_samples(
    episodes: Sequence[Episode],
    run: Config,
    config: DaggerConfig,
    round_index: int,
    checkpoints: Checkpoints,
    *,
    scene_dir: Path | None = None,
    cache_dir: Path | None = None,
    where: ExecutionConfig = ExecutionConfig(),
    on_house: Callable[[int, int], None] | None = None,
) -> DistanceSamples:
    """Round ``round_index``'s graphs: the chosen training episodes walked in ``run``'s world
    (``run.world``, ``run.env``, with the agent settings ``run.agent``) by the greedy agent with
    the ``F_d`` ``checkpoints.distance``, mixed with the expert as ``config`` says (see the
    module docstring), grouped by scene in first-seen order and cached per house in
    ``cache_dir``; ``where``: where the houses are walked (``parallel.run_jobs``)."""
    if checkpoints.distance is None:
        raise ValueError("DAgger walks need the F_d checkpoint to walk with (checkpoints.distance)")
    chosen = _episodes_to_walk(episodes, config)
    by_scene: dict[str, list[Episode]] = {}
    for episode in chosen:
        if episode.goal_position is None:
            raise ValueError(f"episode {episode.episode_id}: DAgger needs the goal")
        by_scene.setdefault(episode.scene_id, []).append(episode)
    probability = config.probability(round_index)
    tag = f"round{round_index}"
    jobs = {
        scene_id: (
            scene_id,
            tuple(eps),
            run.world,
            run.env,
            run.agent,
            scene_dir,
            checkpoints,
            config,
            probability,
            tag,
        )  # fmt: skip
        for scene_id, eps in by_scene.items()
    }
    return cached_house_samples(jobs, _job, cache_dir, where, on_house)


__all__ = [
    "DaggerConfig",
    "ExpertMixedGreedy",
    "build_rollout_samples",
    "changed_weights",
    "house_rollouts",
]
