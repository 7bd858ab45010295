"""``dreamwalker demo``: from nothing to a results table, pictures and a planning report in a
few minutes.

Builds a tiny benchmark (full-size ``cpu`` houses, but only a handful: the ``test`` preset's
counts), runs Dreamwalker (MCTS in imagination, the shipped ``cpu`` checkpoints, the ``cpu``
preset's search and rules) beside greedy selection tuned as hard as it (``tuned-greedy``) and
as shipped, the oracle and the perfect-distance, forward and random agents on the
first val_unseen episodes, prints the table, and writes (``visualization``) a top-down map of
the first episode with every agent's path, the panorama at its start, and the
interpretability report (``dreamwalker report``) of Dreamwalker on that episode, with its first
search tree as ``search_tree.svg``.
"""

from __future__ import annotations

import shutil
import time
from dataclasses import replace
from pathlib import Path

from rich.console import Console

from ..config import preset as get_preset
from ..data.generate import house_jobs, write_benchmark
from ..data.io import read_episodes
from ..evaluation.run_identity import EpisodeSelection
from ..evaluation.session import EvalRequest, evaluate
from ..evaluation.tables import results_table_markdown
from ..execution import ExecutionConfig
from ..paths import ensure_output_dir
from ..visualization.demo_pictures import write_episode_pictures
from ..visualization.episode_report import report_trees, write_episode_report
from .progress import progress_bar

DEMO_AGENTS = (
    "dreamwalker",
    "tuned-greedy",
    "greedy",
    "oracle",
    "perfect-distance",
    "forward",
    "random",
)


def run_demo(*, out: Path, num_episodes: int, workers: int) -> str:
    """Run the demo into ``out`` (checked writable first) on ``num_episodes`` episodes with
    ``workers`` processes; print and return the results table (markdown)."""
    console = Console()
    started = time.perf_counter()
    folder = ensure_output_dir(out)
    config = get_preset("cpu")
    world = config.world
    benchmark = replace(get_preset("test").benchmark, val_unseen_houses=2)
    data = folder / "benchmark"
    with progress_bar("building houses", len(house_jobs(benchmark))) as advance:
        write_benchmark(data, benchmark, world, workers=workers, on_house=advance)
    episodes = list(read_episodes(data / "val_unseen" / "val_unseen.json.gz").episodes)
    episodes = episodes[:num_episodes]
    rows = {}
    for agent in DEMO_AGENTS:
        console.print(f"[bold]{agent}[/]")
        request = EvalRequest(
            data=data,
            split="val_unseen",
            agent=agent,
            out=folder / "runs" / agent,
            config=config,
            selection=EpisodeSelection(count=num_episodes),
            resume=False,
        )
        summary = evaluate(request, ExecutionConfig(workers=workers))
        rows[agent] = summary.metrics
    table = results_table_markdown(rows)
    (folder / "results.md").write_text(table)
    runs = {agent: folder / "runs" / agent for agent in DEMO_AGENTS}
    write_episode_pictures(folder, episodes[0], world, runs)
    console.print("[bold]report[/] of Dreamwalker's planning on the first episode")
    report = write_episode_report(
        folder / "runs" / "dreamwalker", str(episodes[0].episode_id), folder / "report.html"
    )
    _first_tree(report, folder / "search_tree.svg")
    console.print(table, highlight=False)
    console.print(
        f"wrote {folder}/results.md, episode_map.png, panorama.png, search_tree.svg and "
        f"{report.name} "
        f"in {time.perf_counter() - started:.0f} s"
    )
    return table


def _first_tree(report: Path, target: Path) -> None:
    """Copy the report's first search tree to ``target``."""
    trees = report_trees(report)
    if trees:
        shutil.copyfile(trees[0], target)
