"""Typed configuration and its presets: ``paper``, ``cpu`` (the default) and ``test`` (tiny).

Each part owns its config dataclass next to its code (``HouseConfig`` in ``world/house_config.py`` and
so on); the training runs' configs live together in ``training_configs.py``, which imports no
training code, so building a ``Config`` (as ``dreamwalker eval`` does) loads no trainer. A
``Config`` bundles them. Presets differ in sizes, never in rules: the ``paper`` preset
renders 224-pixel views as the paper does, ``cpu`` 64-pixel views that a laptop CPU handles, and
``test`` the smallest settings that still exercise every code path.
"""

from __future__ import annotations

import json
import types
import typing
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field, fields, is_dataclass, replace

from .agent_config import AgentConfig, CheckpointsConfig, GreedyConfig
from .checkpoint_io import from_dict
from .data.generate import BenchmarkConfig
from .perception.encoders import EncoderConfig
from .perception.segmenter import SegmenterConfig
from .perception.text import InstructionEncoderConfig
from .perception.waypoints import WaypointPredictorConfig
from .planning.distance import DistanceNetConfig
from .planning.distance_model import DistanceFunctionConfig
from .planning.mcts import SearchConfig
from .training_configs import (
    PAPER_LEARNING_RATE,
    DaggerConfig,
    DistanceDataConfig,
    DistanceTrainingConfig,
    OptimConfig,
    SegmenterTrainingConfig,
    SynthesizerDataConfig,
    SynthesizerTrainingConfig,
    WaypointDataConfig,
    WaypointTrainingConfig,
)
from .world.env import EnvConfig
from .world.house import HouseConfig
from .world.render import RenderConfig
from .world.scene import WorldConfig
from .world_model.synthesizer import SynthesizerConfig

PRESETS = ("paper", "cpu", "test")


@dataclass(frozen=True)
class Config:
    """The whole configuration of a run."""

    preset: str = "cpu"
    """The preset this config started from."""
    world: WorldConfig = field(default_factory=WorldConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    benchmark: BenchmarkConfig = field(default_factory=BenchmarkConfig)
    waypoints: WaypointTrainingConfig = field(default_factory=WaypointTrainingConfig)
    """The waypoint predictor and its training (``dreamwalker train waypoints``)."""
    distance: DistanceTrainingConfig = field(default_factory=DistanceTrainingConfig)
    """The distance function F_d and its training (``dreamwalker train distance``)."""
    synthesizer: SynthesizerTrainingConfig = field(default_factory=SynthesizerTrainingConfig)
    """The scene synthesizer and its training (``dreamwalker train synthesizer``)."""
    segmenter: SegmenterTrainingConfig = field(default_factory=SegmenterTrainingConfig)
    """The semantic segmenter and its training (``dreamwalker train segmenter``)."""
    agent: AgentConfig = field(default_factory=AgentConfig)
    """How agents are built and run (``dreamwalker eval``): checkpoints, semantics, loop rules,
    search, imagination."""

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2, sort_keys=True)


def _paper() -> Config:
    world = WorldConfig(render=RenderConfig(view_size_px=224))
    # R2R-CE's sizes in episodes (train 10,819, val_seen 778, val_unseen 1,839, test 3,408),
    # spread over many more houses than its 61 / 11 / 18 scenes, as the cpu preset is.
    benchmark = BenchmarkConfig(
        train_houses=100,
        val_unseen_houses=34,
        test_houses=56,
        paths_per_house={"train": 36, "val_seen": 3, "val_unseen": 18, "test": 20},
    )
    waypoints = WaypointTrainingConfig(
        model=WaypointPredictorConfig(
            encoder=EncoderConfig(
                input_size_px=128,
                rgb_channels=(32, 64, 128, 128, 256),
                depth_channels=(32, 64, 128, 128, 256),
                rgb_dim=256,
                depth_dim=256,
            ),
            d_model=256,
            heads=8,
            layers=2,
        ),
        data=WaypointDataConfig(stored_size_px=128),
        optim=OptimConfig(epochs=30, batch_size=32),
    )
    distance = DistanceTrainingConfig(
        model=DistanceFunctionConfig(
            output="distribution",
            text=InstructionEncoderConfig(hidden_dim=256),
            network=DistanceNetConfig(hidden_dim=256, heads=8, num_layers=2, mlp_hidden=1024),
        ),
        optim=OptimConfig(
            epochs=10,
            batch_size=16,
            learning_rate=PAPER_LEARNING_RATE,
            weight_decay=1e-2,
            grad_clip=1.0,
        ),
        dagger=DaggerConfig(rounds=3),
    )
    synthesizer = SynthesizerTrainingConfig(
        model=SynthesizerConfig(
            height_px=256,
            semantic_embedding=16,
            structure_channels=(32, 64, 128, 256, 256),
            image_channels=(32, 64, 128, 256, 256),
        ),
        optim=OptimConfig(epochs=30, batch_size=16, learning_rate=1e-3, weight_decay=1e-4),
    )
    segmenter = SegmenterTrainingConfig(
        model=SegmenterConfig(channels=(32, 64, 128, 192, 256), batch_size=16),
        optim=OptimConfig(epochs=20, batch_size=16, learning_rate=2e-3, weight_decay=1e-4),
    )
    return Config(
        "paper", world, EnvConfig(), benchmark, waypoints, distance, synthesizer, segmenter
    )


