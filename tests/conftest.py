"""Shared fixtures: a tiny generated benchmark built once per test session."""

from __future__ import annotations

from pathlib import Path

import pytest

from dreamwalker.config import preset
from dreamwalker.data.generate import write_benchmark


@pytest.fixture(scope="session")
def test_config():
    return preset("test")


@pytest.fixture(scope="session")
def tiny_benchmark(tmp_path_factory, test_config) -> Path:
    """The ``test`` preset's benchmark (4 small houses), written once."""
    folder = tmp_path_factory.mktemp("benchmark")
    write_benchmark(folder, test_config.benchmark, test_config.world, workers=1)
    return folder
