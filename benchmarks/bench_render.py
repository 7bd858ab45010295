"""Speed of 12-view RGB + depth + semantic panoramas.

Renders from the living-room centre of a procedural house and reports the median time per
panorama (after a warm-up) at 64 and 224 pixels, with all cores and with one thread, and the
ray throughput. Goals on the 2-core CPU machine: <= 15 ms at 64 px, <= 150 ms at 224 px.
Run as ``python benchmarks/bench_render.py [--quick]``.
"""

from __future__ import annotations

import json
import statistics
import sys
import time

import numpy as np

from dreamwalker.world.house import build_house
from dreamwalker.world.house_mesh import house_to_mesh
from dreamwalker.world.render import PanoramaRenderer, RenderConfig


def _time_renders(renderer: PanoramaRenderer, position: np.ndarray, runs: int) -> list[float]:
    """Seconds per ``render`` call over ``runs`` calls at varied headings, after one warm-up."""
    renderer.render(position, 0.0)
    times = []
    for i in range(runs):
        heading = 0.37 * i
        start = time.perf_counter()
        renderer.render(position, heading)
        times.append(time.perf_counter() - start)
    return times


def run(quick: bool = False) -> dict:
    """Time panoramas; keys name the view size, thread count and unit."""
    layout = build_house(1)
    mesh = house_to_mesh(layout)
    x, z = layout.rooms[0].center_xz
    position = np.array([x, 0.0, z])
    runs = 10 if quick else 30
    results: dict[str, object] = {"scene": "house/00001", "faces": mesh.num_faces}
    for size in (64, 224):
        for threads in (None, 1):
            renderer = PanoramaRenderer(mesh, RenderConfig(view_size_px=size, threads=threads))
            median = statistics.median(_time_renders(renderer, position, runs))
            renderer.close()
            key = f"{size}px_{renderer.threads}threads"
            results[f"panorama_{key}_ms"] = median * 1e3
            results[f"mrays_per_s_{key}"] = 12 * size * size / median / 1e6
    return results


if __name__ == "__main__":
    print(json.dumps(run(quick="--quick" in sys.argv), indent=2))
