"""The settings of every training run, as typed frozen dataclasses and nothing else.

Each trainer reads its part of ``config.Config`` (``waypoints``, ``distance``, ``synthesizer``,
``segmenter``) from here. This module imports no training code: only the model configs the
training configs hold (``perception``, ``planning``, ``world_model``), so ``dreamwalker.config``
and everything that builds a ``Config`` for evaluation load no trainer. The trainers
(``training.waypoints``, ``training.distance`` and the others) re-export the config they read.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .geometry import NUM_VIEWS
from .perception.depth_baseline import DepthBaselineConfig
from .perception.node_features import NodeFeatureConfig
from .perception.segmenter import SegmenterConfig
from .perception.waypoint_targets import WaypointTargetConfig
from .perception.waypoints import WaypointPredictorConfig
from .planning.distance_model import DistanceFunctionConfig
from .world_model.graph import GraphConfig
from .world_model.synthesizer import SynthesizerConfig

PAPER_LEARNING_RATE = 2.5e-5
"""The supplement's AdamW learning rate for ``F_d``."""


@dataclass(frozen=True)
class OptimConfig:
    """Optimiser settings."""

    epochs: int = 10
    batch_size: int = 32
    learning_rate: float = 1e-3
    weight_decay: float = 1e-4
    grad_clip: float = 1.0
    """Largest gradient norm (clipped above it)."""
    seed: int = 0
    """Seeds initialisation, dropout and shuffling."""


@dataclass(frozen=True)
class WaypointDataConfig:
    """How many panoramas are taken per viewpoint, and how."""

    data_seed: int = 0
    """Seeds headings and off-graph positions (mixed with each house's seed)."""
    headings_per_node: int = 3
    """Panoramas at random headings on each viewpoint."""
    off_graph_per_node: int = 1
    """Panoramas near (not on) each viewpoint."""
    off_graph_min_m: float = 0.3
    off_graph_max_m: float = 1.0
    stored_size_px: int | None = None
    """Panoramas larger than this are stored area-downsampled to it (set it to the encoder's
    input size: the encoder would shrink them anyway); ``None`` keeps the render size. The
    ``paper`` preset's 224-px renders would otherwise need about 3 MB per panorama."""
    targets: WaypointTargetConfig = WaypointTargetConfig()


@dataclass(frozen=True)
class WaypointTrainingConfig:
    """Everything ``dreamwalker train waypoints`` needs besides the world and the benchmark."""

    model: WaypointPredictorConfig = field(default_factory=WaypointPredictorConfig)
    data: WaypointDataConfig = field(default_factory=WaypointDataConfig)
    optim: OptimConfig = field(default_factory=lambda: OptimConfig(epochs=12, batch_size=32))
    baseline: DepthBaselineConfig = field(default_factory=DepthBaselineConfig)
    positive_weight: float = 10.0
    """Loss weight of a target cell is ``1 + positive_weight * target``: the targets are mostly
    zeros, and plain MSE settles on predicting none (write-up in docs/waypoints.md)."""
    max_train_houses: int | None = None
    """Use only the first this many train houses (``None``: all of them)."""
    max_eval_houses: int | None = None
    """Evaluate on only the first this many val_unseen houses (``None``: all)."""


@dataclass(frozen=True)
class DistanceDataConfig:
    """How the training graphs are grown (see ``training.distance_data``)."""

    data_seed: int = 0
    max_random_visits: int = 5
    """At most this many random extra visits per step (the supplement's 5)."""
    max_path_steps: int = 12
    arrive_m: float = 1.0
    """Stop growing once the ground-truth node is this close (geodesic m) to the goal."""
    node_features: NodeFeatureConfig = field(default_factory=NodeFeatureConfig)
    graph: GraphConfig = field(default_factory=GraphConfig)
    imagined_fraction: float = 0.0
    """Share of visits (after the start) observed through the scene synthesizer instead of the
    world (F_d's second training phase); needs a synthesizer."""
    semantics: str = "predicted"
    """The semantics the node features (and imagination) read: ``predicted`` by the shipped
    segmenter from RGB-D, as the agent sees them at evaluation, or the renderer's
    ``ground-truth``."""

    def __post_init__(self) -> None:
        if self.semantics not in ("predicted", "ground-truth"):
            raise ValueError(f"semantics must be predicted or ground-truth, got {self.semantics!r}")


