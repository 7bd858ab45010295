"""Rich progress bars shared by the commands, and ``RichProgress``, the ``RunProgress`` of the
training commands that shows them."""

from __future__ import annotations

from contextlib import contextmanager

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn


@contextmanager
def progress_bar(description: str, total: int):
    """Yield ``advance(done, total)``, a callback that moves a bar labelled ``description``."""
    columns = (
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
    )
    with Progress(*columns, transient=False) as progress:
        task = progress.add_task(description, total=total)

        def advance(done: int, total_now: int) -> None:
            progress.update(task, completed=done, total=total_now)

        yield advance


@contextmanager
def training_bar(description: str, steps_per_epoch: int, epochs: int, loss_format: str):
    """Yield ``on_step(epoch, step, loss)`` for ``training.loop.train``: a bar over all steps
    labelled ``description``, showing the last loss with ``loss_format`` (e.g. ``"{:.4f}"``)."""
    columns = (
        TextColumn(f"[bold]{description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("loss {task.fields[loss]}"),
        TimeRemainingColumn(),
    )
    with Progress(*columns) as progress:
        task = progress.add_task(description, total=steps_per_epoch * epochs, loss="-")

        def on_step(epoch: int, step: int, loss: float) -> None:
            progress.update(
                task, completed=epoch * steps_per_epoch + step + 1, loss=loss_format.format(loss)
            )

        yield on_step


class RichProgress:
    """A ``training.run_options.RunProgress`` on the terminal: ``progress_bar`` over houses,
    ``training_bar`` over steps, notes printed on ``console``."""

    def __init__(self, console: Console):
        self.console = console

    def houses(self, label: str, total: int):
        return progress_bar(label, total)

    def steps(self, label: str, steps_per_epoch: int, epochs: int, loss_format: str):
        return training_bar(label, steps_per_epoch, epochs, loss_format)

    def note(self, text: str) -> None:
        self.console.print(text)
