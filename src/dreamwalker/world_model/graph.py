"""The environment graph (EG) of the paper's world model (section 3.1, eq. 1-2), as a persistent
(immutable, structurally shared) value that the planner can branch thousands of times.

Frames and units
----------------
Positions are planar ``(x, z)`` metres in the **start frame** (``StartFrame``): origin at the
episode's start position, rotated so the start heading is local heading 0. Apart from that the
local frame is the world's (DESIGN.md): local ``-z`` is "ahead at the start", headings are
counter-clockwise seen from above, so local ``-x`` is "to the left at the start". The paper sets
the start point's coordinate to ``(0, 0)``; this frame also removes the start heading, so a
learned ``F_d`` sees the same graph whatever way the episode started.

Nodes and edges
---------------
A node is either a **visited** waypoint (position where the agent stood, local heading at the
visit, panorama feature ``[D]`` float32, and whether the visit was *imagined* by the world model
rather than really observed) or a **candidate** waypoint (position predicted by the waypoint
predictor, the visited node(s) that predicted it and, when the caller gives one, a feature
``[D]`` of what the first predictor saw in its direction; see ``perception.node_features``). The paper's EG lists only visited
waypoints as nodes; candidates are kept here too, because they are the planner's actions and
``F_d`` scores them (the rollout policy is a softmax over ``F_d`` of the candidates), while
``D(s)`` (eq. 8) takes its minimum over the visited nodes only (``visited_mask``).

Ids are dense ``0 .. num_nodes - 1`` in creation order and never change; the start is node 0.

Edges are undirected. The paper says an edge ``u-v`` exists when u and v are "detected as valid
in the waypoint prediction heatmap of each other", i.e. mutual detection. Mutual detection
cannot be tested for candidates (which have no heatmap of their own) and would often cut the
walked path out of the graph (the heatmap at v need not contain the spot the agent came from).
So this module uses **one-sided detection**: it is enough that one of the two predicted the
other. Concretely, when visited node u predicts a waypoint at local position c:

- if an existing node v (visited or candidate, other than u) lies within
  ``GraphConfig.merge_radius_m`` of c (the nearest one if several), the prediction is merged into
  v: the edge ``u-v`` is added (once) and, if v is a candidate, u joins its predictors; no node is
  added;
- if the nearest node within the radius is u itself, the prediction is dropped (no self loops);
- otherwise a new candidate node is added at c with predictor u, the edge ``u-c`` and the
  prediction's feature, if any (a merged prediction keeps the existing node's feature).

Predictions of one visit are processed in order, so two close predictions of the same visit
merge into one candidate. Visiting a candidate turns it into a visited node that keeps its id,
its edges and its predictors; its position moves to where the agent actually stands (the move
does not trigger a merge with other nodes; edge features always use current positions). Nodes
are never removed and never merged after the fact.

Edge features (eq. 2) are ``(cos theta, sin theta, distance_m)`` for each directed edge u -> v,
where ``theta`` is the **local heading that faces from u toward v** (``atan2(-dx, -dz)`` with
``(dx, dz) = p_v - p_u``): 0 when v lies straight ahead of the start heading (local -z), +pi/2
when v lies to the left of it (local -x), counter-clockwise positive like every heading in the
project. The paper's third component is written ``p_u - p_v`` and called a distance; it is the
planar Euclidean distance here (a scalar, so ``e_uv`` has 3 entries as the paper's GAT expects).
For coincident endpoints ``theta`` is taken as 0.

Structural sharing
------------------
A graph never changes after construction. ``visit`` returns a new graph that shares all
untouched data with its parent: nodes, adjacency lists, the edge list and a spatial hash for the
merge test are *persistent vectors* (tries of 16-wide tuples), so a visit copies only the
O(log16 N) tuples on the paths to the entries it changes or appends, plus the new records. A
node's feature array is stored once (read-only) and shared by every descendant graph. The
arrays ``F_d`` needs (``positions``, ``features``, ``edge_index``, ``edge_features``, ...) are
built on first use and cached per graph, read-only, so one parent's arrays serve all the
children that look at it and no child can alter them.
"""

from __future__ import annotations

import heapq
import math
import operator
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..geometry import wrap_angle
from ..perception.heatmap import Waypoint, waypoint_position
from .persistent_vector import PersistentVector

