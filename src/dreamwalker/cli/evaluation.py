"""Running agents and reading results folders: ``eval``, ``verify``, ``compare``,
``divergence``, ``diagnose``, ``probe`` and ``report``."""

from __future__ import annotations

from pathlib import Path

import typer

from ..evaluation.agent_registry import agents_help
from .common import (
    Address,
    Preset,
    WaypointsCheckpoint,
    Workers,
    app,
    backend_option,
    console,
    friendly_errors,
    set_option,
)


@app.command("eval")
@friendly_errors
def evaluate(
    data: Path = typer.Option(..., help="Benchmark folder (with {split}/{split}.json.gz)."),
    split: str = typer.Option("val_unseen", help="Split to evaluate."),
    agent: str = typer.Option("oracle", help="Agent: " + agents_help() + "."),
    out: Path | None = typer.Option(None, help="Results folder (default runs/AGENT_SPLIT)."),
    workers: int = typer.Option(2, help="Worker processes (with --backend ray: Ray workers)."),
    backend: str = backend_option("episodes run"),
    address: Address = None,
    resume: bool = typer.Option(True, help="Skip episodes already in the results folder."),
    max_episodes: int | None = typer.Option(
        None, help="Evaluate only the first N episodes (N >= 1)."
    ),
    seed: int | None = typer.Option(None, help="Agent seed (default: the config's, 0)."),
    scene_dir: Path | None = typer.Option(None, help="Folder that mesh scene ids are under."),
    preset: Preset = "cpu",
    waypoints: WaypointsCheckpoint = None,
    distance: Path | None = typer.Option(
        None, help="Distance function checkpoint for greedy (default: the shipped one)."
    ),
    swap_instructions: bool = typer.Option(
        False, help="Language check: give every episode another path's instruction."
    ),
    synthesizer: Path | None = typer.Option(
        None,
        help="Scene synthesizer for dreamwalker: a checkpoint file, or a shipped one by name "
        "(synthesizer_cpu_half: half the widths, faster; default: the preset's own).",
    ),
    imagination: str | None = typer.Option(
        None, help="Dreamwalker's imagination: learned (default), copy_memory or perfect (oracle)."
    ),
    iterations: int | None = typer.Option(None, help="Dreamwalker: MCTS iterations per step."),
    horizon: int | None = typer.Option(None, help="Dreamwalker: most imagined steps."),
    rollout: str | None = typer.Option(
        None, help="Dreamwalker's rollouts: fast (default) or imagined (every step imagined)."
    ),
    stop_radius: float | None = typer.Option(
        None, help="Dreamwalker: F_d radius (m) within which stopping is rewarded (default 3)."
    ),
    true_distance_fraction: float | None = typer.Option(
        None, help="Dreamwalker, Fig. 3 probe: share of F_d replaced by true distances (oracle)."
    ),
    spread: bool = typer.Option(
        False, help="With --max-episodes: spread the episodes over the split, not the first N."
    ),
    patience: int | None = typer.Option(
        None, help="Dreamwalker: stop after N decisions without F_d progress (beyond the paper)."
    ),
    semantics: str | None = typer.Option(
        None,
        help="What non-privileged agents see as semantics: predicted (the shipped segmenter, "
        "the default) or ground-truth (the renderer's, privileged).",
    ),
    segmenter: Path | None = typer.Option(
        None, help="Segmenter checkpoint for predicted semantics (default: the shipped one)."
    ),
    set_fields: list[str] = set_option(
        "Override any field of the preset's config, e.g. --set agent.search.gamma=0.95 "
        "(repeatable; applied after the flags above)."
    ),
):
    """Run an agent over a split; write per-episode JSON lines and a summary table. The agent's
    whole setting is the preset's config (``agent``), with the flags' fields overridden; the
    results folder records the resolved config and the run's identity, and a folder of another
    run is refused before any episode runs."""
    from ..commands.evaluate import run_eval
    from ..evaluation.run_identity import EpisodeSelection
    from ..evaluation.session import EvalRequest, eval_config
    from ..execution import ExecutionConfig

    execution = ExecutionConfig(workers=workers, backend=backend, address=address)
    selection = EpisodeSelection(count=max_episodes, spread=spread)
    config = eval_config(
        preset,
        {
            "agent.seed": seed,
            "agent.checkpoints.waypoints": waypoints,
            "agent.checkpoints.distance": distance,
            "agent.checkpoints.synthesizer": synthesizer,
            "agent.checkpoints.segmenter": segmenter,
            "agent.semantics": semantics,
            "agent.imagination": imagination,
            "agent.search.iterations": iterations,
            "agent.search.horizon": horizon,
            "agent.search.rollout": rollout,
            "agent.search.stop_radius_m": stop_radius,
            "agent.true_distance_fraction": true_distance_fraction,
            "agent.patience": patience,
        },
        set_fields,
    )
    request = EvalRequest(
        data=data,
        split=split,
        agent=agent,
        out=out or Path("runs") / f"{agent}_{split}",
        config=config,
        selection=selection,
        swap_instructions=swap_instructions,
        scene_dir=scene_dir,
        resume=resume,
    )
    console.print(run_eval(request, execution), highlight=False)


