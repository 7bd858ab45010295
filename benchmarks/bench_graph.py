"""Speed and memory of the environment graph (``world_model.graph``) under planner-style branching.

Graphs of about 10 and 50 nodes are grown by a random walk (each visit predicts 5 candidates at
1-3 m). From each, children are made the way the planner makes them: an imagined visit of one
of its candidates with 5 new candidates and a shared read-only feature. Reports microseconds per
``visit``, microseconds to build the arrays ``F_d`` reads on a fresh child (positions,
edge_index, edge_features; and with the features), and bytes per child kept alive (traced by
``tracemalloc``; the features of a naive flat copy given for comparison). Times are the best of
several repeats (the least disturbed by other load on the machine). Features are
``FEATURE_DIM`` float32 (the ``cpu`` preset's panorama feature). Run as
``python benchmarks/bench_graph.py [--quick]``.
"""

from __future__ import annotations

import json
import math
import sys
import time
import tracemalloc

import numpy as np

from dreamwalker.perception.heatmap import Waypoint
from dreamwalker.world_model.graph import EnvironmentGraph, StartFrame

FEATURE_DIM = 128
CANDIDATES = 5


def _waypoints(rng: np.random.Generator) -> list[Waypoint]:
    angles = (
        rng.uniform(0.0, 2.0 * math.pi) + np.arange(CANDIDATES) * 2.0 * math.pi / CANDIDATES
    ) % (2.0 * math.pi)
    return [
        Waypoint(float(a), float(d))
        for a, d in zip(angles, rng.uniform(1.0, 3.0, CANDIDATES), strict=True)
    ]


def _feature(rng: np.random.Generator) -> np.ndarray:
    feature = rng.standard_normal(FEATURE_DIM).astype(np.float32)
    feature.setflags(write=False)
    return feature


def grow(num_nodes: int, seed: int = 0) -> EnvironmentGraph:
    """A graph of at least ``num_nodes`` nodes grown by real visits of random candidates."""
    rng = np.random.default_rng(seed)
    frame = StartFrame((3.0, -2.0), 0.5)
    graph = EnvironmentGraph.start(frame, _feature(rng), _waypoints(rng), 0.5)
    while graph.num_nodes < num_nodes:
        c = int(rng.choice(graph.candidate_ids))
        position = graph.world_position(c) + rng.normal(0.0, 0.05, 2)
        heading = float(rng.uniform(-math.pi, math.pi))
        graph, _ = graph.visit(c, position, heading, _feature(rng), _waypoints(rng))
    return graph


def _child_inputs(parent: EnvironmentGraph, count: int, rng: np.random.Generator) -> list[tuple]:
    """``count`` planner-style visit arguments: a candidate of ``parent``, its world position,
    a heading, one shared feature, 5 waypoints."""
    shared = _feature(rng)
    candidates = parent.candidate_ids
    out = []
    for k in range(count):
        c = candidates[k % len(candidates)]
        out.append(
            (c, parent.world_position(c), float(rng.uniform(-3, 3)), shared, _waypoints(rng))
        )
    return out


def _visit_us(parent: EnvironmentGraph, inputs: list[tuple], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for c, xz, heading, feature, waypoints in inputs:
            parent.visit(c, xz, heading, feature, waypoints, True)
        times.append((time.perf_counter() - t0) / len(inputs))
    return min(times) * 1e6


def _arrays_us(parent: EnvironmentGraph, inputs: list[tuple], repeats: int, features: bool):
    times = []
    for _ in range(repeats):
        children = [parent.visit(c, xz, h, f, w, True)[0] for c, xz, h, f, w in inputs]
        t0 = time.perf_counter()
        for child in children:
            child.positions, child.edge_index, child.edge_features  # noqa: B018
            if features:
                child.features  # noqa: B018
        times.append((time.perf_counter() - t0) / len(children))
    return min(times) * 1e6


def _bytes_per_child(parent: EnvironmentGraph, inputs: list[tuple], fresh_feature: bool) -> float:
    # A fresh writable feature is copied by the graph (the real-visit path): count that copy.
    rng = np.random.default_rng(1)
    features = [rng.standard_normal(FEATURE_DIM).astype(np.float32) for _ in inputs]
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    kept = []
    for k, (c, xz, heading, feature, waypoints) in enumerate(inputs):
        f = features[k] if fresh_feature else feature
        kept.append(parent.visit(c, xz, heading, f, waypoints, True)[0])
    after = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    del kept
    return (after - before) / len(inputs)


def run(quick: bool = False) -> dict:
    """Time and measure the graph; returns microseconds (``_us``) and bytes (``_bytes``)."""
    count = 300 if quick else 3000
    repeats = 3 if quick else 7
    results: dict[str, object] = {"feature_dim": FEATURE_DIM, "candidates_per_visit": CANDIDATES}
    rng = np.random.default_rng(0)
    for target in (10, 50):
        parent = grow(target)
        parent.arrays()  # the planner has evaluated F_d on the parent already
        inputs = _child_inputs(parent, count, rng)
        n = target
        results[f"nodes_{n}"] = parent.num_nodes
        results[f"edges_{n}"] = parent.num_edges
        results[f"visit_{n}_us"] = _visit_us(parent, inputs, repeats)
        results[f"arrays_{n}_us"] = _arrays_us(parent, inputs, repeats, features=False)
        results[f"arrays_with_features_{n}_us"] = _arrays_us(parent, inputs, repeats, True)
        results[f"child_{n}_bytes"] = _bytes_per_child(parent, inputs, fresh_feature=False)
        results[f"child_{n}_with_new_feature_bytes"] = _bytes_per_child(
            parent, inputs, fresh_feature=True
        )
        results[f"flat_copy_features_{n}_bytes"] = parent.features.nbytes
    return results


if __name__ == "__main__":
    print(json.dumps(run(quick="--quick" in sys.argv), indent=2))
