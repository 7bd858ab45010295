"""The world model's working mode (paper section 3.1): imagine what the agent would see at a
waypoint it has not visited, and what waypoints it would find there, so the dream world can be
walked further.

One interface, three variants:

- ``LearnedImagination``: the scene synthesizer, from the state's panorama (real or imagined);
- ``CopyMemoryImagination``: the paper's "Copy Memory": the real panorama the agent saw nearest
  the waypoint, unchanged except turned to the heading the agent would arrive with;
- ``PerfectImagination``: the paper's "Perfect Imagination", the true panorama the world renders
  at the waypoint. **An oracle for ablation only** (``oracle = True``): it reads the simulator.

A ``DreamState`` is immutable. It holds the panorama at a pose (equirectangular and as 12 views),
the waypoints the predictor finds in it, how many imagined steps led there, and the agent's
memory of real panoramas (a tuple shared between states, so branching copies nothing).
``observe`` makes a state from a real observation and adds it to memory; ``imagine(state,
waypoint)`` returns ``(imagined panorama, next state)``; ``imagine_many`` does many at once with
one synthesizer call and one waypoint-predictor call.

Poses: ``position`` is a world floor point ``[3]`` (metres), ``heading`` a world heading (rad).
An imagined state stands at the waypoint (on the current floor height) facing the direction of
travel from the state it came from.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from ..geometry import relative_heading
from ..perception.waypoints import WaypointPrediction, WaypointPredictor, predict_waypoints
from .projection import ViewEquirectMap, turn_equirect
from .synthesizer import EquirectBatch, SceneSynthesizer


@dataclass(frozen=True)
class MemoryEntry:
    """A real panorama the agent saw: ``panorama`` (batch of 1) at its pose."""

    panorama: EquirectBatch

    @property
    def xz(self) -> np.ndarray:
        p = self.panorama.position[0]
        return np.array([float(p[0]), float(p[2])])


@dataclass(frozen=True)
class DreamState:
    """The agent's (real or imagined) view at one pose.

    panorama: ``EquirectBatch`` of one; views: ``{"rgb": [12, S, S, 3] uint8, "depth":
    [12, S, S] float32 m, "semantic": [12, S, S] int16}``; prediction: the waypoint predictor's
    output on ``views`` (candidates are egocentric at this pose); imagined_steps: 0 for a real
    observation; memory: the real panoramas seen so far, oldest first.
    """

    panorama: EquirectBatch
    views: dict[str, np.ndarray]
    prediction: WaypointPrediction
    imagined_steps: int
    memory: tuple[MemoryEntry, ...]

    @property
    def position(self) -> np.ndarray:
        return self.panorama.position[0].numpy().astype(np.float64)

    @property
    def heading(self) -> float:
        return float(self.panorama.heading[0])

    @property
    def imagined(self) -> bool:
        return self.imagined_steps > 0


def facing(from_xz: np.ndarray, to_xz: np.ndarray) -> float:
    """World heading (rad) that faces from one planar point toward another
    (``geometry.relative_heading``), 0 when they coincide."""
    if float(to_xz[0] - from_xz[0]) == 0.0 and float(to_xz[1] - from_xz[1]) == 0.0:
        return 0.0
    return relative_heading(from_xz, to_xz)


class Imagination(ABC):
    """Shared machinery: the view <-> equirect map and the waypoint predictor.

    Subclasses implement ``_panoramas(states, positions [N, 3], headings [N])`` returning the
    equirectangular panoramas at the targets and, when they have them, the true 12 views there
    (``None``: the views are cut from the panoramas).
    """

    name = "imagination"
    oracle = False

    def __init__(self, predictor: WaypointPredictor, view_size_px: int, height_px: int):
        self.predictor = predictor
        self.mapping = ViewEquirectMap.build(view_size_px, height_px)
        self.height_px = height_px

    def observe(
        self,
        observations: dict[str, Any],
        position,
        heading_rad: float,
        memory: tuple[MemoryEntry, ...] = (),
    ) -> DreamState:
        """The state of a real observation (12 views ``rgb``/``depth``/``semantic``) at a pose;
        it joins ``memory``."""
        views = {k: np.asarray(observations[k]) for k in ("rgb", "depth", "semantic")}
        panorama = self.panorama_from_views(views, position, heading_rad)
        (prediction,) = predict_waypoints(self.predictor, views)
        return DreamState(panorama, views, prediction, 0, memory + (MemoryEntry(panorama),))

    def panorama_from_views(self, views: dict[str, np.ndarray], position, heading_rad: float):
        """12 views at a pose as an ``EquirectBatch`` of one."""
        rgb, range_m, semantic = self.mapping.views_to_equirect(
            views["rgb"], views["depth"], views["semantic"]
        )
        return EquirectBatch(
            rgb=torch.from_numpy(rgb[None]).float() / 255.0,
            range_m=torch.from_numpy(range_m[None]),
            semantic=torch.from_numpy(semantic[None].astype(np.int64)),
            valid=torch.from_numpy(self.mapping.covered[None].copy()),
            position=torch.tensor(np.asarray(position, dtype=np.float32)[None]),
            heading=torch.tensor([float(heading_rad)], dtype=torch.float32),
        )

    def imagine(self, state: DreamState, waypoint_xz) -> tuple[EquirectBatch, DreamState]:
        """Imagine standing at ``waypoint_xz`` (world planar metres) after walking there from
        ``state``: ``(panorama, next state)``."""
        ((panorama, after),) = self.imagine_many([state], [waypoint_xz])
        return panorama, after

    def imagine_many(
        self, states: Sequence[DreamState], waypoints_xz: Sequence
    ) -> list[tuple[EquirectBatch, DreamState]]:
        """``imagine`` for many (state, waypoint) pairs in one batch."""
        if len(states) != len(waypoints_xz):
            raise ValueError(f"{len(states)} states but {len(waypoints_xz)} waypoints")
        if not states:
            return []
        positions, headings = [], []
        for state, xz in zip(states, waypoints_xz, strict=True):
            xz = np.asarray(xz, dtype=np.float64)
            here = state.position
            positions.append([xz[0], here[1], xz[1]])
            headings.append(facing(here[[0, 2]], xz))
        positions_t = torch.tensor(positions, dtype=torch.float32)
        headings_t = torch.tensor(headings, dtype=torch.float32)
        panoramas, views = self._panoramas(states, positions_t, headings_t)
        if views is None:
            views = self.views_from_panoramas(panoramas)
        predictions = predict_waypoints(self.predictor, views)
        out = []
        for i, state in enumerate(states):
            panorama = panoramas.index(slice(i, i + 1))
            after = DreamState(
                panorama, views[i], predictions[i], state.imagined_steps + 1, state.memory
            )
            out.append((panorama, after))
        return out

    def views_from_panoramas(self, panoramas: EquirectBatch) -> list[dict[str, np.ndarray]]:
        """The 12 views (uint8 rgb, z-depth, semantic) of each panorama of a batch."""
        rgb = (panoramas.rgb.clamp(0, 1) * 255).round().to(torch.uint8).numpy()
        rgb, depth, semantic = self.mapping.equirect_to_views(
            rgb, panoramas.range_m.numpy(), panoramas.semantic.numpy()
        )
        return [
            {"rgb": rgb[i], "depth": depth[i], "semantic": semantic[i]} for i in range(len(rgb))
        ]

    @abstractmethod
    def _panoramas(self, states, positions, headings):
        """``(EquirectBatch at the targets, true views per target or None)``."""


class LearnedImagination(Imagination):
    """Imagination by the scene synthesizer (the paper's Dreamwalker)."""

    name = "learned"

    def __init__(self, synthesizer: SceneSynthesizer, predictor: WaypointPredictor, view_size_px):
        super().__init__(predictor, view_size_px, synthesizer.config.height_px)
        self.synthesizer = synthesizer.eval()

    def _panoramas(self, states, positions, headings):
        source = EquirectBatch.concatenate([s.panorama for s in states])
        return self.synthesizer.synthesize(source, positions, headings), None


class CopyMemoryImagination(Imagination):
    """The paper's "Copy Memory": the nearest real panorama in memory, turned to the arrival
    heading (its content unchanged)."""

    name = "copy_memory"

    def _panoramas(self, states, positions, headings):
        chosen = []
        for state, position in zip(states, positions, strict=True):
            if not state.memory:
                raise ValueError("copy-memory imagination needs at least one real observation")
            xz = np.array([float(position[0]), float(position[2])])
            nearest = min(state.memory, key=lambda m: float(np.linalg.norm(m.xz - xz)))
            chosen.append(nearest.panorama)
        memory = EquirectBatch.concatenate(chosen)
        turn = headings - memory.heading
        turned = EquirectBatch(
            rgb=turn_equirect(memory.rgb, turn),
            range_m=turn_equirect(memory.range_m, turn),
            semantic=turn_equirect(memory.semantic, turn),
            valid=turn_equirect(memory.valid, turn),
            position=positions,
            heading=headings,
        )
        return turned, None


class PerfectImagination(Imagination):
    """ORACLE, for ablation only: the panorama the world really renders at the waypoint (the
    paper's "Perfect Imagination"). ``render(position [3], heading) -> Panorama`` is the world's
    renderer; positions are snapped onto the navigable area by ``snap(position) -> [3]`` when
    given (as the agent would stand there)."""

    name = "perfect"
    oracle = True

    def __init__(self, render, predictor: WaypointPredictor, view_size_px, height_px, snap=None):
        super().__init__(predictor, view_size_px, height_px)
        self.render = render
        self.snap = snap

    def _panoramas(self, states, positions, headings):
        views, parts = [], []
        for p, h in zip(positions.numpy().astype(np.float64), headings.tolist(), strict=True):
            where = np.asarray(self.snap(p) if self.snap is not None else p, dtype=np.float64)
            true = self.render(where, float(h))
            view = {"rgb": true.rgb, "depth": true.depth, "semantic": true.semantic}
            views.append(view)
            parts.append(self.panorama_from_views(view, where, float(h)))
        return EquirectBatch.concatenate(parts), views


__all__ = [
    "CopyMemoryImagination",
    "DreamState",
    "Imagination",
    "LearnedImagination",
    "MemoryEntry",
    "PerfectImagination",
    "facing",
]
