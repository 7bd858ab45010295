"""Dreamwalker: mental planning for continuous vision-language navigation.

The public surface, re-exported from the modules that define it::

    from dreamwalker import preset, VLNCEEnv, read_episodes, run_evaluation

Everything else is reachable through its module.
"""

import importlib
from typing import Any

# Each public name and the module it comes from. They are imported on first use (PEP 562), so
# that ``import dreamwalker.checkpoint_kinds`` (inference) does not pull in the
# whole package.
_EXPORTS = {
    "Config": "config",
    "preset": "config",
    "BenchmarkConfig": "data.generate",
    "write_benchmark": "data.generate",
    "read_episodes": "data.io",
    "read_ground_truth": "data.io",
    "write_episodes": "data.io",
    "write_ground_truth": "data.io",
    "Episode": "data.schema",
    "EpisodeSet": "data.schema",
    "GroundTruth": "data.schema",
    "agent_factory": "evaluation",
    "results_table_markdown": "evaluation",
    "run_evaluation": "evaluation",
    "EpisodeMetrics": "metrics",
    "compute_episode_metrics": "metrics",
    "Agent": "protocols",
    "NavigationEnv": "protocols",
    "EnvConfig": "world.env",
    "VLNCEEnv": "world.env",
    "VLNCEGymEnv": "world.gym_env",
    "HouseConfig": "world.house",
    "build_house": "world.house",
    "Scene": "world.scene",
    "WorldConfig": "world.scene",
    "load_scene": "world.scene",
}


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'dreamwalker' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))


__version__ = "0.1.0"

__all__ = [
    "Agent",
    "BenchmarkConfig",
    "Config",
    "EnvConfig",
    "Episode",
    "EpisodeMetrics",
    "EpisodeSet",
    "GroundTruth",
    "HouseConfig",
    "NavigationEnv",
    "Scene",
    "VLNCEEnv",
    "VLNCEGymEnv",
    "WorldConfig",
    "agent_factory",
    "build_house",
    "compute_episode_metrics",
    "load_scene",
    "preset",
    "read_episodes",
    "read_ground_truth",
    "results_table_markdown",
    "run_evaluation",
    "write_benchmark",
    "write_episodes",
    "write_ground_truth",
]
