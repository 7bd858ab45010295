"""Run the planner's convolutional networks through ONNX Runtime on the CPU, with torch as the
fallback.

Dreamwalker's decision time is mostly imagination: the scene synthesizer's two panorama U-Nets
and the waypoint predictor's per-view CNNs on every imagined panorama (docs/benchmarks.md).
``accelerate_synthesizer`` and ``accelerate_waypoint_predictor`` swap those submodules for
``OnnxSubmodule`` s: the same module exported by ``torch.onnx`` and run by an ONNX Runtime
session with as many threads as torch has. Everything else (the reprojection, the transformer,
``F_d``'s graph attention) stays in torch.

Exports are made by the library itself from the loaded checkpoint and cached under
``cache_folder()`` (``$DREAMWALKER_CACHE`` or ``$XDG_CACHE_HOME/dreamwalker``, default
``~/.cache/dreamwalker``), not beside the package's checkpoints, so an installed package never
writes into its own folder. A cache file's name carries the SHA-256 of the weights it was
exported from, the part, the torch and ONNX Runtime versions, so a retrained checkpoint is never
served an old export.

Every accelerated part is checked once, when it is built, against torch on a fixed random input
of the part's real shape: the largest absolute difference must be at most ``TOLERANCE``
(``1e-3``, in the output's own units: logits, or features). A part that fails the check, or an
environment without ``onnxruntime``, keeps its torch module (``engine="auto"``) or raises
(``engine="onnxruntime"``).

``ENGINES``: ``torch`` (eager torch only), ``onnxruntime`` (required), ``auto`` (ONNX Runtime
when it is installed and passes the check, else torch).
"""

from __future__ import annotations

import hashlib
import os
import warnings
from collections.abc import Sequence
from pathlib import Path

import torch
from torch import nn

from .agent_config import ENGINES
from .checkpoint_io import file_digest

TOLERANCE = 1e-3
"""Largest absolute difference allowed between ONNX Runtime's and torch's outputs on the check
input (outputs are logits or features of order 1 to 10; float32 rounding differs by ~1e-5)."""
OPSET = 18


class EngineError(RuntimeError):
    """ONNX Runtime was required but is missing, or its outputs differ from torch's."""


def onnxruntime_available() -> bool:
    """Whether ``onnxruntime`` (to run) and ``onnx`` (for torch to export) can be imported."""
    try:
        import onnx  # noqa: F401
        import onnxruntime  # noqa: F401
    except ImportError:
        return False
    return True


def resolve_engine(engine: str) -> str:
    """``auto`` -> ``onnxruntime`` when installed, else ``torch``; others are returned checked."""
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if engine == "auto":
        return "onnxruntime" if onnxruntime_available() else "torch"
    if engine == "onnxruntime" and not onnxruntime_available():
        raise EngineError(
            "engine 'onnxruntime' needs the onnxruntime and onnx packages: "
            "pip install onnxruntime onnx"
        )
    return engine


