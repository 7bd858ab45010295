"""``dreamwalker experiments paper``: the paper's Tables 1-4 and Fig. 3 on our benchmark.

One command runs every evaluation the tables need, one results folder per run under
``runs``, and rewrites ``docs/results/paper.md`` (with ``paper.json`` and two plots) after each
run, so a killed command resumes where it stopped (finished runs are skipped, a half-done run
goes on from its last episode) and the page shows what is done so far.

- Table 1: random, forward, greedy selection and Dreamwalker on val_seen, val_unseen and test
  (test scored with its held-back goals): NE, TL, SR, OR, SPL.
- Table 2: Dreamwalker, Perfect Imagination (an oracle), Copy Memory and Greedy Selection;
  where the preset ships ``F_d`` after both of the paper's training phases
  (``distance_PRESET_imagined``, the second on imagined observations) and after the first
  alone (``distance_PRESET``), also Dreamwalker with the one its agent does not use.
- Tables 3 and 4: search iterations and planning horizons, with the planning time per decision
  (``agent_info.search_seconds / decisions``, each worker on one thread). Horizon 0 is the
  greedy selection agent: the paper's horizon-0 row is its Greedy Selection row, number for
  number (a search that imagines nothing has no way to judge a stop but ``F_d`` alone).
- Fig. 3: SR as ``F_d``'s estimates are replaced by true distances with probability p
  (``planning.true_distance_mix``).
- Beyond the paper: the stop reward's radius (``SearchConfig.stop_radius_m``), with the share
  of episodes that ran out of actions; fast rollouts against rollouts that imagine every
  step; and Dreamwalker with the greedy agent's patience stop (stop at the best visited node
  after two decisions without progress), on the development splits.

Every table that claims a comparison gives ``SR − reference`` on the same episodes with its
95 % house-bootstrap interval, and the findings give each claim's verdict
(``paper_comparisons``, ``paper_findings``, ``evaluation.paired``).

Episodes follow docs/protocol.md, chosen in terms of the split so the choice holds as the
benchmark grows (``PAPER_EXPERIMENTS``): Table 1 runs on every episode of every split; the
ablations and the probes run on one fixed subset of the development split val_unseen, spread
over it (one instruction of every few paths, every house): ``ablation_share`` of the split
but at least ``ablation_min_episodes`` (300), or the whole split when that is smaller. The
patience probe tunes a stop rule, so it runs on the development splits only, never on test.
``paper`` runs the ablations on the whole split; ``test`` is a smoke setting for the tests
(one episode per run), the protocol in shape only. How long the ``cpu`` preset takes on the
enlarged benchmark has not been measured yet (the former 96-episode selection took about 85
minutes on two cores).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from rich.console import Console

from ..actions import MAX_EPISODE_ACTIONS
from ..checkpoint_io import checkpoint_path
from ..config import Config
from ..config import preset as preset_config
from ..evaluation.results_file import SUMMARY_JSON
from ..evaluation.run_identity import EpisodeSelection
from ..evaluation.runner import load_results
from ..evaluation.session import EvalRequest, eval_config, split_episodes
from ..evaluation.sweep import FinishedRuns, SweepRun, run_sweep
from ..execution import ExecutionConfig
from ..planning.mcts import SearchConfig
from .paper_comparisons import judged, plan_comparisons
from .paper_tables import comparison_records, paper_markdown, save_paper_plots

STOP_RADIUS_M = SearchConfig().stop_radius_m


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
    it."""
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
    for split in config.splits:
        for agent in ("random", "forward", "greedy"):
            table1.append(RunSpec(agent, split, config.table1_episodes))
        table1.append(replace(dw, split=split, episodes=config.table1_episodes))
    table2 = [dw, replace(dw, imagination="perfect"), replace(dw, imagination="copy_memory")]
    if other_phase_distance is not None:
        table2.append(replace(dw, distance=other_phase_distance))
    return {
        "table2": [*table2, greedy],
        "table3": [replace(dw, iterations=n) for n in config.iterations],
        "table4": [greedy if k == 0 else replace(dw, horizon=k) for k in config.horizons],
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
    """Each run once: the ablations' Dreamwalker and greedy first, then the ablations, Table 1's
    other splits, and last the probes beyond the paper (stop radius, rollout kind, patience)."""
    order: dict[str, RunSpec] = {}
    for table in ("table2", "table3", "table4", "fig3", "table1", "stop", "rollout", "patience"):
        for spec in plan[table]:
            order.setdefault(spec.key, spec)
    return list(order.values())


def finished_summary(folder: Path, spec: RunSpec, split_size: int) -> dict | None:
    """The run's summary with its planning time per decision, if all its episodes are done."""
    path = folder / SUMMARY_JSON
    if not path.is_file():
        return None
    summary = json.loads(path.read_text(encoding="utf-8"))
    wanted = split_size if spec.episodes is None else min(spec.episodes, split_size)
    if summary.get("count") != wanted:
        return None
    metrics = dict(summary["metrics"])
    records = load_results(folder)
    metrics["out_of_actions"] = sum(
        len(r["actions"]) >= MAX_EPISODE_ACTIONS for r in records
    ) / max(len(records), 1)
    metrics["stopped"] = sum(bool(r["stopped"]) for r in records) / max(len(records), 1)
    infos = [r["agent_info"] for r in records if r.get("agent_info")]
    decisions = sum(i["decisions"] for i in infos)
    if decisions:
        metrics["s_per_step"] = sum(i["search_seconds"] for i in infos) / decisions
        metrics["imagined_per_step"] = sum(i["imagined"] for i in infos) / decisions
    return metrics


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


def run_paper_experiments(
    *,
    data: Path,
    preset: str,
    runs: Path,
    out: Path,
    images: Path,
    workers: int,
    experiments: PaperExperimentsConfig | None = None,
    only: Sequence[str] | None = None,
    write_only: bool = False,
) -> str:
    """Run what is not done yet (all tables, or the ``only`` ones), rewriting the page after
    every run; return the markdown. With ``write_only``, run nothing: write the page from the
    runs already finished (the others show as not run)."""
    console = Console()
    experiments = experiments or PAPER_EXPERIMENTS[preset]
    ablation_size = len(split_episodes(data, experiments.ablation_split))
    plan = plan_runs(experiments, ablation_size, other_phase_distance(preset))
    comparisons = plan_comparisons(
        plan, experiments.default_iterations, experiments.default_horizon
    )
    if only:
        unknown = sorted(set(only) - set(plan))
        if unknown:
            raise ValueError(f"unknown table {unknown[0]!r}; choose from {', '.join(plan)}")
        plan = {table: (specs if table in only else []) for table, specs in plan.items()}
        comparisons = {table: (c if table in only else []) for table, c in comparisons.items()}
    sizes = {
        split: len(split_episodes(data, split))
        for split in {s.split for specs in plan.values() for s in specs}
    }
    order = run_order(plan)
    sweep = [
        SweepRun(
            spec.key,
            EvalRequest(
                data=data,
                split=spec.split,
                agent=spec.agent,
                out=runs / spec.key,
                config=spec_config(preset, spec),
                selection=EpisodeSelection(count=spec.episodes, spread=True),
            ),
        )
        for spec in order
    ]
    specs = {spec.key: spec for spec in order}
    by_key = {run.key: run for run in sweep}
    # A finished folder made with another setting or other weights is refused, not reused.
    is_finished = FinishedRuns(
        lambda run: (
            finished_summary(run.request.out, specs[run.key], sizes[run.request.split]) is not None
        )
    )

    def finished(spec: RunSpec) -> dict | None:
        if not is_finished(by_key[spec.key]):
            return None
        return finished_summary(runs / spec.key, spec, sizes[spec.split])

    def rewrite() -> str:
        done = {spec.key: summary for spec in order if (summary := finished(spec)) is not None}
        episodes = {key: load_results(runs / key) for key in done}
        results = judged(comparisons, episodes)
        markdown = paper_markdown(
            plan, done, comparisons, results, data=data, preset=preset, images=images, out=out
        )
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(markdown, encoding="utf-8")
        stored = {
            "config": asdict(experiments),
            "runs": done,
            "comparisons": comparison_records(comparisons, results),
        }
        (out.with_suffix(".json")).write_text(json.dumps(stored, indent=1) + "\n", "utf-8")
        save_paper_plots(plan, done, episodes, images)
        return markdown

    if write_only:
        rewrite()
        console.print(f"wrote {out} from the finished runs (ran nothing)")
        return out.read_text(encoding="utf-8")
    markdown = run_sweep(
        sweep, ExecutionConfig(workers=workers), is_finished, rewrite, say=console.print
    )
    console.print(f"wrote {out}, {out.with_suffix('.json')} and the plots in {images}")
    return markdown


__all__ = [
    "PAPER_EXPERIMENTS",
    "PaperExperimentsConfig",
    "RunSpec",
    "plan_runs",
    "run_order",
    "run_paper_experiments",
]
