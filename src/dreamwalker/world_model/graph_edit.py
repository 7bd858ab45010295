"""How one visit changes an environment graph (``world_model.graph``).

A graph keeps its nodes, adjacency lists, undirected edges and a spatial hash (for the merge
test) in persistent vectors: ``GraphParts``. ``GraphEdit`` gathers the changes of one
``EnvironmentGraph.start`` or ``visit`` over those parts (new and changed ``NodeRecord`` s, new
edges, re-filed hash entries) and commits them as new parts that share every untouched tuple
with the old ones. The merge rule (one-sided detection within ``GraphConfig.merge_radius_m``) is
``add_candidates``, described in ``graph``'s docstring. ``as_xz``, ``as_feature`` and
``as_candidate_features`` check and freeze what a caller hands in.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..perception.heatmap import Waypoint, waypoint_position
from .persistent_vector import PersistentVector
from .start_frame import StartFrame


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


class NodeRecord(NamedTuple):
    """One node as the graph stores it; positions and heading in the ``StartFrame``."""

    x: float
    z: float
    heading: float  # local rad; nan for candidates
    feature: np.ndarray | None  # read-only float32 [D]; None for a candidate without one
    visited: bool
    imagined: bool
    predictors: tuple[int, ...]


class GraphParts(NamedTuple):
    """A graph's persistent storage: N nodes, E undirected edges."""

    nodes: PersistentVector
    """[N] ``NodeRecord`` by id."""
    adjacency: PersistentVector
    """[N] tuples of neighbour ids, in the order the edges were made."""
    edges: PersistentVector
    """[E] ``(u, v)`` in creation order."""
    buckets: PersistentVector
    """[GraphConfig.spatial_buckets] tuples of ``(id, x, z)`` entries."""

    @classmethod
    def empty(cls, config: GraphConfig) -> GraphParts:
        """No nodes or edges, and ``config.spatial_buckets`` empty buckets."""
        buckets = PersistentVector().updated(dict.fromkeys(range(config.spatial_buckets), ()))
        return cls(PersistentVector(), PersistentVector(), PersistentVector(), buckets)


def as_xz(world_xz) -> np.ndarray:
    """``world_xz`` as a float64 ``[2]`` array ``(x, z)``."""
    array = np.asarray(world_xz, dtype=np.float64)
    if array.shape != (2,):
        raise ValueError(f"world_xz must be a planar (x, z) [2], got shape {array.shape}")
    return array


def as_feature(feature, dim: int | None) -> np.ndarray:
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


def as_candidate_features(features, count: int, dim: int) -> list[np.ndarray] | None:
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


class GraphEdit:
    """The changes of one ``visit`` gathered over a graph's ``GraphParts``, committed as new parts.

    Reads fall through to ``base`` for whatever this edit has not changed. The spatial hash maps
    a bucket (of a ``2 * merge_radius_m`` grid cell) to a tuple of ``(id, x, z)`` entries, so the
    merge test reads no node records."""

    __slots__ = (
        "base",
        "frame",
        "nodes",
        "adjacency",
        "edges",
        "buckets",
        "size",
        "radius",
        "cell",
        "m",
    )

    def __init__(self, base: GraphParts, frame: StartFrame, config: GraphConfig) -> None:
        self.base = base
        self.frame = frame
        self.nodes: dict[int, NodeRecord] = {}
        self.adjacency: dict[int, tuple[int, ...]] = {}
        self.edges: list[tuple[int, int]] = []
        self.buckets: dict[int, tuple[tuple[int, float, float], ...]] = {}
        self.size = len(base.nodes)
        self.radius = config.merge_radius_m
        self.cell = 2.0 * self.radius if self.radius > 0.0 else 1.0
        self.m = config.spatial_buckets

    def get(self, i: int) -> NodeRecord:
        record = self.nodes.get(i)
        return record if record is not None else self.base.nodes[i]

    def set(self, i: int, record: NodeRecord) -> None:
        self.nodes[i] = record

    def neighbours(self, i: int) -> tuple[int, ...]:
        adjacent = self.adjacency.get(i)
        if adjacent is not None:
            return adjacent
        return self.base.adjacency[i]

    def _bucket(self, x: float, z: float) -> int:
        ix, iz = math.floor(x / self.cell), math.floor(z / self.cell)
        return ((ix * 73856093) ^ (iz * 19349663)) % self.m

    def _entries(self, b: int) -> tuple[tuple[int, float, float], ...]:
        entries = self.buckets.get(b)
        return entries if entries is not None else self.base.buckets[b]

    def add_node(self, record: NodeRecord) -> int:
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
        m, changed, stored = self.m, self.buckets, self.base.buckets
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
        """Place ``candidates`` (predicted at world ``world_xz``, facing ``heading_world``) and
        merge or add each by the rules in ``graph``'s docstring, ``reached`` their predictor."""
        if not candidates:
            return
        frame = self.frame
        for k, w in enumerate(candidates):
            # One predicted waypoint: merge it into a node near it, or add it as a candidate.
            wx, wz = waypoint_position(world_xz, heading_world, w.angle_rad, w.distance_m).tolist()
            cx, cz = frame._point_to_local(wx, wz)
            v = self.nearest(cx, cz)
            if v == reached:
                continue
            if v is None:
                feature = None if features is None else features[k]
                c = self.add_node(NodeRecord(cx, cz, math.nan, feature, False, False, (reached,)))
                self.add_edge(reached, c)
                continue
            self.add_edge(reached, v)
            record = self.get(v)
            if not record.visited and reached not in record.predictors:
                self.set(v, record._replace(predictors=record.predictors + (reached,)))

    def commit(self) -> GraphParts:
        """The edited parts; ``base`` is unchanged and shares every untouched tuple with them."""
        base = self.base
        start = len(base.edges)
        return GraphParts(
            base.nodes.updated(self.nodes),
            base.adjacency.updated(self.adjacency),
            base.edges.updated({start + k: e for k, e in enumerate(self.edges)}),
            base.buckets.updated(self.buckets),
        )


__all__ = [
    "GraphConfig",
    "GraphEdit",
    "GraphParts",
    "NodeRecord",
    "as_candidate_features",
    "as_feature",
    "as_xz",
]
