"""Building the navigable grid (``NavGrid``) of a scene mesh by ray casting.

The navigable area is a planar grid built in five steps:

1. **Floor height.** Vertical rays are cast down through the whole scene, peeling every layer
   (roof, ceiling, furniture, floor), and the heights of upward-facing horizontal surfaces are
   counted. The floor is the *lowest* height covering at least half as many columns as the most
   common one, so ceilings, roofs and table tops above it never win, and the floor may lie at any
   ``y`` (a .glb made elsewhere). ``NavigationConfig.floor_y`` overrides the detection. A scene
   with no such surface raises ``SceneFloorError`` (no floor).
2. **Floor under each cell.** A short ray cast down from ``floor + max_step_height`` must hit a
   surface within ``max_step_height`` of the floor (a 1 cm rug is floor, a missing floor is not).
3. **Obstacles in the body's height band** ``(floor + max_step_height, floor + agent_height)``,
   found two ways that together catch every closed solid: vertical rays (several per cell) cast up
   from the bottom of the band hit any horizontal surface inside it (table tops, seats, the top of a
   low cabinet), and horizontal rays swept along every row and column of a fine grid, peeling all
   crossings, hit every vertical surface inside it (walls, legs 4 cm thin, the sides of a tall
   wardrobe). The inside of a solid taller than the band is enclosed by its marked sides and falls
   out with ``largest_component``.
4. **Erosion** by the agent radius: a cell is navigable when the nearest blocked cell (obstacle or
   no floor) is farther than ``agent_radius_m`` from it, centre to centre.
5. **Largest component** (4-connected), so islands inside furniture and the outside are dropped.
   A navigable area too small for one forward step (``FORWARD_STEP_M``, centre to centre, along
   x or z) raises ``SceneFloorError`` (floor too small for the agent).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from ..actions import FORWARD_STEP_M
from ..errors import SceneFloorError
from .grid import NavGrid
from .mesh import SceneMesh
from .navigation_config import NavigationConfig
from .raycast import RayCaster

_PEEL_EPS_M = 1e-4  # how far past a hit a peeling ray restarts
_HIT_MARGIN_M = 1e-4
"""Hit distances are float32 from Embree, whose kernels (SSE, AVX2, AVX-512, picked per CPU) may
round them differently in the last bits (about 1e-6 m at 20 m, a few times that summed over
the layers a ray peels). A crossing this close to a cell boundary is read as lying on it, and
a boundary belongs to the cell that starts there (as ``floor`` of the exact value would put
it); a surface this close below the top of the body's band does not block (as the exact
``<`` would not for one at the top). So no CPU's rounding decides a cell. Walls of the procedural houses lie exactly on cell
boundaries: without this, about two in three crossings sat within 1e-5 m of one."""
_FLIPPED_FLOOR_SLACK_M = 0.05  # a downward-facing floor lies this close to the scene's bottom


def _peel(
    caster: RayCaster, origins: np.ndarray, direction: np.ndarray, max_layers: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every hit along rays ``origins [N, 3]`` sharing unit ``direction [3]``, up to ``max_layers``.

    Returns ``(ray [H], distance_m [H], face [H])`` for all ``H`` hits, distance from the origin.
    """
    rays, dists, faces = [], [], []
    active = np.arange(origins.shape[0])
    travelled = np.zeros(origins.shape[0])
    current = origins.astype(np.float64).copy()
    for _ in range(max_layers):
        if active.size == 0:
            break
        hits = caster.cast(current[active], np.broadcast_to(direction, (active.size, 3)))
        hit = hits.hit
        active = active[hit]
        step = hits.distance_m[hit].astype(np.float64)
        travelled[active] += step
        rays.append(active)
        dists.append(travelled[active].copy())
        faces.append(hits.face[hit])
        travelled[active] += _PEEL_EPS_M
        current[active] += (step + _PEEL_EPS_M)[:, None] * direction[None, :]
    if not rays:
        return np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int64)
    return np.concatenate(rays), np.concatenate(dists), np.concatenate(faces)


