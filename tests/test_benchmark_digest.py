"""The same seed gives the same benchmark on every machine: regeneration reproduces the
committed digests (``data/benchmark_digests.json``) of the ``test`` and ``cpu`` presets."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from dreamwalker.config import preset
from dreamwalker.data.digest import canonical_digest, canonical_digests, digest_benchmark
from dreamwalker.data.generate import house_digests, house_jobs, house_paths, write_benchmark
from dreamwalker.world.scene import house_seed


def test_the_test_benchmark_is_the_canonical_one(tiny_benchmark):
    canonical = canonical_digest("test", 0)
    ours = digest_benchmark(tiny_benchmark)
    assert ours.differences(canonical) == []
    assert ours.benchmark == canonical.benchmark
    manifest = json.loads((tiny_benchmark / "benchmark.json").read_text())
    assert manifest["digest"]["benchmark"] == canonical.benchmark
    assert manifest["digest"]["houses"] == canonical_digests()["test"]["houses"]


def test_a_digest_changes_with_one_episode(tiny_benchmark, tmp_path):
    """The digest is of content: a copy with one instruction changed has another digest,
    and only that file is named."""
    import shutil

    from dreamwalker.data.io import read_episodes, write_episodes
    from dreamwalker.data.layout import episodes_file
    from dreamwalker.data.schema import EpisodeSet, Instruction

    copy = tmp_path / "copy"
    shutil.copytree(tiny_benchmark, copy)
    episodes = read_episodes(episodes_file(copy, "val_unseen"))
    first, *rest = episodes.episodes
    changed = replace(
        first, instruction=Instruction("walk away.", first.instruction.instruction_tokens)
    )
    write_episodes(EpisodeSet((changed, *rest), episodes.vocab), episodes_file(copy, "val_unseen"))
    assert digest_benchmark(copy).differences(digest_benchmark(tiny_benchmark)) == [
        "val_unseen/val_unseen.json.gz"
    ]


@pytest.mark.parametrize("scene_id", ["house/00001", "house/03001", "house/06001"])
def test_cpu_houses_regenerate_their_committed_digests(scene_id):
    """One train (and val_seen), one val_unseen and one test house of the ``cpu`` benchmark,
    each generated alone, give the records the committed benchmark holds."""
    config = preset("cpu")
    seed = house_seed(scene_id)
    counts = dict(house_jobs(config.benchmark))[seed]
    records = house_paths(seed, counts, config.benchmark, config.world)
    assert house_digests(records)[scene_id] == canonical_digests()["cpu"]["houses"][scene_id]


@pytest.mark.slow
def test_the_cpu_benchmark_regenerates_its_committed_digest(tmp_path):
    config = preset("cpu")
    write_benchmark(tmp_path, config.benchmark, config.world, workers=2)
    canonical = canonical_digest("cpu", config.benchmark.seed)
    ours = digest_benchmark(tmp_path)
    assert ours.differences(canonical) == []
