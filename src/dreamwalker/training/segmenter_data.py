"""Training and evaluation views for the semantic segmenter, rendered from generated houses.

At every viewpoint of a house's viewpoint graph, ``headings_per_node`` panoramas are rendered
at seeded random headings, and every ``view_stride``-th of their 12 views is kept with its
ground-truth semantics (the renderer's ``semantic`` channel: the training target, never an
agent's input). With the default stride 3 the kept views 0, 3, 6, 9 are 90 degrees apart, so
with the 90-degree field of view they tile the panorama without overlap.

Everything is seeded by ``(data_seed, house_seed)``: the same seeds give the same arrays. Houses
render through ``parallel.run_jobs`` (worker processes when ``workers > 1``) and are cached one
``.npz`` per house, so an interrupted run picks up the houses it already has.
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..execution import ExecutionConfig
from ..geometry import NUM_VIEWS
from ..training_configs import SegmenterDataConfig
from ..world.scene import WorldConfig, house_scene_id, load_scene
from .house_cache import cached_per_house, house_file


@dataclass(frozen=True)
class SegmenterViews:
    """Single views with their true semantics, stacked.

    rgb ``[N, H, W, 3]`` uint8; depth ``[N, H, W]`` float16 metres (0 = no hit); semantic
    ``[N, H, W]`` uint8 class ids; house ``[N]`` int64 house seeds.
    """

    rgb: np.ndarray
    depth: np.ndarray
    semantic: np.ndarray
    house: np.ndarray

    def __len__(self) -> int:
        return int(self.rgb.shape[0])

    def to_npz_bytes(self) -> bytes:
        buffer = io.BytesIO()
        np.savez(buffer, **{name: getattr(self, name) for name in _FIELDS})
        return buffer.getvalue()

    @staticmethod
    def from_npz(path: Path) -> SegmenterViews:
        with np.load(path, allow_pickle=False) as data:
            return SegmenterViews(**{name: data[name] for name in _FIELDS})

    @staticmethod
    def concatenate(parts: Sequence[SegmenterViews]) -> SegmenterViews:
        if not parts:
            raise ValueError("no views to concatenate")
        return SegmenterViews(
            **{name: np.concatenate([getattr(p, name) for p in parts]) for name in _FIELDS}
        )


_FIELDS = tuple(SegmenterViews.__dataclass_fields__)


def house_views(house_seed: int, world: WorldConfig, config: SegmenterDataConfig) -> SegmenterViews:
    """Every kept view of one house (see the module docstring)."""
    scene = load_scene(house_scene_id(house_seed), world)
    graph = scene.viewpoint_graph
    rng = np.random.default_rng([config.data_seed, house_seed, 13])
    keep = np.arange(0, NUM_VIEWS, config.view_stride)
    rgb, depth, semantic = [], [], []
    for node in range(graph.num_nodes):
        position = np.asarray(graph.positions[node], dtype=np.float64)
        for _ in range(config.headings_per_node):
            panorama = scene.renderer.render(position, float(rng.uniform(-math.pi, math.pi)))
            rgb.append(panorama.rgb[keep])
            depth.append(panorama.depth[keep].astype(np.float16))
            semantic.append(panorama.semantic[keep].astype(np.uint8))
    size = world.render.view_size_px
    return SegmenterViews(
        rgb=np.concatenate(rgb) if rgb else np.zeros((0, size, size, 3), np.uint8),
        depth=np.concatenate(depth) if depth else np.zeros((0, size, size), np.float16),
        semantic=np.concatenate(semantic) if semantic else np.zeros((0, size, size), np.uint8),
        house=np.full(len(rgb) * len(keep), house_seed, dtype=np.int64),
    )


def _job(args) -> tuple[int, SegmenterViews]:
    seed, world, config = args
    return seed, house_views(seed, world, config)


def build_views(
    house_seeds: Sequence[int],
    world: WorldConfig,
    config: SegmenterDataConfig,
    cache_dir: Path | None = None,
    workers: int = 1,
    on_house: Callable[[int, int], None] | None = None,
) -> SegmenterViews:
    """The views of several houses, in ``house_seeds`` order, cached per house as
    ``house_SEED.npz`` in ``cache_dir`` (one folder per config) when given; ``on_house(done,
    total)`` reports progress."""
    jobs = {seed: (seed, world, config) for seed in house_seeds}
    where = ExecutionConfig(workers=workers)
    views = cached_per_house(
        jobs, _job, SegmenterViews.from_npz, house_file, cache_dir, where, on_house
    )
    return SegmenterViews.concatenate(views)


__all__ = ["SegmenterDataConfig", "SegmenterViews", "build_views", "house_views"]
