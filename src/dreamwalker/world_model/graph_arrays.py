"""The arrays a graph network (``F_d``) reads from an environment graph (``GraphArrays``).

Each builder turns the graph's stored records (``graph_edit.NodeRecord`` s, ``(u, v)`` edge
pairs) into one read-only array; ``EnvironmentGraph`` builds each on first use and caches it.
Edge features follow eq. 2 as ``graph``'s docstring describes them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from .graph_edit import NodeRecord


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


def readonly(array: np.ndarray) -> np.ndarray:
    """``array`` itself, made read-only."""
    array.setflags(write=False)
    return array


def node_ids(records: Sequence[NodeRecord]) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """(visited ids, candidate ids), each ascending."""
    visited = tuple(i for i, r in enumerate(records) if r.visited)
    candidates = tuple(i for i, r in enumerate(records) if not r.visited)
    return visited, candidates


def node_positions(records: Sequence[NodeRecord]) -> np.ndarray:
    """``[N, 2]`` float64 local ``(x, z)`` metres."""
    xz = np.array([(r.x, r.z) for r in records], dtype=np.float64)
    return readonly(xz.reshape(len(records), 2))


def node_flags(records: Sequence[NodeRecord], name: str) -> np.ndarray:
    """``[N]`` bool: the records' ``visited`` or ``imagined`` flag."""
    return readonly(
        np.fromiter((getattr(r, name) for r in records), dtype=bool, count=len(records))
    )


def node_headings(records: Sequence[NodeRecord]) -> np.ndarray:
    """``[N]`` float64 local headings (rad); nan for candidates."""
    return readonly(np.array([r.heading for r in records], dtype=np.float64))


def node_features(records: Sequence[NodeRecord], dim: int) -> np.ndarray:
    """``[N, dim]`` float32 node features, zero rows for records without one."""
    out = np.zeros((len(records), dim), dtype=np.float32)
    rows = [i for i, r in enumerate(records) if r.feature is not None]
    if rows and dim:
        out[list(rows)] = np.stack([records[i].feature for i in rows])
    return readonly(out)


def edge_pairs(edges: Sequence[tuple[int, int]]) -> np.ndarray:
    """``[E, 2]`` int64 undirected edges ``(u, v)``, in the order given."""
    return np.array(edges, dtype=np.int64).reshape(len(edges), 2)


def edge_index(pairs: np.ndarray) -> np.ndarray:
    """``[2, 2E]`` int64: column ``2k`` is pair ``k`` as ``u -> v``, column ``2k + 1`` as
    ``v -> u``."""
    out = np.empty((2, 2 * len(pairs)), dtype=np.int64)
    out[:, 0::2] = pairs.T
    out[:, 1::2] = pairs[:, ::-1].T
    return readonly(out)


def edge_features(pairs: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """``[2E, 3]`` float32 ``(cos theta, sin theta, distance_m)`` per column of
    ``edge_index(pairs)``, from ``positions`` ``[N, 2]`` local metres; ``theta`` is the local
    heading facing from source to target, 0 for coincident endpoints."""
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
    return readonly(out)


__all__ = [
    "GraphArrays",
    "edge_features",
    "edge_index",
    "edge_pairs",
    "node_features",
    "node_flags",
    "node_headings",
    "node_ids",
    "node_positions",
    "readonly",
]
