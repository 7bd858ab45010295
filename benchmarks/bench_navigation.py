"""Speed of the navigation layer: grid build, geodesic fields, motion, viewpoint graph, follower.

``run(quick)`` uses a procedural house (``world.house`` + ``world.house_mesh``) when importable,
otherwise a closed 20 x 20 m scene of 5 x 5 rooms with doorways and tables
(``world.toy_scenes.grid_house_mesh``, whose grid build is timed either way), and reports
medians in seconds (or calls per second). Run as ``python benchmarks/bench_navigation.py
[--quick]``.
"""

from __future__ import annotations

import json
import math
import statistics
import sys
import time
from collections.abc import Callable

import numpy as np

from dreamwalker.world.follower import follow_path
from dreamwalker.world.house import build_house
from dreamwalker.world.house_mesh import house_to_mesh
from dreamwalker.world.mesh import SceneMesh
from dreamwalker.world.navigation import NavigationConfig, Navigator
from dreamwalker.world.toy_scenes import grid_house_mesh
from dreamwalker.world.viewpoints import build_viewpoint_graph


def scene() -> tuple[SceneMesh, object, str]:
    """``(mesh, layout, description)`` of procedural house 0."""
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
    box = grid_house_mesh()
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
