"""What an environment-graph node carries for the distance function ``F_d`` (paper eq. 9's
node embedding ``v``), computed from one panorama.

Each of the 12 views gets a **view descriptor** ``[F]``: the frozen waypoint encoder's view
feature (``WaypointPrediction.view_features``, ``[12, D]``) followed by the view's **semantic
histogram** (the share of its pixels of each semantic class, ``[C]``, summing to 1).

- A **visited** node's feature is the mean of its 12 view descriptors (what is around it).
- A **candidate** node's feature is the descriptor of the direction it was predicted in: the two
  views whose centres bracket the candidate's angle, blended linearly by angular distance (so a
  candidate straight ahead of view 3 gets view 3's descriptor; one 10 deg clockwise of it, 2/3 of
  view 3 and 1/3 of view 4). This is what one sees looking toward the candidate.

Why the semantic histogram: the paper's node features come from an ImageNet-pretrained ResNet,
which recognises beds and fridges; we train from scratch and our waypoint encoder learned
geometry, not object classes. The semantic channel (a renderer output here, a semantic sensor
in Habitat, and what the scene synthesizer predicts for imagined views) stands in for that
recognition. ``NodeFeatureConfig`` can switch either part off for ablations.

Beyond the paper, ``use_colours`` appends each view's **class colours**: for every semantic
class, the mean RGB (0-1) of the view's pixels of that class (zero where the class is absent),
``[3 C]``. Instructions name colours and materials ("the brown dining table", "the hallway with
wood floors", "the green bedroom"); the histogram says only which classes are in view, and the
waypoint encoder learned geometry. The colours are read through the same (predicted) semantic
ids, so real and imagined views carry them alike and no ground truth is read.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..world.semantics import SEMANTIC_CLASSES
from .heatmap import Waypoint

NUM_VIEWS = 12
VIEW_SPACING_RAD = 2.0 * math.pi / NUM_VIEWS


@dataclass(frozen=True)
class NodeFeatureConfig:
    """Which parts make a view descriptor.

    use_visual: include the waypoint encoder's view feature ``[D]``.
    use_semantics: include the view's semantic histogram ``[num_classes]``.
    num_classes: semantic classes (ids ``0 .. num_classes - 1``; larger ids count as 0).
    use_colours: include the view's class colours ``[3 num_classes]`` (needs the RGB views).
    """

    use_visual: bool = True
    use_semantics: bool = True
    num_classes: int = len(SEMANTIC_CLASSES)
    use_colours: bool = False

    def __post_init__(self) -> None:
        if not (self.use_visual or self.use_semantics):
            raise ValueError("a node feature needs the visual part, the semantic part or both")
        if self.num_classes < 1:
            raise ValueError(f"num_classes must be >= 1, got {self.num_classes}")

    def feature_dim(self, visual_dim: int) -> int:
        """``F`` for a waypoint encoder with ``visual_dim`` (``D``) features per view."""
        return (
            (visual_dim if self.use_visual else 0)
            + (self.num_classes if self.use_semantics else 0)
            + (3 * self.num_classes if self.use_colours else 0)
        )


def semantic_histograms(semantic: np.ndarray, num_classes: int) -> np.ndarray:
    """Per-view class shares of a panorama's semantic ids ``[12, H, W]`` -> ``[12, C]`` float32
    (each row sums to 1; ids outside ``0 .. C-1`` count as class 0, unknown)."""
    ids = np.asarray(semantic).reshape(semantic.shape[0], -1).astype(np.int64)
    ids = np.where((ids >= 0) & (ids < num_classes), ids, 0)
    offsets = (np.arange(ids.shape[0]) * num_classes)[:, None]
    counts = np.bincount((ids + offsets).ravel(), minlength=ids.shape[0] * num_classes)
    counts = counts.reshape(ids.shape[0], num_classes).astype(np.float32)
    return counts / np.float32(ids.shape[1])


def class_colours(rgb: np.ndarray, semantic: np.ndarray, num_classes: int) -> np.ndarray:
    """Per view and class, the mean colour of its pixels: uint8 ``rgb [12, H, W, 3]`` and
    semantic ids ``[12, H, W]`` -> ``[12, 3 C]`` float32 in [0, 1], class-major (``r, g, b`` of
    class 0, then of class 1, ...); zero where a class has no pixel in the view (ids outside
    ``0 .. C-1`` count as class 0)."""
    views = semantic.shape[0]
    ids = np.asarray(semantic).reshape(views, -1).astype(np.int64)
    ids = np.where((ids >= 0) & (ids < num_classes), ids, 0)
    colours = np.asarray(rgb, dtype=np.float32).reshape(views, -1, 3) / np.float32(255.0)
    if colours.shape[1] != ids.shape[1]:
        raise ValueError(
            f"rgb {tuple(np.shape(rgb))} and semantic {tuple(np.shape(semantic))} views differ"
        )
    flat = (ids + (np.arange(views) * num_classes)[:, None]).ravel()
    counts = np.bincount(flat, minlength=views * num_classes).astype(np.float32)
    sums = np.stack(
        [np.bincount(flat, colours[..., c].ravel(), views * num_classes) for c in range(3)], 1
    ).astype(np.float32)
    means = sums / np.maximum(counts, 1.0)[:, None]
    return means.reshape(views, num_classes * 3)


def view_descriptors(
    view_features: np.ndarray,
    semantic: np.ndarray | None,
    config: NodeFeatureConfig,
    rgb: np.ndarray | None = None,
) -> np.ndarray:
    """``[12, F]`` float32 descriptors from the encoder's ``[12, D]`` view features, the
    panorama's semantic ids ``[12, H, W]`` (may be ``None`` only if ``use_semantics`` and
    ``use_colours`` are off) and its uint8 ``rgb [12, H, W, 3]`` (read only with
    ``use_colours``)."""
    parts = []
    if config.use_visual:
        parts.append(np.asarray(view_features, dtype=np.float32))
    if (config.use_semantics or config.use_colours) and semantic is None:
        raise ValueError("use_semantics is on but the observation has no 'semantic' images")
    if config.use_semantics:
        parts.append(semantic_histograms(semantic, config.num_classes))
    if config.use_colours:
        if rgb is None:
            raise ValueError("use_colours is on but no 'rgb' images were given")
        parts.append(class_colours(rgb, semantic, config.num_classes))
    return np.ascontiguousarray(np.concatenate(parts, axis=1), dtype=np.float32)


def panorama_descriptor(descriptors: np.ndarray) -> np.ndarray:
    """A visited node's feature ``[F]``: the mean of the 12 view descriptors."""
    return descriptors.mean(axis=0).astype(np.float32)


