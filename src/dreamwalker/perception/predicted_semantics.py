"""Predicted semantics in place of the renderer's: what a non-privileged agent may see.

The renderer's ``semantic`` channel is ground truth, which the paper's agent does not have: it
predicts semantics from RGB-D (§3.1, RedNet). ``PredictedSemanticsEnv`` wraps any
``protocols.NavigationEnv`` so that every observation it returns (from ``reset`` and ``step``)
answers ``obs["semantic"]`` with the segmenter's prediction from ``obs["rgb"]`` and
``obs["depth"]``; agents read the same key as before and need no change. The prediction is made
on the first read of ``semantic`` and kept, and nothing is computed (or rendered) for an
observation whose images are never read. Every other key, and every other attribute of the
environment, passes through unchanged.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..data.schema import Episode
from ..protocols import NavigationEnv, StepResult
from .segmenter import SemanticSegmenter, predict_panorama

Segment = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""``segment(rgb [12, H, W, 3] uint8, depth [12, H, W] float32 metres) -> [12, H, W] int16``."""


def segmenter_function(model: SemanticSegmenter) -> Segment:
    """``predict_panorama`` bound to ``model`` (put in eval mode)."""
    model.eval()

    def segment(rgb: np.ndarray, depth: np.ndarray) -> np.ndarray:
        return predict_panorama(model, rgb, depth)

    return segment


class PredictedSemanticsObservations(Mapping):
    """An observation mapping whose ``semantic`` is predicted from its ``rgb`` and ``depth``.

    Same keys as the wrapped mapping (``protocols``); ``semantic`` is ``[12, H, W]`` int16 class
    ids (``world.semantics``), computed by ``segment`` once, on first read.
    """

    def __init__(self, observations: Mapping[str, Any], segment: Segment):
        self._observations = observations
        self._segment = segment
        self._semantic: np.ndarray | None = None

    @property
    def predicted(self) -> bool:
        """Whether the semantics have been predicted yet."""
        return self._semantic is not None

    def __getitem__(self, key: str) -> Any:
        if key != "semantic":
            return self._observations[key]
        if self._semantic is None:
            rgb = np.asarray(self._observations["rgb"])
            depth = np.asarray(self._observations["depth"], dtype=np.float32)
            semantic = np.asarray(self._segment(rgb, depth), dtype=np.int16)
            if semantic.shape != depth.shape:
                raise ValueError(
                    f"segmenter returned semantics of shape {semantic.shape} for views of shape "
                    f"{depth.shape}"
                )
            self._semantic = semantic
        return self._semantic

    def __iter__(self) -> Iterator[str]:
        return iter(self._observations)

    def __len__(self) -> int:
        return len(self._observations)


class PredictedSemanticsEnv:
    """A ``NavigationEnv`` whose observations carry predicted, not true, semantics.

    Args:
        env: the environment to wrap (its other attributes are reached through this one).
        segment: the segmenter as a function (``segmenter_function``), or a ``SemanticSegmenter``.
    """

    def __init__(self, env: NavigationEnv, segment: Segment | SemanticSegmenter):
        self.env = env
        self.segment = (
            segmenter_function(segment) if isinstance(segment, SemanticSegmenter) else segment
        )

    def reset(self, episode: Episode) -> PredictedSemanticsObservations:
        return PredictedSemanticsObservations(self.env.reset(episode), self.segment)

    def step(self, action: int) -> StepResult:
        result = self.env.step(action)
        wrapped = PredictedSemanticsObservations(result.observations, self.segment)
        return replace(result, observations=wrapped)

    def __getattr__(self, name: str) -> Any:
        # Only called for names this wrapper lacks: episode_over, position, heading, trajectory,
        # geodesic_distance and whatever else the wrapped environment offers.
        if name == "env":
            raise AttributeError(name)
        return getattr(self.env, name)


def predicted_semantics_env(
    env: NavigationEnv, weights: str | Path | None = None, preset: str = "cpu"
) -> PredictedSemanticsEnv:
    """``env`` wrapped with the segmenter in ``weights`` (default: the shipped one of
    ``preset``)."""
    from ..checkpoint_kinds import load

    return PredictedSemanticsEnv(env, load("segmenter", weights, preset))


__all__ = [
    "PredictedSemanticsEnv",
    "PredictedSemanticsObservations",
    "Segment",
    "predicted_semantics_env",
    "segmenter_function",
]
