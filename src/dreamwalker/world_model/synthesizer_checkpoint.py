"""Load a trained scene synthesizer: the shipped one by default, or any checkpoint written by
``dreamwalker train synthesizer``.

Shipped checkpoints live in the package's ``checkpoints/`` folder as ``synthesizer_PRESET``
(``.safetensors`` weights + ``.json`` card, made by the command in the card).
"""

from __future__ import annotations

from pathlib import Path

from ..config import from_dict
from ..errors import CheckpointError
from ..perception.waypoint_checkpoint import CHECKPOINT_DIR
from ..training.checkpoint import load_weights, read_card
from ..training.synthesizer import KIND
from .synthesizer import SceneSynthesizer, SynthesizerConfig


def shipped_synthesizer_weights(preset: str = "cpu") -> Path:
    """Path of the shipped synthesizer checkpoint of ``preset`` (it may not exist for every
    preset)."""
    return CHECKPOINT_DIR / f"synthesizer_{preset}.safetensors"


def load_synthesizer(weights: str | Path | None = None, preset: str = "cpu") -> SceneSynthesizer:
    """The synthesizer in ``weights`` (default: the shipped one of ``preset``), in eval mode.

    Raises ``CheckpointError`` naming the file when it is missing, corrupt, of another kind or
    does not match the config on its card.
    """
    path = Path(weights) if weights is not None else shipped_synthesizer_weights(preset)
    if not path.is_file():
        hint = (
            ""
            if weights is not None
            else f" (train one with `dreamwalker train synthesizer --preset {preset}`)"
        )
        raise CheckpointError(f"{path}: synthesizer checkpoint not found{hint}")
    card = read_card(path, KIND)
    try:
        config = from_dict(SynthesizerConfig, card["config"])
    except (TypeError, ValueError) as error:
        raise CheckpointError(f"{path}: field 'config': {error}") from None
    model = SceneSynthesizer(config)
    load_weights(path, model)
    return model.eval()


__all__ = ["load_synthesizer", "shipped_synthesizer_weights"]