# --------------------------------------------------------------------------------------------
# Frame and configuration.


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


@dataclass(frozen=True)
class GraphConfig:
    """Environment graph settings.

    merge_radius_m: a predicted waypoint within this planar distance (inclusive) of an existing
        node merges into it (0 disables merging).
    spatial_buckets: size of the spatial hash used for the merge test (a fixed table of buckets
        over a grid of ``2 * merge_radius_m`` cells). More buckets than nodes keeps it O(1).
    """

    merge_radius_m: float = 0.5
    spatial_buckets: int = 256

    def __post_init__(self) -> None:
        if not self.merge_radius_m >= 0.0:
            raise ValueError(f"merge_radius_m must be >= 0, got {self.merge_radius_m}")
        if self.spatial_buckets < 1:
            raise ValueError(f"spatial_buckets must be >= 1, got {self.spatial_buckets}")


class GraphArrays(NamedTuple):
    """The arrays a graph network (``F_d``) reads, all read-only; N nodes, E directed edges."""

    positions: np.ndarray
    """[N, 2] float64 local (x, z) metres."""
    visited_mask: np.ndarray
    """[N] bool: visited (True) or candidate (False)."""
    features: np.ndarray
    """[N, D] float32: visited nodes' panorama features; candidates' directional features where
    they were given, else zero rows."""
    edge_index: np.ndarray
    """[2, E] int64 (source, target), both directions of every undirected edge."""
    edge_features: np.ndarray
    """[E, 3] float32 (cos theta, sin theta, distance_m)."""


class _Node(NamedTuple):
    x: float
    z: float
    heading: float  # local rad; nan for candidates
    feature: np.ndarray | None  # read-only float32 [D]; None for a candidate without one
    visited: bool
    imagined: bool
    predictors: tuple[int, ...]


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


# --------------------------------------------------------------------------------------------
# The graph.


