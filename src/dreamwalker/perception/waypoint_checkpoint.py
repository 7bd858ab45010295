"""Load a trained waypoint predictor: the shipped one by default, or any checkpoint written by
``dreamwalker train waypoints``.

Shipped checkpoints live in the package's ``checkpoints/`` folder as ``waypoints_PRESET``
(``.safetensors`` weights + ``.json`` card, made by the command in the card).
"""

from __future__ import annotations

from pathlib import Path

from ..checkpoint_io import SHIPPED_DIR, card_config, load_weights, read_card, resolve_checkpoint
from .waypoints import WaypointPredictor, WaypointPredictorConfig

KIND = "waypoint_predictor"
CHECKPOINT_DIR = SHIPPED_DIR


def shipped_waypoint_weights(preset: str = "cpu") -> Path:
    """Path of the shipped waypoint checkpoint of ``preset`` (it may not exist for every preset)."""
    return CHECKPOINT_DIR / f"waypoints_{preset}.safetensors"


def load_waypoint_predictor(
    weights: str | Path | None = None, preset: str = "cpu"
) -> WaypointPredictor:
    """The predictor in ``weights`` (default: the shipped one of ``preset``), in eval mode.

    Raises ``CheckpointError`` naming the file when it is missing, corrupt, of another kind or does
    not match the config on its card.
    """
    path = resolve_checkpoint(
        weights,
        shipped_waypoint_weights(preset),
        "waypoint",
        f"dreamwalker train waypoints --preset {preset}",
    )
    config = card_config(path, read_card(path, KIND), WaypointPredictorConfig)
    model = WaypointPredictor(config)
    load_weights(path, model)
    return model.eval()


__all__ = ["CHECKPOINT_DIR", "load_waypoint_predictor", "shipped_waypoint_weights"]
