"""Monte Carlo Tree Search over world states (paper section 3.2, eq. 3-13), as a pure function.

The search knows nothing of panoramas or networks: the caller injects a ``SearchModel`` that
lists a state's actions, says which are visited waypoints, gives ``F_d`` for every node of a
state's graph, and imagines the transition. A state is anything the model understands (the
agent's is an environment graph plus the imagined panoramas that grew it).

Actions and rewards (DESIGN.md; the paper's text, where its printed formulas disagree):

- The actions at a state are all waypoints in its graph. An **unvisited** waypoint means "go
  there" (an imagined transition ``s' = T(s, a)``) with reward ``R = D(s) - D(s')``, the
  decrease of ``D(s) = min over visited nodes of F_d`` (the paper prints ``D(s') - D(s)`` but
  calls it "the distance that a can bring the agent closer"). A **visited** waypoint means "go
  there and stop": a terminal step with ``R = +stop_reward`` if ``F_d(a) <= stop_radius_m``,
  else ``-stop_reward``.
- Selection follows UCT (eq. 3-4): ``Q(s, a) + C sqrt(log N(s) / N(s, a))``; untried actions
  come first, nearest ``F_d`` first (ties by action id).
- Expansion imagines the selected untried action once; its child is a leaf with ``N = 1``.
- Rollout (eq. 12-13) samples actions from a softmax of ``-F_d / temperature`` (the paper
  prints a softmax of ``F_d``, where nearer must be likelier) until a visited waypoint is chosen
  (its stop reward ends the sum) or the horizon is reached (the sum just ends);
  ``V(leaf) = sum_k gamma^(k-1) R_k``. Two kinds (``SearchConfig.rollout``):

  - ``"fast"`` (default; the paper's "quick rollout", "fast playout" with ``F_d`` as the
    policy): the rollout walks the leaf's own graph with the leaf's ``F_d`` and imagines
    nothing. Going to a candidate ``a`` marks it visited, so ``D`` becomes
    ``min(D, F_d(a))`` (reward ``D - min(D, F_d(a))``) and choosing it again later stops there;
    no new candidates appear.
  - ``"imagined"``: every rollout step is an imagined transition (new panorama, new candidates,
    ``F_d`` of the new graph), as the tree's own steps are; many times slower.
- Back-up (eq. 6): ``N(s, a) = N(s')``, ``Q(s, a) = R(s, a) + gamma V(s')``,
  ``N(s) = 1 + sum_a N(s, a)``, and ``V(s) = (V_rollout(s) + sum_a N(s, a) Q(s, a)) / N(s)``:
  the "1" in ``N(s)`` is the node's own rollout, so its value is averaged in (the printed eq. 6
  counts it but leaves it out of the sum). A stop edge's child is terminal with ``V = 0``.
- The **horizon** bounds the imagined transitions of one simulation (tree path plus rollout):
  at depth ``horizon`` the tree offers only stop actions (they imagine nothing) and the rollout
  ends. Horizon 0 imagines nothing; the search then
  scores the root's actions greedily, ``Q(s0, a) = -F_d(a)``.
- The answer is ``argmax_a Q(s0, a)`` over the tried root actions (ties: more visits, then the
  lower action id).

Beyond the paper (``SearchConfig.literal=False``, the agent's default; ``literal=True`` is the
search above, word for word, so tables can show both):

- **Stop values.** A model with ``stop_probabilities(state) -> [N]`` (``F_d``'s stop head: the
  probability that a node lies within ``stop_radius_m`` of the goal) gives every stop its
  expected reward ``stop_reward * (2p - 1)``; without one, the radius test above (``p`` is 1 or
  0). Both modes use this.
- **Known outcomes are not sampled.** A stop's value is known the moment its ``F_d`` is: it
  needs no simulation. So a stop whose value is negative (a *losing* stop) is neither expanded
  in the tree nor sampled by a rollout, unless nothing else is left there (then the least bad
  one is). At the root no stop enters the tree at all: the simulations go to the moves, and
  the stops are compared with them at the end by their known values.
- **A robust root choice.** The chosen move is the most visited root move (ties: higher Q, then
  the lower id), not the one whose mean return is highest after few visits; the agent stops at
  the best visited node instead when that stop's value is at least the chosen move's Q.
- **A step cost** (``step_cost_per_m``, 0 by default and in the paper). The paper's move
  reward ``D(s) - D(s')`` is never negative, since ``D`` is a minimum over visited nodes that
  only grow, so walking is free and a search that can imagine a winning stop somewhere ahead
  keeps walking. With a cost, every walk (a move, or going to a visited node to stop) loses
  ``step_cost_per_m`` times its straight-line length (``positions``/``current`` of the model),
  in the tree, in rollouts, in the root's stop values and at horizon 0.
- **Switches** (2026-12-22; each off by default): ``reward="progress"`` rewards a move by the
  fall of ``F_d`` of the node the agent stands on (a stop by the same for the walk to it), so
  a path's rewards add up to the fall of ``F_d`` from its start to its end plus the stop's
  value; ``root_choice`` picks the root move by visits, ``Q`` or a lower confidence bound;
  ``root_stops=False`` keeps the root's stops out of the answer (the agent stops by its own
  rule).
- **Horizon 0** scores a move by its one-step reward ``D(s) - min(D(s), F_d(a))`` and a stop by
  its value (ties: nearer ``F_d``): planning-free selection under the same stop rules.
- Since untried actions come first, the first simulations expand the root's actions in a known
  order; a model with a ``prefetch(state, actions)`` method is handed exactly those (the ones
  the budget will expand, unvisited, nearest first) before the first simulation, so it can
  imagine them in one batch. The tree is the same with or without it.

Deterministic for a seed. ``iterations`` simulations per call.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ..actions import SUCCESS_DISTANCE_M

ROLLOUTS = ("fast", "imagined")
REWARDS = ("best", "progress")
"""Move rewards (``SearchConfig.reward``)."""
ROOT_CHOICES = ("visits", "q", "lcb")
"""How the non-literal search picks its root move: most visits, highest mean return, or the
highest lower confidence bound ``Q - C sqrt(log N(s0) / N(s0, a))`` (UCT's bonus subtracted)."""


@dataclass(frozen=True)
class SearchConfig:
    """The search's knobs (paper preset: 50 iterations, horizon 4, gamma 0.98, C 1.0)."""

    iterations: int = 50
    horizon: int = 4
    """Most imagined transitions in one simulation; 0 = greedy."""
    gamma: float = 0.98
    exploration: float = 1.0
    """UCT's constant C."""
    rollout_temperature_m: float = 1.0
    """Temperature (metres) of the rollout softmax over ``-F_d``."""
    stop_radius_m: float = SUCCESS_DISTANCE_M
    """A stop is rewarded within this radius (m) of the goal: the radius test on ``F_d``, or
    the radius of the stop probabilities ``P(d < r)`` (the agent passes it to the model)."""
    stop_reward: float = 5.0
    rollout: str = "fast"
    """``"fast"``: rollouts walk the leaf's graph by ``F_d`` without imagining; ``"imagined"``:
    every rollout step is an imagined transition (see the module docstring)."""
    literal: bool = False
    """The paper's search word for word (losing stops searched and sampled, root by best Q);
    False: known outcomes are not sampled and the root choice is robust (module docstring)."""
    step_cost_per_m: float = 0.0
    """Beyond the paper: every walk (a move, or going to a visited node to stop there) costs
    this much reward per metre of straight-line length (0: walking is free, as in the paper)."""
    reward: str = "best"
    """The move reward (``REWARDS``): ``best``, the decrease of ``D(s)``, the least ``F_d`` of
    a visited node (the paper's); or ``progress``, the decrease of the ``F_d`` of the node the
    agent stands on, which also counts a step toward a goal still beyond the best place seen.
    Beyond the paper, non-literal only."""
    root_choice: str = "visits"
    """Beyond the paper (non-literal only): the root move by ``ROOT_CHOICES``."""
    root_stops: bool = True
    """Beyond the paper (non-literal only): whether the root's stops race the chosen move by
    their known values. False: the search always answers a move when there is one, and the
    agent's stop comes from elsewhere (its calibrated stop probability, the final stop)."""
    seed: int = 0

    def __post_init__(self) -> None:
        if self.rollout not in ROLLOUTS:
            raise ValueError(f"rollout must be one of {', '.join(ROLLOUTS)}, got {self.rollout!r}")
        if self.iterations < 1:
            raise ValueError(f"iterations must be >= 1, got {self.iterations}")
        if self.horizon < 0:
            raise ValueError(f"horizon must be >= 0, got {self.horizon}")
        if self.rollout_temperature_m <= 0:
            raise ValueError("rollout_temperature_m must be > 0")
        if self.step_cost_per_m < 0:
            raise ValueError(f"step_cost_per_m must be >= 0, got {self.step_cost_per_m}")
        if self.reward not in REWARDS:
            raise ValueError(f"reward must be one of {', '.join(REWARDS)}, got {self.reward!r}")
        if self.reward == "progress" and self.literal:
            raise ValueError("the progress reward is beyond the paper: set literal=False")
        if self.root_choice not in ROOT_CHOICES:
            raise ValueError(
                f"root_choice must be one of {', '.join(ROOT_CHOICES)}, got {self.root_choice!r}"
            )


class SearchModel(Protocol):
    """What the search needs to know about states (injected; see the module docstring)."""

    def actions(self, state: Any) -> Sequence[int]:
        """The waypoints (node ids of the state's graph) one may choose at ``state``."""

    def is_visited(self, state: Any, action: int) -> bool:
        """Whether choosing ``action`` at ``state`` means "go there and stop"."""

    def distances(self, state: Any) -> np.ndarray:
        """``F_d`` (metres to the goal) of every node of the state's graph, ``[num_nodes]``.

        A model may also offer ``stop_probabilities(state) -> [num_nodes]``, the probability
        that each node lies within the stop radius (see the module docstring)."""

    def visited_nodes(self, state: Any) -> Sequence[int]:
        """The visited nodes of ``state`` (``D(s)`` is the minimum of ``F_d`` over them).

        For a step cost (``SearchConfig.step_cost_per_m``) a model also offers
        ``positions(state) -> [num_nodes, 2]`` (planar metres) and ``current(state) -> int``
        (the node the agent stands at in that state); without them walking is free."""

    def transition(self, state: Any, action: int) -> Any:
        """The imagined state after walking to the unvisited waypoint ``action``."""


@dataclass
class Edge:
    """Statistics of taking ``action`` at a node: visits, mean return ``q``, reward, child."""

    action: int
    stop: bool
    visits: int = 0
    q: float = 0.0
    reward: float = 0.0
    child: Node | None = None


@dataclass
class Node:
    """A state in the tree: visits ``N(s)``, value ``V(s)``, its own rollout value, depth (imagined
    steps from the root), ``F_d`` of its nodes and ``D(s)``, and its edges once tried."""

    state: Any
    depth: int
    distances: np.ndarray
    d_value: float
    stop_probabilities: np.ndarray | None = None
    visits: int = 0
    value: float = 0.0
    rollout_value: float = 0.0
    edges: dict[int, Edge] = field(default_factory=dict)
    terminal: bool = False
    positions: np.ndarray | None = None
    """Planar node positions ``[N, 2]`` (metres), when a step cost needs them."""
    current: int | None = None
    """The node the agent stands at in this state, when a step cost needs it."""


@dataclass(frozen=True)
class SearchResult:
    """The chosen root action, ``Q(s0, a)`` and ``N(s0, a)`` of every tried root action, the tree
    (for pictures and tests) and how many transitions were imagined."""

    action: int
    q: dict[int, float]
    visits: dict[int, int]
    root: Node
    transitions: int
    stop_values: dict[int, float] = field(default_factory=dict)
    """The known value of stopping at each visited root node (kept out of the tree unless
    ``literal``)."""


class _Search:
    def __init__(self, model: SearchModel, config: SearchConfig):
        self.model = model
        self.config = config
        self.rng = np.random.default_rng(config.seed)
        self.transitions = 0
        self.progress = config.reward == "progress"

    def node(self, state, depth: int) -> Node:
        distances = np.asarray(self.model.distances(state), dtype=np.float64)
        visited = list(self.model.visited_nodes(state))
        d_value = float(distances[visited].min()) if visited else math.inf
        stop_probabilities = getattr(self.model, "stop_probabilities", None)
        p = None if stop_probabilities is None else stop_probabilities(state)
        p = None if p is None else np.asarray(p, dtype=np.float64)
        node = Node(state, depth, distances, d_value, p)
        if self.config.step_cost_per_m > 0 and hasattr(self.model, "positions"):
            node.positions = np.asarray(self.model.positions(state), dtype=np.float64)
        if (node.positions is not None or self.progress) and hasattr(self.model, "current"):
            node.current = int(self.model.current(state))
        return node

    def progress_from(self, node: Node, here: int | None, target: int) -> float:
        """The progress reward's term for walking from ``here`` to ``target`` of ``node``'s
        graph: the fall of ``F_d`` between them (0 with the paper's reward)."""
        if not self.progress or here is None:
            return 0.0
        return float(node.distances[here] - node.distances[target])

    def walk_cost(self, node: Node, start: int | None, action: int) -> float:
        """The step cost of walking from node ``start`` to ``action`` of ``node``'s graph."""
        if node.positions is None or start is None:
            return 0.0
        length = float(np.linalg.norm(node.positions[action] - node.positions[start]))
        return self.config.step_cost_per_m * length

    def stop_reward(self, node: Node, action: int) -> float:
        return stop_value(node, action, self.config)

    def pruned(self, node: Node, actions: list[int], visited) -> list[int]:
        """``actions`` without the losing stops (value < 0), unless nothing else is left: then
        the least bad stop alone. ``visited(a)`` says whether ``a`` is a stop. Literal: as is."""
        if self.config.literal:
            return actions
        keep = [a for a in actions if not visited(a) or self.stop_reward(node, a) >= 0]
        if keep or not actions:
            return keep
        return [max(actions, key=lambda a: (self.stop_reward(node, a), -a))]

    def allowed(self, node: Node) -> list[int]:
        actions = [int(a) for a in self.model.actions(node.state)]
        if node.depth >= self.config.horizon:
            actions = [a for a in actions if self.model.is_visited(node.state, a)]
        if node.depth == 0 and not self.config.literal:
            # The root's stops are valued directly (``search``), never simulated.
            return [a for a in actions if not self.model.is_visited(node.state, a)]
        return self.pruned(node, actions, lambda a: self.model.is_visited(node.state, a))

    def imagine(self, node: Node, action: int) -> Node:
        self.transitions += 1
        return self.node(self.model.transition(node.state, action), node.depth + 1)

    def sample(self, distances: np.ndarray, actions: list[int]) -> int:
        """An action drawn from the rollout policy, a softmax of ``-F_d / temperature``."""
        logits = -distances[actions] / self.config.rollout_temperature_m
        p = np.exp(logits - logits.max())
        return actions[int(self.rng.choice(len(actions), p=p / p.sum()))]

    def rollout(self, node: Node) -> float:
        """``V(leaf)`` by the softmax rollout policy (eq. 12-13); it ends at a stop or when the
        horizon is reached (without a stop reward then)."""
        if self.config.rollout == "fast":
            return self.fast_rollout(node)
        return self.imagined_rollout(node)

    def fast_rollout(self, node: Node) -> float:
        """A rollout on the leaf's own graph and ``F_d`` (nothing imagined): a chosen candidate
        becomes visited and lowers ``D`` to at most its ``F_d``; a visited one stops."""
        c = self.config
        distances = node.distances
        visited = {int(v) for v in self.model.visited_nodes(node.state)}
        actions = [int(a) for a in self.model.actions(node.state)]
        total, discount, d_value, here = 0.0, 1.0, node.d_value, node.current
        for _ in range(c.horizon - node.depth):
            options = self.pruned(node, actions, visited.__contains__)
            if not options:
                break
            action = self.sample(distances, options)
            cost = self.walk_cost(node, here, action)
            gain = self.progress_from(node, here, action)
            if action in visited:
                return total + discount * (self.stop_reward(node, action) + gain - cost)
            after = min(d_value, float(distances[action]))
            total += discount * ((gain if self.progress else d_value - after) - cost)
            discount *= c.gamma
            d_value, here = after, action
            visited.add(action)
        return total

    def imagined_rollout(self, node: Node) -> float:
        """A rollout whose every step is an imagined transition."""
        c = self.config
        total, discount, current = 0.0, 1.0, node
        while current.depth < c.horizon:
            actions = self.allowed(current)
            if not actions:
                return total
            action = self.sample(current.distances, actions)
            cost = self.walk_cost(current, current.current, action)
            gain = self.progress_from(current, current.current, action)
            if self.model.is_visited(current.state, action):
                return total + discount * (self.stop_reward(current, action) + gain - cost)
            after = self.imagine(current, action)
            total += discount * (self._move_reward(current, after) - cost)
            discount *= c.gamma
            current = after
        return total

    def select(self, node: Node) -> Edge | None:
        """The edge UCT picks at ``node`` (an untried one first), or None without actions."""
        actions = self.allowed(node)
        untried = [a for a in actions if a not in node.edges]
        if untried:
            action = min(untried, key=lambda a: (node.distances[a], a))
            edge = Edge(action, bool(self.model.is_visited(node.state, action)))
            node.edges[action] = edge
            return edge
        if not actions:
            return None
        log_n = math.log(max(node.visits, 1))
        c = self.config.exploration

        def uct(a: int) -> tuple[float, int]:
            e = node.edges[a]
            return (e.q + c * math.sqrt(log_n / e.visits), -a)

        return node.edges[max(actions, key=uct)]

    def simulate(self, root: Node) -> None:
        path: list[tuple[Node, Edge]] = []
        node = root
        while True:
            edge = self.select(node)
            if edge is None:  # nothing to do here: a dead end counts as its own rollout
                break
            path.append((node, edge))
            if edge.stop:
                if edge.child is None:
                    edge.reward = (
                        self.stop_reward(node, edge.action)
                        + self.progress_from(node, node.current, edge.action)
                        - self.walk_cost(node, node.current, edge.action)
                    )
                    edge.child = Node(None, node.depth, node.distances, node.d_value, terminal=True)
                    edge.child.visits = 0
                edge.child.visits += 1
                break
            if edge.child is None:
                child = self.imagine(node, edge.action)
                cost = self.walk_cost(node, node.current, edge.action)
                edge.reward = self._move_reward(node, child) - cost
                edge.child = child
                child.rollout_value = self.rollout(child)
                child.visits = 1
                child.value = child.rollout_value
                break
            node = edge.child
        self.backup(path)

    def _move_reward(self, node: Node, child: Node) -> float:
        """A move's reward before its walk cost: the fall of ``D`` (the paper's), or with the
        progress reward the fall of ``F_d`` where the agent stands (each in its own graph)."""
        if self.progress and node.current is not None and child.current is not None:
            return float(node.distances[node.current] - child.distances[child.current])
        return node.d_value - child.d_value

    def backup(self, path: list[tuple[Node, Edge]]) -> None:
        gamma = self.config.gamma
        for node, edge in reversed(path):
            child = edge.child
            edge.visits = child.visits
            edge.q = edge.reward + gamma * child.value
            node.visits = 1 + sum(e.visits for e in node.edges.values())
            weighted = sum(e.visits * e.q for e in node.edges.values())
            node.value = (node.rollout_value + weighted) / node.visits


def stop_value(node: Node, action: int, config: SearchConfig) -> float:
    """The reward of stopping at visited node ``action`` of ``node``'s graph: the expectation
    ``stop_reward * (2p - 1)`` under the model's stop probability ``p``, or ``+-stop_reward`` by
    the radius test on ``F_d`` when the model has no stop probabilities."""
    if node.stop_probabilities is not None:
        p = float(np.clip(node.stop_probabilities[action], 0.0, 1.0))
        return config.stop_reward * (2.0 * p - 1.0)
    within = node.distances[action] <= config.stop_radius_m
    return config.stop_reward if within else -config.stop_reward


def search(root_state: Any, model: SearchModel, config: SearchConfig) -> SearchResult:
    """Run ``config.iterations`` simulations from ``root_state``; return the best root action
    (see the module docstring). Raises ``ValueError`` when the root has no action."""
    run = _Search(model, config)
    root = run.node(root_state, 0)
    root.visits = 1
    actions = [int(a) for a in model.actions(root_state)]
    if not actions:
        raise ValueError("the root state has no action to choose")
    stops = [a for a in actions if model.is_visited(root_state, a)]
    stop_values = {
        a: run.stop_reward(root, a)
        + run.progress_from(root, root.current, a)
        - run.walk_cost(root, root.current, a)
        for a in stops
    }
    if config.horizon == 0:
        costs = {a: run.walk_cost(root, root.current, a) for a in actions}
        q = _greedy_scores(root, actions, stop_values, config, costs)
        options = actions
        if not config.literal and not config.root_stops:
            options = [a for a in actions if a not in stop_values] or actions
        best = max(options, key=lambda a: (q[a], -root.distances[a], -a))
        return SearchResult(best, q, {a: 0 for a in actions}, root, 0, stop_values)
    moves = [a for a in actions if a not in stop_values]
    prefetch = getattr(model, "prefetch", None)
    if prefetch is not None:
        expandable = actions if config.literal else moves
        first = sorted(expandable, key=lambda a: (root.distances[a], a))[: config.iterations]
        prefetch(root_state, [a for a in first if not model.is_visited(root_state, a)])
    if config.literal or moves:
        for _ in range(config.iterations):
            run.simulate(root)
    q = {a: e.q for a, e in root.edges.items()}
    visits = {a: e.visits for a, e in root.edges.items()}
    if config.literal:
        best = max(q, key=lambda a: (q[a], visits[a], -a))
        return SearchResult(best, q, visits, root, run.transitions, stop_values)
    racing = stop_values if config.root_stops or not q else {}
    score = _root_score(config, root.visits, q, visits)
    best = _robust_choice(q, visits, racing, score)
    return SearchResult(best, {**stop_values, **q}, visits, root, run.transitions, stop_values)


def _root_score(config: SearchConfig, root_visits: int, q: dict[int, float], visits):
    """The key the root move is chosen by (``SearchConfig.root_choice``); larger is better."""
    if config.root_choice == "q":
        return lambda a: (q[a], visits[a], -a)
    if config.root_choice == "lcb":
        log_n = math.log(max(root_visits, 1))

        def lower_bound(a: int) -> tuple[float, int, int]:
            n = max(visits[a], 1)
            return (q[a] - config.exploration * math.sqrt(log_n / n), visits[a], -a)

        return lower_bound
    return lambda a: (visits[a], q[a], -a)


def _greedy_scores(
    root: Node,
    actions: list[int],
    stop_values: dict[int, float],
    config: SearchConfig,
    costs: dict[int, float],
) -> dict[int, float]:
    """Horizon 0: literal ``-F_d`` for every action; otherwise a move's one-step reward less
    its walk cost, and a stop's value (its walk cost included)."""
    if config.literal:
        return {a: -float(root.distances[a]) for a in actions}
    d = root.d_value
    if config.reward == "progress" and root.current is not None:
        here = float(root.distances[root.current])
        gains = {a: here - float(root.distances[a]) for a in actions}
    else:
        gains = {a: d - min(d, float(root.distances[a])) for a in actions}
    return {a: stop_values[a] if a in stop_values else gains[a] - costs[a] for a in actions}


def _robust_choice(
    q: dict[int, float], visits: dict[int, int], stop_values: dict[int, float], score=None
) -> int:
    """The best move by ``score`` (default: the most visited; ties: higher Q, lower id), unless
    the best stop's value is at least that move's Q (or there is no move)."""
    best_stop = max(stop_values, key=lambda a: (stop_values[a], -a)) if stop_values else None
    if not q:
        assert best_stop is not None
        return best_stop
    move = max(q, key=score or (lambda a: (visits[a], q[a], -a)))
    if best_stop is not None and stop_values[best_stop] >= q[move]:
        return best_stop
    return move


def tree_summary(node: Node, path: tuple[int, ...] = ()) -> list[dict[str, Any]]:
    """Every tree node (depth first, actions in ascending order) as a plain dict: the action
    path from the root, visits, value, and its edges' action, stop flag, visits, Q and reward
    (rounded to 1e-9, for golden files)."""

    def r(x: float) -> float:
        return round(float(x), 9)

    rows = [
        {
            "path": list(path),
            "visits": node.visits,
            "value": r(node.value),
            "terminal": node.terminal,
            "edges": [
                {
                    "action": a,
                    "stop": e.stop,
                    "visits": e.visits,
                    "q": r(e.q),
                    "reward": r(e.reward),
                }
                for a, e in sorted(node.edges.items())
            ],
        }
    ]
    for a, e in sorted(node.edges.items()):
        if e.child is not None and not e.child.terminal:
            rows += tree_summary(e.child, path + (a,))
    return rows


__all__ = [
    "ROLLOUTS",
    "REWARDS",
    "ROOT_CHOICES",
    "Edge",
    "Node",
    "SearchConfig",
    "SearchModel",
    "SearchResult",
    "search",
    "stop_value",
    "tree_summary",
]
