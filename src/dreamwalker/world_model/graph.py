"""The environment graph (EG) of the paper's world model (section 3.1, eq. 1-2), as a persistent
(immutable, structurally shared) value that the planner can branch thousands of times.

Frames and units
----------------
Positions are planar ``(x, z)`` metres in the **start frame** (``start_frame.StartFrame``):
origin at the episode's start position, rotated so the start heading is local heading 0.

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

Modules
-------
This module is the graph's interface. ``start_frame`` holds the frame, ``graph_edit`` how a
visit changes the stored parts (the merge rule and the spatial hash, and ``GraphConfig``),
``graph_arrays`` the arrays ``F_d`` reads (``GraphArrays``). ``StartFrame``, ``GraphConfig`` and
``GraphArrays`` are importable from here.
"""

from __future__ import annotations

import heapq
import math
import operator
from collections.abc import Iterable, Sequence

import numpy as np

from ..perception.heatmap import Waypoint
from . import graph_arrays
from .graph_arrays import GraphArrays as GraphArrays
from .graph_edit import (
    GraphConfig,
    GraphEdit,
    GraphParts,
    NodeRecord,
    as_candidate_features,
    as_feature,
    as_xz,
)
from .persistent_vector import PersistentVector
from .start_frame import StartFrame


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
        feat = as_feature(feature, None)
        heading = float(frame.heading_to_local(heading_world))
        root = NodeRecord(0.0, 0.0, heading, feat, True, False, ())
        edit = GraphEdit(GraphParts.empty(config), frame, config)
        edit.add_node(root)
        edit.add_candidates(
            0,
            np.array(frame.origin_xz),
            heading_world,
            candidates,
            as_candidate_features(candidate_features, len(candidates), feat.shape[0]),
        )
        return cls(frame, config, *edit.commit(), 1, feat.shape[0], 0)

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
        feat = as_feature(feature, self._feature_dim)
        world_xz = as_xz(world_xz)
        node = None if node is None else operator.index(node)
        came_from = None if came_from is None else operator.index(came_from)
        imagined = bool(imagined)
        px, pz = self._frame._point_to_local(float(world_xz[0]), float(world_xz[1]))
        heading = self._frame._heading_to_local_float(heading_world)
        if node is not None:
            self._check_id(node)
        if came_from is not None:
            self._check_id(came_from)
        edit = GraphEdit(self._parts(), self._frame, self._config)
        num_visited = self._num_visited
        if node is None:
            node = edit.nearest(px, pz)
        if node is None:
            link = came_from if came_from is not None else self._nearest_visited(px, pz)
            reached = edit.add_node(NodeRecord(px, pz, heading, feat, True, imagined, ()))
            edit.add_edge(link, reached)
            num_visited += 1
        else:
            record = edit.get(node)
            if not record.visited:
                edit.move(node, px, pz)
                edit.set(
                    node,
                    record._replace(
                        x=px, z=pz, heading=heading, feature=feat, visited=True, imagined=imagined
                    ),
                )
                num_visited += 1
            elif record.imagined and not imagined:
                edit.set(node, record._replace(heading=heading, feature=feat, imagined=False))
            reached = node
        if came_from is not None and came_from != reached:
            edit.add_edge(came_from, reached)
        edit.add_candidates(
            reached,
            world_xz,
            heading_world,
            candidates,
            as_candidate_features(candidate_features, len(candidates), self._feature_dim),
        )
        graph = EnvironmentGraph(
            self._frame, self._config, *edit.commit(), num_visited, self._feature_dim, reached
        )
        return graph, reached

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
            lambda: graph_arrays.node_headings(self._records()),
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

    def _node(self, i: int) -> NodeRecord:
        self._check_id(i)
        return self._nodes[i]

    def _parts(self) -> GraphParts:
        return GraphParts(self._nodes, self._adjacency, self._edges, self._buckets)

    def _cached(self, key: str, build):
        value = self._cache.get(key)
        if value is None:
            value = build()
            self._cache[key] = value
        return value

    def _records(self) -> list[NodeRecord]:
        return self._cached("records", self._nodes.to_list)

    def _build_ids(self) -> tuple[tuple[int, ...], tuple[int, ...]]:
        return graph_arrays.node_ids(self._records())

    def _build_positions(self) -> np.ndarray:
        return graph_arrays.node_positions(self._records())

    def _build_flags(self, name: str) -> np.ndarray:
        return graph_arrays.node_flags(self._records(), name)

    def _build_features(self) -> np.ndarray:
        return graph_arrays.node_features(self._records(), self._feature_dim)

    def _edge_pairs(self) -> np.ndarray:
        """``[num_edges, 2]`` int64 undirected edges (u, v) in creation order."""
        return self._cached("edge_pairs", lambda: graph_arrays.edge_pairs(self._edges.to_list()))

    def _build_edge_index(self) -> np.ndarray:
        return graph_arrays.edge_index(self._edge_pairs())

    def _build_edge_features(self) -> np.ndarray:
        return graph_arrays.edge_features(self._edge_pairs(), self.positions)

    def _nearest_visited(self, x: float, z: float) -> int:
        positions = self.positions
        d2 = (positions[:, 0] - x) ** 2 + (positions[:, 1] - z) ** 2
        d2 = np.where(self.visited_mask, d2, np.inf)
        return int(np.argmin(d2))


__all__ = ["EnvironmentGraph", "GraphArrays", "GraphConfig", "StartFrame"]
