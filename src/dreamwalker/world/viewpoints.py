"""A Matterport-like viewpoint graph over a scene's navigable area.

R2R's episodes run between panorama viewpoints about 2 m apart, joined where one can walk
straight from one to the other. ``build_viewpoint_graph`` makes such a graph over any scene:

1. required viewpoints: the centre of every doorway and of every room (when a layout is given),
   snapped onto the navigable area (room centres onto a cell with enough clearance, as a table may
   stand there);
2. Poisson-disk samples over the cells with at least ``min_clearance_m`` to the nearest obstacle,
   no two closer than ``poisson_radius_factor * spacing_m`` (nor closer to a required one), which
   gives neighbours about ``spacing_m`` apart;
3. edges between viewpoints at most ``max_edge_m`` apart whose straight segment is navigable;
4. connection repair: while the graph falls apart, the two nearest viewpoints of the largest part
   and another part are joined by extra viewpoints along the geodesic path between them; parts
   that cannot be reached at all are dropped, so the graph is connected.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree

from .layout import HouseLayout
from .navigation import Navigator

KIND_GRID, KIND_ROOM, KIND_DOOR = "grid", "room", "door"


@dataclass(frozen=True)
class ViewpointGraphConfig:
    """How dense the viewpoint graph is and which viewpoints it must hold."""

    spacing_m: float = 2.0
    """Typical distance between neighbouring viewpoints (Matterport: about 2 m)."""
    max_edge_m: float = 3.5
    """Longest edge; pairs farther apart are never joined directly."""
    min_clearance_m: float = 0.3
    """Least distance from a sampled viewpoint to an obstacle (a viewpoint does not hug a wall)."""
    include_rooms: bool = True
    """Put a viewpoint at every room centre (needs a layout)."""
    include_doors: bool = True
    """Put a viewpoint at every doorway centre (needs a layout), so rooms join through doors."""
    poisson_radius_factor: float = 0.85
    """Poisson-disk radius as a fraction of ``spacing_m`` (maximal sampling at radius r gives
    nearest neighbours between r and 2r apart)."""
    snap_radius_m: float = 1.0
    """Room or door centres farther than this from any navigable cell are left out."""


@dataclass(frozen=True, eq=False)
class ViewpointGraph:
    """Viewpoints and the straight walkable edges between them.

    positions: ``[N, 3]`` float64 metres (y = floor). kinds: ``[N]`` str, ``"grid"``, ``"room"``
    or ``"door"``. room_of: ``[N]`` int64 room index from the layout, -1 if none.
    edges: ``[E, 2]`` int64 node pairs ``i < j``. edge_lengths: ``[E]`` float64 metres (planar).
    adjacency: per node, the tuple of its neighbours.
    """

    positions: np.ndarray
    kinds: np.ndarray
    room_of: np.ndarray
    edges: np.ndarray
    edge_lengths: np.ndarray
    adjacency: tuple[tuple[int, ...], ...]
    _matrix: object = field(init=False, repr=False, compare=False)
    _tree: cKDTree = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = self.num_nodes
        rows = np.concatenate([self.edges[:, 0], self.edges[:, 1]])
        cols = np.concatenate([self.edges[:, 1], self.edges[:, 0]])
        weights = np.concatenate([self.edge_lengths, self.edge_lengths])
        matrix = coo_matrix((weights, (rows, cols)), shape=(n, n)).tocsr()
        object.__setattr__(self, "_matrix", matrix)
        object.__setattr__(self, "_tree", cKDTree(self.positions[:, [0, 2]]))

    @property
    def num_nodes(self) -> int:
        return int(self.positions.shape[0])

    @property
    def num_edges(self) -> int:
        return int(self.edges.shape[0])

    def neighbors(self, i: int) -> tuple[int, ...]:
        """Nodes joined to node ``i`` by an edge."""
        return self.adjacency[i]

    def nearest(self, position: np.ndarray | list[float]) -> int:
        """Index of the viewpoint nearest (in the plane) to ``position [3]``."""
        p = np.asarray(position, dtype=np.float64)
        return int(self._tree.query([p[0], p[2]])[1])

    def distances_from(self, i: int) -> np.ndarray:
        """``[N]`` float64: shortest graph distance in metres from node ``i`` to every node."""
        return dijkstra(self._matrix, directed=False, indices=i)

    def shortest_path(self, i: int, j: int) -> list[int]:
        """Nodes from ``i`` to ``j`` along the shortest path by edge length (Dijkstra); empty if
        ``j`` cannot be reached."""
        _, pred = dijkstra(self._matrix, directed=False, indices=i, return_predecessors=True)
        if i != j and pred[j] < 0:
            return []
        path = [j]
        while path[-1] != i:
            path.append(int(pred[path[-1]]))
        return path[::-1]

    def path_length(self, nodes: list[int]) -> float:
        """Planar length in metres of the polyline through ``nodes``."""
        pts = self.positions[nodes][:, [0, 2]]
        return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()) if len(nodes) > 1 else 0.0


def _required_viewpoints(
    navigator: Navigator, layout: HouseLayout | None, config: ViewpointGraphConfig
) -> tuple[list[np.ndarray], list[str]]:
    """Door and room centres snapped onto the navigable area: ``(positions, kinds)``."""
    positions: list[np.ndarray] = []
    kinds: list[str] = []
    if layout is None:
        return positions, kinds
    y = navigator.floor_y
    if config.include_doors:
        for door in layout.doors:
            point = np.array([door.center_xz[0], y, door.center_xz[1]])
            if navigator.is_navigable(point):
                snapped, off = point, 0.0
            else:
                snapped, off = navigator.nearest_navigable(point)
            if off <= config.snap_radius_m:
                positions.append(snapped)
                kinds.append(KIND_DOOR)
    if config.include_rooms:
        clear = navigator.clearance_m() + navigator.config.agent_radius_m
        for room in layout.rooms:
            point = np.array([room.center_xz[0], y, room.center_xz[1]])
            snapped = _snap_with_clearance(navigator, point, clear, config.min_clearance_m)
            if snapped is not None and _planar(snapped - point) <= 0.5 * min(room.size_xz):
                positions.append(snapped)
                kinds.append(KIND_ROOM)
    return _dedupe(positions, kinds, config.min_clearance_m)


def _dedupe(
    positions: list[np.ndarray], kinds: list[str], min_gap_m: float
) -> tuple[list[np.ndarray], list[str]]:
    """Drop required viewpoints closer than ``min_gap_m`` to an earlier one."""
    kept_p: list[np.ndarray] = []
    kept_k: list[str] = []
    for p, k in zip(positions, kinds, strict=True):
        if all(_planar(p - q) >= min_gap_m for q in kept_p):
            kept_p.append(p)
            kept_k.append(k)
    return kept_p, kept_k


def _planar(v: np.ndarray) -> float:
    return float(np.hypot(v[0], v[2]))


def _snap_with_clearance(
    navigator: Navigator, point: np.ndarray, clearance: np.ndarray, min_clearance_m: float
) -> np.ndarray | None:
    """The centre of the cell nearest ``point [3]`` whose clearance (metres) is at least
    ``min_clearance_m``, or failing that the nearest navigable cell; ``None`` if there is none."""
    grid = navigator.grid
    good = np.argwhere(clearance >= min_clearance_m)
    if good.size == 0:
        good = np.argwhere(grid.navigable)
    if good.size == 0:
        return None
    centres = grid.to_xz(good)
    k = int(np.argmin(np.linalg.norm(centres - point[[0, 2]], axis=1)))
    return np.array([centres[k, 0], grid.floor_y, centres[k, 1]])


def _poisson_disk(
    navigator: Navigator,
    candidates: np.ndarray,
    fixed_xz: np.ndarray,
    radius_m: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """Maximal Poisson-disk sample ``[M, 2]`` (x, z) of the ``candidates`` ``[Nz, Nx]`` bool cells:
    visits them in random order and keeps a cell when no kept point (nor any of ``fixed_xz``) is
    within ``radius_m``; each kept point clears a disk of cells around it."""
    grid = navigator.grid
    cell = grid.cell_m
    available = candidates.copy()
    r_cells = int(np.ceil(radius_m / cell))
    offsets = np.arange(-r_cells, r_cells + 1)
    di, dj = np.meshgrid(offsets, offsets, indexing="ij")
    disk_i, disk_j = (
        di[di**2 + dj**2 < (radius_m / cell) ** 2],
        dj[di**2 + dj**2 < (radius_m / cell) ** 2],
    )
    nz, nx = available.shape

    def clear_around(i: int, j: int) -> None:
        ii, jj = disk_i + i, disk_j + j
        keep = (ii >= 0) & (ii < nz) & (jj >= 0) & (jj < nx)
        available[ii[keep], jj[keep]] = False

    for i, j in grid.to_cell(fixed_xz).reshape(-1, 2):
        clear_around(int(i), int(j))
    order = np.flatnonzero(candidates)
    rng.shuffle(order)
    kept = []
    for flat in order:
        i, j = divmod(int(flat), nx)
        if available[i, j]:
            kept.append((i, j))
            clear_around(i, j)
    if not kept:
        return np.zeros((0, 2))
    return grid.to_xz(np.array(kept))


def _sees_any(navigator: Navigator, point: np.ndarray, targets: np.ndarray) -> bool:
    """Whether the planar ``point`` has a navigable straight segment to one of ``targets``."""
    y = navigator.floor_y
    return any(navigator.line_of_sight([point[0], y, point[1]], [t[0], y, t[1]]) for t in targets)


def _clear_edges(navigator: Navigator, xz: np.ndarray, max_edge_m: float) -> np.ndarray:
    """``[E, 2]`` pairs ``i < j`` at most ``max_edge_m`` apart with a navigable straight segment."""
    if len(xz) < 2:
        return np.zeros((0, 2), np.int64)
    pairs = cKDTree(xz).query_pairs(max_edge_m, output_type="ndarray")
    y = navigator.floor_y
    points = np.stack([xz[:, 0], np.full(len(xz), y), xz[:, 1]], axis=1)
    keep = [navigator.line_of_sight(points[i], points[j]) for i, j in pairs]
    return pairs[np.asarray(keep, bool)].astype(np.int64) if len(pairs) else pairs


def _bridge(
    navigator: Navigator,
    xz: np.ndarray,
    labels: np.ndarray,
    main: int,
    config: ViewpointGraphConfig,
) -> np.ndarray | None:
    """Extra viewpoints ``[K, 2]`` joining the nearest pair of viewpoints of part ``main`` and
    another part it can reach (see ``_hops``), or ``None`` when no other part can be reached."""
    inside = np.flatnonzero(labels == main)
    outside = np.flatnonzero(labels != main)
    dist, idx = cKDTree(xz[inside]).query(xz[outside])
    y = navigator.floor_y
    for k in np.argsort(dist, kind="stable"):
        a, b = xz[inside[idx[k]]], xz[outside[k]]
        if not np.isfinite(navigator.geodesic_distance([a[0], y, a[1]], [b[0], y, b[1]])):
            continue
        return _hops(navigator, a, b, xz[outside], config)
    return None


def _hops(
    navigator: Navigator,
    a: np.ndarray,
    b: np.ndarray,
    others: np.ndarray,
    config: ViewpointGraphConfig,
) -> np.ndarray:
    """Viewpoints ``[K, 2]`` leading from ``a`` toward ``b`` (planar, reachable from each other):
    from each one, the cell within ``spacing_m`` in straight sight, clear by ``min_clearance_m``
    where possible, that is geodesically nearest to ``b`` (so a doorway gets a viewpoint in its
    open middle, not on its jamb); the last one sees one of ``others [M, 2]`` (the viewpoints of
    the parts to join) within ``max_edge_m``."""
    grid = navigator.grid
    y = grid.floor_y
    field = navigator.geodesic_field([b[0], y, b[1]])
    clearance = navigator.clearance_m() + navigator.config.agent_radius_m
    cells = np.argwhere(np.isfinite(field))
    clear = clearance[cells[:, 0], cells[:, 1]] >= config.min_clearance_m
    centres = grid.to_xz(cells)
    values = field[cells[:, 0], cells[:, 1]]
    hops: list[np.ndarray] = []
    anchor = a
    tree = cKDTree(others)
    for _ in range(10_000):
        if hops and _sees_any(
            navigator, anchor, others[tree.query_ball_point(anchor, config.max_edge_m)]
        ):
            break
        i, j = grid.to_cell(anchor)
        here = float(field[i, j])
        near = np.linalg.norm(centres - anchor, axis=1) <= config.spacing_m
        better = near & (values < here - grid.cell_m)
        chosen = None
        for pool in (better & clear, better):
            for k in np.flatnonzero(pool)[np.argsort(values[pool], kind="stable")]:
                if navigator.line_of_sight(
                    [anchor[0], y, anchor[1]], [centres[k, 0], y, centres[k, 1]]
                ):
                    chosen = centres[k]
                    break
            if chosen is not None:
                break
        if chosen is None:
            break
        hops.append(chosen)
        anchor = chosen
    return np.array(hops).reshape(-1, 2)


def build_viewpoint_graph(
    navigator: Navigator,
    layout: HouseLayout | None = None,
    config: ViewpointGraphConfig | None = None,
    rng: np.random.Generator | None = None,
    seed: int | None = None,
) -> ViewpointGraph:
    """A connected viewpoint graph over ``navigator``'s navigable area (see the module docstring).

    Deterministic given ``rng`` (or ``seed``; default seed 0). Raises ``ValueError`` if the
    scene has no navigable area.
    """
    config = config or ViewpointGraphConfig()
    if rng is None:
        rng = np.random.default_rng(0 if seed is None else seed)
    if not navigator.grid.navigable.any():
        raise ValueError(f"scene {navigator.name!r} has no navigable area for viewpoints")
    req_positions, req_kinds = _required_viewpoints(navigator, layout, config)
    req_xz = np.array([[p[0], p[2]] for p in req_positions]).reshape(-1, 2)
    clearance = navigator.clearance_m() + navigator.config.agent_radius_m
    candidates = navigator.grid.navigable & (clearance >= config.min_clearance_m)
    sampled = _poisson_disk(
        navigator, candidates, req_xz, config.poisson_radius_factor * config.spacing_m, rng
    )
    xz = np.vstack([req_xz, sampled])
    kinds = list(req_kinds) + [KIND_GRID] * len(sampled)
    if len(xz) == 0:  # nothing clear enough: one viewpoint on the most open cell
        best = np.unravel_index(
            int(np.argmax(clearance * navigator.grid.navigable)), clearance.shape
        )
        xz, kinds = navigator.grid.to_xz(np.array([best])), [KIND_GRID]
    xz, kinds, edges = _connect(navigator, xz, kinds, config)
    return _assemble(navigator, layout, xz, kinds, edges)


def _connect(
    navigator: Navigator, xz: np.ndarray, kinds: list[str], config: ViewpointGraphConfig
) -> tuple[np.ndarray, list[str], np.ndarray]:
    """Edges over ``xz``, bridging parts along geodesic paths until the graph is connected (or
    the rest is unreachable, then dropped). Returns the possibly grown and pruned ``(xz, kinds,
    edges)``."""
    while True:
        edges = _clear_edges(navigator, xz, config.max_edge_m)
        labels = _components(len(xz), edges)
        sizes = np.bincount(labels)
        if len(sizes) == 1:
            return xz, kinds, edges
        main = int(np.argmax(sizes))
        extra = _bridge(navigator, xz, labels, main, config)
        if extra is None or len(extra) == 0:  # the rest is unreachable: keep the main part
            keep = np.flatnonzero(labels == main)
            remap = -np.ones(len(xz), np.int64)
            remap[keep] = np.arange(len(keep))
            edges = remap[edges]
            edges = edges[(edges >= 0).all(axis=1)]
            return xz[keep], [kinds[k] for k in keep], edges
        xz = np.vstack([xz, extra])
        kinds = kinds + [KIND_GRID] * len(extra)


def _components(n: int, edges: np.ndarray) -> np.ndarray:
    """``[n]`` connected-component label of every node."""
    graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1]


def _assemble(
    navigator: Navigator,
    layout: HouseLayout | None,
    xz: np.ndarray,
    kinds: list[str],
    edges: np.ndarray,
) -> ViewpointGraph:
    positions = np.stack([xz[:, 0], np.full(len(xz), navigator.floor_y), xz[:, 1]], axis=1)
    room_of = np.full(len(xz), -1, np.int64)
    if layout is not None:
        for k, (x, z) in enumerate(xz):
            room = layout.room_at(float(x), float(z))
            room_of[k] = -1 if room is None else room.index
    edges = np.sort(edges, axis=1).reshape(-1, 2).astype(np.int64)
    lengths = np.linalg.norm(xz[edges[:, 0]] - xz[edges[:, 1]], axis=1)
    neighbours: list[list[int]] = [[] for _ in range(len(xz))]
    for i, j in edges:
        neighbours[int(i)].append(int(j))
        neighbours[int(j)].append(int(i))
    return ViewpointGraph(
        positions=positions,
        kinds=np.array(kinds, dtype=str),
        room_of=room_of,
        edges=edges,
        edge_lengths=lengths,
        adjacency=tuple(tuple(sorted(n)) for n in neighbours),
    )
