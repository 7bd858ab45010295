"""Progress off a terminal (commands/progress.py): plain lines at the start, at most one per
interval, and at the end; the bars of the training commands write them into a log."""

from __future__ import annotations

import io

from dreamwalker.commands.progress import PlainLines, progress_bar, training_bar


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_plain_lines_come_at_the_start_per_interval_and_at_the_end():
    stream, clock = io.StringIO(), Clock()
    lines = PlainLines("grow", stream, interval_s=30.0, clock=clock)
    lines.update(0, 10)
    for done in range(1, 11):
        clock.now += 10.0
        lines.update(done, 10, "loss 0.5")
    lines.update(10, 10)  # a second end writes nothing
    written = stream.getvalue().splitlines()
    assert written[0] == "grow 0/10, elapsed 0:00:00, left ?"
    assert written[1] == "grow 3/10, elapsed 0:00:30, left 0:01:10, loss 0.5"
    assert written[-1] == "grow 10/10, elapsed 0:01:40, left 0:00:00, loss 0.5"
    assert len(written) == 5  # 0, 3, 6, 9, 10


def test_the_bars_write_plain_lines_when_the_output_is_not_a_terminal(capsys):
    with progress_bar("walk houses", 3) as advance:
        for done in range(1, 4):
            advance(done, 3)
    with training_bar("train distance", 2, 2, "{:.2f}") as on_step:
        for epoch in range(2):
            for step in range(2):
                on_step(epoch, step, 0.25)
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("walk houses 0/3") and err[1].startswith("walk houses 3/3")
    assert err[-1].startswith("train distance 4/4") and err[-1].endswith("epoch 2/2, loss 0.25")
