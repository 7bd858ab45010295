"""Every kind of checkpoint the package loads, and the one way to find and load them.

A ``CheckpointKind`` says what a kind's files are called, what its card's ``kind`` is, which
config class its card's ``config`` rebuilds and how to build the (untrained) model from the card:
the segmenter, waypoint predictor and synthesizer need nothing but the rebuilt ``config``
(``from_config``); ``F_d`` reads more of its card
(``planning.distance_model.distance_function_from_card``). ``KINDS`` holds the four:
``segmenter``, ``waypoints``, ``synthesizer`` and ``distance``, the names of their shipped files
(``distance_cpu``) and of their training commands (``dreamwalker train distance``).

``resolve(kind, setting, preset)`` is the file a setting names: ``None`` is the preset's shipped
checkpoint, a bare name (no folder, no suffix) another shipped one, anything else a path. A
missing file is a one-line ``CheckpointError`` naming it, with the training command when it is
the preset's shipped one.

``load(kind, setting, preset)`` is the model in eval mode, read once per process: the card, the
config, the strictly loaded weights and their SHA-256 against the card's ``weights_sha256``
(``checkpoint_io``). The model is kept in ``MODELS``, a ``ModelCache`` of the last few models
loaded, keyed by the resolved file, its size, modification time and inode and its card's
recorded digest and modification time; a file changed since is read (and checked) again. A
cached model is shared by every caller that loads the same file: it must not be changed. A
caller that trains it, or swaps its parts (``onnx_engine.accelerate_*``), asks for
``fresh=True``, which reads the file again into a model of its own and leaves the cache alone.

Nothing here imports training code: loading for inference never does.
"""

from __future__ import annotations

import copy
import os
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, NamedTuple

from torch import nn

from .checkpoint_io import (
    DIGEST_FIELD,
    SHIPPED_DIR,
    card_config,
    card_path,
    check_weights_digest,
    checkpoint_path,
    load_weights,
    read_card,
)
from .errors import CheckpointError
from .perception.segmenter import SegmenterConfig, SemanticSegmenter
from .perception.waypoints import WaypointPredictor, WaypointPredictorConfig
from .planning.distance_model import DistanceFunctionConfig, distance_function_from_card
from .world_model.synthesizer import SceneSynthesizer, SynthesizerConfig


@dataclass(frozen=True)
class CheckpointKind:
    """One kind of checkpoint.

    Attributes:
        name: the kind's name, the prefix of its shipped files (``NAME_PRESET.safetensors``) and
            the ``dreamwalker train NAME`` command that makes them.
        card_kind: the ``kind`` field of its cards.
        what: how messages name it (``distance-function checkpoint not found``).
        config_class: the dataclass its card's ``config`` rebuilds.
        build: ``(card, config) -> nn.Module``, the untrained model the card describes; raises
            ``ValueError`` (or ``TypeError``) naming the card field that does not fit.
    """

    name: str
    card_kind: str
    what: str
    config_class: type
    build: Callable[[dict[str, Any], Any], nn.Module]

    def shipped_name(self, preset: str) -> str:
        """The bare name of the shipped checkpoint of ``preset`` (``waypoints_cpu``); it may
        not exist for every preset."""
        return f"{self.name}_{preset}"

    def shipped_path(self, preset: str) -> Path:
        """The weights file of the shipped checkpoint of ``preset`` (it may not exist)."""
        return SHIPPED_DIR / f"{self.shipped_name(preset)}.safetensors"

    def train_command(self, preset: str) -> str:
        """The command that makes the shipped checkpoint of ``preset``."""
        return f"dreamwalker train {self.name} --preset {preset}"

    def shipped_names(self) -> list[str]:
        """The bare names of every shipped checkpoint of this kind, sorted."""
        return sorted(p.stem for p in SHIPPED_DIR.glob(f"{self.name}_*.safetensors"))


def from_config(
    model_class: Callable[[Any], nn.Module],
) -> Callable[[dict[str, Any], Any], nn.Module]:
    """The ``build`` of a kind whose card needs nothing beyond its ``config``: the (untrained)
    ``model_class(config)``, the config already rebuilt from the card's ``config`` field."""

    def build(card: dict[str, Any], config: Any) -> nn.Module:
        return model_class(config)

    return build


KINDS: Mapping[str, CheckpointKind] = MappingProxyType(
    {
        "segmenter": CheckpointKind(
            "segmenter",
            "semantic_segmenter",
            "segmenter",
            SegmenterConfig,
            from_config(SemanticSegmenter),
        ),
        "waypoints": CheckpointKind(
            "waypoints",
            "waypoint_predictor",
            "waypoint",
            WaypointPredictorConfig,
            from_config(WaypointPredictor),
        ),
        "synthesizer": CheckpointKind(
            "synthesizer",
            "scene_synthesizer",
            "synthesizer",
            SynthesizerConfig,
            from_config(SceneSynthesizer),
        ),
        "distance": CheckpointKind(
            "distance",
            "distance_function",
            "distance-function",
            DistanceFunctionConfig,
            distance_function_from_card,
        ),
    }
)
"""The checkpoint kinds by name."""

Setting = str | os.PathLike | None
"""A checkpoint setting: None (the preset's shipped one), a bare shipped name or a path."""


def get_kind(kind: str | CheckpointKind) -> CheckpointKind:
    """``kind`` itself, or the kind of that name; a ``ValueError`` listing the names."""
    if isinstance(kind, CheckpointKind):
        return kind
    if kind not in KINDS:
        raise ValueError(f"unknown checkpoint kind {kind!r}; choose one of {', '.join(KINDS)}")
    return KINDS[kind]


