"""The world model as the search sees it: world states are environment graphs grown in
imagination, with the panoramas (real or imagined) behind their visited nodes.

``DreamWorld`` implements ``mcts.SearchModel``:

- a state's actions are its graph's nodes: a candidate means "go there" (imagined), a visited
  node "go there and stop"; candidates the agent has given up on (``excluded``) are left out,
  and with ``scope="neighbours"`` so are the candidates not next to the state's current node
  (when any are);
- ``transition(s, a)`` imagines the panorama at candidate ``a`` from the panorama of the visited
  node that predicted it (``imagination.imagine``: facing away from that node), runs the
  waypoint predictor on it, and visits ``a`` in a child graph (``imagined=True``) with the node
  features and candidates read from the imagined panorama, as a real visit would;
- ``distances(s)`` is ``F_d`` over the state's graph with the episode's instruction; an ``F_d``
  with a stop head (``DistanceFunction.has_stop``) also gives ``stop_probabilities(s)``.

Speed (``reuse=True``, the default; ``reuse=False`` is the straightforward version the
benchmark compares with, and gives the same states):

- within one search (``reset`` between decisions), a transition and ``F_d`` are computed once
  per state, however often the tree or its rollouts take them;
- across the decisions of an episode, an imagined panorama is kept by (the ``DreamState`` it
  was imagined from, the target point): the next search, rooted at a new real graph, imagines
  again only what grew from the new real observation (at most ``cache_size`` kept, least
  recently used dropped);
- ``prefetch`` (called by the search with the root actions it is about to expand) imagines
  them in one synthesizer and predictor batch and runs ``F_d`` on their graphs in one batch;
- beyond the paper, and off unless ``arrival_reuse_m`` is set (it changes decisions): when the
  agent really arrives where the last search had imagined it (``arrived``), a candidate of the
  real arrival takes the panorama that search imagined, from the imagined arrival, at a point
  within ``arrival_reuse_m`` of it (the nearest one not yet taken), instead of imagining it
  anew from the real panorama. The node then stands where that panorama was imagined, and
  everything imagined beyond it in the last search is found in the cache again;
- graphs are persistent values, so a child graph shares all but its new nodes with its parent.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import torch

from ..perception.node_features import NodeFeatureConfig, observed_node_features
from ..world_model.graph import EnvironmentGraph
from ..world_model.imagination import DreamState, Imagination
from .distance_model import DistanceFunction
from .waypoint_agent import SCOPES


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
        reuse: cache and batch (see the module docstring); False recomputes everything.
        cache_size: imagined panoramas kept across decisions.
        adjust: ``(graph, F_d [N]) -> [N]`` applied to every ``F_d`` result (the Fig. 3 probe,
            ``true_distance_mix.TrueDistanceMix``); None leaves ``F_d`` as it is. When it also
            has ``stops(graph, P [N]) -> [N]``, that is applied to every stop probability.
        stop_radius_m: the radius (m) of the stop probabilities ``P(d < r)`` (the search's
            ``stop_radius_m``); None: the one ``F_d`` was trained with.
        arrival_reuse_m: see the module docstring (metres; None: off).
        scope: the moves of a state: ``frontier`` (every unexcluded candidate, the paper's) or
            ``neighbours`` (the candidates next to the state's current node, when there are
            any; greedy selection's scope). Stops are always offered.
    """

    def __init__(
        self,
        imagination: Imagination,
        distance: DistanceFunction,
        sentence: torch.Tensor,
        node_features: NodeFeatureConfig,
        reuse: bool = True,
        cache_size: int = 256,
        adjust: Callable[[EnvironmentGraph, np.ndarray], np.ndarray] | None = None,
        stop_radius_m: float | None = None,
        arrival_reuse_m: float | None = None,
        scope: str = "frontier",
    ):
        if scope not in SCOPES:
            raise ValueError(f"scope must be one of {', '.join(SCOPES)}, got {scope!r}")
        self.scope = scope
        if arrival_reuse_m is not None and not arrival_reuse_m > 0:
            raise ValueError(f"arrival_reuse_m must be > 0 or None, got {arrival_reuse_m}")
        self.imagination = imagination
        self.distance = distance
        self.sentence = sentence
        self.node_features = node_features
        self.reuse = reuse
        self.cache_size = cache_size
        self.adjust = adjust
        self.stop_radius_m = stop_radius_m
        self.arrival_reuse_m = arrival_reuse_m
        self._arrivals: dict[int, tuple[DreamState, DreamState]] = {}
        self._claimed: set[tuple[int, int, int]] = set()
        self._children: dict[tuple[int, int], WorldState] = {}
        self._distances: dict[int, np.ndarray] = {}
        self._stops: dict[int, np.ndarray | None] = {}
        self._alive: list[WorldState] = []
        # (source id, target mm) -> (source, imagined DreamState, its node features)
        self._panoramas: OrderedDict[tuple[int, int, int], tuple[DreamState, DreamState, tuple]] = (
            OrderedDict()
        )
        self.imagined = 0
        """Panoramas imagined (fresh, not from a cache) since the last ``reset``."""
        self.reused_on_arrival = 0
        """Candidates of a real arrival served from the last search (``arrival_reuse_m``)
        since the last ``reset``."""

    def reset(self) -> None:
        """Forget the per-search caches (call before each decision); imagined panoramas are
        kept for the next decisions."""
        self._children.clear()
        self._distances.clear()
        self._stops.clear()
        self._alive.clear()
        self._claimed.clear()
        self.imagined = 0
        self.reused_on_arrival = 0

    def arrived(self, real: DreamState, imagined: DreamState) -> None:
        """The agent stands, really, where the last search imagined ``imagined``: with
        ``arrival_reuse_m``, candidates imagined from ``real`` may be served from what was
        imagined from ``imagined`` (module docstring). A no-op otherwise."""
        if self.arrival_reuse_m is not None and self.reuse:
            self._arrivals[id(real)] = (real, imagined)

    # --- mcts.SearchModel --------------------------------------------------------------------
    def actions(self, state: WorldState) -> Sequence[int]:
        graph = state.graph
        actions = [
            n for n in range(graph.num_nodes) if graph.is_visited(n) or n not in state.excluded
        ]
        if self.scope == "frontier":
            return actions
        near = set(graph.neighbours(graph.current))
        if not any(n in near and not graph.is_visited(n) for n in actions):
            return actions
        return [n for n in actions if graph.is_visited(n) or n in near]

    def is_visited(self, state: WorldState, action: int) -> bool:
        return state.graph.is_visited(action)

    def visited_nodes(self, state: WorldState) -> Sequence[int]:
        return state.graph.visited_ids

    def positions(self, state: WorldState) -> np.ndarray:
        """Planar node positions ``[N, 2]`` (metres, the graph's start frame)."""
        return state.graph.positions

    def current(self, state: WorldState) -> int:
        """The node the agent stands at (imagined, after a transition)."""
        return state.graph.current

    def distances(self, state: WorldState) -> np.ndarray:
        if not self.reuse:
            ((d, _),) = self.distance.predict_with_stop(
                [state.graph.arrays()], self.sentence, self.stop_radius_m
            )
            return self._adjusted(state, d)
        key = id(state)
        if key not in self._distances:
            self.distances_of([state])
        return self._distances[key]

    def stop_probabilities(self, state: WorldState) -> np.ndarray | None:
        """``P(d < stop radius)`` of every node of the state's graph ``[N]`` (None without a
        stop head: the search then tests ``F_d`` against the radius)."""
        if not self.distance.has_stop:
            return None
        if not self.reuse:
            ((_, p),) = self.distance.predict_with_stop(
                [state.graph.arrays()], self.sentence, self.stop_radius_m
            )
            return self._adjusted_stops(state, p)
        if id(state) not in self._stops:
            self.distances_of([state])
        return self._stops[id(state)]

    def distances_of(self, states: Sequence[WorldState]) -> list[np.ndarray]:
        """``F_d`` of many states in one batched call (cached, with the stop probabilities)."""
        todo = [s for s in states if id(s) not in self._distances]
        if todo:
            predicted = self.distance.predict_with_stop(
                [s.graph.arrays() for s in todo], self.sentence, self.stop_radius_m
            )
            for s, (d, p) in zip(todo, predicted, strict=True):
                self._keep(s)
                self._distances[id(s)] = self._adjusted(s, d)
                self._stops[id(s)] = None if p is None else self._adjusted_stops(s, p)
        return [self._distances[id(s)] for s in states]

    def transition(self, state: WorldState, action: int) -> WorldState:
        action = int(action)
        if not self.reuse:
            source = self._source(state, action)
            _, dream = self.imagination.imagine(
                state.dreams[source], state.graph.world_position(action)
            )
            self.imagined += 1
            return self._visit(state, action, source, dream)
        key = (id(state), action)
        if key not in self._children:
            self.prefetch(state, [action])
        return self._children[key]

    def prefetch(self, state: WorldState, actions: Sequence[int]) -> None:
        """Make the transitions ``state -> a`` for ``actions`` (unvisited candidates): the
        panoramas not cached are imagined in one batch, and ``F_d`` of the new states runs in
        one batch. A no-op without ``reuse``."""
        if not self.reuse:
            return
        todo = [int(a) for a in dict.fromkeys(actions) if (id(state), int(a)) not in self._children]
        if not todo:
            return
        self._keep(state)
        sources = [self._source(state, a) for a in todo]
        targets = [state.graph.world_position(a) for a in todo]
        keys = [
            self._panorama_key(state.dreams[p], xz) for p, xz in zip(sources, targets, strict=True)
        ]
        missing = [i for i, k in enumerate(keys) if k not in self._panoramas]
        if self._arrivals:
            missing = [i for i in missing if not self._reuse_arrival(keys[i], state, sources[i])]
        imagined = self.imagination.imagine_many(
            [state.dreams[sources[i]] for i in missing], [targets[i] for i in missing]
        )
        self.imagined += len(missing)
        for i, (_, dream) in zip(missing, imagined, strict=True):
            self._panoramas[keys[i]] = (state.dreams[sources[i]], dream, self._features(dream))
        children = []
        for action, source, key in zip(todo, sources, keys, strict=True):
            self._panoramas.move_to_end(key)
            _, dream, features = self._panoramas[key]
            child = self._visit(state, action, source, dream, features)
            self._children[(id(state), action)] = child
            children.append(child)
        while len(self._panoramas) > self.cache_size:
            self._panoramas.popitem(last=False)
        self.distances_of(children)

    # --- internals ---------------------------------------------------------------------------
    def _reuse_arrival(self, key: tuple[int, int, int], state: WorldState, source: int) -> bool:
        """Serve ``key`` (a panorama to imagine from the real arrival ``source``) from the
        nearest unclaimed panorama imagined from the imagined arrival within
        ``arrival_reuse_m``; whether it was."""
        arrival = self._arrivals.get(key[0])
        if arrival is None:
            return False
        imagined_id = id(arrival[1])
        best, best_m = None, float(self.arrival_reuse_m)
        for other in self._panoramas:
            if other[0] != imagined_id or other in self._claimed:
                continue
            metres = math.hypot(other[1] - key[1], other[2] - key[2]) / 1000.0
            if metres <= best_m:
                best, best_m = other, metres
        if best is None:
            return False
        self._claimed.add(best)
        self._panoramas[key] = (state.dreams[source], *self._panoramas[best][1:])
        self.reused_on_arrival += 1
        return True

    def _adjusted(self, state: WorldState, d: np.ndarray) -> np.ndarray:
        d = d.astype(np.float64)
        return d if self.adjust is None else self.adjust(state.graph, d)

    def _adjusted_stops(self, state: WorldState, p: np.ndarray) -> np.ndarray:
        p = p.astype(np.float64)
        stops = getattr(self.adjust, "stops", None)
        return p if stops is None else stops(state.graph, p)

    def _keep(self, state: WorldState) -> None:
        # Cache keys are ids: keep the states alive so that an id is never reused in a search.
        self._alive.append(state)

    @staticmethod
    def _panorama_key(source: DreamState, target_xz) -> tuple[int, int, int]:
        # The source is kept alive beside its entry, so its id is not reused while cached.
        x, z = (int(round(float(v) * 1000.0)) for v in target_xz)
        return (id(source), x, z)

    @staticmethod
    def _source(state: WorldState, action: int) -> int:
        """The visited node whose panorama candidate ``action`` is imagined from."""
        graph = state.graph
        if graph.is_visited(action):
            raise ValueError(f"node {action} is visited: choosing it means stopping there")
        source = next((p for p in graph.predictors(action) if p in state.dreams), None)
        if source is None:
            raise ValueError(f"candidate {action} has no visited predictor with a panorama")
        return source

    def _features(self, dream: DreamState) -> tuple:
        """The node feature and candidate features read from ``dream``'s panorama
        (``observed_node_features``): a function of the dream alone, so a cached panorama keeps
        them."""
        return observed_node_features(
            dream.prediction.view_features,
            dream.views["semantic"],
            dream.prediction.candidates,
            self.node_features,
            dream.views["rgb"],
        )

    def _visit(
        self,
        state: WorldState,
        action: int,
        source: int,
        dream: DreamState,
        features: tuple | None = None,
    ) -> WorldState:
        """The child state: ``action`` visited (imagined) with ``dream``'s panorama (its
        ``_features``, computed here when not given)."""
        graph = state.graph
        feature, features = self._features(dream) if features is None else features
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
