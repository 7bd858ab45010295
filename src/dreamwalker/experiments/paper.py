"""``dreamwalker experiments paper``: the paper's Tables 1-4 and Fig. 3 on our benchmark.

One command runs every evaluation the tables need, one results folder per run under
``runs``, and rewrites ``docs/results/paper.md`` (with ``paper.json`` and two plots) after each
run, so a killed command resumes where it stopped (finished runs are skipped, a half-done run
goes on from its last episode) and the page shows what is done so far.

- Table 1: on val_seen, val_unseen and test (test scored with its held-back goals): random,
  forward, greedy selection as shipped (``greedy``), greedy selection with its stop rules tuned
  on val_unseen (``tuned-greedy``), Dreamwalker at horizon 0 (the preset's agent with no
  look-ahead, under its own stop rules) and Dreamwalker (the preset's agent): NE, TL, SR, OR,
  SPL, with Dreamwalker − tuned greedy (the headline pair), Dreamwalker − Dreamwalker at
  horizon 0 and Dreamwalker − greedy as shipped, in SR and in SPL. The paper reports one
  greedy row (its Greedy Selection, shown as such); it has no tuned greedy or horizon 0 there.
- Table 2: Dreamwalker, Perfect Imagination (an oracle), Copy Memory and Greedy Selection (as
  shipped); where the preset ships ``F_d`` after both of the paper's training phases
  (``distance_PRESET_imagined``, the second on imagined observations) and after the first
  alone (``distance_PRESET``), also Dreamwalker with the one its agent does not use.
- Tables 3 and 4: search iterations and planning horizons, with the planning time per decision
  (``agent_info.search_seconds / decisions``, each worker on one thread). Horizon 0 is
  Dreamwalker at horizon 0 (``agent.search.horizon=0``: no look-ahead, the same stop rules),
  the same run as Table 1's where the episodes are the same; the paper's horizon-0 numbers
  are its own Table 4 row.
- Fig. 3: SR as ``F_d``'s estimates are replaced by true distances with probability p
  (``planning.true_distance_mix``).
- Beyond the paper: the stop reward's radius (``SearchConfig.stop_radius_m``), with the share
  of episodes that ran out of actions; fast rollouts against rollouts that imagine every
  step; and Dreamwalker with the greedy agent's patience stop (stop at the best visited node
  after two decisions without progress), on the development splits.

Every table that claims a comparison gives ``SR − reference`` (Table 1: Dreamwalker − each
reference, in SR and SPL) on the same episodes with its 95 % house-bootstrap interval, and
the findings give each claim's verdict (``paper_comparisons``, ``paper_findings``,
``evaluation.paired``). The page ends with every
finished run's actions digest (``run_digests``).

Episodes follow docs/protocol.md, chosen in terms of the split so the choice holds as the
benchmark grows (``paper_plan.PAPER_EXPERIMENTS``): Table 1 runs on every episode of every split; the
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

from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

from ..evaluation.runner import load_results
from ..evaluation.session import split_episodes
from ..paths import ensure_output_dirs
from ..training.run_options import QuietProgress, RunProgress
from .paper_comparisons import judged, plan_comparisons
from .paper_plan import (
    PAPER_EXPERIMENTS,
    PaperExperimentsConfig,
    other_phase_distance,
    plan_runs,
    run_order,
    spec_config,
)
from .paper_plots import save_paper_plots
from .paper_tables import comparison_records, paper_markdown
from .run_digests import digests_section, run_digests
from .sweep_page import PageRun, PageSweep, write_page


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
    progress: RunProgress = QuietProgress(),
) -> str:
    """Run what is not done yet (all tables, or the ``only`` ones), rewriting the page
    (``out``, with ``paper.json`` beside it and the plots in ``images``) after every run;
    return the markdown. With ``write_only``, run nothing: write the page from the runs
    already finished (the others show as not run). ``progress`` notes each run started and
    what was written."""
    ensure_output_dirs(out.parent, images, runs)  # fail in one line before any work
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
    planned = [
        PageRun(spec.key, spec.agent, spec.split, spec.episodes, spec_config(preset, spec))
        for spec in run_order(plan)
    ]
    sweep = PageSweep(data, runs, planned, sizes)

    def rewrite() -> str:
        done = sweep.finished()
        episodes = {key: load_results(runs / key) for key in done}
        results = judged(comparisons, episodes)
        digests = run_digests({key: runs / key for key in done})
        markdown = paper_markdown(
            plan, done, comparisons, results, data=data, preset=preset, images=images, out=out
        )
        markdown += "\n" + digests_section(digests)
        stored = {
            "config": asdict(experiments),
            "runs": {
                key: {**metrics, "actions_digest": digests[key]} for key, metrics in done.items()
            },
            "comparisons": comparison_records(comparisons, results),
        }
        write_page(out, markdown, stored)
        save_paper_plots(plan, done, episodes, images)
        return markdown

    if write_only:
        markdown = rewrite()
        progress.note(f"wrote {out} from the finished runs (ran nothing)")
        return markdown
    markdown = sweep.run(rewrite, workers, say=progress.note)
    progress.note(f"wrote {out}, {out.with_suffix('.json')} and the plots in {images}")
    return markdown


__all__ = ["run_paper_experiments"]