def detect_floor_height(
    mesh: SceneMesh, caster: RayCaster, probe_spacing_m: float = 0.2, max_layers: int = 24
) -> float:
    """Floor height (metres, y) of a single-storey scene.

    Casts vertical rays down from above the mesh on a ``probe_spacing_m`` lattice, peeling every
    layer, and keeps the heights (1 cm bins) of upward-facing horizontal surfaces hit. Returns the
    lowest height covering at least half as many columns as the most covered height: a ceiling,
    roof or table top lies above the floor and a slab's underside faces down. When no surface
    faces up (normals flipped everywhere), downward-facing ones at the scene's bottom count, so
    a ceiling over walls with no floor below is not taken for a floor.

    Raises ``SceneFloorError`` (naming the scene) if no surface counts.
    """
    lo, hi = mesh.bounds
    xs = np.arange(lo[0] + 0.5 * probe_spacing_m, hi[0], probe_spacing_m)
    zs = np.arange(lo[2] + 0.5 * probe_spacing_m, hi[2], probe_spacing_m)
    gx, gz = np.meshgrid(xs, zs)
    top = hi[1] + 1.0
    origins = np.stack([gx.ravel(), np.full(gx.size, top), gz.ravel()], axis=1)
    ray, dist, face = _peel(caster, origins, np.array([0.0, -1.0, 0.0]), max_layers)
    normal_y = mesh.face_normals()[face, 1]
    upward = normal_y > 0.9
    if not upward.any():  # normals flipped everywhere: a floor faces down at the bottom
        at_bottom = top - dist <= lo[1] + _FLIPPED_FLOOR_SLACK_M
        upward = (np.abs(normal_y) > 0.9) & at_bottom
    if not upward.any():
        raise SceneFloorError(
            f"{mesh.name}: no floor: no upward-facing horizontal surface seen from above;"
            " the agent needs a floor to stand on"
        )
    heights = np.round((top - dist[upward]) * 100.0).astype(np.int64)
    columns = ray[upward]
    pairs = np.unique(np.stack([heights, columns], axis=1), axis=0)
    levels, coverage = np.unique(pairs[:, 0], return_counts=True)
    candidates = levels[coverage >= 0.5 * coverage.max()]
    return float(candidates.min()) / 100.0


def _cell_axes(mesh: SceneMesh, cell_m: float) -> tuple[tuple[float, float], int, int]:
    """Grid origin ``(x0, z0)`` and size ``(Nz, Nx)`` covering the mesh plus a 2-cell margin."""
    lo, hi = mesh.bounds
    x0 = math.floor(lo[0] / cell_m) * cell_m - 2 * cell_m
    z0 = math.floor(lo[2] / cell_m) * cell_m - 2 * cell_m
    nx = int(math.ceil((hi[0] - x0) / cell_m)) + 2
    nz = int(math.ceil((hi[2] - z0) / cell_m)) + 2
    return (x0, z0), nz, nx


def _floor_mask(
    caster: RayCaster,
    origin_xz: tuple[float, float],
    shape: tuple[int, int],
    cell_m: float,
    floor_y: float,
    step_m: float,
) -> np.ndarray:
    """``[Nz, Nx]`` bool: a surface lies within ``step_m`` of ``floor_y`` under each cell centre."""
    nz, nx = shape
    x = origin_xz[0] + (np.arange(nx) + 0.5) * cell_m
    z = origin_xz[1] + (np.arange(nz) + 0.5) * cell_m
    gx, gz = np.meshgrid(x, z)
    start = floor_y + step_m + 1e-3
    origins = np.stack([gx.ravel(), np.full(gx.size, start), gz.ravel()], axis=1)
    dirs = np.broadcast_to(np.array([0.0, -1.0, 0.0]), origins.shape)
    hits = caster.cast(origins, dirs)
    return (hits.distance_m <= 2.0 * step_m + 1e-3).reshape(shape)


