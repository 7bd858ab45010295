"""Per-house results of benchmark generation kept on disk, so an interrupted run resumes.

``write_benchmark`` saves each house's path records under ``<out>/.generation/`` as soon as
they are made and deletes the folder once the split files are written. A rerun with the same
settings loads what is there and generates only the missing houses; files from other settings
are ignored (their names carry a hash of the settings).
"""

from __future__ import annotations

import hashlib
import json
import shutil
from dataclasses import asdict
from pathlib import Path

from ..paths import atomic_write_bytes
from .schema import GroundTruth

CACHE_FOLDER = ".generation"


def settings_key(*configs, version: int = 0) -> str:
    """A short hash of the given config dataclasses and the generator's ``version``."""
    text = json.dumps([version, *(asdict(c) for c in configs)], sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _vec(values) -> tuple[float, ...]:
    return tuple(float(v) for v in values)


def record_to_dict(record) -> dict:
    return asdict(record)


def record_from_dict(data: dict, record_type):
    truth = data["truth"]
    return record_type(
        split=data["split"],
        scene_id=data["scene_id"],
        start=_vec(data["start"]),
        heading_rad=float(data["heading_rad"]),
        goal=_vec(data["goal"]),
        reference_path=tuple(_vec(p) for p in data["reference_path"]),
        geodesic_m=float(data["geodesic_m"]),
        truth=GroundTruth(
            locations=tuple(_vec(p) for p in truth["locations"]),
            actions=tuple(int(a) for a in truth["actions"]),
            forward_steps=int(truth["forward_steps"]),
        ),
        instructions=tuple(data["instructions"]),
    )


class HouseCache:
    """Saved path records per house seed, for one settings key."""

    def __init__(self, out_dir: str | Path, key: str, record_type):
        self.folder = Path(out_dir) / CACHE_FOLDER
        self.key = key
        self.record_type = record_type

    def _path(self, seed: int) -> Path:
        return self.folder / f"{self.key}-house{seed}.json"

    def load(self, seed: int) -> list | None:
        """The saved records of house ``seed``, or ``None`` (not saved, or unreadable)."""
        path = self._path(seed)
        if not path.is_file():
            return None
        try:
            rows = json.loads(path.read_text())
            return [record_from_dict(row, self.record_type) for row in rows]
        except (OSError, ValueError, KeyError, TypeError):
            return None  # a damaged file is redone, never trusted

    def save(self, seed: int, records: list) -> None:
        rows = [record_to_dict(r) for r in records]
        atomic_write_bytes(self._path(seed), json.dumps(rows).encode())

    def clear(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)
