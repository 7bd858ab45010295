"""The demo's pictures of one episode: the map with every agent's path and the panorama at
the start."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..evaluation.results_file import load_results
from ..geometry import quaternion_to_heading
from ..world.scene import load_scene
from .episode_map import save_episode_map
from .panorama import save_panorama_png


def episode_paths(runs: dict[str, Path], episode_id) -> dict[str, np.ndarray]:
    """Each run's planar trajectory ``[T, 2]`` (x, z metres) on the episode, by the run's name
    (``runs``: name -> results folder), in the order of ``runs``; runs without the episode are
    left out."""
    paths = {}
    for name, folder in runs.items():
        for row in load_results(folder):
            if str(row["episode_id"]) == str(episode_id):
                paths[name] = np.asarray(row["trajectory"], dtype=np.float64)[:, [0, 2]]
    return paths


def write_episode_pictures(folder: Path, episode, world, runs: dict[str, Path]) -> list[Path]:
    """Write ``episode_map.png`` (the reference path and every run's path on the episode, the
    first run's on top) and ``panorama.png`` (the views at the start, labelled by heading) into
    ``folder``; ``world`` is the ``WorldConfig`` the episode's scene is built with. Returns the
    two paths."""
    scene = load_scene(episode.scene_id, world)
    reference = np.asarray(episode.reference_path, dtype=np.float64)[:, [0, 2]]
    goal = episode.goal_position
    map_path = save_episode_map(
        scene,
        episode_paths(runs, episode.episode_id),
        reference,
        np.asarray(episode.start_position)[[0, 2]],
        None if goal is None else np.asarray(goal)[[0, 2]],
        None,
        folder / "episode_map.png",
    )
    panorama = scene.renderer.render(
        np.asarray(episode.start_position), quaternion_to_heading(episode.start_rotation)
    )
    return [map_path, save_panorama_png(panorama, folder / "panorama.png")]


__all__ = ["episode_paths", "write_episode_pictures"]
