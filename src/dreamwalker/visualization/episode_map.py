"""The top-down map of one episode with every agent's path visible.

Agents often walk the same corridors, so their paths would lie on top of each other. Here each
path is shifted sideways by its own small offset, like lines on a metro map: the reference
path keeps the middle and the agents take the slots beside it, alternately right and left of
it (the first agent nearest). A segment's sideways direction does not depend on which way it
is walked, so two agents on the same corridor in opposite directions still keep their own
slots. The first agent is drawn on top. Start and goal are marked and keyed, and the key band
holds a scale bar (``world.topdown``).

Coordinates are planar ``(x, z)`` metres.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..world.topdown import map_frame, save_png, topdown_map

MITER_LIMIT = 2.0
"""Longest miter, in offsets: sharper corners are cut (two points instead of one)."""


def _canonical_normal(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The unit normal ``[2]`` of segment ``a -> b`` that is the same for ``b -> a``."""
    d = b - a
    if d[0] < 0 or (d[0] == 0 and d[1] < 0):
        d = -d
    return np.array([-d[1], d[0]]) / np.linalg.norm(d)


def _distinct(xz: np.ndarray, tolerance_m: float = 1e-6) -> np.ndarray:
    """``xz [N, 2]`` without consecutive repeats (an agent turning in place)."""
    keep = [0] + [i for i in range(1, len(xz)) if np.linalg.norm(xz[i] - xz[i - 1]) > tolerance_m]
    return xz[keep]


def offset_polyline(xz: np.ndarray, offset_m: float) -> np.ndarray:
    """The polyline ``xz [N, 2]`` metres shifted sideways by ``offset_m`` metres (signed, along
    each segment's direction-independent normal); returns ``[M, 2]``.

    Corners are mitred, or cut with two points where the turn is sharper than the miter limit
    or the normal flips; a path with fewer than two distinct points is returned unchanged.
    """
    pts = _distinct(np.asarray(xz, dtype=np.float64).reshape(-1, 2))
    if len(pts) < 2 or offset_m == 0:
        return pts
    normals = [_canonical_normal(pts[i], pts[i + 1]) for i in range(len(pts) - 1)]
    out = [pts[0] + offset_m * normals[0]]
    for i in range(1, len(pts) - 1):
        n1, n2 = normals[i - 1], normals[i]
        cos = float(n1 @ n2)
        if cos > 2.0 / MITER_LIMIT**2 - 1.0:  # the miter is at most MITER_LIMIT offsets long
            out.append(pts[i] + offset_m * (n1 + n2) / (1.0 + cos))
        else:
            out.extend([pts[i] + offset_m * n1, pts[i] + offset_m * n2])
    out.append(pts[-1] + offset_m * normals[-1])
    return np.array(out)


def path_slots(count: int) -> list[int]:
    """The sideways slot of each of ``count`` agent paths: 1, -1, 2, -2, … (slot 0 is the
    reference path's)."""
    return [(i // 2 + 1) * (1 if i % 2 == 0 else -1) for i in range(count)]


def episode_map(
    scene,
    paths: dict[str, np.ndarray],
    reference_xz: np.ndarray | None,
    start_xz: np.ndarray,
    goal_xz: np.ndarray | None,
    decision_points: dict[str, np.ndarray] | None = None,
    px_per_m: float = 40.0,
) -> np.ndarray:
    """The episode's map ``[H, W, 3]`` uint8: the scene (``scene.layout``, its navigation grid
    and mesh), the agents' ``paths`` (name -> ``[N, 2]``, the first on top, each in its slot one
    line width apart), the reference path, the start and goal markers and the yellow
    ``decision_points`` (name -> ``[2]``, keyed "decision points"), above the key band."""
    frame = map_frame(scene.layout, scene.navigator.grid, scene.mesh, px_per_m)
    spacing_m = max(2, round(frame.px_per_m / 13)) / frame.px_per_m  # one line width
    shifted = {
        name: offset_polyline(path, slot * spacing_m)
        for (name, path), slot in zip(paths.items(), path_slots(len(paths)), strict=True)
    }
    points = {
        name: tuple(np.asarray(xz, dtype=np.float64))
        for name, xz in (decision_points or {}).items()
    }
    return topdown_map(
        scene.layout,
        scene.navigator.grid,
        scene.mesh,
        path_xz=reference_xz,
        extra_paths=shifted,
        points=points,
        points_key="decision points" if points else None,
        start_xz=np.asarray(start_xz, dtype=np.float64),
        goal_xz=None if goal_xz is None else np.asarray(goal_xz, dtype=np.float64),
        px_per_m=px_per_m,
    )


def save_episode_map(
    scene,
    paths: dict[str, np.ndarray],
    reference_xz: np.ndarray | None,
    start_xz: np.ndarray,
    goal_xz: np.ndarray | None,
    decision_points: dict[str, np.ndarray] | None,
    path: Path,
) -> Path:
    """Write ``episode_map(...)`` as a PNG at ``path``; returns it."""
    image = episode_map(scene, paths, reference_xz, start_xz, goal_xz, decision_points)
    return save_png(image, path)


__all__ = ["episode_map", "offset_polyline", "path_slots", "save_episode_map"]
