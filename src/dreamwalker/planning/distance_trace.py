"""What ``F_d`` said at each decision, kept by the agents that use it, for scoring afterwards.

At every decision a ``DistanceTrace`` holds, for every node of the agent's real graph, its world
``(x, z)``, whether it is visited, ``F_d`` and (with a stop head) ``P(d < 3 m)``; the node the
agent stands on; its **siblings** (the selectable candidates next to it, among which a move is
chosen); and, for Dreamwalker, the **imagined** nodes of the search's first level: each
candidate the root imagined walking to, with the ``F_d`` it got once its imagined panorama was
in the graph.

The agent never learns how right it was: the true distances are added by the scorer
(``evaluation.distance_probe``), which holds the goal, after the episode.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..world_model.graph import EnvironmentGraph


def _rounded(values: np.ndarray | None, digits: int) -> list[float] | None:
    if values is None:
        return None
    return [round(float(v), digits) for v in np.asarray(values, dtype=np.float64)]


@dataclass
class DistanceTrace:
    """One decision's ``F_d`` over the agent's graph (see the module docstring).

    xz: ``[N, 2]`` world metres; visited: ``[N]`` bool; distances / stop: ``[N]`` metres /
    probabilities (``stop`` None without a stop head); current: node id; siblings: node ids;
    imagined_*: the same for the search's imagined first-level nodes ``[M]``; chosen,
    chosen_stop: the decision; root: the search's root statistics (Dreamwalker).
    """

    xz: np.ndarray
    visited: np.ndarray
    distances: np.ndarray
    stop: np.ndarray | None
    current: int
    siblings: list[int]
    imagined_xz: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    imagined_distances: np.ndarray = field(default_factory=lambda: np.zeros(0))
    imagined_stop: np.ndarray | None = None
    chosen: int | None = None
    """The node the decision went to (set by the decision loop)."""
    chosen_stop: bool = False
    """Whether it went there to stop."""
    root: list[dict[str, Any]] | None = None
    """Dreamwalker: the search's root actions, ``{"node", "stop", "q", "n", "reward"}`` each
    (a stop's ``q`` is its known value, ``n`` 0)."""

    @staticmethod
    def of_graph(
        graph: EnvironmentGraph,
        distances: np.ndarray,
        stop: np.ndarray | None,
        siblings: list[int],
    ) -> DistanceTrace:
        """The trace of a real graph with its ``F_d`` (and stop probabilities)."""
        xz = np.array([graph.world_position(n) for n in range(graph.num_nodes)]).reshape(-1, 2)
        return DistanceTrace(
            xz,
            np.asarray(graph.visited_mask, dtype=bool).copy(),
            np.asarray(distances, dtype=np.float64).copy(),
            None if stop is None else np.asarray(stop, dtype=np.float64).copy(),
            int(graph.current),
            [int(s) for s in siblings],
        )

    def to_json(self) -> dict[str, Any]:
        """Plain JSON (distances to cm, probabilities to 1e-3, positions to mm)."""
        return {
            "xz": np.round(self.xz, 3).tolist(),
            "visited": [int(v) for v in self.visited],
            "fd": _rounded(self.distances, 2),
            "stop": _rounded(self.stop, 3),
            "current": self.current,
            "siblings": self.siblings,
            "imagined_xz": np.round(self.imagined_xz, 3).tolist(),
            "imagined_fd": _rounded(self.imagined_distances, 2),
            "imagined_stop": _rounded(self.imagined_stop, 3),
            "chosen": self.chosen,
            "chosen_stop": self.chosen_stop,
            "root": self.root,
        }


__all__ = ["DistanceTrace"]
