"""Checkpoints: a ``.safetensors`` file of weights beside a ``.json`` card.

The card holds what is needed to rebuild and to trust the weights: ``kind`` (which model),
``config`` (the model's config as a dict), ``data`` (seeds and sizes of the training data),
``metrics``, ``command`` (the command that made it), ``created`` and ``git``. Loading never
unpickles anything: safetensors holds plain tensors and the card is JSON. Every way a checkpoint
can be bad (missing, truncated, not safetensors, tensors missing or of the wrong shape, a card of
another kind) is a ``CheckpointError`` naming the file.
"""

from __future__ import annotations

import datetime
import json
import subprocess
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file
from torch import nn

from ..errors import CheckpointError
from ..paths import atomic_write_bytes


def card_path(weights: Path) -> Path:
    """The card beside ``weights``: ``name.safetensors`` -> ``name.json``."""
    return Path(weights).with_suffix(".json")


def git_revision(folder: Path | None = None) -> str | None:
    """The current git commit of the source tree, or ``None`` outside a checkout."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=folder or Path(__file__).parent,
            capture_output=True,
            text=True,
            timeout=5,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    return out.stdout.strip() or None


def save_checkpoint(weights: Path, model: nn.Module, card: dict[str, Any]) -> Path:
    """Write ``model``'s state dict to ``weights`` (safetensors) and ``card`` beside it (adding
    ``created`` and ``git``). Both files are written atomically. Returns ``weights``."""
    weights = Path(weights)
    weights.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    temporary = weights.with_suffix(".safetensors.tmp")
    save_file(state, str(temporary))
    temporary.chmod(0o644)
    temporary.replace(weights)
    full = dict(card)
    full.setdefault(
        "created", datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    )
    full.setdefault("git", git_revision())
    atomic_write_bytes(
        card_path(weights), (json.dumps(full, indent=2, sort_keys=True) + "\n").encode()
    )
    return weights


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


def resolve_checkpoint(
    weights: str | Path | None, shipped: Path, what: str, train_command: str
) -> Path:
    """``weights``, or the ``shipped`` checkpoint when it is None; a ``CheckpointError`` naming
    the file when it does not exist (for the shipped one, with the command that makes it)."""
    path = Path(weights) if weights is not None else shipped
    if not path.is_file():
        hint = "" if weights is not None else f" (train one with `{train_command}`)"
        raise CheckpointError(f"{path}: {what} checkpoint not found{hint}")
    return path


def card_config(path: Path, card: dict[str, Any], config_class):
    """The card's ``config`` rebuilt as ``config_class``; a ``CheckpointError`` naming the file
    and the field when it does not fit."""
    from ..config import from_dict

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


__all__ = [
    "card_config",
    "card_path",
    "git_revision",
    "load_weights",
    "read_card",
    "resolve_checkpoint",
    "save_checkpoint",
]
