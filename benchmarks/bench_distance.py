"""Speed and memory of the distance function ``F_d`` (``planning.distance``) on planner-sized
batches.

Each graph has 30 nodes, 8 of them visited (a walked chain, ~25%) and 22 candidates hung on the
visited nodes, and 30 undirected = 60 directed edges, with ``FEATURE_DIM`` float32 node features
(zero rows for candidates, as the environment graph gives them now) and edge features built as
``world_model.graph`` builds them. The network is the ``cpu`` size (``DistanceNetConfig()``:
hidden 128, 4 heads, 2 layers, head MLP 1024), untrained (the cost does not depend on the
weights), with a ``TEXT_DIM`` sentence vector shared by every graph (the planner's case).

Reports, for 1, 16 and 256 graphs per batch:

- ``collate_{G}_graphs_ms``: ``collate_graphs`` (numpy concatenation into a ``GraphBatch``);
- ``forward_{G}_graphs_ms``: one ``no_grad`` eval-mode forward of the collated batch (the batch
  is collated once, outside the timing);
- ``forward_{G}_graphs_peak_tensor_bytes``: the peak of the bytes of torch tensors that the
  forward allocated and still held at any point, tracked exactly by a ``TorchDispatchMode``
  that counts each new storage an operator returns and uncounts it when the storage is freed.
  It excludes the parameters (``parameter_bytes``), the input batch, the CPU allocator's
  overhead and Python objects. (``tracemalloc`` does not see torch's allocations, and the
  process RSS is too coarse and too dependent on what ran before to attribute to one call.)

- ``forward_{G}_graphs_onnx_1_thread_ms``: the same forward exported by the library
  (``onnx_engine.DistanceNetworkGraph``) and run by ONNX Runtime on one thread, as the agents'
  default engine runs it; and ``forward_small_graph_*`` for one graph of the size the planner
  sends most (``SMALL_NODES`` nodes, 3 visited), in torch and in ONNX Runtime, on one thread.

Times are medians over repeats. torch's thread count is left as it is, as in the other
benchmarks, and reported (``torch_threads``); each forward is also timed with one thread
(``forward_{G}_graphs_1_thread_ms``), since with several threads the latency of these small
operators suffers badly when other processes share the cores. Run as ``python benchmarks/bench_distance.py
[--quick]``.
"""

from __future__ import annotations

import functools
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch

import dreamwalker.onnx_engine as engine
from dreamwalker.benchmarking import PeakTensorBytes, median_ms
from dreamwalker.parallel import torch_threads
from dreamwalker.planning.distance import DistanceNetConfig, DistanceNetwork, collate_graphs
from dreamwalker.world_model.graph import GraphArrays

FEATURE_DIM = 160
TEXT_DIM = 256
NODES = 30
VISITED = 8
BATCHES = (1, 16, 256)
SMALL_NODES = 11


def planner_graph(
    rng: np.random.Generator, nodes: int = NODES, visited: int = VISITED
) -> GraphArrays:
    """A graph of ``nodes`` (default 30): a chain of ``visited`` (8) visited nodes 1-3 m apart,
    the other nodes candidates 1-3 m from a random visited node (one edge each) and one extra
    candidate-visited edge (60 directed edges at the default size)."""
    steps = rng.uniform(1.0, 3.0, visited - 1)[:, None] * _unit(rng, visited - 1)
    visited_xz = np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)])
    owners = rng.integers(0, visited, nodes - visited)
    offsets = rng.uniform(1.0, 3.0, nodes - visited)[:, None] * _unit(rng, nodes - visited)
    positions = np.concatenate([visited_xz, visited_xz[owners] + offsets])
    candidates = np.arange(visited, nodes)
    extra = (int((owners[0] + 1) % visited), visited)
    pairs = np.concatenate(
        [
            np.stack([np.arange(visited - 1), np.arange(1, visited)], 1),
            np.stack([owners, candidates], 1),
            np.array([extra]),
        ]
    ).astype(np.int64)
    edge_index = np.empty((2, 2 * len(pairs)), dtype=np.int64)
    edge_index[:, 0::2], edge_index[:, 1::2] = pairs.T, pairs[:, ::-1].T
    delta = positions[edge_index[1]] - positions[edge_index[0]]
    distance = np.hypot(delta[:, 0], delta[:, 1])
    edge_features = np.stack([-delta[:, 1] / distance, -delta[:, 0] / distance, distance], 1)
    features = np.zeros((nodes, FEATURE_DIM), dtype=np.float32)
    features[:visited] = rng.standard_normal((visited, FEATURE_DIM))
    return GraphArrays(
        positions,
        np.arange(nodes) < visited,
        features,
        edge_index,
        edge_features.astype(np.float32),
    )


