"""Training and evaluation panoramas for the waypoint predictor, rendered from generated houses.

For every house, at every viewpoint of its viewpoint graph, ``headings_per_node`` panoramas at
random headings, each labelled with ``waypoint_targets.waypoint_target`` for the node's graph
neighbours within 3 m. The agent does not stand exactly on viewpoints when it navigates (it
stands where its controller stopped), so ``off_graph_per_node`` more panoramas per node are
taken 0.3–1.0 m away from it, labelled with the viewpoints visible from there.

Everything is seeded by ``(data_seed, house_seed)``: the same seeds give the same arrays. Houses
render in spawned worker processes and are cached one ``.npz`` per house, so an interrupted run
picks up the houses it already has.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..execution import ExecutionConfig
from ..perception.waypoint_targets import true_neighbours, waypoint_target
from ..training_configs import WaypointDataConfig
from ..world.scene import WorldConfig, house_scene_id, load_scene
from .house_cache import cached_per_house, house_file


@dataclass(frozen=True)
class WaypointSamples:
    """Panoramas with their targets, stacked.

    rgb ``[N, 12, S, S, 3]`` uint8; depth ``[N, 12, S, S]`` float16 metres; target ``[N, 120, 12]``
    float16; position ``[N, 3]`` float64 metres and heading ``[N]`` float64 rad in the scene frame;
    house ``[N]`` int64 house seeds; node ``[N]`` int64 viewpoint index, -1 off the graph;
    neighbours: per sample the true neighbours ``[T, 2]`` planar metres (before the sector rule).
    """

    rgb: np.ndarray
    depth: np.ndarray
    target: np.ndarray
    position: np.ndarray
    heading: np.ndarray
    house: np.ndarray
    node: np.ndarray
    neighbours: tuple[np.ndarray, ...]

    def __len__(self) -> int:
        return int(self.rgb.shape[0])

    def select(self, index: Sequence[int] | np.ndarray) -> WaypointSamples:
        """The samples at ``index`` (in that order)."""
        index = np.asarray(index, dtype=np.int64)
        names = ("rgb", "depth", "target", "position", "heading", "house", "node")
        arrays = {name: getattr(self, name)[index] for name in names}
        return WaypointSamples(**arrays, neighbours=tuple(self.neighbours[i] for i in index))

    @staticmethod
    def concatenate(parts: Sequence[WaypointSamples]) -> WaypointSamples:
        def cat(name):
            return np.concatenate([getattr(p, name) for p in parts], axis=0)

        names = ("rgb", "depth", "target", "position", "heading", "house", "node")
        arrays = {name: cat(name) for name in names}
        return WaypointSamples(**arrays, neighbours=tuple(n for p in parts for n in p.neighbours))

    def to_npz_bytes(self) -> bytes:
        import io

        counts = np.array([len(n) for n in self.neighbours], dtype=np.int64)
        flat = (
            np.concatenate(self.neighbours, axis=0) if self.neighbours else np.zeros((0, 2))
        ).reshape(-1, 2)
        buffer = io.BytesIO()
        np.savez(
            buffer,
            rgb=self.rgb,
            depth=self.depth,
            target=self.target,
            position=self.position,
            heading=self.heading,
            house=self.house,
            node=self.node,
            neighbour_counts=counts,
            neighbours=flat,
        )
        return buffer.getvalue()

    @staticmethod
    def from_npz(path: Path) -> WaypointSamples:
        with np.load(path) as data:
            counts = data["neighbour_counts"]
            flat = data["neighbours"]
            splits = np.split(flat, np.cumsum(counts)[:-1]) if len(counts) else []
            return WaypointSamples(
                rgb=data["rgb"],
                depth=data["depth"],
                target=data["target"],
                position=data["position"],
                heading=data["heading"],
                house=data["house"],
                node=data["node"],
                neighbours=tuple(np.asarray(s, dtype=np.float64) for s in splits),
            )


def shrink_panorama(
    rgb: np.ndarray, depth: np.ndarray, size_px: int | None, max_depth_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Area-downsample a panorama (rgb ``[12,H,W,3]`` uint8, depth ``[12,H,W]`` metres) to
    ``size_px`` square views, if it is larger. Depth 0 (nothing within range) is read as
    ``max_depth_m`` before averaging, as the encoder reads it, so "no hit" never averages into a
    near wall. Returns the arrays unchanged when no shrinking is needed."""
    if size_px is None or rgb.shape[1] <= size_px:
        return rgb, depth
    import torch
    import torch.nn.functional as F

    x = torch.from_numpy(rgb).permute(0, 3, 1, 2).float()
    small_rgb = F.interpolate(x, size=(size_px, size_px), mode="area")
    d = torch.from_numpy(np.where(depth > 0, depth, max_depth_m).astype(np.float32))[:, None]
    small_depth = F.interpolate(d, size=(size_px, size_px), mode="area")[:, 0]
    rgb_out = small_rgb.round().clamp(0, 255).to(torch.uint8).permute(0, 2, 3, 1).numpy()
    return rgb_out, small_depth.numpy()


