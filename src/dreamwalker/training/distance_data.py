"""Training graphs for the distance function ``F_d``: environment graphs grown along each
episode's ground-truth path (supplement, "Learning of Distance Function").

For one episode, with the frozen waypoint predictor and the true world:

1. Start the graph at the episode's start pose (panorama rendered there, waypoints predicted).
2. At every step, let ``g`` be the current ground-truth node. Its **next best waypoint** is the
   unvisited candidate next to ``g`` with the smallest true geodesic distance to the goal (the
   supplement's "shortest path following the predicted waypoints"). Before visiting it, up to
   ``max_random_visits`` (drawn uniformly from ``0 .. max_random_visits``) **random** other
   unvisited candidates anywhere in the graph are visited too, each from the node that predicted
   it (its panorama is rendered there, facing away from that node). Then the next best waypoint
   is visited (it becomes ``g``) and the graph is recorded.
3. Stop when ``g`` is within ``arrive_m`` of the goal, when no candidate next to ``g`` is
   nearer the goal than ``g`` itself, or after ``max_path_steps`` steps.

Visits teleport: the panorama is rendered at the candidate's position (snapped onto the
navigable area) with the heading from the predicting node toward it. Every recorded graph is a
sample; each of its nodes is labelled with the true geodesic distance (m) from its position to
the goal, or NaN where that is unknown (a candidate more than the navigator's snap radius off
the navigable area, or cut off from the goal). The loss skips NaN labels.

**Imagined observations** (the supplement's second phase): with ``imagined_fraction > 0`` and a
scene synthesizer, each visit after the start is, with that probability, *imagined* instead:
its panorama is synthesized from the panorama of the node it was reached from (real or itself
imagined), and its features and candidates come from the waypoint predictor on that imagined
panorama, as they do when the planner walks the dream world. The node is marked imagined in the
graph; its label is still the true distance.

Episodes that share a path (R2R gives each path three instructions) share its graphs: the
graphs are grown once per path, seeded by ``(data_seed, trajectory_id)``, and a training batch
pairs each graph with one of its path's instructions. Houses run in worker processes and are
cached one ``.npz`` per house.
"""

from __future__ import annotations

import hashlib
import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..data.schema import Episode
from ..errors import OffNavigableError
from ..geometry import quaternion_to_heading
from ..parallel import run_jobs
from ..paths import atomic_write_bytes
from ..perception.node_features import observed_node_features
from ..perception.waypoints import WaypointPredictor, predict_waypoints
from ..world_model.graph import EnvironmentGraph, GraphArrays, StartFrame
from ..world_model.imagination import facing
from .configs import DistanceDataConfig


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


def path_rng(data_seed: int, path_id) -> np.random.Generator:
    """A generator seeded by ``(data_seed, str(path_id))`` (SHA-256, process independent)."""
    digest = hashlib.sha256(f"{int(data_seed)}:{path_id}".encode()).digest()
    return np.random.default_rng(np.frombuffer(digest, dtype=np.uint32).tolist())


