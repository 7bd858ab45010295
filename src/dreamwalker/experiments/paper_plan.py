"""What ``experiments paper`` runs: the protocol's episode selection
(``PaperExperimentsConfig``, ``PAPER_EXPERIMENTS`` by preset), one ``RunSpec`` per evaluation,
every table's runs (``plan_runs``), the order they run in, and each run's config.

The tables, the selection and the probes beyond the paper are described in
``experiments.paper``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

from ..actions import SUCCESS_DISTANCE_M
from ..checkpoint_io import checkpoint_path
from ..config import Config
from ..config import preset as preset_config
from ..evaluation.session import eval_config

STOP_RADIUS_M = SUCCESS_DISTANCE_M
TABLE1_BASELINES = ("random", "forward", "greedy", "tuned-greedy")
"""Table 1's agents before Dreamwalker at horizon 0 and Dreamwalker: ``greedy`` with the stop
rules it ships with, ``tuned-greedy`` with the preset's tuned ones
(``AgentConfig.tuned_greedy``)."""


@dataclass(frozen=True)
class PaperExperimentsConfig:
    """What ``experiments paper`` runs (docs/protocol.md)."""

    table1_episodes: int | None = None
    """Table 1's episodes per split; ``None`` (the protocol): every episode."""
    ablation_share: float = 1.0
    """Share of the ablation split the ablations and probes run on (spread over it)..."""
    ablation_min_episodes: int = 300
    """... but at least this many episodes (the whole split when it is smaller)."""
    ablation_split: str = "val_unseen"
    splits: tuple[str, ...] = ("val_seen", "val_unseen", "test")
    held_out_split: str = "test"
    """Never used to choose a knob: the patience probe skips it."""
    iterations: tuple[int, ...] = (10, 30, 50, 70)
    horizons: tuple[int, ...] = (0, 2, 4, 6)
    true_distance_fractions: tuple[float, ...] = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)
    stop_radii_m: tuple[float, ...] = (3.0, 4.5, 6.0)
    """Beyond the paper: the stop reward's radius (3 m is the paper's and the default)."""
    default_iterations: int = 50
    default_horizon: int = 4

    def __post_init__(self) -> None:
        if self.default_iterations not in self.iterations:
            raise ValueError("the iteration sweep must include the default iterations")
        if self.default_horizon not in self.horizons:
            raise ValueError("the horizon sweep must include the default horizon")
        if 0.0 not in self.true_distance_fractions:
            raise ValueError("the true-distance sweep must include 0 (the learned F_d)")
        if not 0.0 <= self.ablation_share <= 1.0:
            raise ValueError(f"ablation_share must be in [0, 1], got {self.ablation_share}")
        if self.ablation_min_episodes < 1:
            raise ValueError("ablation_min_episodes must be >= 1")
        if self.ablation_split == self.held_out_split:
            raise ValueError("the ablations run on a development split, not the held-out one")

    def ablation_episodes(self, split_size: int) -> int | None:
        """The ablations' episode count on a split of ``split_size`` episodes; ``None`` when
        that is the whole split (so the runs are shared with Table 1's)."""
        wanted = max(self.ablation_min_episodes, math.ceil(self.ablation_share * split_size))
        return None if wanted >= split_size else wanted

    @property
    def development_splits(self) -> tuple[str, ...]:
        return tuple(split for split in self.splits if split != self.held_out_split)


PAPER_EXPERIMENTS: dict[str, PaperExperimentsConfig] = {
    "paper": PaperExperimentsConfig(),
    "cpu": PaperExperimentsConfig(
        ablation_share=0.6,
        ablation_min_episodes=300,
        default_horizon=preset_config("cpu").agent.search.horizon,  # the preset's agent
    ),
    "test": PaperExperimentsConfig(
        table1_episodes=1,
        ablation_share=0.0,
        ablation_min_episodes=1,
        splits=("val_unseen",),
        iterations=(2, 4),
        horizons=(0, 2),
        true_distance_fractions=(0.0, 1.0),
        stop_radii_m=(3.0, 6.0),
        default_iterations=4,
        default_horizon=2,
    ),
}


@dataclass(frozen=True)
class RunSpec:
    """One evaluation: agent, split and episode count, Dreamwalker's imagination and search,
    and the Fig. 3 fraction. ``key`` names its results folder."""

    agent: str
    split: str
    episodes: int | None
    imagination: str = "learned"
    iterations: int | None = None
    horizon: int | None = None
    true_distance_fraction: float = 0.0
    distance: str | None = None
    """An ``F_d`` checkpoint other than the shipped first-phase one (its file stem joins the
    key)."""
    stop_radius_m: float | None = None
    """The stop reward's radius, when not the default 3 m."""
    rollout: str | None = None
    """The rollout kind, when not the default (fast)."""
    patience: int | None = None
    """Dreamwalker's greedy-style stop after this many decisions without progress."""

    @property
    def key(self) -> str:
        name = self.agent
        if self.agent == "dreamwalker":
            name += f"_{self.imagination}_it{self.iterations}_h{self.horizon}"
            if self.true_distance_fraction:
                name += f"_true{self.true_distance_fraction:g}"
        if self.distance is not None:
            name += f"_{Path(self.distance).stem}"
        if self.stop_radius_m is not None:
            name += f"_stop{self.stop_radius_m:g}"
        if self.rollout is not None:
            name += f"_{self.rollout}_rollouts"
        if self.patience is not None:
            name += f"_patience{self.patience}"
        count = "all" if self.episodes is None else str(self.episodes)
        return f"{name}_{self.split}_{count}"


