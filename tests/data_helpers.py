"""Helpers shared by the data tests (not a test module)."""

from __future__ import annotations

import gzip
import json
from pathlib import Path
from typing import Any


def write_raw(path: Path, data: object) -> Path:
    """Write ``data`` as gzip JSON without validation (to build malformed files)."""
    with gzip.open(path, "wt") as handle:
        json.dump(data, handle)
    return path


def read_raw(path: Path) -> Any:
    """Read a gzip JSON file as it stands, without the library's checks."""
    with gzip.open(path, "rt") as handle:
        return json.load(handle)


def agent_settings(*assignments: str):
    """An ``AgentConfig`` with ``"field=value"`` overrides, e.g. ``"search.horizon=2"``."""
    from dreamwalker.agent_config import AgentConfig
    from dreamwalker.config import apply_overrides

    return apply_overrides(AgentConfig(), assignments)


def generate_two_houses_then_stop(folder: Path, config) -> None:
    """Start ``write_benchmark`` for ``config`` (a ``Config``) in ``folder`` and stop it once two
    houses are done, as a killed run would: their saved houses stay in ``folder/.generation``."""
    import pytest

    from dreamwalker.data.generate import write_benchmark

    class Interrupted(Exception):
        pass

    def stop_after_two(done: int, total: int) -> None:
        if done == 2:
            raise Interrupted

    with pytest.raises(Interrupted):
        write_benchmark(folder, config.benchmark, config.world, on_house=stop_after_two)