def _cpu() -> Config:
    # Two epochs over the 100 training houses: about the optimiser steps of the four epochs
    # over 40 houses that the first cpu checkpoint took, with 2.5 times the houses.
    synthesizer = SynthesizerTrainingConfig(
        optim=OptimConfig(epochs=2, batch_size=8, learning_rate=1e-3, weight_decay=1e-4)
    )
    distance = DistanceTrainingConfig(dagger=DaggerConfig(rounds=2))
    # Dreamwalker's step cost and horizon, chosen on the val_unseen ablation subset
    # (docs/protocol.md): 0.1 per metre against 0 and 0.5; horizon 2 against the paper's 4
    # (and 0) with that step cost. F_d trained on ten times the training houses (1,000, first
    # phase; issue 27): chosen by the rule docs/protocol.md states on the same subset (77.1 SR
    # against 68.0 for both of the paper's phases on 100 houses); its test run is in the protocol.
    # Greedy selection's rules tuned as hard as the planner's, on the same val_unseen subset
    # (12 runs, docs/protocol.md and docs/results/levers.md): no patience stop, stop once the
    # best visited node's P(d < 3 m) reaches 0.9 (against 0.4-0.8), the neighbour scope, the
    # final stop kept (tuned with both phases' F_d on 100 houses).
    # The planner's levers (experiments levers, the same subset; the row with the highest SR by
    # the rule docs/protocol.md states): the neighbour scope, the calibrated stop at tuned
    # greedy's threshold (the search answers moves only) and the progress reward; the root
    # move by Q was measured and not taken.
    agent = AgentConfig(
        checkpoints=CheckpointsConfig(distance="distance_cpu_data10x"),
        search=SearchConfig(step_cost_per_m=0.1, horizon=2, reward="progress", root_stops=False),
        scope="neighbours",
        stop_probability=0.9,
        tuned_greedy=GreedyConfig(patience=None, stop_probability=0.9),
    )
    return Config(
        "cpu",
        WorldConfig(render=RenderConfig(view_size_px=64)),
        EnvConfig(),
        distance=distance,
        synthesizer=synthesizer,
        agent=agent,
    )


def _test() -> Config:
    world = WorldConfig(
        house=HouseConfig(min_rooms=4, max_rooms=6), render=RenderConfig(view_size_px=16)
    )
    benchmark = BenchmarkConfig(
        train_houses=2,
        val_unseen_houses=1,
        test_houses=1,
        paths_per_house={"train": 3, "val_seen": 1, "val_unseen": 3, "test": 2},
        instructions_per_path=2,
    )
    waypoints = WaypointTrainingConfig(
        model=WaypointPredictorConfig(
            encoder=EncoderConfig(
                input_size_px=16,
                rgb_channels=(8, 16, 16),
                depth_channels=(8, 16, 16),
                rgb_dim=16,
                depth_dim=16,
            ),
            d_model=32,
            heads=2,
            layers=1,
            dropout=0.0,
        ),
        data=WaypointDataConfig(headings_per_node=2, off_graph_per_node=0),
        optim=OptimConfig(epochs=6, batch_size=8, learning_rate=3e-3),
    )
    distance = DistanceTrainingConfig(
        model=DistanceFunctionConfig(
            output="distribution",
            text=InstructionEncoderConfig(hidden_dim=16, dropout=0.0),
            network=DistanceNetConfig(hidden_dim=32, heads=2, num_layers=2, mlp_hidden=64),
        ),
        data=DistanceDataConfig(max_random_visits=3, max_path_steps=8),
        dagger=DaggerConfig(rounds=1, epochs=5, expert_probability=(0.5,)),
        optim=OptimConfig(
            epochs=25, batch_size=8, learning_rate=3e-3, weight_decay=1e-2, grad_clip=1.0
        ),
    )
    synthesizer = SynthesizerTrainingConfig(
        model=SynthesizerConfig(
            height_px=16,
            semantic_embedding=4,
            structure_channels=(8, 16, 16),
            image_channels=(8, 16, 16),
        ),
        data=SynthesizerDataConfig(headings_per_node=1),
        optim=OptimConfig(epochs=6, batch_size=8, learning_rate=3e-3, weight_decay=1e-4),
        max_eval_houses=1,
        eval_pairs=48,
    )
    segmenter = SegmenterTrainingConfig(
        model=SegmenterConfig(channels=(8, 16), stem_stride=1),
        optim=OptimConfig(epochs=12, batch_size=16, learning_rate=5e-3, weight_decay=1e-4),
    )
    return Config(
        "test", world, EnvConfig(), benchmark, waypoints, distance, synthesizer, segmenter
    )


