"""A tiny real world for the evaluation tests: an open plane with VLN-CE's actions (not a test
module; used by test_runner and test_baselines).

``PlaneEnv`` satisfies ``protocols.NavigationEnv``: 0.25 m forward steps, 15 deg turns, the
500-action cap, Euclidean geodesic distance, observations carrying only pose and instruction.
``PlaneFollower`` is a greedy oracle follower on it and ``plane_episodes`` draws straight-line
episodes.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import numpy as np

from dreamwalker.actions import FORWARD_STEP_M, MAX_EPISODE_ACTIONS, TURN_ANGLE_RAD, Action
from dreamwalker.data.schema import Episode, Goal, Instruction
from dreamwalker.geometry import (
    heading_to_forward,
    heading_to_quaternion,
    quaternion_to_heading,
    relative_heading,
    wrap_angle,
)
from dreamwalker.protocols import NavigationEnv, StepResult


class PlaneEnv:
    """VLN-CE on an unbounded open floor (y = 0); geodesic distance is Euclidean.

    Args:
        step_delay_s: sleep per step, seconds, to make episodes last long enough to be killed.
        pid_dir: if set, the environment writes a file named after its process id there.
    """

    def __init__(self, step_delay_s: float = 0.0, pid_dir: str | None = None):
        self.step_delay_s = step_delay_s
        if pid_dir is not None:
            Path(pid_dir, f"{os.getpid()}.pid").write_text(str(os.getpid()))
        self._positions: list[np.ndarray] = [np.zeros(3)]
        self._heading = 0.0
        self._actions: list[int] = []
        self._over = True
        self._instruction: dict = {}

    def reset(self, episode: Episode) -> dict:
        self._positions = [np.asarray(episode.start_position, dtype=np.float64)]
        self._heading = quaternion_to_heading(episode.start_rotation)
        self._actions = []
        self._over = False
        self._instruction = {
            "text": episode.instruction.instruction_text,
            "tokens": np.asarray(episode.instruction.instruction_tokens, dtype=np.int64),
        }
        return self._observations()

    def step(self, action: int) -> StepResult:
        if self._over:
            raise RuntimeError("episode over")
        action = Action(int(action))
        position = self._positions[-1]
        if action == Action.MOVE_FORWARD:
            position = position + FORWARD_STEP_M * heading_to_forward(self._heading)
        elif action == Action.TURN_LEFT:
            self._heading = wrap_angle(self._heading + TURN_ANGLE_RAD)
        elif action == Action.TURN_RIGHT:
            self._heading = wrap_angle(self._heading - TURN_ANGLE_RAD)
        self._positions.append(position)
        self._actions.append(int(action))
        self._over = action == Action.STOP or len(self._actions) >= MAX_EPISODE_ACTIONS
        if self.step_delay_s:
            time.sleep(self.step_delay_s)
        return StepResult(self._observations(), self._over, {})

    @property
    def episode_over(self) -> bool:
        return self._over

    @property
    def position(self) -> np.ndarray:
        return self._positions[-1].copy()

    @property
    def heading(self) -> float:
        return float(self._heading)

    def trajectory(self) -> np.ndarray:
        return np.stack(self._positions)

    def geodesic_distance(self, a: np.ndarray, b: np.ndarray) -> float:
        return float(np.linalg.norm(np.asarray(a, np.float64) - np.asarray(b, np.float64)))

    def _observations(self) -> dict:
        pose = {"position": self.position, "heading": self.heading}
        return {"pose": pose, "instruction": self._instruction}


class PlaneFollower:
    """Greedy follower on the open plane: turn toward the target, walk, STOP inside the radius."""

    def __init__(self, goal_radius_m: float = 0.5):
        self.goal_radius_m = goal_radius_m

    def next_action(self, position: np.ndarray, heading_rad: float, target: np.ndarray) -> int:
        here = np.array([position[0], position[2]])
        there = np.array([target[0], target[2]])
        if np.linalg.norm(there - here) < self.goal_radius_m:
            return int(Action.STOP)
        error = wrap_angle(relative_heading(here, there) - heading_rad)
        if abs(error) <= TURN_ANGLE_RAD / 2 + 1e-9:
            return int(Action.MOVE_FORWARD)
        return int(Action.TURN_LEFT if error > 0 else Action.TURN_RIGHT)


def make_plane_follower(env: NavigationEnv) -> PlaneFollower:
    return PlaneFollower()


def plane_episodes(count: int, seed: int = 0) -> list[Episode]:
    """Episodes with a start in [-5, 5]^2, a random heading and a goal 4..10 m away; the
    reference path is the straight line, one point per 0.25 m."""
    rng = np.random.default_rng(seed)
    episodes = []
    for index in range(count):
        start = np.array([rng.uniform(-5, 5), 0.0, rng.uniform(-5, 5)])
        angle, distance = rng.uniform(-math.pi, math.pi), rng.uniform(4.0, 10.0)
        goal = start + distance * heading_to_forward(angle)
        points = int(distance / FORWARD_STEP_M) + 1
        line = [tuple(start + t * (goal - start)) for t in np.linspace(0.0, 1.0, points)]
        episodes.append(
            Episode(
                episode_id=100 + index,
                trajectory_id=index,
                scene_id="plane/0",
                start_position=tuple(start),
                start_rotation=tuple(heading_to_quaternion(rng.uniform(-math.pi, math.pi))),
                instruction=Instruction("walk to the goal", (5, 6, 7) + (0,) * 197),
                goals=(Goal(tuple(goal)),),
                reference_path=tuple(line),
                info={"geodesic_distance": float(distance)},
            )
        )
    return episodes
