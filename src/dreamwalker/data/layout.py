"""Where a benchmark folder keeps each split's files.

Public files follow R2R-CE's layout: ``{split}/{split}.json.gz`` and ``{split}/{split}_gt.json.gz``.
A held-out split (``test``) publishes only its episodes without goals; its goals and ground
truth live in ``scoring/{split}/``, a folder that only the scorer reads
(``evaluation.session.split_episodes``), never an agent.
"""

from __future__ import annotations

from pathlib import Path

SCORING_FOLDER = "scoring"
"""Sub-folder of a benchmark with the held-out splits' goals and ground truth."""
HELD_OUT_SPLITS = ("test",)
"""Splits whose goals and ground truth are kept out of their public folder."""


def episodes_file(data: str | Path, split: str) -> Path:
    """The split's public episodes: ``{split}/{split}.json.gz`` (no goals for a held-out split)."""
    return Path(data) / split / f"{split}.json.gz"


def scoring_episodes_file(data: str | Path, split: str) -> Path:
    """The held-out split's episodes with goals: ``scoring/{split}/{split}_goals.json.gz``."""
    return Path(data) / SCORING_FOLDER / split / f"{split}_goals.json.gz"


def ground_truth_file(data: str | Path, split: str) -> Path:
    """The split's ground truth: in ``scoring/`` for a held-out split, else beside its episodes."""
    folder = Path(data) / (f"{SCORING_FOLDER}/{split}" if split in HELD_OUT_SPLITS else split)
    return folder / f"{split}_gt.json.gz"
