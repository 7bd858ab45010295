"""Tests for dreamwalker.data.check: validating and summarising episode files."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

from data_helpers import read_raw, write_raw
from dreamwalker.data.check import check_file, format_report, polyline_length, summarize


def test_real_sample_counts(sample_dir: Path) -> None:
    report = check_file(sample_dir / "val_seen.json.gz")
    assert report.ok and report.kind == "episodes"
    stats = report.episode_stats
    assert stats is not None
    assert (stats.episodes, stats.scenes, stats.episodes_with_goals) == (5, 2, 5)
    assert stats.top_scenes == (
        ("mp3d/s8pcmisQ38h/s8pcmisQ38h.glb", 3),
        ("mp3d/E9uDoFAP3SH/E9uDoFAP3SH.glb", 2),
    )
    assert stats.vocabulary_size == 2504
    assert stats.path_viewpoints is not None and stats.path_viewpoints.maximum == 6
    assert stats.geodesic_distance is not None
    assert stats.geodesic_distance.minimum == pytest.approx(10.39185905456543)
    assert stats.unknown_tokens == 1  # "swith" in episode 5
    assert stats.instruction_words is not None and stats.instruction_words.minimum == 22


def test_real_ground_truth_counts(sample_dir: Path) -> None:
    report = check_file(sample_dir / "val_seen_gt.json.gz")
    assert report.ok and report.kind == "ground_truth"
    stats = report.ground_truth_stats
    assert stats is not None and stats.episodes == 5
    assert stats.forward_steps is not None
    assert (stats.forward_steps.minimum, stats.forward_steps.maximum) == (41, 45)
    assert stats.actions is not None and stats.actions.maximum == 68


def test_format_report_of_real_sample(sample_dir: Path) -> None:
    text = format_report(check_file(sample_dir / "val_seen.json.gz"))
    assert "OK" in text.splitlines()[0]
    assert "episodes: 5 in 2 scene(s)" in text
    assert "geodesic distance: mean 10.71 m" in text


def test_malformed_file_lists_all_errors(sample_json: dict, tmp_path: Path) -> None:
    data = copy.deepcopy(sample_json)
    del data["episodes"][0]["scene_id"]
    data["episodes"][2]["goals"] = []
    data["episodes"][4]["episode_id"] = 2
    src = write_raw(tmp_path / "bad.json.gz", data)
    report = check_file(src)
    assert not report.ok and report.error_count == 3
    assert [(e.record, e.field) for e in report.errors] == [
        ("1", "scene_id"),
        ("3", "goals"),
        ("2", "episode_id"),
    ]
    assert report.episode_stats is not None and report.episode_stats.episodes == 2
    text = format_report(report)
    assert "3 error(s)" in text
    assert f"{src}, episode 3, field 'goals'" in text


def test_error_list_is_capped(sample_json: dict, tmp_path: Path) -> None:
    data = copy.deepcopy(sample_json)
    for episode in data["episodes"]:
        episode["start_rotation"] = [0, 0, 0, 3]
    report = check_file(write_raw(tmp_path / "bad.json.gz", data), max_errors=2)
    assert report.error_count == 5 and len(report.errors) == 2 and report.truncated
    assert "first 2 shown" in format_report(report)


def test_bad_vocabulary_does_not_stop_episode_checks(sample_json: dict, tmp_path: Path) -> None:
    data = copy.deepcopy(sample_json)
    data["instruction_vocab"]["itos"] = []
    data["episodes"][1]["start_position"] = [0, 0]
    report = check_file(write_raw(tmp_path / "bad.json.gz", data))
    assert [e.field for e in report.errors] == ["instruction_vocab.itos", "start_position"]


def test_test_split_has_no_goals(sample_json: dict, tmp_path: Path) -> None:
    data = copy.deepcopy(sample_json)
    for episode in data["episodes"]:
        for key in ("goals", "reference_path", "info"):
            del episode[key]
    report = check_file(write_raw(tmp_path / "test.json.gz", data))
    stats = report.episode_stats
    assert report.ok and stats is not None and stats.episodes_with_goals == 0
    assert stats.path_viewpoints is None and stats.geodesic_distance is None
    assert "absent (test split)" in format_report(report)


def test_malformed_ground_truth_lists_errors(sample_dir: Path, tmp_path: Path) -> None:
    data = read_raw(sample_dir / "val_seen_gt.json.gz")
    data["2"]["forward_steps"] = 3
    data["5"]["actions"][-1] = 1
    report = check_file(write_raw(tmp_path / "gt.json.gz", data))
    assert report.kind == "ground_truth"
    assert [(e.record, e.field) for e in report.errors] == [
        ("2", "forward_steps"),
        ("5", "actions"),
    ]
    assert report.ground_truth_stats is not None
    assert report.ground_truth_stats.episodes == 3


@pytest.mark.parametrize(
    ("content", "problem"), [(b"\x00\x01", "not valid JSON"), (b"[1]", "neither")]
)
def test_unreadable_or_unknown_file(tmp_path: Path, content: bytes, problem: str) -> None:
    src = tmp_path / "x.json"
    src.write_bytes(content)
    report = check_file(src)
    assert report.kind == "unknown" and not report.ok
    assert problem in str(report.errors[0])
    assert problem in format_report(report)


def test_missing_file(tmp_path: Path) -> None:
    report = check_file(tmp_path / "nope.json.gz")
    assert not report.ok and "cannot read" in str(report.errors[0])


def test_helpers() -> None:
    assert polyline_length([(0, 0, 0), (3, 0, 4), (3, 0, 0)]) == pytest.approx(9.0)
    summary = summarize([1, 2, 6])
    assert summary is not None and (summary.mean, summary.median) == (3.0, 2.0)
    assert summarize([]) is None