@dataclass(frozen=True)
class DaggerConfig:
    """The DAgger rounds of ``dreamwalker train distance`` (0 rounds: reference graphs only)."""

    rounds: int = 0
    expert_probability: tuple[float, ...] = (0.5, 0.25, 0.1)
    """Per round, the probability that the expert's choice replaces the agent's (the last value
    repeats for further rounds)."""
    epochs: int = 4
    """Epochs of each round's training, continuing from the previous round's ``F_d``."""
    episodes_per_path: int = 1
    """Training episodes walked per path (its first instructions)."""
    max_paths: int | None = None
    """Walk only the first paths (sorted ids); None: every training path."""
    data_seed: int = 0

    def probability(self, round_index: int) -> float:
        """The expert probability of round ``round_index`` (1-based)."""
        values = self.expert_probability
        return float(values[min(round_index, len(values)) - 1])


@dataclass(frozen=True)
class SiblingRankingConfig:
    """Beyond the paper: a pairwise loss on siblings (the candidates next to one visited node,
    among which the agent chooses). For every two siblings whose true distances differ by more
    than ``margin_m``, ``softplus((F_d(near) - F_d(far)) / temperature_m)`` on the predicted
    distances (m), averaged over the batch's pairs and added ``weight`` times to the per-node
    loss. ``weight`` 0 (the default, the paper) turns it off."""

    weight: float = 0.0
    margin_m: float = 0.25
    temperature_m: float = 1.0

    def __post_init__(self) -> None:
        if self.weight < 0 or self.margin_m < 0 or self.temperature_m <= 0:
            raise ValueError(
                "sibling ranking needs weight >= 0, margin_m >= 0 and temperature_m > 0, got "
                f"{self.weight}, {self.margin_m}, {self.temperature_m}"
            )


@dataclass(frozen=True)
class HardNegativeConfig:
    """Beyond the paper: hard negatives (``data.hard_negatives``). In each batch, a share
    ``fraction`` of the graphs that hold a node within the stop radius of the goal is paired
    with a hard negative of its instruction (its last landmark or room swapped for another)
    instead; under it, the nodes within the radius are trained towards a low stop probability,
    ``-log(1 - P(d < r))`` averaged over them and added ``weight`` times to the loss (no other
    node of such a graph is trained). ``weight`` 0 (the default) turns it off; it needs the
    distribution output."""

    weight: float = 0.0
    fraction: float = 0.25
    landmark_share: float = 0.5
    """Share of negatives that swap the last landmark (the rest the last room)."""
    seed: int = 0

    def __post_init__(self) -> None:
        if self.weight < 0 or not 0.0 <= self.fraction <= 1.0:
            raise ValueError(
                f"hard negatives need weight >= 0 and fraction in [0, 1], got {self.weight}, "
                f"{self.fraction}"
            )
        if not 0.0 <= self.landmark_share <= 1.0:
            raise ValueError(f"landmark_share must be in [0, 1], got {self.landmark_share}")


@dataclass(frozen=True)
class DistanceTrainingConfig:
    """Everything ``dreamwalker train distance`` needs besides the world and the benchmark."""

    model: DistanceFunctionConfig = field(
        default_factory=lambda: DistanceFunctionConfig(output="distribution")
    )
    """The ``F_d`` to train: by default the distribution output with its stop probability."""
    data: DistanceDataConfig = field(default_factory=DistanceDataConfig)
    dagger: DaggerConfig = field(default_factory=DaggerConfig)
    """Rounds of training graphs from the agent's own walks (``distance_rollouts``)."""
    optim: OptimConfig = field(
        default_factory=lambda: OptimConfig(
            epochs=12, batch_size=16, learning_rate=1e-3, weight_decay=1e-2, grad_clip=1.0
        )
    )
    paper_learning_rate: float = PAPER_LEARNING_RATE
    """The supplement's AdamW learning rate, for the record (see ``training.distance``)."""
    ranking: SiblingRankingConfig = field(default_factory=SiblingRankingConfig)
    """The sibling ranking loss (off by default)."""
    negatives: HardNegativeConfig = field(default_factory=HardNegativeConfig)
    """Hard negatives of the instructions (off by default)."""
    max_train_paths: int | None = None
    max_eval_paths: int | None = None

    def check_negatives(self) -> None:
        """Raise ``ValueError`` when hard negatives are on without the stop head they train
        (``model.output`` must be ``distribution``)."""
        if self.negatives.weight > 0 and self.model.output != "distribution":
            raise ValueError(
                "distance.negatives.weight > 0 trains the stop probability: it needs "
                f"distance.model.output=distribution, not {self.model.output!r}"
            )

    def check_node_features(self) -> None:
        """Raise ``ValueError`` when the graphs would be grown with other node features than
        the model reads (``model.node_features`` against ``data.node_features``; ``--set``
        changes one field at a time, so this is checked when a run starts)."""
        if self.model.node_features != self.data.node_features:
            raise ValueError(
                "distance.model.node_features and distance.data.node_features differ "
                f"({self.model.node_features} against {self.data.node_features}): the graphs "
                "must be grown with the features the model reads; set both"
            )


