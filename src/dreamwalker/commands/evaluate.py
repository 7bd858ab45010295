"""``dreamwalker eval``: run an agent over a benchmark split."""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path

import numpy as np

from ..config import Config, from_dict
from ..config import preset as get_preset
from ..data.io import read_episodes, read_ground_truth
from ..data.layout import episodes_file, ground_truth_file, scoring_episodes_file
from ..data.schema import Episode
from ..errors import UnknownEpisodeError
from ..evaluation import language_check
from ..evaluation.agents import DISTANCE_AGENTS, WAYPOINT_AGENTS, agent_factory
from ..evaluation.runner import EvalSummary, run_evaluation
from ..evaluation.tables import results_table_markdown
from ..paths import ensure_output_dir
from ..perception.waypoint_checkpoint import load_waypoint_predictor
from ..planning.distance_checkpoint import load_distance_function
from ..world.env import VLNCEEnv
from ..world.scene import WorldConfig, scene_file


def benchmark_config(data: Path, preset: str) -> Config:
    """The preset, with the house, navigation and viewpoint settings the benchmark in ``data``
    was generated with (from its ``benchmark.json``), so procedural scene ids rebuild the same
    houses. Rendering follows the preset."""
    config = get_preset(preset)
    manifest_path = Path(data) / "benchmark.json"
    if not manifest_path.is_file():
        return config
    stored = from_dict(WorldConfig, json.loads(manifest_path.read_text())["world"])
    world = replace(stored, render=config.world.render)
    return replace(config, world=world)


def split_episodes(data: Path, split: str) -> list[Episode]:
    """Episodes of a split for scoring: a held-out split is scored with its goals from the
    benchmark's scoring folder (``scoring/test/test_goals.json.gz``) when the folder has them.
    The runner hands agents only what they may see (``evaluation.episode_run``)."""
    scoring = scoring_episodes_file(data, split)
    path = scoring if scoring.is_file() else episodes_file(data, split)
    if not path.is_file():
        raise FileNotFoundError(f"no episodes for split {split!r}: {path} does not exist")
    return list(read_episodes(path).episodes)


def spread_episodes(episodes: list[Episode], count: int | None) -> list[Episode]:
    """``count`` episodes spread evenly over ``episodes`` (all of them when ``count`` is None or
    not smaller), in their order. Splits list a path's instructions together, so with fewer
    episodes than paths this takes one instruction of every few paths, from every house."""
    if count is None or count >= len(episodes):
        return list(episodes)
    if count <= 0:
        return []
    picks = np.unique(np.floor(np.arange(count) * len(episodes) / count).astype(int))
    return [episodes[i] for i in picks]


def split_ground_truth(data: Path, split: str) -> dict | None:
    """The split's ground truth (dense reference locations for nDTW), if the folder has it."""
    path = ground_truth_file(data, split)
    return read_ground_truth(path) if path.is_file() else None


def run_eval_summary(
    *,
    data: Path,
    split: str,
    agent: str,
    out: Path,
    workers: int,
    resume: bool,
    max_episodes: int | None,
    seed: int,
    scene_dir: Path | None,
    preset: str,
    waypoints: Path | None = None,
    distance: Path | None = None,
    swap_instructions: bool = False,
    synthesizer: Path | None = None,
    imagination: str = "learned",
    iterations: int | None = None,
    horizon: int | None = None,
    rollout: str | None = None,
    stop_radius_m: float | None = None,
    true_distance_fraction: float = 0.0,
    patience: int | None = None,
    spread: bool = False,
) -> EvalSummary:
    """Evaluate one agent on one split; returns the runner's summary. Waypoint agents use the
    predictor in ``waypoints`` and distance agents the ``F_d`` in ``distance`` (default: the
    shipped checkpoints of ``preset``). ``swap_instructions`` gives every episode another path's
    instruction (``evaluation.language_check``). Dreamwalker imagines with ``imagination``
    (``learned`` with the synthesizer in ``synthesizer``, ``copy_memory`` or the oracle
    ``perfect``) and searches with ``iterations``, ``horizon``, ``rollout`` and
    ``stop_radius_m`` (default: ``SearchConfig``'s); ``true_distance_fraction`` is the Fig. 3 probe and ``patience``
    Dreamwalker's optional greedy-style stop. ``max_episodes`` takes
    the first episodes, or with ``spread`` that many spread evenly over the split (one per
    path where it can, across all houses)."""
    config = benchmark_config(data, preset)
    episodes = split_episodes(data, split)
    episodes = spread_episodes(episodes, max_episodes) if spread else episodes[:max_episodes]
    if swap_instructions:
        episodes = language_check.swap_instructions(episodes)
    for scene_id in sorted({episode.scene_id for episode in episodes}):
        scene_file(scene_id, scene_dir)  # fail before any work if a scene is missing
    if agent in WAYPOINT_AGENTS:
        load_waypoint_predictor(waypoints, preset)  # a bad checkpoint fails here, in one line
    if agent in DISTANCE_AGENTS:
        load_distance_function(distance, preset)
    options: dict = {} if distance is None else {"distance": str(distance)}
    if agent == "dreamwalker":
        from ..world_model.synthesizer_checkpoint import load_synthesizer

        load_synthesizer(synthesizer, preset)  # a bad checkpoint fails here
        search = {
            "iterations": iterations,
            "horizon": horizon,
            "rollout": rollout,
            "stop_radius_m": stop_radius_m,
        }
        if true_distance_fraction:
            options["true_distance_fraction"] = float(true_distance_fraction)
        if patience is not None:
            options["patience"] = int(patience)
        options.update(
            imagination=imagination,
            search={k: v for k, v in search.items() if v is not None},
            **({} if synthesizer is None else {"synthesizer": str(synthesizer)}),
        )
    folder = ensure_output_dir(out)
    make_env = partial(VLNCEEnv, config.world, config.env, scene_dir)
    agent_kwargs = {
        "seed": seed,
        "preset": preset,
        **({} if waypoints is None else {"waypoints": str(waypoints)}),
        **options,
    }
    summary = run_evaluation(
        episodes,
        make_env,
        agent_factory(agent, **agent_kwargs),
        folder,
        agent_kwargs=agent_kwargs,
        benchmark={
            "data": str(data),
            "preset": preset,
            "scene_dir": None if scene_dir is None else str(scene_dir),
            "swap_instructions": swap_instructions,
            "episodes": "spread" if spread else "first",
            "max_episodes": max_episodes,
        },
        workers=workers,
        resume=resume,
        progress=True,
        split=split,
        agent=agent,
        ground_truth=split_ground_truth(data, split),
    )
    return summary