def _vertical_obstacles(
    caster: RayCaster,
    origin_xz: tuple[float, float],
    shape: tuple[int, int],
    cell_m: float,
    band: tuple[float, float],
    samples: int,
) -> np.ndarray:
    """``[Nz, Nx]`` bool: an upward ray from ``band[0]`` at one of ``samples**2`` points of a cell
    hits something below ``band[1]`` (horizontal surfaces inside the body's height band)."""
    nz, nx = shape
    offsets = (np.arange(samples) + 0.5) / samples
    x = origin_xz[0] + (np.arange(nx)[:, None] + offsets[None, :]).ravel() * cell_m
    z = origin_xz[1] + (np.arange(nz)[:, None] + offsets[None, :]).ravel() * cell_m
    gx, gz = np.meshgrid(x, z)
    origins = np.stack([gx.ravel(), np.full(gx.size, band[0]), gz.ravel()], axis=1)
    dirs = np.broadcast_to(np.array([0.0, 1.0, 0.0]), origins.shape)
    hits = caster.cast(origins, dirs)
    blocked = hits.distance_m < band[1] - band[0] - _HIT_MARGIN_M
    blocked = blocked.reshape(nz * samples, nx * samples)
    return blocked.reshape(nz, samples, nx, samples).any(axis=(1, 3))


def _horizontal_obstacles(
    caster: RayCaster,
    origin_xz: tuple[float, float],
    shape: tuple[int, int],
    cell_m: float,
    heights: list[float],
    samples: int,
) -> np.ndarray:
    """``[Nz, Nx]`` bool: cells crossed by a vertical surface at one of ``heights`` (metres).

    Rays sweep along every row (+x) and column (+z) of a lattice ``samples`` times finer than the
    grid, at each height, and every crossing they peel marks the cell it lies in.
    """
    nz, nx = shape
    blocked = np.zeros(shape, bool)
    fine = (np.arange(max(nz, nx) * samples) + 0.5) / samples * cell_m
    extent = (nx * cell_m, nz * cell_m)
    for axis in (0, 2):  # sweep along x, then along z
        across = fine[: (nz if axis == 0 else nx) * samples]
        across = across + (origin_xz[1] if axis == 0 else origin_xz[0])
        start = (origin_xz[0] if axis == 0 else origin_xz[1]) - 0.01
        length = (extent[0] if axis == 0 else extent[1]) + 0.02
        for y in heights:
            origins = np.zeros((across.size, 3))
            origins[:, 1] = y
            origins[:, axis] = start
            origins[:, 2 - axis] = across
            direction = np.zeros(3)
            direction[axis] = 1.0
            ray, dist, _ = _peel(caster, origins, direction, max_layers=4 * max(nz, nx))
            keep = dist <= length
            points = origins[ray[keep]] + dist[keep, None] * direction[None, :]
            i = np.floor((points[:, 2] - origin_xz[1]) / cell_m).astype(np.int64)
            j = np.floor((points[:, 0] - origin_xz[0]) / cell_m).astype(np.int64)
            along = (points[:, axis] - origin_xz[0 if axis == 0 else 1]) / cell_m
            k = np.floor(along + _HIT_MARGIN_M / cell_m).astype(np.int64)
            ii, jj = (i, k) if axis == 0 else (k, j)
            inside = (ii >= 0) & (ii < nz) & (jj >= 0) & (jj < nx)
            blocked[ii[inside], jj[inside]] = True
    return blocked


def erode(free: np.ndarray, radius_m: float, cell_m: float) -> np.ndarray:
    """``[Nz, Nx]`` bool: free cells whose centre is farther than ``radius_m`` from every blocked
    cell centre (a binary dilation of the blocked cells by a disk)."""
    if radius_m <= 0:
        return free.copy()
    distance = ndimage.distance_transform_edt(np.pad(free, 1, constant_values=False))[1:-1, 1:-1]
    return distance * cell_m > radius_m


