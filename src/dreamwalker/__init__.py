"""Dreamwalker: mental planning for continuous vision-language navigation.

The public surface, re-exported from the modules that define it::

    from dreamwalker import preset, VLNCEEnv, read_episodes, run_evaluation

Everything else is reachable through its module.
"""

from .config import Config, preset
from .data.generate import BenchmarkConfig, write_benchmark
from .data.io import read_episodes, read_ground_truth, write_episodes, write_ground_truth
from .data.schema import Episode, EpisodeSet, GroundTruth
from .evaluation import agent_factory, results_table_markdown, run_evaluation
from .metrics import EpisodeMetrics, compute_episode_metrics
from .protocols import Agent, NavigationEnv
from .world.env import EnvConfig, VLNCEEnv
from .world.gym_env import VLNCEGymEnv
from .world.house import HouseConfig, build_house
from .world.scene import Scene, WorldConfig, load_scene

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
