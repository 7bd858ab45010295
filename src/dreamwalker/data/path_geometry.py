"""Path geometry for ``describe_path``: cleaning and arc length of a dense walk, its
simplification, the merged corners (turns) it makes, and the classification of turn angles and
bearings (left, right, ahead, around) under the thresholds of ``PathDescriptionConfig``.

Directions follow the shared frame (``geometry.py``): heading increases turning LEFT.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import relative_heading, wrap_angle
from .path_description_config import PathDescriptionConfig
from .path_events import AHEAD, AROUND, BEHIND, LEFT, RIGHT, STRAIGHT


@dataclass(frozen=True)
class Corner:
    """A merged turn: arc position, signed angle (rad), heading before it (rad), position."""

    at_m: float
    angle_rad: float
    heading_before: float
    xz: tuple[float, float]


# --------------------------------------------------------------------------------------------
# Geometry helpers
# --------------------------------------------------------------------------------------------


def arc_lengths(path: np.ndarray) -> np.ndarray:
    """Cumulative arc length ``[N]`` of a polyline ``[N, 2]`` (0 at its first point)."""
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def clean_path(path_xz: np.ndarray) -> np.ndarray:
    """The path as float ``[N, 2]`` with consecutive duplicate points removed."""
    path = np.asarray(path_xz, dtype=np.float64).reshape(-1, 2)
    if len(path) == 0:
        raise ValueError("a path needs at least one point")
    keep = np.concatenate([[True], np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-9])
    return path[keep]


def simplify(path: np.ndarray, tolerance_m: float) -> np.ndarray:
    """Indices of the Ramer-Douglas-Peucker simplification of ``path`` (first and last kept)."""
    keep = np.zeros(len(path), dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, len(path) - 1)]
    while stack:
        lo, hi = stack.pop()
        if hi - lo < 2:
            continue
        a, b = path[lo], path[hi]
        ab = b - a
        norm = float(np.linalg.norm(ab))
        pts = path[lo + 1 : hi] - a
        if norm < 1e-9:
            dist = np.linalg.norm(pts, axis=1)
        else:
            dist = np.abs(ab[0] * pts[:, 1] - ab[1] * pts[:, 0]) / norm
        k = int(np.argmax(dist))
        if dist[k] > tolerance_m:
            mid = lo + 1 + k
            keep[mid] = True
            stack.extend([(lo, mid), (mid, hi)])
    return np.flatnonzero(keep)


def classify_turn(angle_rad: float, config: PathDescriptionConfig) -> str:
    """left / right / straight / around for a signed heading change (positive = left)."""
    deg = abs(math.degrees(angle_rad))
    if deg < config.turn_threshold_deg:
        return STRAIGHT
    if deg > config.around_threshold_deg:
        return AROUND
    return LEFT if angle_rad > 0 else RIGHT


def classify_bearing(bearing_rad: float, config: PathDescriptionConfig) -> str:
    """ahead / left / right / behind for a bearing relative to the walking direction."""
    deg = math.degrees(float(wrap_angle(bearing_rad)))
    if abs(deg) <= config.ahead_half_angle_deg:
        return AHEAD
    if abs(deg) >= 180.0 - config.ahead_half_angle_deg:
        return BEHIND
    return LEFT if deg > 0 else RIGHT


def local_heading(path: np.ndarray, arc: np.ndarray, index: int, window_m: float) -> float:
    """Walking heading at point ``index``: from the point ``window_m`` behind to the one ahead."""
    lo = int(np.searchsorted(arc, arc[index] - window_m, side="left"))
    hi = int(np.searchsorted(arc, arc[index] + window_m, side="right")) - 1
    lo, hi = min(lo, index), max(hi, index)
    if hi == lo:
        hi = min(index + 1, len(path) - 1)
        lo = max(hi - 1, 0)
    if hi == lo:
        return 0.0
    return relative_heading(path[lo], path[hi])


def point_box_distance(points: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    """Distance ``[N]`` from planar points to an axis-aligned rectangle (0 inside it)."""
    x0, z0, x1, z1 = box
    dx = np.maximum(np.maximum(x0 - points[:, 0], points[:, 0] - x1), 0.0)
    dz = np.maximum(np.maximum(z0 - points[:, 1], points[:, 1] - z1), 0.0)
    return np.hypot(dx, dz)


# --------------------------------------------------------------------------------------------
# Turns
# --------------------------------------------------------------------------------------------


def path_corners(
    path: np.ndarray, arc: np.ndarray, start_heading_rad: float, config: PathDescriptionConfig
) -> list[Corner]:
    """Merged corners of the path, the first at arc 0 being the turn from the start heading."""
    idx = simplify(path, config.simplify_tolerance_m)
    headings = [start_heading_rad] + [
        relative_heading(path[a], path[b]) for a, b in zip(idx[:-1], idx[1:], strict=True)
    ]
    raw = [
        Corner(
            float(arc[i]),
            float(wrap_angle(headings[k + 1] - headings[k])),
            headings[k],
            (float(path[i, 0]), float(path[i, 1])),
        )
        for k, i in enumerate(idx[:-1])
    ]
    merged: list[Corner] = []
    for corner in raw:
        if merged and corner.at_m - merged[-1].at_m < config.turn_merge_m:
            last = merged[-1]
            merged[-1] = Corner(
                last.at_m, last.angle_rad + corner.angle_rad, last.heading_before, last.xz
            )
        else:
            merged.append(corner)
    if not merged:
        merged.append(Corner(0.0, 0.0, start_heading_rad, (path[0, 0], path[0, 1])))
    return merged


def initial_turn(corners: list[Corner], config: PathDescriptionConfig) -> tuple[str, float]:
    """The start turn's kind and its angle in degrees (``corners[0]`` is at the start)."""
    angle = corners[0].angle_rad
    return classify_turn(angle, config), math.degrees(angle)
