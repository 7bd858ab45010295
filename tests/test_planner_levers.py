"""The planner's switches on real environment graphs: the search's candidate scope
(``DreamWorld.actions``) and the Fig. 3 probe's true stop (``TrueDistanceMix.stops``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dreamwalker.perception.heatmap import Waypoint, polar_offset
from dreamwalker.planning.dream_world import DreamWorld, WorldState
from dreamwalker.planning.mcts import SearchConfig, search
from dreamwalker.planning.true_distance_mix import TrueDistanceMix
from dreamwalker.world_model.graph import EnvironmentGraph, StartFrame

FRAME = StartFrame((0.0, 0.0), 0.0)


def _toward(xz, targets) -> list[Waypoint]:
    return [Waypoint(*polar_offset(np.asarray(xz), 0.0, np.asarray(t))) for t in targets]


def _walked_graph() -> EnvironmentGraph:
    """Start at the origin with candidates 1 (2, 0) and 2 (0, 2); walk to 1, which sees 3 at
    (4, 0): the agent stands on 1, next to 3 (and 0), with 2 on the frontier behind."""
    feature = np.zeros(8, dtype=np.float32)
    graph = EnvironmentGraph.start(FRAME, feature, _toward((0, 0), [(2, 0), (0, 2)]), 0.0)
    graph, _ = graph.visit(1, graph.world_position(1), 0.0, feature, _toward((2, 0), [(4, 0)]))
    return graph


def _world(scope: str) -> DreamWorld:
    # The scope reads the graph alone: no imagination or F_d is needed to list actions.
    return DreamWorld(None, None, None, None, scope=scope)


def test_the_neighbour_scope_offers_the_candidates_next_to_the_agent_and_every_stop():
    graph = _walked_graph()
    far = max(graph.candidate_ids, key=lambda c: graph.world_position(c)[1])
    near = [c for c in graph.candidate_ids if c != far]
    state = WorldState(graph, {})
    assert sorted(_world("frontier").actions(state)) == list(range(graph.num_nodes))
    offered = set(_world("neighbours").actions(state))
    assert offered == set(graph.visited_ids) | set(near)
    # With the neighbour excluded (the agent gave up on it) the frontier is offered again.
    state = WorldState(graph, {}, frozenset(near))
    assert far in _world("neighbours").actions(state)


def test_an_unknown_scope_is_refused():
    with pytest.raises(ValueError, match="scope"):
        _world("everywhere")


def _true(graph, node) -> float:
    # The goal at (4, 0): a straight-line stand-in for the geodesic on an empty floor.
    return float(math.dist(graph.world_position(node), (4.0, 0.0)))


def test_the_probe_replaces_stop_probabilities_by_the_truth_when_it_has_a_radius():
    graph = _walked_graph()
    learned = np.full(graph.num_nodes, 0.4)
    truth = [_true(graph, n) for n in range(graph.num_nodes)]
    with_stop = TrueDistanceMix(1.0, _true, stop_radius_m=3.0).stops(graph, learned)
    assert with_stop.tolist() == [1.0 if t < 3.0 else 0.0 for t in truth]
    assert TrueDistanceMix(1.0, _true).stops(graph, learned).tolist() == learned.tolist()
    # Nothing replaced at fraction 0, with or without the radius.
    untouched = TrueDistanceMix(0.0, _true, stop_radius_m=3.0).stops(graph, learned)
    assert untouched.tolist() == learned.tolist()


class BehindWorld:
    """A toy search model where the best place seen lies behind: visited 0 (``F_d`` 2 m) and
    the agent's node 1 (8 m); candidates 2 (6 m) and 3 (4 m) ahead, neither below 2 m. Walking
    reveals nothing."""

    fd = np.array([2.0, 8.0, 6.0, 4.0])

    def actions(self, state):
        return [0, 1, 2, 3]

    def is_visited(self, state, action):
        return action in state[0]

    def distances(self, state):
        return self.fd

    def visited_nodes(self, state):
        return sorted(state[0])

    def current(self, state):
        return state[1]

    def transition(self, state, action):
        return (state[0] | {action}, action)


START = (frozenset({0, 1}), 1)


def test_the_paper_reward_sees_no_move_worth_making_when_the_best_place_is_behind():
    result = search(START, BehindWorld(), SearchConfig(iterations=30, horizon=0))
    # D(s) = 2 m whatever the move: every move's reward is 0.
    assert result.q[2] == result.q[3] == 0.0


@pytest.mark.parametrize("horizon", [0, 1])
def test_the_progress_reward_prefers_the_step_that_lowers_f_d_where_the_agent_stands(horizon):
    config = SearchConfig(iterations=30, horizon=horizon, reward="progress", root_stops=False)
    result = search(START, BehindWorld(), config)
    assert result.action == 3
    assert result.q[3] > result.q[2]


def test_the_progress_reward_is_beyond_the_paper():
    with pytest.raises(ValueError, match="literal"):
        SearchConfig(reward="progress", literal=True)
