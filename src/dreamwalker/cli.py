"""The ``dreamwalker`` command: demo, world, episodes, data check, eval, verify, compare, probe,
report, train, experiments, bench, docs.

The commands that generate, train or evaluate take ``--preset`` (paper, cpu, test); those that
read a results folder use the setting it recorded. Errors a user can fix are printed as one
line (``error: ...``) with exit code 2, never as a traceback.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape

from .errors import DreamwalkerError
from .evaluation.agent_registry import agents_help

app = typer.Typer(add_completion=False, no_args_is_help=True, help=__doc__)
data_app = typer.Typer(no_args_is_help=True, help="Inspect and validate episode files.")
app.add_typer(data_app, name="data")
experiments_app = typer.Typer(no_args_is_help=True, help="Regenerate results tables.")
app.add_typer(experiments_app, name="experiments")
train_app = typer.Typer(no_args_is_help=True, help="Train the learned parts from scratch.")
app.add_typer(train_app, name="train")
console = Console()

PRESET_HELP = "Config preset: paper, cpu or test."


def friendly_errors(command):
    """Turn user-facing errors into one red line and exit code 2."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except (DreamwalkerError, ValueError, FileNotFoundError, PermissionError) as error:
            # Escaped: a message's own brackets ("dreamwalker[ray]", paths) are not markup.
            console.print(
                f"[bold red]error:[/] {escape(str(error))}", highlight=False, soft_wrap=True
            )
            raise typer.Exit(2) from None

    return wrapper


@app.command()
@friendly_errors
def world(
    seed: int = typer.Option(0, help="Seed of the procedural house."),
    glb: Path | None = typer.Option(None, help="Load this .glb/.gltf scene instead of a house."),
    up_axis: str = typer.Option("y", help="Up axis of --glb: y or z."),
    out: Path = typer.Option(Path("out/world"), help="Folder for the pictures."),
    export_glb: bool = typer.Option(False, help="Also write the scene as scene.glb."),
    preset: str = typer.Option("cpu", help=PRESET_HELP),
):
    """Build a house (or load a mesh) and write its top-down map and a panorama."""
    from .commands.world import run_world

    run_world(seed=seed, glb=glb, up_axis=up_axis, out=out, export=export_glb, preset=preset)


@app.command()
@friendly_errors
def episodes(
    out: Path = typer.Argument(..., help="Folder to write the benchmark into."),
    preset: str = typer.Option("cpu", help=PRESET_HELP),
    seed: int = typer.Option(0, help="Benchmark seed."),
    workers: int = typer.Option(
        2, help="Worker processes, one house each at a time (with --backend ray: Ray workers)."
    ),
    backend: str = typer.Option(
        "local", help="Where houses are generated: local (processes here) or ray (Ray workers)."
    ),
    address: str | None = typer.Option(
        None, help="Ray cluster address, e.g. HEAD:6379 (default: a local Ray instance)."
    ),
    record_canonical: bool = typer.Option(
        False,
        "--record-canonical",
        help="Maintainers: make what was written the preset's canonical benchmark (writes "
        "its digests into src/dreamwalker/data/benchmark_digests.json).",
    ),
):
    """Generate a benchmark (train, val_seen, val_unseen, test) in R2R-CE's file layout, and
    check its digest against the committed canonical one."""
    from .commands.episodes import run_episodes

    run_episodes(
        out=out, preset=preset, seed=seed, workers=workers, backend=backend, address=address
    )
    if record_canonical:
        from .data.digest import record_canonical as record

        console.print(f"recorded the canonical {preset} digests in {record(out, preset)}")


@data_app.command("check")
@friendly_errors
def data_check(
    path: Path = typer.Argument(..., help="An R2R-CE {split}.json.gz or {split}_gt.json.gz."),
    max_errors: int = typer.Option(20, help="Show at most this many errors."),
    preset: str = typer.Option("cpu", help=PRESET_HELP + " Its shipped F_d reads the words."),
    distance: str | None = typer.Option(
        None,
        help="The F_d checkpoint whose vocabulary the words are counted against: a path or a "
        "shipped name such as distance_cpu_imagined (default: the preset's shipped one).",
    ),
):
    """Validate an episode or ground-truth file and print its statistics or first errors, and
    how many of its instruction words the F_d that would read them does not know."""
    from .commands.data_check import run_data_check
    from .data.check import format_report

    report = run_data_check(path, max_errors, preset, distance)
    console.print(format_report(report), highlight=False, soft_wrap=True)
    if report.errors:
        raise typer.Exit(1)


