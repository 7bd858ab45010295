"""The decision loop every waypoint-space agent shares (perfect-distance, greedy, Dreamwalker).

At each **decision step** the agent reads the panorama, predicts waypoints (``perception``),
adds the visit and its candidates to its environment graph (``world_model.graph``) and asks its
policy (``decide``) for a node: an unvisited candidate means "go there", a visited node with
``stop=True`` means "go there and stop". It then walks there with the low-level controller
along the graph's edges (through visited nodes), one action per ``act`` call, seeing only its
pose; the panorama is read again only on arrival. Every metre walked counts in TL and every
action in the 500-action budget.

When the controller gives up before a candidate (blocked or out of actions), the place the agent
stands is added as a visit (merged into a node within the graph's merge radius, if any) and the
candidate is not chosen again from the node the walk started at; after ``max_attempts`` failures
it is never chosen again. When no selectable candidate is
left, the weaker peaks of the current heatmap are added once (``fallback_min_score``) before the
policy is asked, and if even they give nothing, the depth baseline's freest directions.

**The final stop** (``final_stop``, beyond the paper): before a decision, if this is the last
decision the agent may take, or the actions left would not cover one more waypoint walk
(``controller.max_actions_per_waypoint``) plus the walk back from there to the visited node with
the best stop score (``stop_scores``, the policy's own estimate), the agent walks to that node
and stops instead of asking the policy; so an episode ends by the agent's STOP, not by the
action limit. The walk's cost is estimated from the graph: a forward step per
``FORWARD_STEP_M`` with 20 % slack, six turns per edge, and the same again for the way out.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..actions import FORWARD_STEP_M, MAX_EPISODE_ACTIONS, Action
from ..data.schema import Episode
from ..perception.depth_baseline import depth_baseline_waypoints
from ..perception.nms import non_max_suppression
from ..perception.node_features import (
    NodeFeatureConfig,
    candidate_descriptors,
    panorama_descriptor,
    view_descriptors,
)
from ..perception.waypoints import (
    WaypointPrediction,
    WaypointPredictor,
    check_free_space,
    predict_waypoints,
)
from ..world_model.graph import EnvironmentGraph, GraphConfig, StartFrame
from .controller import ARRIVED, ControllerConfig, PathController

SCOPES = ("neighbours", "frontier")
"""Which candidates a policy may choose: those next to the node the agent stands on (the
whole frontier when there are none), or every selectable candidate of the graph."""


@dataclass(frozen=True)
class WaypointAgentConfig:
    """Rules of the decision loop."""

    controller: ControllerConfig = field(default_factory=ControllerConfig)
    graph: GraphConfig = field(default_factory=GraphConfig)
    max_decisions: int = 40
    """After this many decision steps the agent stops where it is."""
    max_attempts: int = 2
    """A candidate the controller failed to reach this many times (from different nodes) is
    never chosen again; one failure only rules it out from the node the walk started at."""
    node_features: NodeFeatureConfig = field(default_factory=NodeFeatureConfig)
    """What the graph's nodes carry (``perception.node_features``); it must match the distance
    function's checkpoint for agents that use one."""
    fallback_min_score: float | None = 0.05
    """When no selectable candidate is left, the heatmap of the panorama the agent stands at is
    read again with this lower NMS threshold and its weaker peaks join the graph (once per
    node); ``None`` turns this off (the agent then has to stop)."""
    max_actions: int = MAX_EPISODE_ACTIONS
    """The episode's action budget the agent plans within (the environment's limit)."""
    final_stop: bool = True
    """Walk to the best visited node and stop before the budget runs out (module docstring);
    False: the paper's loop, which may be cut off by the action limit."""


@dataclass
class ProgressWatch:
    """Counts the decisions in a row whose best distance estimate (m) did not fall below the
    best seen so far in the episode (the greedy agent's patience rule, and Dreamwalker's
    optional one)."""

    best_m: float = math.inf
    stalled: int = 0

    def update(self, distance_m: float) -> int:
        """Record this decision's best distance; return the decisions stalled in a row."""
        if distance_m < self.best_m:
            self.best_m, self.stalled = float(distance_m), 0
        else:
            self.stalled += 1
        return self.stalled


@dataclass(frozen=True)
class Decision:
    """A policy's choice: walk to graph node ``node``; ``stop`` there if set."""

    node: int
    stop: bool = False


@dataclass(frozen=True)
class _Seen:
    """What the agent kept of the panorama at a visited node: the prediction, depth
    ``[12, H, W]`` m, world ``(x, z)``, world heading and the view descriptors ``[12, F]``."""

    prediction: WaypointPrediction
    depth: np.ndarray
    xz: np.ndarray
    heading: float
    views: np.ndarray

    def add(self, graph: EnvironmentGraph, node: int, candidates) -> EnvironmentGraph:
        """``graph`` with ``candidates`` (seen from this panorama) added at ``node``, which
        becomes the current node."""
        graph, _ = graph.visit(
            node,
            self.xz,
            self.heading,
            panorama_descriptor(self.views),
            candidates,
            candidate_features=candidate_descriptors(self.views, candidates),
        )
        return graph