class _Grower:
    """Grows one episode's graphs (see the module docstring). With ``imagination`` (a
    ``world_model.imagination.Imagination``), ``config.imagined_fraction`` of the visits are
    imagined."""

    def __init__(
        self,
        scene,
        predictor: WaypointPredictor,
        config: DistanceDataConfig,
        imagination=None,
        segment=None,
    ):
        self.scene = scene
        self.segment = segment
        self.navigator = scene.navigator
        self.predictor = predictor
        self.config = config
        self.imagination = imagination if config.imagined_fraction > 0 else None
        self.states: dict[int, object] = {}
        self.memory: tuple = ()

    def features(self, semantic: np.ndarray, prediction):
        """``(node feature, candidates, candidate features)`` of one observed panorama."""
        feature, features = observed_node_features(
            prediction.view_features, semantic, prediction.candidates, self.config.node_features
        )
        return feature, prediction.candidates, features

    def observe(self, position: np.ndarray, heading: float):
        """Render and read the real panorama at a pose; returns the features and the dream
        state (``None`` without imagination)."""
        panorama = self.scene.renderer.render(position, heading)
        semantic = panorama.semantic
        if self.segment is not None:
            semantic = self.segment(panorama.rgb, panorama.depth)
        observations = {"rgb": panorama.rgb, "depth": panorama.depth, "semantic": semantic}
        if self.imagination is None:
            (prediction,) = predict_waypoints(self.predictor, observations)
            return self.features(semantic, prediction), None
        state = self.imagination.observe(observations, position, heading, self.memory)
        self.memory = state.memory
        return self.features(semantic, state.prediction), state

    def label(self, world_xz: np.ndarray, goal: np.ndarray) -> float:
        point = np.array([world_xz[0], self.navigator.floor_y, world_xz[1]])
        try:
            d = float(self.navigator.geodesic_distance(point, goal, snap=True))
        except OffNavigableError:
            return math.nan
        return d if math.isfinite(d) else math.nan

    def stand_at(self, world_xz: np.ndarray) -> np.ndarray | None:
        """The navigable point ``[3]`` the agent would stand at for a node, or None."""
        point = np.array([world_xz[0], self.navigator.floor_y, world_xz[1]])
        try:
            return self.navigator.require_navigable(point, "waypoint", snap=True)
        except OffNavigableError:
            return None

    def visit(
        self, graph: EnvironmentGraph, node: int, came_from: int, rng: np.random.Generator
    ) -> EnvironmentGraph | None:
        target = self.stand_at(graph.world_position(node))
        if target is None:
            return None
        heading = facing(graph.world_position(came_from), target[[0, 2]])
        imagined = (
            self.imagination is not None
            and came_from in self.states
            and rng.random() < self.config.imagined_fraction
        )
        if imagined:
            _, state = self.imagination.imagine(self.states[came_from], target[[0, 2]])
            found = self.features(state.views["semantic"], state.prediction)
        else:
            found, state = self.observe(target, heading)
        feature, candidates, features = found
        graph, _ = graph.visit(
            node,
            target[[0, 2]],
            heading,
            feature,
            candidates,
            imagined=imagined,
            came_from=came_from,
            candidate_features=features,
        )
        if state is not None:
            self.states[node] = state
        return graph

    def labels(self, graph: EnvironmentGraph, goal: np.ndarray, cache: dict) -> np.ndarray:
        out = np.empty(graph.num_nodes, dtype=np.float32)
        for i in range(graph.num_nodes):
            xz = graph.world_position(i)
            key = (i, round(float(xz[0]), 4), round(float(xz[1]), 4))
            if key not in cache:
                cache[key] = self.label(xz, goal)
            out[i] = cache[key]
        return out

    def grow(self, episode: Episode) -> list[tuple[GraphArrays, np.ndarray, int]]:
        """``(arrays, labels, step)`` of every recorded graph of ``episode``'s path."""
        config = self.config
        rng = path_rng(config.data_seed, episode.trajectory_id)
        goal = np.asarray(episode.goal_position, dtype=np.float64)
        start = self.navigator.require_navigable(episode.start_position, "start", snap=True)
        heading = quaternion_to_heading(episode.start_rotation)
        self.states, self.memory = {}, ()
        (feature, candidates, features), state = self.observe(start, heading)
        if state is not None:
            self.states[0] = state
        frame = StartFrame(start[[0, 2]], heading)
        graph = EnvironmentGraph.start(
            frame, feature, candidates, heading, config.graph, candidate_features=features
        )
        cache: dict = {}
        labels = self.labels(graph, goal, cache)
        recorded = [(graph.arrays(), labels, 0)]
        for step in range(1, config.max_path_steps + 1):
            here = graph.current
            if not labels[here] > config.arrive_m:
                break
            options = [
                (float(labels[c]), c)
                for c in graph.neighbours(here)
                if not graph.is_visited(c) and np.isfinite(labels[c])
            ]
            if not options or min(options)[0] >= labels[here]:
                break
            best = min(options)[1]
            others = [c for c in graph.candidate_ids if c != best]
            count = min(len(others), int(rng.integers(0, config.max_random_visits + 1)))
            for c in rng.permutation(others)[:count].tolist():
                grown = self.visit(graph, int(c), graph.predictors(int(c))[0], rng)
                if grown is not None:
                    graph = grown
            grown = self.visit(graph, best, here, rng)
            if grown is None:
                break
            graph = grown
            labels = self.labels(graph, goal, cache)
            recorded.append((graph.arrays(), labels, step))
        return recorded


def house_distance_samples(
    scene,
    episodes: Sequence[Episode],
    predictor: WaypointPredictor,
    config: DistanceDataConfig,
    imagination=None,
    segment=None,
) -> DistanceSamples:
    """The recorded graphs of the paths of ``episodes`` (all in ``scene``), one path per
    ``trajectory_id`` in first-seen order, grown from its first episode's start. With
    ``segment`` (``rgb [12, H, W, 3], depth [12, H, W] -> [12, H, W]`` class ids), real views'
    semantics are predicted by it instead of read from the renderer."""
    paths: dict[int, list[Episode]] = {}
    for episode in episodes:
        if episode.goal_position is None:
            raise ValueError(
                f"episode {episode.episode_id}: training graphs need the goal (not a test split)"
            )
        paths.setdefault(episode.trajectory_id, []).append(episode)
    if config.imagined_fraction > 0 and imagination is None:
        raise ValueError("imagined_fraction > 0 needs an imagination (a scene synthesizer)")
    grower = _Grower(scene, predictor, config, imagination, segment)
    graphs, texts, owners = [], [], []
    for row, members in enumerate(paths.values()):
        for arrays, labels, step in grower.grow(members[0]):
            graphs.append((arrays, labels, row, step))
        texts += [e.instruction.instruction_text for e in members]
        owners += [row] * len(members)
    dim = config.node_features.feature_dim(predictor.config.encoder.view_dim)
    return DistanceSamples.from_graphs(graphs, [str(t) for t in paths], texts, owners, dim)


