"""Training the scene synthesizer on pairs and chains of neighbouring viewpoints
(``synthesizer_data``), and scoring it against the bare reprojection and the copied source.

One epoch visits every directed edge of the training houses once. Each minibatch is either
``batch_size`` pairs, or (with probability ``data.chain_fraction``) ``batch_size`` chains of one
length drawn from ``min_chain_steps .. max_chain_steps``: the first steps of a chain are imagined
without gradients, and the loss is taken on the last one.

Loss per target panorama, over the pixels the views cover: cross-entropy of the semantic logits,
plus ``range_weight`` x the L1 error of the range as a fraction of ``max_range_m`` (pixels with
a true range only), plus ``rgb_weight`` x the L1 error of RGB in 0..1.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from ..checkpoint_kinds import KINDS
from ..training_configs import SynthesizerTrainingConfig
from ..world_model.synthesizer import (
    EquirectBatch,
    SceneSynthesizer,
    SynthesizerOutput,
    guidance_panorama,
)
from .loop import train
from .synthesizer_data import PanoramaStore, WalkSampler

KIND = KINDS["synthesizer"].card_kind
"""The card kind of a synthesizer checkpoint."""


@dataclass(frozen=True)
class Walks:
    """A minibatch: ``rows [B, L + 1]`` panorama rows, real source first."""

    rows: np.ndarray


def training_batches(
    sampler: WalkSampler,
    config: SynthesizerTrainingConfig,
    generator: torch.Generator,
):
    """One epoch of ``Walks`` (see the module docstring), seeded by ``generator``."""
    seed = int(torch.randint(0, 2**31 - 1, (1,), generator=generator))
    rng = np.random.default_rng(seed)
    pairs = sampler.pairs(rng)
    size = config.optim.batch_size
    data = config.data
    for start in range(0, len(pairs), size):
        chunk = pairs[start : start + size]
        if data.chain_fraction > 0 and rng.random() < data.chain_fraction:
            steps = int(rng.integers(data.min_chain_steps, data.max_chain_steps + 1))
            walks = [sampler.chain(steps, rng) for _ in range(len(chunk))]
            walks = [w for w in walks if w is not None]
            if walks:
                yield Walks(np.array(walks, dtype=np.int64))
                continue
        yield Walks(chunk)


def imagine_along(
    model: SceneSynthesizer, store: PanoramaStore, rows: np.ndarray, steps: int
) -> EquirectBatch:
    """Imagine without gradients from the real panoramas ``rows[:, 0]`` through
    ``rows[:, 1..steps]``; returns the panoramas imagined at ``rows[:, steps]``
    (``steps = 0`` returns the real sources)."""
    current = store.batch(rows[:, 0])
    for k in range(1, steps + 1):
        target = store.batch(rows[:, k])
        current = model.synthesize(current, target.position, target.heading)
    return current


def synthesis_loss(
    output: SynthesizerOutput, target: EquirectBatch, config: SynthesizerTrainingConfig
) -> torch.Tensor:
    """The training loss of one step (see the module docstring)."""
    valid = target.valid
    ce = F.cross_entropy(output.semantic_logits, target.semantic, reduction="none")[valid].mean()
    has_range = valid & (target.range_m > 0)
    true_fraction = target.range_m / config.model.max_range_m
    range_l1 = (output.range_fraction - true_fraction).abs()[has_range].mean()
    rgb_l1 = (output.rgb.permute(0, 2, 3, 1) - target.rgb).abs().mean(dim=-1)[valid].mean()
    return ce + config.range_weight * range_l1 + config.rgb_weight * rgb_l1


def walk_loss(model: SceneSynthesizer, store: PanoramaStore, walks: Walks, config) -> torch.Tensor:
    """Loss on the last step of each walk, the earlier steps imagined without gradients."""
    rows = walks.rows
    steps = rows.shape[1] - 1
    source = imagine_along(model, store, rows, steps - 1)
    target = store.batch(rows[:, steps])
    inputs = model.prepare(source, target.position, target.heading)
    return synthesis_loss(model(inputs), target, config)


@dataclass(frozen=True)
class StepScores:
    """Fidelity of imagined panoramas at one step: psnr (dB), ssim, depth error (m), semantic
    mIoU, each the mean over panoramas (mIoU over the accumulated confusion)."""

    psnr_db: float
    ssim: float
    depth_error_m: float
    miou: float
    count: int

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def score_panoramas(
    predicted: list[EquirectBatch], truth: list[EquirectBatch], num_classes: int
) -> StepScores:
    """Score ``predicted`` against ``truth`` (matching batches) over the covered pixels."""
    from ..evaluation.image_metrics import ConfusionMatrix, depth_error_m, psnr, ssim

    confusion = ConfusionMatrix(num_classes)
    p_db, s, d = [], [], []
    for p, t in zip(predicted, truth, strict=True):
        mask = t.valid.numpy()
        p_rgb = (p.rgb.clamp(0, 1) * 255).numpy()
        t_rgb = (t.rgb * 255).numpy()
        p_db.append(psnr(p_rgb, t_rgb, mask))
        s.append(ssim(p_rgb, t_rgb, mask))
        d.append(depth_error_m(p.range_m.numpy(), t.range_m.numpy(), mask))
        confusion.add(p.semantic.numpy(), t.semantic.numpy(), mask)
    return StepScores(
        psnr_db=float(np.concatenate(p_db).mean()),
        ssim=float(np.concatenate(s).mean()),
        depth_error_m=float(np.concatenate(d).mean()),
        miou=float(confusion.miou()),
        count=int(sum(len(x) for x in p_db)),
    )


VARIANTS = ("learned", "reprojection", "copy_memory")


def fidelity_by_step(
    model: SceneSynthesizer,
    store: PanoramaStore,
    walks: np.ndarray,
    batch_size: int = 16,
) -> dict[str, list[StepScores]]:
    """Scores per variant for steps ``1 .. L`` of the walks ``[P, L + 1]`` (rows of ``store``;
    a walk shorter than ``L`` steps is padded with -1 and counts only for its steps).

    ``learned`` imagines step k from its own step k - 1; ``reprojection`` is the real source's
    point cloud seen at step k's pose (holes left empty); ``copy_memory`` is the real source
    unchanged except turned to step k's heading (the nearest and only real panorama seen).
    """
    walks = np.asarray(walks, dtype=np.int64)
    steps = walks.shape[1] - 1
    collected: dict[str, list[list[EquirectBatch]]] = {
        v: [[] for _ in range(steps)] for v in VARIANTS
    }
    truths: list[list[EquirectBatch]] = [[] for _ in range(steps)]
    model.eval()
    for start in range(0, len(walks), batch_size):
        rows = walks[start : start + batch_size]
        source = store.batch(rows[:, 0])
        current = source
        active = np.arange(len(rows))
        for k in range(1, steps + 1):
            keep = rows[active, k] >= 0
            if not keep.any():
                break
            current = current.index(torch.from_numpy(np.flatnonzero(keep)))
            active = active[keep]
            target = store.batch(rows[active, k])
            truths[k - 1].append(target)
            current = model.synthesize(current, target.position, target.heading)
            collected["learned"][k - 1].append(current)
            inputs = model.prepare(
                source.index(torch.from_numpy(active)), target.position, target.heading
            )
            collected["reprojection"][k - 1].append(
                guidance_panorama(inputs, target.position, target.heading)
            )
            collected["copy_memory"][k - 1].append(
                EquirectBatch(
                    inputs.source_rgb,
                    inputs.source_range_m,
                    inputs.source_semantic,
                    inputs.source_valid,
                    target.position,
                    target.heading,
                )
            )
    c = model.config.num_classes
    return {
        v: [score_panoramas(collected[v][k], truths[k], c) for k in range(steps) if truths[k]]
        for v in VARIANTS
    }


def held_out_pairs(store: PanoramaStore, count: int, seed: int) -> np.ndarray:
    """A fixed set of ``count`` held-out pairs ``[P, 2]``."""
    sampler = WalkSampler(store)
    pairs = sampler.pairs(np.random.default_rng(seed))
    return pairs[:count]


def new_synthesizer(config: SynthesizerTrainingConfig) -> SceneSynthesizer:
    torch.manual_seed(config.optim.seed)
    return SceneSynthesizer(config.model)


def train_synthesizer(
    config: SynthesizerTrainingConfig,
    train_store: PanoramaStore,
    eval_store: PanoramaStore,
    run_dir: Path | None = None,
    on_step: Callable[[int, int, float], None] | None = None,
) -> tuple[SceneSynthesizer, list[dict[str, float]]]:
    """Train a synthesizer from scratch; after every epoch score held-out pairs (learned and bare
    reprojection). Returns the model (eval mode) and the history."""
    model = new_synthesizer(config)
    sampler = WalkSampler(train_store)
    pairs = held_out_pairs(eval_store, config.eval_pairs, config.data.data_seed + 1)

    def evaluate(m: SceneSynthesizer) -> dict[str, float]:
        scores = fidelity_by_step(m, eval_store, pairs)
        learned, bare = scores["learned"][0], scores["reprojection"][0]
        return {
            "val_psnr_db": learned.psnr_db,
            "val_depth_error_m": learned.depth_error_m,
            "val_miou": learned.miou,
            "val_reprojection_psnr_db": bare.psnr_db,
            "val_reprojection_depth_error_m": bare.depth_error_m,
            "val_reprojection_miou": bare.miou,
        }

    steps = -(-len(sampler.directed) // config.optim.batch_size)
    history = train(
        model,
        config.optim,
        lambda generator: training_batches(sampler, config, generator),
        lambda m, batch: walk_loss(m, train_store, batch, config),
        run_dir=run_dir,
        evaluate=evaluate,
        on_step=on_step,
        steps_per_epoch=steps,
    )
    return model, history


__all__ = [
    "KIND",
    "VARIANTS",
    "StepScores",
    "SynthesizerTrainingConfig",
    "Walks",
    "fidelity_by_step",
    "held_out_pairs",
    "imagine_along",
    "new_synthesizer",
    "score_panoramas",
    "synthesis_loss",
    "train_synthesizer",
    "training_batches",
    "walk_loss",
]
