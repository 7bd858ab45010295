"""Shared fixtures: a tiny generated benchmark built once per test session, and the shared
R2R-CE sample data (tests that need it are skipped when it is absent)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from data_helpers import read_raw
from dreamwalker.config import preset
from dreamwalker.data.generate import write_benchmark
from dreamwalker.parallel import torch_threads

SAMPLE_SPLIT = Path("r2r_ce_sample") / "val_seen"


@pytest.fixture(autouse=True, scope="module")
def module_torch_threads(request):
    """A module that sets ``TORCH_THREADS = n`` runs with n torch threads: the tiny ops of the
    networks are far slower with two threads on a loaded machine. Module scope, so that it also
    holds while the module's own module-scoped fixtures train."""
    count = getattr(request.module, "TORCH_THREADS", None)
    if count is None:
        yield
        return
    with torch_threads(count):
        yield


@pytest.fixture(scope="session")
def test_config():
    return preset("test")


@pytest.fixture(scope="session")
def tiny_benchmark(tmp_path_factory, test_config) -> Path:
    """The ``test`` preset's benchmark (4 small houses), written once."""
    folder = tmp_path_factory.mktemp("benchmark")
    write_benchmark(folder, test_config.benchmark, test_config.world, workers=1)
    return folder


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The shared data folder (``../shared/data`` beside the repo, or $DREAMWALKER_SHARED_DATA)
    holding the R2R-CE sample; the test is skipped when neither has it."""
    candidates = [Path(__file__).parents[1].parent / "shared" / "data"]
    if os.environ.get("DREAMWALKER_SHARED_DATA"):
        candidates.append(Path(os.environ["DREAMWALKER_SHARED_DATA"]))
    for folder in candidates:
        if (folder / SAMPLE_SPLIT / "val_seen.json.gz").is_file():
            return folder
    pytest.skip("shared R2R-CE data not found (set DREAMWALKER_SHARED_DATA)")


@pytest.fixture(scope="session")
def sample_dir(shared_data: Path) -> Path:
    """The R2R-CE sample's ``val_seen`` folder (episodes and ground truth)."""
    return shared_data / SAMPLE_SPLIT


@pytest.fixture(scope="module")
def sample_json(sample_dir: Path) -> dict:
    """The raw JSON of the sample's ``val_seen.json.gz`` (one copy per module: deep-copy it
    before changing it)."""
    return read_raw(sample_dir / "val_seen.json.gz")


@pytest.fixture(autouse=True, scope="session")
def engine_cache(tmp_path_factory):
    """ONNX exports (``dreamwalker.onnx_engine``) go to a folder of the test session, not the
    user's cache; worker processes inherit it through the environment."""
    folder = tmp_path_factory.mktemp("engine_cache")
    before = os.environ.get("DREAMWALKER_CACHE")
    os.environ["DREAMWALKER_CACHE"] = str(folder)
    yield folder
    if before is None:
        os.environ.pop("DREAMWALKER_CACHE", None)
    else:
        os.environ["DREAMWALKER_CACHE"] = before
