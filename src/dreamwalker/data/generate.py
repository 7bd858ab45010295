"""Generate an R2R-CE-style benchmark over procedural houses.

Splits follow R2R-CE: ``train`` houses; ``val_seen``, new paths in the train houses; ``val_unseen``
and ``test``, new houses. Each path is a walk over the house's viewpoint graph with 4-7 viewpoints
and 5-20 m of geodesic length; its ground truth comes from the shortest-path follower and its
instructions from the path description. The test split's public folder has no goals, reference
paths, distances or ground truth: they are kept in their own folder, ``scoring/test/``, which
only the scorer reads.

Output layout (as ``R2R_VLNCE_v1-3_preprocessed``, plus the scoring folder)::

    out/benchmark.json                      config, house seeds, counts, digests
    out/{split}/{split}.json.gz             episodes + instruction_vocab
    out/{split}/{split}_gt.json.gz          ground-truth actions and locations (not for test)
    out/test/test.json.gz                   the public test episodes: no goals
    out/scoring/test/test_goals.json.gz     test episodes with goals (scoring only)
    out/scoring/test/test_gt.json.gz        test ground truth (scoring only)

Generation is the same on every x86-64 CPU: wherever floating-point values decide a discrete
choice, ties are broken by index (stable sorts) rather than by the bit patterns that a CPU's
SIMD paths produce (``docs/world.md``, "Determinism"). ``benchmark.json`` records the digest of
every split file (``data.digest``).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from ..geometry import heading_to_quaternion
from ..parallel import run_jobs
from ..world.follower import follow_path
from ..world.scene import Scene, WorldConfig, house_scene_id, load_scene
from .digest import digest_benchmark
from .generation_cache import HouseCache, record_to_dict, settings_key
from .instructions import InstructionConfig, generate_instruction
from .io import write_episodes, write_ground_truth
from .layout import (
    HELD_OUT_SPLITS,
    episodes_file,
    ground_truth_file,
    scoring_episodes_file,
)
from .path_description import describe_path, describe_path_without_layout
from .schema import Episode, EpisodeSet, Goal, GroundTruth, Instruction
from .vocab import build_vocabulary, encode

SPLITS = ("train", "val_seen", "val_unseen", "test")
GENERATOR_VERSION = 3
"""Bumped whenever the same config would give different episodes (2: ties broken by index,
the scoring folder); part of the generation cache's key and of ``benchmark.json``, so houses
saved by an older generator are never reused (3: crossings on a cell boundary mark both
cells of the navigation grid)."""


@dataclass(frozen=True)
class BenchmarkConfig:
    """Sizes and rules of a generated benchmark."""

    seed: int = 0
    """Seeds house choice and every episode draw."""
    train_houses: int = 100
    """Houses in train (and val_seen)."""
    val_unseen_houses: int = 34
    """Houses only in val_unseen (many houses, few paths each: episodes in one house are
    correlated, so comparisons need houses more than episodes)."""
    test_houses: int = 34
    """Houses only in test."""
    paths_per_house: dict[str, int] = field(
        default_factory=lambda: {"train": 16, "val_seen": 1, "val_unseen": 5, "test": 5}
    )
    """Reference paths drawn per house, by split."""
    instructions_per_path: int = 3
    """Instructions (episodes) per path, as R2R's three annotators."""
    min_viewpoints: int = 4
    max_viewpoints: int = 7
    viewpoint_weights: tuple[float, ...] = (0.1, 0.25, 0.35, 0.3)
    """Relative frequency of each route size from ``min_viewpoints`` to ``max_viewpoints``
    (R2R-CE's paths have 5.95 viewpoints on average; these weights give 5.85)."""
    min_geodesic_m: float = 5.0
    max_geodesic_m: float = 20.0
    cross_room_fraction: float = 0.9
    """Share of paths whose goal lies in another room than the start."""
    attempts_per_path: int = 40
    """Draws tried before a house is declared short of paths."""
    instruction: InstructionConfig = field(default_factory=InstructionConfig)

    def __post_init__(self) -> None:
        sizes = self.max_viewpoints - self.min_viewpoints + 1
        if len(self.viewpoint_weights) != sizes:
            raise ValueError(
                f"viewpoint_weights needs {sizes} entries (one per route size from "
                f"{self.min_viewpoints} to {self.max_viewpoints}), got {len(self.viewpoint_weights)}"
            )