@app.command("eval")
@friendly_errors
def evaluate(
    data: Path = typer.Option(..., help="Benchmark folder (with {split}/{split}.json.gz)."),
    split: str = typer.Option("val_unseen", help="Split to evaluate."),
    agent: str = typer.Option("oracle", help="Agent: " + agents_help() + "."),
    out: Path | None = typer.Option(None, help="Results folder (default runs/AGENT_SPLIT)."),
    workers: int = typer.Option(2, help="Worker processes (with --backend ray: Ray workers)."),
    backend: str = typer.Option(
        "local", help="Where episodes run: local (processes here) or ray (Ray workers)."
    ),
    address: str | None = typer.Option(
        None, help="Ray cluster address, e.g. HEAD:6379 (default: a local Ray instance)."
    ),
    resume: bool = typer.Option(True, help="Skip episodes already in the results folder."),
    max_episodes: int | None = typer.Option(
        None, help="Evaluate only the first N episodes (N >= 1)."
    ),
    seed: int | None = typer.Option(None, help="Agent seed (default: the config's, 0)."),
    scene_dir: Path | None = typer.Option(None, help="Folder that mesh scene ids are under."),
    preset: str = typer.Option("cpu", help=PRESET_HELP),
    waypoints: Path | None = typer.Option(
        None, help="Waypoint predictor checkpoint (default: the shipped one of the preset)."
    ),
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
    set_fields: list[str] = typer.Option(
        [],
        "--set",
        help="Override any field of the preset's config, e.g. --set agent.search.gamma=0.95 "
        "(repeatable; applied after the flags above).",
    ),
):
    """Run an agent over a split; write per-episode JSON lines and a summary table. The agent's
    whole setting is the preset's config (``agent``), with the flags' fields overridden; the
    results folder records the resolved config and the run's identity, and a folder of another
    run is refused before any episode runs."""
    from .commands.evaluate import run_eval
    from .evaluation.run_identity import EpisodeSelection
    from .evaluation.session import EvalRequest, eval_config
    from .execution import ExecutionConfig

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


@train_app.command("waypoints")
@friendly_errors
def train_waypoints(
    preset: str = typer.Option("cpu", help=PRESET_HELP),
    run_dir: Path | None = typer.Option(
        None,
        help="Folder for rendered data and training state (default runs/train_waypoints_PRESET); a rerun resumes.",
    ),
    weights: Path | None = typer.Option(
        None, help="Checkpoint to write (default RUN_DIR/waypoints_PRESET.safetensors)."
    ),
    workers: int = typer.Option(2, help="Worker processes for rendering."),
):
    """Train the waypoint predictor (panorama -> 120 x 12 heatmap) and write its checkpoint."""
    from .commands.command_line import recorded_command
    from .commands.train import run_train_waypoints
    from .training.run_options import HouseJobs, RunOptions

    options = RunOptions(run_dir, weights, HouseJobs(workers), recorded_command(sys.argv))
    run_train_waypoints(preset, options)