@dataclass
class DecisionRecord:
    """What happened at one decision step (for reports and pictures): the agent's world
    position ``[3]`` and heading, the node it stood on, its candidates' world positions
    ``[C, 2]`` and the decision."""

    position: np.ndarray
    heading: float
    node: int
    candidates_xz: np.ndarray
    decision: Decision
    actions_before: int


class WaypointAgent(ABC):
    """Base class: subclasses implement ``decide(graph) -> Decision``.

    Args:
        predictor: the trained waypoint predictor (eval mode).
        config: loop rules.
    """

    privileged = False

    def __init__(self, predictor: WaypointPredictor, config: WaypointAgentConfig | None = None):
        self.predictor = predictor
        self.config = config or WaypointAgentConfig()
        self.episode: Episode | None = None
        self.graph: EnvironmentGraph | None = None
        self.records: list[DecisionRecord] = []
        self._walker = PathController(self.config.controller)
        self._walking = False
        self._target: Decision | None = None
        self._failed_from: set[tuple[int, int]] = set()
        self._failures: dict[int, int] = {}
        self._walk_from = 0
        self._actions = 0
        self._floor_y = 0.0
        self._seen: dict[int, _Seen] = {}
        self._fallback_done: set[int] = set()
        self.distance_traces: list = []
        """Per decision the policy took, a ``distance_trace.DistanceTrace`` when it uses
        ``F_d`` (a final stop adds none)."""
        self.final_stops = 0
        """Decisions of this episode the final stop took (0 or 1)."""

    # --- protocol -------------------------------------------------------------------------
    def reset(self, episode: Episode) -> None:
        self.episode = episode
        self.graph = None
        self.records = []
        self._walking = False
        self._target = None
        self._failed_from = set()
        self._failures = {}
        self._walk_from = 0
        self._actions = 0
        self._floor_y = float(episode.start_position[1])
        self._seen = {}
        self._fallback_done = set()
        self.distance_traces = []
        self.final_stops = 0

    def act(self, observations: Mapping[str, Any]) -> int:
        pose = observations["pose"]
        position = np.asarray(pose["position"], dtype=np.float64)
        heading = float(pose["heading"])
        if self._walking:
            action = self._walker.next_action(position, heading)
            if action is not None:
                return self._issue(action)
            self._walking = False
            target = self._target
            assert target is not None and self.graph is not None
            if target.stop:
                return self._issue(Action.STOP)
            arrived = self._walker.status == ARRIVED
            if not arrived:
                self._failed_from.add((self._walk_from, target.node))
                self._failures[target.node] = self._failures.get(target.node, 0) + 1
            self._observe(observations, position, heading, target.node if arrived else None)
        elif self.graph is None:
            self._observe(observations, position, heading, None)
        return self._next_decision(observations, position, heading)

    # --- policy hooks ---------------------------------------------------------------------
    @abstractmethod
    def decide(self, graph: EnvironmentGraph) -> Decision:
        """The policy: which node to go to next, and whether to stop there."""

    def took_final_stop(self, graph: EnvironmentGraph, decision: Decision) -> None:
        """Called when the final stop replaces the policy at a decision (``decide`` is not);
        by default nothing happens."""
        return None

    def stop_scores(self, graph: EnvironmentGraph) -> np.ndarray | None:
        """Per node of ``graph`` ``[N]``, how good stopping there looks (higher is better; only
        visited nodes are read), for the final stop; None: stop where the agent stands."""
        return None

    # --- helpers for policies -------------------------------------------------------------
    def selectable_candidates(self, graph: EnvironmentGraph) -> list[int]:
        """Candidate ids the agent may still choose: not yet failed from the node it stands on, and
        failed fewer than ``max_attempts`` times in all."""
        return [
            c
            for c in graph.candidate_ids
            if self._failures.get(c, 0) < self.config.max_attempts
            and (graph.current, c) not in self._failed_from
        ]

    def world_point(self, graph: EnvironmentGraph, node: int) -> np.ndarray:
        """World position ``[3]`` of a node, at the floor height of the episode's start."""
        x, z = graph.world_position(node)
        return np.array([x, self._floor_y, z])

    # --- internals ------------------------------------------------------------------------
    def _issue(self, action: int) -> int:
        self._actions += 1
        return int(action)

    def _observe(self, observations, position, heading, node: int | None) -> None:
        (prediction,) = predict_waypoints(self.predictor, observations)
        xz = np.array([position[0], position[2]])
        node_features = self.config.node_features
        wants_semantic = node_features.use_semantics or node_features.use_colours
        semantic = observations["semantic"] if wants_semantic else None
        rgb = observations["rgb"] if node_features.use_colours else None
        views = view_descriptors(prediction.view_features, semantic, node_features, rgb)
        feature = panorama_descriptor(views)
        seen = _Seen(
            prediction, np.asarray(observations["depth"], dtype=np.float32), xz, heading, views
        )
        features = candidate_descriptors(views, prediction.candidates)
        if self.graph is None:
            frame = StartFrame(xz, heading)
            self.graph = EnvironmentGraph.start(
                frame,
                feature,
                prediction.candidates,
                heading,
                self.config.graph,
                candidate_features=features,
            )
        else:
            previous = self.graph.current
            self.graph, _ = self.graph.visit(
                node,
                xz,
                heading,
                feature,
                prediction.candidates,
                came_from=previous,
                candidate_features=features,
            )
        self._seen.setdefault(self.graph.current, seen)

    def needs_more_candidates(self, graph: EnvironmentGraph) -> bool:
        """Whether to add weak candidates before deciding (``fallback_min_score``): by default
        when no selectable candidate is left; policies may ask sooner."""
        return not self.selectable_candidates(graph)

    def _add_weak_candidates(self, graph: EnvironmentGraph) -> EnvironmentGraph:
        """The fallback of ``WaypointAgentConfig.fallback_min_score``: the weaker peaks of every
        visited node's heatmap join the graph (each node's at most once); the agent stays on the
        node it stands on."""
        threshold = self.config.fallback_min_score
        todo = [n for n in self._seen if n not in self._fallback_done]
        if threshold is None or not todo:
            return graph
        current = graph.current
        model_config = self.predictor.config
        for node in todo:
            self._fallback_done.add(node)
            seen = self._seen[node]
            weak = non_max_suppression(
                seen.prediction.heatmap, replace(model_config.nms, min_score=threshold)
            )
            if model_config.free_space_margin_m is not None:
                weak = check_free_space(weak, seen.depth, model_config.free_space_margin_m)
            graph = seen.add(graph, node, weak)
        seen = self._seen[current]
        graph = seen.add(graph, current, [])
        if not self.selectable_candidates(graph):
            # Even the faint peaks gave nothing (a cramped spot): the freest directions the
            # depth image shows (the depth baseline) are the last resort.
            graph = seen.add(graph, current, depth_baseline_waypoints(seen.depth))
        self.graph = graph
        return graph

    def _final_stop(self, graph: EnvironmentGraph) -> Decision | None:
        """The final stop's decision when the budget is about to run out, else None."""
        if not self.config.final_stop:
            return None
        scores = self.stop_scores(graph)
        best = graph.current
        if scores is not None:
            best = max(graph.visited_ids, key=lambda v: (float(scores[v]), -v))
        if len(self.records) >= self.config.max_decisions - 1:
            return Decision(best, stop=True)
        path = graph.shortest_path(graph.current, best) or [graph.current]
        metres = sum(
            float(np.linalg.norm(graph.world_position(a) - graph.world_position(b)))
            for a, b in zip(path, path[1:], strict=False)
        )
        back = math.ceil(1.2 * metres / FORWARD_STEP_M) + 6 * (len(path) - 1)
        # One more waypoint walk, then back along it (about 3 m and a turn) and on to ``best``.
        one_more = self.config.controller.max_actions_per_waypoint
        reserve = one_more + math.ceil(1.2 * 3.0 / FORWARD_STEP_M) + 12 + back
        if self._actions + reserve >= self.config.max_actions:
            return Decision(best, stop=True)
        return None

    def _next_decision(self, observations, position, heading) -> int:
        graph = self.graph
        assert graph is not None
        if len(self.records) >= self.config.max_decisions:
            return self._issue(Action.STOP)
        if self.needs_more_candidates(graph):
            graph = self._add_weak_candidates(graph)
        final = self._final_stop(graph)
        if final is not None:
            self.final_stops += 1
            self.took_final_stop(graph, final)
        traced = len(self.distance_traces)
        decision = final or self.decide(graph)
        if len(self.distance_traces) > traced:
            # The decision this trace's F_d led to (the diagnosis of where planners part).
            self.distance_traces[-1].chosen = int(decision.node)
            self.distance_traces[-1].chosen_stop = bool(decision.stop)
        candidates = np.array(
            [graph.world_position(c) for c in self.selectable_candidates(graph)]
        ).reshape(-1, 2)
        self.records.append(
            DecisionRecord(position, heading, graph.current, candidates, decision, self._actions)
        )
        if decision.node == graph.current:
            # Stop here (a "go" to where the agent stands would loop forever: stop as well).
            return self._issue(Action.STOP)
        path = graph.shortest_path(graph.current, decision.node) or [graph.current, decision.node]
        points = np.array([graph.world_position(n) for n in path[1:]])
        self._target = decision
        self._walk_from = graph.current
        self._walker.start(points)
        self._walking = True
        action = self._walker.next_action(position, heading)
        if action is not None:
            return self._issue(action)
        # Already there (within the arrive radius): take the arrival path at once.
        self._walking = False
        if decision.stop:
            return self._issue(Action.STOP)
        self._observe(observations, position, heading, decision.node)
        return self._next_decision(observations, position, heading)


__all__ = [
    "Decision",
    "DecisionRecord",
    "WaypointAgent",
    "WaypointAgentConfig",
]
