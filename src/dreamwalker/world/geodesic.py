"""Geodesic distance fields over a navigable grid, and paths traced down them (for ``Navigator``).

A field is the walkable distance from every cell centre to one goal cell's centre: second-order
fast marching (``skfmm``) over the navigable cells. Fields and their gradients are LRU-cached per
goal cell.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
import skfmm

from .grid import NavGrid

_NEIGHBOURS_8 = np.array(
    [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)], dtype=np.int64
)
_SOURCE_RADIUS_CELLS = 1.5  # fast marching starts from a circle this size around the source
_GRADIENT_CACHE_SIZE = 8  # field gradients kept for path tracing


class GeodesicFields:
    """The geodesic fields of one grid, cached per goal cell (``cache_size`` fields kept).

    Cells are ``(i, j)`` as in ``NavGrid``; planar points are ``[2]`` (x, z) metres. Not
    thread-safe.
    """

    def __init__(self, grid: NavGrid, cache_size: int):
        self.grid = grid
        self._cache_size = cache_size
        self._fields: OrderedDict[tuple[int, int], np.ndarray] = OrderedDict()
        self._gradients: OrderedDict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = OrderedDict()

    def field_for_cell(self, cell: tuple[int, int]) -> np.ndarray:
        """The (read-only) field of goal ``cell``, from the LRU cache or computed."""
        cached = self._fields.get(cell)
        if cached is not None:
            self._fields.move_to_end(cell)
            return cached
        field = self._compute_field(cell)
        self._fields[cell] = field
        while len(self._fields) > max(1, self._cache_size):
            self._fields.popitem(last=False)
        return field

    def _compute_field(self, cell: tuple[int, int]) -> np.ndarray:
        """``[Nz, Nx]`` float64 geodesic distance (metres) to the centre of ``cell``; inf where
        unreachable. Second-order fast marching from a circle of 1.5 cells around the centre."""
        nav = self.grid.navigable
        nz, nx = nav.shape
        h = self.grid.cell_m
        ii, jj = np.ogrid[:nz, :nx]
        phi = np.hypot(ii - cell[0], jj - cell[1]) - _SOURCE_RADIUS_CELLS
        masked = np.ma.MaskedArray(phi * h, mask=~nav)
        distance = skfmm.distance(masked, dx=h, order=2)
        field = np.ma.filled(distance, np.inf).astype(np.float64) + _SOURCE_RADIUS_CELLS * h
        field[~nav] = np.inf
        field[cell] = 0.0
        field.setflags(write=False)
        return field

    def interpolate(self, field: np.ndarray, xz: np.ndarray) -> float:
        """Bilinear interpolation of ``field`` at ``xz`` among the finite cell centres around it."""
        cell = self.grid.cell_m
        u = (xz[0] - self.grid.origin_xz[0]) / cell - 0.5
        v = (xz[1] - self.grid.origin_xz[1]) / cell - 0.5
        j0, i0 = math.floor(u), math.floor(v)
        fu, fv = u - j0, v - i0
        nz, nx = field.shape
        total, weight = 0.0, 0.0
        for di, dj, w in (
            (0, 0, (1 - fv) * (1 - fu)),
            (0, 1, (1 - fv) * fu),
            (1, 0, fv * (1 - fu)),
            (1, 1, fv * fu),
        ):
            i, j = i0 + di, j0 + dj
            if 0 <= i < nz and 0 <= j < nx and math.isfinite(field[i, j]) and w > 0:
                total += w * float(field[i, j])
                weight += w
        if weight <= 0.0:
            i, j = self.grid.cell_of(xz)
            return float(field[i, j]) if self.grid.is_navigable_cell(i, j) else math.inf
        return total / weight

    def _discrete_step(self, field: np.ndarray, i: int, j: int) -> tuple[int, int] | None:
        """The 8-neighbour of cell ``(i, j)`` with the lowest ``field`` value below its own
        (diagonals only where both side cells are navigable), or ``None`` at a minimum."""
        nav = self.grid.navigable
        nz, nx = nav.shape
        best, best_value = None, field[i, j]
        for di, dj in _NEIGHBOURS_8:
            ni, nj = i + di, j + dj
            if not (0 <= ni < nz and 0 <= nj < nx) or not nav[ni, nj]:
                continue
            if di != 0 and dj != 0 and not (nav[i + di, j] and nav[i, j + dj]):
                continue
            if field[ni, nj] < best_value:
                best, best_value = (int(ni), int(nj)), field[ni, nj]
        return best

    def _gradient(self, cell: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """``(d/dx, d/dz)`` ``[Nz, Nx]`` float32 of the field of goal ``cell`` (one-sided next
        to non-navigable cells, 0 where both sides are); cached in a small LRU."""
        cached = self._gradients.get(cell)
        if cached is not None:
            self._gradients.move_to_end(cell)
            return cached
        field = self.field_for_cell(cell)
        h = self.grid.cell_m
        grads = []
        for axis in (1, 0):
            f = np.pad(
                field, [(1, 1) if k == axis else (0, 0) for k in range(2)], constant_values=np.inf
            )
            lo = np.take(f, np.arange(0, f.shape[axis] - 2), axis=axis)
            hi = np.take(f, np.arange(2, f.shape[axis]), axis=axis)
            with np.errstate(invalid="ignore"):
                central = (hi - lo) / (2 * h)
                forward = (hi - field) / h
                backward = (field - lo) / h
                g = np.where(
                    np.isfinite(central),
                    central,
                    np.where(
                        np.isfinite(forward),
                        forward,
                        np.where(np.isfinite(backward), backward, 0.0),
                    ),
                )
            g[~np.isfinite(g)] = 0.0
            grads.append(g.astype(np.float32))
        result = (grads[0], grads[1])
        self._gradients[cell] = result
        while len(self._gradients) > _GRADIENT_CACHE_SIZE:
            self._gradients.popitem(last=False)
        return result

    def trace(
        self,
        goal_cell: tuple[int, int],
        start_xz: np.ndarray,
        goal_xz: np.ndarray,
        max_length_m: float = math.inf,
    ) -> np.ndarray:
        """Points ``[N, 2]`` from ``start_xz`` down the goal's geodesic field, one cell apart,
        ending at ``goal_xz`` (or after ``max_length_m``). Continuous gradient descent; where a
        step would leave the navigable cells it falls back to the best 8-neighbour. Consecutive
        points are joined by navigable segments."""
        field = self.field_for_cell(goal_cell)
        gradient = self._gradient(goal_cell)
        h = self.grid.cell_m
        x, z = float(start_xz[0]), float(start_xz[1])
        i, j = self.grid.cell_of(start_xz)
        points = [(x, z)]
        length = 0.0
        limit = 4 * int(field[i, j] / h) + 16
        for _ in range(limit):
            if (i, j) == goal_cell or length >= max_length_m:
                break
            step = self._gradient_step(field, gradient, x, z, i, j)
            if step is None:
                best = self._discrete_step(field, i, j)
                if best is None:
                    break
                cx, cz = self.grid.to_xz(np.array(best))
                step = (float(cx), float(cz), best[0], best[1])
            x, z, i, j = step
            length += math.hypot(x - points[-1][0], z - points[-1][1])
            points.append((x, z))
        if (i, j) == goal_cell:
            points.append((float(goal_xz[0]), float(goal_xz[1])))
        return np.array(points)

    def _gradient_step(
        self,
        field: np.ndarray,
        gradient: tuple[np.ndarray, np.ndarray],
        x: float,
        z: float,
        i: int,
        j: int,
    ) -> tuple[float, float, int, int] | None:
        """One cell-long step from ``(x, z)`` (in cell ``(i, j)``) against the bilinearly
        interpolated ``gradient`` of ``field``: ``(x, z, i, j)`` after it, or ``None`` where the
        gradient vanishes or the step would leave the navigable cells or climb the field."""
        h = self.grid.cell_m
        x0, z0 = self.grid.origin_xz
        nz, nx = self.grid.shape
        u, v = (x - x0) / h - 0.5, (z - z0) / h - 0.5
        j0 = min(max(math.floor(u), 0), nx - 2)
        i0 = min(max(math.floor(v), 0), nz - 2)
        fu, fv = min(max(u - j0, 0.0), 1.0), min(max(v - i0, 0.0), 1.0)
        weights = ((1 - fv) * (1 - fu), (1 - fv) * fu, fv * (1 - fu), fv * fu)
        cells = ((i0, j0), (i0, j0 + 1), (i0 + 1, j0), (i0 + 1, j0 + 1))
        gx, gz = gradient
        ax = sum(w * float(gx[c]) for w, c in zip(weights, cells, strict=True))
        az = sum(w * float(gz[c]) for w, c in zip(weights, cells, strict=True))
        norm = math.hypot(ax, az)
        if norm <= 1e-9:
            return None
        nxp, nzp = x - h * ax / norm, z - h * az / norm
        ni, nj = math.floor((nzp - z0) / h), math.floor((nxp - x0) / h)
        if not self._step_ok(i, j, ni, nj) or field[ni, nj] > field[i, j]:
            return None
        return nxp, nzp, ni, nj

    def _step_ok(self, i: int, j: int, ni: int, nj: int) -> bool:
        """Whether a move of at most one cell from cell ``(i, j)`` into ``(ni, nj)`` surely stays
        on navigable cells (a diagonal move needs both side cells)."""
        if not self.grid.is_navigable_cell(ni, nj):
            return False
        if ni != i and nj != j:
            return self.grid.is_navigable_cell(ni, j) and self.grid.is_navigable_cell(i, nj)
        return True
