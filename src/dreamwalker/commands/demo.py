"""``dreamwalker demo``: from nothing to a results table and pictures in a couple of minutes.

Builds a tiny benchmark (full-size ``cpu`` houses, but only a handful: the ``test`` preset's
counts), runs the oracle, perfect-distance (shipped waypoint predictor), forward and random
agents on the first val_unseen episodes, prints the table and writes a top-down map of one
episode with every agent's path and the panorama at its start.
"""

from __future__ import annotations

import time
from dataclasses import replace
from functools import partial
from pathlib import Path

import numpy as np
from rich.console import Console

from ..config import preset as get_preset
from ..data.generate import house_jobs, write_benchmark
from ..data.io import read_episodes, read_ground_truth
from ..evaluation.agents import agent_factory
from ..evaluation.runner import load_results, run_evaluation
from ..evaluation.tables import results_table_markdown
from ..geometry import quaternion_to_heading
from ..paths import ensure_output_dir
from ..world.env import VLNCEEnv
from ..world.render import save_panorama_png
from ..world.scene import load_scene
from ..world.topdown import save_png, topdown_map
from .progress import progress_bar

DEMO_AGENTS = ("oracle", "perfect-distance", "forward", "random")


def run_demo(*, out: Path, num_episodes: int, workers: int) -> str:
    console = Console()
    started = time.perf_counter()
    folder = ensure_output_dir(out)
    config = get_preset("cpu")
    world = config.world
    benchmark = replace(get_preset("test").benchmark, val_unseen_houses=2)
    data = folder / "benchmark"
    with progress_bar("building houses", len(house_jobs(benchmark))) as advance:
        write_benchmark(data, benchmark, world, workers=workers, on_house=advance)
    episodes = list(read_episodes(data / "val_unseen" / "val_unseen.json.gz").episodes)
    episodes = episodes[:num_episodes]
    truth = read_ground_truth(data / "val_unseen" / "val_unseen_gt.json.gz")
    rows = {}
    for agent in DEMO_AGENTS:
        summary = run_evaluation(
            episodes,
            partial(VLNCEEnv, world, config.env),
            agent_factory(agent, seed=0),
            folder / "runs" / agent,
            workers=workers,
            resume=False,
            progress=True,
            split="val_unseen",
            agent=agent,
            ground_truth=truth,
        )
        rows[agent] = summary.metrics
    table = results_table_markdown(rows)
    (folder / "results.md").write_text(table)
    _episode_pictures(folder, episodes[0], world)
    console.print(table, highlight=False)
    console.print(
        f"wrote {folder}/results.md, episode_map.png and panorama.png "
        f"in {time.perf_counter() - started:.0f} s"
    )
    return table


def _episode_pictures(folder: Path, episode, world) -> None:
    """A top-down map of ``episode`` with the reference and agents' paths, and its first view."""
    scene = load_scene(episode.scene_id, world)
    paths = {}
    for agent in DEMO_AGENTS:
        for row in load_results(folder / "runs" / agent):
            if row["episode_id"] == episode.episode_id:
                paths[agent] = np.asarray(row["trajectory"])[:, [0, 2]]
    reference = np.asarray(episode.reference_path)[:, [0, 2]]
    image = topdown_map(
        scene.layout, scene.navigator.grid, scene.mesh, path_xz=reference, extra_paths=paths
    )
    save_png(image, folder / "episode_map.png")
    panorama = scene.renderer.render(
        np.asarray(episode.start_position), quaternion_to_heading(episode.start_rotation)
    )
    save_panorama_png(panorama, folder / "panorama.png")
