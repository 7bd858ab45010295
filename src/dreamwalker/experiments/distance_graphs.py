"""The val_unseen graphs ``F_d`` is scored on by ``experiments distance`` and ``experiments
distance-imagined``: grown along the reference paths as for training, cached per house in a
folder stamped with what grew them."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from ..data.schema import Episode
from ..execution import ExecutionConfig
from ..training.distance_data import build_distance_samples
from ..training.distance_samples import DistanceSamples
from ..training.run_options import Checkpoints, QuietProgress, RunProgress
from ..training.runs import check_data_folder
from ..training_configs import DistanceDataConfig
from ..world.scene import WorldConfig


def grow_graphs(
    episodes: Sequence[Episode],
    world: WorldConfig,
    grow: DistanceDataConfig,
    checkpoints: Checkpoints,
    cache: Path,
    workers: int,
    label: str,
    stamp: Mapping[str, Any] | None = None,
    progress: RunProgress = QuietProgress(),
) -> DistanceSamples:
    """The graphs of ``episodes``' reference paths grown with ``grow`` and the waypoint
    predictor of ``checkpoints``, cached per house in ``cache`` (whose parent folder is stamped
    with the world, ``grow``, the waypoint checkpoint and ``stamp``: a cache grown otherwise is
    refused). ``workers`` processes; a bar labelled ``label`` over houses."""
    identity = {
        "world": asdict(world),
        "data": asdict(grow),
        "waypoints": str(checkpoints.waypoints),
        **(stamp or {}),
    }
    check_data_folder(cache.parent, identity)
    houses = len({episode.scene_id for episode in episodes})
    with progress.houses(label, houses) as advance:
        return build_distance_samples(
            episodes,
            world,
            grow,
            checkpoints,
            cache_dir=cache,
            where=ExecutionConfig(workers),
            on_house=advance,
        )


__all__ = ["grow_graphs"]