@train_app.command("distance")
@friendly_errors
def train_distance(
    preset: str = typer.Option("cpu", help=PRESET_HELP),
    data: Path | None = typer.Option(
        None,
        help="Benchmark folder (from `dreamwalker episodes`); default: generate the preset's into RUN_DIR/benchmark.",
    ),
    run_dir: Path | None = typer.Option(
        None,
        help="Folder for grown graphs and training state (default runs/train_distance_PRESET); a rerun resumes.",
    ),
    weights: Path | None = typer.Option(
        None, help="Checkpoint to write (default RUN_DIR/distance_PRESET.safetensors)."
    ),
    waypoints: Path | None = typer.Option(
        None, help="Waypoint predictor checkpoint (default: the shipped one of the preset)."
    ),
    workers: int = typer.Option(
        2, help="Worker processes for growing graphs (with --backend ray: Ray workers)."
    ),
    backend: str = typer.Option(
        "local",
        help="Where graphs are grown and episodes walked: local (processes here) or ray (Ray "
        "workers).",
    ),
    address: str | None = typer.Option(
        None, help="Ray cluster address, e.g. HEAD:6379 (default: a local Ray instance)."
    ),
    learning_rate: float | None = typer.Option(
        None, help="Override the preset's AdamW learning rate (e.g. the paper's 2.5e-5)."
    ),
    epochs: int | None = typer.Option(None, help="Override the preset's number of epochs."),
    init: Path | None = typer.Option(
        None, help="Go on training this F_d checkpoint (the second phase) instead of a new one."
    ),
    imagined_fraction: float | None = typer.Option(
        None, help="Share of visits observed through the scene synthesizer (second phase)."
    ),
    synthesizer: Path | None = typer.Option(
        None, help="Scene synthesizer for imagined visits (default: the shipped one)."
    ),
    set_fields: list[str] = typer.Option(
        [],
        "--set",
        help="Override a config field, e.g. distance.model.output=regression or "
        "distance.dagger.rounds=0.",
    ),
):
    """Train the distance function F_d (instruction + environment graph -> metres to the goal)."""
    from .commands.command_line import recorded_command
    from .commands.train_distance import distance_flags, run_train_distance
    from .training.distance_pipeline import DistanceInputs
    from .training.run_options import HouseJobs, RunOptions

    jobs = HouseJobs(workers, backend, address)
    options = RunOptions(run_dir, weights, jobs, recorded_command(sys.argv))
    inputs = DistanceInputs(data, waypoints, init, synthesizer)
    flags = distance_flags(learning_rate, epochs, imagined_fraction)
    run_train_distance(preset, options, inputs, [*set_fields, *flags])


@train_app.command("synthesizer")
@friendly_errors
def train_synthesizer(
    preset: str = typer.Option("cpu", help=PRESET_HELP),
    run_dir: Path | None = typer.Option(
        None,
        help="Folder for rendered data and training state (default runs/train_synthesizer_PRESET); a rerun resumes.",
    ),
    weights: Path | None = typer.Option(
        None, help="Checkpoint to write (default RUN_DIR/synthesizer_PRESET.safetensors)."
    ),
    workers: int = typer.Option(2, help="Worker processes for rendering."),
    epochs: int | None = typer.Option(None, help="Override the preset's number of epochs."),
    threads: int | None = typer.Option(
        None, help="Torch threads for training (default: torch's own choice)."
    ),
    set_fields: list[str] = typer.Option(
        [],
        "--set",
        help="Override a config field, e.g. a half-width variant: "
        "synthesizer.model.image_channels=8,16,32,48 (with its own --run-dir).",
    ),
):
    """Train the scene synthesizer (panorama at one pose -> imagined panorama at a neighbour)."""
    from .commands.command_line import recorded_command
    from .commands.train_synthesizer import run_train_synthesizer
    from .training.run_options import HouseJobs, RunOptions

    command = recorded_command(sys.argv)
    options = RunOptions(run_dir, weights, HouseJobs(workers), command, threads)
    flags = [] if epochs is None else [f"synthesizer.optim.epochs={epochs}"]
    run_train_synthesizer(preset, options, [*set_fields, *flags])


@train_app.command("segmenter")
@friendly_errors
def train_segmenter(
    preset: str = typer.Option("cpu", help=PRESET_HELP),
    run_dir: Path | None = typer.Option(
        None,
        help="Folder for rendered data and training state (default runs/train_segmenter_PRESET); a rerun resumes.",
    ),
    weights: Path | None = typer.Option(
        None, help="Checkpoint to write (default RUN_DIR/segmenter_PRESET.safetensors)."
    ),
    workers: int = typer.Option(2, help="Worker processes for rendering."),
    threads: int | None = typer.Option(
        None, help="Torch threads for training (default: torch's own choice)."
    ),
):
    """Train the semantic segmenter (RGB-D view -> per-pixel class) and write its checkpoint."""
    from .commands.command_line import recorded_command
    from .commands.train_segmenter import run_train_segmenter
    from .training.run_options import HouseJobs, RunOptions

    command = recorded_command(sys.argv)
    options = RunOptions(run_dir, weights, HouseJobs(workers), command, threads)
    run_train_segmenter(preset, options)


@experiments_app.command("segmenter")
@friendly_errors
def experiments_segmenter(
    preset: str = typer.Option("cpu", help=PRESET_HELP),
    weights: Path | None = typer.Option(None, help="Checkpoint (default: the shipped one)."),
    out: Path = typer.Option(Path("docs/results/segmenter.md"), help="Markdown to write."),
):
    """Per-class IoU of the segmenter against the row-and-depth baseline on unseen houses,
    from its checkpoint card."""
    from .commands.train_segmenter import run_segmenter_report

    console.print(f"wrote {run_segmenter_report(preset=preset, weights=weights, out=out)}")