class EnvironmentGraph:
    """An immutable environment graph in a ``StartFrame``; build one with ``start`` and grow it
    with ``visit`` (which returns a new graph). See the module docstring for the rules."""

    __slots__ = (
        "_frame",
        "_config",
        "_nodes",
        "_adjacency",
        "_edges",
        "_buckets",
        "_num_visited",
        "_feature_dim",
        "_current",
        "_cache",
    )

    def __init__(
        self,
        frame: StartFrame,
        config: GraphConfig,
        nodes: PersistentVector,
        adjacency: PersistentVector,
        edges: PersistentVector,
        buckets: PersistentVector,
        num_visited: int,
        feature_dim: int,
        current: int,
    ) -> None:
        """Internal: use ``EnvironmentGraph.start`` and ``visit``."""
        self._frame = frame
        self._config = config
        self._nodes = nodes
        self._adjacency = adjacency
        self._edges = edges
        self._buckets = buckets
        self._num_visited = num_visited
        self._feature_dim = feature_dim
        self._current = current
        self._cache: dict[str, object] = {}

    # ---- construction ------------------------------------------------------------------------

    @classmethod
    def start(
        cls,
        frame: StartFrame,
        feature,
        candidates: Sequence[Waypoint],
        heading_world: float,
        config: GraphConfig | None = None,
        candidate_features=None,
    ) -> EnvironmentGraph:
        """The graph at the start of an episode: visited node 0 at local ``(0, 0)`` (the frame's
        origin) with ``feature`` ``[D]`` and heading ``heading_world`` (world rad), plus the
        candidates ``Waypoint`` s predicted there (with ``candidate_features`` ``[K, D]``, one
        row per candidate, if given)."""
        config = config or GraphConfig()
        feat = _as_feature(feature, None)
        heading = float(frame.heading_to_local(heading_world))
        root = _Node(0.0, 0.0, heading, feat, True, False, ())
        buckets = PersistentVector().updated(dict.fromkeys(range(config.spatial_buckets), ()))
        base = cls(
            frame,
            config,
            PersistentVector(),
            PersistentVector(),
            PersistentVector(),
            buckets,
            0,
            feat.shape[0],
            0,
        )
        txn = _Transaction(base)
        txn.add_node(root)
        txn.add_candidates(
            0,
            np.array(frame.origin_xz),
            heading_world,
            candidates,
            _as_candidate_features(candidate_features, len(candidates), feat.shape[0]),
        )
        return txn.commit(num_visited=1, current=0)

    def visit(
        self,
        node: int | None,
        world_xz,
        heading_world: float,
        feature,
        candidates: Sequence[Waypoint],
        imagined: bool = False,
        *,
        came_from: int | None = None,
        candidate_features=None,
    ) -> tuple[EnvironmentGraph, int]:
        """A new graph in which the agent (really, or in imagination with ``imagined=True``)
        stands at ``world_xz`` (world ``(x, z)`` metres) facing ``heading_world`` (world rad),
        observed ``feature`` ``[D]`` there and predicted ``candidates``; returns
        ``(graph, id of the visited node)``. ``self`` is unchanged.

        ``node`` names the node reached:

        - a candidate id: it becomes visited (same id, same edges), moved to ``world_xz``;
        - a visited id (a revisit): the node keeps its position, heading and feature, except that
          a real visit replaces an imagined node's heading and feature (and clears ``imagined``);
        - ``None``: the nearest node within the merge radius of ``world_xz`` is taken as ``node``
          (as above); with none there, a new visited node is added and joined by an edge to
          ``came_from`` or, if that is not given, to the nearest visited node (Euclidean) — the
          best guess at where the agent came from. That search is O(N); the others are not.

        ``came_from`` (a node id), when given, also ensures an edge between it and the reached
        node. Candidates are placed with ``waypoint_position`` at the visit's world pose and
        merged by the rules in the module docstring, with the reached node as their predictor;
        ``candidate_features`` ``[K, D]`` (optional) gives new candidate nodes their features.
        """
        feat = _as_feature(feature, self._feature_dim)
        world_xz = _as_xz(world_xz)
        node = None if node is None else operator.index(node)
        came_from = None if came_from is None else operator.index(came_from)
        imagined = bool(imagined)
        px, pz = self._frame._point_to_local(float(world_xz[0]), float(world_xz[1]))
        heading = self._frame._heading_to_local_float(heading_world)
        if node is not None:
            self._check_id(node)
        if came_from is not None:
            self._check_id(came_from)
        txn = _Transaction(self)
        num_visited = self._num_visited
        if node is None:
            node = txn.nearest(px, pz)
        if node is None:
            link = came_from if came_from is not None else self._nearest_visited(px, pz)
            reached = txn.add_node(_Node(px, pz, heading, feat, True, imagined, ()))
            txn.add_edge(link, reached)
            num_visited += 1
        else:
            record = txn.get(node)
            if not record.visited:
                txn.move(node, px, pz)
                txn.set(
                    node,
                    record._replace(
                        x=px, z=pz, heading=heading, feature=feat, visited=True, imagined=imagined
                    ),
                )
                num_visited += 1
            elif record.imagined and not imagined:
                txn.set(node, record._replace(heading=heading, feature=feat, imagined=False))
            reached = node
        if came_from is not None and came_from != reached:
            txn.add_edge(came_from, reached)
        txn.add_candidates(
            reached,
            world_xz,
            heading_world,
            candidates,
            _as_candidate_features(candidate_features, len(candidates), self._feature_dim),
        )
        return txn.commit(num_visited=num_visited, current=reached), reached

    # ---- scalar views -----------------------------------------------------------------------

    @property
    def frame(self) -> StartFrame:
        return self._frame

    @property
    def config(self) -> GraphConfig:
        return self._config

    @property
    def num_nodes(self) -> int:
        """Visited plus candidate nodes."""
        return len(self._nodes)

    @property
    def num_visited(self) -> int:
        return self._num_visited

    @property
    def num_edges(self) -> int:
        """Undirected edges (``edge_index`` has twice as many columns)."""
        return len(self._edges)

    @property
    def feature_dim(self) -> int:
        """D, the length of every node feature."""
        return self._feature_dim

    @property
    def current(self) -> int:
        """The node the agent reached last (0 at the start)."""
        return self._current

    def is_visited(self, i: int) -> bool:
        return self._node(i).visited

    def is_imagined(self, i: int) -> bool:
        """True for a node visited only in imagination (False for real visits and candidates)."""
        return self._node(i).imagined

    def position(self, i: int) -> np.ndarray:
        """Local ``(x, z)`` ``[2]`` float64 metres of node ``i``."""
        record = self._node(i)
        return np.array([record.x, record.z])

    def world_position(self, i: int) -> np.ndarray:
        """World ``(x, z)`` ``[2]`` float64 metres of node ``i``."""
        return self._frame.to_world(self.position(i))

    def heading(self, i: int) -> float:
        """Local heading (rad) of the visit at node ``i``; nan for a candidate."""
        return self._node(i).heading

    def feature(self, i: int) -> np.ndarray | None:
        """Read-only feature ``[D]`` float32 of node ``i``: a visited node's panorama feature, a
        candidate's directional feature, or None for a candidate given none."""
        return self._node(i).feature

    def predictors(self, i: int) -> tuple[int, ...]:
        """The visited nodes whose predictions created or merged into node ``i`` while it was a
        candidate (empty for the start and for new nodes added by ``visit(None, ...)``)."""
        return self._node(i).predictors

    def neighbours(self, i: int) -> tuple[int, ...]:
        """Ids adjacent to node ``i``, in the order the edges were made."""
        self._check_id(i)
        return self._adjacency[i]

    def has_edge(self, u: int, v: int) -> bool:
        return v in self.neighbours(u)

    def edge_length(self, u: int, v: int) -> float:
        """Planar distance (m) between nodes ``u`` and ``v`` (edge or not)."""
        a, b = self._node(u), self._node(v)
        return math.hypot(b.x - a.x, b.z - a.z)

    # ---- array views (cached, read-only) ----------------------------------------------------

    @property
    def visited_ids(self) -> tuple[int, ...]:
        """Ids of the visited nodes, ascending."""
        return self._cached("visited_ids", self._build_ids)[0]

    @property
    def candidate_ids(self) -> tuple[int, ...]:
        """Ids of the candidate (unvisited) nodes, ascending."""
        return self._cached("visited_ids", self._build_ids)[1]

    @property
    def positions(self) -> np.ndarray:
        """``[N, 2]`` float64 local ``(x, z)`` metres."""
        return self._cached("positions", self._build_positions)

    @property
    def visited_mask(self) -> np.ndarray:
        """``[N]`` bool, True for visited nodes."""
        return self._cached("visited_mask", lambda: self._build_flags("visited"))

    @property
    def imagined_mask(self) -> np.ndarray:
        """``[N]`` bool, True for nodes visited only in imagination."""
        return self._cached("imagined_mask", lambda: self._build_flags("imagined"))

    @property
    def headings(self) -> np.ndarray:
        """``[N]`` float64 local headings (rad) of the visits; nan for candidates."""
        return self._cached(
            "headings",
            lambda: _readonly(np.array([r.heading for r in self._records()], dtype=np.float64)),
        )

    @property
    def features(self) -> np.ndarray:
        """``[N, D]`` float32 node features (eq. 1), zero rows for candidates."""
        return self._cached("features", self._build_features)

    @property
    def edge_index(self) -> np.ndarray:
        """``[2, 2 * num_edges]`` int64: column ``2k`` is the k-th undirected edge ``u -> v`` (in
        creation order), column ``2k + 1`` the same edge ``v -> u``."""
        return self._cached("edge_index", self._build_edge_index)

    @property
    def edge_features(self) -> np.ndarray:
        """``[2 * num_edges, 3]`` float32 ``(cos theta, sin theta, distance_m)`` per column of
        ``edge_index`` (eq. 2; theta as in the module docstring)."""
        return self._cached("edge_features", self._build_edge_features)

    def arrays(self) -> GraphArrays:
        """All the arrays ``F_d`` reads, as one tuple."""
        return GraphArrays(
            self.positions, self.visited_mask, self.features, self.edge_index, self.edge_features
        )

    # ---- paths --------------------------------------------------------------------------------

    def shortest_path(self, a: int, b: int) -> list[int]:
        """Shortest node path ``[a, ..., b]`` by summed edge lengths (Dijkstra), or ``[]`` if
        there is none. Walking goes through visited nodes: every node strictly between ``a`` and
        ``b`` is visited, while ``a`` and ``b`` themselves may be candidates."""
        self._check_id(a)
        self._check_id(b)
        if a == b:
            return [a]
        best = {a: 0.0}
        previous: dict[int, int] = {}
        heap = [(0.0, a)]
        done: set[int] = set()
        while heap:
            dist, u = heapq.heappop(heap)
            if u in done:
                continue
            if u == b:
                break
            done.add(u)
            if u != a and not self._nodes[u].visited:
                continue  # a candidate can end a path, not pass one on
            pu = self._nodes[u]
            for v in self._adjacency[u]:
                if v in done:
                    continue
                pv = self._nodes[v]
                nd = dist + math.hypot(pv.x - pu.x, pv.z - pu.z)
                if nd < best.get(v, math.inf):
                    best[v] = nd
                    previous[v] = u
                    heapq.heappush(heap, (nd, v))
        if b not in previous:
            return []
        path = [b]
        while path[-1] != a:
            path.append(previous[path[-1]])
        return path[::-1]

    def path_length(self, nodes: Iterable[int]) -> float:
        """Length (m) of the polyline through the nodes' positions (0 for fewer than two nodes);
        consecutive nodes need not share an edge."""
        total, last = 0.0, None
        for i in nodes:
            record = self._node(i)
            if last is not None:
                total += math.hypot(record.x - last.x, record.z - last.z)
            last = record
        return total

    # ---- copying ----------------------------------------------------------------------------

    def __copy__(self) -> EnvironmentGraph:
        return self

    def __getstate__(self) -> dict:
        """Pickled without the array cache (rebuilt on demand)."""
        return {name: getattr(self, name) for name in self.__slots__ if name != "_cache"}

    def __setstate__(self, state: dict) -> None:
        for name, value in state.items():
            object.__setattr__(self, name, value)
        self._cache = {}
        for record in self._nodes.to_list():  # unpickled arrays come back writable
            if record.feature is not None:
                record.feature.setflags(write=False)

    def __deepcopy__(self, memo) -> EnvironmentGraph:
        return self

    def __repr__(self) -> str:
        return (
            f"EnvironmentGraph(nodes={self.num_nodes}, visited={self.num_visited}, "
            f"edges={self.num_edges}, feature_dim={self.feature_dim}, current={self.current})"
        )

    # ---- internals ----------------------------------------------------------------------------

    def _check_id(self, i: int) -> None:
        if not 0 <= i < len(self._nodes):
            raise IndexError(f"node {i} is not in a graph of {len(self._nodes)} nodes")

    def _node(self, i: int) -> _Node:
        self._check_id(i)
        return self._nodes[i]

    def _cached(self, key: str, build):
        value = self._cache.get(key)
        if value is None:
            value = build()
            self._cache[key] = value
        return value

    def _records(self) -> list[_Node]:
        return self._cached("records", self._nodes.to_list)

    def _build_ids(self) -> tuple[tuple[int, ...], tuple[int, ...]]:
        records = self._records()
        visited = tuple(i for i, r in enumerate(records) if r.visited)
        candidates = tuple(i for i, r in enumerate(records) if not r.visited)
        return visited, candidates

    def _build_positions(self) -> np.ndarray:
        records = self._records()
        xz = np.array([(r.x, r.z) for r in records], dtype=np.float64)
        return _readonly(xz.reshape(len(records), 2))

    def _build_flags(self, name: str) -> np.ndarray:
        records = self._records()
        return _readonly(
            np.fromiter((getattr(r, name) for r in records), dtype=bool, count=len(records))
        )

    def _build_features(self) -> np.ndarray:
        records = self._records()
        out = np.zeros((len(records), self._feature_dim), dtype=np.float32)
        rows = [i for i, r in enumerate(records) if r.feature is not None]
        if rows and self._feature_dim:
            out[list(rows)] = np.stack([records[i].feature for i in rows])
        return _readonly(out)

    def _edge_pairs(self) -> np.ndarray:
        """``[num_edges, 2]`` int64 undirected edges (u, v) in creation order."""
        return self._cached(
            "edge_pairs",
            lambda: np.array(self._edges.to_list(), dtype=np.int64).reshape(len(self._edges), 2),
        )

    def _build_edge_index(self) -> np.ndarray:
        pairs = self._edge_pairs()
        out = np.empty((2, 2 * len(pairs)), dtype=np.int64)
        out[:, 0::2] = pairs.T
        out[:, 1::2] = pairs[:, ::-1].T
        return _readonly(out)

    def _build_edge_features(self) -> np.ndarray:
        pairs, positions = self._edge_pairs(), self.positions
        delta = positions[pairs[:, 1]] - positions[pairs[:, 0]]
        distance = np.sqrt(np.einsum("ij,ij->i", delta, delta))
        inverse = np.divide(1.0, distance, out=np.zeros_like(distance), where=distance > 0.0)
        out = np.empty((2 * len(pairs), 3), dtype=np.float32)
        out[0::2, 0] = -delta[:, 1] * inverse  # cos theta of u -> v
        out[0::2, 1] = -delta[:, 0] * inverse  # sin theta of u -> v
        out[1::2, :2] = -out[0::2, :2]  # v -> u faces the other way
        out[0::2, 2] = out[1::2, 2] = distance
        coincident = np.repeat(distance == 0.0, 2)
        if coincident.any():
            out[coincident, 0], out[coincident, 1] = 1.0, 0.0
        return _readonly(out)

    def _nearest_visited(self, x: float, z: float) -> int:
        positions = self.positions
        d2 = (positions[:, 0] - x) ** 2 + (positions[:, 1] - z) ** 2
        d2 = np.where(self.visited_mask, d2, np.inf)
        return int(np.argmin(d2))


