"""The start-relative planar frame of the environment graph (``StartFrame``).

Positions are planar ``(x, z)`` metres with the origin at the episode's start position, rotated so
the start heading is local heading 0. Apart from that the local frame is the world's (DESIGN.md):
local ``-z`` is "ahead at the start", headings are counter-clockwise seen from above, so local
``-x`` is "to the left at the start". The paper sets the start point's coordinate to ``(0, 0)``;
this frame also removes the start heading, so a learned ``F_d`` sees the same graph whatever way
the episode started.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..geometry import wrap_angle


@dataclass(frozen=True)
class StartFrame:
    """The start-relative planar frame: ``origin_xz`` (world ``(x, z)`` metres) maps to local
    ``(0, 0)`` and world heading ``heading_rad`` maps to local heading 0.

    ``to_local``/``to_world`` take ``[..., 2]`` arrays (or a pair) and return float64 arrays of
    the same shape; heading conversions take floats or arrays (radians) and wrap to
    ``[-pi, pi)``. The two directions are exact inverses up to float rounding."""

    origin_xz: tuple[float, float]
    heading_rad: float
    _cos: float = field(init=False, repr=False, compare=False)
    _sin: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        origin = np.asarray(self.origin_xz, dtype=np.float64).reshape(-1)
        if origin.shape != (2,):
            raise ValueError(f"origin_xz must have 2 entries (x, z), got shape {origin.shape}")
        object.__setattr__(self, "origin_xz", (float(origin[0]), float(origin[1])))
        object.__setattr__(self, "heading_rad", float(self.heading_rad))
        object.__setattr__(self, "_cos", math.cos(self.heading_rad))
        object.__setattr__(self, "_sin", math.sin(self.heading_rad))

    def to_local(self, world_xz) -> np.ndarray:
        """World ``(x, z)`` ``[..., 2]`` -> local ``[..., 2]`` (rotation by ``-heading_rad``)."""
        p = np.asarray(world_xz, dtype=np.float64)
        dx = p[..., 0] - self.origin_xz[0]
        dz = p[..., 1] - self.origin_xz[1]
        c, s = self._cos, self._sin
        return np.stack([c * dx - s * dz, s * dx + c * dz], axis=-1)

    def _point_to_local(self, x: float, z: float) -> tuple[float, float]:
        """``to_local`` of one point, in plain floats (the graph's hot path)."""
        dx, dz = x - self.origin_xz[0], z - self.origin_xz[1]
        return self._cos * dx - self._sin * dz, self._sin * dx + self._cos * dz

    def to_world(self, local_xz) -> np.ndarray:
        """Local ``(x, z)`` ``[..., 2]`` -> world ``[..., 2]`` (rotation by ``+heading_rad``)."""
        p = np.asarray(local_xz, dtype=np.float64)
        x, z = p[..., 0], p[..., 1]
        c, s = self._cos, self._sin
        return np.stack([c * x + s * z + self.origin_xz[0], -s * x + c * z + self.origin_xz[1]], -1)

    def heading_to_local(self, heading_rad):
        """World heading (rad) -> local heading in ``[-pi, pi)``."""
        return wrap_angle(np.asarray(heading_rad, dtype=np.float64) - self.heading_rad)

    def _heading_to_local_float(self, heading_rad: float) -> float:
        """``heading_to_local`` of one float, without numpy (the graph's hot path)."""
        return (float(heading_rad) - self.heading_rad + math.pi) % (2.0 * math.pi) - math.pi

    def heading_to_world(self, heading_rad):
        """Local heading (rad) -> world heading in ``[-pi, pi)``."""
        return wrap_angle(np.asarray(heading_rad, dtype=np.float64) + self.heading_rad)


__all__ = ["StartFrame"]
