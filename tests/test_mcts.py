"""The pure MCTS (planning/mcts.py) on small hand-made world models: a golden tree, the known
answer of a greedy trap, the horizon's meaning, the reward signs, determinism."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from dreamwalker.planning.mcts import SearchConfig, search, tree_summary

GOLDEN = Path(__file__).parent / "golden" / "mcts_trap_tree.json"


class PlaceWorld:
    """A toy world model: places with fixed F_d estimates joined by edges. A state is
    ``(visited places, current)``; its graph holds the visited places and their neighbours
    (node id = place id). Going to a place visits it; choosing a visited place stops there."""

    def __init__(self, edges: list[tuple[int, int]], estimate: list[float]):
        self.estimate = np.asarray(estimate, dtype=np.float64)
        self.neighbours: dict[int, set[int]] = {}
        for a, b in edges:
            self.neighbours.setdefault(a, set()).add(b)
            self.neighbours.setdefault(b, set()).add(a)
        self.calls = 0

    def start(self, place: int = 0):
        return (frozenset([place]), place)

    def actions(self, state):
        visited, _ = state
        known = set(visited)
        for v in visited:
            known |= self.neighbours.get(v, set())
        return sorted(known)

    def is_visited(self, state, action):
        return action in state[0]

    def distances(self, state):
        return self.estimate

    def visited_nodes(self, state):
        return sorted(state[0])

    def transition(self, state, action):
        self.calls += 1
        return (state[0] | {action}, action)


def trap() -> PlaceWorld:
    """Start S=0 (F_d 6) sees A=1 (4, looks best) and B=2 (5). A leads only to the dead end C=3
    (5); B leads to the goal G=4 (1). Greedy goes to A; looking two steps ahead goes to B."""
    return PlaceWorld([(0, 1), (0, 2), (1, 3), (2, 4)], [6.0, 4.0, 5.0, 5.0, 1.0])


def test_planning_escapes_the_greedy_trap():
    world = trap()
    fixed = search(world.start(), world, SearchConfig(iterations=40, horizon=2))
    assert fixed.action == 2 and fixed.q[2] > fixed.q[1]
    assert fixed.visits[2] > fixed.visits[1]
    result = search(world.start(), world, SearchConfig(iterations=40, horizon=2, literal=True))
    assert result.action == 2
    assert result.q[2] > 0 > result.q[1]
    # Q is a mean over simulations, so below the best return through B (B, then G, stop there:
    # 1 + gamma (4 + gamma 5)), and the best return through A is negative (stopping > 3 m away).
    assert result.q[2] < 1 + 0.98 * (4 + 0.98 * 5)
    b = result.root.edges[2].child
    assert b.edges[4].reward == pytest.approx(4.0)  # D falls from 5 to 1 at G


def test_horizon_zero_is_greedy_and_imagines_nothing():
    world = trap()
    result = search(world.start(), world, SearchConfig(horizon=0, literal=True))
    assert result.action == 1  # A: the smallest F_d (4 m)
    assert result.transitions == 0 and world.calls == 0
    assert result.q == {0: -6.0, 1: -4.0, 2: -5.0}
    # Beyond the paper: a move scores its one-step reward, a stop its value.
    fixed = search(world.start(), world, SearchConfig(horizon=0))
    assert fixed.action == 1 and world.calls == 0
    assert fixed.q == {0: -5.0, 1: 2.0, 2: 1.0}


def test_one_step_of_horizon_cannot_see_past_the_trap():
    world = trap()
    result = search(world.start(), world, SearchConfig(iterations=30, horizon=1, literal=True))
    assert result.action == 1
    # At depth 1 the rollout ends at once (V_rollout = 0) and only stops remain, all > 3 m
    # (-5): so A and B differ by their move rewards, 6 - 4 = 2 against 6 - 5 = 1.
    a, b = result.root.edges[1].child, result.root.edges[2].child
    assert a.rollout_value == 0.0 and b.rollout_value == 0.0
    assert all(e.stop and e.reward == -5.0 for n in (a, b) for e in n.edges.values())
    assert result.q[1] > result.q[2]


def test_rewards_have_the_texts_signs():
    world = PlaceWorld([(0, 1)], [5.0, 2.0])
    result = search(world.start(), world, SearchConfig(iterations=5, horizon=1, literal=True))
    root = result.root
    # Moving closer is rewarded (D(s) - D(s') = 5 - 2 = +3), not punished.
    assert root.edges[1].reward == pytest.approx(3.0)
    # Stopping at the start (5 m > 3 m) is -5.
    assert root.edges[0].reward == pytest.approx(-5.0)
    # From node 1 (2 m <= 3 m) stopping there is +5, stopping back at the start -5; Q(s0, 1)
    # averages them (weighted by visits) behind the +3 of moving closer.
    one = root.edges[1].child
    assert one.edges[1].reward == pytest.approx(5.0) and one.edges[0].reward == pytest.approx(-5.0)
    assert 3 - 0.98 * 5 < result.q[1] < 3 + 0.98 * 5
    assert result.action == 1


def _check_backup(node, gamma):
    """eq. 6 with the node's own rollout as its first sample, at every tree node."""
    if not node.edges:
        return
    assert node.visits == 1 + sum(e.visits for e in node.edges.values())
    weighted = sum(e.visits * e.q for e in node.edges.values())
    assert node.value == pytest.approx((node.rollout_value + weighted) / node.visits)
    for e in node.edges.values():
        assert e.visits == e.child.visits
        assert e.q == pytest.approx(e.reward + gamma * e.child.value)
        if not e.child.terminal:
            _check_backup(e.child, gamma)


