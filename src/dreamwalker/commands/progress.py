"""A rich progress bar shared by the commands."""

from __future__ import annotations

from contextlib import contextmanager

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