@experiments_app.command("waypoints")
@friendly_errors
def experiments_waypoints(
    preset: str = typer.Option("cpu", help=PRESET_HELP),
    weights: Path | None = typer.Option(None, help="Checkpoint (default: the shipped one)."),
    out: Path = typer.Option(Path("docs/results/waypoints.md"), help="Markdown to write."),
    images: Path = typer.Option(Path("docs/images"), help="Folder for the pictures."),
    workers: int = typer.Option(2, help="Worker processes for rendering."),
):
    """Score the waypoint predictor against the depth baseline on unseen houses; draw it."""
    from .commands.waypoint_report import run_waypoint_report

    run_waypoint_report(preset=preset, weights=weights, out=out, images=images, workers=workers)


@experiments_app.command("distance")
@friendly_errors
def experiments_distance(
    data: Path = typer.Option(..., help="Benchmark folder."),
    preset: str = typer.Option("cpu", help=PRESET_HELP),
    distance: Path | None = typer.Option(None, help="F_d checkpoint (default: the shipped one)."),
    out: Path = typer.Option(Path("docs/results/distance.md"), help="Markdown to write."),
    images: Path = typer.Option(Path("docs/images"), help="Folder for the plot."),
    runs: Path = typer.Option(Path("runs/baselines"), help="Folder for the per-run results."),
    workers: int = typer.Option(2, help="Worker processes."),
):
    """F_d's error on val_unseen, and greedy selection (with own and swapped instructions)
    beside random, forward and perfect-distance on val_seen and val_unseen (resumable)."""
    from .commands.distance_report import run_distance_report

    run_distance_report(
        data=data,
        preset=preset,
        distance=distance,
        out=out,
        images=images,
        runs=runs,
        workers=workers,
    )
    console.print(f"wrote {out}")


@experiments_app.command("imagination")
@friendly_errors
def experiments_imagination(
    data: Path = typer.Option(..., help="Benchmark folder (from `dreamwalker episodes`)."),
    preset: str = typer.Option("cpu", help=PRESET_HELP),
    split: str = typer.Option("val_unseen", help="Split whose paths are imagined along."),
    synthesizer: Path | None = typer.Option(
        None, help="Synthesizer checkpoint (default: the shipped one of the preset)."
    ),
    out: Path = typer.Option(Path("docs/results/imagination.md"), help="Markdown to write."),
    images: Path = typer.Option(Path("docs/images"), help="Folder for the pictures."),
    max_steps: int = typer.Option(6, help="Imagined steps along each path."),
    max_paths: int | None = typer.Option(None, help="Use only the first N paths."),
):
    """Fidelity of imagined panoramas against the prediction step (the paper's Fig. 5)."""
    from .commands.imagination_report import run_imagination_report

    run_imagination_report(
        data=data,
        preset=preset,
        split=split,
        synthesizer=synthesizer,
        out=out,
        images=images,
        max_steps=max_steps,
        max_paths=max_paths,
    )


@experiments_app.command("distance-imagined")
@friendly_errors
def experiments_distance_imagined(
    data: Path = typer.Option(..., help="Benchmark folder (from `dreamwalker episodes`)."),
    after: Path = typer.Option(..., help="F_d after the second phase (train distance --init)."),
    preset: str = typer.Option("cpu", help=PRESET_HELP),
    before: Path | None = typer.Option(None, help="F_d before it (default: the shipped one)."),
    synthesizer: Path | None = typer.Option(
        None, help="Scene synthesizer (default: the shipped one of the preset)."
    ),
    fraction: float = typer.Option(0.5, help="Share of visits imagined in the imagined graphs."),
    out: Path = typer.Option(Path("docs/results/distance_imagined.md"), help="Markdown to write."),
    runs: Path = typer.Option(Path("runs"), help="Folder for the grown graphs (cached)."),
    workers: int = typer.Option(2, help="Worker processes for growing graphs."),
):
    """F_d's error on real and imagined observations, before and after its second phase."""
    from .commands.distance_imagined_report import run_distance_imagined_report

    run_distance_imagined_report(
        data=data,
        preset=preset,
        before=before,
        after=after,
        synthesizer=synthesizer,
        fraction=fraction,
        out=out,
        runs=runs,
        workers=workers,
    )


