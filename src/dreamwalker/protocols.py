"""The two small boundaries every agent and environment meet at.

``NavigationEnv`` is what an agent's runner sees of a world: the procedural ``world.env.VLNCEEnv``
satisfies it, and so can a wrapper around Habitat's VLN-CE environment (see ``docs/habitat.md``
for the field mapping). ``Agent`` is what the evaluation runner drives.

Observations are a mapping with these keys (DESIGN.md, "Panorama"):

- ``rgb``: ``[12, H, W, 3]`` uint8; view ``k`` is centred ``k * 30 deg`` clockwise of the heading.
- ``depth``: ``[12, H, W]`` float32 metres, 0 where nothing is hit within the range (10 m).
- ``semantic``: ``[12, H, W]`` int16 class ids (``world.semantics``).
- ``instruction``: ``{"text": str, "tokens": [200] int64}``.
- ``pose``: ``{"position": [3] float64 metres, "heading": float rad}`` in the scene frame.

Images are rendered only when read, so a caller that never looks costs no ray casting.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .data.schema import Episode
from .world.task import StepResult as StepResult


@runtime_checkable
class NavigationEnv(Protocol):
    """A VLN-CE environment: one episode at a time, the four low-level actions, 500-action cap."""

    def reset(self, episode: Episode) -> Mapping[str, Any]:
        """Start ``episode``: place the agent at its start pose and return the first observations."""
        ...

    def step(self, action: int) -> StepResult:
        """Apply one low-level action (0 STOP, 1 MOVE_FORWARD, 2 TURN_LEFT, 3 TURN_RIGHT)."""
        ...

    @property
    def episode_over(self) -> bool: ...

    @property
    def position(self) -> np.ndarray:
        """Agent position ``[3]`` metres (y at the floor)."""
        ...

    @property
    def heading(self) -> float:
        """Agent heading in radians (0 faces -z, left turns increase it)."""
        ...

    def trajectory(self) -> np.ndarray:
        """Positions ``[T, 3]``: the start and the position after every action so far."""
        ...

    def geodesic_distance(self, a: np.ndarray, b: np.ndarray) -> float:
        """Shortest walkable distance in metres between two points (``inf`` if unreachable).

        An oracle for metrics and privileged baselines only; agents proper never call it.
        """
        ...


class Agent(Protocol):
    """An agent the runner can drive over episodes."""

    def reset(self, episode: Episode) -> None:
        """Begin a new episode. Agents may read the instruction; only privileged (oracle)
        agents may read the goal or reference path."""
        ...

    def act(self, observations: Mapping[str, Any]) -> int:
        """Return the next low-level action id."""
        ...
