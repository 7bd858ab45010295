"""Checkpoints: a ``.safetensors`` file of weights beside a ``.json`` card.

The card holds what is needed to rebuild and to trust the weights: ``kind`` (which model),
``config`` (the model's config as a dict), ``data`` (seeds and sizes of the training data),
``metrics``, ``command`` (the command that made it), ``created``, ``git``, ``machine`` (the
floating-point code paths it was trained on, ``dreamwalker.machine``) and ``weights_sha256``
(the SHA-256 of the weights file, checked at every load). Writing lives here; reading
(``read_card``, ``load_weights``, ``card_config``) lives in the neutral
``dreamwalker.checkpoint_io`` (finding and loading a kind's checkpoint in
``dreamwalker.checkpoint_kinds``) and is re-exported here, so that inference never has to
import training code. Loading never unpickles anything; every way a checkpoint can be bad is
a ``CheckpointError`` naming the file.

``python -m dreamwalker.training.checkpoint FILE.safetensors ...`` adds ``weights_sha256`` to
cards written before cards had it (``add_weights_digest``), changing nothing else in them.
The shipped cards got theirs that way.
"""

from __future__ import annotations

import datetime
import json
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any

from safetensors.torch import save_file
from torch import nn

from ..checkpoint_io import (
    DIGEST_FIELD,
    card_config,
    card_path,
    file_digest,
    load_weights,
    read_card,
)
from ..errors import CheckpointError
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
    ``created``, ``git``, ``machine`` and the weights' ``weights_sha256``, which replaces any
    the given card holds). Both files are written atomically. Returns ``weights``."""
    weights = Path(weights)
    weights.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    temporary = weights.with_suffix(".safetensors.tmp")
    save_file(state, str(temporary))
    temporary.chmod(0o644)
    digest = file_digest(temporary)
    temporary.replace(weights)
    full = dict(card)
    full[DIGEST_FIELD] = digest
    full.setdefault(
        "created", datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    )
    full.setdefault("git", git_revision())
    full.setdefault("machine", machine_fingerprint())
    atomic_write_bytes(
        card_path(weights), (json.dumps(full, indent=2, sort_keys=True) + "\n").encode()
    )
    return weights


def add_weights_digest(weights: Path) -> str:
    """Add ``weights_sha256`` (of ``weights`` as it is now) to the card beside ``weights`` when
    the card has none, laying the card out as ``save_checkpoint`` does (so a card it wrote
    changes by that one field); returns the digest. A card that records another digest is a
    ``CheckpointError`` and is never overwritten; one that records this digest is left alone."""
    weights = Path(weights)
    path = card_path(weights)
    try:
        text = path.read_text()
        card = json.loads(text)
    except (OSError, ValueError) as error:
        raise CheckpointError(f"{path}: not a readable checkpoint card ({error})") from None
    if not isinstance(card, dict) or "kind" not in card:
        raise CheckpointError(f"{path}: not a checkpoint card (no field 'kind')")
    digest = file_digest(weights)
    if card.get(DIGEST_FIELD) not in (None, digest):
        raise CheckpointError(
            f"{weights}: the weights do not match their card {path.name}; its {DIGEST_FIELD} "
            "is left as it is"
        )
    if DIGEST_FIELD not in card:
        card[DIGEST_FIELD] = digest
        ending = "\n" if text.endswith("\n") else ""
        atomic_write_bytes(path, (json.dumps(card, indent=2, sort_keys=True) + ending).encode())
    return digest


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
    "add_weights_digest",
    "read_card",
    "save_checkpoint",
    "save_trained",
]


if __name__ == "__main__":  # pragma: no cover - exercised through add_weights_digest
    for name in sys.argv[1:]:
        print(f"{name}: weights_sha256 {add_weights_digest(Path(name))}")