@experiments_app.command("baselines")
@friendly_errors
def experiments_baselines(
    data: Path = typer.Option(..., help="Benchmark folder."),
    out: Path = typer.Option(Path("docs/results/baselines.md"), help="Markdown to write."),
    runs: Path = typer.Option(Path("runs/baselines"), help="Folder for the per-run results."),
    workers: int = typer.Option(2, help="Worker processes."),
    preset: str = typer.Option("cpu", help=PRESET_HELP),
):
    """Random, forward and oracle on val_seen, val_unseen and test (resumable)."""
    from .commands.experiments import run_baselines

    run_baselines(data=data, out=out, runs=runs, workers=workers, preset=preset)
    console.print(f"wrote {out}")


def benchmark_folder(data: Path | None, preset: str, workers: int) -> Path:
    """``data``, or runs/bench_PRESET; the preset's benchmark is generated there first when the
    folder has none."""
    data = data or Path("runs") / f"bench_{preset}"
    if not (data / "benchmark.json").is_file():
        from .commands.episodes import run_episodes

        console.print(f"no benchmark in {data}: generating the {preset} benchmark there first")
        run_episodes(out=data, preset=preset, seed=0, workers=workers)
    return data


@experiments_app.command("paper")
@friendly_errors
def experiments_paper(
    preset: str = typer.Option("cpu", help=PRESET_HELP),
    data: Path | None = typer.Option(
        None,
        help="Benchmark folder (default runs/bench_PRESET; generated there first if missing).",
    ),
    runs: Path | None = typer.Option(
        None, help="Folder for the per-run results (default runs/paper_PRESET)."
    ),
    out: Path = typer.Option(Path("docs/results/paper.md"), help="Markdown to write."),
    images: Path = typer.Option(Path("docs/images"), help="Folder for the plots."),
    workers: int = typer.Option(2, help="Worker processes."),
    only: list[str] | None = typer.Option(
        None, help="Run only these tables (table1-4, fig3, stop, rollout, patience); repeatable."
    ),
    write_only: bool = typer.Option(
        False, help="Run nothing: write the page from the runs already finished."
    ),
):
    """The paper's Tables 1-4 and Fig. 3 on the benchmark (resumable; rewrites the page after
    every run)."""
    from .commands.paper_experiments import run_paper_experiments

    run_paper_experiments(
        data=benchmark_folder(data, preset, workers),
        preset=preset,
        runs=runs or Path("runs") / f"paper_{preset}",
        out=out,
        images=images,
        workers=workers,
        only=only,
        write_only=write_only,
    )


@experiments_app.command("semantics")
@friendly_errors
def experiments_semantics(
    preset: str = typer.Option("cpu", help=PRESET_HELP),
    data: Path | None = typer.Option(
        None,
        help="Benchmark folder (default runs/bench_PRESET; generated there first if missing).",
    ),
    runs: Path | None = typer.Option(
        None, help="Folder for the per-run results (default runs/semantics_PRESET)."
    ),
    out: Path = typer.Option(Path("docs/results/semantics.md"), help="Markdown to write."),
    workers: int = typer.Option(2, help="Worker processes."),
    agents: list[str] | None = typer.Option(
        None, help="greedy and/or dreamwalker (default both); repeatable."
    ),
    set_fields: list[str] = typer.Option(
        [], "--set", help="Override a config field of every run, e.g. agent.search.iterations=10."
    ),
):
    """Greedy and Dreamwalker with predicted and with ground-truth semantics on the ablation
    subset of val_unseen, and what ground truth was worth (resumable; rewrites the page after
    every run)."""
    from .commands.semantics_experiment import AGENTS, run_semantics_experiment

    run_semantics_experiment(
        data=benchmark_folder(data, preset, workers),
        preset=preset,
        runs=runs or Path("runs") / f"semantics_{preset}",
        out=out,
        workers=workers,
        agents=agents or AGENTS,
        assignments=set_fields,
    )


