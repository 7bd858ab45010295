"""Speed of 12-view RGB + depth + semantic panoramas.

``run(quick)`` renders a house from ``dreamwalker.world.house`` when that module is importable,
otherwise a closed box scene of three rooms with furniture built here, and reports the median
time per panorama (after a warm-up) at 64 and 224 pixels, with all cores and with one thread.
Run as ``python benchmarks/bench_render.py [--quick]``.
"""

from __future__ import annotations

import json
import statistics
import sys
import time

import numpy as np
import trimesh

from dreamwalker.world.mesh import SceneMesh
from dreamwalker.world.render import PanoramaRenderer, RenderConfig
from dreamwalker.world.semantics import Material, class_id


def _box(lo, hi, color, semantic: int, material: Material) -> tuple:
    """One axis-aligned box as (vertices, faces, semantic, colour, material) arrays."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    box = trimesh.creation.box(extents=hi - lo)
    box.apply_translation((lo + hi) / 2)
    f = len(box.faces)
    return (
        np.asarray(box.vertices),
        np.asarray(box.faces),
        np.full(f, semantic, np.int16),
        np.tile(np.asarray(color, np.uint8), (f, 1)),
        np.full(f, int(material), np.uint8),
    )


def _concat(parts: list[tuple], name: str) -> SceneMesh:
    """Join box parts into one ``SceneMesh``."""
    verts, faces, offset = [], [], 0
    for v, f, *_ in parts:
        verts.append(v)
        faces.append(f + offset)
        offset += len(v)
    return SceneMesh(
        vertices=np.concatenate(verts),
        faces=np.concatenate(faces).astype(np.int32),
        face_semantic=np.concatenate([p[2] for p in parts]),
        face_color=np.concatenate([p[3] for p in parts]),
        face_material=np.concatenate([p[4] for p in parts]),
        name=name,
    )


def box_scene() -> tuple[SceneMesh, np.ndarray]:
    """A closed 12 x 8 m flat (three rooms, furniture) and a standing position ``[3]``."""
    wall, floor, ceil = class_id("wall"), class_id("floor"), class_id("ceiling")
    t, h = 0.1, 2.6
    parts = [
        _box((0, -0.1, 0), (12, 0, 8), (150, 110, 70), floor, Material.WOOD),
        _box((0, h, 0), (12, h + 0.1, 8), (235, 235, 235), ceil, Material.PAINT),
        _box((0, 0, -t), (12, h, 0), (220, 210, 190), wall, Material.PAINT),
        _box((0, 0, 8), (12, h, 8 + t), (220, 210, 190), wall, Material.PAINT),
        _box((-t, 0, 0), (0, h, 8), (200, 215, 225), wall, Material.PAINT),
        _box((12, 0, 0), (12 + t, h, 8), (200, 215, 225), wall, Material.PAINT),
        # Interior walls with door gaps.
        _box((4, 0, 0), (4 + t, h, 3), (230, 200, 200), wall, Material.PAINT),
        _box((4, 0, 4), (4 + t, h, 8), (230, 200, 200), wall, Material.PAINT),
        _box((8, 0, 0), (8 + t, h, 5), (210, 230, 200), wall, Material.PAINT),
        _box((8, 0, 6), (8 + t, h, 8), (210, 230, 200), wall, Material.PAINT),
        _box((9, 0, 6.5), (11.5, 0.01, 7.8), (200, 60, 60), class_id("rug"), Material.STRIPES),
        _box((1, 0, 1), (2.5, 0.75, 2), (140, 90, 50), class_id("dining table"), Material.WOOD),
        _box((5, 0, 6.5), (7.5, 0.9, 7.9), (200, 200, 205), class_id("counter"), Material.TILE),
        _box((10.8, 0, 0.2), (11.8, 1.8, 1.0), (180, 180, 190), class_id("fridge"), Material.METAL),
        _box((1, 0, 6), (3, 0.5, 7.8), (80, 90, 160), class_id("bed"), Material.CARPET),
        _box((5, 0, 0.2), (7, 0.8, 1.0), (120, 60, 60), class_id("sofa"), Material.PLAIN),
    ]
    return _concat(parts, "bench/box"), np.array([6.0, 0.0, 4.0])


def _scene() -> tuple[SceneMesh, np.ndarray, str]:
    """The colleague's procedural house when importable, else ``box_scene``."""
    try:
        from dreamwalker.world.house_mesh import house_to_mesh  # type: ignore[import-not-found]

        from dreamwalker.world.house import build_house  # type: ignore[attr-defined]
    except ImportError:  # the procedural house is being written: use the box scene
        mesh, pos = box_scene()
        return mesh, pos, "box"
    layout = build_house(0)
    mesh = house_to_mesh(layout)
    x, z = layout.rooms[0].center_xz
    return mesh, np.array([x, 0.0, z]), "house/00000"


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
    """Time panoramas; returns ``{"scene", "faces", "results": [{size, threads, median_ms,
    min_ms, mrays_per_s, runs}]}``."""
    mesh, position, scene = _scene()
    runs = 10 if quick else 30
    results = []
    for size in (64, 224):
        for threads in (None, 1):
            renderer = PanoramaRenderer(mesh, RenderConfig(view_size_px=size, threads=threads))
            times = _time_renders(renderer, position, runs)
            renderer.close()
            median = statistics.median(times)
            results.append(
                {
                    "size": size,
                    "threads": renderer.threads,
                    "median_ms": round(median * 1e3, 2),
                    "min_ms": round(min(times) * 1e3, 2),
                    "mrays_per_s": round(12 * size * size / median / 1e6, 2),
                    "runs": runs,
                }
            )
    return {"scene": scene, "faces": mesh.num_faces, "results": results}


if __name__ == "__main__":
    print(json.dumps(run(quick="--quick" in sys.argv), indent=2))
