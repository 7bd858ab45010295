"""The ablation subset of ``experiments paper`` (docs/protocol.md), which ``experiments
planning`` and ``experiments semantics`` run on too, so their runs pair with the paper's
ablations: ``PaperExperimentsConfig.ablation_episodes`` of the development split
``ablation_split``, spread over it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..data.digest import recorded_digest
from ..evaluation.session import split_episodes, spread_episodes
from .paper_plan import PAPER_EXPERIMENTS


@dataclass(frozen=True)
class AblationSubset:
    """Which episodes: ``count`` spread over ``split`` (``None``: all its ``split_size``),
    ``episodes`` of them in ``houses`` houses."""

    split: str
    split_size: int
    count: int | None
    episodes: int
    houses: int

    def facts(self, data: Path) -> dict[str, Any]:
        """What a page says of them, as plain JSON: the benchmark and its digest, the split,
        its size, and the subset's episodes and houses."""
        return {
            "data": str(data),
            "digest": recorded_digest(data),
            "split": self.split,
            "split_size": self.split_size,
            "episodes": self.episodes,
            "houses": self.houses,
        }


def ablation_subset(data: Path, preset: str) -> AblationSubset:
    """The ablation subset of ``preset``'s paper experiments on the benchmark ``data``."""
    selection = PAPER_EXPERIMENTS[preset]
    split = selection.ablation_split
    split_all = split_episodes(data, split)
    count = selection.ablation_episodes(len(split_all))
    chosen = spread_episodes(split_all, count)
    houses = len({episode.scene_id for episode in chosen})
    return AblationSubset(split, len(split_all), count, len(chosen), houses)


__all__ = ["AblationSubset", "ablation_subset"]