def house_seeds(config: BenchmarkConfig) -> dict[str, list[int]]:
    """The house seeds of each split (val_seen reuses train's)."""
    base = 1 + 10_000 * config.seed
    train = [base + i for i in range(config.train_houses)]
    return {
        "train": train,
        "val_seen": train,
        "val_unseen": [base + 3_000 + i for i in range(config.val_unseen_houses)],
        "test": [base + 6_000 + i for i in range(config.test_houses)],
    }


@dataclass(frozen=True)
class PathRecord:
    """One reference path with its ground truth and instructions, before tokenisation."""

    split: str
    scene_id: str
    start: tuple[float, float, float]
    heading_rad: float
    goal: tuple[float, float, float]
    reference_path: tuple[tuple[float, float, float], ...]
    geodesic_m: float
    truth: GroundTruth
    instructions: tuple[str, ...]


def _graph_predecessors(scene: Scene) -> np.ndarray:
    """``[N, N]`` predecessors of the length-shortest routes between all viewpoint pairs
    (-9999 where unreachable), as scipy's ``shortest_path`` gives them."""
    graph = scene.viewpoint_graph
    n = len(graph.positions)
    edges = np.asarray(graph.edges)
    lengths = np.linalg.norm(graph.positions[edges[:, 0]] - graph.positions[edges[:, 1]], axis=1)
    matrix = csr_matrix((lengths, (edges[:, 0], edges[:, 1])), shape=(n, n))
    _, predecessors = shortest_path(matrix, directed=False, return_predecessors=True)
    return predecessors


def _route(predecessors: np.ndarray, start: int, goal: int) -> list[int]:
    route = [goal]
    while route[-1] != start:
        previous = predecessors[start, route[-1]]
        if previous < 0:
            return []
        route.append(int(previous))
    return route[::-1]


def _draw_path(
    scene: Scene,
    predecessors: np.ndarray,
    rng: np.random.Generator,
    config: BenchmarkConfig,
    used: set[tuple[int, int]],
) -> tuple[list[int], float] | None:
    """Draw a (route, geodesic) satisfying the config, or ``None`` after too many attempts.

    Each attempt draws a start, a route size (viewpoints, by ``viewpoint_weights``) and whether
    the goal must lie in another room, then tries the goals that fit in random order.
    """
    graph = scene.viewpoint_graph
    n = len(graph.positions)
    sizes = np.arange(config.min_viewpoints, config.max_viewpoints + 1)
    weights = np.asarray(config.viewpoint_weights, dtype=np.float64)
    for _ in range(config.attempts_per_path):
        start = int(rng.integers(n))
        size = int(rng.choice(sizes, p=weights / weights.sum()))
        want_cross = rng.random() < config.cross_room_fraction
        goals = [
            goal
            for goal in range(n)
            if goal != start
            and (start, goal) not in used
            and (
                scene.layout is None or want_cross == (graph.room_of[start] != graph.room_of[goal])
            )
        ]
        for goal in rng.permutation(goals):
            route = _route(predecessors, start, int(goal))
            if len(route) != size:
                continue
            geodesic = scene.navigator.geodesic_distance(
                graph.positions[start], graph.positions[goal]
            )
            if config.min_geodesic_m <= geodesic <= config.max_geodesic_m:
                return route, float(geodesic)
    return None


def _as_vec3(point) -> tuple[float, float, float]:
    return tuple(round(float(v), 4) for v in point)  # type: ignore[return-value]


def house_paths(
    house_seed: int, counts: dict[str, int], config: BenchmarkConfig, world: WorldConfig
) -> list[PathRecord]:
    """Draw the paths of one procedural house (see ``scene_paths``)."""
    scene = load_scene(house_scene_id(house_seed), world)
    return scene_paths(scene, counts, config, rng_key=house_seed)