def _job(args) -> tuple[str, DistanceSamples]:
    scene_id, episodes, world, scene_dir, weights, preset, config, synthesizer, segmenter = args
    from ..perception.waypoint_checkpoint import load_waypoint_predictor
    from ..world.scene import load_scene

    segment = None
    if config.semantics == "predicted":
        from ..perception.predicted_semantics import segmenter_function
        from ..perception.segmenter_checkpoint import load_segmenter

        segment = segmenter_function(load_segmenter(segmenter, preset))

    predictor = load_waypoint_predictor(weights, preset)
    scene = load_scene(scene_id, world, scene_dir)
    imagination = None
    if config.imagined_fraction > 0:
        from ..world_model.imagination import LearnedImagination
        from ..world_model.synthesizer_checkpoint import load_synthesizer

        imagination = LearnedImagination(
            load_synthesizer(synthesizer, preset), predictor, world.render.view_size_px
        )
    return scene_id, house_distance_samples(
        scene, episodes, predictor, config, imagination, segment
    )


def _worker_init() -> None:
    import torch

    torch.set_num_threads(1)


def _cache_name(scene_id: str) -> str:
    return scene_id.replace("/", "_") + ".npz"


def build_distance_samples(
    episodes: Sequence[Episode],
    world,
    config: DistanceDataConfig,
    *,
    weights: str | Path | None = None,
    preset: str = "cpu",
    synthesizer: str | Path | None = None,
    segmenter: str | Path | None = None,
    scene_dir: Path | None = None,
    cache_dir: Path | None = None,
    workers: int = 1,
    on_house: Callable[[int, int], None] | None = None,
    backend: str = "local",
    address: str | None = None,
) -> DistanceSamples:
    """The recorded graphs of all ``episodes``, grouped by scene in first-seen order.

    The waypoint predictor is ``weights`` (default: the shipped one of ``preset``); imagined
    visits (``config.imagined_fraction``) use the scene synthesizer ``synthesizer`` (default:
    the shipped one of ``preset``), and predicted semantics (``config.semantics``) the segmenter
    ``segmenter`` (default: the shipped one of ``preset``). With
    ``cache_dir``, each finished scene is saved there and reused on the next call (one folder per
    config and episode set). ``on_house(done, total)`` reports progress. ``backend`` and
    ``address`` say where the houses are grown (``parallel.run_jobs``: ``local`` or ``ray``);
    the graphs do not depend on them."""
    by_scene: dict[str, list[Episode]] = {}
    for episode in episodes:
        by_scene.setdefault(episode.scene_id, []).append(episode)
    jobs = {
        scene_id: (
            scene_id,
            tuple(eps),
            world,
            scene_dir,
            weights,
            preset,
            config,
            synthesizer,
            segmenter,
        )  # fmt: skip
        for scene_id, eps in by_scene.items()
    }
    return cached_house_samples(
        jobs, _job, cache_dir, workers, on_house, backend=backend, address=address
    )


def cached_house_samples(
    jobs: dict[str, tuple],
    job: Callable[[tuple], tuple[str, DistanceSamples]],
    cache_dir: Path | None,
    workers: int,
    on_house: Callable[[int, int], None] | None,
    *,
    backend: str = "local",
    address: str | None = None,
) -> DistanceSamples:
    """Run ``job`` (``args -> (scene_id, samples)``, in worker processes with one torch
    thread) for every scene of ``jobs`` (``{scene_id: args}``) not already cached as
    ``cache_dir/SCENE.npz``; save each as it finishes; return all, in ``jobs`` order.
    ``on_house(done, total)`` reports progress. ``backend``/``address``: where the workers
    run (``parallel.run_jobs``; with ``ray`` each Ray worker also gets one torch thread)."""
    done: dict[str, DistanceSamples] = {}
    if cache_dir is not None:
        cache_dir.mkdir(parents=True, exist_ok=True)
        for scene_id in jobs:
            path = cache_dir / _cache_name(scene_id)
            if path.is_file():
                done[scene_id] = DistanceSamples.from_npz(path)
    total = len(jobs)

    def finished(scene_id: str, samples: DistanceSamples) -> None:
        done[scene_id] = samples
        if cache_dir is not None:
            atomic_write_bytes(cache_dir / _cache_name(scene_id), samples.to_npz_bytes())
        if on_house:
            on_house(len(done), total)

    if on_house:
        on_house(len(done), total)
    todo = [args for scene_id, args in jobs.items() if scene_id not in done]
    run_jobs(
        job,
        todo,
        workers,
        lambda _, result: finished(*result),
        _worker_init,
        backend=backend,
        address=address,
    )
    return DistanceSamples.concatenate([done[s] for s in jobs])


__all__ = [
    "DistanceDataConfig",
    "DistanceSamples",
    "build_distance_samples",
    "cached_house_samples",
    "path_rng",
    "house_distance_samples",
]
