"""Tests for dreamwalker.data.io: R2R-CE episode and ground-truth files."""

from __future__ import annotations

import copy
import json
import os
from dataclasses import replace
from pathlib import Path

import pytest

from data_helpers import read_raw, write_raw
from dreamwalker.data.io import (
    episode_from_dict,
    episode_to_dict,
    read_episodes,
    read_ground_truth,
    read_json,
    write_episodes,
    write_ground_truth,
)
from dreamwalker.data.schema import EpisodeSet, GroundTruth
from dreamwalker.errors import EpisodeFormatError, OutputFolderError


@pytest.fixture(scope="module")
def gt_json(sample_dir: Path) -> dict:
    return read_raw(sample_dir / "val_seen_gt.json.gz")


# ----------------------------------------------------------------------------- real files


def test_real_sample_loads(sample_dir: Path) -> None:
    episodes = read_episodes(sample_dir / "val_seen.json.gz")
    assert [ep.episode_id for ep in episodes.episodes] == [1, 2, 3, 4, 5]
    first = episodes.episodes[0]
    assert first.scene_id == "mp3d/s8pcmisQ38h/s8pcmisQ38h.glb"
    assert first.goals is not None and first.goals[0].radius == 3.0
    assert first.geodesic_distance == pytest.approx(10.39185905456543)
    assert len(first.instruction.instruction_tokens) == 200
    assert first.instruction.instruction_text.startswith("Walk down the stairs")
    assert episodes.vocab is not None and episodes.vocab.num_vocab == 2504


def test_episode_file_round_trip_keeps_decoded_content(
    sample_dir: Path, sample_json: dict, tmp_path: Path
) -> None:
    out = tmp_path / "val_seen.json.gz"
    write_episodes(read_episodes(sample_dir / "val_seen.json.gz"), out)
    assert read_json(out) == sample_json
    assert isinstance(read_json(out)["episodes"][0]["episode_id"], int)


def test_round_trip_keeps_unknown_keys(sample_json: dict, tmp_path: Path) -> None:
    data = copy.deepcopy(sample_json)
    data["episodes"][0]["annotator"] = {"name": "x", "scores": [1, 2]}
    data["instruction_vocab"]["source"] = "R2R"
    src = write_raw(tmp_path / "in.json.gz", data)
    episodes = read_episodes(src)
    assert episodes.episodes[0].extra == {"annotator": {"name": "x", "scores": [1, 2]}}
    write_episodes(episodes, tmp_path / "out.json.gz")
    assert read_json(tmp_path / "out.json.gz") == data


def test_plain_json_round_trip(sample_dir: Path, sample_json: dict, tmp_path: Path) -> None:
    out = tmp_path / "val_seen.json"
    write_episodes(read_episodes(sample_dir / "val_seen.json.gz"), out)
    assert json.loads(out.read_text()) == sample_json
    assert read_episodes(out).episodes[4].episode_id == 5


def test_writing_is_deterministic(sample_dir: Path, tmp_path: Path) -> None:
    episodes = read_episodes(sample_dir / "val_seen.json.gz")
    write_episodes(episodes, tmp_path / "a.json.gz")
    write_episodes(episodes, tmp_path / "b.json.gz")
    assert (tmp_path / "a.json.gz").read_bytes() == (tmp_path / "b.json.gz").read_bytes()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_test_split_without_goals_round_trips(sample_json: dict, tmp_path: Path) -> None:
    data = copy.deepcopy(sample_json)
    for episode in data["episodes"]:
        for key in ("goals", "reference_path", "info"):
            del episode[key]
    src = write_raw(tmp_path / "test.json.gz", data)
    episodes = read_episodes(src)
    first = episodes.episodes[0]
    assert first.goals is None and first.reference_path is None and first.info is None
    write_episodes(episodes, tmp_path / "out.json.gz")
    written = read_json(tmp_path / "out.json.gz")
    assert written == data
    assert "goals" not in written["episodes"][0]


def test_string_ids_and_no_vocabulary_round_trip(sample_json: dict, tmp_path: Path) -> None:
    data = {"episodes": copy.deepcopy(sample_json["episodes"][:2])}
    data["episodes"][0]["episode_id"] = "house/00042/0"
    src = write_raw(tmp_path / "in.json.gz", data)
    episodes = read_episodes(src)
    assert episodes.vocab is None
    write_episodes(episodes, tmp_path / "out.json.gz")
    assert read_json(tmp_path / "out.json.gz") == data


