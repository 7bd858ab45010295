"""Speed of the task environment: steps per second with and without reading observations.

A random walk (70% forward, 15% each turn) in a procedural house of the ``cpu`` preset: once
without touching the images (what a controller walking to a waypoint costs), once reading the
panorama after every step (what a policy that looks at every step costs).
Run as ``python benchmarks/bench_env.py [--quick]``.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from dreamwalker.config import preset
from dreamwalker.data.schema import Episode, Goal, Instruction
from dreamwalker.geometry import heading_to_quaternion
from dreamwalker.world.env import EnvConfig, VLNCEEnv
from dreamwalker.world.scene import load_scene


def _episode(world, scene_id: str) -> Episode:
    positions = load_scene(scene_id, world).viewpoint_graph.positions
    return Episode(
        episode_id=0,
        trajectory_id=0,
        scene_id=scene_id,
        start_position=tuple(positions[0]),
        start_rotation=tuple(heading_to_quaternion(0.0)),
        instruction=Instruction("walk around", (2,) + (0,) * 199),
        goals=(Goal(tuple(positions[-1])),),
    )


def _steps_per_second(env: VLNCEEnv, episode: Episode, steps: int, look: bool) -> float:
    rng = np.random.default_rng(0)
    actions = rng.choice([1, 2, 3], size=steps, p=[0.7, 0.15, 0.15])
    env.reset(episode)
    started = time.perf_counter()
    for action in actions:
        observations = env.step(int(action)).observations
        if look:
            observations["rgb"]
    return steps / (time.perf_counter() - started)


def run(quick: bool = False) -> dict:
    config = preset("cpu")
    env = VLNCEEnv(config.world, EnvConfig(max_actions=10_000))
    episode = _episode(config.world, "house/00001")
    steps = 300 if quick else 2000
    _steps_per_second(env, episode, 50, look=True)  # warm-up
    return {
        "scene": episode.scene_id,
        "view_px": config.world.render.view_size_px,
        "steps_per_s_unobserved": _steps_per_second(env, episode, steps, look=False),
        "steps_per_s_observed": _steps_per_second(env, episode, steps // 10, look=True),
    }


if __name__ == "__main__":
    print(json.dumps(run(quick="--quick" in sys.argv), indent=2))
