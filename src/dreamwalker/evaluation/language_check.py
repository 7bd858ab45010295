"""The language check: the same episodes with every instruction swapped for another path's.

An agent that reads its instruction must lose most of its success when it gets the wrong one;
one that does not has learned to navigate without it (a bias of the benchmark or a leak in its
inputs). ``swap_instructions`` gives each episode the instruction of a different path in the
**same house** where the house has one (same rooms, same start, a different goal: the strictest
test), else of a path in another house. The swap is deterministic.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from ..data.schema import Episode


def swap_instructions(episodes: Sequence[Episode]) -> list[Episode]:
    """``episodes`` (same order) each with another path's instruction.

    Within a house the episodes are ordered by ``(trajectory_id, episode_id)`` and episode ``j``
    of ``m`` takes the instruction of episode ``(j + m // 2) mod m``, moving on while that one is
    of the same path; a house with a single path takes from the next house instead."""
    by_scene: dict[str, list[int]] = {}
    for i, episode in enumerate(episodes):
        by_scene.setdefault(episode.scene_id, []).append(i)
    scenes = sorted(by_scene)
    donor: dict[int, int] = {}
    for s, scene in enumerate(scenes):
        members = sorted(
            by_scene[scene],
            key=lambda i: (episodes[i].trajectory_id, str(episodes[i].episode_id)),
        )
        m = len(members)
        paths = {episodes[i].trajectory_id for i in members}
        for j, i in enumerate(members):
            if len(paths) > 1:
                k = (j + m // 2) % m
                while episodes[members[k]].trajectory_id == episodes[i].trajectory_id:
                    k = (k + 1) % m
                donor[i] = members[k]
            else:
                other = by_scene[scenes[(s + 1) % len(scenes)]]
                donor[i] = other[j % len(other)]
    return [replace(e, instruction=episodes[donor[i]].instruction) for i, e in enumerate(episodes)]


__all__ = ["swap_instructions"]
