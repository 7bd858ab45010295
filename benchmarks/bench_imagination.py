"""Speed and memory of imagination: the scene synthesizer (``world_model.synthesizer``) from a
panorama to the panorama at a nearby pose, and a whole ``LearnedImagination.imagine_many`` step.

The synthesizer is the ``cpu`` size (``SynthesizerConfig()``: 64 x 128 panoramas, U-Net widths
16, 32, 64, 96 in both stages), untrained (seeded random init; the cost does not depend on the
weights). Inputs are synthetic but shaped like real ones: source panoramas observe the pixels the
12 views cover (``ViewEquirectMap.build(64, 64).covered``), with random RGB, ranges uniform in
0.5-8 m and random classes 1-31 there (0 elsewhere, as ``views_to_equirect`` leaves them), at
random floor positions and headings; each target stands 1-3 m away in a random direction,
facing the direction of travel (as ``imagine_many`` places it).

Reports, for B = 1 and 16 (source, target) pairs per batch:

- ``prepare_{B}_ms``: ``SceneSynthesizer.prepare``, the geometric guidance (unproject the
  source, z-buffer reproject it at the target with 1-pixel splats, turn the source to the
  target heading, offset channels);
- ``forward_{B}_ms``: one ``no_grad`` eval-mode forward of both U-Net stages on inputs prepared
  once outside the timing;
- ``synthesize_{B}_ms``: ``SceneSynthesizer.synthesize``, everything (prepare + forward + the
  output as an ``EquirectBatch``); ``per_panorama_{B}_ms`` is that divided by B;
- ``synthesize_{B}_1_thread_ms``: the same with one torch thread (``parallel.torch_threads``),
  since with several threads the latency suffers badly when other processes share the cores;
- ``synthesize_{B}_peak_tensor_mb``: the peak of the MiB (2^20 bytes) of torch tensors that
  ``synthesize`` allocated and still held at any point, tracked exactly by a
  ``TorchDispatchMode`` that counts each new storage an operator returns and uncounts it when
  the storage is freed (as in ``bench_distance``). It excludes the parameters
  (``parameter_mb``, same unit), the input batch, the CPU allocator's overhead and Python
  objects;
- ``imagine_{B}_ms``: ``LearnedImagination.imagine_many`` on B (state, waypoint) pairs: the
  synthesizer, the imagined panoramas cut into 12 views of 64 px (``equirect_to_views``) and
  the waypoint predictor (``WaypointPredictor(preset("cpu").waypoints.model)``, untrained, eval
  mode: encoder, transformer, NMS, free-space check) on them, and the next states. The states
  come from ``observe`` on random 12-view observations (rgb uint8, depth 0.5-8 m, classes
  0-31), made outside the timing: 4 distinct states, repeated to fill the batch (the cost
  does not depend on which states they are); each waypoint is 1-3 m from its state.

- ``synthesize_{B}_onnx_1_thread_ms``: the same ``synthesize``, one thread, with the two U-Nets
  exported and run by ONNX Runtime as the agents' default engine runs them
  (``onnx_engine.OnnxSubmodule``, one thread);
- ``half_width_synthesize_{B}_1_thread_ms``: ``synthesize`` on the same inputs, one thread,
  for a half-width variant (``HALF_WIDTHS`` in both stages, about a quarter of the
  parameters, ``half_width_parameters``): what a narrower synthesizer would save, before
  anyone trains one (``dreamwalker train synthesizer --set synthesizer.model.image_channels=...``).

``torch_threads`` is torch's thread count, left as it is for every timing except the
``_1_thread`` ones; ``parameters`` counts the synthesizer's. Times are medians over repeats
(2 with ``--quick``, 7 otherwise) after one warm-up call (for the synthesizer, the tracked
``peak_tensor_mb`` call). Run as ``python benchmarks/bench_imagination.py [--quick]``.
"""

from __future__ import annotations

import copy
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch

