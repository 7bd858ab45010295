"""The small training loop every learned part shares: epochs of minibatches with AdamW and
gradient clipping, an evaluation after each epoch, and a resumable run folder.

A run folder holds ``state.pt`` (model, optimizer, epoch and history — tensors and plain Python
values only, read back with ``torch.load(weights_only=True)``) and ``history.jsonl`` (one JSON line
per finished epoch). Starting again in the same folder continues after the last finished epoch;
with the same seed the result equals an uninterrupted run (the shuffling generator is re-seeded
per epoch from ``(seed, epoch)``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import torch
from torch import nn

from ..errors import CheckpointError
from ..training_configs import OptimConfig


def epoch_generator(seed: int, epoch: int) -> torch.Generator:
    """The shuffling generator of one epoch (independent of what ran before it)."""
    return torch.Generator().manual_seed(int(seed) * 1_000_003 + int(epoch))


def train(
    model: nn.Module,
    optim: OptimConfig,
    batches: Callable[[torch.Generator], Iterable[Any]],
    loss_fn: Callable[[nn.Module, Any], torch.Tensor],
    run_dir: Path | None = None,
    evaluate: Callable[[nn.Module], dict[str, float]] | None = None,
    on_step: Callable[[int, int, float], None] | None = None,
    steps_per_epoch: int | None = None,
) -> list[dict[str, float]]:
    """Train ``model`` in place for ``optim.epochs`` epochs; return the per-epoch history.

    ``batches(generator)`` yields one epoch of minibatches; ``loss_fn(model, batch)`` returns the
    scalar loss; ``evaluate(model)`` (called in eval mode after each epoch) returns metrics that
    join the history. ``on_step(epoch, step, loss)`` reports progress. With ``run_dir`` the state
    is saved after every epoch and a rerun resumes.
    """
    optimizer = torch.optim.AdamW(
        model.parameters(), lr=optim.learning_rate, weight_decay=optim.weight_decay
    )
    total_steps = (steps_per_epoch or 1) * optim.epochs
    scheduler = torch.optim.lr_scheduler.LambdaLR(
        optimizer,
        lambda step: 0.5 * (1.0 + math.cos(math.pi * min(step / max(total_steps, 1), 1.0))),
    )
    history: list[dict[str, float]] = []
    start_epoch = 0
    state_path = None if run_dir is None else Path(run_dir) / "state.pt"
    if state_path is not None and state_path.is_file():
        try:
            state = torch.load(state_path, weights_only=True)
            model.load_state_dict(state["model"])
            optimizer.load_state_dict(state["optimizer"])
            scheduler.load_state_dict(state["scheduler"])
            history = list(state["history"])
            start_epoch = int(state["epoch"])
        except (RuntimeError, KeyError, ValueError, OSError) as error:
            raise CheckpointError(
                f"{state_path}: cannot resume from this training state ({error}); delete it to "
                "start over"
            ) from None
    for epoch in range(start_epoch, optim.epochs):
        torch.manual_seed(optim.seed * 7919 + epoch)
        model.train()
        losses = []
        for step, batch in enumerate(batches(epoch_generator(optim.seed, epoch))):
            loss = loss_fn(model, batch)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            nn.utils.clip_grad_norm_(model.parameters(), optim.grad_clip)
            optimizer.step()
            scheduler.step()
            losses.append(float(loss.detach()))
            if on_step:
                on_step(epoch, step, losses[-1])
        record: dict[str, float] = {
            "epoch": epoch + 1,
            "train_loss": sum(losses) / max(len(losses), 1),
        }
        if evaluate is not None:
            model.eval()
            record.update(evaluate(model))
        history.append(record)
        if run_dir is not None:
            _save_state(Path(run_dir), model, optimizer, scheduler, epoch + 1, history)
    model.eval()
    return history


def _save_state(run_dir: Path, model, optimizer, scheduler, epoch: int, history) -> None:
    run_dir.mkdir(parents=True, exist_ok=True)
    state = {
        "model": model.state_dict(),
        "optimizer": optimizer.state_dict(),
        "scheduler": scheduler.state_dict(),
        "epoch": epoch,
        "history": history,
    }
    temporary = run_dir / "state.pt.tmp"
    torch.save(state, temporary)
    temporary.replace(run_dir / "state.pt")
    with open(run_dir / "history.jsonl", "w") as f:
        for record in history:
            f.write(json.dumps(record, sort_keys=True) + "\n")


__all__ = ["OptimConfig", "epoch_generator", "train"]
