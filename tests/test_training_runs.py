"""What the training commands share: the command line a card records (from the real argument
vector), the per-house cache of every data builder, and signatures short enough to read (the
typed configs carry a run's settings, not long parameter lists)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dreamwalker.commands.command_line import recorded_command
from dreamwalker.errors import OutputFolderError
from dreamwalker.training.house_cache import cached_per_house, house_file
from dreamwalker.training.runs import check_data_folder


@pytest.mark.parametrize(
    ("argv", "line"),
    [
        (["/opt/venv/bin/dreamwalker", "train", "distance", "--preset", "test"],
         "dreamwalker train distance --preset test"),
        (["-c", "train", "waypoints", "--weights", "runs/w.safetensors", "--workers", "1"],
         "dreamwalker train waypoints --weights runs/w.safetensors --workers 1"),
        (["dreamwalker", "train", "distance", "--data", "my bench", "--set", "a.b=1,2"],
         "dreamwalker train distance --data 'my bench' --set a.b=1,2"),
    ],
)  # fmt: skip
def test_the_recorded_command_is_the_argument_vector_as_given(argv, line):
    assert recorded_command(argv) == line


class Box:
    """A stand-in result with ``.npz`` bytes (the protocol ``cached_per_house`` needs)."""

    def __init__(self, value: np.ndarray):
        self.value = value

    def to_npz_bytes(self) -> bytes:
        import io

        buffer = io.BytesIO()
        np.savez(buffer, value=self.value)
        return buffer.getvalue()

    @staticmethod
    def from_npz(path: Path) -> Box:
        with np.load(path) as data:
            return Box(data["value"])


def _square(args):
    seed, calls = args
    calls.append(seed)
    return seed, Box(np.array([seed * seed]))


def test_cached_houses_come_back_in_job_order_and_are_not_computed_again(tmp_path):
    calls: list[int] = []
    jobs = {seed: (seed, calls) for seed in (7, 3, 5)}
    progress = []
    first = cached_per_house(
        jobs,
        _square,
        Box.from_npz,
        house_file,
        tmp_path,
        on_house=lambda d, t: progress.append((d, t)),
    )
    assert [int(b.value[0]) for b in first] == [49, 9, 25]
    assert sorted(p.name for p in tmp_path.glob("*.npz")) == [
        "house_00003.npz",
        "house_00005.npz",
        "house_00007.npz",
    ]
    assert progress == [(0, 3), (1, 3), (2, 3), (3, 3)]
    (tmp_path / "house_00005.npz").unlink()
    again = cached_per_house(jobs, _square, Box.from_npz, house_file, tmp_path)
    assert [int(b.value[0]) for b in again] == [49, 9, 25]
    assert calls == [7, 3, 5, 5]  # only the deleted house ran again


def test_a_data_folder_refuses_another_config(tmp_path):
    check_data_folder(tmp_path, {"world": {"a": 1}})
    check_data_folder(tmp_path, {"world": {"a": 1}})  # the same config: fine
    with pytest.raises(OutputFolderError, match="another config"):
        check_data_folder(tmp_path, {"world": {"a": 2}})
