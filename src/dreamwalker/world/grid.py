"""The navigable-area grid shared by navigation, maps and episode generation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class NavGrid:
    """A planar occupancy grid over the floor.

    navigable: ``[Nz, Nx]`` bool; cell ``(i, j)`` covers ``x in [x0 + j*cell, x0 + (j+1)*cell)``,
    ``z in [z0 + i*cell, z0 + (i+1)*cell)`` and is True where the agent's centre may stand
    (obstacles already dilated by the agent radius).
    origin_xz: ``(x0, z0)`` metres. cell_m: cell side in metres. floor_y: floor height in metres.
    """

    navigable: np.ndarray
    origin_xz: tuple[float, float]
    cell_m: float
    floor_y: float

    @property
    def shape(self) -> tuple[int, int]:
        return tuple(self.navigable.shape)  # type: ignore[return-value]

    def to_cell(self, xz: np.ndarray) -> np.ndarray:
        """Planar points ``[..., 2]`` (x, z) -> integer cells ``[..., 2]`` (i, j); may be outside."""
        xz = np.asarray(xz, dtype=np.float64)
        j = np.floor((xz[..., 0] - self.origin_xz[0]) / self.cell_m)
        i = np.floor((xz[..., 1] - self.origin_xz[1]) / self.cell_m)
        return np.stack([i, j], axis=-1).astype(np.int64)

    def cell_of(self, xz: np.ndarray) -> tuple[int, int]:
        """The cell ``(i, j)`` of one planar point ``[2]`` (x, z) metres, as ints; may be outside."""
        i, j = self.to_cell(xz)
        return int(i), int(j)

    def is_navigable_cell(self, i: int, j: int) -> bool:
        """Whether cell ``(i, j)`` lies inside the grid and is navigable."""
        nz, nx = self.navigable.shape
        return 0 <= i < nz and 0 <= j < nx and bool(self.navigable[i, j])

    def to_xz(self, cells: np.ndarray) -> np.ndarray:
        """Cells ``[..., 2]`` (i, j) -> planar cell centres ``[..., 2]`` (x, z)."""
        cells = np.asarray(cells, dtype=np.float64)
        x = self.origin_xz[0] + (cells[..., 1] + 0.5) * self.cell_m
        z = self.origin_xz[1] + (cells[..., 0] + 0.5) * self.cell_m
        return np.stack([x, z], axis=-1)

    def in_bounds(self, cells: np.ndarray) -> np.ndarray:
        cells = np.asarray(cells)
        nz, nx = self.navigable.shape
        return (
            (cells[..., 0] >= 0)
            & (cells[..., 0] < nz)
            & (cells[..., 1] >= 0)
            & (cells[..., 1] < nx)
        )

    def is_navigable_xz(self, xz: np.ndarray) -> np.ndarray:
        """Bool ``[...]``: whether each planar point lies on a navigable cell."""
        cells = self.to_cell(xz)
        nz, nx = self.navigable.shape
        i = np.clip(cells[..., 0], 0, nz - 1)
        j = np.clip(cells[..., 1], 0, nx - 1)
        return self.in_bounds(cells) & self.navigable[i, j]
