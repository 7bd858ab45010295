"""The world model as the search sees it: world states are environment graphs grown in
imagination, with the panoramas (real or imagined) behind their visited nodes.

``DreamWorld`` implements ``mcts.SearchModel``:

- a state's actions are its graph's nodes: a candidate means "go there" (imagined), a visited
  node "go there and stop"; candidates the agent has given up on (``excluded``) are left out;
- ``transition(s, a)`` imagines the panorama at candidate ``a`` from the panorama of the visited
  node that predicted it (``imagination.imagine``: facing away from that node), runs the
  waypoint predictor on it, and visits ``a`` in a child graph (``imagined=True``) with the node
  features and candidates read from the imagined panorama, as a real visit would;
- ``distances(s)`` is ``F_d`` over the state's graph with the episode's instruction.

Transitions and distances are cached per state for one search (``reset`` between decisions):
a transition from the same state is imagined once however often the search or its rollouts
take it. Graphs are persistent values, so a child graph shares all but its new nodes with its
parent.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import torch

from ..perception.node_features import NodeFeatureConfig, observed_node_features
from ..world_model.graph import EnvironmentGraph
from ..world_model.imagination import DreamState, Imagination
from .distance_model import DistanceFunction


@dataclass(frozen=True, eq=False)
class WorldState:
    """A node of the search: ``graph`` and, per visited node id, the ``DreamState`` (panorama,
    views, predicted waypoints) behind it. Compared by identity."""

    graph: EnvironmentGraph
    dreams: Mapping[int, DreamState]
    excluded: frozenset[int] = field(default_factory=frozenset)


class DreamWorld:
    """``mcts.SearchModel`` over imagined environment graphs (see the module docstring).

    Args:
        imagination: how panoramas at unvisited waypoints are imagined.
        distance: ``F_d`` (eval mode).
        sentence: the instruction's sentence encoding ``[1, 2H]`` (``DistanceFunction.sentence``).
        node_features: the node-feature config ``F_d`` was trained with.
    """

    def __init__(
        self,
        imagination: Imagination,
        distance: DistanceFunction,
        sentence: torch.Tensor,
        node_features: NodeFeatureConfig,
    ):
        self.imagination = imagination
        self.distance = distance
        self.sentence = sentence
        self.node_features = node_features
        self._children: dict[tuple[int, int], WorldState] = {}
        self._distances: dict[int, np.ndarray] = {}
        self._alive: list[WorldState] = []
        self.imagined = 0

    def reset(self) -> None:
        """Forget the caches (call before each decision)."""
        self._children.clear()
        self._distances.clear()
        self._alive.clear()
        self.imagined = 0

    # --- mcts.SearchModel --------------------------------------------------------------------
    def actions(self, state: WorldState) -> Sequence[int]:
        graph = state.graph
        return [n for n in range(graph.num_nodes) if graph.is_visited(n) or n not in state.excluded]

    def is_visited(self, state: WorldState, action: int) -> bool:
        return state.graph.is_visited(action)

    def visited_nodes(self, state: WorldState) -> Sequence[int]:
        return state.graph.visited_ids

    def distances(self, state: WorldState) -> np.ndarray:
        key = id(state)
        if key not in self._distances:
            self.distances_of([state])
        return self._distances[key]

    def distances_of(self, states: Sequence[WorldState]) -> list[np.ndarray]:
        """``F_d`` of many states in one batched call (cached)."""
        todo = [s for s in states if id(s) not in self._distances]
        if todo:
            predicted = self.distance.predict([s.graph.arrays() for s in todo], self.sentence)
            for s, d in zip(todo, predicted, strict=True):
                self._keep(s)
                self._distances[id(s)] = d.astype(np.float64)
        return [self._distances[id(s)] for s in states]

    def transition(self, state: WorldState, action: int) -> WorldState:
        key = (id(state), int(action))
        if key not in self._children:
            self._keep(state)
            self._children[key] = self._imagine(state, int(action))
        return self._children[key]

    # --- internals ---------------------------------------------------------------------------
    def _keep(self, state: WorldState) -> None:
        # Cache keys are ids: keep the states alive so that an id is never reused in a search.
        self._alive.append(state)

    def _imagine(self, state: WorldState, action: int) -> WorldState:
        graph = state.graph
        if graph.is_visited(action):
            raise ValueError(f"node {action} is visited: choosing it means stopping there")
        source = next((p for p in graph.predictors(action) if p in state.dreams), None)
        if source is None:
            raise ValueError(f"candidate {action} has no visited predictor with a panorama")
        _, dream = self.imagination.imagine(state.dreams[source], graph.world_position(action))
        self.imagined += 1
        feature, features = observed_node_features(
            dream.prediction.view_features,
            dream.views["semantic"],
            dream.prediction.candidates,
            self.node_features,
        )
        child, node = graph.visit(
            action,
            dream.position[[0, 2]],
            dream.heading,
            feature,
            dream.prediction.candidates,
            imagined=True,
            came_from=source,
            candidate_features=features,
        )
        return WorldState(child, {**state.dreams, node: dream}, state.excluded)


__all__ = ["DreamWorld", "WorldState"]
