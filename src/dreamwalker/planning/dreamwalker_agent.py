"""The Dreamwalker agent (paper section 3.2): at every decision step, plan by MCTS in the world
model, then walk to the chosen waypoint for real and plan again.

Each decision: the real panorama where the agent stands has been observed (waypoints
predicted, the environment graph updated, and the panorama kept as a ``DreamState``); the
search (``mcts.search``) runs over ``DreamWorld`` states rooted at the current graph; its answer
``argmax_a Q(s0, a)`` is either a candidate, walked to with the low-level controller (through
visited nodes when needed), or a visited node, walked to and stopped at (the paper: "when a* is
a visited waypoint, the agent will move to this waypoint and choose stop"). Candidates the
controller failed to reach are left out of the search's actions.

Each decision's search time (s) and fresh imaginations are kept (``decision_seconds``,
``decision_imagined``) and summed by ``episode_info`` into the runner's episode record.

``variant`` names the imagination: ``learned`` (the scene synthesizer, the paper's agent),
``copy_memory`` or ``perfect`` (an oracle: it reads the simulator; ablation only).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import torch

from ..data.schema import Episode
from ..perception.waypoints import WaypointPredictor
from ..world_model.graph import EnvironmentGraph
from ..world_model.imagination import DreamState, Imagination
from .distance_model import DistanceFunction
from .dream_world import DreamWorld, WorldState
from .mcts import SearchConfig, SearchResult, search
from .waypoint_agent import Decision, WaypointAgent, WaypointAgentConfig


class DreamwalkerAgent(WaypointAgent):
    """Plans each step by MCTS in imagination (see the module docstring).

    Args:
        distance: the trained ``F_d`` (eval mode).
        predictor: the waypoint predictor.
        imagination: the world model's imagination (its predictor should be ``predictor``).
        search_config: iterations, horizon, gamma, C, rollout temperature, seed.
        config: loop rules (node features are set to ``distance``'s).
        keep_trees: keep every decision's ``SearchResult`` in ``searches`` (for reports).
        reuse: cache and batch in the world model (``DreamWorld``); False is the
            straightforward version (same decisions, slower), for the speed benchmark.
    """

    def __init__(
        self,
        distance: DistanceFunction,
        predictor: WaypointPredictor,
        imagination: Imagination,
        search_config: SearchConfig | None = None,
        config: WaypointAgentConfig | None = None,
        keep_trees: bool = False,
        reuse: bool = True,
    ):
        config = config or WaypointAgentConfig()
        super().__init__(predictor, replace(config, node_features=distance.config.node_features))
        self.distance = distance
        self.imagination = imagination
        self.search_config = search_config or SearchConfig()
        self.keep_trees = keep_trees
        self.reuse = reuse
        self.searches: list[SearchResult] = []
        self.decision_seconds: list[float] = []
        self.decision_imagined: list[int] = []
        self._world: DreamWorld | None = None
        self._dreams: dict[int, DreamState] = {}
        self._memory: tuple = ()

    def reset(self, episode: Episode) -> None:
        super().reset(episode)
        sentence = self.distance.sentence(episode.instruction.instruction_text)
        self._world = DreamWorld(
            self.imagination, self.distance, sentence, self.config.node_features, self.reuse
        )
        self._dreams = {}
        self._memory = ()
        self.searches = []
        self.decision_seconds = []
        self.decision_imagined = []

    def _observe(self, observations, position, heading, node: int | None) -> None:
        super()._observe(observations, position, heading, node)
        assert self.graph is not None
        dream = self.imagination.observe(
            {k: observations[k] for k in ("rgb", "depth", "semantic")},
            np.asarray(position, dtype=np.float64),
            float(heading),
            self._memory,
        )
        self._memory = dream.memory
        self._dreams.setdefault(self.graph.current, dream)

    def decide(self, graph: EnvironmentGraph) -> Decision:
        world = self._world
        assert world is not None, "reset() first"
        world.reset()
        selectable = set(self.selectable_candidates(graph))
        excluded = frozenset(c for c in graph.candidate_ids if c not in selectable)
        root = WorldState(graph, dict(self._dreams), excluded)
        seed = self.search_config.seed * 1_000_003 + len(self.records)
        start = time.perf_counter()
        with torch.no_grad():
            result = search(root, world, replace(self.search_config, seed=seed))
        self.decision_seconds.append(time.perf_counter() - start)
        self.decision_imagined.append(world.imagined)
        if self.keep_trees:
            self.searches.append(result)
        return Decision(result.action, stop=graph.is_visited(result.action))

    def episode_info(self) -> dict[str, float]:
        """This episode's planning cost: decisions, search seconds and fresh imaginations."""
        return {
            "decisions": len(self.decision_seconds),
            "search_seconds": round(float(sum(self.decision_seconds)), 4),
            "imagined": int(sum(self.decision_imagined)),
        }


__all__ = ["DreamwalkerAgent"]
