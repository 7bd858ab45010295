"""Run the planner's convolutional networks through ONNX Runtime on the CPU, with torch as the
fallback.

Dreamwalker's decision time is mostly imagination: the scene synthesizer's two panorama U-Nets
and the waypoint predictor's per-view CNNs on every imagined panorama (docs/benchmarks.md).
``accelerate_synthesizer`` and ``accelerate_waypoint_predictor`` swap those submodules for
``OnnxSubmodule`` s: the same module exported by ``torch.onnx`` and run by an ONNX Runtime
session with as many threads as torch has. ``accelerate_distance`` does the same for ``F_d``'s
network (``OnnxDistanceNetwork``): its calls are small (a dozen nodes), so what it saves is
torch's per-operation overhead, about 0.7 ms of a 1.3 ms call. Everything else (the reprojection, the
transformer, the instruction encoder) stays in torch.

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


def inference_session(path: Path, threads: int):
    """An ONNX Runtime CPU session for ``path`` with ``threads`` intra-op threads that do not
    spin while they wait. Spinning threads fight torch's own threads for the cores between the
    engine's calls: with two threads on the 2-core machine a decision took 2.03 s with spinning
    and 0.51 s without (docs/benchmarks.md)."""
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = max(1, threads)
    options.inter_op_num_threads = 1
    options.log_severity_level = 3
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    return ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])


class OnnxSubmodule(nn.Module):
    """A module's forward run by an ONNX Runtime session: float32 tensors in, one float32
    tensor out, the batch dimension free. Holds no parameters (inference only)."""

    def __init__(self, path: Path, input_names: Sequence[str], threads: int):
        super().__init__()
        self.path = Path(path)
        self.input_names = tuple(input_names)
        self.session = inference_session(path, threads)

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        feeds = {
            name: x.detach().to(torch.float32).contiguous().numpy()
            for name, x in zip(self.input_names, inputs, strict=True)
        }
        (output,) = self.session.run(None, feeds)
        return torch.from_numpy(output)


def export_onnx(
    module: nn.Module,
    example: Sequence[torch.Tensor],
    path: Path,
    names: Sequence[str] | None = None,
    axes: dict[str, dict[int, str]] | None = None,
) -> None:
    """Export ``module`` (in eval mode) for inputs shaped like ``example`` to ``path``, written
    atomically. Inputs are ``names`` (default ``input_0``, ...) and the one output ``output``;
    ``axes`` names their dynamic dimensions (default: the first of each, the batch)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    names = list(names) if names is not None else [f"input_{i}" for i in range(len(example))]
    partial = path.with_name(path.name + f".{os.getpid()}.partial")
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")
        torch.onnx.export(
            module,
            tuple(example),
            str(partial),
            input_names=names,
            output_names=["output"],
            dynamic_axes=axes or {**{n: {0: "batch"} for n in names}, "output": {0: "batch"}},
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


def cached_export(
    module: nn.Module,
    example: Sequence[torch.Tensor],
    weights: Path,
    part: str,
    names: Sequence[str] | None = None,
    axes: dict[str, dict[int, str]] | None = None,
) -> Path:
    """The cached export of ``part`` of the checkpoint ``weights`` (``module``, exported now
    by ``export_onnx`` when the cache has none); raises ``EngineError`` when torch cannot
    export it."""
    import onnxruntime as ort

    key = hashlib.sha256(
        f"{file_digest(weights)}|{part}|{torch.__version__}|{ort.__version__}|{OPSET}".encode()
    ).hexdigest()[:16]
    path = cache_folder() / "onnx" / f"{Path(weights).stem}.{part}.{key}.onnx"
    if not path.exists():
        try:
            export_onnx(module.eval(), example, path, names, axes)
        except Exception as error:  # an exporter failure of any kind: torch runs it
            raise EngineError(f"{path}: torch.onnx could not export {part}: {error}") from error
    return path


def onnx_submodule(
    module: nn.Module, example: Sequence[torch.Tensor], weights: Path, part: str
) -> OnnxSubmodule:
    """``module`` exported (or read from the cache) and checked against torch on ``example``;
    raises ``EngineError`` when the check fails."""
    path = cached_export(module, example, weights, part)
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


def synthesizer_check_inputs(config) -> tuple[torch.Tensor, torch.Tensor]:
    """The fixed inputs ``[2, C, H, 2H]`` of a ``SynthesizerConfig``'s structure and image
    U-Nets that their exports are made from and checked on."""
    h, w = config.height_px, 2 * config.height_px
    structure = _check_input((2, 2 * config.semantic_embedding + 7, h, w), 0)
    image = _check_input((2, config.num_classes + 12, h, w), 1)
    return structure, image


def accelerate_synthesizer(model, weights: Path, engine: str = "auto"):
    """``model`` (a ``SceneSynthesizer``) with its two U-Nets run by ONNX Runtime when
    ``engine`` resolves to it; returns the model (changed in place)."""
    if resolve_engine(engine) == "torch":
        return model
    structure, image = synthesizer_check_inputs(model.config)
    _swap(model, "structure", [structure], Path(weights), "structure", engine)
    _swap(model, "image", [image], Path(weights), "image", engine)
    return model


class DistanceNetworkGraph(nn.Module):
    """``DistanceNetwork.forward`` with the batch spelt out as tensors, for the export."""

    def __init__(self, network: nn.Module):
        super().__init__()
        self.network = network

    def forward(self, *tensors: torch.Tensor) -> torch.Tensor:
        """``tensors``: the ``DISTANCE_INPUTS`` in order -> the network's raw output."""
        from .planning.distance import GraphBatch

        *graph, graph_text, sentence = tensors
        # graph_offsets is not read by the forward; one graph keeps its checks quiet.
        return self.network(GraphBatch(*graph, graph_text, graph_text, 1), sentence)


DISTANCE_INPUTS = (
    "node_features",
    "visited",
    "edge_index",
    "edge_features",
    "node_graph",
    "graph_text",
    "sentence",
)
"""The exported ``F_d``'s inputs: a ``GraphBatch``'s tensors and the sentence vectors."""


class OnnxDistanceNetwork(nn.Module):
    """``DistanceNetwork.forward(batch, sentence)`` run by an ONNX Runtime session: any number
    of graphs, nodes and edges (none included), sentence vectors ``[T, text_dim]`` or
    ``[text_dim]``. Holds no parameters (inference only); keeps the network's ``config``,
    ``outputs``, ``feature_dim`` and ``text_dim``."""

    def __init__(self, path: Path, network: nn.Module, threads: int):
        super().__init__()
        self.path = Path(path)
        self.config = network.config
        self.outputs = network.outputs
        self.feature_dim = network.feature_dim
        self.text_dim = network.text_dim
        self.session = inference_session(path, threads)

    def forward(self, batch, sentence: torch.Tensor) -> torch.Tensor:
        if not isinstance(sentence, torch.Tensor):
            raise TypeError("the ONNX F_d reads sentence vectors, not token states")
        sentence = sentence.unsqueeze(0) if sentence.dim() == 1 else sentence
        if batch.node_features.shape[1] != self.feature_dim:
            raise ValueError(
                f"node features are {batch.node_features.shape[1]} wide, the network expects "
                f"{self.feature_dim}"
            )
        feeds = {
            name: x.detach().contiguous().numpy()
            for name, x in zip(DISTANCE_INPUTS, distance_tensors(batch, sentence), strict=True)
        }
        (output,) = self.session.run(None, feeds)
        return torch.from_numpy(output)


def distance_tensors(batch, sentence: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """The ``DISTANCE_INPUTS`` of a ``GraphBatch`` and sentence vectors ``[T, text_dim]``."""
    return (
        batch.node_features,
        batch.visited,
        batch.edge_index,
        batch.edge_features,
        batch.node_graph,
        batch.graph_text,
        sentence,
    )


def _check_graphs(feature_dim: int, text_dim: int):
    """A fixed batch of two graphs, a lone node without edges and 7 nodes with 16 directed edges,
    and one sentence vector: the real shapes of the planner's ``F_d`` calls."""
    from .planning.distance import EDGE_FEATURE_DIM, GraphBatch

    generator = torch.Generator().manual_seed(4)
    nodes, edges = 8, 16
    target = torch.randint(1, nodes, (edges,), generator=generator)
    source = torch.randint(1, nodes, (edges,), generator=generator)
    batch = GraphBatch(
        node_features=torch.randn(nodes, feature_dim, generator=generator),
        visited=(torch.rand(nodes, generator=generator) < 0.4).float(),
        edge_index=torch.stack([source, target]),
        edge_features=torch.randn(edges, EDGE_FEATURE_DIM, generator=generator),
        node_graph=torch.tensor([0] + [1] * (nodes - 1)),
        graph_text=torch.zeros(2, dtype=torch.long),
        graph_offsets=torch.tensor([0, 1, nodes]),
        num_graphs=2,
    )
    return batch, torch.randn(1, text_dim, generator=generator)


def accelerate_distance(distance, weights: Path, engine: str = "auto"):
    """``distance`` (a ``DistanceFunction``) with its network run by ONNX Runtime when
    ``engine`` resolves to it; returns it (changed in place). A network that reads more than the
    sentence vector and the graph (token grounding, progress inputs, a graph readout) keeps
    torch under ``auto`` and raises under ``onnxruntime``."""
    if resolve_engine(engine) == "torch":
        return distance
    network = distance.network
    c = network.config
    try:
        if c.reads_tokens or c.progress_inputs or c.graph_readout:
            raise EngineError(
                f"{weights}: the ONNX F_d takes no token states (token grounding, the "
                "transformer), progress inputs or readout"
            )
        batch, sentence = _check_graphs(network.feature_dim, network.text_dim)
        graph = DistanceNetworkGraph(network)
        example = distance_tensors(batch, sentence)
        path = cached_export(graph, example, weights, "distance", DISTANCE_INPUTS, DISTANCE_AXES)
        accelerated = OnnxDistanceNetwork(path, network, torch.get_num_threads())
        difference = largest_difference(network.eval(), accelerated, (batch, sentence))
        if not difference <= TOLERANCE:
            raise EngineError(
                f"{path}: ONNX Runtime's F_d differs from torch's by {difference:.3g} "
                f"(tolerance {TOLERANCE:g})"
            )
    except EngineError:
        if engine == "onnxruntime":
            raise
        warnings.warn("F_d: ONNX Runtime cannot run it, torch does", stacklevel=2)
        return distance
    distance.network = accelerated
    return distance


DISTANCE_AXES = {
    "node_features": {0: "nodes"},
    "visited": {0: "nodes"},
    "edge_index": {1: "edges"},
    "edge_features": {0: "edges"},
    "node_graph": {0: "nodes"},
    "graph_text": {0: "graphs"},
    "sentence": {0: "texts"},
    "output": {0: "nodes"},
}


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
    "DISTANCE_AXES",
    "DISTANCE_INPUTS",
    "DistanceNetworkGraph",
    "OnnxDistanceNetwork",
    "OnnxSubmodule",
    "accelerate_distance",
    "accelerate_synthesizer",
    "accelerate_waypoint_predictor",
    "cache_folder",
    "cached_export",
    "distance_tensors",
    "export_onnx",
    "inference_session",
    "onnx_submodule",
    "resolve_engine",
    "synthesizer_check_inputs",
]
