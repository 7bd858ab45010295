"""Agents by name, built in a form worker processes can pickle.

``agent_factory(name, seed, **options)`` returns a top-level callable ``env -> Agent`` that the
runner sends to its workers. Privileged agents (the oracle) read the environment's scene; all
others see only observations and the instruction.
"""

from __future__ import annotations

from functools import partial

from ..protocols import Agent
from ..world.env import VLNCEEnv
from ..world.follower import ShortestPathFollower
from .baselines import ForwardAgent, OracleAgent, RandomAgent

AGENT_NAMES = ("random", "forward", "oracle", "perfect-distance", "greedy")
WAYPOINT_AGENTS = ("perfect-distance", "greedy")
"""Agents that need the waypoint predictor (``waypoints=`` a checkpoint path; default the
shipped one)."""
DISTANCE_AGENTS = ("greedy",)
"""Agents that need the distance function (``distance=`` a checkpoint path; default the shipped
one)."""


class SceneFollower:
    """A shortest-path follower for whatever scene the environment is in now.

    A follower is built for a scene's navigator on the first step in that scene.
    """

    def __init__(self, env: VLNCEEnv, goal_radius_m: float = 0.5):
        self.env = env
        self.goal_radius_m = goal_radius_m
        self._scene_id: str | None = None
        self._follower: ShortestPathFollower | None = None

    def next_action(self, position, heading_rad: float, target) -> int:
        scene = self.env.scene
        if scene.scene_id != self._scene_id:
            self._scene_id = scene.scene_id
            self._follower = ShortestPathFollower(scene.navigator, goal_radius_m=self.goal_radius_m)
        return int(self._follower.next_action(position, heading_rad, target))


def build_agent(
    name: str,
    env: VLNCEEnv,
    seed: int = 0,
    forward_steps: int = 40,
    waypoints: str | None = None,
    preset: str = "cpu",
    distance: str | None = None,
) -> Agent:
    """Build the named agent for ``env``; waypoint agents load the predictor in ``waypoints``
    and distance agents the ``F_d`` in ``distance`` (default: the shipped checkpoints of
    ``preset``)."""
    if name == "random":
        return RandomAgent(seed=seed)
    if name == "forward":
        return ForwardAgent(num_forward=forward_steps)
    if name == "oracle":
        return OracleAgent(env, SceneFollower(env))
    if name == "perfect-distance":
        from ..perception.waypoint_checkpoint import load_waypoint_predictor
        from ..planning.agents import PerfectDistanceAgent

        return PerfectDistanceAgent(env, load_waypoint_predictor(waypoints, preset))
    if name == "greedy":
        from ..perception.waypoint_checkpoint import load_waypoint_predictor
        from ..planning.agents import GreedyAgent
        from ..planning.distance_checkpoint import load_distance_function

        return GreedyAgent(
            load_distance_function(distance, preset), load_waypoint_predictor(waypoints, preset)
        )
    raise ValueError(f"unknown agent {name!r}; choose one of {', '.join(AGENT_NAMES)}")


def agent_factory(name: str, seed: int = 0, **options):
    """A picklable ``env -> Agent`` for the runner's workers."""
    if name not in AGENT_NAMES:
        raise ValueError(f"unknown agent {name!r}; choose one of {', '.join(AGENT_NAMES)}")
    return partial(build_agent, name, seed=seed, **options)
