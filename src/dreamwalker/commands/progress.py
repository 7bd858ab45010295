"""Rich progress bars shared by the commands, and ``RichProgress``, the ``RunProgress`` of the
training commands that shows them.

On a terminal they are bars. When the output is not a terminal (a log file, a pipe) a bar
would be drawn once, at its end, so they write **plain lines** instead (``PlainLines``): one at
the start, then at most one every ``PLAIN_PROGRESS_S`` seconds, and one at the end, each with
the count done, the elapsed time and the time left at the rate so far.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from contextlib import contextmanager
from typing import TextIO

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from ..evaluation.runner import PLAIN_PROGRESS_S


def _clock(seconds: float) -> str:
    """``h:mm:ss`` of a duration (s)."""
    whole = max(int(round(seconds)), 0)
    return f"{whole // 3600}:{whole // 60 % 60:02d}:{whole % 60:02d}"


class PlainLines:
    """Progress as plain lines on ``stream`` (see the module docstring): ``update(done, total,
    extra)`` writes ``"label done/total, elapsed h:mm:ss, left h:mm:ss[, extra]"`` when the
    first call, the last one (``done >= total``) or ``interval_s`` since the last line."""

    def __init__(
        self,
        label: str,
        stream: TextIO | None = None,
        interval_s: float = PLAIN_PROGRESS_S,
        clock: Callable[[], float] = time.monotonic,
    ):
        self.label = label
        self.stream = stream
        self.interval_s = interval_s
        self.clock = clock
        self.start = clock()
        self.last: float | None = None
        self.ended = False

    def update(self, done: int, total: int, extra: str = "") -> None:
        if self.ended:
            return
        now = self.clock()
        finished = done >= total
        if self.last is not None and not finished and now - self.last < self.interval_s:
            return
        elapsed = now - self.start
        left = _clock(elapsed / done * (total - done)) if done > 0 else "?"
        tail = f", {extra}" if extra else ""
        print(
            f"{self.label} {done}/{total}, elapsed {_clock(elapsed)}, left {left}{tail}",
            file=self.stream or sys.stderr,
            flush=True,
        )
        self.last, self.ended = now, finished


def on_terminal() -> bool:
    """Whether the commands' console (standard output) is a terminal."""
    return Console().is_terminal


@contextmanager
def progress_bar(description: str, total: int):
    """Yield ``advance(done, total)``, a callback that moves a bar labelled ``description``
    (plain lines when not on a terminal)."""
    if not on_terminal():
        lines = PlainLines(description)
        lines.update(0, total)
        yield lambda done, total_now: lines.update(done, total_now)
        return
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
    labelled ``description``, showing the last loss with ``loss_format`` (e.g. ``"{:.4f}"``);
    plain lines when not on a terminal."""
    total = steps_per_epoch * epochs
    if not on_terminal():
        lines = PlainLines(description)
        lines.update(0, total)

        def on_line(epoch: int, step: int, loss: float) -> None:
            lines.update(
                epoch * steps_per_epoch + step + 1,
                total,
                f"epoch {epoch + 1}/{epochs}, loss {loss_format.format(loss)}",
            )

        yield on_line
        return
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
