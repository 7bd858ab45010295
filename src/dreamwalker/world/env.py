"""The VLN-CE task on a scene: reset to an episode, step with the four low-level actions.

``VLNCEEnv`` satisfies ``protocols.NavigationEnv``. Observations are a lazy mapping: the panorama
is ray cast the first time ``rgb``, ``depth`` or ``semantic`` is read, so a controller that walks
to a waypoint without looking costs no rendering. Measures (distance to goal, path length,
success, oracle success, steps) are updated after every action.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..actions import (
    FORWARD_STEP_M,
    MAX_EPISODE_ACTIONS,
    SUCCESS_DISTANCE_M,
    TURN_ANGLE_RAD,
    Action,
)
from ..geometry import quaternion_to_heading, wrap_angle
from .render import Panorama
from .scene import Scene, SceneCache, WorldConfig
from .task import StepResult, TaskEpisode

IMAGE_KEYS = ("rgb", "depth", "semantic")
OBSERVATION_KEYS = (*IMAGE_KEYS, "instruction", "pose")


@dataclass(frozen=True)
class EnvConfig:
    """Task rules (VLN-CE's values by default)."""

    max_actions: int = MAX_EPISODE_ACTIONS
    """An episode ends after this many low-level actions even without STOP."""
    success_distance_m: float = SUCCESS_DISTANCE_M
    """STOP closer than this (geodesic, strict) to the goal is a success."""
    forward_step_m: float = FORWARD_STEP_M
    """Length of MOVE_FORWARD."""
    turn_angle_rad: float = TURN_ANGLE_RAD
    """Angle of TURN_LEFT / TURN_RIGHT."""


class LazyObservations(Mapping):
    """The observation mapping (keys in ``OBSERVATION_KEYS``; shapes in ``protocols``).

    ``instruction`` and ``pose`` are always at hand; the images are rendered on first read, once.
    """

    def __init__(self, render: Callable[[], Panorama], instruction: dict, pose: dict):
        self._render = render
        self._panorama: Panorama | None = None
        self._plain = {"instruction": instruction, "pose": pose}

    @property
    def rendered(self) -> bool:
        return self._panorama is not None

    def panorama(self) -> Panorama:
        if self._panorama is None:
            self._panorama = self._render()
        return self._panorama

    def __getitem__(self, key: str) -> Any:
        if key in IMAGE_KEYS:
            return getattr(self.panorama(), key)
        return self._plain[key]

    def __iter__(self) -> Iterator[str]:
        return iter(OBSERVATION_KEYS)

    def __len__(self) -> int:
        return len(OBSERVATION_KEYS)


class VLNCEEnv:
    """The VLN-CE task over procedural houses or mesh files.

    Args:
        world: scene, rendering and navigation settings.
        config: task rules.
        scene_dir: folder that relative mesh scene ids are resolved against.
        scene_cache_size: scenes kept built (each holds its navigation grid and caches).
    """

    def __init__(
        self,
        world: WorldConfig | None = None,
        config: EnvConfig | None = None,
        scene_dir: str | Path | None = None,
        scene_cache_size: int = 2,
    ):
        self.world = world or WorldConfig()
        self.config = config or EnvConfig()
        self._scenes = SceneCache(self.world, scene_dir, scene_cache_size)
        self.scene: Scene | None = None
        self.episode: TaskEpisode | None = None
        self.renders = 0
        self._goal: np.ndarray | None = None
        self._positions: list[np.ndarray] = [np.zeros(3)]
        self._heading = 0.0
        self._actions: list[int] = []
        self._over = True
        self._stopped = False
        self._distance = math.nan
        self._min_distance = math.inf
        self._path_length = 0.0

    # --- protocol -------------------------------------------------------------------------
    def reset(self, episode: TaskEpisode) -> LazyObservations:
        scene = self._scenes.get(episode.scene_id)
        start = self._on_navigable(scene, episode, "start_position", episode.start_position)
        goal = episode.goal_position
        self._goal = None if goal is None else self._on_navigable(scene, episode, "goals", goal)
        self.scene, self.episode = scene, episode
        self._positions = [start]
        self._heading = quaternion_to_heading(episode.start_rotation)
        self._actions = []
        self._over = False
        self._stopped = False
        self._path_length = 0.0
        self._distance = self._min_distance = self._distance_to_goal()
        return self._observations()

    def step(self, action: int) -> StepResult:
        if self._over:
            raise RuntimeError("the episode is over: call reset() with the next episode")
        action = Action(int(action))
        position = self._positions[-1]
        if action == Action.STOP:
            self._stopped = True
        elif action == Action.MOVE_FORWARD:
            position, _ = self.scene.navigator.step_forward(
                position, self._heading, self.config.forward_step_m
            )
        elif action == Action.TURN_LEFT:
            self._heading = wrap_angle(self._heading + self.config.turn_angle_rad)
        else:
            self._heading = wrap_angle(self._heading - self.config.turn_angle_rad)
        position = np.asarray(position, dtype=np.float64)
        self._path_length += float(np.linalg.norm(position - self._positions[-1]))
        self._positions.append(position)
        self._actions.append(int(action))
        self._over = self._stopped or len(self._actions) >= self.config.max_actions
        if action == Action.MOVE_FORWARD:
            self._distance = self._distance_to_goal()
            self._min_distance = min(self._min_distance, self._distance)
        return StepResult(self._observations(), self._over, self.measures())

    @property
    def episode_over(self) -> bool:
        return self._over

    @property
    def position(self) -> np.ndarray:
        return self._positions[-1].copy()

    @property
    def heading(self) -> float:
        return float(self._heading)

    @property
    def actions(self) -> list[int]:
        return list(self._actions)

    @property
    def stopped(self) -> bool:
        """Whether the episode ended by the agent's STOP (not by the action limit)."""
        return self._stopped

    @property
    def goal(self) -> np.ndarray | None:
        """The goal in use (snapped onto the navigable area), or ``None`` on a test split."""
        return None if self._goal is None else self._goal.copy()

    def trajectory(self) -> np.ndarray:
        return np.stack(self._positions)

    def geodesic_distance(self, a: np.ndarray, b: np.ndarray) -> float:
        return float(self.scene.navigator.geodesic_distance(a, b, snap=True))

    # --- measures -------------------------------------------------------------------------
    def measures(self) -> dict[str, float]:
        """Live measures; goal-dependent ones are NaN on a split without goals."""
        distance = self._distance
        radius = self.config.success_distance_m
        return {
            "distance_to_goal": distance,
            "path_length": self._path_length,
            "steps": float(len(self._actions)),
            "success": float(self._stopped and distance < radius),
            "oracle_success": float(self._min_distance < radius),
        }

    def _distance_to_goal(self) -> float:
        if self._goal is None:
            return math.nan
        return self.geodesic_distance(self._positions[-1], self._goal)

    # --- helpers --------------------------------------------------------------------------
    def _on_navigable(self, scene: Scene, episode: TaskEpisode, field: str, point) -> np.ndarray:
        """``point`` on the navigable area, snapped there when it is a little off (Matterport
        annotations often are; ``NavigationConfig.snap_radius_m``); farther off is an error
        naming the episode and the field."""
        what = f"episode {episode.episode_id}, field '{field}':"
        return scene.navigator.require_navigable(point, what=what, snap=True)

    def _observations(self) -> LazyObservations:
        position = self._positions[-1].copy()
        heading = float(self._heading)
        instruction = self.episode.instruction
        renderer = self.scene.renderer

        def render() -> Panorama:
            self.renders += 1
            return renderer.render(position, heading)

        return LazyObservations(
            render,
            {
                "text": instruction.instruction_text,
                "tokens": np.asarray(instruction.instruction_tokens, dtype=np.int64),
            },
            {"position": position, "heading": heading},
        )
