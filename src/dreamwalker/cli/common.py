"""The ``dreamwalker`` command: demo, world, episodes, data check, eval, verify, compare, probe,
report, train, experiments, bench, docs.

The commands that generate, train or evaluate take ``--preset`` (paper, cpu, test); those that
read a results folder use the setting it recorded. Errors a user can fix are printed as one
line (``error: ...``) with exit code 2, never as a traceback.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape

from ..errors import DreamwalkerError

app = typer.Typer(add_completion=False, no_args_is_help=True, help=__doc__)
data_app = typer.Typer(no_args_is_help=True, help="Inspect and validate episode files.")
app.add_typer(data_app, name="data")
experiments_app = typer.Typer(no_args_is_help=True, help="Regenerate results tables.")
app.add_typer(experiments_app, name="experiments")
train_app = typer.Typer(no_args_is_help=True, help="Train the learned parts from scratch.")
app.add_typer(train_app, name="train")
console = Console()

PRESET_HELP = "Config preset: paper, cpu or test."

# The options several commands share, declared once: ``Annotated`` aliases where the help is
# the same everywhere (``preset: Preset = "cpu"``), functions where it names the command's part.
Preset = Annotated[str, typer.Option(help=PRESET_HELP)]
Workers = Annotated[int, typer.Option(help="Worker processes.")]
RenderWorkers = Annotated[int, typer.Option(help="Worker processes for rendering.")]
Address = Annotated[
    str | None,
    typer.Option(help="Ray cluster address, e.g. HEAD:6379 (default: a local Ray instance)."),
]
Threads = Annotated[
    int | None, typer.Option(help="Torch threads for training (default: torch's own choice).")
]
Epochs = Annotated[int | None, typer.Option(help="Override the preset's number of epochs.")]
WaypointsCheckpoint = Annotated[
    Path | None,
    typer.Option(help="Waypoint predictor checkpoint (default: the shipped one of the preset)."),
]
ShippedCheckpoint = Annotated[
    Path | None, typer.Option(help="Checkpoint (default: the shipped one).")
]
Benchmark = Annotated[Path, typer.Option(help="Benchmark folder.")]
EpisodesBenchmark = Annotated[
    Path, typer.Option(help="Benchmark folder (from `dreamwalker episodes`).")
]
BenchmarkOrPreset = Annotated[
    Path | None,
    typer.Option(
        help="Benchmark folder (default runs/bench_PRESET; generated there first if missing)."
    ),
]
RunResults = Annotated[Path, typer.Option(help="Folder for the per-run results.")]
Markdown = Annotated[Path, typer.Option(help="Markdown to write.")]
Pictures = Annotated[Path, typer.Option(help="Folder for the pictures.")]


def backend_option(what: str) -> Any:
    """``--backend`` (default local): where ``what`` (``"episodes run"``) happens."""
    return typer.Option("local", help=f"Where {what}: local (processes here) or ray (Ray workers).")


def results_option(name: str) -> Any:
    """``--runs`` of an experiment page (default ``runs/NAME_PRESET``)."""
    return typer.Option(None, help=f"Folder for the per-run results (default runs/{name}_PRESET).")


def run_dir_option(part: str, kept: str = "rendered data") -> Any:
    """``--run-dir`` of ``dreamwalker train PART``: where ``kept`` and the training state go."""
    return typer.Option(
        None,
        help=f"Folder for {kept} and training state (default runs/train_{part}_PRESET); a "
        "rerun resumes.",
    )


def weights_option(part: str) -> Any:
    """``--weights`` of ``dreamwalker train PART``: the checkpoint it writes."""
    return typer.Option(
        None, help=f"Checkpoint to write (default RUN_DIR/{part}_PRESET.safetensors)."
    )


def set_option(text: str) -> Any:
    """``--set FIELD=VALUE`` (repeatable): config overrides."""
    return typer.Option([], "--set", help=text)


def friendly_errors(command):
    """Turn user-facing errors into one red line and exit code 2."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except (DreamwalkerError, ValueError, OSError) as error:  # OSError: a path it cannot use
            # Escaped: a message's own brackets ("dreamwalker[ray]", paths) are not markup.
            console.print(
                f"[bold red]error:[/] {escape(str(error))}", highlight=False, soft_wrap=True
            )
            raise typer.Exit(2) from None

    return wrapper
