"""What privileged agents are handed of the simulator, and the imagination variants.

``SceneFollower`` (the oracle's shortest-path follower) and ``SceneRenderer`` (the perfect
imagination's renderer) read whatever scene the environment is in now; non-privileged agents
are never given either (``agent_registry`` says which agents are privileged).
"""

from __future__ import annotations

from ..agent_config import AgentConfig
from ..world.env import VLNCEEnv
from ..world.follower import ShortestPathFollower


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


def build_imagination(setting: AgentConfig, env: VLNCEEnv, predictor, preset: str):
    """The imagination variant ``setting.imagination`` names (``learned``, ``copy_memory`` or
    the oracle ``perfect``), with the synthesizer of ``setting.checkpoints`` (default: the
    shipped one of ``preset``); ``setting.engine`` runs the learned synthesizer's networks
    (``onnx_engine.ENGINES``)."""
    from ..checkpoint_kinds import load, resolve
    from ..world_model.imagination import (
        CopyMemoryImagination,
        LearnedImagination,
        PerfectImagination,
    )

    variant, synthesizer = setting.imagination, setting.checkpoints.synthesizer
    view = env.world.render.view_size_px
    model = load("synthesizer", synthesizer, preset, fresh=True)  # the engine swaps its parts
    if variant == "learned":
        from ..onnx_engine import accelerate_synthesizer

        weights = resolve("synthesizer", synthesizer, preset)
        return LearnedImagination(
            accelerate_synthesizer(model, weights, setting.engine), predictor, view
        )
    if variant == "copy_memory":
        return CopyMemoryImagination(predictor, view, model.config.height_px)
    if variant == "perfect":
        render = SceneRenderer(env)
        return PerfectImagination(render, predictor, view, model.config.height_px, render.snap)
    raise ValueError(f"unknown imagination {variant!r}; choose learned, copy_memory or perfect")
