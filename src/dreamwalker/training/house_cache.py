"""Per-house jobs whose results are cached one ``.npz`` file per house, shared by the data
builders of every trainer (``waypoint_data``, ``segmenter_data``, ``synthesizer_data``,
``distance_data``, ``distance_rollouts``).

A house already in the cache folder is read back instead of computed again, so an interrupted
run picks up the houses it has; the others run through ``parallel.run_jobs`` and each is saved
the moment it finishes. The cache is keyed by its folder only: use one folder per config.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from pathlib import Path
from typing import Any, Protocol, TypeVar

from ..execution import ExecutionConfig
from ..parallel import run_jobs
from ..paths import atomic_write_bytes


class NpzStored(Protocol):
    """What a cached house's result must offer: its ``.npz`` bytes."""

    def to_npz_bytes(self) -> bytes: ...


Key = TypeVar("Key", bound=Hashable)
Stored = TypeVar("Stored", bound=NpzStored)


def cached_per_house(
    jobs: dict[Key, tuple],
    job: Callable[[tuple], tuple[Key, Stored]],
    load: Callable[[Path], Stored],
    file_name: Callable[[Key], str],
    cache_dir: Path | None,
    where: ExecutionConfig = ExecutionConfig(),
    on_house: Callable[[int, int], None] | None = None,
    initializer: Callable[[], None] | None = None,
) -> list[Stored]:
    """The result of every house of ``jobs`` (``{key: job args}``), in ``jobs`` order.

    ``job(args)`` returns ``(key, result)``; it runs (on ``where``, with ``initializer`` in each
    worker) only for the houses not cached as ``cache_dir / file_name(key)``, read with
    ``load(path)``. ``on_house(done, total)`` reports progress, once before any job."""
    done: dict[Any, Stored] = {}
    if cache_dir is not None:
        cache_dir.mkdir(parents=True, exist_ok=True)
        for key in jobs:
            path = cache_dir / file_name(key)
            if path.is_file():
                done[key] = load(path)
    total = len(jobs)

    def finished(_, result: tuple[Key, Stored]) -> None:
        key, stored = result
        done[key] = stored
        if cache_dir is not None:
            atomic_write_bytes(cache_dir / file_name(key), stored.to_npz_bytes())
        if on_house:
            on_house(len(done), total)

    if on_house:
        on_house(len(done), total)
    todo = [args for key, args in jobs.items() if key not in done]
    run_jobs(
        job,
        todo,
        where.workers,
        finished,
        initializer,
        backend=where.backend,
        address=where.address,
    )
    return [done[key] for key in jobs]


def house_file(seed: int) -> str:
    """The cache file of a generated house: ``house_SEED.npz`` (five digits)."""
    return f"house_{seed:05d}.npz"


def scene_file(scene_id: str) -> str:
    """The cache file of a scene id (``house/00042`` -> ``house_00042.npz``)."""
    return scene_id.replace("/", "_") + ".npz"


__all__ = ["NpzStored", "cached_per_house", "house_file", "scene_file"]
