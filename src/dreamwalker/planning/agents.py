"""Agents that act in the waypoint action space.

- ``PerfectDistanceAgent`` (privileged): at each decision step go to the candidate nearest the
  goal by true geodesic distance; stop as soon as the agent stands within ``stop_distance_m``
  of the goal. It is the right end of the paper's Fig. 3 (F_d replaced by true distances), and a
  check that the waypoints and the controller can reach the goal at all: its SR should be near
  100 %.
"""

from __future__ import annotations

import math

import numpy as np

from ..actions import SUCCESS_DISTANCE_M
from ..data.schema import Episode
from ..errors import OffNavigableError
from ..perception.waypoints import WaypointPredictor
from ..protocols import NavigationEnv
from ..world_model.graph import EnvironmentGraph
from .waypoint_agent import Decision, WaypointAgent, WaypointAgentConfig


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
        if here < self.stop_distance_m:
            return Decision(graph.current, stop=True)
        scored = [(self.distance_to_goal(graph, c), c) for c in self.selectable_candidates(graph)]
        scored = [(d, c) for d, c in scored if math.isfinite(d)]
        if scored:
            return Decision(min(scored)[1])
        visited = [(self.distance_to_goal(graph, v), v) for v in graph.visited_ids]
        return Decision(min(visited)[1], stop=True)


__all__ = ["PerfectDistanceAgent"]
