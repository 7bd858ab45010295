"""Load a trained semantic segmenter: the shipped one by default, or any checkpoint written by
``dreamwalker train segmenter``.

Shipped checkpoints live in the package's ``checkpoints/`` folder as ``segmenter_PRESET``
(``.safetensors`` weights + ``.json`` card, made by the command in the card). Reading goes
through ``dreamwalker.checkpoint_io`` only, so loading a segmenter imports no training code.
"""

from __future__ import annotations

from pathlib import Path

from ..checkpoint_io import SHIPPED_DIR, card_config, load_weights, read_card, resolve_checkpoint
from .segmenter import SegmenterConfig, SemanticSegmenter

KIND = "semantic_segmenter"
CHECKPOINT_DIR = SHIPPED_DIR


def shipped_segmenter_weights(preset: str = "cpu") -> Path:
    """Path of the shipped segmenter checkpoint of ``preset`` (it may not exist for every
    preset)."""
    return CHECKPOINT_DIR / f"segmenter_{preset}.safetensors"


def load_segmenter(weights: str | Path | None = None, preset: str = "cpu") -> SemanticSegmenter:
    """The segmenter in ``weights`` (default: the shipped one of ``preset``), in eval mode.

    Raises ``CheckpointError`` naming the file when it is missing, corrupt, of another kind or
    does not match the config on its card.
    """
    path = resolve_checkpoint(
        weights,
        shipped_segmenter_weights(preset),
        "segmenter",
        f"dreamwalker train segmenter --preset {preset}",
    )
    config = card_config(path, read_card(path, KIND), SegmenterConfig)
    model = SemanticSegmenter(config)
    load_weights(path, model)
    return model.eval()


__all__ = ["KIND", "load_segmenter", "shipped_segmenter_weights"]