import dreamwalker.onnx_engine as engine
from dreamwalker.benchmarking import PeakTensorBytes, median_ms
from dreamwalker.config import preset
from dreamwalker.parallel import torch_threads
from dreamwalker.perception.waypoints import WaypointPredictor
from dreamwalker.world_model.imagination import LearnedImagination, facing
from dreamwalker.world_model.projection import ViewEquirectMap
from dreamwalker.world_model.synthesizer import EquirectBatch, SceneSynthesizer, SynthesizerConfig

BATCHES = (1, 16)
VIEW_SIZE_PX = 64
NUM_CLASSES = 32
MIB = float(2**20)
STATES = 4
HALF_WIDTHS = (8, 16, 32, 48)
"""The half-width variant's U-Net widths (the ``cpu`` size halved)."""


def _unit(rng: np.random.Generator, count: int) -> np.ndarray:
    angle = rng.uniform(-np.pi, np.pi, count)
    return np.stack([np.cos(angle), np.sin(angle)], 1)


def _source_panoramas(rng: np.random.Generator, covered: np.ndarray, count: int) -> EquirectBatch:
    """``count`` random panoramas observing ``covered`` (see the module docstring)."""
    h, w = covered.shape
    mask = torch.from_numpy(covered)[None].expand(count, h, w)
    rgb = torch.from_numpy(rng.random((count, h, w, 3), dtype=np.float32))
    range_m = torch.from_numpy(rng.uniform(0.5, 8.0, (count, h, w)).astype(np.float32))
    semantic = torch.from_numpy(rng.integers(1, NUM_CLASSES, (count, h, w)))
    xz = rng.uniform(-10.0, 10.0, (count, 2))
    position = np.stack([xz[:, 0], np.zeros(count), xz[:, 1]], 1).astype(np.float32)
    return EquirectBatch(
        rgb=torch.where(mask[..., None], rgb, 0.0),
        range_m=torch.where(mask, range_m, 0.0),
        semantic=torch.where(mask, semantic, 0),
        valid=mask.clone(),
        position=torch.from_numpy(position),
        heading=torch.from_numpy(rng.uniform(-np.pi, np.pi, count).astype(np.float32)),
    )