def direction_descriptor(descriptors: np.ndarray, angle_rad: float) -> np.ndarray:
    """The descriptor ``[F]`` looking ``angle_rad`` clockwise of the heading: the two views
    bracketing that angle, blended linearly (view ``k`` is centred ``k * 30 deg`` clockwise)."""
    position = (float(angle_rad) / VIEW_SPACING_RAD) % NUM_VIEWS
    k = int(math.floor(position)) % NUM_VIEWS
    t = position - math.floor(position)
    blended = (1.0 - t) * descriptors[k] + t * descriptors[(k + 1) % NUM_VIEWS]
    return blended.astype(np.float32)


def candidate_descriptors(descriptors: np.ndarray, candidates: Sequence[Waypoint]) -> np.ndarray:
    """``[K, F]`` features of ``K`` candidates predicted from the panorama of ``descriptors``."""
    if not candidates:
        return np.zeros((0, descriptors.shape[1]), dtype=np.float32)
    return np.stack([direction_descriptor(descriptors, w.angle_rad) for w in candidates])


def observed_node_features(
    view_features: np.ndarray,
    semantic: np.ndarray | None,
    candidates: Sequence[Waypoint],
    config: NodeFeatureConfig,
    rgb: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """What a visit adds to the environment graph: the visited node's feature ``[F]`` and its
    candidates' features ``[K, F]``, from the waypoint encoder's ``view_features [12, D]``, the
    panorama's ``semantic [12, H, W]`` (ignored when the config leaves semantics and colours
    out) and ``rgb [12, H, W, 3]`` (read only with ``use_colours``)."""
    wants_semantic = config.use_semantics or config.use_colours
    views = view_descriptors(view_features, semantic if wants_semantic else None, config, rgb)
    return panorama_descriptor(views), candidate_descriptors(views, candidates)


__all__ = [
    "NodeFeatureConfig",
    "candidate_descriptors",
    "class_colours",
    "observed_node_features",
    "direction_descriptor",
    "panorama_descriptor",
    "semantic_histograms",
    "view_descriptors",
]