@app.command()
@friendly_errors
def report(
    run: Path = typer.Argument(
        ..., help="Results folder of `dreamwalker eval --agent dreamwalker`."
    ),
    episode: str = typer.Argument(..., help="Episode id (from the run's episodes.jsonl)."),
    out: Path | None = typer.Option(
        None, help="HTML file to write (default RUN/report/episode_ID.html)."
    ),
):
    """An HTML page of how Dreamwalker planned one episode: map with its and the greedy agent's
    paths, every decision's search tree (V and Q), imagined vs real panoramas."""
    from ..commands.report import run_report

    run_report(run, episode, out)


@app.command()
@friendly_errors
def compare(
    run_a: Path = typer.Argument(..., help="Results folder of agent A."),
    run_b: Path = typer.Argument(..., help="Results folder of agent B (the same episodes)."),
    metric: str = typer.Option("sr", help="sr, spl, or or ne."),
    claim: str = typer.Option("greater", help="The claimed sign of A - B: greater or less."),
    out: Path = typer.Option(Path("compare.json"), help="JSON file to write."),
):
    """Paired difference A - B on the same episodes, its 95 % house-bootstrap interval and
    the claim's verdict (holds, fails, undecided)."""
    from ..commands.compare import run_compare

    _, line = run_compare(run_a=run_a, run_b=run_b, metric=metric, claim=claim, out=out)
    console.print(line, highlight=False, soft_wrap=True)
    console.print(f"wrote {out}")


@app.command()
@friendly_errors
def divergence(
    run_a: Path = typer.Argument(..., help="Results folder of agent A."),
    run_b: Path = typer.Argument(..., help="Results folder of agent B (the same episodes)."),
    out: Path = typer.Option(Path("divergence.md"), help="Page to write (and .json beside)."),
):
    """Where two waypoint agents part: in the episodes one solves and the other does not, the
    first decision at which their choices differ, with the true distance of each choice and
    the search's Q and N (scorer-side)."""
    from ..commands.divergence import run_divergence

    console.print(run_divergence(run_a=run_a, run_b=run_b, out=out), highlight=False)
    console.print(f"wrote {out}")


@app.command()
@friendly_errors
def diagnose(
    run: Path = typer.Argument(
        ..., help="Results folder of `dreamwalker eval` (a split with goals)."
    ),
    data: Path = typer.Option(..., help="The benchmark folder the run was evaluated on."),
    out: Path = typer.Option(Path("diagnosis.md"), help="Page to write (and .json beside)."),
):
    """Where the failed episodes end: classified against the house's rooms and the reference
    path (overshot, the goal's room, short on the path, another room of the goal's type,
    another type), with F_d's stop probability and the goal node's F_d rank at the stop
    (scorer-side)."""
    from ..commands.diagnose import run_diagnose

    console.print(run_diagnose(run=run, data=data, out=out), highlight=False)
    console.print(f"wrote {out}")


@app.command()
@friendly_errors
def verify(
    run: Path = typer.Argument(..., help="Results folder of `dreamwalker eval`."),
    episodes: int | None = typer.Option(
        None, help="Recompute only the first N episodes (N >= 1; default: all)."
    ),
    workers: Workers = 2,
):
    """Golden actions: rerun a finished run (or its first N episodes) and say whether every
    episode took the same actions as recorded (exit code 1 when any moved)."""
    from ..evaluation.golden import verify_run
    from ..execution import ExecutionConfig

    if episodes is not None and episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {episodes}")
    check = verify_run(run, episodes, ExecutionConfig(workers=workers))
    console.print(check.describe(), highlight=False, soft_wrap=True)
    if not check.matches:
        raise typer.Exit(1)


@app.command()
@friendly_errors
def probe(
    run: Path = typer.Argument(..., help="Results folder of a greedy or dreamwalker run."),
    out: Path | None = typer.Option(
        None, help="JSON file to write (default RUN/distance_probe.json)."
    ),
):
    """F_d where the run's agent planned: its error by true distance, 'within 3 m' as a
    detector (AUROC, balanced accuracy) and sibling ranking, from the run's own records."""
    from ..commands.probe import run_probe

    _, lines = run_probe(run, out)
    for line in lines:
        console.print(line, highlight=False, soft_wrap=True)
