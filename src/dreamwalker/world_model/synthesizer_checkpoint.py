"""Load a trained scene synthesizer: the shipped one by default, or any checkpoint written by
``dreamwalker train synthesizer``.

Shipped checkpoints live in the package's ``checkpoints/`` folder as ``synthesizer_PRESET``
(``.safetensors`` weights + ``.json`` card, made by the command in the card).
"""

from __future__ import annotations

from pathlib import Path

from ..checkpoint_io import card_config, load_weights, read_card, resolve_checkpoint
from ..perception.waypoint_checkpoint import CHECKPOINT_DIR
from .synthesizer import SceneSynthesizer, SynthesizerConfig

KIND = "scene_synthesizer"
"""The card kind of a scene synthesizer checkpoint."""


def shipped_synthesizer_weights(preset: str = "cpu") -> Path:
    """Path of the shipped synthesizer checkpoint of ``preset`` (it may not exist for every
    preset)."""
    return CHECKPOINT_DIR / f"synthesizer_{preset}.safetensors"


def load_synthesizer(weights: str | Path | None = None, preset: str = "cpu") -> SceneSynthesizer:
    """The synthesizer in ``weights`` (default: the shipped one of ``preset``), in eval mode.

    Raises ``CheckpointError`` naming the file when it is missing, corrupt, of another kind or
    does not match the config on its card.
    """
    path = resolve_checkpoint(
        weights,
        shipped_synthesizer_weights(preset),
        "synthesizer",
        f"dreamwalker train synthesizer --preset {preset}",
    )
    config = card_config(path, read_card(path, KIND), SynthesizerConfig)
    model = SceneSynthesizer(config)
    load_weights(path, model)
    return model.eval()


__all__ = ["load_synthesizer", "shipped_synthesizer_weights"]
