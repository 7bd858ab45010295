"""Equirectangular panoramas of several houses stacked in arrays (``PanoramaStore``).

The scene synthesizer's training data (``training.synthesizer_data`` renders it) and the
imagination-fidelity check (``evaluation.imagination_fidelity``) both hold their panoramas in
one; it lives here, beside the synthesizer whose batch it makes, so that evaluation need not
import training. Saved as one ``.npz`` of plain arrays (no pickles).
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from .synthesizer import EquirectBatch


@dataclass(frozen=True)
class PanoramaStore:
    """Equirectangular panoramas of several houses, stacked.

    rgb ``[N, H, W, 3]`` uint8; range_m ``[N, H, W]`` float16 metres (0 = nothing known);
    semantic ``[N, H, W]`` uint8; position ``[N, 3]`` float64 floor positions (metres);
    heading ``[N]`` float64 rad; node ``[N]`` int64 global viewpoint ids (unique across houses);
    house ``[N]`` int64 house seeds; edges ``[E, 2]`` int64 pairs of global viewpoint ids no
    further apart than ``max_pair_m``; covered ``[H, W]`` bool, the pixels the views observe.
    """

    rgb: np.ndarray
    range_m: np.ndarray
    semantic: np.ndarray
    position: np.ndarray
    heading: np.ndarray
    node: np.ndarray
    house: np.ndarray
    edges: np.ndarray
    covered: np.ndarray

    def __len__(self) -> int:
        return int(self.rgb.shape[0])

    def batch(self, rows: Sequence[int] | np.ndarray) -> EquirectBatch:
        """The panoramas at ``rows`` as a torch batch."""
        rows = np.asarray(rows, dtype=np.int64)
        n = len(rows)
        return EquirectBatch(
            rgb=torch.from_numpy(self.rgb[rows]).float() / 255.0,
            range_m=torch.from_numpy(self.range_m[rows].astype(np.float32)),
            semantic=torch.from_numpy(self.semantic[rows].astype(np.int64)),
            valid=torch.from_numpy(self.covered).expand(n, *self.covered.shape).clone(),
            position=torch.from_numpy(self.position[rows]).float(),
            heading=torch.from_numpy(self.heading[rows]).float(),
        )

    def to_npz_bytes(self) -> bytes:
        buffer = io.BytesIO()
        np.savez(buffer, **{name: getattr(self, name) for name in _FIELDS})
        return buffer.getvalue()

    @staticmethod
    def from_npz(path: Path) -> PanoramaStore:
        with np.load(path, allow_pickle=False) as data:
            return PanoramaStore(**{name: data[name] for name in _FIELDS})

    @staticmethod
    def concatenate(parts: Sequence[PanoramaStore]) -> PanoramaStore:
        """Stack houses; viewpoint ids are renumbered so they stay unique."""
        if not parts:
            raise ValueError("no panoramas to concatenate")
        nodes, edges, base = [], [], 0
        for p in parts:
            nodes.append(p.node + base)
            edges.append(p.edges.reshape(-1, 2) + base)
            base += int(max(p.node.max(initial=-1), p.edges.max(initial=-1))) + 1
        return PanoramaStore(
            rgb=np.concatenate([p.rgb for p in parts]),
            range_m=np.concatenate([p.range_m for p in parts]),
            semantic=np.concatenate([p.semantic for p in parts]),
            position=np.concatenate([p.position for p in parts]),
            heading=np.concatenate([p.heading for p in parts]),
            node=np.concatenate(nodes),
            house=np.concatenate([p.house for p in parts]),
            edges=np.concatenate(edges),
            covered=parts[0].covered,
        )


_FIELDS = tuple(PanoramaStore.__dataclass_fields__)


__all__ = ["PanoramaStore"]