@experiments_app.command("planning")
@friendly_errors
def experiments_planning(
    preset: str = typer.Option("cpu", help=PRESET_HELP),
    data: Path | None = typer.Option(
        None,
        help="Benchmark folder (default runs/bench_PRESET; generated there first if missing).",
    ),
    distance_run: Path = typer.Option(
        ..., help="A `dreamwalker train distance` run folder with round_K.safetensors."
    ),
    regression: Path = typer.Option(
        ..., help="A regression F_d checkpoint trained on reference graphs (the paper's)."
    ),
    rounds: int = typer.Option(2, help="DAgger rounds of the distance run."),
    runs: Path | None = typer.Option(
        None, help="Folder for the per-run results (default runs/planning_PRESET)."
    ),
    out: Path = typer.Option(Path("docs/results/planning.md"), help="Markdown to write."),
    workers: int = typer.Option(2, help="Worker processes."),
    only: list[str] | None = typer.Option(
        None, help="Run only these rows (keys such as dw_paper); repeatable."
    ),
    lever: list[str] | None = typer.Option(
        None,
        help="An F_d lever after the preset's agent, LABEL=CHECKPOINT (a Dreamwalker and a "
        "greedy row with that F_d); repeatable, in order.",
    ),
):
    """The ablation of planning's levers on the ablation subset of val_unseen: the paper's
    agent, then the search fix, the final stop, the calibrated stop and each DAgger round, each
    paired with the row before; greedy and horizon 0 beside (resumable)."""
    from .commands.planning_experiment import DistanceLever, run_planning_experiment

    run_planning_experiment(
        data=benchmark_folder(data, preset, workers),
        preset=preset,
        runs=runs or Path("runs") / f"planning_{preset}",
        out=out,
        distance_run=distance_run,
        regression=regression,
        rounds=rounds,
        workers=workers,
        only=only or (),
        levers=[DistanceLever.parse(text) for text in lever or ()],
    )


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
    from .commands.report import run_report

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
    from .commands.compare import run_compare

    _, line = run_compare(run_a=run_a, run_b=run_b, metric=metric, claim=claim, out=out)
    console.print(line, highlight=False, soft_wrap=True)
    console.print(f"wrote {out}")


@app.command()
@friendly_errors
def verify(
    run: Path = typer.Argument(..., help="Results folder of `dreamwalker eval`."),
    episodes: int | None = typer.Option(
        None, help="Recompute only the first N episodes (N >= 1; default: all)."
    ),
    workers: int = typer.Option(2, help="Worker processes."),
):
    """Golden actions: rerun a finished run (or its first N episodes) and say whether every
    episode took the same actions as recorded (exit code 1 when any moved)."""
    from .evaluation.golden import verify_run
    from .execution import ExecutionConfig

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
    from .commands.probe import run_probe

    _, lines = run_probe(run, out)
    for line in lines:
        console.print(line, highlight=False, soft_wrap=True)


@app.command()
@friendly_errors
def demo(
    out: Path = typer.Option(Path("out/demo"), help="Folder for the benchmark, runs, pictures."),
    episodes: int = typer.Option(10, help="Episodes per agent."),
    workers: int = typer.Option(2, help="Worker processes."),
):
    """From nothing: build a tiny benchmark, run Dreamwalker, greedy, oracle, perfect-distance,
    forward and random agents, write a results table, pictures and a planning report."""
    from .commands.demo import run_demo

    run_demo(out=out, num_episodes=episodes, workers=workers)


@app.command()
@friendly_errors
def bench(
    quick: bool = typer.Option(False, help="Fewer repetitions (for a smoke run)."),
    out: Path | None = typer.Option(None, help="Write the results as markdown here."),
    only: str | None = typer.Option(None, help="Run only benchmarks whose name has this."),
):
    """Run the speed and memory benchmarks in benchmarks/."""
    from .commands.bench import run_bench

    run_bench(quick=quick, out=out, only=only)


@app.command()
@friendly_errors
def docs(
    out: Path = typer.Option(Path("docs"), help="Docs folder."),
    data: Path | None = typer.Option(None, help="A benchmark folder to write statistics of."),
    real: Path | None = typer.Option(None, help="A real R2R-CE split to compare with."),
    preset: str = typer.Option("cpu", help=PRESET_HELP + " Its shipped F_d reads the words."),
    distance: str | None = typer.Option(
        None,
        help="The F_d checkpoint whose vocabulary unknown words are counted against: a path or "
        "a shipped name (default: the preset's shipped one).",
    ),
):
    """Regenerate the generated tables in docs/ (world tables, benchmark statistics)."""
    from .commands.docs import run_docs

    for path in run_docs(out=out, data=data, real=real, preset=preset, distance=distance):
        console.print(f"wrote {path}")


def main() -> None:  # pragma: no cover - console entry point
    app(prog_name="dreamwalker")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
