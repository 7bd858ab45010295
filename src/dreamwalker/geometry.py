"""Poses, headings and quaternions in the Habitat frame (DESIGN.md, shared conventions).

Frame: metres, right-handed, y up; at heading 0 the agent looks along -z. Heading is a rotation
about +y, counter-clockwise seen from above, so TURN_LEFT increases it. Quaternions are
``[x, y, z, w]`` as in R2R-CE's ``start_rotation``.
"""

from __future__ import annotations

import math

import numpy as np

NUM_VIEWS = 12
VIEW_STEP_RAD = 2.0 * math.pi / NUM_VIEWS


def wrap_angle(angle_rad):
    """Wrap an angle in radians (a float or an array) to [-pi, pi)."""
    wrapped = (np.asarray(angle_rad, dtype=np.float64) + math.pi) % (2.0 * math.pi) - math.pi
    return float(wrapped) if wrapped.ndim == 0 else wrapped


def heading_to_forward(heading_rad: float) -> np.ndarray:
    """Unit forward vector ``[3]`` (x, y, z) of an agent at this heading."""
    return np.array([-math.sin(heading_rad), 0.0, -math.cos(heading_rad)])


def heading_to_quaternion(heading_rad: float) -> list[float]:
    """Quaternion ``[x, y, z, w]`` of a rotation by ``heading_rad`` about +y."""
    half = 0.5 * heading_rad
    return [0.0, math.sin(half), 0.0, math.cos(half)]


def quaternion_to_heading(quaternion: list[float] | np.ndarray) -> float:
    """Heading (rad, in [-pi, pi)) of a rotation ``[x, y, z, w]``.

    Any rotation is accepted: the heading is that of its rotated forward vector projected on the
    floor, so quaternions with a small tilt (as in some R2R-CE files) still give their yaw.
    """
    x, y, z, w = (float(v) for v in quaternion)
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm == 0.0:
        raise ValueError("zero quaternion has no heading")
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    # Rotate (0, 0, -1) by the quaternion: third column of the rotation matrix, negated.
    fx = -(2.0 * (x * z + w * y))
    fz = -(1.0 - 2.0 * (x * x + y * y))
    return float(wrap_angle(math.atan2(-fx, -fz)))


def view_heading(agent_heading_rad: float, view_index: int) -> float:
    """Heading (rad) of panorama view ``view_index``: ``k * 30 deg`` clockwise of the agent's."""
    return agent_heading_rad - view_index * VIEW_STEP_RAD


def planar(position: np.ndarray | list[float]) -> np.ndarray:
    """Planar position ``[2]`` = (x, z) of a 3D position (x, y, z)."""
    p = np.asarray(position, dtype=np.float64)
    return np.array([p[0], p[2]])


def relative_heading(from_xz: np.ndarray, to_xz: np.ndarray) -> float:
    """Heading (rad) that faces from one planar point (x, z) toward another."""
    d = np.asarray(to_xz, dtype=np.float64) - np.asarray(from_xz, dtype=np.float64)
    return math.atan2(-d[0], -d[1])