def cache_folder() -> Path:
    """Where exported networks are kept (see the module docstring)."""
    if os.environ.get("DREAMWALKER_CACHE"):
        return Path(os.environ["DREAMWALKER_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "dreamwalker"


class OnnxSubmodule(nn.Module):
    """A module's forward run by an ONNX Runtime session: float32 tensors in, one float32
    tensor out, the batch dimension free. Holds no parameters (inference only)."""

    def __init__(self, path: Path, input_names: Sequence[str], threads: int):
        super().__init__()
        import onnxruntime as ort

        options = ort.SessionOptions()
        options.intra_op_num_threads = max(1, threads)
        options.inter_op_num_threads = 1
        options.log_severity_level = 3
        self.path = Path(path)
        self.input_names = tuple(input_names)
        self.session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        feeds = {
            name: x.detach().to(torch.float32).contiguous().numpy()
            for name, x in zip(self.input_names, inputs, strict=True)
        }
        (output,) = self.session.run(None, feeds)
        return torch.from_numpy(output)


def export_onnx(module: nn.Module, example: Sequence[torch.Tensor], path: Path) -> None:
    """Export ``module`` (in eval mode) for inputs shaped like ``example`` (batch first, the
    batch dimension dynamic) to ``path``, written atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    names = [f"input_{i}" for i in range(len(example))]
    partial = path.with_name(path.name + f".{os.getpid()}.partial")
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")
        torch.onnx.export(
            module,
            tuple(example),
            str(partial),
            input_names=names,
            output_names=["output"],
            dynamic_axes={**{n: {0: "batch"} for n in names}, "output": {0: "batch"}},
            opset_version=OPSET,
            dynamo=False,
        )
    os.replace(partial, path)


def largest_difference(
    module: nn.Module, accelerated: OnnxSubmodule, example: Sequence[torch.Tensor]
) -> float:
    """Largest absolute difference of the two modules' outputs on ``example``."""
    with torch.no_grad():
        expected = module(*example)
    return float((accelerated(*example) - expected).abs().max())


def onnx_submodule(
    module: nn.Module, example: Sequence[torch.Tensor], weights: Path, part: str
) -> OnnxSubmodule:
    """``module`` exported (or read from the cache) and checked against torch on ``example``;
    raises ``EngineError`` when the check fails."""
    import onnxruntime as ort

    key = hashlib.sha256(
        f"{file_digest(weights)}|{part}|{torch.__version__}|{ort.__version__}|{OPSET}".encode()
    ).hexdigest()[:16]
    path = cache_folder() / "onnx" / f"{Path(weights).stem}.{part}.{key}.onnx"
    if not path.exists():
        try:
            export_onnx(module.eval(), example, path)
        except Exception as error:  # an exporter failure of any kind: torch runs it
            raise EngineError(f"{path}: torch.onnx could not export {part}: {error}") from error
    accelerated = OnnxSubmodule(path, [f"input_{i}" for i in range(len(example))],
                                torch.get_num_threads())  # fmt: skip
    difference = largest_difference(module, accelerated, example)
    if not difference <= TOLERANCE:
        raise EngineError(
            f"{path}: ONNX Runtime's output differs from torch's by {difference:.3g} "
            f"(tolerance {TOLERANCE:g})"
        )
    return accelerated


def _check_input(shape: Sequence[int], seed: int) -> torch.Tensor:
    generator = torch.Generator().manual_seed(seed)
    return torch.rand(tuple(shape), generator=generator)


def _swap(owner: nn.Module, name: str, example, weights: Path, part: str, engine: str) -> bool:
    try:
        setattr(owner, name, onnx_submodule(getattr(owner, name), example, weights, part))
    except EngineError:
        if engine == "onnxruntime":
            raise
        warnings.warn(f"{part}: ONNX Runtime failed its check, torch runs it", stacklevel=3)
        return False
    return True


def accelerate_synthesizer(model, weights: Path, engine: str = "auto"):
    """``model`` (a ``SceneSynthesizer``) with its two U-Nets run by ONNX Runtime when
    ``engine`` resolves to it; returns the model (changed in place)."""
    if resolve_engine(engine) == "torch":
        return model
    c = model.config
    h, w = c.height_px, 2 * c.height_px
    structure = _check_input((2, 2 * c.semantic_embedding + 7, h, w), 0)
    image = _check_input((2, c.num_classes + 12, h, w), 1)
    _swap(model, "structure", [structure], Path(weights), "structure", engine)
    _swap(model, "image", [image], Path(weights), "image", engine)
    return model


def accelerate_waypoint_predictor(model, weights: Path, engine: str = "auto"):
    """``model`` (a ``WaypointPredictor``) with its per-view RGB and depth CNNs run by ONNX
    Runtime when ``engine`` resolves to it; returns the model (changed in place)."""
    if resolve_engine(engine) == "torch":
        return model
    encoder = model.encoder
    s = encoder.config.input_size_px
    rgb = _check_input((24, 3, s, s), 2)
    depth = _check_input((24, 1, s, s), 3)
    _swap(encoder, "rgb", [rgb], Path(weights), "rgb_cnn", engine)
    _swap(encoder, "depth", [depth], Path(weights), "depth_cnn", engine)
    return model


__all__ = [
    "ENGINES",
    "TOLERANCE",
    "EngineError",
    "OnnxSubmodule",
    "accelerate_synthesizer",
    "accelerate_waypoint_predictor",
    "cache_folder",
    "export_onnx",
    "onnx_submodule",
    "resolve_engine",
]