def scene_paths(
    scene: Scene, counts: dict[str, int], config: BenchmarkConfig, rng_key: int = 0
) -> list[PathRecord]:
    """Draw the paths of one scene for every split in ``counts`` (never the same start-goal
    pair twice across splits), with ground truth and instructions. Scenes without a layout
    (meshes made elsewhere) get instructions of turns and distances."""
    predecessors = _graph_predecessors(scene)
    rng = np.random.default_rng([config.seed, rng_key])
    used: set[tuple[int, int]] = set()
    records = []
    for split, count in counts.items():
        for _ in range(count):
            record = _make_record(scene, predecessors, rng, config, used, split)
            if record is not None:
                records.append(record)
    return records


def _make_record(scene, predecessors, rng, config, used, split) -> PathRecord | None:
    for _ in range(4):
        drawn = _draw_path(scene, predecessors, rng, config, used)
        if drawn is None:
            return None
        route, geodesic = drawn
        points = scene.viewpoint_graph.positions[route]
        heading = float(rng.uniform(-math.pi, math.pi))
        walk = follow_path(scene.navigator, points[0], heading, list(points[1:]))
        used.add((route[0], route[-1]))
        if not walk.reached:
            continue
        dense = np.asarray(walk.locations)[:, [0, 2]]
        if scene.layout is None:
            description = describe_path_without_layout(dense, heading)
        else:
            description = describe_path(scene.layout, dense, heading)
        texts = tuple(
            generate_instruction(description, rng, config.instruction)
            for _ in range(config.instructions_per_path)
        )
        truth = GroundTruth(
            locations=tuple(_as_vec3(p) for p in walk.locations),
            actions=tuple(int(a) for a in walk.actions),
            forward_steps=int(walk.forward_steps),
        )
        return PathRecord(
            split=split,
            scene_id=scene.scene_id,
            start=_as_vec3(points[0]),
            heading_rad=heading,
            goal=_as_vec3(points[-1]),
            reference_path=tuple(_as_vec3(p) for p in points),
            geodesic_m=round(geodesic, 4),
            truth=truth,
            instructions=texts,
        )
    return None


def house_jobs(config: BenchmarkConfig) -> list[tuple[int, dict[str, int]]]:
    seeds = house_seeds(config)
    jobs: dict[int, dict[str, int]] = {}
    for split in SPLITS:
        for seed in seeds[split]:
            jobs.setdefault(seed, {})[split] = config.paths_per_house[split]
    return list(jobs.items())


def _run_job(args) -> list[PathRecord]:
    seed, counts, config, world = args
    return house_paths(seed, counts, config, world)


def generate_records(
    config: BenchmarkConfig,
    world: WorldConfig,
    workers: int = 1,
    on_house: Callable[[int, int], None] | None = None,
    cache: HouseCache | None = None,
    *,
    backend: str = "local",
    address: str | None = None,
) -> list[PathRecord]:
    """All path records of the benchmark, in a deterministic order (house seed, then draw).

    ``on_house(done, total)`` is called after each house (for progress bars). With a ``cache``,
    houses already saved there are loaded instead of generated, and new ones are saved as
    they finish. ``backend`` and ``address`` say where the houses are generated
    (``parallel.run_jobs``); the records do not depend on them.
    """
    jobs = [(seed, counts, config, world) for seed, counts in house_jobs(config)]
    by_seed: dict[int, list[PathRecord]] = {}
    if cache is not None:
        for seed, *_ in jobs:
            saved = cache.load(seed)
            if saved is not None:
                by_seed[seed] = saved
    missing = [job for job in jobs if job[0] not in by_seed]

    def finished(seed: int, records: list[PathRecord]) -> None:
        by_seed[seed] = records
        if cache is not None:
            cache.save(seed, records)
        if on_house:
            on_house(len(by_seed), len(jobs))

    if on_house and by_seed:
        on_house(len(by_seed), len(jobs))
    run_jobs(
        _run_job,
        missing,
        workers,
        lambda job, records: finished(job[0], records),
        backend=backend,
        address=address,
    )
    return [record for seed, *_ in jobs for record in by_seed[seed]]


