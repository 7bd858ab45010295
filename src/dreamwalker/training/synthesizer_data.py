"""Training panoramas for the scene synthesizer, rendered from generated houses.

At every viewpoint of a house's viewpoint graph, ``headings_per_node`` panoramas at random
headings are rendered (12 views) and stored as equirectangular panoramas
(``world_model.projection``). Training examples are walks along the viewpoint graph's edges no
longer than ``max_pair_m`` (the waypoint predictor's reach):

- a **pair** is one step: the panorama at a node imagines a neighbour's;
- a **chain** of 2 to 6 steps imagines each node from the previous imagined panorama, and only
  its last step is trained (the earlier steps run without gradients), so the model learns to
  imagine from its own imaginations.

Everything is seeded by ``(data_seed, house_seed)``; houses render in worker processes and are
cached one ``.npz`` per house, so an interrupted run picks up the houses it already has.

The panoramas are held in a ``world_model.panorama_store.PanoramaStore`` (importable from here
too).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ..execution import ExecutionConfig
from ..training_configs import SynthesizerDataConfig
from ..world.scene import WorldConfig, house_scene_id, load_scene
from ..world_model.panorama_store import PanoramaStore
from ..world_model.projection import ViewEquirectMap
from .house_cache import cached_per_house, house_file


def house_panoramas(
    house_seed: int, world: WorldConfig, config: SynthesizerDataConfig, height_px: int
) -> PanoramaStore:
    """Every panorama of one house (``headings_per_node`` per viewpoint)."""
    scene = load_scene(house_scene_id(house_seed), world)
    graph = scene.viewpoint_graph
    mapping = ViewEquirectMap.build(world.render.view_size_px, height_px)
    rng = np.random.default_rng([config.data_seed, house_seed, 5])
    rgb, rng_m, sem, pos, head, node = [], [], [], [], [], []
    for i in range(graph.num_nodes):
        position = np.asarray(graph.positions[i], dtype=np.float64)
        for _ in range(config.headings_per_node):
            heading = float(rng.uniform(-math.pi, math.pi))
            panorama = scene.renderer.render(position, heading)
            e_rgb, e_range, e_sem = mapping.views_to_equirect(
                panorama.rgb, panorama.depth, panorama.semantic
            )
            rgb.append(e_rgb)
            rng_m.append(e_range.astype(np.float16))
            sem.append(e_sem.astype(np.uint8))
            pos.append(position)
            head.append(heading)
            node.append(i)
    lengths = np.asarray(graph.edge_lengths, dtype=np.float64)
    edges = np.asarray(graph.edges, dtype=np.int64).reshape(-1, 2)[lengths <= config.max_pair_m]
    w = 2 * height_px
    return PanoramaStore(
        rgb=np.stack(rgb) if rgb else np.zeros((0, height_px, w, 3), np.uint8),
        range_m=np.stack(rng_m) if rng_m else np.zeros((0, height_px, w), np.float16),
        semantic=np.stack(sem) if sem else np.zeros((0, height_px, w), np.uint8),
        position=np.array(pos, dtype=np.float64).reshape(-1, 3),
        heading=np.array(head, dtype=np.float64),
        node=np.array(node, dtype=np.int64),
        house=np.full(len(node), house_seed, dtype=np.int64),
        edges=edges,
        covered=mapping.covered.copy(),
    )


def _job(args) -> tuple[int, PanoramaStore]:
    seed, world, config, height_px = args
    return seed, house_panoramas(seed, world, config, height_px)


def build_panoramas(
    house_seeds: Sequence[int],
    world: WorldConfig,
    config: SynthesizerDataConfig,
    height_px: int,
    cache_dir: Path | None = None,
    workers: int = 1,
    on_house: Callable[[int, int], None] | None = None,
) -> PanoramaStore:
    """The panoramas of several houses, in ``house_seeds`` order, cached per house in
    ``cache_dir`` (one folder per config) when given; ``on_house(done, total)`` reports."""
    jobs = {seed: (seed, world, config, height_px) for seed in house_seeds}
    where = ExecutionConfig(workers=workers)
    stores = cached_per_house(
        jobs, _job, PanoramaStore.from_npz, house_file, cache_dir, where, on_house
    )
    return PanoramaStore.concatenate(stores)


class WalkSampler:
    """Pairs and chains of panorama rows along a store's edges.

    A walk is a list of panorama rows ``[r0, r1, ..., rL]`` whose viewpoints are joined by
    edges, without revisiting a viewpoint; ``r0`` is the real source.
    """

    def __init__(self, store: PanoramaStore):
        self.store = store
        rows: dict[int, list[int]] = {}
        for row, node in enumerate(store.node.tolist()):
            rows.setdefault(node, []).append(row)
        self.rows_of = {node: np.asarray(r) for node, r in rows.items()}
        self.adjacent: dict[int, list[int]] = {}
        for a, b in store.edges.tolist():
            if a in self.rows_of and b in self.rows_of:
                self.adjacent.setdefault(a, []).append(b)
                self.adjacent.setdefault(b, []).append(a)
        self.directed = np.array(
            [(a, b) for a, ns in sorted(self.adjacent.items()) for b in ns], dtype=np.int64
        ).reshape(-1, 2)

    def row(self, node: int, rng: np.random.Generator) -> int:
        rows = self.rows_of[node]
        return int(rows[rng.integers(len(rows))])

    def pairs(self, rng: np.random.Generator) -> np.ndarray:
        """Every directed edge once, in random order, with random rows: ``[E, 2]``."""
        order = rng.permutation(len(self.directed))
        return np.array(
            [[self.row(int(a), rng), self.row(int(b), rng)] for a, b in self.directed[order]],
            dtype=np.int64,
        ).reshape(-1, 2)

    def chain(self, steps: int, rng: np.random.Generator, tries: int = 20) -> list[int] | None:
        """A walk of ``steps`` steps from a random viewpoint, or None if none was found."""
        starts = sorted(self.adjacent)
        for _ in range(tries):
            node = int(starts[rng.integers(len(starts))])
            walk = [node]
            while len(walk) <= steps:
                options = [n for n in self.adjacent[walk[-1]] if n not in walk]
                if not options:
                    break
                walk.append(int(options[rng.integers(len(options))]))
            if len(walk) == steps + 1:
                return [self.row(n, rng) for n in walk]
        return None


__all__ = [
    "PanoramaStore",
    "SynthesizerDataConfig",
    "WalkSampler",
    "build_panoramas",
    "house_panoramas",
]
