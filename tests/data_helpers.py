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
