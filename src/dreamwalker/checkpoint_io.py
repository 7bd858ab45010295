"""Reading checkpoints and rebuilding configs, with nothing from training: what inference needs.

A checkpoint is a ``.safetensors`` file of weights beside a ``.json`` card (written by
``training.checkpoint.save_checkpoint``). Loading never unpickles anything: safetensors holds
plain tensors and the card is JSON. Every way a checkpoint can be bad (missing, truncated, not
safetensors, tensors missing or of the wrong shape, a card of another kind, weights that are
not the bytes their card records) is a ``CheckpointError`` naming the file. ``from_dict``
rebuilds a config dataclass from JSON.

Every card written since cards carried it has ``weights_sha256``, the SHA-256 of its weights
file, which ``check_weights_digest`` compares with the file's bytes. A card without it (a
checkpoint saved before then) still loads, with an ``UnverifiedCheckpointWarning`` saying how
to add the digest (``python -m dreamwalker.training.checkpoint FILE.safetensors``): refusing
it would break every older checkpoint a user holds, and such a card promised nothing.

Finding a kind's checkpoint (shipped or given) and loading it is ``checkpoint_kinds``, which
reads through here and so loads every model without importing training code;
``training.checkpoint`` re-exports the reading names.
"""

from __future__ import annotations

import hashlib
import json
import typing
import warnings
from dataclasses import fields, is_dataclass
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file
from torch import nn

from .errors import CheckpointError, UnverifiedCheckpointWarning

SHIPPED_DIR = Path(__file__).resolve().parent / "checkpoints"
"""The package's folder of shipped checkpoints."""

DIGEST_FIELD = "weights_sha256"
"""The card field holding the SHA-256 (hex) of the weights file beside it."""


def checkpoint_path(weights: str | Path) -> Path:
    """The file a checkpoint setting names: a bare name (no folder, no suffix, such as
    ``distance_cpu_imagined``) is the shipped checkpoint of that name in ``SHIPPED_DIR``;
    anything else is a path. Configs name shipped checkpoints this way, so a results folder's
    config holds no machine's absolute path."""
    text = str(weights)
    if isinstance(weights, str) and "/" not in text and "\\" not in text and "." not in text:
        return SHIPPED_DIR / f"{text}.safetensors"
    return Path(weights)


def portable_name(path: str | Path) -> str:
    """How a card or a generated page names a checkpoint file: a shipped one by its bare name
    (``waypoints_cpu``, which ``checkpoint_path`` reads back), a file under the working folder
    by its relative path, anything else by its absolute path. No machine's home or checkout
    folder ends up in what is committed."""
    resolved = Path(path).resolve()
    if resolved.parent == SHIPPED_DIR and resolved.suffix == ".safetensors":
        return resolved.stem
    try:
        return str(resolved.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(resolved)


def file_digest(path: Path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def card_path(weights: Path) -> Path:
    """The card beside ``weights``: ``name.safetensors`` -> ``name.json``."""
    return Path(weights).with_suffix(".json")


def read_card(weights: Path, kind: str) -> dict[str, Any]:
    """The card of ``weights``; a ``CheckpointError`` if it is missing, not JSON or of another
    ``kind``."""
    path = card_path(weights)
    if not path.is_file():
        raise CheckpointError(
            f"{path}: checkpoint card not found (expected beside {Path(weights).name})"
        )
    try:
        card = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise CheckpointError(f"{path}: the checkpoint card is not valid JSON ({error})") from None
    if not isinstance(card, dict) or card.get("kind") != kind:
        found = card.get("kind") if isinstance(card, dict) else type(card).__name__
        raise CheckpointError(f"{path}: field 'kind': expected {kind!r}, found {found!r}")
    if not isinstance(card.get("config"), dict):
        raise CheckpointError(f"{path}: field 'config': missing or not an object")
    return card


def check_weights_digest(weights: Path, card: dict[str, Any]) -> str:
    """The SHA-256 (hex) of ``weights``, checked against the ``weights_sha256`` its ``card``
    records: a one-line ``CheckpointError`` naming the file when they differ (the file was
    changed after it was saved), an ``UnverifiedCheckpointWarning`` when the card records
    none."""
    weights = Path(weights)
    if not weights.is_file():
        raise CheckpointError(f"{weights}: checkpoint not found")
    actual = file_digest(weights)
    expected = card.get(DIGEST_FIELD)
    if expected is None:
        warnings.warn(
            f"{weights}: its card records no {DIGEST_FIELD}, so the weights are not checked "
            f"(add it with `python -m dreamwalker.training.checkpoint {weights}`)",
            UnverifiedCheckpointWarning,
            stacklevel=2,
        )
    elif actual != expected:
        raise CheckpointError(
            f"{weights}: the weights do not match their card {card_path(weights).name} "
            f"(SHA-256 {actual[:16]}, the card records {str(expected)[:16]}); the file changed "
            "after it was saved: restore it or train it again"
        )
    return actual


def card_config(path: Path, card: dict[str, Any], config_class):
    """The card's ``config`` rebuilt as ``config_class``; a ``CheckpointError`` naming the file
    and the field when it does not fit."""
    try:
        return from_dict(config_class, card["config"])
    except (TypeError, ValueError) as error:
        raise CheckpointError(f"{path}: field 'config': {error}") from None


def load_weights(weights: Path, model: nn.Module) -> None:
    """Load ``weights`` into ``model`` strictly; every mismatch is a ``CheckpointError``."""
    weights = Path(weights)
    if not weights.is_file():
        raise CheckpointError(f"{weights}: checkpoint not found")
    try:
        state = load_file(str(weights))
    except (SafetensorError, OSError, ValueError, RuntimeError) as error:
        raise CheckpointError(f"{weights}: not a readable safetensors file ({error})") from None
    expected = model.state_dict()
    missing = sorted(set(expected) - set(state))
    unexpected = sorted(set(state) - set(expected))
    if missing or unexpected:
        raise CheckpointError(
            f"{weights}: tensors do not match the model (missing: {', '.join(missing[:5]) or '-'}; "
            f"unexpected: {', '.join(unexpected[:5]) or '-'})"
        )
    for name, tensor in state.items():
        if tuple(tensor.shape) != tuple(expected[name].shape):
            raise CheckpointError(
                f"{weights}: tensor '{name}' has shape {tuple(tensor.shape)}, the model expects "
                f"{tuple(expected[name].shape)}"
            )
    with torch.no_grad():
        model.load_state_dict(state, strict=True)


def from_dict(cls, data: dict):
    """Rebuild a (nested) config dataclass from ``asdict`` output, e.g. read back from JSON.

    Unknown keys are an error naming the key; missing keys keep their defaults; lists become
    tuples where the field is a tuple.
    """
    hints = typing.get_type_hints(cls)
    names = {f.name for f in fields(cls)}
    unknown = set(data) - names
    if unknown:
        raise ValueError(f"{cls.__name__}: unknown field(s) {', '.join(sorted(unknown))}")
    values = {}
    for name, value in data.items():
        kind = hints[name]
        if is_dataclass(kind) and isinstance(value, dict):
            value = from_dict(kind, value)
        elif typing.get_origin(kind) is tuple and isinstance(value, list):
            value = tuple(tuple(v) if isinstance(v, list) else v for v in value)
        values[name] = value
    return cls(**values)


__all__ = [
    "DIGEST_FIELD",
    "SHIPPED_DIR",
    "card_config",
    "check_weights_digest",
    "checkpoint_path",
    "file_digest",
    "portable_name",
    "card_path",
    "from_dict",
    "load_weights",
    "read_card",
]
