"""Fidelity of imagination along the benchmark's paths (the paper's Fig. 5, without FID).

For every path of a split (one per ``trajectory_id``), the true panoramas are rendered at the
points of its reference path: at the start with the episode's start heading, then at each
point facing the direction of travel. From the real start panorama the synthesizer imagines
the next point, then the next from its own imagination, up to ``max_steps``; each imagined
panorama is scored against the true one (``training.synthesizer.fidelity_by_step``), beside the
bare reprojection of the start panorama and the copied start panorama.

FID (the paper's measure) needs Inception weights trained on ImageNet, which cannot be had
offline; we report PSNR and SSIM of RGB, the range error in metres and semantic mIoU instead.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from ..data.schema import Episode
from ..geometry import quaternion_to_heading
from ..world_model.imagination import facing
from ..world_model.panorama_store import PanoramaStore
from ..world_model.projection import ViewEquirectMap


def path_poses(episode: Episode, max_steps: int) -> list[tuple[np.ndarray, float]]:
    """``(floor position [3], heading rad)`` at the first ``max_steps + 1`` reference points."""
    if not episode.reference_path:
        raise ValueError(f"episode {episode.episode_id}: no reference_path to imagine along")
    points = [np.asarray(p, dtype=np.float64) for p in episode.reference_path[: max_steps + 1]]
    poses = [(points[0], quaternion_to_heading(episode.start_rotation))]
    for previous, point in zip(points, points[1:], strict=False):
        poses.append((point, facing(previous[[0, 2]], point[[0, 2]])))
    return poses


def render_paths(
    episodes: Sequence[Episode],
    scene_for: Callable[[str], object],
    height_px: int,
    max_steps: int,
) -> tuple[PanoramaStore, np.ndarray]:
    """Render every path's panoramas; returns the store and the walks ``[P, max_steps + 1]``
    (rows of the store, -1 past a path's end). One path per ``trajectory_id``, first episode
    first; ``scene_for(scene_id)`` gives the scene (``world.scene.Scene``)."""
    by_path: dict[int, Episode] = {}
    for episode in episodes:
        by_path.setdefault(episode.trajectory_id, episode)
    rgb, range_m, semantic, position, heading, node, house = [], [], [], [], [], [], []
    walks = np.full((len(by_path), max_steps + 1), -1, dtype=np.int64)
    mapping = None
    for p, episode in enumerate(by_path.values()):
        scene = scene_for(episode.scene_id)
        size = scene.renderer.config.view_size_px
        if mapping is None or mapping.view_size_px != size:
            mapping = ViewEquirectMap.build(size, height_px)
        for k, (where, toward) in enumerate(path_poses(episode, max_steps)):
            panorama = scene.renderer.render(where, toward)
            e_rgb, e_range, e_sem = mapping.views_to_equirect(
                panorama.rgb, panorama.depth, panorama.semantic
            )
            walks[p, k] = len(rgb)
            rgb.append(e_rgb)
            range_m.append(e_range.astype(np.float16))
            semantic.append(e_sem.astype(np.uint8))
            position.append(where)
            heading.append(toward if math.isfinite(toward) else 0.0)
            node.append(len(node))
            house.append(p)
    if mapping is None:
        raise ValueError("no paths to render")
    store = PanoramaStore(
        rgb=np.stack(rgb),
        range_m=np.stack(range_m),
        semantic=np.stack(semantic),
        position=np.array(position, dtype=np.float64),
        heading=np.array(heading, dtype=np.float64),
        node=np.array(node, dtype=np.int64),
        house=np.array(house, dtype=np.int64),
        edges=np.zeros((0, 2), dtype=np.int64),
        covered=mapping.covered.copy(),
    )
    return store, walks


__all__ = ["path_poses", "render_paths"]
