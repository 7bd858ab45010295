"""An agent's whole setting as one typed config: what it loads, what it sees, how it decides.

``AgentConfig`` sits inside the preset's ``Config`` (``config.agent``), so ``--preset paper`` is
the paper's setting; ``dreamwalker eval`` overrides its fields from flags (``--iterations``,
``--semantics``, or any field with ``--set agent.search.horizon=2``), and a results folder
records the resolved config whole. ``evaluation.agent_registry`` builds each agent from it and
says which of its fields each agent reads.

This module imports no training code and no network: it is configuration only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .actions import SUCCESS_DISTANCE_M
from .planning.mcts import SearchConfig
from .planning.waypoint_agent import SCOPES, WaypointAgentConfig

ENGINES = ("auto", "torch", "onnxruntime")
"""What may run the networks (``dreamwalker.onnx_engine``)."""
SEMANTICS = ("predicted", "ground-truth")
"""Where non-privileged agents' ``semantic`` images come from: the shipped segmenter's
prediction from RGB-D (the paper's RedNet), or the renderer's ground truth (privileged)."""
IMAGINATIONS = ("learned", "copy_memory", "perfect")


@dataclass(frozen=True)
class CheckpointsConfig:
    """The checkpoints an agent loads: ``None`` is the preset's shipped one
    (``KIND_PRESET``), a bare name such as ``distance_cpu_imagined`` another shipped one, and
    anything else a path (``checkpoint_io.checkpoint_path``)."""

    waypoints: str | None = None
    distance: str | None = None
    synthesizer: str | None = None
    segmenter: str | None = None


@dataclass(frozen=True)
class GreedyConfig:
    """The greedy-selection agent's stop rules (``planning.agents.GreedyAgent``)."""

    stop_radius_m: float = SUCCESS_DISTANCE_M
    """Go to the best node and stop once its ``F_d`` is within this (metres)."""
    patience: int | None = 2
    """Decisions in a row without ``F_d`` progress before stopping (``None``: never by this
    rule)."""
    stop_probability: float = 0.5
    """With a stop head: stop once the best visited node's ``P(d < 3 m)`` reaches this."""
    scope: str = "neighbours"
    """Where it chooses: ``neighbours`` (the current node's candidates, else the frontier) or
    ``frontier`` (every selectable candidate, as Dreamwalker's search)."""
    final_stop: bool = True
    """The loop's final stop (``WaypointAgentConfig.final_stop``) for this agent."""

    def __post_init__(self) -> None:
        if self.scope not in SCOPES:
            raise ValueError(f"greedy scope must be one of {', '.join(SCOPES)}, got {self.scope!r}")


@dataclass(frozen=True)
class AgentConfig:
    """Everything about an agent but its name (which ``dreamwalker eval --agent`` gives)."""

    seed: int = 0
    """Seeds the random baseline and the search."""
    semantics: str = "predicted"
    """``predicted`` or ``ground-truth`` (see ``SEMANTICS``); privileged agents (oracle,
    perfect-distance, perfect imagination) may read ground truth whatever this says."""
    checkpoints: CheckpointsConfig = field(default_factory=CheckpointsConfig)
    loop: WaypointAgentConfig = field(default_factory=WaypointAgentConfig)
    """Decision-loop rules of the waypoint agents (controller, graph, limits); node features
    follow the distance checkpoint."""
    search: SearchConfig = field(default_factory=SearchConfig)
    """Dreamwalker's MCTS (its ``seed`` is replaced by ``seed`` above)."""
    imagination: str = "learned"
    """Dreamwalker's imagination: ``learned``, ``copy_memory`` or the oracle ``perfect``."""
    greedy: GreedyConfig = field(default_factory=GreedyConfig)
    """Greedy selection as shipped (``--agent greedy``)."""
    tuned_greedy: GreedyConfig = field(default_factory=GreedyConfig)
    """Greedy selection with its rules tuned on the preset's development split
    (``--agent tuned-greedy``; docs/protocol.md lists the choices)."""
    patience: int | None = None
    """Dreamwalker, beyond the paper: stop after this many decisions without ``F_d``
    progress (``None``: never)."""
    stop_probability: float | None = None
    """Dreamwalker, beyond the paper: stop at the most probable visited node without searching
    once its ``P(d < 3 m)`` reaches this (greedy's stop rule; ``None``: the search decides
    every stop)."""
    arrival_reuse_m: float | None = None
    """Dreamwalker, beyond the paper: at a real arrival, serve candidates from the last
    search's imagined panoramas within this many metres (``planning.dream_world``; ``None``:
    imagine them anew from the real panorama, the paper's way)."""
    scope: str = "frontier"
    """Dreamwalker, beyond the paper: the search's moves, ``frontier`` (every candidate of a
    state's graph, the paper's) or ``neighbours`` (the candidates next to the state's current
    node when there are any: greedy selection's scope)."""
    true_distance_fraction: float = 0.0
    """Dreamwalker, the Fig. 3 probe (privileged): share of places whose ``F_d`` is replaced
    by the true geodesic distance."""
    true_distance_stop: bool = True
    """The probe: a replaced place's stop probability ``P(d < 3 m)`` is the truth too (1 or 0);
    False replaces the distances only (the probe before 2026-12-22)."""
    forward_steps: int = 40
    """The forward baseline's steps."""
    open_vocabulary: bool = False
    """Read the words outside ``F_d``'s vocabulary that GloVe knows through the bridge
    (``perception.text``: a linear map from GloVe to the trained embeddings, fitted on the
    vocabulary's own words) instead of as ``<unk>``, whatever the checkpoint was trained with;
    for instructions people wrote (real R2R-CE). The procedural benchmark's words are nearly all
    in the vocabulary, so it changes little there."""
    engine: str = "auto"
    """What runs the synthesizer's U-Nets and the waypoint predictor's CNNs: ``torch``,
    ``onnxruntime`` or ``auto`` (ONNX Runtime when installed and equal to torch within
    ``onnx_engine.TOLERANCE``, else torch); see ``dreamwalker.onnx_engine``."""

    def __post_init__(self) -> None:
        if self.semantics not in SEMANTICS:
            raise ValueError(
                f"semantics must be one of {', '.join(SEMANTICS)}, got {self.semantics!r}"
            )
        if self.imagination not in IMAGINATIONS:
            raise ValueError(
                f"imagination must be one of {', '.join(IMAGINATIONS)}, got {self.imagination!r}"
            )
        if self.scope not in SCOPES:
            raise ValueError(f"scope must be one of {', '.join(SCOPES)}, got {self.scope!r}")
        if self.engine not in ENGINES:
            raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {self.engine!r}")