def preset(name: str = "cpu") -> Config:
    """The named preset; raises ``ValueError`` listing the known ones."""
    builders = {"paper": _paper, "cpu": _cpu, "test": _test}
    if name not in builders:
        raise ValueError(f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}")
    return builders[name]()


def with_benchmark_seed(config: Config, seed: int) -> Config:
    return replace(config, benchmark=replace(config.benchmark, seed=seed))


def _parse(text: str, kind, where: str):
    """``text`` as a value of the field type ``kind`` (bool, int, float, str, optional ones, and
    tuples of one of them, ``tuple[int, ...]``, written ``8,16,32`` or ``[8, 16, 32]``)."""
    if typing.get_origin(kind) is tuple:
        args = typing.get_args(kind)
        if len(args) == 2 and args[1] is Ellipsis:
            body = text.strip()
            if body.startswith(("[", "(")) and body.endswith(("]", ")")):
                body = body[1:-1]
            items = [item.strip() for item in body.split(",") if item.strip()]
            return tuple(_parse(item, args[0], where) for item in items)
    if typing.get_origin(kind) in (typing.Union, types.UnionType):
        options = [k for k in typing.get_args(kind) if k is not type(None)]
        if text.lower() in ("none", "null"):
            return None
        kind = options[0]
    try:
        if kind is bool:
            if text.lower() not in ("true", "false", "1", "0", "yes", "no"):
                raise ValueError(text)
            return text.lower() in ("true", "1", "yes")
        if kind in (int, float, str):
            return kind(text)
    except ValueError:
        name = {int: "an integer", float: "a number", str: "a string", bool: "true or false"}
        raise ValueError(f"{where}: {text!r} is not {name.get(kind, kind.__name__)}") from None
    raise ValueError(f"{where}: a field of type {kind} cannot be set from the command line")


def override(config, path: str, value):
    """A copy of the (nested, frozen) dataclass ``config`` with the field at dotted ``path``
    (e.g. ``agent.search.iterations``) set to ``value``; a string is parsed as the field's type.
    Raises ``ValueError`` naming the path when a part of it is not a field."""
    head, _, rest = path.partition(".")
    names = {f.name for f in fields(config)}
    if head not in names:
        raise ValueError(
            f"config field {path!r}: {type(config).__name__} has no field {head!r} "
            f"(it has {', '.join(sorted(names))})"
        )
    if rest:
        inner = getattr(config, head)
        if not is_dataclass(inner):
            raise ValueError(f"config field {path!r}: {head!r} has no fields")
        return replace(config, **{head: override(inner, rest, value)})
    if isinstance(value, str):
        value = _parse(value, typing.get_type_hints(type(config))[head], path)
    return replace(config, **{head: value})


def apply_overrides(config, assignments: Iterable[str]):
    """``config`` with every ``"dotted.path=value"`` of ``assignments`` applied in order."""
    for assignment in assignments:
        path, equals, value = assignment.partition("=")
        if not equals:
            raise ValueError(f"--set {assignment!r}: expected FIELD=VALUE")
        try:
            config = override(config, path.strip(), value.strip())
        except ValueError as error:
            raise ValueError(f"--set {assignment}: {error}") from None
    return config


__all__ = [
    "PRESETS",
    "AgentConfig",
    "Config",
    "apply_overrides",
    "from_dict",
    "override",
    "preset",
    "with_benchmark_seed",
]
