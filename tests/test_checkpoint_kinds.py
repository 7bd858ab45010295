"""The checkpoint-kind registry: resolving settings (shipped, bare name, path), loading each kind
with its digest checked, the once-per-process cache and fresh copies for callers that train."""

from __future__ import annotations

import json

import pytest
import torch

from dreamwalker.checkpoint_io import SHIPPED_DIR, card_path
from dreamwalker.checkpoint_kinds import (
    KINDS,
    MODELS,
    ModelCache,
    cache_key,
    get_kind,
    load,
    resolve,
)
from dreamwalker.errors import CheckpointError
from dreamwalker.perception.segmenter import SemanticSegmenter
from dreamwalker.perception.waypoints import WaypointPredictor
from dreamwalker.planning.distance_model import DistanceFunction
from dreamwalker.training.checkpoint import save_checkpoint
from dreamwalker.world_model.synthesizer import SceneSynthesizer
from test_checkpoint_io import copy_shipped, zero_tail

MODEL_CLASSES = {
    "segmenter": SemanticSegmenter,
    "waypoints": WaypointPredictor,
    "synthesizer": SceneSynthesizer,
    "distance": DistanceFunction,
}


def test_the_registry_names_the_four_kinds_their_files_and_commands():
    assert sorted(KINDS) == ["distance", "segmenter", "synthesizer", "waypoints"]
    distance = KINDS["distance"]
    assert get_kind("distance") is distance and get_kind(distance) is distance
    assert distance.card_kind == "distance_function"
    assert distance.shipped_name("cpu") == "distance_cpu"
    assert distance.shipped_path("cpu") == SHIPPED_DIR / "distance_cpu.safetensors"
    assert distance.train_command("test") == "dreamwalker train distance --preset test"
    assert distance.shipped_names() == [
        "distance_cpu",
        "distance_cpu_data10x",
        "distance_cpu_imagined",
        "distance_test",
    ]
    with pytest.raises(ValueError, match="choose one of segmenter, waypoints"):
        get_kind("depth")


@pytest.mark.parametrize("kind", sorted(MODEL_CLASSES))
def test_every_kind_loads_its_shipped_test_checkpoint_in_eval_mode(kind):
    model = load(kind, None, "test")
    assert isinstance(model, MODEL_CLASSES[kind]) and not model.training


def test_resolve_reads_none_bare_names_and_paths(tmp_path):
    assert resolve("distance", None, "test") == SHIPPED_DIR / "distance_test.safetensors"
    bare = resolve("distance", "distance_cpu_imagined", "test")
    assert bare == SHIPPED_DIR / "distance_cpu_imagined.safetensors"
    copy = copy_shipped("distance_test", tmp_path)
    assert resolve("distance", copy) == copy
    assert resolve("distance", str(copy)) == copy


def test_missing_checkpoints_are_one_line_saying_what_to_do(tmp_path):
    with pytest.raises(CheckpointError) as shipped:
        resolve("waypoints", None, "paper")
    assert str(shipped.value) == (
        f"{SHIPPED_DIR / 'waypoints_paper.safetensors'}: waypoint checkpoint not found "
        "(train one with `dreamwalker train waypoints --preset paper`)"
    )
    with pytest.raises(CheckpointError, match=r"shipped synthesizer checkpoints: synthesizer_cpu,"):
        resolve("synthesizer", "synthesizer_huge")
    with pytest.raises(CheckpointError) as given:
        load("segmenter", tmp_path / "absent.safetensors")
    assert str(given.value) == f"{tmp_path / 'absent.safetensors'}: segmenter checkpoint not found"


def test_a_checkpoint_of_another_kind_is_refused():
    with pytest.raises(CheckpointError, match="field 'kind': expected 'scene_synthesizer'"):
        load("synthesizer", "waypoints_test")


