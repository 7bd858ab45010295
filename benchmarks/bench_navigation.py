"""Speed of the navigation layer: grid build, geodesic fields, motion, viewpoint graph, follower.

``run(quick)`` uses a procedural house (``world.house`` + ``world.house_mesh``) when importable,
otherwise a closed 20 x 20 m scene of 5 x 5 rooms with doorways and tables built here, and
reports medians in seconds (or calls per second). Run as
``python benchmarks/bench_navigation.py [--quick]``.
"""

from __future__ import annotations

import json
import math
import statistics
import sys
import time
from collections.abc import Callable

import numpy as np
import trimesh

from dreamwalker.world.follower import follow_path
from dreamwalker.world.mesh import SceneMesh
from dreamwalker.world.navigation import NavigationConfig, Navigator
from dreamwalker.world.viewpoints import build_viewpoint_graph

_H, _T = 2.5, 0.1


def _boxes_mesh(boxes: list[tuple[tuple, tuple]], name: str) -> SceneMesh:
    """A ``SceneMesh`` of axis-aligned boxes ``(lo, hi)`` in metres."""
    vertices, faces, count = [], [], 0
    for lo, hi in boxes:
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        box = trimesh.creation.box(extents=hi - lo)
        box.apply_translation(0.5 * (lo + hi))
        vertices.append(box.vertices)
        faces.append(box.faces + count)
        count += len(box.vertices)
    f = np.vstack(faces).astype(np.int32)
    return SceneMesh(
        np.vstack(vertices),
        f,
        np.zeros(len(f), np.int16),
        np.full((len(f), 3), 128, np.uint8),
        np.zeros(len(f), np.uint8),
        name,
    )


def grid_house(rooms: int = 5, size: float = 4.0) -> SceneMesh:
    """A closed ``rooms x rooms`` grid of ``size`` m rooms joined by 0.9 m doorways, a table with
    legs in every other room (20 x 20 m by default)."""
    t, extent = _T / 2, rooms * size
    boxes = [((0, -0.1, 0), (extent, 0, extent)), ((0, _H, 0), (extent, _H + 0.1, extent))]
    boxes += [((-t, 0, 0), (t, _H, extent)), ((extent - t, 0, 0), (extent + t, _H, extent))]
    boxes += [((0, 0, -t), (extent, _H, t)), ((0, 0, extent - t), (extent, _H, extent + t))]
    for k in range(1, rooms):
        c = k * size
        for r in range(rooms):
            a, b = r * size, (r + 1) * size
            m = 0.5 * (a + b)
            boxes += [
                ((c - t, 0, a), (c + t, _H, m - 0.45)),
                ((c - t, 0, m + 0.45), (c + t, _H, b)),
            ]
            boxes += [
                ((a, 0, c - t), (m - 0.45, _H, c + t)),
                ((m + 0.45, 0, c - t), (b, _H, c + t)),
            ]
    for r in range(rooms):
        for q in range(rooms):
            if (r + q) % 2 == 0:
                x, z = r * size + 1.0, q * size + 1.0
                boxes.append(((x, 0.70, z), (x + 1.2, 0.74, z + 0.8)))
                boxes += [
                    ((lx, 0, lz), (lx + 0.04, 0.70, lz + 0.04))
                    for lx in (x, x + 1.16)
                    for lz in (z, z + 0.76)
                ]
    return _boxes_mesh(boxes, "grid_house")


def scene() -> tuple[SceneMesh, object | None, str]:
    """``(mesh, layout or None, description)``: a procedural house if available."""
    try:
        from dreamwalker.world.house import build_house
        from dreamwalker.world.house_mesh import house_to_mesh
    except ImportError:
        return grid_house(), None, "box scene: 5 x 5 rooms, 20 x 20 m"
    layout = build_house(0)
    x0, z0, x1, z1 = layout.bounds_xz
    return house_to_mesh(layout), layout, f"house/00000: {x1 - x0:.1f} x {z1 - z0:.1f} m"


def _median_time(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def run(quick: bool = False) -> dict:
    """Time the navigation layer; returns a dict of results (seconds unless named per second)."""
    repeats = 2 if quick else 5
    mesh, layout, description = scene()
    config = NavigationConfig()
    results: dict[str, object] = {"scene": description, "faces": mesh.num_faces}
    build = _median_time(lambda: Navigator(mesh, config), repeats)
    nav = Navigator(mesh, config)
    results["grid_build_s"] = build
    box = grid_house()
    results["grid_build_20x20m_box_s"] = _median_time(lambda: Navigator(box, config), repeats)
    results["grid_shape"] = list(nav.grid.shape)
    results["navigable_area_m2"] = round(nav.navigable_area_m2, 2)
    rng = np.random.default_rng(0)
    goals = [nav.sample_navigable(rng) for _ in range(repeats)]
    cold = []
    for goal in goals:
        fresh = Navigator(None, config, grid=nav.grid)
        t0 = time.perf_counter()
        fresh.geodesic_field(goal)
        cold.append(time.perf_counter() - t0)
    results["geodesic_field_cold_s"] = statistics.median(cold)
    starts = [nav.sample_navigable(rng) for _ in range(200)]
    nav.geodesic_field(goals[0])
    t0 = time.perf_counter()
    for s in starts:
        nav.geodesic_distance(s, goals[0])
    results["geodesic_distance_cached_s"] = (time.perf_counter() - t0) / len(starts)
    t0 = time.perf_counter()
    for s in starts[:50]:
        nav.shortest_path(s, goals[0])
    results["shortest_path_cached_s"] = (time.perf_counter() - t0) / 50
    steps = 2000 if quick else 20000
    headings = rng.uniform(-math.pi, math.pi, steps)
    position, collisions = nav.sample_navigable(rng), 0
    t0 = time.perf_counter()
    for h in headings:
        position, collided = nav.step_forward(position, h)
        collisions += collided
    results["step_forward_per_s"] = steps / (time.perf_counter() - t0)
    results["step_forward_collision_rate"] = collisions / steps
    results["viewpoint_graph_s"] = _median_time(
        lambda: build_viewpoint_graph(nav, layout, seed=0), repeats
    )
    graph = build_viewpoint_graph(nav, layout, seed=0)
    results["viewpoints"] = graph.num_nodes
    results["viewpoint_edges"] = graph.num_edges
    episodes = 5 if quick else 20
    actions, t0 = 0, time.perf_counter()
    for _ in range(episodes):
        a, b = nav.sample_navigable(rng), nav.sample_navigable(rng)
        actions += len(follow_path(nav, a, float(rng.uniform(-3, 3)), [b]).actions)
    elapsed = time.perf_counter() - t0
    results["follow_path_actions_per_s"] = actions / elapsed
    return results


if __name__ == "__main__":
    print(json.dumps(run(quick="--quick" in sys.argv), indent=2))