def _unit(rng: np.random.Generator, count: int) -> np.ndarray:
    angle = rng.uniform(-np.pi, np.pi, count)
    return np.stack([np.cos(angle), np.sin(angle)], 1)


def _peak_forward_bytes(model: DistanceNetwork, batch, sentence: torch.Tensor) -> int:
    with torch.no_grad():
        tracker = PeakTensorBytes()
        with tracker:
            out = model(batch, sentence)
        del out
    return tracker.peak


def _onnx_model(model: DistanceNetwork, batch, sentence: torch.Tensor, folder: Path):
    """``model`` exported as the engine exports ``F_d``, in a one-thread ONNX Runtime session."""
    path = folder / "distance.onnx"
    graph = engine.DistanceNetworkGraph(model)
    example = engine.distance_tensors(batch, sentence)
    engine.export_onnx(graph, example, path, engine.DISTANCE_INPUTS, engine.DISTANCE_AXES)
    return engine.OnnxDistanceNetwork(path, model, threads=1)


def _one_thread_ms(forward, repeats: int) -> float:
    """Median milliseconds of ``forward`` on one torch thread, after a warm-up call."""
    with torch_threads(1):
        forward()
        return median_ms(forward, repeats)


def run(quick: bool = False) -> dict:
    """Time ``collate_graphs`` and the ``F_d`` forward; returns milliseconds (``_ms``) and
    bytes (``_bytes``)."""
    repeats = 5 if quick else 25
    rng = np.random.default_rng(0)
    torch.manual_seed(0)
    model = DistanceNetwork(FEATURE_DIM, TEXT_DIM, DistanceNetConfig()).eval()
    sentence = torch.randn(1, TEXT_DIM)
    graphs = [planner_graph(rng) for _ in range(max(BATCHES))]
    parameters = sum(p.numel() for p in model.parameters())
    results: dict[str, object] = {
        "torch_threads": torch.get_num_threads(),
        "feature_dim": FEATURE_DIM,
        "text_dim": TEXT_DIM,
        "nodes_per_graph": NODES,
        "visited_per_graph": VISITED,
        "directed_edges_per_graph": int(graphs[0].edge_index.shape[1]),
        "parameters": parameters,
        "parameter_bytes": sum(p.numel() * p.element_size() for p in model.parameters()),
    }
    with torch.no_grad():
        with tempfile.TemporaryDirectory() as folder:  # the session keeps what it read
            onnx = _onnx_model(model, collate_graphs(graphs[:2]), sentence, Path(folder))
        small = collate_graphs([planner_graph(rng, SMALL_NODES, 3)])
        results["small_graph_directed_edges"] = int(small.num_edges)
        results["forward_small_graph_1_thread_ms"] = _one_thread_ms(
            functools.partial(model, small, sentence), repeats
        )
        results["forward_small_graph_onnx_1_thread_ms"] = _one_thread_ms(
            functools.partial(onnx, small, sentence), repeats
        )
        for count in BATCHES:
            chosen = graphs[:count]
            batch = collate_graphs(chosen)
            reps = max(3, repeats // 4) if count == max(BATCHES) else repeats
            results[f"collate_{count}_graphs_ms"] = median_ms(
                lambda chosen=chosen: collate_graphs(chosen), repeats
            )
            forward = functools.partial(model, batch, sentence)
            forward()  # warm up
            results[f"forward_{count}_graphs_ms"] = median_ms(forward, reps)
            results[f"forward_{count}_graphs_1_thread_ms"] = _one_thread_ms(forward, reps)
            results[f"forward_{count}_graphs_onnx_1_thread_ms"] = _one_thread_ms(
                functools.partial(onnx, batch, sentence), reps
            )
            results[f"forward_{count}_graphs_peak_tensor_bytes"] = _peak_forward_bytes(
                model, batch, sentence
            )
    return results


if __name__ == "__main__":  # pragma: no cover
    print(json.dumps(run(quick="--quick" in sys.argv), indent=2))
