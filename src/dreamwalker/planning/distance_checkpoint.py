"""Load a trained distance function ``F_d``: the shipped one by default, or any checkpoint written
by ``dreamwalker train distance``.

Shipped checkpoints live in the package's ``checkpoints/`` folder as ``distance_PRESET``
(``.safetensors`` weights + ``.json`` card with the config, the vocabulary and the command that
made them).
"""

from __future__ import annotations

from pathlib import Path

from ..checkpoint_io import from_dict, load_weights, read_card, resolve_checkpoint
from ..data.schema import Vocabulary
from ..errors import CheckpointError
from ..perception.waypoint_checkpoint import CHECKPOINT_DIR
from .distance_model import DistanceFunction, DistanceFunctionConfig

KIND = "distance_function"


def shipped_distance_weights(preset: str = "cpu") -> Path:
    """Path of the shipped ``F_d`` checkpoint of ``preset`` (it may not exist for every preset)."""
    return CHECKPOINT_DIR / f"distance_{preset}.safetensors"


def load_distance_function(
    weights: str | Path | None = None, preset: str = "cpu"
) -> DistanceFunction:
    """The ``F_d`` in ``weights`` (default: the shipped one of ``preset``), in eval mode.

    Raises ``CheckpointError`` naming the file when it is missing, corrupt, of another kind or
    does not match the config, vocabulary or feature width on its card."""
    path = resolve_checkpoint(
        weights,
        shipped_distance_weights(preset),
        "distance-function",
        f"dreamwalker train distance --preset {preset}",
    )
    card = read_card(path, KIND)
    for name in ("config", "vocabulary", "feature_dim"):
        if name not in card:
            raise CheckpointError(f"{path}: the card has no field {name!r}")
    try:
        config = from_dict(DistanceFunctionConfig, card["config"])
        vocab = Vocabulary(word_list=tuple(str(w) for w in card["vocabulary"]))
        feature_dim = int(card["feature_dim"])
        model = DistanceFunction(config, vocab, feature_dim, glove=False)
    except (TypeError, ValueError) as error:
        raise CheckpointError(f"{path}: field 'config': {error}") from None
    load_weights(path, model)
    return model.eval()


__all__ = ["KIND", "load_distance_function", "shipped_distance_weights"]
