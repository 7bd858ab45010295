"""The search beyond the paper (planning/mcts.py, ``literal=False``): known stop outcomes are not
sampled, the root choice is robust, and a stop head's probabilities give expected stop values."""

from __future__ import annotations

import numpy as np
import pytest

from dreamwalker.planning.mcts import SearchConfig, _robust_choice, search


class RevealingWorld:
    """A world where walking to a place reveals two new places, each estimated 1 m nearer than
    it (never below 0.5 m). A state is ``(visited places, current)``; place ids grow as they are
    revealed. The start 0 (6 m) sees place 1 (4 m) and nine places at 5.5 m: the 4 m one is the
    right choice, since everything behind it keeps getting nearer fastest."""

    def __init__(self, start_m: float = 6.0, first_m: float = 4.0, others_m: float = 5.5):
        self.estimate = [start_m, first_m] + [others_m] * 9
        self.children: dict[int, list[int]] = {0: list(range(1, 11))}
        self.probabilities: list[float] | None = None

    def _reveal(self, place: int) -> list[int]:
        if place not in self.children:
            base = len(self.estimate)
            value = max(self.estimate[place] - 1.0, 0.5)
            self.estimate += [value, value]
            self.children[place] = [base, base + 1]
        return self.children[place]

    def start(self):
        return (frozenset([0]), 0)

    def actions(self, state):
        visited, _ = state
        known = set(visited)
        for v in visited:
            known |= set(self._reveal(v))
        return sorted(known)

    def is_visited(self, state, action):
        return action in state[0]

    def distances(self, state):
        self.actions(state)
        return np.asarray(self.estimate, dtype=np.float64)

    def visited_nodes(self, state):
        return sorted(state[0])

    def transition(self, state, action):
        self._reveal(action)
        return (state[0] | {action}, action)


def picks_of_the_near_candidate(literal: bool, seeds: int = 100) -> int:
    hits = 0
    for seed in range(seeds):
        world = RevealingWorld()
        config = SearchConfig(iterations=50, horizon=4, seed=seed, literal=literal)
        hits += search(world.start(), world, config).action == 1
    return hits


def test_the_fixed_search_always_walks_toward_the_promising_candidate():
    fixed = picks_of_the_near_candidate(literal=False)
    literal = picks_of_the_near_candidate(literal=True)
    assert fixed == 100
    assert literal < fixed  # 65 of 100 seeds when this was written


def test_losing_stops_are_neither_expanded_nor_in_the_root():
    world = RevealingWorld()
    result = search(world.start(), world, SearchConfig(iterations=50, horizon=4, seed=0))
    assert 0 not in result.root.edges  # the root's stop is valued, not simulated
    assert result.stop_values == {0: -5.0}

    def stops(node):
        for edge in node.edges.values():
            yield edge
            if edge.child is not None and not edge.child.terminal:
                yield from stops(edge.child)

    # Every stop the tree tried won: losing ones were never expanded while a move was left.
    assert all(e.reward > 0 for e in stops(result.root) if e.stop)


def test_a_root_with_only_stops_stops_at_the_best_without_imagining():
    class Stuck(RevealingWorld):
        def actions(self, state):
            return sorted(state[0])

    world = Stuck()
    world.estimate = [6.0, 2.0]
    state = (frozenset([0, 1]), 1)
    result = search(state, world, SearchConfig(iterations=10, horizon=3))
    assert result.action == 1 and result.transitions == 0


def test_stop_probabilities_give_expected_stop_values():
    class Probable(RevealingWorld):
        def stop_probabilities(self, state):
            p = np.zeros(len(self.estimate))
            p[0] = self.p0
            return p

    world = Probable()
    world.p0 = 0.95  # almost surely at the goal already: stopping (4.5) beats every move
    result = search(world.start(), world, SearchConfig(iterations=20, horizon=2, seed=0))
    assert result.stop_values[0] == pytest.approx(5.0 * (2 * 0.95 - 1))
    assert result.action == 0
    world = Probable()
    world.p0 = 0.2
    result = search(world.start(), world, SearchConfig(iterations=20, horizon=2, seed=0))
    assert result.stop_values[0] == pytest.approx(-3.0)
    assert result.action == 1


def test_the_robust_choice_prefers_visits_and_a_stop_that_is_worth_more():
    q, visits = {1: 3.0, 2: 2.5}, {1: 1, 2: 30}
    assert _robust_choice(q, visits, {0: -5.0}) == 2  # not the lucky single visit
    assert _robust_choice(q, visits, {0: 2.5}) == 0  # a stop worth the move's Q wins
    assert _robust_choice({}, {}, {0: -5.0, 3: -1.0}) == 3


class LineWorld(RevealingWorld):
    """``RevealingWorld`` laid out on a line: place k stands k metres east of the start (so the
    places revealed later lie 11 m and more away), with stop probabilities that grow as the
    estimates fall (1 at 0.5 m)."""

    def positions(self, state):
        self.actions(state)
        return np.array([[float(k), 0.0] for k in range(len(self.estimate))])

    def current(self, state):
        return state[1]

    def stop_probabilities(self, state):
        self.actions(state)
        return np.clip(1.0 - (np.asarray(self.estimate) - 0.5) / 2.5, 0.0, 1.0)


def test_a_step_cost_makes_a_likely_stop_beat_walking_on():
    """At the start, stopping is worth 5 (2 p - 1) = +2.0 (p = 0.7 at 1.25 m). Walking on
    reaches places the stop head calls certain (+5), so a search where walking is free walks;
    with a cost of 1 per metre, every walk costs more than the certain stop can add."""

    def choose(cost: float) -> int:
        world = LineWorld(start_m=1.25, first_m=1.0, others_m=1.2)
        config = SearchConfig(iterations=50, horizon=4, seed=0, step_cost_per_m=cost)
        result = search(world.start(), world, config)
        return result.action, result

    free, result = choose(0.0)
    assert free != 0
    assert result.stop_values[0] == pytest.approx(2.0)
    costly, result = choose(1.0)
    assert costly == 0
    assert result.stop_values[0] == pytest.approx(2.0)  # standing still costs nothing
    assert all(q < 2.0 for a, q in result.q.items() if a != 0)


def test_the_step_cost_is_charged_per_metre_at_horizon_0():
    world = LineWorld(start_m=6.0, first_m=4.0, others_m=5.5)
    plain = search(world.start(), world, SearchConfig(horizon=0, step_cost_per_m=0.0))
    costly = search(world.start(), world, SearchConfig(horizon=0, step_cost_per_m=0.25))
    # Place 1 is 1 m away, place 10 is 10 m away (both one-step rewards: 2.0 and 0.5 m).
    assert plain.q[1] == pytest.approx(2.0) and costly.q[1] == pytest.approx(2.0 - 0.25)
    assert plain.q[10] == pytest.approx(0.5) and costly.q[10] == pytest.approx(0.5 - 2.5)


def test_a_negative_step_cost_is_refused():
    with pytest.raises(ValueError, match="step_cost_per_m"):
        SearchConfig(step_cost_per_m=-0.1)
