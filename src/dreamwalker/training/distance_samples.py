"""Recorded environment graphs for ``F_d``, stored flat: the samples of ``distance_data``
(graphs grown along the reference paths) and of ``distance_rollouts`` (graphs of the agent's
own walks), and how they are cut, joined and saved (``.npz``, no pickles)."""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..world_model.graph import GraphArrays


@dataclass(frozen=True)
class DistanceSamples:
    """Many recorded graphs, stored flat.

    Graph ``g`` has nodes ``node_offsets[g] : node_offsets[g + 1]`` and directed edges
    ``edge_offsets[g] : edge_offsets[g + 1]``; ``edge_index`` holds node ids local to the graph.

    features ``[N, F]`` float16; visited ``[N]`` bool; positions ``[N, 2]`` float32 start-frame
    metres; labels ``[N]`` float32 geodesic metres to the goal (NaN unknown); edge_index
    ``[2, E]`` int32; edge_features ``[E, 3]`` float16; graph_path ``[G]`` int64 row of
    ``path_ids``; graph_step ``[G]`` int64 steps along the path. ``instructions`` are every
    instruction of every path, ``instruction_path`` ``[I]`` int64 the path row of each.
    weights ``[N]`` float32 per-node loss weights, or None (all 1): the agent-grown graphs of
    ``training.distance_rollouts`` give 0 to nodes whose input did not change since the
    previous graph of the same episode (they would repeat a sample already counted).
    """

    features: np.ndarray
    visited: np.ndarray
    positions: np.ndarray
    labels: np.ndarray
    edge_index: np.ndarray
    edge_features: np.ndarray
    node_offsets: np.ndarray
    edge_offsets: np.ndarray
    graph_path: np.ndarray
    graph_step: np.ndarray
    instruction_path: np.ndarray
    path_ids: tuple[str, ...]
    instructions: tuple[str, ...]
    weights: np.ndarray | None = None

    def __len__(self) -> int:
        return int(len(self.graph_path))

    @property
    def feature_dim(self) -> int:
        return int(self.features.shape[1])

    def graph(self, g: int) -> GraphArrays:
        """Recorded graph ``g`` as ``GraphArrays`` (float32 features)."""
        a, b = int(self.node_offsets[g]), int(self.node_offsets[g + 1])
        c, d = int(self.edge_offsets[g]), int(self.edge_offsets[g + 1])
        return GraphArrays(
            positions=self.positions[a:b].astype(np.float64),
            visited_mask=self.visited[a:b],
            features=self.features[a:b].astype(np.float32),
            edge_index=self.edge_index[:, c:d].astype(np.int64),
            edge_features=self.edge_features[c:d].astype(np.float32),
        )

    def graph_labels(self, g: int) -> np.ndarray:
        """``[N_g]`` float32 labels of graph ``g``."""
        return self.labels[int(self.node_offsets[g]) : int(self.node_offsets[g + 1])]

    def graph_weights(self, g: int) -> np.ndarray:
        """``[N_g]`` float32 loss weights of graph ``g`` (ones without ``weights``)."""
        a, b = int(self.node_offsets[g]), int(self.node_offsets[g + 1])
        if self.weights is None:
            return np.ones(b - a, np.float32)
        return self.weights[a:b]

    def path_instructions(self) -> list[np.ndarray]:
        """Per path row, the ids (rows of ``instructions``) of its instructions."""
        order = np.argsort(self.instruction_path, kind="stable")
        counts = np.bincount(self.instruction_path, minlength=len(self.path_ids))
        return np.split(order, np.cumsum(counts)[:-1])

    @staticmethod
    def empty(feature_dim: int) -> DistanceSamples:
        return DistanceSamples(
            features=np.zeros((0, feature_dim), np.float16),
            visited=np.zeros(0, bool),
            positions=np.zeros((0, 2), np.float32),
            labels=np.zeros(0, np.float32),
            edge_index=np.zeros((2, 0), np.int32),
            edge_features=np.zeros((0, 3), np.float16),
            node_offsets=np.zeros(1, np.int64),
            edge_offsets=np.zeros(1, np.int64),
            graph_path=np.zeros(0, np.int64),
            graph_step=np.zeros(0, np.int64),
            instruction_path=np.zeros(0, np.int64),
            path_ids=(),
            instructions=(),
        )

    @staticmethod
    def from_graphs(
        graphs: Sequence[tuple[GraphArrays, np.ndarray, int, int]],
        path_ids: Sequence[str],
        instructions: Sequence[str],
        instruction_path: Sequence[int],
        feature_dim: int,
        weights: Sequence[np.ndarray] | None = None,
    ) -> DistanceSamples:
        """From ``(arrays, labels [N], path row, step)`` tuples (and, optionally, per graph its
        ``[N]`` loss weights)."""
        names = {
            "path_ids": tuple(path_ids),
            "instructions": tuple(instructions),
            "instruction_path": np.asarray(instruction_path, dtype=np.int64).reshape(-1),
        }
        if not graphs:
            return DistanceSamples(**{**_fields(DistanceSamples.empty(feature_dim)), **names})
        nodes = np.cumsum([0] + [len(a.visited_mask) for a, _, _, _ in graphs])
        edges = np.cumsum([0] + [a.edge_index.shape[1] for a, _, _, _ in graphs])
        return DistanceSamples(
            features=np.concatenate([a.features for a, _, _, _ in graphs]).astype(np.float16),
            visited=np.concatenate([a.visited_mask for a, _, _, _ in graphs]).astype(bool),
            positions=np.concatenate([a.positions for a, _, _, _ in graphs]).astype(np.float32),
            labels=np.concatenate([lab for _, lab, _, _ in graphs]).astype(np.float32),
            edge_index=np.concatenate([a.edge_index for a, _, _, _ in graphs], axis=1).astype(
                np.int32
            ),
            edge_features=np.concatenate([a.edge_features for a, _, _, _ in graphs]).astype(
                np.float16
            ),
            node_offsets=nodes.astype(np.int64),
            edge_offsets=edges.astype(np.int64),
            graph_path=np.array([e for _, _, e, _ in graphs], dtype=np.int64),
            graph_step=np.array([s for _, _, _, s in graphs], dtype=np.int64),
            weights=None if weights is None else np.concatenate(weights).astype(np.float32),
            **names,
        )

    @staticmethod
    def concatenate(parts: Sequence[DistanceSamples]) -> DistanceSamples:
        if not parts:
            raise ValueError("nothing to concatenate")
        node_base = np.cumsum([0] + [int(p.node_offsets[-1]) for p in parts])
        edge_base = np.cumsum([0] + [int(p.edge_offsets[-1]) for p in parts])
        path_base = np.cumsum([0] + [len(p.path_ids) for p in parts])
        return DistanceSamples(
            features=np.concatenate([p.features for p in parts]),
            visited=np.concatenate([p.visited for p in parts]),
            positions=np.concatenate([p.positions for p in parts]),
            labels=np.concatenate([p.labels for p in parts]),
            edge_index=np.concatenate([p.edge_index for p in parts], axis=1),
            edge_features=np.concatenate([p.edge_features for p in parts]),
            node_offsets=np.concatenate(
                [np.zeros(1, np.int64)]
                + [p.node_offsets[1:] + b for p, b in zip(parts, node_base[:-1], strict=True)]
            ),
            edge_offsets=np.concatenate(
                [np.zeros(1, np.int64)]
                + [p.edge_offsets[1:] + b for p, b in zip(parts, edge_base[:-1], strict=True)]
            ),
            graph_path=np.concatenate(
                [p.graph_path + b for p, b in zip(parts, path_base[:-1], strict=True)]
            ),
            graph_step=np.concatenate([p.graph_step for p in parts]),
            instruction_path=np.concatenate(
                [p.instruction_path + b for p, b in zip(parts, path_base[:-1], strict=True)]
            ),
            path_ids=tuple(e for p in parts for e in p.path_ids),
            instructions=tuple(t for p in parts for t in p.instructions),
            weights=None
            if all(p.weights is None for p in parts)
            else np.concatenate(
                [
                    p.weights if p.weights is not None else np.ones(len(p.labels), np.float32)
                    for p in parts
                ]
            ),
        )

    def select_paths(self, rows: Sequence[int]) -> DistanceSamples:
        """The graphs and instructions of the paths in ``rows`` (renumbered in that order)."""
        keep = {int(r): k for k, r in enumerate(rows)}
        chosen = [g for g in range(len(self)) if int(self.graph_path[g]) in keep]
        graphs = [
            (
                self.graph(g),
                self.graph_labels(g),
                keep[int(self.graph_path[g])],
                int(self.graph_step[g]),
            )
            for g in chosen
        ]
        weights = None if self.weights is None else [self.graph_weights(g) for g in chosen]
        texts, owners = [], []
        for text, owner in zip(self.instructions, self.instruction_path.tolist(), strict=True):
            if owner in keep:
                texts.append(text)
                owners.append(keep[owner])
        return DistanceSamples.from_graphs(
            graphs, [self.path_ids[r] for r in rows], texts, owners, self.feature_dim, weights
        )

    def to_npz_bytes(self) -> bytes:
        buffer = io.BytesIO()
        arrays = {k: v for k, v in _fields(self).items() if isinstance(v, np.ndarray)}
        np.savez(
            buffer,
            **arrays,
            path_ids=np.array(self.path_ids, dtype=np.str_),
            instructions=np.array(self.instructions, dtype=np.str_),
        )
        return buffer.getvalue()

    @staticmethod
    def from_npz(path: Path) -> DistanceSamples:
        with np.load(path, allow_pickle=False) as data:
            values = {name: data[name] for name in data.files}
        values["path_ids"] = tuple(str(x) for x in values["path_ids"])
        values["instructions"] = tuple(str(x) for x in values["instructions"])
        return DistanceSamples(**values)


def _fields(samples: DistanceSamples) -> dict:
    return {name: getattr(samples, name) for name in DistanceSamples.__dataclass_fields__}


__all__ = ["DistanceSamples"]
