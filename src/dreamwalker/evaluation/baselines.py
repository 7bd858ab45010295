"""Baseline agents for the evaluation runner (``protocols.Agent``).

- ``RandomAgent``: a blind random walk. R2R-CE's "random" baseline samples actions from the
  train split's action distribution (about 68 % forward, 15 % each turn, 2 % stop). Ours does not
  need a train split: at each episode it draws a stop step ``k`` uniformly from
  ``1..max_actions``, takes ``k - 1`` motion actions drawn uniformly from
  {MOVE_FORWARD, TURN_LEFT, TURN_RIGHT} and then calls STOP as its ``k``-th action.
- ``ForwardAgent``: MOVE_FORWARD ``num_forward`` times, then STOP (it avoids nothing; walls slide).
- ``OracleAgent``: privileged; follows the shortest path to the episode's goal with low-level
  actions chosen by a follower and stops when the follower says STOP.

Agents are deterministic given their seed and the episode: randomness comes from a generator
seeded per episode from ``(seed, episode_id)``, so a run split over worker processes equals a
serial one whatever order episodes arrive in.

``*_factory`` helpers return picklable ``make_agent`` callables (``functools.partial`` of
top-level functions) for ``evaluation.runner.run_evaluation``.
"""

from __future__ import annotations

import functools
import hashlib
from collections.abc import Callable, Mapping
from typing import Any, Protocol

import numpy as np

from ..actions import MAX_EPISODE_ACTIONS, Action
from ..data.schema import Episode
from ..protocols import Agent, NavigationEnv

MOTION_ACTIONS: tuple[int, ...] = (Action.MOVE_FORWARD, Action.TURN_LEFT, Action.TURN_RIGHT)


def episode_rng(seed: int, episode_id: int | str) -> np.random.Generator:
    """A generator that depends only on ``seed`` and ``str(episode_id)`` (so 7 and "7" agree).

    The id is hashed with SHA-256, never with Python's salted ``hash``, so it is the same in
    every process.
    """
    digest = hashlib.sha256(f"{int(seed)}:{episode_id}".encode()).digest()
    words = np.frombuffer(digest, dtype=np.uint32)
    return np.random.default_rng(np.random.SeedSequence(words.tolist()))


class RandomAgent:
    """Uniform random motion actions, STOP at a step drawn uniformly from ``1..max_actions``.

    Args:
        seed: base seed; the episode id is mixed in at every ``reset``.
        max_actions: the largest stop step (the episode's action budget, 500 in VLN-CE).
    """

    def __init__(self, seed: int = 0, max_actions: int = MAX_EPISODE_ACTIONS):
        if max_actions < 1:
            raise ValueError(f"max_actions must be >= 1, got {max_actions}")
        self.seed = int(seed)
        self.max_actions = int(max_actions)
        self._rng: np.random.Generator | None = None
        self._stop_at = 0
        self._taken = 0

    @property
    def stop_step(self) -> int:
        """The 1-based action index at which this episode's STOP comes."""
        return self._stop_at

    def reset(self, episode: Episode) -> None:
        self._rng = episode_rng(self.seed, episode.episode_id)
        self._stop_at = int(self._rng.integers(1, self.max_actions + 1))
        self._taken = 0

    def act(self, observations: Mapping[str, Any]) -> int:
        if self._rng is None:
            raise RuntimeError("call reset(episode) before act()")
        self._taken += 1
        if self._taken >= self._stop_at:
            return int(Action.STOP)
        return int(MOTION_ACTIONS[int(self._rng.integers(len(MOTION_ACTIONS)))])


class ForwardAgent:
    """MOVE_FORWARD ``num_forward`` times, then STOP.

    Args:
        num_forward: forward steps (0.25 m each) before stopping.
    """

    def __init__(self, num_forward: int = 40):
        if num_forward < 0:
            raise ValueError(f"num_forward must be >= 0, got {num_forward}")
        self.num_forward = int(num_forward)
        self._taken = 0

    def reset(self, episode: Episode) -> None:
        self._taken = 0

    def act(self, observations: Mapping[str, Any]) -> int:
        self._taken += 1
        return int(Action.MOVE_FORWARD if self._taken <= self.num_forward else Action.STOP)


class Follower(Protocol):
    """Picks the next low-level action toward a target, e.g.
    ``dreamwalker.world.follower.ShortestPathFollower``."""

    def next_action(self, position: np.ndarray, heading_rad: float, target: np.ndarray) -> int:
        """Next action id (0 STOP when the target is reached) from ``position`` ``[3]`` metres
        at ``heading_rad`` toward ``target`` ``[3]`` metres."""
        ...


class OracleAgent:
    """Privileged shortest-path agent: reads the environment's pose and the episode's goal.

    Args:
        env: the environment being driven (read for ``position`` and ``heading`` only).
        follower: any object with ``next_action(position, heading_rad, target) -> int``; the
            agent returns its action unchanged and so stops when it returns 0.
    """

    privileged = True
    """The runner hands privileged agents the whole episode, goal included."""

    def __init__(self, env: NavigationEnv, follower: Follower):
        self.env = env
        self.follower = follower
        self._goal: np.ndarray | None = None

    def reset(self, episode: Episode) -> None:
        if episode.goal_position is None:
            raise ValueError(
                f"episode {episode.episode_id} has no goal: the oracle cannot run on a test split"
            )
        self._goal = np.asarray(episode.goal_position, dtype=np.float64)

    def act(self, observations: Mapping[str, Any]) -> int:
        if self._goal is None:
            raise RuntimeError("call reset(episode) before act()")
        action = int(self.follower.next_action(self.env.position, self.env.heading, self._goal))
        if action not in tuple(int(a) for a in Action):
            raise ValueError(f"follower returned {action}, not an action id 0..3")
        return action


def _make_random(env: NavigationEnv, seed: int, max_actions: int) -> Agent:
    return RandomAgent(seed=seed, max_actions=max_actions)


def _make_forward(env: NavigationEnv, num_forward: int) -> Agent:
    return ForwardAgent(num_forward=num_forward)


def _make_oracle(
    env: NavigationEnv, follower_factory: Callable[[NavigationEnv], Follower]
) -> Agent:
    return OracleAgent(env, follower_factory(env))


def random_agent_factory(
    seed: int = 0, max_actions: int = MAX_EPISODE_ACTIONS
) -> Callable[[NavigationEnv], Agent]:
    """Picklable ``make_agent`` building a ``RandomAgent``."""
    return functools.partial(_make_random, seed=seed, max_actions=max_actions)


def forward_agent_factory(num_forward: int = 40) -> Callable[[NavigationEnv], Agent]:
    """Picklable ``make_agent`` building a ``ForwardAgent``."""
    return functools.partial(_make_forward, num_forward=num_forward)


def oracle_agent_factory(
    follower_factory: Callable[[NavigationEnv], Follower],
) -> Callable[[NavigationEnv], Agent]:
    """Picklable ``make_agent`` building an ``OracleAgent`` whose follower is
    ``follower_factory(env)`` (itself picklable: a top-level function or a partial)."""
    return functools.partial(_make_oracle, follower_factory=follower_factory)