def _off_graph_position(navigator, node_position: np.ndarray, rng, config) -> np.ndarray | None:
    for _ in range(20):
        angle = rng.uniform(0.0, 2.0 * math.pi)
        radius = rng.uniform(config.off_graph_min_m, config.off_graph_max_m)
        p = node_position + np.array([math.cos(angle), 0.0, math.sin(angle)]) * radius
        if navigator.is_navigable(p) and navigator.line_of_sight(node_position, p):
            return p
    return None


def house_samples(
    house_seed: int,
    world: WorldConfig,
    config: WaypointDataConfig,
    headings_per_node: int | None = None,
    off_graph_per_node: int | None = None,
) -> WaypointSamples:
    """Every panorama of one house (the counts per node default to ``config``'s)."""
    headings_per_node = config.headings_per_node if headings_per_node is None else headings_per_node
    off_graph = config.off_graph_per_node if off_graph_per_node is None else off_graph_per_node
    scene = load_scene(house_scene_id(house_seed), world)
    graph = scene.viewpoint_graph
    navigator = scene.navigator
    rng = np.random.default_rng([config.data_seed, house_seed])
    poses: list[tuple[np.ndarray, float, int]] = []
    for node in range(graph.num_nodes):
        position = np.asarray(graph.positions[node], dtype=np.float64)
        for _ in range(headings_per_node):
            poses.append((position, float(rng.uniform(-math.pi, math.pi)), node))
        for _ in range(off_graph):
            p = _off_graph_position(navigator, position, rng, config)
            if p is not None:
                poses.append((p, float(rng.uniform(-math.pi, math.pi)), -1))
    rgb, depth, target, neighbours = [], [], [], []
    for position, heading, node in poses:
        panorama = scene.renderer.render(position, heading)
        near = true_neighbours(
            graph, navigator, position, None if node < 0 else node, config.targets
        )
        view_rgb, view_depth = shrink_panorama(
            panorama.rgb, panorama.depth, config.stored_size_px, world.render.max_depth_m
        )
        rgb.append(view_rgb)
        depth.append(view_depth.astype(np.float16))
        target.append(
            waypoint_target(navigator, position, heading, near, config.targets).astype(np.float16)
        )
        neighbours.append(np.asarray(near, dtype=np.float64).reshape(-1, 2))
    size = world.render.view_size_px
    if config.stored_size_px is not None:
        size = min(size, config.stored_size_px)
    return WaypointSamples(
        rgb=np.stack(rgb) if rgb else np.zeros((0, 12, size, size, 3), np.uint8),
        depth=np.stack(depth) if depth else np.zeros((0, 12, size, size), np.float16),
        target=np.stack(target) if target else np.zeros((0, 120, 12), np.float16),
        position=np.array([p for p, _, _ in poses], dtype=np.float64).reshape(-1, 3),
        heading=np.array([h for _, h, _ in poses], dtype=np.float64),
        house=np.full(len(poses), house_seed, dtype=np.int64),
        node=np.array([n for _, _, n in poses], dtype=np.int64),
        neighbours=tuple(neighbours),
    )


def _job(args) -> tuple[int, WaypointSamples]:
    seed, world, config, headings, off_graph = args
    return seed, house_samples(seed, world, config, headings, off_graph)


def build_samples(
    house_seeds: Sequence[int],
    world: WorldConfig,
    config: WaypointDataConfig,
    cache_dir: Path | None = None,
    workers: int = 1,
    headings_per_node: int | None = None,
    off_graph_per_node: int | None = None,
    on_house: Callable[[int, int], None] | None = None,
) -> WaypointSamples:
    """The samples of several houses, in ``house_seeds`` order.

    With ``cache_dir`` every finished house is saved as ``house_{seed}.npz`` there and loaded
    instead of rendered on the next call (the cache is keyed by the folder: use one folder per
    config). ``on_house(done, total)`` reports progress.
    """
    jobs = {
        seed: (seed, world, config, headings_per_node, off_graph_per_node) for seed in house_seeds
    }
    where = ExecutionConfig(workers=workers)
    samples = cached_per_house(
        jobs, _job, WaypointSamples.from_npz, house_file, cache_dir, where, on_house
    )
    return WaypointSamples.concatenate(samples)


__all__ = [
    "WaypointDataConfig",
    "WaypointSamples",
    "build_samples",
    "house_samples",
    "shrink_panorama",
]
