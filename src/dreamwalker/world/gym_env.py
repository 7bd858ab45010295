"""A ``gymnasium.Env`` over ``VLNCEEnv``: Discrete(4) actions and a Dict observation space.

Gymnasium wants arrays, so every observation here is rendered (use ``VLNCEEnv`` directly for
lazy observations). Episodes are drawn from the list given, in order or at random by seed.
Reward: the decrease of geodesic distance to the goal at each step, plus ``stop_reward`` on a
successful STOP and minus it on a failed one (the shaping VLN-CE's RL baselines use, in spirit).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..geometry import NUM_VIEWS
from .env import EnvConfig, VLNCEEnv
from .scene import WorldConfig
from .semantics import NUM_SEMANTIC_CLASSES
from .task import INSTRUCTION_TOKENS_LENGTH, TaskEpisode


class VLNCEGymEnv(gym.Env):
    """Gymnasium view of the VLN-CE task.

    ``reset(seed=..., options={"episode_index": i})`` picks episode ``i``; without it the next
    episode in order (after a seeded shuffle when ``shuffle`` is set).
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        episodes: Sequence[TaskEpisode],
        world: WorldConfig | None = None,
        config: EnvConfig | None = None,
        *,
        shuffle: bool = False,
        stop_reward: float = 5.0,
        vocab_size: int = 1 << 16,
    ):
        if not episodes:
            raise ValueError("VLNCEGymEnv needs at least one episode")
        self.env = VLNCEEnv(world, config)
        self.episodes = list(episodes)
        self.shuffle = shuffle
        self.stop_reward = stop_reward
        size = self.env.world.render.view_size_px
        max_depth = self.env.world.render.max_depth_m
        self.action_space = spaces.Discrete(4)
        self.observation_space = spaces.Dict(
            {
                "rgb": spaces.Box(0, 255, (NUM_VIEWS, size, size, 3), np.uint8),
                "depth": spaces.Box(0.0, max_depth, (NUM_VIEWS, size, size), np.float32),
                "semantic": spaces.Box(
                    0, NUM_SEMANTIC_CLASSES - 1, (NUM_VIEWS, size, size), np.int16
                ),
                "instruction_tokens": spaces.Box(
                    0, vocab_size - 1, (INSTRUCTION_TOKENS_LENGTH,), np.int64
                ),
                "position": spaces.Box(-np.inf, np.inf, (3,), np.float64),
                "heading": spaces.Box(-math.pi, math.pi, (1,), np.float64),
            }
        )
        self._order = np.arange(len(self.episodes))
        self._cursor = 0
        self._last_distance = math.nan

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None and self.shuffle:
            self._order = self.np_random.permutation(len(self.episodes))
            self._cursor = 0
        if options and "episode_index" in options:
            index = int(options["episode_index"])
        else:
            index = int(self._order[self._cursor % len(self._order)])
            self._cursor += 1
        observations = self.env.reset(self.episodes[index])
        self._last_distance = self.env.measures()["distance_to_goal"]
        return self._arrays(observations), {"episode_id": self.episodes[index].episode_id}

    def step(self, action: int):
        result = self.env.step(int(action))
        distance = result.measures["distance_to_goal"]
        reward = 0.0 if math.isnan(distance) else self._last_distance - distance
        if int(action) == 0 and not math.isnan(distance):
            reward += self.stop_reward if result.measures["success"] else -self.stop_reward
        self._last_distance = distance
        terminated = self.env.stopped
        truncated = result.done and not terminated
        return (
            self._arrays(result.observations),
            float(reward),
            terminated,
            truncated,
            dict(result.measures),
        )

    def _arrays(self, observations) -> dict[str, Any]:
        tokens = np.zeros(INSTRUCTION_TOKENS_LENGTH, dtype=np.int64)
        given = observations["instruction"]["tokens"][:INSTRUCTION_TOKENS_LENGTH]
        tokens[: len(given)] = given
        pose = observations["pose"]
        return {
            "rgb": observations["rgb"],
            "depth": observations["depth"],
            "semantic": observations["semantic"],
            "instruction_tokens": tokens,
            "position": np.asarray(pose["position"], dtype=np.float64),
            "heading": np.array([pose["heading"]], dtype=np.float64),
        }
