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

AGENT_NAMES = ("random", "forward", "oracle", "perfect-distance", "greedy", "dreamwalker")
WAYPOINT_AGENTS = ("perfect-distance", "greedy", "dreamwalker")
"""Agents that need the waypoint predictor (``waypoints=`` a checkpoint path; default the
shipped one)."""
DISTANCE_AGENTS = ("greedy", "dreamwalker")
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


class SceneRenderer:
    """``render(position, heading)`` of whatever scene the environment is in now, for the
    perfect-imagination oracle; ``snap(position)`` puts a point on its navigable area."""

    def __init__(self, env: VLNCEEnv):
        self.env = env

    def __call__(self, position, heading_rad: float):
        return self.env.scene.renderer.render(position, heading_rad)

    def snap(self, position):
        from ..errors import OffNavigableError

        try:
            return self.env.scene.navigator.require_navigable(position, "waypoint", snap=True)
        except OffNavigableError:
            return position


def build_imagination(variant: str, env: VLNCEEnv, predictor, preset: str, synthesizer):
    """The named imagination variant (``learned``, ``copy_memory`` or the oracle ``perfect``)."""
    from ..world_model.imagination import (
        CopyMemoryImagination,
        LearnedImagination,
        PerfectImagination,
    )
    from ..world_model.synthesizer_checkpoint import load_synthesizer

    view = env.world.render.view_size_px
    model = load_synthesizer(synthesizer, preset)
    if variant == "learned":
        return LearnedImagination(model, predictor, view)
    if variant == "copy_memory":
        return CopyMemoryImagination(predictor, view, model.config.height_px)
    if variant == "perfect":
        render = SceneRenderer(env)
        return PerfectImagination(render, predictor, view, model.config.height_px, render.snap)
    raise ValueError(f"unknown imagination {variant!r}; choose learned, copy_memory or perfect")


def build_agent(
    name: str,
    env: VLNCEEnv,
    seed: int = 0,
    forward_steps: int = 40,
    waypoints: str | None = None,
    preset: str = "cpu",
    distance: str | None = None,
    synthesizer: str | None = None,
    imagination: str = "learned",
    search: dict | None = None,
    true_distance_fraction: float = 0.0,
    patience: int | None = None,
) -> Agent:
    """Build the named agent for ``env``; waypoint agents load the predictor in ``waypoints``
    and distance agents the ``F_d`` in ``distance``, Dreamwalker the scene synthesizer in
    ``synthesizer`` (default: the shipped checkpoints of ``preset``), with the ``imagination``
    variant and ``search`` overrides of ``SearchConfig`` fields; ``true_distance_fraction`` is
    the Fig. 3 probe (``F_d`` replaced by true distances with that probability; privileged);
    ``patience`` Dreamwalker's optional greedy-style stop (``DreamwalkerAgent``)."""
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
    if name == "dreamwalker":
        from ..perception.waypoint_checkpoint import load_waypoint_predictor
        from ..planning.distance_checkpoint import load_distance_function
        from ..planning.dreamwalker_agent import DreamwalkerAgent
        from ..planning.mcts import SearchConfig

        predictor = load_waypoint_predictor(waypoints, preset)
        return DreamwalkerAgent(
            load_distance_function(distance, preset),
            predictor,
            build_imagination(imagination, env, predictor, preset, synthesizer),
            SearchConfig(**{"seed": seed, **(search or {})}),
            true_distance_fraction=true_distance_fraction,
            env=env if true_distance_fraction > 0 else None,  # the probe alone reads it
            patience=patience,
        )
    raise ValueError(f"unknown agent {name!r}; choose one of {', '.join(AGENT_NAMES)}")


def agent_factory(name: str, seed: int = 0, **options):
    """A picklable ``env -> Agent`` for the runner's workers."""
    if name not in AGENT_NAMES:
        raise ValueError(f"unknown agent {name!r}; choose one of {', '.join(AGENT_NAMES)}")
    return partial(build_agent, name, seed=seed, **options)