def _as_xz(world_xz) -> np.ndarray:
    """``world_xz`` as a float64 ``[2]`` array ``(x, z)``."""
    array = np.asarray(world_xz, dtype=np.float64)
    if array.shape != (2,):
        raise ValueError(f"world_xz must be a planar (x, z) [2], got shape {array.shape}")
    return array


def _as_feature(feature, dim: int | None) -> np.ndarray:
    """``feature`` as a read-only float32 ``[D]`` array. A read-only, C-contiguous float32 array
    is kept as it is (so one imagined feature can be shared by many graphs without copies; its
    owner must not change it); anything else is copied."""
    array = np.asarray(feature)
    if array.ndim != 1:
        raise ValueError(f"a node feature must be 1-D [D], got shape {array.shape}")
    if dim is not None and array.shape[0] != dim:
        raise ValueError(f"this graph's features have D={dim}, got {array.shape[0]}")
    if array.dtype != np.float32 or array.flags.writeable or not array.flags.c_contiguous:
        array = np.array(array, dtype=np.float32, order="C")
        array.setflags(write=False)
    return array


def _as_candidate_features(features, count: int, dim: int) -> list[np.ndarray] | None:
    """``[K, D]`` candidate features as ``K`` read-only ``[D]`` rows (or None when not given)."""
    if features is None:
        return None
    array = np.asarray(features, dtype=np.float32)
    if array.shape != (count, dim):
        raise ValueError(
            f"candidate_features must be [{count}, {dim}] (one row per candidate), got "
            f"shape {array.shape}"
        )
    rows = np.array(array, dtype=np.float32, order="C")
    rows.setflags(write=False)
    return list(rows)


