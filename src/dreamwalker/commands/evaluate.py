"""``dreamwalker eval``: run an agent over a benchmark split."""

from __future__ import annotations

import json
from dataclasses import replace
from functools import partial
from pathlib import Path

from ..config import Config, from_dict
from ..config import preset as get_preset
from ..data.io import read_episodes, read_ground_truth
from ..data.schema import Episode
from ..evaluation import language_check
from ..evaluation.agents import DISTANCE_AGENTS, WAYPOINT_AGENTS, agent_factory
from ..evaluation.runner import run_evaluation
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
    """Episodes of a split for scoring: a test split is scored with its held-back goals
    (``test_goals.json.gz``) when the folder has them."""
    folder = Path(data) / split
    scoring = folder / f"{split}_goals.json.gz"
    path = scoring if scoring.is_file() else folder / f"{split}.json.gz"
    if not path.is_file():
        raise FileNotFoundError(f"no episodes for split {split!r}: {path} does not exist")
    return list(read_episodes(path).episodes)


def split_ground_truth(data: Path, split: str) -> dict | None:
    """The split's ground truth (dense reference locations for nDTW), if the folder has it."""
    path = Path(data) / split / f"{split}_gt.json.gz"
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
) -> str:
    """Evaluate one agent on one split; returns the runner's summary. Waypoint agents use the
    predictor in ``waypoints`` and distance agents the ``F_d`` in ``distance`` (default: the
    shipped checkpoints of ``preset``). ``swap_instructions`` gives every episode another path's
    instruction (``evaluation.language_check``). Dreamwalker imagines with ``imagination``
    (``learned`` with the synthesizer in ``synthesizer``, ``copy_memory`` or the oracle
    ``perfect``) and searches with ``iterations`` and ``horizon`` (default: ``SearchConfig``'s)."""
    config = benchmark_config(data, preset)
    episodes = split_episodes(data, split)[:max_episodes]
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
        search = {"iterations": iterations, "horizon": horizon}
        options.update(
            imagination=imagination,
            search={k: v for k, v in search.items() if v is not None},
            **({} if synthesizer is None else {"synthesizer": str(synthesizer)}),
        )
    folder = ensure_output_dir(out)
    make_env = partial(VLNCEEnv, config.world, config.env, scene_dir)
    summary = run_evaluation(
        episodes,
        make_env,
        agent_factory(
            agent,
            seed=seed,
            waypoints=None if waypoints is None else str(waypoints),
            preset=preset,
            **options,
        ),
        folder,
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