def run_eval(**kwargs) -> str:
    """Evaluate (arguments as ``run_eval_summary``) and return the summary as a markdown table."""
    summary = run_eval_summary(**kwargs)
    return results_table_markdown({kwargs["agent"]: summary.metrics})


@dataclass(frozen=True)
class RunSetup:
    """What ``dreamwalker eval`` recorded in a results folder, rebuilt: the benchmark folder,
    split, preset-and-benchmark ``config``, the agent's name and keyword arguments (for
    ``evaluation.agents.build_agent``), the split's episodes (scoring goals included) and the
    folder the scenes are under."""

    run_dir: Path
    data: Path
    split: str
    config: Config
    agent: str
    agent_kwargs: dict
    episodes: list[Episode]
    scene_dir: Path | None

    def episode(self, episode_id: str) -> Episode:
        """The episode with this id; ``UnknownEpisodeError`` (a ``KeyError``) naming the run and
        split when it is not there."""
        for episode in self.episodes:
            if str(episode.episode_id) == str(episode_id):
                return episode
        raise UnknownEpisodeError(
            f"{self.run_dir}: split {self.split!r} of {self.data} has no episode {episode_id!r}"
        )

    def make_env(self) -> VLNCEEnv:
        return VLNCEEnv(self.config.world, self.config.env, self.scene_dir)


def load_run(run_dir: Path) -> RunSetup:
    """Rebuild the setting of a ``dreamwalker eval`` results folder from its ``config.json``.
    Raises ``FileNotFoundError`` / ``ValueError`` naming the file and the field when the folder
    was not written by ``dreamwalker eval`` (or by a version that did not record it)."""
    path = Path(run_dir) / "config.json"
    if not path.is_file():
        raise FileNotFoundError(f"{run_dir} is not a results folder: {path} does not exist")
    try:
        recorded = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: not valid JSON ({error})") from None
    benchmark = recorded.get("benchmark") or {}
    if "data" not in benchmark:
        raise ValueError(
            f"{path}: field 'benchmark.data' is missing (the run predates it, or was not written "
            "by `dreamwalker eval`); rerun the evaluation"
        )
    for field_name in ("split", "agent", "agent_kwargs"):
        if field_name not in recorded:
            raise ValueError(f"{path}: field {field_name!r} is missing")
    data = Path(benchmark["data"])
    preset = str(benchmark.get("preset", "cpu"))
    scene_dir = benchmark.get("scene_dir")
    split = str(recorded["split"])
    episodes = split_episodes(data, split)
    if benchmark.get("swap_instructions"):
        episodes = language_check.swap_instructions(episodes)
    return RunSetup(
        run_dir=Path(run_dir),
        data=data,
        split=split,
        config=benchmark_config(data, preset),
        agent=str(recorded["agent"]),
        agent_kwargs=dict(recorded["agent_kwargs"]),
        episodes=episodes,
        scene_dir=None if scene_dir is None else Path(scene_dir),
    )
