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
import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ..data.schema import Episode
from ..errors import OffNavigableError
from ..execution import ExecutionConfig
from ..geometry import quaternion_to_heading
from ..perception.node_features import observed_node_features
from ..perception.waypoints import WaypointPredictor, predict_waypoints
from ..training_configs import DistanceDataConfig
from ..world_model.graph import EnvironmentGraph, GraphArrays, StartFrame
from ..world_model.imagination import facing
from .distance_samples import DistanceSamples
from .house_cache import cached_per_house, scene_file
from .run_options import Checkpoints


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

    def features(self, semantic: np.ndarray, prediction, rgb: np.ndarray | None = None):
        """``(node feature, candidates, candidate features)`` of one observed panorama."""
        feature, features = observed_node_features(
            prediction.view_features,
            semantic,
            prediction.candidates,
            self.config.node_features,
            rgb,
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
            return self.features(semantic, prediction, panorama.rgb), None
        state = self.imagination.observe(observations, position, heading, self.memory)
        self.memory = state.memory
        return self.features(semantic, state.prediction, panorama.rgb), state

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
            found = self.features(state.views["semantic"], state.prediction, state.views["rgb"])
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
    scene_id, episodes, world, scene_dir, config, checkpoints = args
    from ..checkpoint_kinds import load
    from ..world.scene import load_scene

    preset = checkpoints.preset
    segment = None
    if config.semantics == "predicted":
        from ..checkpoint_kinds import load
        from ..perception.predicted_semantics import segmenter_function

        segment = segmenter_function(load("segmenter", checkpoints.segmenter, preset))

    predictor = load("waypoints", checkpoints.waypoints, preset)
    scene = load_scene(scene_id, world, scene_dir)
    imagination = None
    if config.imagined_fraction > 0:
        from ..checkpoint_kinds import load
        from ..world_model.imagination import LearnedImagination

        imagination = LearnedImagination(
            load("synthesizer", checkpoints.synthesizer, preset),
            predictor,
            world.render.view_size_px,
        )
    return scene_id, house_distance_samples(
        scene, episodes, predictor, config, imagination, segment
    )


def _worker_init() -> None:
    import torch

    torch.set_num_threads(1)


def build_distance_samples(
    episodes: Sequence[Episode],
    world,
    config: DistanceDataConfig,
    checkpoints: Checkpoints = Checkpoints(),
    *,
    scene_dir: Path | None = None,
    cache_dir: Path | None = None,
    where: ExecutionConfig = ExecutionConfig(),
    on_house: Callable[[int, int], None] | None = None,
) -> DistanceSamples:
    """The recorded graphs of all ``episodes``, grouped by scene in first-seen order.

    ``checkpoints`` name the waypoint predictor, the scene synthesizer of the imagined visits
    (``config.imagined_fraction``) and the segmenter of predicted semantics
    (``config.semantics``); each ``None`` is the shipped one of ``checkpoints.preset``. With
    ``cache_dir``, each finished scene is saved there and reused on the next call (one folder
    per config and episode set). ``on_house(done, total)`` reports progress. ``where`` says
    where the houses are grown (``parallel.run_jobs``); the graphs do not depend on it."""
    by_scene: dict[str, list[Episode]] = {}
    for episode in episodes:
        by_scene.setdefault(episode.scene_id, []).append(episode)
    jobs = {
        scene_id: (scene_id, tuple(eps), world, scene_dir, config, checkpoints)
        for scene_id, eps in by_scene.items()
    }
    return cached_house_samples(jobs, _job, cache_dir, where, on_house)


def cached_house_samples(
    jobs: dict[str, tuple],
    job: Callable[[tuple], tuple[str, DistanceSamples]],
    cache_dir: Path | None,
    where: ExecutionConfig,
    on_house: Callable[[int, int], None] | None,
) -> DistanceSamples:
    """Run ``job`` (``args -> (scene_id, samples)``, in workers with one torch thread each, on
    ``where``) for every scene of ``jobs`` (``{scene_id: args}``) not already cached as
    ``cache_dir/SCENE.npz`` (``house_cache.cached_per_house``); all of them, in ``jobs``
    order, joined."""
    parts = cached_per_house(
        jobs, job, DistanceSamples.from_npz, scene_file, cache_dir, where, on_house, _worker_init
    )
    return DistanceSamples.concatenate(parts)


__all__ = [
    "DistanceDataConfig",
    "DistanceSamples",
    "build_distance_samples",
    "cached_house_samples",
    "path_rng",
    "house_distance_samples",
]