def test_ground_truth_round_trip(sample_dir: Path, gt_json: dict, tmp_path: Path) -> None:
    gt = read_ground_truth(sample_dir / "val_seen_gt.json.gz")
    assert list(gt) == ["1", "2", "3", "4", "5"]
    assert gt["1"].forward_steps == 41 and len(gt["1"].locations) == 42
    assert gt["1"].actions[-1] == 0
    out = tmp_path / "val_seen_gt.json.gz"
    write_ground_truth(gt, out)
    assert read_json(out) == gt_json


def test_episode_dict_helpers_round_trip(sample_json: dict) -> None:
    raw = sample_json["episodes"][3]
    episode = episode_from_dict(raw, "mem", 3)
    assert episode_to_dict(episode) == raw


# ----------------------------------------------------------------------------- malformed


def set_path(d: dict, dotted: str, value: object) -> None:
    """Set (or delete, for value DELETE) ``d[a][b]...`` given ``"a.b"``; ints index lists."""
    keys = [int(k) if k.isdigit() else k for k in dotted.split(".")]
    for key in keys[:-1]:
        d = d[key]
    if value is DELETE:
        del d[keys[-1]]
    else:
        d[keys[-1]] = value


DELETE = object()

MALFORMED = [
    ("scene_id", DELETE, "scene_id", "missing"),
    ("start_position", [1.0, 2.0], "start_position", "3 finite numbers"),
    ("start_position", [1.0, "a", 2.0], "start_position", "3 finite numbers"),
    ("start_rotation", [0.0, 0.0, 1.0], "start_rotation", "4 finite numbers"),
    ("start_rotation", [0.0, 0.5, 0.0, 0.5], "start_rotation", "unit quaternion"),
    ("goals", [], "goals", "non-empty"),
    ("goals.0.position", DELETE, "goals[0].position", "missing"),
    ("goals.0.radius", -1.0, "goals[0].radius", "positive"),
    ("instruction.instruction_tokens", [1, 2.5], "instruction.instruction_tokens", "ints"),
    ("instruction.instruction_tokens", [1, 99999], "instruction.instruction_tokens", "0..2503"),
    ("instruction.instruction_text", DELETE, "instruction.instruction_text", "missing"),
    ("reference_path.2", [1.0, 2.0], "reference_path[2]", "3 finite numbers"),
    ("trajectory_id", "37", "trajectory_id", "int"),
    ("info.geodesic_distance", -3, "info.geodesic_distance", "non-negative"),
]


@pytest.mark.parametrize(("where", "value", "field", "problem"), MALFORMED)
def test_malformed_episode_names_file_id_and_field(
    sample_json: dict, tmp_path: Path, where: str, value: object, field: str, problem: str
) -> None:
    data = copy.deepcopy(sample_json)
    set_path(data["episodes"][2], where, value)
    src = write_raw(tmp_path / "bad.json.gz", data)
    with pytest.raises(EpisodeFormatError) as info:
        read_episodes(src)
    error = info.value
    assert (error.path, error.record, error.field) == (str(src), "3", field)
    message = str(error)
    assert str(src) in message and "episode 3" in message and f"'{field}'" in message
    assert problem in error.problem


def test_bad_episode_id_is_named_by_index(sample_json: dict, tmp_path: Path) -> None:
    data = copy.deepcopy(sample_json)
    data["episodes"][1]["episode_id"] = [2]
    src = write_raw(tmp_path / "bad.json.gz", data)
    with pytest.raises(EpisodeFormatError) as info:
        read_episodes(src)
    assert info.value.record == "at index 1" and info.value.field == "episode_id"
    assert "episode at index 1" in str(info.value)


def test_duplicated_episode_id(sample_json: dict, tmp_path: Path) -> None:
    data = copy.deepcopy(sample_json)
    data["episodes"][4]["episode_id"] = 2
    src = write_raw(tmp_path / "dup.json.gz", data)
    with pytest.raises(
        EpisodeFormatError, match="repeats the id of the episode at index 1"
    ) as info:
        read_episodes(src)
    assert (info.value.record, info.value.field) == ("2", "episode_id")


@pytest.mark.parametrize(
    ("content", "problem"),
    [
        (b"\x1f\x8b\x08\x00garbage", "corrupt gzip"),
        (b"{not json", "not valid JSON"),
        (b'{"episodes": [], "x": NaN}', "not valid JSON"),
    ],
)
def test_unreadable_content(tmp_path: Path, content: bytes, problem: str) -> None:
    src = tmp_path / "bad.json"
    src.write_bytes(content)
    with pytest.raises(EpisodeFormatError, match=problem) as info:
        read_episodes(src)
    assert info.value.record is None and info.value.path == str(src)


def test_gz_name_with_plain_content_is_refused(tmp_path: Path) -> None:
    src = tmp_path / "plain.json.gz"
    src.write_text('{"episodes": []}')
    with pytest.raises(EpisodeFormatError, match="not gzip"):
        read_episodes(src)


