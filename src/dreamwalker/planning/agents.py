"""Agents that act in the waypoint action space.

- ``PerfectDistanceAgent`` (privileged): at each decision step go to the candidate nearest the
  goal by true geodesic distance; stop as soon as the agent stands within ``stop_distance_m``
  of the goal. It is the right end of the paper's Fig. 3 (F_d replaced by true distances), and a
  check that the waypoints and the controller can reach the goal at all: its SR should be near
  100 %.
- ``GreedyAgent``: the paper's "Greedy Selection" baseline: at each decision step go to the
  candidate with the smallest learned ``F_d``; stop at the visited node with the smallest ``F_d``
  once that is within the stop radius or walking on stopped lowering it.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
import torch

from ..actions import SUCCESS_DISTANCE_M
from ..data.schema import Episode
from ..errors import OffNavigableError
from ..perception.waypoints import WaypointPredictor
from ..protocols import NavigationEnv
from ..world_model.graph import EnvironmentGraph
from .distance_model import DistanceFunction
from .distance_trace import DistanceTrace
from .waypoint_agent import (
    SCOPES,
    Decision,
    ProgressWatch,
    WaypointAgent,
    WaypointAgentConfig,
)


class PerfectDistanceAgent(WaypointAgent):
    """Greedy over the environment graph's candidates with true geodesic distances.

    Rule: if the geodesic distance from where the agent stands to the goal is below
    ``stop_distance_m`` (strictly, as the success test), stop here. Otherwise go to the
    selectable candidate (any unvisited candidate in the graph, not only those of the current
    node) with the smallest geodesic distance to the goal; candidates off the navigable area
    (infinite distance) are never chosen. With no candidate left, go to the visited node nearest
    the goal and stop there. When no candidate is nearer the goal than the agent, the weaker
    heatmap peaks of the visited nodes are added first (``WaypointAgentConfig.fallback_min_score``).

    Args:
        env: the environment, for its geodesic oracle (privileged).
        predictor: the waypoint predictor.
        config: loop rules.
        stop_distance_m: the stop radius (3 m, the success radius).
    """

    privileged = True

    def __init__(
        self,
        env: NavigationEnv,
        predictor: WaypointPredictor,
        config: WaypointAgentConfig | None = None,
        stop_distance_m: float = SUCCESS_DISTANCE_M,
    ):
        super().__init__(predictor, config)
        self.env = env
        self.stop_distance_m = stop_distance_m
        self._goal: np.ndarray | None = None

    def reset(self, episode: Episode) -> None:
        super().reset(episode)
        if episode.goal_position is None:
            raise ValueError(
                f"episode {episode.episode_id}: the perfect-distance agent needs the goal "
                "(a split with goals, or test scored with its held-back goals)"
            )
        self._goal = np.asarray(episode.goal_position, dtype=np.float64)

    def distance_to_goal(self, graph: EnvironmentGraph, node: int) -> float:
        """True geodesic distance (m) from a node to the goal (``inf`` off the navigable area:
        farther off than the navigator's snap radius, or cut off from the goal)."""
        try:
            return float(self.env.geodesic_distance(self.world_point(graph, node), self._goal))
        except OffNavigableError:
            return math.inf

    def needs_more_candidates(self, graph: EnvironmentGraph) -> bool:
        """Also when no candidate is nearer the goal than where the agent stands."""
        here = float(self.env.geodesic_distance(self.env.position, self._goal))
        distances = [self.distance_to_goal(graph, c) for c in self.selectable_candidates(graph)]
        return not distances or min(distances) >= here

    def decide(self, graph: EnvironmentGraph) -> Decision:
        here = float(self.env.geodesic_distance(self.env.position, self._goal))
        # Traced like the agents with F_d (its "F_d" is the truth), so that
        # ``dreamwalker divergence`` can lay its decisions beside theirs.
        # Every node's truth is asked once per decision and serves the choice below too.
        truth = [self.distance_to_goal(graph, n) for n in range(graph.num_nodes)]
        selectable = self.selectable_candidates(graph)
        near = set(graph.neighbours(graph.current))
        siblings = [c for c in selectable if c in near]
        shown = np.where(np.isfinite(truth), truth, 99.0)
        self.distance_traces.append(DistanceTrace.of_graph(graph, shown, None, siblings))
        if here < self.stop_distance_m:
            return Decision(graph.current, stop=True)
        scored = [(truth[c], c) for c in selectable if math.isfinite(truth[c])]
        if scored:
            return Decision(min(scored)[1])
        return Decision(min((truth[v], v) for v in graph.visited_ids)[1], stop=True)


class GreedyAgent(WaypointAgent):
    """Greedy selection by the learned distance function (the paper's "Greedy Selection").

    At each decision step ``F_d`` scores every node of the environment graph (one batched call).
    Let ``v*`` be the visited node with the smallest predicted distance ``D``; the choices are
    the selectable candidates next to the node the agent stands on (the waypoints it sees), or,
    when there are none, every selectable candidate in the graph (a frontier further back). The
    rule, in this order:

    1. if ``D <= stop_radius_m`` (3 m, the stop reward's test): go to ``v*`` and stop there
       (with a stop head, ``F_d``'s ``P(d < 3 m)``: ``v*`` is the visited node with the highest
       one, and the test is that it reaches ``stop_probability``);
    2. if the last ``patience`` decisions in a row each went to a candidate and none of them
       lowered ``D`` (once visited, the candidates were no nearer than the best place already
       visited), or there is no choice: go to ``v*`` and stop there (``patience=None``: never
       by this rule);
    3. otherwise go to the choice with the smallest ``F_d``.

    ``scope="frontier"`` makes every selectable candidate of the graph a choice at every
    decision (Dreamwalker's search's scope), not only those next to the current node.

    Going to ``v*`` walks back through the graph when ``v*`` is not where the agent stands.

    Why rule 2 is judged after the visit and not by comparing a candidate's ``F_d`` with ``D``
    before it: one waypoint step changes the true distance by about 2 m, while ``F_d``'s error
    is 1.5-1.9 m and it compresses distances toward their mean (docs/distance.md), so a
    one-step comparison is mostly noise. Stopping whenever no candidate's ``F_d`` was below
    ``D`` stopped the agent within a few decisions in most episodes. A visited node is judged
    with a whole panorama of its own (lower error than a candidate's one view), and
    ``patience`` steps ride out single bad estimates.

    Args:
        distance: the trained ``F_d`` (eval mode).
        predictor: the waypoint predictor.
        config: loop rules (its node features are set to ``distance``'s).
        stop_radius_m: the stop radius.
        patience: decisions without progress before stopping (None: no such rule).
        stop_probability: with a stop head, stop once the best visited node's ``P(d < 3 m)``
            reaches this.
        scope: ``neighbours`` (the candidates next to the current node, else the frontier) or
            ``frontier`` (every selectable candidate).
    """

    def __init__(
        self,
        distance: DistanceFunction,
        predictor: WaypointPredictor,
        config: WaypointAgentConfig | None = None,
        stop_radius_m: float = SUCCESS_DISTANCE_M,
        patience: int | None = 2,
        stop_probability: float = 0.5,
        scope: str = "neighbours",
    ):
        config = config or WaypointAgentConfig()
        super().__init__(predictor, replace(config, node_features=distance.config.node_features))
        self.stop_probability = float(stop_probability)
        if patience is not None and patience < 1:
            raise ValueError(f"patience must be >= 1 or None, got {patience}")
        if scope not in SCOPES:
            raise ValueError(f"scope must be one of {', '.join(SCOPES)}, got {scope!r}")
        self.scope = scope
        self.distance = distance
        self.stop_radius_m = float(stop_radius_m)
        self.patience = None if patience is None else int(patience)
        self._sentence: torch.Tensor | None = None
        self._last: tuple | None = None
        self._progress = ProgressWatch()
        self._decision_seconds: list[float] = []
        self.last_distances: np.ndarray | None = None
        """``[N]`` metres: ``F_d`` of every node at the last decision (for reports)."""

    def reset(self, episode: Episode) -> None:
        super().reset(episode)
        self._sentence = self.distance.sentence(episode.instruction.instruction_text)
        self._last = None
        self._progress = ProgressWatch()
        self.last_distances = None
        self._decision_seconds = []

    def episode_info(self) -> dict[str, float]:
        """This episode's decision cost, as Dreamwalker reports it: decisions, seconds spent
        deciding (``F_d`` and the rule) and imaginations (none)."""
        return {
            "decisions": len(self._decision_seconds),
            "search_seconds": round(float(sum(self._decision_seconds)), 4),
            "imagined": 0,
        }

    def _f_d(self, graph: EnvironmentGraph) -> tuple[np.ndarray, np.ndarray | None]:
        """``F_d`` and the stop probabilities of ``graph``'s nodes, computed once per graph
        (graphs are immutable values: the final-stop check and ``decide`` share one pass)."""
        assert self._sentence is not None, "reset() first"
        if self._last is None or self._last[0] is not graph:
            ((d, p),) = self.distance.predict_with_stop(
                [graph.arrays()], self._sentence, self.stop_radius_m
            )
            self._last = (graph, d, p)
        return self._last[1], self._last[2]

    def stop_scores(self, graph: EnvironmentGraph) -> np.ndarray:
        """``F_d``'s stop probability of every node, or ``-F_d`` without a stop head."""
        d, p = self._f_d(graph)
        return p if p is not None else -d

    def decide(self, graph: EnvironmentGraph) -> Decision:
        start = time.perf_counter()
        decision = self._decide(graph)
        self._decision_seconds.append(time.perf_counter() - start)
        return decision

    def _decide(self, graph: EnvironmentGraph) -> Decision:
        predicted, stop = self._f_d(graph)
        self.last_distances = predicted
        visited = list(graph.visited_ids)
        best_visited = min(visited, key=lambda v: (float(predicted[v]), v))
        best_distance = float(predicted[best_visited])
        stalled = self._progress.update(best_distance)
        if stop is not None:
            best_visited = max(visited, key=lambda v: (float(stop[v]), -v))
            arrived = float(stop[best_visited]) >= self.stop_probability
        else:
            arrived = best_distance <= self.stop_radius_m
        if arrived or (self.patience is not None and stalled >= self.patience):
            self.distance_traces.append(DistanceTrace.of_graph(graph, predicted, stop, []))
            return Decision(best_visited, stop=True)
        selectable = self.selectable_candidates(graph)
        near = set(graph.neighbours(graph.current))
        local = [c for c in selectable if c in near]
        choices = selectable if self.scope == "frontier" else (local or selectable)
        self.distance_traces.append(
            DistanceTrace.of_graph(graph, predicted, stop, [c for c in selectable if c in near])
        )
        if not choices:
            return Decision(best_visited, stop=True)
        return Decision(min(choices, key=lambda c: (float(predicted[c]), c)))


__all__ = ["GreedyAgent", "PerfectDistanceAgent"]