def largest_component(mask: np.ndarray) -> np.ndarray:
    """``[Nz, Nx]`` bool: the largest 4-connected region of ``mask`` (all False if it is empty)."""
    labels, count = ndimage.label(mask)
    if count == 0:
        return np.zeros_like(mask, dtype=bool)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    return labels == int(np.argmax(sizes))


def build_nav_grid(
    mesh: SceneMesh, config: NavigationConfig, caster: RayCaster | None = None
) -> NavGrid:
    """The navigable grid of a scene (see the module docstring for the method)."""
    caster = caster or RayCaster(mesh, config.ray_threads)
    floor_y = (
        float(config.floor_y) if config.floor_y is not None else detect_floor_height(mesh, caster)
    )
    cell, step = config.cell_m, config.max_step_height_m
    origin, nz, nx = _cell_axes(mesh, cell)
    shape = (nz, nx)
    band = (floor_y + step, floor_y + config.agent_height_m)
    floor = _floor_mask(caster, origin, shape, cell, floor_y, step)
    blocked = _vertical_obstacles(caster, origin, shape, cell, band, config.samples_per_cell)
    sweep_heights = [band[0] + 0.02, 0.5 * (band[0] + band[1]), band[1] - 0.02]
    blocked |= _horizontal_obstacles(
        caster, origin, shape, cell, sweep_heights, config.samples_per_cell
    )
    clear = floor & ~blocked
    navigable = erode(clear, config.agent_radius_m, cell)
    if config.keep_largest_component:
        navigable = largest_component(navigable)
    if navigable_span_m(navigable, cell) < FORWARD_STEP_M - 1e-9:
        raise _floor_too_small_error(mesh.name, config, floor_y, clear, navigable)
    return NavGrid(navigable=navigable, origin_xz=origin, cell_m=cell, floor_y=floor_y)


def navigable_span_m(navigable: np.ndarray, cell_m: float) -> float:
    """How far apart (metres, centre to centre) the navigable cells lie at most along x or z;
    -1 when there are none."""
    rows, columns = np.nonzero(navigable)
    if rows.size == 0:
        return -1.0
    return float(max(np.ptp(rows), np.ptp(columns))) * cell_m


def least_clear_width_m(config: NavigationConfig) -> float:
    """The narrowest clear floor (metres across) in which the agent can take one forward step.

    A cell is navigable when its centre lies farther than the agent radius from every blocked
    cell centre (``erode``): a navigable run of cells ``FORWARD_STEP_M`` long centre to centre is
    one cell wider than that, and needs ``floor(radius / cell)`` clear cells beyond each end.
    """
    cells_each_side = math.floor(config.agent_radius_m / config.cell_m + 1e-9)
    return FORWARD_STEP_M + (2 * cells_each_side + 1) * config.cell_m


def _floor_too_small_error(
    name: str, config: NavigationConfig, floor_y: float, clear: np.ndarray, navigable: np.ndarray
) -> SceneFloorError:
    """The one-line error for a floor on which the agent cannot take one forward step."""
    cell_area_m2 = config.cell_m**2
    span_m = max(navigable_span_m(navigable, config.cell_m), 0.0)
    return SceneFloorError(
        f"{name}: floor too small for the agent: the floor at height {floor_y:.2f} m has"
        f" {float(clear.sum()) * cell_area_m2:.2f} m² clear of obstacles and"
        f" {float(navigable.sum()) * cell_area_m2:.2f} m² navigable ({span_m:.2f} m across);"
        f" an agent of radius {config.agent_radius_m:.2f} m needs clear floor at least"
        f" {least_clear_width_m(config):.2f} m across to take one {FORWARD_STEP_M:.2f} m step"
    )