def test_tree_statistics_follow_the_backup_rule():
    world = trap()
    result = search(world.start(), world, SearchConfig(iterations=25, horizon=3, seed=3))
    _check_backup(result.root, 0.98)
    assert result.root.visits == 26


def test_golden_tree():
    world = trap()
    config = SearchConfig(iterations=12, horizon=2, seed=0, literal=True)
    tree = tree_summary(search(world.start(), world, config).root)
    # The stored tree was checked by hand: 13 root visits (1 + 12 iterations), rewards
    # 6 - 4 = 2 (to A), 6 - 5 = 1 (to B), -5 (stop at S, 6 m), each Q = R + 0.98 V(child), and
    # V(root) = (0 + sum N Q) / 13. Rewrite it with DREAMWALKER_WRITE_GOLDEN=1 after a change
    # of the rules, and check it again.
    if os.environ.get("DREAMWALKER_WRITE_GOLDEN"):
        GOLDEN.write_text(json.dumps(tree, indent=1) + "\n")
    assert tree == json.loads(GOLDEN.read_text())


def test_same_seed_same_tree_and_imagined_steps_are_bounded():
    a, b = trap(), trap()
    config = SearchConfig(iterations=20, horizon=2, seed=7)
    ra, rb = search(a.start(), a, config), search(b.start(), b, config)
    assert tree_summary(ra.root) == tree_summary(rb.root)
    assert ra.transitions == a.calls
    # At most `horizon` imagined transitions per simulation.
    assert a.calls <= config.iterations * config.horizon


def test_bad_configs_and_roots_raise():
    with pytest.raises(ValueError, match="iterations"):
        SearchConfig(iterations=0)
    with pytest.raises(ValueError, match="horizon"):
        SearchConfig(horizon=-1)

    class Empty(PlaceWorld):
        def actions(self, state):
            return []

    world = Empty([], [1.0])
    with pytest.raises(ValueError, match="no action"):
        search(world.start(), world, SearchConfig())


def test_rollout_prefers_the_nearer_waypoint():
    # From the start, the rollout samples by softmax(-F_d): with a small temperature it nearly
    # always goes to the 1 m neighbour, so the leaf value is near the best return.
    world = PlaceWorld([(0, 1), (0, 2), (1, 3), (2, 4)], [6.0, 5.0, 5.0, 5.5, 1.0])
    cold = search(
        world.start(), world, SearchConfig(iterations=8, horizon=2, rollout_temperature_m=0.05)
    )
    assert math.isfinite(cold.q[2]) and cold.action == 2


def _expanded_moves(node) -> int:
    """Non-stop edges with a child in the tree below ``node`` (each one imagined transition)."""
    return sum(
        (not e.stop) + _expanded_moves(e.child)
        for e in node.edges.values()
        if e.child is not None and not e.child.terminal
    )


def test_fast_rollouts_imagine_nothing_and_imagined_ones_do():
    config = SearchConfig(iterations=20, horizon=3, seed=1)
    fast_world, slow_world = trap(), trap()
    fast = search(fast_world.start(), fast_world, config)
    slow = search(
        slow_world.start(), slow_world, SearchConfig(**{**vars(config), "rollout": "imagined"})
    )
    # A fast search imagines only the tree's own expansions; the imagined rollouts add more.
    assert fast.transitions == fast_world.calls == _expanded_moves(fast.root)
    assert slow.transitions > _expanded_moves(slow.root)
    assert fast.action == slow.action == 2
    with pytest.raises(ValueError, match="rollout"):
        SearchConfig(rollout="slow")


def test_a_fast_rollout_walks_the_leafs_graph():
    # The leaf A (depth 1) knows S (6 m) and A (4 m), visited, and B and C (5 m each). Going to
    # B or C leaves D = min(4, 5) = 4 (reward 0); stopping anywhere (> 3 m) is -5. G is only a
    # neighbour of B, revealed by really visiting B, so a fast rollout never finds it.
    world = PlaceWorld([(0, 1), (0, 2), (1, 3), (2, 4)], [6.0, 4.0, 5.0, 5.0, 1.0])
    result = search(world.start(), world, SearchConfig(iterations=2, horizon=3, seed=0))
    a = result.root.edges[1].child
    assert a.rollout_value <= 0.0  # no move can beat 4 m, and a stop there (> 3 m) is -5


class PrefetchWorld(PlaceWorld):
    """A toy world that records what the search asks it to prefetch."""

    def __init__(self, *args):
        super().__init__(*args)
        self.prefetched: list[list[int]] = []

    def prefetch(self, state, actions):
        self.prefetched.append(list(actions))


def test_prefetch_gets_exactly_the_root_moves_the_budget_expands():
    edges = [(0, i) for i in range(1, 7)]
    estimate = [6.0, 5.0, 3.0, 4.0, 7.0, 2.5, 8.0]
    plain, fetching = PlaceWorld(edges, estimate), PrefetchWorld(edges, estimate)
    config = SearchConfig(iterations=4, horizon=2, seed=2)
    a, b = search(plain.start(), plain, config), search(fetching.start(), fetching, config)
    assert tree_summary(a.root) == tree_summary(b.root)  # same tree with or without it
    (asked,) = fetching.prefetched
    # The 4 nearest root actions are 5 (2.5), 2 (3), 3 (4) and 1 (5); none is visited.
    assert asked == [5, 2, 3, 1] and sorted(asked) == sorted(b.root.edges)
