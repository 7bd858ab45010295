"""Every command that writes fails in one line, before its work starts, when a place it would
write to cannot be written (here: a folder under a regular file)."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from dreamwalker.cli import app


def commands(bad, data) -> list[list[str]]:
    """Each writing command, with ``bad`` (a folder under a file) where it writes."""
    return [
        ["world", "--seed", "1", "--out", bad],
        ["episodes", bad, "--preset", "test"],
        ["eval", "--data", data, "--agent", "forward", "--preset", "test", "--out", bad],
        ["train", "waypoints", "--preset", "test", "--run-dir", bad],
        ["train", "distance", "--preset", "test", "--data", data, "--run-dir", bad],
        ["train", "synthesizer", "--preset", "test", "--run-dir", bad],
        ["train", "segmenter", "--preset", "test", "--run-dir", bad],
        ["demo", "--out", bad],
        ["bench", "--out", f"{bad}/benchmarks.md"],
        ["docs", "--out", bad],
        ["experiments", "paper", "--preset", "test", "--data", data, "--out", f"{bad}/p.md"],
        ["experiments", "paper", "--preset", "test", "--data", data, "--runs", bad],
        ["experiments", "baselines", "--data", data, "--out", f"{bad}/b.md"],
        ["experiments", "waypoints", "--out", f"{bad}/w.md"],
        ["experiments", "segmenter", "--out", f"{bad}/s.md"],
    ]


@pytest.mark.parametrize("index", range(15))
def test_an_unwritable_output_is_one_line_before_any_work(index, tiny_benchmark, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    bad = str(blocker / "out")
    args = [str(a) for a in commands(bad, tiny_benchmark)[index]]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, (args, result.output)
    assert "Traceback" not in result.output and "error:" in result.output, result.output
    assert str(blocker) in result.output and "Not a directory" in result.output
    # One line and nothing else: no progress of work done before the check.
    assert len(result.output.strip().splitlines()) == 1, result.output
