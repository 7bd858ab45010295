"""Checkpoints: a ``.safetensors`` file of weights beside a ``.json`` card.

The card holds what is needed to rebuild and to trust the weights: ``kind`` (which model),
``config`` (the model's config as a dict), ``data`` (seeds and sizes of the training data),
``metrics``, ``command`` (the command that made it), ``created``, ``git`` and ``machine`` (the
floating-point code paths it was trained on, ``dreamwalker.machine``). Writing lives
here; reading (``read_card``, ``load_weights``, ``resolve_checkpoint``, ``card_config``) lives in
the neutral ``dreamwalker.checkpoint_io`` and is re-exported here, so that inference never has
to import training code. Loading never unpickles anything; every way a checkpoint can be bad is
a ``CheckpointError`` naming the file.
"""

from __future__ import annotations

import datetime
import json
import subprocess
from dataclasses import asdict
from pathlib import Path
from typing import Any

from safetensors.torch import save_file
from torch import nn

from ..checkpoint_io import card_config, card_path, load_weights, read_card, resolve_checkpoint
from ..machine import machine_fingerprint
from ..paths import atomic_write_bytes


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
    full.setdefault("machine", machine_fingerprint())
    atomic_write_bytes(
        card_path(weights), (json.dumps(full, indent=2, sort_keys=True) + "\n").encode()
    )
    return weights


def save_trained(
    weights: Path,
    model: nn.Module,
    kind: str,
    training: Any,
    data: dict[str, Any],
    metrics: dict[str, Any],
    history: list[dict[str, float]],
    command: str,
    **extra: Any,
) -> Path:
    """``save_checkpoint`` with the card every trainer writes: ``kind``, the model's
    ``config`` (``training.model``), the whole ``training`` config, ``data``, ``metrics``,
    ``history``, ``command`` and any ``extra`` fields."""
    card = {
        "kind": kind,
        "config": asdict(training.model),
        "training": asdict(training),
        "data": data,
        "metrics": metrics,
        "history": history,
        "command": command,
        **extra,
    }
    return save_checkpoint(weights, model, card)


__all__ = [
    "card_config",
    "card_path",
    "git_revision",
    "load_weights",
    "read_card",
    "resolve_checkpoint",
    "save_checkpoint",
    "save_trained",
]
