"""The paper's Fig. 3 probe: how good would planning be with a better distance function?

``TrueDistanceMix`` replaces ``F_d``'s estimate of a graph node by the node's true geodesic
distance to the goal with probability ``fraction`` (0: the learned ``F_d``; 1: a perfect
distance function). The draw is made per place, not per call: a node at the same spot (to the
centimetre) is always either replaced or not, in every state of a search and in every
decision, so the search sees one consistent distance function. It is keyed by a hash of
``(seed, x, z)``, deterministic across runs and processes. An oracle (it reads the goal and the
simulator's geodesics); an ablation only.

With ``stop_radius_m`` set (the agent's default), ``stops`` also replaces a replaced node's stop
probability ``P(d < r)`` by the truth, 1 or 0: a true distance is a distribution with all its
mass at one point, so "true distances in place of ``F_d``" replaces its stop head too. Without
it (the probe before 2026-12-22), true distances steer the moves while the learned head decides
every stop.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Callable

import numpy as np

from ..world_model.graph import EnvironmentGraph


class TrueDistanceMix:
    """``mix(graph, estimates [N]) -> [N]`` metres (see the module docstring).

    Args:
        fraction: probability in [0, 1] that a node's estimate is replaced.
        true_distance: ``(graph, node) -> geodesic metres to the goal`` (``inf`` off the
            navigable area: the estimate is then kept).
        seed: seeds the per-place draw.
        stop_radius_m: replace the stop probabilities of replaced nodes too (see the module
            docstring); None keeps the learned ones.
    """

    def __init__(
        self,
        fraction: float,
        true_distance: Callable[[EnvironmentGraph, int], float],
        seed: int = 0,
        stop_radius_m: float | None = None,
    ):
        if not 0.0 <= fraction <= 1.0:
            raise ValueError(f"the true-distance fraction must be in [0, 1], got {fraction}")
        self.fraction = float(fraction)
        self.true_distance = true_distance
        self.seed = int(seed)
        self.stop_radius_m = stop_radius_m
        self._known: dict[tuple[float, float], float] = {}

    def truth(self, graph: EnvironmentGraph, node: int) -> float:
        """The true distance (m) of ``node``, asked once per exact position."""
        x, z = (float(v) for v in graph.world_position(node))
        if (x, z) not in self._known:
            self._known[(x, z)] = float(self.true_distance(graph, node))
        return self._known[(x, z)]

    def replaced(self, xz) -> bool:
        """Whether the estimate at world point ``xz [2]`` (m) is replaced."""
        if self.fraction <= 0.0:
            return False
        if self.fraction >= 1.0:
            return True
        x, z = (int(round(float(v) * 100.0)) for v in xz)
        draw = zlib.crc32(f"{self.seed}:{x}:{z}".encode()) / 2.0**32
        return draw < self.fraction

    def __call__(self, graph: EnvironmentGraph, estimates: np.ndarray) -> np.ndarray:
        mixed = np.array(estimates, dtype=np.float64, copy=True)
        for node in range(graph.num_nodes):
            if self.replaced(graph.world_position(node)):
                true = self.truth(graph, node)
                if math.isfinite(true):
                    mixed[node] = true
        return mixed

    def stops(self, graph: EnvironmentGraph, probabilities: np.ndarray) -> np.ndarray:
        """``probabilities [N]`` with each replaced node's set to whether its true distance is
        below ``stop_radius_m`` (unchanged without a radius)."""
        mixed = np.array(probabilities, dtype=np.float64, copy=True)
        if self.stop_radius_m is None:
            return mixed
        for node in range(graph.num_nodes):
            if self.replaced(graph.world_position(node)):
                true = self.truth(graph, node)
                if math.isfinite(true):
                    mixed[node] = 1.0 if true < self.stop_radius_m else 0.0
        return mixed


__all__ = ["TrueDistanceMix"]