@pytest.mark.parametrize("name", ["distance_test", "synthesizer_test"])
def test_weights_overwritten_after_saving_are_refused_in_one_line(name, tmp_path):
    weights = copy_shipped(name, tmp_path)
    zero_tail(weights)
    kind = name.split("_")[0]
    with pytest.raises(CheckpointError) as error:
        load(kind, weights)
    message = str(error.value)
    assert "\n" not in message
    assert message.startswith(f"{weights}: the weights do not match their card {name}.json")


def test_the_cache_shares_one_model_per_unchanged_file_and_rereads_a_changed_one(tmp_path):
    weights = copy_shipped("distance_test", tmp_path)
    first = load("distance", weights)
    assert load("distance", weights) is first
    assert load("distance", str(weights)) is first  # the same file, however it is named
    zero_tail(weights)
    with pytest.raises(CheckpointError, match="do not match their card"):
        load("distance", weights)  # the change is seen, never hidden by the cache
    # Saved again (as training would): another model, with the new weights.
    changed = load("distance", SHIPPED_DIR / "distance_test.safetensors", fresh=True)
    with torch.no_grad():
        changed.feature_mean.add_(1.0)
    card = json.loads(card_path(weights).read_text())
    save_checkpoint(weights, changed, card)
    second = load("distance", weights)
    assert second is not first
    assert torch.equal(second.feature_mean, first.feature_mean + 1.0)
    assert load("distance", weights) is second


def test_fresh_models_are_independent_of_the_cached_one(tmp_path):
    weights = copy_shipped("waypoints_test", tmp_path)
    shared = load("waypoints", weights)
    before = {k: v.clone() for k, v in shared.state_dict().items()}
    own = load("waypoints", weights, fresh=True)
    assert own is not shared and not own.training
    with torch.no_grad():
        for parameter in own.parameters():
            parameter.add_(1.0)  # what training it would do
    assert load("waypoints", weights) is shared
    for name, tensor in shared.state_dict().items():
        assert torch.equal(tensor, before[name]), name


def test_a_fresh_copy_does_not_read_the_file_again(tmp_path):
    """Checked once per process: a fresh model is a copy of the cached one, so bytes changed
    behind the cache's back (same size, times and inode) are not read again."""
    import os

    weights = copy_shipped("distance_test", tmp_path)
    shared = load("distance", weights)
    stat = weights.stat()
    data = bytearray(weights.read_bytes())
    data[-200:] = bytes(200)
    with open(weights, "r+b") as handle:  # in place: the inode stays
        handle.write(data)
    os.utime(weights, ns=(stat.st_atime_ns, stat.st_mtime_ns))
    own = load("distance", weights, fresh=True)
    assert own is not shared
    for name, tensor in shared.state_dict().items():
        assert torch.equal(own.state_dict()[name], tensor), name


def test_the_cache_keeps_the_last_few_models_and_one_per_file(tmp_path):
    cache = ModelCache(size=2)
    made = []

    def read(tag):
        made.append(tag)
        return torch.nn.Linear(1, 1)

    a, b, c = (
        copy_shipped(n, tmp_path) for n in ("distance_test", "waypoints_test", "segmenter_test")
    )
    keys = [cache_key("distance", a), cache_key("waypoints", b), cache_key("segmenter", c)]
    first = cache.get(keys[0], lambda: read("a"))
    assert cache.get(keys[0], lambda: read("again")) is first
    cache.get(keys[1], lambda: read("b"))
    cache.get(keys[2], lambda: read("c"))  # drops a, the least recently used
    assert len(cache) == 2
    cache.get(keys[0], lambda: read("a2"))
    assert made == ["a", "b", "c", "a2"]
    zero_tail(a)
    newer = cache_key("distance", a)
    assert newer != keys[0]
    cache.get(newer, lambda: read("a3"))
    assert sum(1 for k in cache._models if k.path == newer.path) == 1
    with pytest.raises(ValueError):
        ModelCache(size=0)
    assert MODELS.size >= 4  # the process's cache holds one of each kind
