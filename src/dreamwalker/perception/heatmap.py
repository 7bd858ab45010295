"""The waypoint heatmap's layout and the conversions between its bins, polar offsets and the
plane (DESIGN.md, "Waypoint heatmap").

A heatmap is ``[120, 12]``: angle bin ``i`` points ``i * 3 deg`` **clockwise** of the agent's
heading (the same direction as panorama view ``k`` at ``k * 30 deg``, so view ``k`` is centred on
angle bin ``10 k``); distance bin ``j`` is ``(j + 1) * 0.25 m`` away (0.25 ... 3.00 m).

A ``Waypoint`` is one candidate in the agent's egocentric polar frame: ``angle_rad`` clockwise of
the heading (in ``[0, 2 pi)``) and ``distance_m``. ``waypoint_position`` turns it into a planar
world position, ``polar_offset`` goes back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import wrap_angle

NUM_ANGLE_BINS = 120
NUM_DISTANCE_BINS = 12
ANGLE_BIN_RAD = 2.0 * math.pi / NUM_ANGLE_BINS
"""3 degrees."""
DISTANCE_BIN_M = 0.25
MAX_WAYPOINT_DISTANCE_M = NUM_DISTANCE_BINS * DISTANCE_BIN_M
"""3.0 m: the farthest distance bin."""
BINS_PER_VIEW = NUM_ANGLE_BINS // 12
"""10 angle bins per 30-degree panorama view."""


@dataclass(frozen=True)
class Waypoint:
    """A candidate waypoint relative to the agent.

    angle_rad: clockwise of the agent's heading, in ``[0, 2 pi)``. distance_m: planar metres.
    score: the heatmap value it came from (1.0 for targets and hand-made waypoints).
    """

    angle_rad: float
    distance_m: float
    score: float = 1.0


def bin_angle(i: int | np.ndarray):
    """Angle (rad, clockwise of the heading) at the centre of angle bin ``i``."""
    return i * ANGLE_BIN_RAD


def bin_distance(j: int | np.ndarray):
    """Distance (m) of distance bin ``j``: ``(j + 1) * 0.25``."""
    return (j + 1) * DISTANCE_BIN_M


def angle_to_bin(angle_rad: float) -> int:
    """Nearest angle bin (0..119) of a clockwise angle, any real value (wraps)."""
    return int(round(angle_rad / ANGLE_BIN_RAD)) % NUM_ANGLE_BINS


def distance_to_bin(distance_m: float) -> int:
    """Nearest distance bin (0..11), clamped to the heatmap's range."""
    return int(min(max(round(distance_m / DISTANCE_BIN_M) - 1, 0), NUM_DISTANCE_BINS - 1))


def waypoint_position(
    agent_xz: np.ndarray, agent_heading_rad: float, angle_rad: float, distance_m: float
) -> np.ndarray:
    """Planar world position ``[2]`` (x, z) of a waypoint ``angle_rad`` clockwise of the agent's
    heading and ``distance_m`` away. Heading 0 faces -z; clockwise lowers the world heading."""
    world_heading = agent_heading_rad - angle_rad
    offset = np.array([-math.sin(world_heading), -math.cos(world_heading)]) * distance_m
    return np.asarray(agent_xz, dtype=np.float64)[:2] + offset


def polar_offset(
    agent_xz: np.ndarray, agent_heading_rad: float, target_xz: np.ndarray
) -> tuple[float, float]:
    """``(angle_rad clockwise of the heading in [0, 2 pi), planar distance_m)`` of ``target_xz``
    seen from an agent at ``agent_xz [2]`` facing ``agent_heading_rad``."""
    d = np.asarray(target_xz, dtype=np.float64)[:2] - np.asarray(agent_xz, dtype=np.float64)[:2]
    distance = float(math.hypot(d[0], d[1]))
    world_heading = math.atan2(-d[0], -d[1])
    angle = float(wrap_angle(agent_heading_rad - world_heading)) % (2.0 * math.pi)
    return angle, distance


def angular_difference(a_rad, b_rad):
    """Unsigned smallest difference between two angles, in ``[0, pi]`` (floats or arrays)."""
    return np.abs(wrap_angle(np.asarray(a_rad) - np.asarray(b_rad)))


__all__ = [
    "ANGLE_BIN_RAD",
    "BINS_PER_VIEW",
    "DISTANCE_BIN_M",
    "MAX_WAYPOINT_DISTANCE_M",
    "NUM_ANGLE_BINS",
    "NUM_DISTANCE_BINS",
    "Waypoint",
    "angle_to_bin",
    "angular_difference",
    "bin_angle",
    "bin_distance",
    "distance_to_bin",
    "polar_offset",
    "waypoint_position",
]
