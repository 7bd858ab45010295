"""Switching a torch module to eval mode for a block, and back."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from torch import nn


@contextmanager
def eval_mode(module: nn.Module) -> Iterator[nn.Module]:
    """Run the block with ``module`` in eval mode and restore training mode after, if it was
    on. A module already in eval mode is left alone: ``Module.eval`` walks every submodule,
    and the planner asks ``F_d`` for distances hundreds of times a decision."""
    if not module.training:
        yield module
        return
    module.eval()
    try:
        yield module
    finally:
        module.train(True)


__all__ = ["eval_mode"]