@pytest.mark.parametrize("data", [[], {"episode": []}, {"episodes": {}}, "x"])
def test_bad_top_level(tmp_path: Path, data: object) -> None:
    src = write_raw(tmp_path / "top.json.gz", data)
    with pytest.raises(EpisodeFormatError, match="episodes") as info:
        read_episodes(src)
    assert info.value.record is None


def test_bad_vocabulary(sample_json: dict, tmp_path: Path) -> None:
    data = copy.deepcopy(sample_json)
    data["instruction_vocab"]["num_vocab"] = 7
    src = write_raw(tmp_path / "vocab.json.gz", data)
    with pytest.raises(EpisodeFormatError) as info:
        read_episodes(src)
    assert info.value.field == "instruction_vocab.num_vocab"


MALFORMED_GT = [
    ("actions", [1, 1, 5, 0], "actions", "0..3"),
    ("actions", [1, 2, 1], "actions", "end with STOP"),
    ("actions", [1, True, 0], "actions", "ints"),
    ("forward_steps", 40, "forward_steps", "number of MOVE_FORWARD"),
    ("locations", None, "locations", "forward_steps + 1"),
]


@pytest.mark.parametrize(("key", "value", "field", "problem"), MALFORMED_GT)
def test_malformed_ground_truth(
    gt_json: dict, tmp_path: Path, key: str, value: object, field: str, problem: str
) -> None:
    data = copy.deepcopy(gt_json)
    entry = data["4"]
    if key == "locations":
        entry["locations"] = entry["locations"][:-1]
    elif key == "actions" and value[-1] == 0:  # keep forward_steps consistent
        entry["actions"] = value
        entry["forward_steps"] = value.count(1)
        entry["locations"] = entry["locations"][: value.count(1) + 1]
    else:
        entry[key] = value
    src = write_raw(tmp_path / "gt.json.gz", data)
    with pytest.raises(EpisodeFormatError) as info:
        read_ground_truth(src)
    assert (info.value.record, info.value.field) == ("4", field)
    assert problem in info.value.problem
    assert str(src) in str(info.value) and "episode 4" in str(info.value)


# ----------------------------------------------------------------------------- writing


def test_unwritable_folder_gives_output_folder_error(sample_dir: Path, tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    episodes = read_episodes(sample_dir / "val_seen.json.gz")
    with pytest.raises(OutputFolderError) as info:
        write_episodes(episodes, blocker / "sub" / "out.json.gz")
    assert "\n" not in str(info.value) and str(blocker) in str(info.value)


def test_read_only_folder_gives_output_folder_error(tmp_path: Path) -> None:
    if os.geteuid() == 0:
        pytest.skip("root can write in read-only folders")
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        with pytest.raises(OutputFolderError):
            write_ground_truth({}, folder / "gt.json.gz")
    finally:
        folder.chmod(0o700)


def test_failed_write_keeps_old_file(sample_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "out.json.gz"
    episodes = read_episodes(sample_dir / "val_seen.json.gz")
    write_episodes(episodes, out)
    before = out.read_bytes()
    bad = replace(episodes.episodes[0], start_rotation=(0.0, 0.0, 0.0, 2.0))
    with pytest.raises(EpisodeFormatError, match="unit quaternion"):
        write_episodes(EpisodeSet((bad,), episodes.vocab), out)
    assert out.read_bytes() == before


def test_write_ground_truth_converts_int_keys(tmp_path: Path) -> None:
    gt = GroundTruth(
        locations=((0.0, 0.0, 0.0), (0.0, 0.0, -0.25)), actions=(2, 1, 0), forward_steps=1
    )
    write_ground_truth({7: gt}, tmp_path / "gt.json")
    assert read_ground_truth(tmp_path / "gt.json") == {"7": gt}


def test_write_refuses_duplicate_ids(sample_dir: Path, tmp_path: Path) -> None:
    episodes = read_episodes(sample_dir / "val_seen.json.gz")
    doubled = EpisodeSet(episodes.episodes[:1] * 2, episodes.vocab)
    with pytest.raises(EpisodeFormatError, match="repeats the id"):
        write_episodes(doubled, tmp_path / "out.json.gz")
    assert not (tmp_path / "out.json.gz").exists()


@pytest.mark.slow
def test_train_split_round_trip(shared_data: Path, tmp_path: Path) -> None:
    src = shared_data / "r2r_ce_train" / "train.json.gz"
    if not src.is_file():
        pytest.skip(f"{src} not found")
    episodes = read_episodes(src)
    assert len(episodes.episodes) == 10819
    write_episodes(episodes, tmp_path / "train.json.gz")
    assert read_json(tmp_path / "train.json.gz") == read_json(src)