def _targets(rng: np.random.Generator, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Floor points 1-3 m from ``positions [N, 3]`` and the headings facing them."""
    count = len(positions)
    step = rng.uniform(1.0, 3.0, count)[:, None] * _unit(rng, count)
    xz = positions[:, [0, 2]] + step
    target = np.stack([xz[:, 0], positions[:, 1], xz[:, 1]], 1)
    heading = np.array([facing(p[[0, 2]], q) for p, q in zip(positions, xz, strict=True)])
    return target.astype(np.float32), heading.astype(np.float32)


def _observation(rng: np.random.Generator) -> dict[str, np.ndarray]:
    s = VIEW_SIZE_PX
    return {
        "rgb": rng.integers(0, 256, (12, s, s, 3), dtype=np.uint8),
        "depth": rng.uniform(0.5, 8.0, (12, s, s)).astype(np.float32),
        "semantic": rng.integers(0, NUM_CLASSES, (12, s, s)).astype(np.int16),
    }


def _peak_synthesize_bytes(model: SceneSynthesizer, source, position, heading) -> int:
    tracker = PeakTensorBytes()
    with tracker:
        out = model.synthesize(source, position, heading)
    del out
    return tracker.peak


def _onnx_synthesizer(model: SceneSynthesizer, folder: Path) -> SceneSynthesizer:
    """A copy of ``model`` whose two U-Nets run in ONNX Runtime on one thread, exported as
    ``onnx_engine.accelerate_synthesizer`` exports them (into ``folder``, not the cache)."""
    fast = copy.deepcopy(model)
    examples = engine.synthesizer_check_inputs(model.config)
    for name, example in zip(("structure", "image"), examples, strict=True):
        path = folder / f"{name}.onnx"
        engine.export_onnx(getattr(fast, name), [example], path)
        setattr(fast, name, engine.OnnxSubmodule(path, ["input_0"], threads=1))
    return fast


def run(quick: bool = False) -> dict:
    """Time the synthesizer's stages and ``imagine_many``; returns milliseconds (``_ms``) and
    MiB (``_mb``)."""
    repeats = 2 if quick else 7
    rng = np.random.default_rng(0)
    torch.manual_seed(0)
    config = SynthesizerConfig()
    synthesizer = SceneSynthesizer(config).eval()
    half = SynthesizerConfig(structure_channels=HALF_WIDTHS, image_channels=HALF_WIDTHS)
    half_width = SceneSynthesizer(half).eval()
    with tempfile.TemporaryDirectory() as folder:  # the sessions keep what they read
        accelerated = _onnx_synthesizer(synthesizer, Path(folder))
    predictor = WaypointPredictor(preset("cpu").waypoints.model).eval()
    imagination = LearnedImagination(synthesizer, predictor, VIEW_SIZE_PX)
    covered = ViewEquirectMap.build(VIEW_SIZE_PX, config.height_px).covered
    parameters = list(synthesizer.parameters())
    results: dict[str, object] = {
        "torch_threads": torch.get_num_threads(),
        "height_px": config.height_px,
        "width_px": 2 * config.height_px,
        "view_size_px": VIEW_SIZE_PX,
        "parameters": int(sum(p.numel() for p in parameters)),
        "parameter_mb": sum(p.numel() * p.element_size() for p in parameters) / MIB,
        "half_width_parameters": int(sum(p.numel() for p in half_width.parameters())),
    }
    states = []
    for _ in range(STATES):
        xz = rng.uniform(-10.0, 10.0, 2)
        heading = float(rng.uniform(-np.pi, np.pi))
        states.append(imagination.observe(_observation(rng), [xz[0], 0.0, xz[1]], heading))
    for count in BATCHES:
        source = _source_panoramas(rng, covered, count)
        target, heading = _targets(rng, source.position.numpy())
        position_t, heading_t = torch.from_numpy(target), torch.from_numpy(heading)

        def prepare(source=source, position_t=position_t, heading_t=heading_t):
            return synthesizer.prepare(source, position_t, heading_t)

        def synthesize(source=source, position_t=position_t, heading_t=heading_t):
            return synthesizer.synthesize(source, position_t, heading_t)

        # The tracked call also warms up prepare, forward and synthesize at this batch size.
        results[f"synthesize_{count}_peak_tensor_mb"] = (
            _peak_synthesize_bytes(synthesizer, source, position_t, heading_t) / MIB
        )
        inputs = prepare()
        results[f"prepare_{count}_ms"] = median_ms(prepare, repeats)
        with torch.no_grad():
            results[f"forward_{count}_ms"] = median_ms(lambda i=inputs: synthesizer(i), repeats)
        total = median_ms(synthesize, repeats)
        results[f"synthesize_{count}_ms"] = total
        results[f"per_panorama_{count}_ms"] = total / count
        with torch_threads(1):
            synthesize()  # warm up
            results[f"synthesize_{count}_1_thread_ms"] = median_ms(synthesize, repeats)

            def narrow(source=source, position_t=position_t, heading_t=heading_t):
                return half_width.synthesize(source, position_t, heading_t)

            narrow()  # warm up
            results[f"half_width_synthesize_{count}_1_thread_ms"] = median_ms(narrow, repeats)

            def onnx(source=source, position_t=position_t, heading_t=heading_t):
                return accelerated.synthesize(source, position_t, heading_t)

            onnx()  # warm up
            results[f"synthesize_{count}_onnx_1_thread_ms"] = median_ms(onnx, repeats)

        chosen = [states[i % STATES] for i in range(count)]
        positions = np.stack([s.position for s in chosen])
        waypoints = list(_targets(rng, positions)[0][:, [0, 2]].astype(np.float64))

        def imagine(chosen=chosen, waypoints=waypoints):
            return imagination.imagine_many(chosen, waypoints)

        imagine()  # warm up
        results[f"imagine_{count}_ms"] = median_ms(imagine, repeats)
    return results


if __name__ == "__main__":  # pragma: no cover
    print(json.dumps(run(quick="--quick" in sys.argv), indent=2))