@dataclass(frozen=True)
class SegmenterDataConfig:
    """Which views are rendered per viewpoint."""

    data_seed: int = 0
    """Seeds the headings (mixed with each house's seed)."""
    headings_per_node: int = 2
    """Panoramas at random headings on each viewpoint."""
    view_stride: int = 3
    """Keep views ``0, view_stride, 2 * view_stride, ...`` of each panorama (1: all 12)."""

    def __post_init__(self) -> None:
        if self.headings_per_node < 1:
            raise ValueError(
                f"SegmenterDataConfig.headings_per_node must be >= 1, got {self.headings_per_node}"
            )
        if not 1 <= self.view_stride <= NUM_VIEWS:
            raise ValueError(
                f"SegmenterDataConfig.view_stride must be 1..{NUM_VIEWS}, got {self.view_stride}"
            )


@dataclass(frozen=True)
class RowDepthPriorConfig:
    """The trivial baseline's cells."""

    depth_bin_m: float = 0.5
    """Width of a depth bin; pixels with no hit (depth 0) have a bin of their own."""


@dataclass(frozen=True)
class SegmenterTrainingConfig:
    """Everything ``dreamwalker train segmenter`` needs besides the world and the benchmark."""

    model: SegmenterConfig = field(default_factory=SegmenterConfig)
    data: SegmenterDataConfig = field(default_factory=SegmenterDataConfig)
    optim: OptimConfig = field(
        default_factory=lambda: OptimConfig(
            epochs=5, batch_size=32, learning_rate=3e-3, weight_decay=1e-4
        )
    )
    class_weight_power: float = 0.5
    """Class weights ``(median frequency / frequency) ** power``; 0 gives plain cross-entropy."""
    max_class_weight: float = 10.0
    """Cap on a class weight (rare classes would otherwise dominate the loss)."""
    baseline: RowDepthPriorConfig = field(default_factory=RowDepthPriorConfig)
    max_train_houses: int | None = None
    """Use only the first this many train houses (``None``: all of them)."""
    max_eval_houses: int | None = None
    """Evaluate on only the first this many val_unseen houses (``None``: all)."""


@dataclass(frozen=True)
class SynthesizerDataConfig:
    """How panoramas are taken and walked."""

    data_seed: int = 0
    """Seeds headings and walks (mixed with each house's seed)."""
    headings_per_node: int = 2
    """Panoramas at random headings on each viewpoint."""
    max_pair_m: float = 3.0
    """Longest step of a pair or chain (planar metres)."""
    chain_fraction: float = 0.3
    """Share of training batches that are chains rather than pairs."""
    min_chain_steps: int = 2
    max_chain_steps: int = 6


@dataclass(frozen=True)
class SynthesizerTrainingConfig:
    """The synthesizer, its data and its optimisation."""

    model: SynthesizerConfig = field(default_factory=SynthesizerConfig)
    data: SynthesizerDataConfig = field(default_factory=SynthesizerDataConfig)
    optim: OptimConfig = field(
        default_factory=lambda: OptimConfig(
            epochs=6, batch_size=8, learning_rate=1e-3, weight_decay=1e-4
        )
    )
    range_weight: float = 5.0
    rgb_weight: float = 5.0
    max_train_houses: int | None = None
    """Use only the first this many training houses (None: all)."""
    max_eval_houses: int = 6
    """val_unseen houses rendered for the held-out score after every epoch."""
    eval_pairs: int = 192
    """Held-out pairs scored after every epoch."""


__all__ = [
    "DaggerConfig",
    "DistanceDataConfig",
    "DistanceTrainingConfig",
    "OptimConfig",
    "PAPER_LEARNING_RATE",
    "RowDepthPriorConfig",
    "SegmenterDataConfig",
    "SegmenterTrainingConfig",
    "HardNegativeConfig",
    "SiblingRankingConfig",
    "SynthesizerDataConfig",
    "SynthesizerTrainingConfig",
    "WaypointDataConfig",
    "WaypointTrainingConfig",
]