class _Transaction:
    """The changes of one ``visit`` gathered over a base graph, committed as one new graph.

    The spatial hash maps a bucket (of a ``2 * merge_radius_m`` grid cell) to a tuple of
    ``(id, x, z)`` entries, so the merge test reads no node records."""

    __slots__ = ("base", "nodes", "adjacency", "edges", "buckets", "size", "radius", "cell", "m")

    def __init__(self, base: EnvironmentGraph) -> None:
        self.base = base
        self.nodes: dict[int, _Node] = {}
        self.adjacency: dict[int, tuple[int, ...]] = {}
        self.edges: list[tuple[int, int]] = []
        self.buckets: dict[int, tuple[tuple[int, float, float], ...]] = {}
        self.size = len(base._nodes)
        self.radius = base._config.merge_radius_m
        self.cell = 2.0 * self.radius if self.radius > 0.0 else 1.0
        self.m = base._config.spatial_buckets

    def get(self, i: int) -> _Node:
        record = self.nodes.get(i)
        return record if record is not None else self.base._nodes[i]

    def set(self, i: int, record: _Node) -> None:
        self.nodes[i] = record

    def neighbours(self, i: int) -> tuple[int, ...]:
        adjacent = self.adjacency.get(i)
        if adjacent is not None:
            return adjacent
        return self.base._adjacency[i]

    def _bucket(self, x: float, z: float) -> int:
        ix, iz = math.floor(x / self.cell), math.floor(z / self.cell)
        return ((ix * 73856093) ^ (iz * 19349663)) % self.m

    def _entries(self, b: int) -> tuple[tuple[int, float, float], ...]:
        entries = self.buckets.get(b)
        return entries if entries is not None else self.base._buckets[b]

    def add_node(self, record: _Node) -> int:
        i = self.size
        self.size += 1
        self.nodes[i] = record
        self.adjacency[i] = ()
        b = self._bucket(record.x, record.z)
        self.buckets[b] = self._entries(b) + ((i, record.x, record.z),)
        return i

    def move(self, i: int, x: float, z: float) -> None:
        """Re-file node ``i`` in the spatial hash at ``(x, z)`` (its record is set separately)."""
        old = self.get(i)
        b_old = self._bucket(old.x, old.z)
        self.buckets[b_old] = tuple(e for e in self._entries(b_old) if e[0] != i)
        b_new = self._bucket(x, z)
        self.buckets[b_new] = self._entries(b_new) + ((i, x, z),)

    def add_edge(self, u: int, v: int) -> None:
        if u == v or v in self.neighbours(u):
            return
        self.adjacency[u] = self.neighbours(u) + (v,)
        self.adjacency[v] = self.neighbours(v) + (u,)
        self.edges.append((u, v))

    def nearest(self, x: float, z: float) -> int | None:
        """The node nearest ``(x, z)`` within the merge radius (lowest id on ties), or None."""
        if self.radius <= 0.0:
            return None
        fx, fz = x / self.cell, z / self.cell
        ix, iz = math.floor(fx), math.floor(fz)
        # A disc of radius cell / 2 overlaps at most two columns and two rows of cells.
        ox = ix - 1 if fx - ix < 0.5 else ix + 1
        oz = iz - 1 if fz - iz < 0.5 else iz + 1
        hx, hox = ix * 73856093, ox * 73856093
        hz, hoz = iz * 19349663, oz * 19349663
        m, changed, stored = self.m, self.buckets, self.base._buckets
        buckets = {(hx ^ hz) % m, (hox ^ hz) % m, (hx ^ hoz) % m, (hox ^ hoz) % m}
        best, best_d2 = None, self.radius * self.radius
        for b in buckets:
            entries = changed.get(b)
            if entries is None:
                entries = stored[b]
            for i, ex, ez in entries:
                d2 = (ex - x) * (ex - x) + (ez - z) * (ez - z)
                if d2 < best_d2 or (d2 == best_d2 and (best is None or i < best)):
                    best, best_d2 = i, d2
        return best

    def add_candidates(
        self,
        reached: int,
        world_xz,
        heading_world: float,
        candidates: Sequence[Waypoint],
        features: list[np.ndarray] | None = None,
    ) -> None:
        if not candidates:
            return
        frame = self.base._frame
        for k, w in enumerate(candidates):
            # One predicted waypoint: merge it into a node near it, or add it as a candidate.
            wx, wz = waypoint_position(world_xz, heading_world, w.angle_rad, w.distance_m).tolist()
            cx, cz = frame._point_to_local(wx, wz)
            v = self.nearest(cx, cz)
            if v == reached:
                continue
            if v is None:
                feature = None if features is None else features[k]
                c = self.add_node(_Node(cx, cz, math.nan, feature, False, False, (reached,)))
                self.add_edge(reached, c)
                continue
            self.add_edge(reached, v)
            record = self.get(v)
            if not record.visited and reached not in record.predictors:
                self.set(v, record._replace(predictors=record.predictors + (reached,)))

    def commit(self, num_visited: int, current: int) -> EnvironmentGraph:
        base = self.base
        start = len(base._edges)
        return EnvironmentGraph(
            base._frame,
            base._config,
            base._nodes.updated(self.nodes),
            base._adjacency.updated(self.adjacency),
            base._edges.updated({start + k: e for k, e in enumerate(self.edges)}),
            base._buckets.updated(self.buckets),
            num_visited,
            base._feature_dim,
            current,
        )


__all__ = ["EnvironmentGraph", "GraphArrays", "GraphConfig", "StartFrame"]
