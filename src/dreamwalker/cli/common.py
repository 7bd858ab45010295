"""The ``dreamwalker`` command: demo, world, episodes, data check, eval, verify, compare, probe,
report, train, experiments, bench, docs.

The commands that generate, train or evaluate take ``--preset`` (paper, cpu, test); those that
read a results folder use the setting it recorded. Errors a user can fix are printed as one
line (``error: ...``) with exit code 2, never as a traceback.
"""

from __future__ import annotations

import functools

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
