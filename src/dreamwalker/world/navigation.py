"""Navigable area, collision with sliding, and geodesic distance over a scene mesh.

The navigable area is a planar grid (``NavGrid``) built by ray casting the mesh in
``navgrid_build`` (floor detection, obstacles in the body's height band, erosion by the agent
radius, largest component); its public builders, and ``NavigationConfig`` (``navigation_config``),
stay importable from here.

Motion (``step_forward``) checks the exact set of grid cells the agent's centre sweeps, so a thin
wall (0.1 m + 2 x 0.1 m radius = a 0.3 m non-navigable band) can never be tunnelled through; it
slides along obstacles like Habitat. Geodesic distances are fast-marching fields (``skfmm``,
second order) over the grid, cached per goal cell (``geodesic``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from ..errors import OffNavigableError
from ..geometry import heading_to_forward
from .geodesic import GeodesicFields
from .grid import NavGrid
from .mesh import SceneMesh
from .navgrid_build import build_nav_grid, erode, largest_component
from .navgrid_build import detect_floor_height as detect_floor_height
from .navigation_config import NavigationConfig as NavigationConfig
from .raycast import RayCaster

_CONTACT_BACKOFF_M = 5e-3  # how far before an obstacle's cell boundary a blocked move stops
_CELL_MARGIN = 0.1  # slide ends keep this fraction of a cell from their cell's border
_MAX_SLIDE_CHECKS = 48  # candidate slide ends checked for a straight navigable segment


def _xz(position: np.ndarray | list[float]) -> np.ndarray:
    p = np.asarray(position, dtype=np.float64)
    return np.array([p[0], p[2]])


class Navigator:
    """Navigation queries over one scene: collision, snapping, sampling, geodesics.

    Args:
        mesh: the scene (its ``name`` appears in error messages).
        config: agent size and grid resolution.
        grid: a prebuilt grid (skips ray casting; ``mesh`` may then be ``None``).
        caster: a ray caster to reuse for ``mesh``.

    Positions are ``[3]`` (x, y, z) metres; only x and z matter, and positions returned carry the
    floor height as y. Caches (geodesic fields) live on the instance; it is not thread-safe.
    """

    def __init__(
        self,
        mesh: SceneMesh | None,
        config: NavigationConfig | None = None,
        *,
        grid: NavGrid | None = None,
        caster: RayCaster | None = None,
    ):
        self.config = config or NavigationConfig()
        if grid is None:
            if mesh is None:
                raise ValueError("Navigator needs a mesh or a prebuilt grid")
            grid = build_nav_grid(mesh, self.config, caster)
        self.grid = grid
        self.name = mesh.name if mesh is not None else ""
        self._margins: dict[float, Navigator] = {}
        self._geodesics = GeodesicFields(grid, self.config.field_cache_size)
        padded = np.pad(grid.navigable, 1, constant_values=False)
        self._padded = padded
        self._padded_max = np.array([padded.shape[1] - 1, padded.shape[0] - 1])
        self._origin = np.asarray(grid.origin_xz, dtype=np.float64)
        # Nearest navigable cell of every cell, for snapping.
        _, nearest = ndimage.distance_transform_edt(~padded, return_indices=True)
        self._nearest = nearest[:, 1:-1, 1:-1] - 1
        # Distance (cells) from each navigable cell centre to the nearest non-navigable one.
        self._inner = ndimage.distance_transform_edt(padded)[1:-1, 1:-1]

    # --- basic properties -------------------------------------------------------------------
    @property
    def floor_y(self) -> float:
        return self.grid.floor_y

    @property
    def navigable_area_m2(self) -> float:
        return float(self.grid.navigable.sum()) * self.grid.cell_m**2

    def with_margin(self, margin_m: float) -> Navigator:
        """A navigator over this one's navigable area shrunk by ``margin_m`` more (largest part
        kept), for planning paths that keep off walls; cached per margin on this instance."""
        key = round(float(margin_m), 6)
        cached = self._margins.get(key)
        if cached is None:
            grid = self.grid
            shrunk = erode(grid.navigable, margin_m, grid.cell_m)
            if self.config.keep_largest_component:
                shrunk = largest_component(shrunk)
            inner = NavGrid(shrunk, grid.origin_xz, grid.cell_m, grid.floor_y)
            cached = Navigator(None, self.config, grid=inner)
            cached.name = self.name
            self._margins[key] = cached
        return cached

    def clearance_m(self) -> np.ndarray:
        """``[Nz, Nx]`` float64: distance from each cell centre to the nearest non-navigable cell
        centre in metres (0 off the navigable area)."""
        return self._inner * self.grid.cell_m

    def _position(self, xz: np.ndarray) -> np.ndarray:
        return np.array([xz[0], self.grid.floor_y, xz[1]])

    # --- membership, snapping, sampling -----------------------------------------------------
    def is_navigable(self, position: np.ndarray | list[float]) -> bool:
        """Whether the planar position of ``position [3]`` lies on a navigable cell."""
        return bool(self.grid.is_navigable_xz(_xz(position)))

    def nearest_navigable(self, position: np.ndarray | list[float]) -> tuple[np.ndarray, float]:
        """``(position [3], distance_m)``: the nearest navigable cell centre (y = floor) and how
        far it is from ``position`` in the plane."""
        xz = _xz(position)
        nz, nx = self.grid.shape
        i, j = self.grid.to_cell(xz)
        i, j = int(np.clip(i, 0, nz - 1)), int(np.clip(j, 0, nx - 1))
        ni, nj = self._nearest[0, i, j], self._nearest[1, i, j]
        if not self.grid.is_navigable_cell(int(ni), int(nj)):
            raise OffNavigableError(f"scene {self.name!r} has no navigable area")
        # The nearest to the cell may differ from the nearest to the point by a cell: refine.
        ci = np.clip(np.arange(ni - 2, ni + 3), 0, nz - 1)
        cj = np.clip(np.arange(nj - 2, nj + 3), 0, nx - 1)
        cells = np.stack(np.meshgrid(ci, cj, indexing="ij"), axis=-1).reshape(-1, 2)
        cells = cells[self.grid.navigable[cells[:, 0], cells[:, 1]]]
        centres = self.grid.to_xz(cells)
        k = int(np.argmin(np.linalg.norm(centres - xz, axis=1)))
        return self._position(centres[k]), float(np.linalg.norm(centres[k] - xz))

    def snap_to_navigable(self, position: np.ndarray | list[float]) -> np.ndarray:
        """``[3]``: ``position`` itself (y = floor) if navigable, else the nearest navigable cell
        centre."""
        if self.is_navigable(position):
            return self._position(_xz(position))
        return self.nearest_navigable(position)[0]

    def require_navigable(
        self, position: np.ndarray | list[float], what: str = "position", snap: bool = False
    ) -> np.ndarray:
        """``[3]``: ``position`` (y = floor) if navigable; with ``snap``, the nearest navigable
        point when it is within ``config.snap_radius_m``. Raises ``OffNavigableError`` otherwise,
        naming the coordinates and the distance to the navigable area."""
        if self.is_navigable(position):
            return self._position(_xz(position))
        snapped, distance = self.nearest_navigable(position)
        if snap and distance <= self.config.snap_radius_m:
            return snapped
        p = np.asarray(position, dtype=np.float64)
        error = OffNavigableError(
            f"{what} ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) is off the navigable area of scene "
            f"{self.name!r}: the nearest navigable cell is {distance:.2f} m away"
        )
        error.position = p  # type: ignore[attr-defined]
        error.distance_m = distance  # type: ignore[attr-defined]
        raise error

    def sample_navigable(self, rng: np.random.Generator) -> np.ndarray:
        """A uniformly random navigable position ``[3]`` (y = floor)."""
        cells = np.flatnonzero(self.grid.navigable)
        if cells.size == 0:
            raise OffNavigableError(f"scene {self.name!r} has no navigable area")
        flat = int(cells[rng.integers(cells.size)])
        i, j = divmod(flat, self.grid.shape[1])
        offset = rng.uniform(0.0, 1.0, size=2)
        x = self.grid.origin_xz[0] + (j + offset[0]) * self.grid.cell_m
        z = self.grid.origin_xz[1] + (i + offset[1]) * self.grid.cell_m
        return self._position(np.array([x, z]))

    # --- segments ---------------------------------------------------------------------------
    def _traverse(self, a_xz: np.ndarray, b_xz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cells swept by the segment a -> b, in order: ``(t_enter [K], ok [K])`` where
        ``t_enter`` in [0, 1) is where the segment enters each cell and ``ok`` whether it is
        navigable."""
        cell = self.grid.cell_m
        x0, z0 = self.grid.origin_xz
        d = b_xz - a_xz
        ts = [np.zeros(1)]
        for k, origin in ((0, x0), (1, z0)):
            if abs(d[k]) > 1e-12:
                lo, hi = sorted((a_xz[k], b_xz[k]))
                lines = origin + cell * np.arange(
                    math.ceil((lo - origin) / cell), math.floor((hi - origin) / cell) + 1
                )
                t = (lines - a_xz[k]) / d[k]
                ts.append(t[(t > 0.0) & (t < 1.0)])
        t_enter = np.sort(np.concatenate(ts))
        t_mid = 0.5 * (t_enter + np.append(t_enter[1:], 1.0))
        return t_enter, self._navigable_at(a_xz[None, :] + t_mid[:, None] * d[None, :])

    def _navigable_at(self, xz: np.ndarray) -> np.ndarray:
        """Bool ``[K]``: whether each planar point ``[K, 2]`` lies on a navigable cell."""
        cells = np.floor((xz - self._origin) * (1.0 / self.grid.cell_m)).astype(np.int64) + 1
        np.clip(cells, 0, self._padded_max, out=cells)
        return self._padded[cells[:, 1], cells[:, 0]]

    def _segment_clear_xz(self, a_xz: np.ndarray, b_xz: np.ndarray) -> bool:
        return bool(self._traverse(a_xz, b_xz)[1].all())

    def line_of_sight(self, a: np.ndarray | list[float], b: np.ndarray | list[float]) -> bool:
        """Whether the straight planar segment a -> b (``[3]`` each) stays on navigable cells."""
        return self._segment_clear_xz(_xz(a), _xz(b))

    def _advance(self, start: np.ndarray, motion: np.ndarray) -> np.ndarray:
        """Planar end ``[2]`` of moving from ``start`` along ``motion [2]`` (metres) until just
        before the first non-navigable cell."""
        length = float(np.linalg.norm(motion))
        if length < 1e-9:
            return start.copy()
        t_enter, ok = self._traverse(start, start + motion)
        if ok.all():
            return start + motion
        t_block = float(t_enter[int(np.argmin(ok))])
        t = max(0.0, t_block - _CONTACT_BACKOFF_M / length)
        end = start + t * motion
        while t > 0.0 and not self.grid.is_navigable_xz(end):  # round-off at the boundary
            t = max(0.0, t - _CONTACT_BACKOFF_M / length)
            end = start + t * motion
        return end

    def _boundary_normal(self, xz: np.ndarray) -> np.ndarray | None:
        """Unit planar normal ``[2]`` pointing out of the navigable area near ``xz``, estimated
        from the gradient of the distance to its border; ``None`` where flat."""
        i, j = self.grid.cell_of(xz)
        nz, nx = self.grid.shape
        if not (1 <= i < nz - 1 and 1 <= j < nx - 1):
            return None
        patch = self._inner[i - 1 : i + 2, j - 1 : j + 2]
        gx = (patch[:, 2] - patch[:, 0]).sum()
        gz = (patch[2, :] - patch[0, :]).sum()
        norm = math.hypot(gx, gz)
        if norm < 1e-9:
            return None
        return -np.array([gx, gz]) / norm

    def step_forward(
        self, position: np.ndarray | list[float], heading_rad: float, distance_m: float = 0.25
    ) -> tuple[np.ndarray, bool]:
        """Move ``distance_m`` along the heading, sliding along obstacles.

        Returns ``(position [3] with y = floor, collided)``. When the straight move is blocked,
        the agent ends at the point nearest the intended end among those it can reach in a
        straight navigable line no longer than ``distance_m``: it slides along the obstacle as
        in Habitat (moving head-on into a wall stops at it; moving obliquely keeps the component
        along the wall). Candidates are the stop at the obstacle, the rest of the motion
        projected on x, on z and on the border's tangent, and the nearest point to the intended
        end in every navigable cell within reach (so the stair steps of a grid border do not
        snag). The centre never leaves the navigable area, the straight segment from the old
        to the new position stays on it, and the distance moved never exceeds ``distance_m``.
        Raises ``OffNavigableError`` when ``position`` is off the navigable area.
        """
        start = _xz(self.require_navigable(position, "agent position"))
        forward = heading_to_forward(heading_rad)[[0, 2]]
        target = start + distance_m * forward
        if self._segment_clear_xz(start, target):
            return self._position(target), False
        contact = self._advance(start, target - start)
        rest = target - contact
        slides = [self._advance(contact, m) for m in self._slide_motions(contact, rest)]
        candidates = np.vstack(
            [contact[None, :], *slides, self._cell_points(start, target, distance_m)]
        )
        gaps = np.linalg.norm(candidates - target, axis=1)
        best_gap = float(np.linalg.norm(contact - target))
        for k in np.argsort(gaps, kind="stable")[:_MAX_SLIDE_CHECKS]:
            if gaps[k] >= best_gap:
                break
            if self._segment_clear_xz(start, candidates[k]):
                return self._position(candidates[k]), True
        return self._position(contact), True

    def _cell_points(self, start: np.ndarray, target: np.ndarray, reach_m: float) -> np.ndarray:
        """``[K, 2]``: in each navigable cell within ``reach_m`` of ``start``, the point nearest
        ``target``, kept when it is itself within ``reach_m`` of ``start``."""
        cell = self.grid.cell_m
        r = int(math.ceil(reach_m / cell)) + 1
        i0, j0 = self.grid.cell_of(start)
        di, dj = np.mgrid[-r : r + 1, -r : r + 1]
        i, j = (i0 + di).ravel(), (j0 + dj).ravel()
        nz, nx = self.grid.shape
        ok = (i >= 0) & (i < nz) & (j >= 0) & (j < nx)
        i, j = i[ok], j[ok]
        ok = self.grid.navigable[i, j]
        i, j = i[ok], j[ok]
        margin = _CELL_MARGIN * cell
        lo = np.stack([self._origin[0] + j * cell, self._origin[1] + i * cell], axis=1) + margin
        points = np.clip(target[None, :], lo, lo + cell - 2 * margin)
        return points[np.linalg.norm(points - start, axis=1) <= reach_m]

    def _slide_motions(self, contact: np.ndarray, rest: np.ndarray) -> list[np.ndarray]:
        """Planar motions ``[2]`` to try after hitting an obstacle: the remaining motion
        ``rest`` projected on x, on z and on the border's tangent at ``contact``."""
        motions = [np.array([rest[0], 0.0]), np.array([0.0, rest[1]])]
        normal = self._boundary_normal(contact)
        if normal is not None:
            motions.append(rest - float(rest @ normal) * normal)
        return [m for m in motions if float(np.linalg.norm(m)) > 1e-6]

    # --- geodesics --------------------------------------------------------------------------
    def geodesic_field(self, goal: np.ndarray | list[float], snap: bool = False) -> np.ndarray:
        """``[Nz, Nx]`` float64 (read-only): geodesic distance in metres from every cell centre to
        the centre of the goal's cell; ``inf`` where unreachable or not navigable. Cached per goal
        cell (LRU of ``config.field_cache_size``). Raises ``OffNavigableError`` for a goal off the
        navigable area (unless ``snap`` and it is within ``config.snap_radius_m``)."""
        goal_xz = _xz(self.require_navigable(goal, "goal", snap=snap))
        return self._geodesics.field_for_cell(self.grid.cell_of(goal_xz))

    def geodesic_distance(
        self, a: np.ndarray | list[float], b: np.ndarray | list[float], snap: bool = False
    ) -> float:
        """Shortest walkable distance in metres from ``a [3]`` to ``b [3]``; ``inf`` if
        unreachable.

        Exact (Euclidean) when the straight segment is navigable; otherwise the geodesic field of
        ``b``'s cell interpolated at ``a`` (second-order fast marching: under 1 % error, plus at
        most half a cell diagonal, 0.035 m at 5 cm cells, for ``b``'s offset within its cell),
        never less than the Euclidean distance. Points off the navigable area raise
        ``OffNavigableError``; with ``snap=True`` points within ``config.snap_radius_m``
        (0.5 m: Matterport ground truth is often a little off) are first moved onto it.
        """
        a_xz = _xz(self.require_navigable(a, "start", snap=snap))
        b_xz = _xz(self.require_navigable(b, "goal", snap=snap))
        euclid = float(np.linalg.norm(a_xz - b_xz))
        if self._segment_clear_xz(a_xz, b_xz):
            return euclid
        field = self._geodesics.field_for_cell(self.grid.cell_of(b_xz))
        return max(euclid, self._geodesics.interpolate(field, a_xz))

    def _simplify(self, points: np.ndarray) -> np.ndarray:
        """Greedy line-of-sight shortcuts of a navigable polyline ``[N, 2]`` (keeps the ends)."""
        if len(points) <= 2:
            return points
        kept = [0]
        i = 0
        while i < len(points) - 1:
            j = i + 1
            while j + 1 < len(points) and self._segment_clear_xz(points[i], points[j + 1]):
                j += 1
            kept.append(j)
            i = j
        return points[kept]

    def shortest_path(
        self, a: np.ndarray | list[float], b: np.ndarray | list[float], snap: bool = False
    ) -> np.ndarray:
        """``[N, 3]`` polyline (y = floor) of the shortest walkable path from ``a`` to ``b``.

        Descends ``b``'s geodesic field from ``a``'s cell over 8-neighbours, then shortcuts by
        line of sight; every segment stays on navigable cells. Empty ``[0, 3]`` if unreachable.
        Off-navigable points as in ``geodesic_distance``.
        """
        a_xz = _xz(self.require_navigable(a, "start", snap=snap))
        b_xz = _xz(self.require_navigable(b, "goal", snap=snap))
        if self._segment_clear_xz(a_xz, b_xz):
            return np.stack([self._position(a_xz), self._position(b_xz)])
        goal_cell = self.grid.cell_of(b_xz)
        field = self._geodesics.field_for_cell(goal_cell)
        if not math.isfinite(field[self.grid.cell_of(a_xz)]):
            return np.zeros((0, 3))
        points = self._simplify(self._geodesics.trace(goal_cell, a_xz, b_xz))
        return np.stack([self._position(p) for p in points])

    def lookahead_point(
        self,
        position: np.ndarray | list[float],
        goal: np.ndarray | list[float],
        distance_m: float,
        min_distance_m: float = 0.3,
    ) -> np.ndarray:
        """``[3]``: where to aim from ``position`` toward ``goal`` (both navigable).

        The farthest point, within ``distance_m`` along the shortest path, that ``position``
        sees in a straight navigable line (the goal itself when it is that near and in sight).
        When that point is nearer than ``min_distance_m`` (the agent stands at a corner of the
        path), the first path point ``min_distance_m`` along it, so the direction stays that of
        the path rather than of the next cell.
        """
        p_xz = _xz(position)
        g_xz = _xz(goal)
        if np.linalg.norm(g_xz - p_xz) <= distance_m and self._segment_clear_xz(p_xz, g_xz):
            return self._position(g_xz)
        goal_cell = self.grid.cell_of(g_xz)
        points = self._geodesics.trace(
            goal_cell, p_xz, g_xz, max_length_m=distance_m + self.grid.cell_m
        )
        along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
        within = np.flatnonzero(along <= distance_m + 1e-9)
        for k in within[::-1]:
            if self._segment_clear_xz(p_xz, points[k]):
                if np.linalg.norm(points[k] - p_xz) >= min_distance_m:
                    return self._position(points[k])
                break
        far = np.flatnonzero(along >= min_distance_m)
        return self._position(points[far[0]] if far.size else points[-1])