def resolve(kind: str | CheckpointKind, setting: Setting = None, preset: str = "cpu") -> Path:
    """The weights file ``setting`` names for ``kind``: None is the shipped checkpoint of
    ``preset``, a bare name (a ``str`` without folder or suffix) the shipped one of that name,
    anything else a path. Raises a one-line ``CheckpointError`` naming the file when it does not
    exist: for the preset's shipped one with the command that trains it, for a bare name with
    the shipped names of the kind."""
    spec = get_kind(kind)
    if setting is None:
        path = spec.shipped_path(preset)
        hint = f" (train one with `{spec.train_command(preset)}`)"
    else:
        path = checkpoint_path(setting if isinstance(setting, str) else Path(setting))
        shipped = ", ".join(spec.shipped_names()) or "none"
        hint = (
            f" (shipped {spec.name} checkpoints: {shipped})" if path.parent == SHIPPED_DIR else ""
        )
    if not path.is_file():
        raise CheckpointError(f"{path}: {spec.what} checkpoint not found{hint}")
    return path


def load_card(kind: str | CheckpointKind, setting: Setting = None, preset: str = "cpu") -> dict:
    """The card of the checkpoint ``setting`` names (as ``resolve``), checked to be of
    ``kind``; a ``CheckpointError`` naming the file otherwise."""
    spec = get_kind(kind)
    return read_card(resolve(spec, setting, preset), spec.card_kind)


def read_model(kind: str | CheckpointKind, path: Path) -> nn.Module:
    """The model in the checkpoint ``path`` read now (never from the cache), in eval mode: its
    card, config, weights and their digest checked. Every mismatch is a one-line
    ``CheckpointError`` naming the file."""
    spec = get_kind(kind)
    path = Path(path)
    card = read_card(path, spec.card_kind)
    config = card_config(path, card, spec.config_class)
    try:
        model = spec.build(card, config)
    except (TypeError, ValueError) as error:
        raise CheckpointError(f"{path}: {error}") from None
    load_weights(path, model)
    check_weights_digest(path, card)
    return model.eval()


class CacheKey(NamedTuple):
    """What identifies one loaded model: the kind, the resolved weights file, that file's size
    (bytes), modification time (ns) and inode, and its card's recorded ``weights_sha256`` and
    modification time (ns)."""

    kind: str
    path: str
    size: int
    mtime_ns: int
    inode: int
    recorded_sha256: str | None
    card_mtime_ns: int


def cache_key(kind: str | CheckpointKind, path: Path) -> CacheKey:
    """The ``CacheKey`` of the checkpoint ``path`` as it is now on disk."""
    resolved = Path(path).resolve()
    weights = resolved.stat()
    card = card_path(resolved)
    try:
        recorded = read_card(resolved, get_kind(kind).card_kind).get(DIGEST_FIELD)
        card_mtime = card.stat().st_mtime_ns
    except (CheckpointError, OSError):
        recorded, card_mtime = None, -1  # read_model raises the card's error
    return CacheKey(
        get_kind(kind).name,
        str(resolved),
        weights.st_size,
        weights.st_mtime_ns,
        weights.st_ino,
        None if recorded is None else str(recorded),
        card_mtime,
    )


class ModelCache:
    """The last ``size`` models loaded, by ``CacheKey``, the least recently used dropped first.
    A new key for a file drops the models of that file's older keys, so a file changed on disk
    never keeps its stale model."""

    def __init__(self, size: int = 8):
        if size < 1:
            raise ValueError(f"a model cache holds at least one model, got size {size}")
        self.size = size
        self._models: OrderedDict[CacheKey, nn.Module] = OrderedDict()

    def __len__(self) -> int:
        return len(self._models)

    def get(self, key: CacheKey, read: Callable[[], nn.Module]) -> nn.Module:
        """The model under ``key``, made with ``read()`` (and kept) when there is none."""
        if key in self._models:
            self._models.move_to_end(key)
            return self._models[key]
        model = read()
        for older in [k for k in self._models if (k.kind, k.path) == (key.kind, key.path)]:
            del self._models[older]
        self._models[key] = model
        while len(self._models) > self.size:
            self._models.popitem(last=False)
        return model

    def clear(self) -> None:
        """Forget every model."""
        self._models.clear()


MODELS = ModelCache()
"""The process's cache of loaded models (``load``); ``MODELS.clear()`` forgets them."""


def load(
    kind: str | CheckpointKind, setting: Setting = None, preset: str = "cpu", *, fresh: bool = False
) -> nn.Module:
    """The model of ``kind`` in the checkpoint ``setting`` names (as ``resolve``: None is the
    shipped one of ``preset``), in eval mode.

    The model is shared: a second load of the same unchanged file returns the same object, so
    it must not be changed. ``fresh=True`` gives a copy of the caller's own (to train, or to
    swap parts of) and leaves the cached one as it is; either way the file is read and checked
    once per process while it is unchanged. Raises a one-line
    ``CheckpointError`` naming the file when it is missing, corrupt, of another kind, does not
    fit the config on its card or is not the file its card's digest records.
    """
    spec = get_kind(kind)
    path = resolve(spec, setting, preset)
    model = MODELS.get(cache_key(spec, path), lambda: read_model(spec, path))
    return copy.deepcopy(model) if fresh else model


__all__ = [
    "KINDS",
    "MODELS",
    "CacheKey",
    "CheckpointKind",
    "ModelCache",
    "Setting",
    "cache_key",
    "from_config",
    "get_kind",
    "load",
    "load_card",
    "read_model",
    "resolve",
]
