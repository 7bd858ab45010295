"""Agents by name, built in a form worker processes can pickle.

``agent_factory(name, agent_config, preset)`` returns a top-level callable ``env -> Agent``
that the runner sends to its workers, and ``make_eval_env`` the environment they run in (with
predicted or true semantics). Privileged agents (the oracle, perfect-distance, perfect
imagination, the true-distance probe) read the environment's scene or geodesics; all others see
only observations and the instruction.
"""

from __future__ import annotations

from dataclasses import replace
from functools import partial
from pathlib import Path

from ..agent_config import AgentConfig
from ..protocols import Agent
from ..world.env import EnvConfig, VLNCEEnv
from ..world.follower import ShortestPathFollower
from ..world.scene import WorldConfig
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


def build_imagination(
    variant: str,
    env: VLNCEEnv,
    predictor,
    preset: str,
    synthesizer: str | None = None,
    engine: str = "torch",
):
    """The named imagination variant (``learned``, ``copy_memory`` or the oracle ``perfect``);
    ``engine`` runs the learned synthesizer's networks (``onnx_engine.ENGINES``)."""
    from ..checkpoint_kinds import load, resolve
    from ..world_model.imagination import (
        CopyMemoryImagination,
        LearnedImagination,
        PerfectImagination,
    )

    view = env.world.render.view_size_px
    model = load("synthesizer", synthesizer, preset, fresh=True)  # changed in place
    if variant == "learned":
        from ..onnx_engine import accelerate_synthesizer

        weights = resolve("synthesizer", synthesizer, preset)
        return LearnedImagination(accelerate_synthesizer(model, weights, engine), predictor, view)
    if variant == "copy_memory":
        return CopyMemoryImagination(predictor, view, model.config.height_px)
    if variant == "perfect":
        render = SceneRenderer(env)
        return PerfectImagination(render, predictor, view, model.config.height_px, render.snap)
    raise ValueError(f"unknown imagination {variant!r}; choose learned, copy_memory or perfect")


def build_agent(
    name: str, env: VLNCEEnv, agent: AgentConfig | None = None, preset: str = "cpu"
) -> Agent:
    """Build the named agent for ``env`` from its whole setting ``agent`` (default: the
    ``AgentConfig`` defaults); checkpoints left ``None`` there are the shipped ones of
    ``preset``. Only privileged agents (oracle, perfect-distance, perfect imagination, the
    true-distance probe) are handed ``env``'s scene or geodesics."""
    agent = agent or AgentConfig()
    checkpoints = agent.checkpoints
    if name == "random":
        return RandomAgent(seed=agent.seed)
    if name == "forward":
        return ForwardAgent(num_forward=agent.forward_steps)
    if name == "oracle":
        return OracleAgent(env, SceneFollower(env))
    if name not in WAYPOINT_AGENTS:
        raise ValueError(f"unknown agent {name!r}; choose one of {', '.join(AGENT_NAMES)}")
    from ..checkpoint_kinds import load, resolve
    from ..onnx_engine import accelerate_waypoint_predictor

    predictor = load("waypoints", checkpoints.waypoints, preset, fresh=True)  # changed in place
    waypoint_weights = resolve("waypoints", checkpoints.waypoints, preset)
    predictor = accelerate_waypoint_predictor(predictor, waypoint_weights, agent.engine)
    if name == "perfect-distance":
        from ..planning.agents import PerfectDistanceAgent

        return PerfectDistanceAgent(env, predictor, agent.loop)
    from ..onnx_engine import accelerate_distance

    distance = load("distance", checkpoints.distance, preset, fresh=True)  # changed in place
    distance_weights = resolve("distance", checkpoints.distance, preset)
    distance = accelerate_distance(distance, distance_weights, agent.engine)
    if name == "greedy":
        from ..planning.agents import GreedyAgent

        return GreedyAgent(
            distance,
            predictor,
            agent.loop,
            stop_radius_m=agent.greedy.stop_radius_m,
            patience=agent.greedy.patience,
            stop_probability=agent.greedy.stop_probability,
        )
    from ..planning.dreamwalker_agent import DreamwalkerAgent

    probe = agent.true_distance_fraction > 0
    return DreamwalkerAgent(
        distance,
        predictor,
        build_imagination(
            agent.imagination, env, predictor, preset, checkpoints.synthesizer, agent.engine
        ),
        replace(agent.search, seed=agent.seed),
        agent.loop,
        true_distance_fraction=agent.true_distance_fraction,
        env=env if probe else None,  # the probe alone reads the simulator
        patience=agent.patience,
        stop_probability=agent.stop_probability,
        arrival_reuse_m=agent.arrival_reuse_m,
    )


def agent_factory(name: str, agent: AgentConfig | None = None, preset: str = "cpu"):
    """A picklable ``env -> Agent`` for the runner's workers."""
    if name not in AGENT_NAMES:
        raise ValueError(f"unknown agent {name!r}; choose one of {', '.join(AGENT_NAMES)}")
    return partial(build_agent, name, agent=agent or AgentConfig(), preset=preset)


def make_eval_env(
    world: WorldConfig,
    env_config: EnvConfig,
    scene_dir: str | Path | None,
    semantics: str = "predicted",
    segmenter: str | None = None,
    preset: str = "cpu",
):
    """The evaluation environment (picklable through ``functools.partial``): ``VLNCEEnv``, its
    observations' ``semantic`` predicted by the segmenter (``segmenter``, default the shipped
    one of ``preset``) unless ``semantics`` is ``ground-truth``."""
    env = VLNCEEnv(world, env_config, scene_dir)
    if semantics == "ground-truth":
        return env
    from ..perception.predicted_semantics import predicted_semantics_env

    return predicted_semantics_env(env, segmenter, preset)
