"""Helpers shared by the navigation, viewpoint and follower tests (not a test module).

The hand-made box scenes themselves live in ``dreamwalker.world.toy_scenes``.
"""

from __future__ import annotations

import math

import numpy as np

from dreamwalker.world.house import build_house
from dreamwalker.world.house_mesh import house_to_mesh
from dreamwalker.world.mesh import SceneMesh
from dreamwalker.world.navigation import Navigator


def procedural_houses(seeds: tuple[int, ...] = (0, 1)) -> list[tuple[SceneMesh, object]]:
    """``(mesh, layout)`` of procedural houses."""
    layouts = [build_house(seed) for seed in seeds]
    return [(house_to_mesh(layout), layout) for layout in layouts]


def segment_on_grid(nav: Navigator, a: np.ndarray, b: np.ndarray, step_m: float = 0.002) -> bool:
    """Independent check: every point of a -> b sampled every ``step_m`` is on a navigable cell."""
    n = max(2, int(math.ceil(np.linalg.norm(b[[0, 2]] - a[[0, 2]]) / step_m)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    pts = a[[0, 2]][None, :] * (1 - t) + b[[0, 2]][None, :] * t
    return bool(nav.grid.is_navigable_xz(pts).all())
