"""Houses, benchmarks and their files: ``world``, ``episodes``, ``data check``, ``demo``,
``bench`` and ``docs``."""

from __future__ import annotations

from pathlib import Path

import typer

from .common import (
    PRESET_HELP,
    Address,
    Preset,
    Workers,
    app,
    backend_option,
    console,
    data_app,
    friendly_errors,
    set_option,
)


@app.command()
@friendly_errors
def world(
    seed: int = typer.Option(0, help="Seed of the procedural house."),
    glb: Path | None = typer.Option(None, help="Load this .glb/.gltf scene instead of a house."),
    up_axis: str = typer.Option("y", help="Up axis of --glb: y or z."),
    out: Path = typer.Option(Path("out/world"), help="Folder for the pictures."),
    export_glb: bool = typer.Option(False, help="Also write the scene as scene.glb."),
    preset: Preset = "cpu",
):
    """Build a house (or load a mesh) and write its top-down map and a panorama."""
    from ..commands.world import run_world

    run_world(seed=seed, glb=glb, up_axis=up_axis, out=out, export=export_glb, preset=preset)


@app.command()
@friendly_errors
def episodes(
    out: Path = typer.Argument(..., help="Folder to write the benchmark into."),
    preset: Preset = "cpu",
    seed: int = typer.Option(0, help="Benchmark seed."),
    workers: int = typer.Option(
        2, help="Worker processes, one house each at a time (with --backend ray: Ray workers)."
    ),
    backend: str = backend_option("houses are generated"),
    address: Address = None,
    record_canonical: bool = typer.Option(
        False,
        "--record-canonical",
        help="Maintainers: make what was written the preset's canonical benchmark (writes "
        "its digests into src/dreamwalker/data/benchmark_digests.json).",
    ),
    overrides: list[str] = set_option(
        "Benchmark settings, e.g. benchmark.train_houses=1000 (ten times the training houses; "
        "the held-out houses stay the same). Repeatable."
    ),
):
    """Generate a benchmark (train, val_seen, val_unseen, test) in R2R-CE's file layout, and
    check its digest against the committed canonical one."""
    from ..commands.episodes import run_episodes

    if record_canonical and overrides:
        raise typer.BadParameter(
            "--record-canonical takes no --set: a canonical benchmark is a preset's own"
        )
    run_episodes(
        out=out,
        preset=preset,
        seed=seed,
        workers=workers,
        backend=backend,
        address=address,
        overrides=overrides,
    )
    if record_canonical:
        from ..data.digest import record_canonical as record

        console.print(f"recorded the canonical {preset} digests in {record(out, preset)}")


@data_app.command("check")
@friendly_errors
def data_check(
    path: Path = typer.Argument(..., help="An R2R-CE {split}.json.gz or {split}_gt.json.gz."),
    max_errors: int = typer.Option(20, help="Show at most this many errors."),
    preset: str = typer.Option(
        "cpu", help=PRESET_HELP + " The F_d its agent plans with reads the words."
    ),
    distance: str | None = typer.Option(
        None,
        help="The F_d checkpoint whose vocabulary the words are counted against: a path or a "
        "shipped name such as distance_cpu_imagined (default: the one the preset's agent plans with).",
    ),
    open_vocabulary: bool | None = typer.Option(
        None,
        "--open-vocabulary/--closed-vocabulary",
        help="Count the words GloVe knows as known, as an agent with "
        "--set agent.open_vocabulary=true reads them (default: as the preset's agent).",
    ),
):
    """Validate an episode or ground-truth file and print its statistics or first errors, and
    how many of its instruction words the F_d that would read them does not know."""
    from ..commands.data_check import run_data_check
    from ..data.check import format_report

    report = run_data_check(path, max_errors, preset, distance, open_vocabulary)
    console.print(format_report(report), highlight=False, soft_wrap=True)
    if report.errors:
        raise typer.Exit(1)


@app.command()
@friendly_errors
def demo(
    out: Path = typer.Option(Path("out/demo"), help="Folder for the benchmark, runs, pictures."),
    episodes: int = typer.Option(10, help="Episodes per agent."),
    workers: Workers = 2,
):
    """From nothing: build a tiny benchmark, run Dreamwalker, tuned-greedy, greedy (as
    shipped), oracle, perfect-distance, forward and random agents, write a results table,
    pictures and a planning report."""
    from ..commands.demo import run_demo

    run_demo(out=out, num_episodes=episodes, workers=workers)


@app.command()
@friendly_errors
def bench(
    quick: bool = typer.Option(False, help="Fewer repetitions (for a smoke run)."),
    out: Path | None = typer.Option(None, help="Write the results as markdown here."),
    only: str | None = typer.Option(None, help="Run only benchmarks whose name has this."),
):
    """Run the speed and memory benchmarks in benchmarks/."""
    from ..commands.bench import run_bench

    run_bench(quick=quick, out=out, only=only)


@app.command()
@friendly_errors
def docs(
    out: Path = typer.Option(Path("docs"), help="Docs folder."),
    data: Path | None = typer.Option(None, help="A benchmark folder to write statistics of."),
    real: Path | None = typer.Option(None, help="A real R2R-CE split to compare with."),
    preset: str = typer.Option(
        "cpu", help=PRESET_HELP + " The F_d its agent plans with reads the words."
    ),
    distance: str | None = typer.Option(
        None,
        help="The F_d checkpoint whose vocabulary unknown words are counted against: a path or "
        "a shipped name (default: the one the preset's agent plans with).",
    ),
):
    """Regenerate the generated tables in docs/ (world tables, benchmark statistics)."""
    from ..commands.docs import run_docs

    for path in run_docs(out=out, data=data, real=real, preset=preset, distance=distance):
        console.print(f"wrote {path}")
