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

import math
import time
from dataclasses import dataclass, replace

import numpy as np
import torch

from ..data.schema import Episode
from ..errors import OffNavigableError
from ..perception.waypoints import WaypointPredictor
from ..protocols import NavigationEnv
from ..world_model.graph import EnvironmentGraph
from ..world_model.imagination import DreamState, Imagination
from .distance_model import DistanceFunction
from .distance_trace import DistanceTrace
from .dream_world import DreamWorld, WorldState
from .mcts import SearchConfig, SearchResult, search
from .true_distance_mix import TrueDistanceMix
from .waypoint_agent import Decision, ProgressWatch, WaypointAgent, WaypointAgentConfig


@dataclass(frozen=True)
class DreamwalkerRules:
    """Dreamwalker's rules beyond the paper, all off by default: ``patience``,
    ``stop_probability``, ``arrival_reuse_m`` and ``scope`` (``DreamwalkerAgent``'s docstring);
    ``true_distance_stop`` is the Fig. 3 probe's (``TrueDistanceMix``)."""

    patience: int | None = None
    stop_probability: float | None = None
    arrival_reuse_m: float | None = None
    scope: str = "frontier"
    true_distance_stop: bool = True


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
        true_distance_fraction: the Fig. 3 probe: each node's ``F_d`` is replaced by its true
            geodesic distance with this probability (``TrueDistanceMix``); above 0 the agent
            is privileged (it reads the goal) and needs ``env``.
        env: the environment, for the probe's geodesics; refused without the probe, so a
            non-privileged agent holds no handle on the simulator.
        rules: the rules beyond the paper (``DreamwalkerRules``, each off when None):
        patience: when set, after this many decisions in a row without
            ``D(s0)`` (the least ``F_d`` of a real visited node) falling, go to that node and
            stop, whatever the search says (the greedy agent's rule 2).
        stop_probability: when set and ``F_d`` has a stop head, before each
            search, if the visited node with the highest ``P(d < 3 m)`` on the real graph has at
            least this probability, walk there and stop without searching (the greedy agent's
            stop rule; the search still chooses every move).
        arrival_reuse_m: at a real arrival where the last
            search imagined the agent, candidates take that search's panoramas within this many
            metres instead of being imagined anew (``DreamWorld``'s module docstring).
        scope: the search's moves, ``frontier`` (every candidate of a state's graph, the
            paper's) or ``neighbours`` (those next to the state's current node when there are
            any, greedy selection's scope; ``DreamWorld``).
        true_distance_stop: with the probe, a replaced node's stop probability is the truth
            too (1 or 0), in the search and in the agent's own stop rules; False: only
            ``F_d``'s distances are replaced.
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
        true_distance_fraction: float = 0.0,
        env: NavigationEnv | None = None,
        rules: DreamwalkerRules | None = None,
    ):
        config = config or WaypointAgentConfig()
        rules = rules or DreamwalkerRules()
        patience, stop_probability = rules.patience, rules.stop_probability
        super().__init__(predictor, replace(config, node_features=distance.config.node_features))
        self.distance = distance
        self.imagination = imagination
        self.search_config = search_config or SearchConfig()
        self.keep_trees = keep_trees
        self.reuse = reuse
        if patience is not None and patience < 1:
            raise ValueError(f"patience must be >= 1, got {patience}")
        self.patience = patience
        if stop_probability is not None and not 0.0 < stop_probability <= 1.0:
            raise ValueError(f"stop_probability must be in (0, 1], got {stop_probability}")
        self.stop_probability = stop_probability
        self.arrival_reuse_m = rules.arrival_reuse_m
        self.scope = rules.scope
        self.true_distance_stop = rules.true_distance_stop
        self._mix: TrueDistanceMix | None = None
        self._expected: tuple[int, DreamState] | None = None
        self.reused_on_arrival: list[int] = []
        """Per decision, the root candidates served from the last search's imagination
        (``arrival_reuse_m``)."""
        self.satisficed_stops = 0
        """Decisions that stopped by ``stop_probability`` in this episode (no search)."""
        self._progress = ProgressWatch()
        if not 0.0 <= true_distance_fraction <= 1.0:
            raise ValueError(
                f"true_distance_fraction must be in [0, 1], got {true_distance_fraction}"
            )
        if true_distance_fraction > 0 and env is None:
            raise ValueError("replacing F_d by true distances needs the environment (env=)")
        if true_distance_fraction == 0 and env is not None:
            raise ValueError(
                "only the true-distance probe may read the environment: pass env= only with "
                "true_distance_fraction > 0"
            )
        self.true_distance_fraction = float(true_distance_fraction)
        self.privileged = self.true_distance_fraction > 0
        self.env = env
        self._goal: np.ndarray | None = None
        self.searches: list[SearchResult | None] = []
        self.decision_seconds: list[float] = []
        self.decision_imagined: list[int] = []
        self._world: DreamWorld | None = None
        self._dreams: dict[int, DreamState] = {}
        self._memory: tuple = ()

    def reset(self, episode: Episode) -> None:
        super().reset(episode)
        sentence = self.distance.sentence(episode.instruction.instruction_text)
        self._mix = self._true_distance_mix(episode)
        self._world = DreamWorld(
            self.imagination,
            self.distance,
            sentence,
            self.config.node_features,
            self.reuse,
            adjust=self._mix,
            stop_radius_m=self.search_config.stop_radius_m,
            arrival_reuse_m=self.arrival_reuse_m,
            scope=self.scope,
        )
        self._expected = None
        self.reused_on_arrival = []
        self._dreams = {}
        self._memory = ()
        self.searches = []
        self.decision_seconds = []
        self.decision_imagined = []
        self.satisficed_stops = 0
        self._progress = ProgressWatch()

    def _true_distance_mix(self, episode: Episode) -> TrueDistanceMix | None:
        if not self.privileged:
            return None
        if episode.goal_position is None:
            raise ValueError(
                f"episode {episode.episode_id}: replacing F_d by true distances needs the goal"
            )
        goal = np.asarray(episode.goal_position, dtype=np.float64)
        env = self.env
        assert env is not None

        def true_distance(graph: EnvironmentGraph, node: int) -> float:
            try:
                return float(env.geodesic_distance(self.world_point(graph, node), goal))
            except OffNavigableError:
                return math.inf

        radius = self.search_config.stop_radius_m if self.true_distance_stop else None
        return TrueDistanceMix(
            self.true_distance_fraction, true_distance, self.search_config.seed, radius
        )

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
        expected, self._expected = self._expected, None
        if expected is not None and expected[0] == self.graph.current:
            if self._dreams[self.graph.current] is dream and self._world is not None:
                self._world.arrived(dream, expected[1])

    def decide(self, graph: EnvironmentGraph) -> Decision:
        world = self._world
        assert world is not None, "reset() first"
        world.reset()
        selectable = set(self.selectable_candidates(graph))
        satisficed = self._satisficed_stop(graph, selectable)
        if satisficed is not None:
            return satisficed
        excluded = frozenset(c for c in graph.candidate_ids if c not in selectable)
        root = WorldState(graph, dict(self._dreams), excluded)
        seed = self.search_config.seed * 1_000_003 + len(self.records)
        start = time.perf_counter()
        with torch.no_grad():
            result = search(root, world, replace(self.search_config, seed=seed))
        self.decision_seconds.append(time.perf_counter() - start)
        self.decision_imagined.append(world.imagined)
        self.reused_on_arrival.append(world.reused_on_arrival)
        edge = result.root.edges.get(result.action)
        if edge is not None and not edge.stop and edge.child is not None:
            # Where the agent walks next, as this search imagined it (``arrival_reuse_m``).
            self._expected = (result.action, edge.child.state.dreams[result.action])
        if self.keep_trees:
            self.searches.append(result)
        self.distance_traces.append(self._trace(graph, result, selectable))
        if self.patience is not None:
            # D(s0) of the real graph: did the last move bring a visited node nearer by F_d?
            if self._progress.update(float(result.root.d_value)) >= self.patience:
                visited = list(graph.visited_ids)
                best = min(visited, key=lambda v: (float(result.root.distances[v]), v))
                return Decision(best, stop=True)
        return Decision(result.action, stop=graph.is_visited(result.action))

    def _satisficed_stop(self, graph: EnvironmentGraph, selectable: set[int]) -> Decision | None:
        """The stop at the most probable visited node when its ``P(d < 3 m)`` reaches
        ``stop_probability`` (recorded as a decision without a search), else None."""
        if self.stop_probability is None or not self.distance.has_stop:
            return None
        d, p = self._real_distances(graph)
        assert p is not None
        best = max(graph.visited_ids, key=lambda v: (float(p[v]), -v))
        if float(p[best]) < self.stop_probability:
            return None
        self.satisficed_stops += 1
        if self.keep_trees:
            self.searches.append(None)
        near = set(graph.neighbours(graph.current))
        self.distance_traces.append(DistanceTrace.of_graph(graph, d, p, sorted(selectable & near)))
        return Decision(best, stop=True)

    def took_final_stop(self, graph: EnvironmentGraph, decision: Decision) -> None:
        """No search at a final stop: ``searches`` (with ``keep_trees``) gets ``None`` there, so
        it stays aligned with ``records``."""
        if self.keep_trees:
            self.searches.append(None)

    @staticmethod
    def _trace(
        graph: EnvironmentGraph, result: SearchResult, selectable: set[int]
    ) -> DistanceTrace:
        """This decision's ``F_d`` on the real graph and on the root's imagined children."""
        root = result.root
        near = set(graph.neighbours(graph.current))
        trace = DistanceTrace.of_graph(
            graph, root.distances, root.stop_probabilities, sorted(selectable & near)
        )
        children = [
            (a, e.child)
            for a, e in sorted(root.edges.items())
            if not e.stop and e.child is not None
        ]
        trace.root = [
            {
                "node": int(a),
                "stop": graph.is_visited(a),
                "q": round(float(result.q[a]), 4),
                "n": int(result.visits.get(a, 0)),
                "reward": round(float(root.edges[a].reward), 4) if a in root.edges else None,
            }
            for a in sorted(result.q)
        ]
        trace.imagined_xz = np.array([graph.world_position(a) for a, _ in children]).reshape(-1, 2)
        trace.imagined_distances = np.array([c.distances[a] for a, c in children], dtype=float)
        if root.stop_probabilities is not None:
            trace.imagined_stop = np.array(
                [c.stop_probabilities[a] for a, c in children], dtype=float
            )
        return trace

    def stop_scores(self, graph: EnvironmentGraph) -> np.ndarray:
        """``F_d``'s stop probability of every node, or ``-F_d`` without a stop head (for the
        final stop)."""
        d, p = self._real_distances(graph)
        return p if p is not None else -d

    def _real_distances(self, graph: EnvironmentGraph) -> tuple[np.ndarray, np.ndarray | None]:
        """``F_d`` ``[N]`` (metres) and the stop probabilities ``[N]`` (None without a stop
        head) of the real graph, with this episode's instruction."""
        world = self._world
        assert world is not None, "reset() first"
        with torch.no_grad():
            ((d, p),) = self.distance.predict_with_stop(
                [graph.arrays()], world.sentence, world.stop_radius_m
            )
        if self._mix is not None and self.true_distance_stop:
            # The probe's agent reads the same distance function in its own stop rules.
            d = self._mix(graph, d.astype(np.float64))
            p = None if p is None else self._mix.stops(graph, p.astype(np.float64))
        return d, p

    @property
    def observed(self) -> dict[int, DreamState]:
        """The real panorama (as a ``DreamState``) behind each visited graph node, by node id."""
        return dict(self._dreams)

    def episode_info(self) -> dict[str, float]:
        """This episode's planning cost: decisions, search seconds and fresh imaginations."""
        return {
            "decisions": len(self.decision_seconds),
            "search_seconds": round(float(sum(self.decision_seconds)), 4),
            "imagined": int(sum(self.decision_imagined)),
            "reused_on_arrival": int(sum(self.reused_on_arrival)),
            "satisficed_stops": self.satisficed_stops,
        }


__all__ = ["DreamwalkerAgent"]
