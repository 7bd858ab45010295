"""The trivial waypoint baseline a learned predictor must beat: waypoints from depth alone.

For each of the 120 heatmap directions (angle bin ``i``, ``i * 3 deg`` clockwise of the heading)
the **free distance** is the planar range of the nearest obstacle seen in the depth image column
that looks that way, over the rows from the horizon down: pixels whose hit point lies on the
floor (less than ``floor_clearance_m`` above it) are not obstacles, and a column with no obstacle
(or depth 0: nothing within the 10 m range) is free to ``no_hit_range_m``. The 120 directions
are split into ``num_sectors`` equal sectors (sector 0 starting at angle 0); in each, the most
open direction gives a waypoint ``min(free - margin_m, max_distance_m)`` away, unless that is
below ``min_distance_m``.

Camera geometry (``world/render.py``): view ``k`` is a 90 deg pinhole centred ``k * 30 deg``
clockwise of the heading, ``camera_height_m`` above the floor, x right / y up / looking along -z.
Pixel ``(r, c)`` of a ``H x W`` view has the ray ``(u, v, -1)`` with
``u = (c + 0.5) / W * 2 - 1`` (right) and ``v = 1 - (r + 0.5) / H * 2`` (up); a direction
``delta`` clockwise of the view's centre has ``u = tan(delta)``. Depth is z-depth, so a pixel's
hit point is ``z * (u, v, -1)`` in the camera frame: its planar range is ``z * sqrt(1 + u^2)``
(= ``z / cos(delta)``) and its height above the floor ``camera_height_m + z * v``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import NUM_VIEWS
from .heatmap import BINS_PER_VIEW, NUM_ANGLE_BINS, Waypoint, bin_angle


@dataclass(frozen=True)
class DepthBaselineConfig:
    """How the depth baseline picks its waypoints."""

    num_sectors: int = 5
    """Equal sectors of directions (72 deg each at 5), sector 0 starting at angle bin 0; at most
    one waypoint per sector."""
    margin_m: float = 0.5
    """A waypoint stops this far (metres) short of the nearest obstacle in its direction."""
    max_distance_m: float = 3.0
    """Farthest waypoint, metres (the heatmap's reach)."""
    min_distance_m: float = 0.5
    """Sectors whose best waypoint would be nearer than this (metres) give none."""
    camera_height_m: float = 1.25
    """Height of the depth camera above the floor, metres (``RenderConfig.camera_height_m``)."""
    floor_clearance_m: float = 0.1
    """Hit points lower than this above the floor (metres) are floor, not obstacles."""
    no_hit_range_m: float = 10.0
    """Free distance (metres) of a direction in which nothing is seen (the depth range)."""

    def __post_init__(self) -> None:
        if not 1 <= self.num_sectors <= NUM_ANGLE_BINS:
            raise ValueError(
                f"num_sectors must be in [1, {NUM_ANGLE_BINS}], got {self.num_sectors}"
            )


def _column_geometry(width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per angle bin: ``(view [120], column [120], u [120])`` -- the view whose centre is nearest
    the bin's direction (offset in ``[-15, 15) deg``), the image column looking nearest that
    direction, and that column's horizontal ray slope ``u`` (its tangent)."""
    bins = np.arange(NUM_ANGLE_BINS)
    view = ((bins + BINS_PER_VIEW // 2) // BINS_PER_VIEW) % NUM_VIEWS
    offset = bin_angle(bins) - view * (2.0 * math.pi / NUM_VIEWS)
    offset = (offset + math.pi) % (2.0 * math.pi) - math.pi  # clockwise of the view's centre
    column = np.rint((np.tan(offset) + 1.0) * 0.5 * width - 0.5).astype(np.int64)
    column = np.clip(column, 0, width - 1)
    u = (column + 0.5) / width * 2.0 - 1.0
    return view, column, u


def free_distance_by_angle(
    depth: np.ndarray, config: DepthBaselineConfig | None = None
) -> np.ndarray:
    """``[120]`` float32 metres: the free planar distance in each angle bin's direction, from a
    panorama's z-depth ``depth [12, H, W]`` (metres, 0 = no hit) alone (see the module
    docstring), at most ``config.no_hit_range_m``."""
    config = config or DepthBaselineConfig()
    depth = np.asarray(depth, dtype=np.float32)
    if depth.ndim != 3 or depth.shape[0] != NUM_VIEWS:
        raise ValueError(f"depth must be [{NUM_VIEWS}, H, W], got {depth.shape}")
    _, height, width = depth.shape
    view, column, u = _column_geometry(width)
    v = 1.0 - (np.arange(height) + 0.5) / height * 2.0  # up, per row
    rows = np.flatnonzero(v <= 1e-12)  # from the horizon down
    z = depth[view[:, None], rows[None, :], column[:, None]].astype(np.float64)  # [120, R]
    height_above_floor = config.camera_height_m + z * v[rows][None, :]
    obstacle = (z > 0.0) & (height_above_floor >= config.floor_clearance_m)
    planar_range = z * np.sqrt(1.0 + u * u)[:, None]
    free = np.where(obstacle, planar_range, np.inf).min(axis=1, initial=np.inf)
    return np.minimum(free, config.no_hit_range_m).astype(np.float32)


def _sector_bounds(num_sectors: int) -> np.ndarray:
    """``[num_sectors + 1]`` angle-bin boundaries of equal sectors starting at bin 0."""
    return (np.arange(num_sectors + 1) * NUM_ANGLE_BINS) // num_sectors


def depth_baseline_waypoints(
    depth: np.ndarray, config: DepthBaselineConfig | None = None
) -> list[Waypoint]:
    """Waypoints from depth alone (at most ``num_sectors``, in sector order, ``score`` 1.0).

    ``depth [12, H, W]`` float32 z-depth metres (0 = nothing within range). In each sector the
    direction of largest free distance (``free_distance_by_angle``; of several equally free
    ones, the middle one, so an open doorway or a no-hit arc gives its centre) gives a waypoint
    at ``min(free - margin_m, max_distance_m)`` metres, dropped when that is below
    ``min_distance_m``.
    """
    config = config or DepthBaselineConfig()
    free = free_distance_by_angle(depth, config).astype(np.float64)
    bounds = _sector_bounds(config.num_sectors)
    waypoints: list[Waypoint] = []
    for lo, hi in zip(bounds[:-1], bounds[1:], strict=True):
        sector = free[lo:hi]
        if sector.size == 0:
            continue
        ties = np.flatnonzero(sector >= sector.max() - 1e-6)
        best = int(lo + ties[len(ties) // 2])
        distance = min(free[best] - config.margin_m, config.max_distance_m)
        if distance < config.min_distance_m:
            continue
        waypoints.append(Waypoint(angle_rad=float(bin_angle(best)), distance_m=float(distance)))
    return waypoints


__all__ = ["DepthBaselineConfig", "depth_baseline_waypoints", "free_distance_by_angle"]