def house_digests(records: list[PathRecord]) -> dict[str, str]:
    """``{scene_id: SHA-256}`` of each house's path records (all splits, in draw order), so one
    house can be checked against a committed benchmark without generating the others."""
    by_scene: dict[str, list[dict]] = {}
    for record in records:
        by_scene.setdefault(record.scene_id, []).append(record_to_dict(record))
    return {
        scene: hashlib.sha256(json.dumps(rows, sort_keys=True).encode()).hexdigest()
        for scene, rows in sorted(by_scene.items())
    }


def records_to_splits(
    records: list[PathRecord],
) -> tuple[dict[str, list[tuple[Episode, GroundTruth]]], object]:
    """Number and tokenise episodes; the vocabulary is built from train instructions."""
    vocab = build_vocabulary(
        [text for r in records if r.split == "train" for text in r.instructions]
    )
    splits: dict[str, list[tuple[Episode, GroundTruth]]] = {s: [] for s in SPLITS}
    episode_id = 0
    for trajectory_id, record in enumerate(sorted(records, key=lambda r: SPLITS.index(r.split))):
        for text in record.instructions:
            episode_id += 1
            episode = Episode(
                episode_id=episode_id,
                trajectory_id=trajectory_id,
                scene_id=record.scene_id,
                start_position=record.start,
                start_rotation=tuple(heading_to_quaternion(record.heading_rad)),
                instruction=Instruction(text, encode(text, vocab)),
                goals=(Goal(record.goal, 3.0),),
                reference_path=record.reference_path,
                info={"geodesic_distance": record.geodesic_m},
            )
            splits[record.split].append((episode, record.truth))
    return splits, vocab


def write_benchmark(
    out_dir: str | Path,
    config: BenchmarkConfig,
    world: WorldConfig,
    workers: int = 1,
    on_house: Callable[[int, int], None] | None = None,
    *,
    backend: str = "local",
    address: str | None = None,
) -> dict:
    """Generate and write the whole benchmark; returns the manifest (also ``benchmark.json``).

    Houses are saved as they finish (``generation_cache``), so a killed run started again with
    the same settings generates only the houses it had not finished, with either backend.
    ``backend``/``address``: where the houses are generated (``local`` or ``ray``, see
    ``parallel.run_jobs``); the files written do not depend on them.
    """
    out = Path(out_dir)
    cache = HouseCache(out, settings_key(config, world, version=GENERATOR_VERSION), PathRecord)
    records = generate_records(
        config, world, workers, on_house, cache, backend=backend, address=address
    )
    splits, vocab = records_to_splits(records)
    for split, pairs in splits.items():
        episodes = tuple(e for e, _ in pairs)
        truth = {str(e.episode_id): t for e, t in pairs}
        if split in HELD_OUT_SPLITS:
            write_episodes(EpisodeSet(episodes, vocab), scoring_episodes_file(out, split))
            write_ground_truth(truth, ground_truth_file(out, split))
            episodes = tuple(e.public() for e in episodes)
        else:
            write_ground_truth(truth, ground_truth_file(out, split))
        write_episodes(EpisodeSet(episodes, vocab), episodes_file(out, split))
    digest = digest_benchmark(out)
    houses = house_digests(records)
    manifest = {
        "generator_version": GENERATOR_VERSION,
        "config": asdict(config),
        "world": asdict(world),
        "house_seeds": house_seeds(config),
        "houses": {split: len(seeds) for split, seeds in house_seeds(config).items()},
        "episodes": {split: len(pairs) for split, pairs in splits.items()},
        "vocabulary_size": vocab.num_vocab,
        "digest": {"benchmark": digest.benchmark, "files": digest.files, "houses": houses},
    }
    (out / "benchmark.json").write_text(json.dumps(manifest, indent=2))
    cache.clear()
    return manifest