def plan_runs(
    config: PaperExperimentsConfig,
    ablation_split_size: int,
    other_phase_distance: str | None = None,
) -> dict[str, list[RunSpec]]:
    """Every table's runs (a run shared by several tables appears in each), for an ablation
    split of ``ablation_split_size`` episodes. With ``other_phase_distance`` (the ``F_d``
    checkpoint of the training phase the preset's agent does not use: the first phase alone,
    or the paper's second phase on imagined observations), Table 2 also runs Dreamwalker with
    it. Table 1, split by split (the held-out split last): ``TABLE1_BASELINES``, Dreamwalker at
    horizon 0 and Dreamwalker; Table 4's horizon 0 is Dreamwalker at horizon 0 on the ablation
    episodes (Table 1's run when those are the whole split)."""
    ablation_episodes = config.ablation_episodes(ablation_split_size)
    dw = RunSpec(
        "dreamwalker",
        config.ablation_split,
        ablation_episodes,
        iterations=config.default_iterations,
        horizon=config.default_horizon,
    )
    greedy = RunSpec("greedy", config.ablation_split, ablation_episodes)
    table1 = []
    # The held-out split last, so its runs are the last of Table 1's (stable otherwise).
    for split in sorted(config.splits, key=lambda split: split == config.held_out_split):
        for agent in TABLE1_BASELINES:
            table1.append(RunSpec(agent, split, config.table1_episodes))
        planner = replace(dw, split=split, episodes=config.table1_episodes)
        if planner.horizon != 0:
            table1.append(replace(planner, horizon=0))  # Dreamwalker without look-ahead
        table1.append(planner)
    table2 = [dw, replace(dw, imagination="perfect"), replace(dw, imagination="copy_memory")]
    if other_phase_distance is not None:
        table2.append(replace(dw, distance=other_phase_distance))
    return {
        "table2": [*table2, greedy],
        "table3": [replace(dw, iterations=n) for n in config.iterations],
        "table4": [replace(dw, horizon=k) for k in config.horizons],
        "fig3": [replace(dw, true_distance_fraction=p) for p in config.true_distance_fractions],
        "table1": table1,
        "stop": [
            dw if radius == STOP_RADIUS_M else replace(dw, stop_radius_m=radius)
            for radius in config.stop_radii_m
        ],
        "rollout": [dw, replace(dw, rollout="imagined")],
        "patience": [
            spec
            for split in config.development_splits
            for spec in (
                RunSpec("greedy", split, config.table1_episodes),
                replace(dw, split=split, episodes=config.table1_episodes),
                replace(dw, split=split, episodes=config.table1_episodes, patience=2),
            )
        ],
    }


def run_order(plan: dict[str, list[RunSpec]]) -> list[RunSpec]:
    """Each run once, at its first table: the ablations first (Tables 2-4 and Fig. 3, the
    ablations' Dreamwalker first of all), then Table 1's runs not run yet (split by split, the
    held-out split last), and last the probes beyond the paper (stop radius, rollout kind,
    patience)."""
    order: dict[str, RunSpec] = {}
    for table in ("table2", "table3", "table4", "fig3", "table1", "stop", "rollout", "patience"):
        for spec in plan[table]:
            order.setdefault(spec.key, spec)
    return list(order.values())


def spec_config(preset: str, spec: RunSpec) -> Config:
    """The whole config a run of ``spec`` evaluates with: ``preset``'s, with the spec's fields."""
    return eval_config(
        preset,
        {
            "agent.imagination": spec.imagination,
            "agent.search.iterations": spec.iterations,
            "agent.search.horizon": spec.horizon,
            "agent.true_distance_fraction": spec.true_distance_fraction,
            "agent.checkpoints.distance": spec.distance,
            "agent.search.stop_radius_m": spec.stop_radius_m,
            "agent.search.rollout": spec.rollout,
            "agent.patience": spec.patience,
        },
    )


def other_phase_distance(preset: str) -> str | None:
    """The shipped ``F_d`` of the training phase the preset's agent does not plan with, as a
    bare checkpoint name: the first phase alone (``distance_PRESET``) when the agent uses the
    second (``distance_PRESET_imagined``), the second when it uses the first; ``None`` when the
    preset ships only one, or its agent names another checkpoint."""
    first, second = f"distance_{preset}", f"distance_{preset}_imagined"
    agent = preset_config(preset).agent.checkpoints.distance
    other = {None: second, first: second, second: first}.get(agent)
    if other is None or not checkpoint_path(other).is_file():
        return None
    return other


__all__ = [
    "PAPER_EXPERIMENTS",
    "PaperExperimentsConfig",
    "RunSpec",
    "other_phase_distance",
    "plan_runs",
    "run_order",
    "spec_config",
]
