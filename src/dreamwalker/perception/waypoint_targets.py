"""Training targets for the waypoint predictor: which viewpoints are an agent's true next
waypoints, and the ``[120, 12]`` heatmap (``heatmap.py``'s layout) that marks them.

The recipe follows Hong et al. (2022), whose predictor Dreamwalker uses:

1. **True neighbours** (``true_neighbours``): for an agent on a viewpoint of the Matterport-like
   graph, the graph neighbours of that viewpoint; for an agent off the graph, every viewpoint it
   sees in a straight navigable line. Either way only those between ``min_distance_m`` (nearer,
   the agent is standing on it) and ``max_distance_m`` (the heatmap's reach) count.
2. **One per direction** (``select_farthest_per_sector``): of two neighbours whose directions
   differ by less than ``same_sector_rad`` only the farther is kept; the nearer lies on the way to
   it, and two peaks so close in angle would be merged by non-maximum suppression anyway.
3. **Heatmap** (``waypoint_target``): a peak of 1 at each kept neighbour's nearest bin, a
   Gaussian around it (wrapping in angle), the maximum over neighbours, and every cell farther
   than the free range of its direction (``free_range_by_angle``: how far one can walk straight
   on the navigable area, the best ray within the bin's 3 deg) set to 0, so the target never
   asks for a waypoint inside a wall.

Positions are ``[3]`` (x, y, z) metres, planar positions ``[2]`` (x, z); headings in radians
(DESIGN.md, "Frame"); angles clockwise of the heading as in ``heatmap.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..world.navigation import Navigator
from ..world.viewpoints import ViewpointGraph
from .heatmap import (
    ANGLE_BIN_RAD,
    DISTANCE_BIN_M,
    MAX_WAYPOINT_DISTANCE_M,
    NUM_ANGLE_BINS,
    NUM_DISTANCE_BINS,
    angular_difference,
    bin_angle,
    bin_distance,
)

_BISECTION_STEPS = 6  # refinements of each ray's first blocked step: step / 64 (< 1 mm at 5 cm)


@dataclass(frozen=True)
class WaypointTargetConfig:
    """Which viewpoints are targets and how the heatmap around them is drawn."""

    max_distance_m: float = 3.0
    """Neighbours farther than this (planar metres) are not targets (the heatmap ends at 3 m)."""
    min_distance_m: float = 0.5
    """Neighbours nearer than this (planar metres) are skipped: the agent is standing on it."""
    same_sector_rad: float = math.radians(20.0)
    """Of two neighbours whose directions differ by less than this (radians), only the farther is
    kept: the nearer lies on the way to it."""
    sigma_angle_bins: float = 2.0
    """Standard deviation of the Gaussian around a peak along the angle axis, in angle bins
    (3 deg each); it wraps around bin 119 / bin 0. 0 gives a single cell."""
    sigma_distance_bins: float = 1.0
    """Standard deviation of the Gaussian along the distance axis, in distance bins (0.25 m each).
    0 gives a single cell."""
    free_range_step_m: float = 0.05
    """Step (metres) of the march along each direction that finds its free range."""
    free_range_spread_bins: float = 0.5
    """The free range of an angle bin is the largest over directions up to this many bins either
    side of its centre (5 rays; 0.5 covers the bin's own 3 deg). A bin is open when a waypoint in
    it can be walked to straight, which keeps the peaks of neighbours whose straight path passes
    close by a door jamb (the bin-centre ray, up to 1.5 deg off, would clip it). 0: the centre
    ray only."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.min_distance_m <= self.max_distance_m:
            raise ValueError(
                f"need 0 <= min_distance_m <= max_distance_m, got {self.min_distance_m} and "
                f"{self.max_distance_m}"
            )
        if self.same_sector_rad < 0.0:
            raise ValueError(f"same_sector_rad must be >= 0, got {self.same_sector_rad}")
        if self.sigma_angle_bins < 0.0 or self.sigma_distance_bins < 0.0:
            raise ValueError(
                f"sigmas must be >= 0, got {self.sigma_angle_bins} and {self.sigma_distance_bins}"
            )
        if self.free_range_step_m <= 0.0:
            raise ValueError(f"free_range_step_m must be > 0, got {self.free_range_step_m}")
        if self.free_range_spread_bins < 0.0:
            raise ValueError(
                f"free_range_spread_bins must be >= 0, got {self.free_range_spread_bins}"
            )


def _planar(position: np.ndarray | list[float]) -> np.ndarray:
    p = np.asarray(position, dtype=np.float64).reshape(-1)
    return np.array([p[0], p[2]]) if p.size >= 3 else p[:2].copy()


def _polar_many(
    position_xz: np.ndarray, heading: float, points_xz: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(angle [T] rad clockwise of the heading in [0, 2 pi), distance [T] m)`` of the planar
    points ``points_xz [T, 2]`` seen from ``position_xz [2]`` facing ``heading`` (the vectorised
    ``heatmap.polar_offset``)."""
    d = points_xz - position_xz[None, :]
    world_heading = np.arctan2(-d[:, 0], -d[:, 1])
    angle = np.mod(heading - world_heading, 2.0 * math.pi)
    angle[angle >= 2.0 * math.pi] = 0.0  # mod can round up to 2 pi
    return angle, np.hypot(d[:, 0], d[:, 1])


def _bin_directions(heading: float, offsets_bins: np.ndarray) -> np.ndarray:
    """``[120, R, 2]`` planar unit vectors (x, z) of the directions ``offsets_bins [R]`` angle bins
    clockwise of each angle bin's centre, for an agent facing ``heading``."""
    clockwise = bin_angle(np.arange(NUM_ANGLE_BINS)[:, None] + offsets_bins[None, :])
    world_heading = heading - clockwise
    return np.stack([-np.sin(world_heading), -np.cos(world_heading)], axis=-1)


def true_neighbours(
    graph: ViewpointGraph,
    navigator: Navigator,
    position: np.ndarray | list[float],
    node: int | None,
    config: WaypointTargetConfig | None = None,
) -> np.ndarray:
    """Planar positions ``[T, 2]`` (x, z) metres of the viewpoints that are an agent's true next
    waypoints.

    Args:
        graph: the scene's viewpoint graph.
        navigator: the scene's navigator (line of sight for off-graph positions).
        position: the agent's ``[3]`` position, metres.
        node: the viewpoint the agent stands on; its graph neighbours are the candidates. ``None``
            for a position off the graph: every viewpoint in straight navigable sight
            (``navigator.line_of_sight``) is a candidate.
        config: the distance window.

    Only candidates ``min_distance_m <= planar distance <= max_distance_m`` from ``position`` are
    returned, in graph order.
    """
    config = config or WaypointTargetConfig()
    here = _planar(position)
    if node is not None:
        indices = np.asarray(graph.neighbors(int(node)), dtype=np.int64)
    else:
        indices = np.arange(graph.num_nodes, dtype=np.int64)
    candidates = graph.positions[indices][:, [0, 2]].astype(np.float64).reshape(-1, 2)
    distance = np.linalg.norm(candidates - here[None, :], axis=1)
    keep = (distance >= config.min_distance_m) & (distance <= config.max_distance_m)
    if node is None:
        y = navigator.floor_y
        start = np.array([here[0], y, here[1]])
        for k in np.flatnonzero(keep):
            end = np.array([candidates[k, 0], y, candidates[k, 1]])
            keep[k] = navigator.line_of_sight(start, end)
    return candidates[keep]


def select_farthest_per_sector(
    position_xz: np.ndarray,
    heading: float,
    neighbours_xz: np.ndarray,
    config: WaypointTargetConfig | None = None,
) -> np.ndarray:
    """The neighbours ``[K, 2]`` (a subset of ``neighbours_xz [T, 2]``, in its order) that no other
    neighbour beats: neighbour ``a`` is dropped when some ``b`` lies less than
    ``config.same_sector_rad`` away in direction (seen from ``position_xz [2]``) and farther
    (on an exact tie in distance, the earlier one in ``neighbours_xz`` wins).

    The rule is applied pairwise over the original set, so it is idempotent. ``heading`` (rad)
    only sets the frame the directions are measured in; the result does not depend on it.
    """
    config = config or WaypointTargetConfig()
    points = np.asarray(neighbours_xz, dtype=np.float64).reshape(-1, 2)
    if len(points) <= 1:
        return points.copy()
    angle, distance = _polar_many(_planar(position_xz), float(heading), points)
    close = angular_difference(angle[:, None], angle[None, :]) < config.same_sector_rad
    np.fill_diagonal(close, False)
    order = np.arange(len(points))
    # beaten[a, b]: b beats a (farther, or as far and earlier).
    beaten = (distance[None, :] > distance[:, None]) | (
        (distance[None, :] == distance[:, None]) & (order[None, :] < order[:, None])
    )
    dropped = (close & beaten).any(axis=1)
    return points[~dropped]


def free_range_by_angle(
    navigator: Navigator,
    position: np.ndarray | list[float],
    heading: float,
    max_m: float = MAX_WAYPOINT_DISTANCE_M,
    step_m: float = 0.05,
    spread_bins: float = 0.0,
) -> np.ndarray:
    """``[120]`` float32 metres: for each angle bin, how far one can go straight from
    ``position [3]`` in that bin's direction before leaving the navigable area, capped at
    ``max_m``.

    Each direction is sampled every ``step_m`` from the position itself (so a position off the
    navigable area has range 0 everywhere); its range is the distance of the first
    non-navigable sample, refined by bisection between it and the sample before (to
    ``step_m / 64``), i.e. where the ray crosses into the first non-navigable cell. Obstacles
    narrower than ``step_m`` along the ray could be stepped over, but every obstacle is dilated
    by the agent radius (a non-navigable band of at least 0.2 m), so at the default 5 cm none is.

    With ``spread_bins > 0`` a bin's range is the largest of 5 rays spread evenly over
    ``+-spread_bins`` angle bins around its centre; 0 casts the centre ray alone.
    """
    grid = navigator.grid
    here = _planar(position)
    offsets = np.linspace(-spread_bins, spread_bins, 5) if spread_bins > 0.0 else np.zeros(1)
    directions = _bin_directions(float(heading), offsets).reshape(-1, 2)  # [A * R, 2]
    steps = int(math.ceil(max_m / step_m - 1e-9))
    t = np.minimum(step_m * np.arange(steps + 1), max_m)  # [S]
    points = here[None, None, :] + t[None, :, None] * directions[:, None, :]  # [A * R, S, 2]
    blocked = ~grid.is_navigable_xz(points)
    any_blocked = blocked.any(axis=1)
    first = np.argmax(blocked, axis=1)
    free = np.where(any_blocked, t[first], max_m)
    refine = np.flatnonzero(any_blocked & (first > 0))
    if refine.size:
        lo = t[first[refine] - 1]  # navigable
        hi = t[first[refine]]  # not navigable
        dirs = directions[refine]
        for _ in range(_BISECTION_STEPS):
            mid = 0.5 * (lo + hi)
            ok = grid.is_navigable_xz(here[None, :] + mid[:, None] * dirs)
            lo = np.where(ok, mid, lo)
            hi = np.where(ok, hi, mid)
        free[refine] = hi
    return free.reshape(NUM_ANGLE_BINS, len(offsets)).max(axis=1).astype(np.float32)


def _gaussian_offsets(count: int, centres: np.ndarray, sigma: float, wrap: bool) -> np.ndarray:
    """``[K, count]`` Gaussian weights of bins ``0..count-1`` around integer bins ``centres [K]``,
    1 at the centre; offsets wrap around ``count`` when ``wrap``."""
    offset = np.arange(count)[None, :] - centres[:, None]
    if wrap:
        offset = (offset + count // 2) % count - count // 2
    if sigma <= 0.0:
        return (offset == 0).astype(np.float64)
    return np.exp(-0.5 * (offset / sigma) ** 2)


def waypoint_target(
    navigator: Navigator,
    position: np.ndarray | list[float],
    heading: float,
    neighbours_xz: np.ndarray,
    config: WaypointTargetConfig | None = None,
) -> np.ndarray:
    """The training target ``[120, 12]`` float32 in ``[0, 1]`` for an agent at ``position [3]``
    facing ``heading`` (rad) whose true neighbours are ``neighbours_xz [T, 2]`` (planar metres,
    typically from ``true_neighbours``).

    The neighbours kept by ``select_farthest_per_sector`` each give a peak of exactly 1 at their
    nearest bin (``heatmap.angle_to_bin`` / ``distance_to_bin``: distances clamp to 0.25 ... 3 m)
    and a separable Gaussian around it (``sigma_angle_bins`` wrapping across bin 119 / bin 0,
    ``sigma_distance_bins``); overlapping neighbours take the maximum, not the sum. Every cell
    whose ``bin_distance`` exceeds its angle bin's ``free_range_by_angle`` (spread over
    ``free_range_spread_bins``) is then 0. No neighbours give all zeros.
    """
    config = config or WaypointTargetConfig()
    target = np.zeros((NUM_ANGLE_BINS, NUM_DISTANCE_BINS), dtype=np.float32)
    points = np.asarray(neighbours_xz, dtype=np.float64).reshape(-1, 2)
    if len(points) == 0:
        return target
    here = _planar(position)
    kept = select_farthest_per_sector(here, heading, points, config)
    angle, distance = _polar_many(here, float(heading), kept)
    angle_bin = np.round(angle / ANGLE_BIN_RAD).astype(np.int64) % NUM_ANGLE_BINS
    distance_bin = np.clip(
        np.round(distance / DISTANCE_BIN_M).astype(np.int64) - 1, 0, NUM_DISTANCE_BINS - 1
    )
    along_angle = _gaussian_offsets(NUM_ANGLE_BINS, angle_bin, config.sigma_angle_bins, True)
    along_distance = _gaussian_offsets(
        NUM_DISTANCE_BINS, distance_bin, config.sigma_distance_bins, False
    )
    heat = (along_angle[:, :, None] * along_distance[:, None, :]).max(axis=0)
    free = free_range_by_angle(
        navigator,
        position,
        heading,
        MAX_WAYPOINT_DISTANCE_M,
        config.free_range_step_m,
        config.free_range_spread_bins,
    )
    beyond = bin_distance(np.arange(NUM_DISTANCE_BINS))[None, :] > free[:, None].astype(np.float64)
    heat[beyond] = 0.0
    target[:] = heat
    return target


__all__ = [
    "WaypointTargetConfig",
    "free_range_by_angle",
    "select_farthest_per_sector",
    "true_neighbours",
    "waypoint_target",
]
