"""The scene synthesizer: longitude equivariance of the network and of its geometric inputs, the
guidance gates at initialisation, multi-step imagination, the training data (panoramas, edges,
walks, batches), the loss, and training on the ``test`` preset's two houses beating the bare
reprojection on a held-out house."""

from __future__ import annotations

import json
import math
from dataclasses import fields, replace

import numpy as np
import pytest
import torch

from dreamwalker.checkpoint_kinds import KINDS
from dreamwalker.config import preset
from dreamwalker.data.generate import house_seeds
from dreamwalker.machine import machine_fingerprint, same_code_paths
from dreamwalker.training.checkpoint import card_path
from dreamwalker.training.synthesizer import (
    VARIANTS,
    Walks,
    fidelity_by_step,
    held_out_pairs,
    imagine_along,
    new_synthesizer,
    synthesis_loss,
    train_synthesizer,
    training_batches,
    walk_loss,
)
from dreamwalker.training.synthesizer_data import (
    PanoramaStore,
    WalkSampler,
    build_panoramas,
    house_panoramas,
)
from dreamwalker.world.scene import house_scene_id, load_scene
from dreamwalker.world_model.projection import turn_equirect
from dreamwalker.world_model.synthesizer import (
    EquirectBatch,
    SceneSynthesizer,
    SynthesizerConfig,
    SynthesizerInputs,
    SynthesizerOutput,
    _pad,
    guidance_panorama,
)

H = 16
W = 2 * H


TORCH_THREADS = 1
"""One torch thread for the whole module (``conftest.module_torch_threads``)."""


@pytest.fixture(scope="module")
def cfg():
    return preset("test")


@pytest.fixture(scope="module")
def seeds(cfg):
    return house_seeds(cfg.benchmark)


@pytest.fixture(scope="module")
def train_store(cfg, seeds):
    training = cfg.synthesizer
    return build_panoramas(seeds["train"], cfg.world, training.data, training.model.height_px)


@pytest.fixture(scope="module")
def eval_store(cfg, seeds):
    training = cfg.synthesizer
    data = replace(training.data, headings_per_node=1)
    return build_panoramas(seeds["val_unseen"][:1], cfg.world, data, training.model.height_px)


@pytest.fixture(scope="module")
def tiny_config(cfg):
    return cfg.synthesizer.model


@pytest.fixture(scope="module")
def fresh_model(tiny_config):
    torch.manual_seed(0)
    return SceneSynthesizer(tiny_config).eval()


def random_inputs(config: SynthesizerConfig, batch: int = 2, seed: int = 0) -> SynthesizerInputs:
    g = torch.Generator().manual_seed(seed)
    c = config.num_classes
    shape = (batch, H, W)
    return SynthesizerInputs(
        guidance_rgb=torch.rand(*shape, 3, generator=g),
        guidance_range_m=torch.rand(*shape, generator=g) * 8,
        guidance_semantic=torch.randint(0, c, shape, generator=g),
        guidance_mask=torch.rand(*shape, generator=g) < 0.5,
        source_rgb=torch.rand(*shape, 3, generator=g),
        source_range_m=torch.rand(*shape, generator=g) * 8,
        source_semantic=torch.randint(0, c, shape, generator=g),
        source_valid=torch.rand(*shape, generator=g) < 0.7,
        offset=torch.randn(batch, 2, H, W, generator=g),
    )


def roll_inputs(inputs: SynthesizerInputs, k: int) -> SynthesizerInputs:
    rolled = {}
    for f in fields(inputs):
        value = getattr(inputs, f.name)
        rolled[f.name] = torch.roll(value, k, dims=3 if f.name == "offset" else 2)
    return SynthesizerInputs(**rolled)


# --- the network ------------------------------------------------------------------------------


def test_pad_is_circular_in_longitude_and_replicated_in_latitude():
    x = torch.arange(12, dtype=torch.float32).reshape(1, 1, 3, 4)
    p = _pad(x)
    assert p.shape == (1, 1, 5, 6)
    # Column -1 is the last column, column W is the first (rows 1..3 are the real rows).
    torch.testing.assert_close(p[0, 0, 1:4, 0], x[0, 0, :, 3])
    torch.testing.assert_close(p[0, 0, 1:4, 5], x[0, 0, :, 0])
    # The rows above and below repeat the first and last rows (wrapped columns included).
    torch.testing.assert_close(p[0, 0, 0], p[0, 0, 1])
    torch.testing.assert_close(p[0, 0, 4], p[0, 0, 3])


@pytest.mark.parametrize("k", [4, 8, -4, 20])
def test_rolling_every_input_rolls_the_output(fresh_model, k):
    # The U-Net pools twice (levels 8, 16, 16), so it commutes with rolls by multiples of 4
    # columns; with non-circular padding the columns near the seam would differ.
    inputs = random_inputs(fresh_model.config)
    with torch.no_grad():
        out = fresh_model(inputs)
        rolled = fresh_model(roll_inputs(inputs, k))
    torch.testing.assert_close(rolled.semantic_logits, torch.roll(out.semantic_logits, k, 3),
                               atol=1e-5, rtol=1e-5)  # fmt: skip
    torch.testing.assert_close(rolled.range_fraction, torch.roll(out.range_fraction, k, 2),
                               atol=1e-5, rtol=1e-5)  # fmt: skip
    torch.testing.assert_close(rolled.rgb, torch.roll(out.rgb, k, 3), atol=1e-5, rtol=1e-5)


def test_the_seam_is_not_an_edge(fresh_model):
    # A change confined to the last column moves column 0 (its neighbour across the seam) about
    # as much as column W - 2 (its neighbour inside the image), and far more than the middle.
    inputs = random_inputs(fresh_model.config, batch=1, seed=3)
    source_range = inputs.source_range_m.clone()
    source_range[:, :, W - 1] += 5.0
    changed = replace(inputs, source_range_m=source_range)
    with torch.no_grad():
        delta = (fresh_model(changed).range_fraction - fresh_model(inputs).range_fraction).abs()
    per_column = delta.mean(dim=(0, 1))
    assert per_column[0] > 3 * per_column[W // 2]
    assert per_column[0] > 0.3 * per_column[W - 2]


def test_prepare_turns_exactly_with_the_target_heading(fresh_model, eval_store):
    # Turning the target by k columns rolls every geometric input by k columns, even for k that
    # are not multiples of the pooling; the network then commutes for multiples of 4.
    source = eval_store.batch([0, 1, 2])
    target = eval_store.batch([3, 4, 5])
    base = fresh_model.prepare(source, target.position, target.heading)
    for k in (1, 3, 4):
        turn = torch.full((3,), k * 2 * math.pi / W)
        turned = fresh_model.prepare(source, target.position, target.heading + turn)
        for f in fields(base):
            if f.name == "offset":
                torch.testing.assert_close(getattr(turned, f.name), torch.roll(base.offset, k, 3),
                                           atol=1e-5, rtol=0)  # fmt: skip
            else:
                torch.testing.assert_close(
                    getattr(turned, f.name), turn_equirect(getattr(base, f.name), turn)
                )
    turn = torch.full((3,), 4 * 2 * math.pi / W)
    a = fresh_model.synthesize(source, target.position, target.heading)
    b = fresh_model.synthesize(source, target.position, target.heading + turn)
    torch.testing.assert_close(b.rgb, turn_equirect(a.rgb, turn), atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(b.range_m, turn_equirect(a.range_m, turn), atol=1e-4, rtol=1e-5)


def test_prepare_at_the_source_pose_gives_zero_offset_and_the_source_itself(
    tiny_config, eval_store
):
    source = eval_store.batch([0, 5])
    model = SceneSynthesizer(replace(tiny_config, splat_px=0))
    inputs = model.prepare(source, source.position, source.heading)
    assert torch.count_nonzero(inputs.offset) == 0
    torch.testing.assert_close(inputs.source_rgb, source.rgb)
    torch.testing.assert_close(inputs.source_range_m, source.range_m)
    assert torch.equal(inputs.source_valid, source.valid)
    known = source.valid & (source.range_m > 0)
    assert torch.equal(inputs.guidance_mask, known)
    torch.testing.assert_close(inputs.guidance_range_m[known], source.range_m[known],
                               atol=1e-4, rtol=1e-5)  # fmt: skip
    torch.testing.assert_close(inputs.guidance_rgb[known], source.rgb[known])
    assert torch.equal(inputs.guidance_semantic[known], source.semantic[known])


def test_splatted_guidance_at_the_source_pose_is_a_near_first_dilation(fresh_model, eval_store):
    # With 1-pixel splats a point also occludes what lies behind it in the 8 pixels around its
    # own (the splat is its size): at the source pose each pixel keeps the nearest point of its
    # 3 x 3 neighbourhood (up to the 2 % tie-break), so the range can only shrink, and it keeps
    # its own point where it is the nearest around.
    assert fresh_model.config.splat_px == 1
    source = eval_store.batch(list(range(len(eval_store))))
    inputs = fresh_model.prepare(source, source.position, source.heading)
    known = source.valid & (source.range_m > 0)
    assert inputs.guidance_mask[known].all()
    assert (inputs.guidance_range_m[known] <= source.range_m[known] * 1.0001 + 1e-4).all()
    padded = torch.nn.functional.pad(
        torch.where(known, source.range_m, torch.tensor(float("inf")))[:, None],
        (1, 1, 1, 1), mode="constant", value=float("inf"),
    )  # fmt: skip
    neighbourhood_min = -torch.nn.functional.max_pool2d(-padded, 3, stride=1)[:, 0]
    nearest_around = known & (source.range_m <= neighbourhood_min * 1.02)
    own = (inputs.guidance_range_m - source.range_m).abs() < 1e-3
    assert own[nearest_around].float().mean() > 0.95


def test_offset_is_the_source_eye_minus_the_target_eye_along_each_pixel(fresh_model, eval_store):
    source = eval_store.batch([0])
    heading = float(source.heading[0])
    ahead = torch.tensor([[-math.sin(heading), 0.0, -math.cos(heading)]])
    target_position = source.position + 1.5 * ahead  # 1.5 m straight ahead, same heading
    inputs = fresh_model.prepare(source, target_position, source.heading)
    scale = fresh_model.config.offset_scale_m
    half = math.pi / W  # column 0's centre is half a column clockwise of the heading
    # Looking ahead the source is behind (negative); looking back it is in front.
    np.testing.assert_allclose(inputs.offset[0, 0, :, 0], -1.5 * math.cos(half) / scale,
                               atol=1e-5)  # fmt: skip
    np.testing.assert_allclose(inputs.offset[0, 0, :, W // 2], 1.5 * math.cos(half) / scale,
                               atol=1e-5)  # fmt: skip
    # Looking right (a quarter turn clockwise) the offset has no component along the ray.
    np.testing.assert_allclose(
        inputs.offset[0, 0, :, W // 4 - 1 : W // 4 + 1].mean(-1), 0.0, atol=1e-5
    )
    assert float(inputs.offset[0, 1, 0, W // 4].abs()) == pytest.approx(1.5 / scale, abs=0.05)


def test_gates_start_near_the_guidance(fresh_model):
    inputs = random_inputs(fresh_model.config, batch=2, seed=1)
    with torch.no_grad():
        out = fresh_model(inputs)
    mask = inputs.guidance_mask
    guided_range = (inputs.guidance_range_m / fresh_model.config.max_range_m).clamp(0, 1)
    range_error = (out.range_fraction - guided_range).abs()
    rgb_error = (out.rgb.permute(0, 2, 3, 1) - inputs.guidance_rgb).abs().mean(-1)
    # sigmoid(2) = 0.88 toward the guidance: at most 0.12 of the way to the prediction.
    assert range_error[mask].mean() < 0.15
    assert rgb_error[mask].mean() < 0.15
    # Unguided pixels follow the network alone and are far from the (unused) guidance values.
    assert range_error[~mask].mean() > 2 * range_error[mask].mean()
    assert rgb_error[~mask].mean() > 2 * rgb_error[mask].mean()
    argmax = out.semantic_logits.argmax(dim=1)
    assert (argmax == inputs.guidance_semantic)[mask].float().mean() > 0.9
    assert (argmax == inputs.guidance_semantic)[~mask].float().mean() < 0.2


def test_imagining_from_an_imagination_keeps_the_form(fresh_model, eval_store):
    rows = np.array([[0, 3, 6], [1, 4, 7]])
    source = eval_store.batch(rows[:, 0])
    first_target = eval_store.batch(rows[:, 1])
    second_target = eval_store.batch(rows[:, 2])
    first = fresh_model.synthesize(source, first_target.position, first_target.heading)
    second = fresh_model.synthesize(first, second_target.position, second_target.heading)
    again = fresh_model.synthesize(first, second_target.position, second_target.heading)
    for previous, imagined, target in ((source, first, first_target),
                                       (first, second, second_target)):  # fmt: skip
        assert imagined.rgb.shape == (2, H, W, 3) and imagined.rgb.dtype == torch.float32
        assert imagined.range_m.shape == imagined.semantic.shape == imagined.valid.shape
        assert imagined.semantic.dtype == torch.int64
        assert torch.equal(imagined.position, target.position)
        assert torch.equal(imagined.heading, target.heading)
        turn = target.heading - previous.heading
        assert torch.equal(imagined.valid, turn_equirect(previous.valid, turn))
        outside = ~imagined.valid
        assert not imagined.rgb[outside].any() and not imagined.range_m[outside].any()
        assert not imagined.semantic[outside].any()
        assert 0 <= float(imagined.range_m.min()) <= float(imagined.range_m.max()) <= 10.0
        assert 0 <= float(imagined.rgb.min()) and float(imagined.rgb.max()) <= 1.0
    for a, b in zip(second.tensors(), again.tensors(), strict=True):
        assert torch.equal(a, b)
    along = imagine_along(fresh_model, eval_store, rows, 2)
    for a, b in zip(along.tensors(), second.tensors(), strict=True):
        assert torch.equal(a, b)
    real = imagine_along(fresh_model, eval_store, rows, 0)
    assert torch.equal(real.rgb, source.rgb)


def test_guidance_panorama_is_the_reprojection_with_holes(fresh_model, eval_store):
    source = eval_store.batch([0, 1])
    target = eval_store.batch([4, 5])
    inputs = fresh_model.prepare(source, target.position, target.heading)
    bare = guidance_panorama(inputs, target.position, target.heading)
    mask = inputs.guidance_mask
    assert 0.2 < float(mask.float().mean()) < 1.0
    assert torch.equal(bare.range_m[mask], inputs.guidance_range_m[mask])
    assert not bare.range_m[~mask].any() and not bare.rgb[~mask].any()
    assert torch.equal(bare.valid, inputs.source_valid)


# --- the loss ---------------------------------------------------------------------------------


def perfect_output(target: EquirectBatch, config: SynthesizerConfig) -> SynthesizerOutput:
    logits = 20.0 * torch.nn.functional.one_hot(target.semantic, config.num_classes).float()
    return SynthesizerOutput(
        semantic_logits=logits.permute(0, 3, 1, 2),
        range_fraction=target.range_m / config.max_range_m,
        rgb=target.rgb.permute(0, 3, 1, 2),
    )


def test_synthesis_loss_is_lowest_for_the_true_target(cfg, eval_store):
    training = cfg.synthesizer
    truth = eval_store.batch([0, 1])
    wrong = eval_store.batch([6, 9])
    output = perfect_output(truth, training.model)
    right_loss = float(synthesis_loss(output, truth, training))
    wrong_loss = float(synthesis_loss(output, wrong, training))
    assert right_loss < 1e-6
    assert wrong_loss > 1.0
    # Pixels the views do not cover do not count.
    scrambled = EquirectBatch(
        rgb=torch.where(truth.valid[..., None], truth.rgb, 1.0 - truth.rgb),
        range_m=torch.where(truth.valid, truth.range_m, 9.0),
        semantic=torch.where(truth.valid, truth.semantic, 7),
        valid=truth.valid,
        position=truth.position,
        heading=truth.heading,
    )
    assert float(synthesis_loss(output, scrambled, training)) == pytest.approx(right_loss, abs=1e-6)
    # Each term counts: a wrong range alone raises the loss by range_weight x its L1 error.
    off = replace(output, range_fraction=output.range_fraction + 0.1)
    raised = float(synthesis_loss(off, truth, training)) - right_loss
    assert raised == pytest.approx(training.range_weight * 0.1, rel=1e-3)


def test_walk_loss_trains_only_the_last_step(cfg, train_store, fresh_model):
    training = cfg.synthesizer
    sampler = WalkSampler(train_store)
    chain = sampler.chain(3, np.random.default_rng(0))
    assert chain is not None
    walks = Walks(np.array([chain], dtype=np.int64))
    loss = walk_loss(fresh_model, train_store, walks, training)
    fresh_model.zero_grad()
    loss.backward()
    assert loss.ndim == 0 and math.isfinite(float(loss.detach()))
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in fresh_model.parameters())
    rows = walks.rows
    source = imagine_along(fresh_model, train_store, rows, 2)
    target = train_store.batch(rows[:, 3])
    with torch.no_grad():
        expected = synthesis_loss(
            fresh_model(fresh_model.prepare(source, target.position, target.heading)),
            target,
            training,
        )
    assert float(loss.detach()) == pytest.approx(float(expected), rel=1e-5)
    fresh_model.zero_grad()


# --- data -------------------------------------------------------------------------------------


def test_house_panoramas_are_seeded(cfg):
    data = cfg.synthesizer.data
    a = house_panoramas(1, cfg.world, data, H)
    b = house_panoramas(1, cfg.world, data, H)
    for name in PanoramaStore.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    other = house_panoramas(1, cfg.world, replace(data, data_seed=7), H)
    assert not np.allclose(a.heading, other.heading)
    graph = load_scene(house_scene_id(1), cfg.world).viewpoint_graph
    assert len(a) == graph.num_nodes * data.headings_per_node
    assert a.rgb.shape == (len(a), H, W, 3) and a.rgb.dtype == np.uint8
    assert a.range_m.dtype == np.float16 and a.semantic.dtype == np.uint8
    assert np.all((a.heading >= -math.pi) & (a.heading < math.pi))
    assert (a.house == 1).all()
    np.testing.assert_array_equal(a.position, graph.positions[a.node])
    # Only covered pixels carry data.
    assert not a.rgb[:, ~a.covered].any() and not a.range_m[:, ~a.covered].any()
    assert a.range_m[:, a.covered].astype(np.float32).mean() > 0.5


def test_edges_are_no_longer_than_max_pair(cfg):
    data = cfg.synthesizer.data
    graph = load_scene(house_scene_id(1), cfg.world).viewpoint_graph
    for limit in (data.max_pair_m, 2.0):
        store = house_panoramas(1, cfg.world, replace(data, max_pair_m=limit), H)
        position_of = {int(n): store.position[i] for i, n in enumerate(store.node)}
        lengths = [
            np.linalg.norm(position_of[a][[0, 2]] - position_of[b][[0, 2]]) for a, b in store.edges
        ]
        assert max(lengths) <= limit
        assert len(store.edges) == int((graph.edge_lengths <= limit).sum())
    assert int((graph.edge_lengths <= 2.0).sum()) < int((graph.edge_lengths <= 3.0).sum())


def test_npz_round_trip_and_cache(cfg, tmp_path, train_store):
    path = tmp_path / "house.npz"
    path.write_bytes(train_store.to_npz_bytes())
    back = PanoramaStore.from_npz(path)
    for name in PanoramaStore.__dataclass_fields__:
        a, b = getattr(train_store, name), getattr(back, name)
        assert a.dtype == b.dtype, name
        np.testing.assert_array_equal(a, b)
    # build_panoramas reads cached houses instead of rendering them again.
    data = cfg.synthesizer.data
    cache = tmp_path / "cache"
    reports = []
    first = build_panoramas(
        [2, 1], cfg.world, data, H, cache, on_house=lambda *r: reports.append(r)
    )
    assert sorted(p.name for p in cache.iterdir()) == ["house_00001.npz", "house_00002.npz"]
    assert reports[-1] == (2, 2)
    reports.clear()
    second = build_panoramas(
        [2, 1], cfg.world, data, H, cache, on_house=lambda *r: reports.append(r)
    )
    assert reports == [(2, 2)]  # nothing left to render
    for name in PanoramaStore.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(first, name), getattr(second, name))
    assert first.house[0] == 2 and first.house[-1] == 1  # in the order asked


def test_concatenated_houses_keep_viewpoints_apart(train_store, seeds):
    houses = seeds["train"]
    assert set(train_store.house.tolist()) == set(houses)
    house_of = {}
    for node, house in zip(train_store.node.tolist(), train_store.house.tolist(), strict=True):
        assert house_of.setdefault(node, house) == house  # one house per viewpoint id
    for a, b in train_store.edges.tolist():
        assert house_of[a] == house_of[b]


def test_pairs_cover_every_directed_edge_once(train_store):
    sampler = WalkSampler(train_store)
    rng = np.random.default_rng(0)
    pairs = sampler.pairs(rng)
    assert pairs.shape == (2 * len(train_store.edges), 2)
    nodes = train_store.node
    directed = [(int(nodes[a]), int(nodes[b])) for a, b in pairs]
    assert len(set(directed)) == len(directed)
    expected = {(a, b) for a, b in train_store.edges.tolist()}
    expected |= {(b, a) for a, b in expected}
    assert set(directed) == expected
    assert not np.array_equal(pairs, sampler.pairs(np.random.default_rng(1)))


def test_chains_walk_along_edges_without_repeats(train_store):
    sampler = WalkSampler(train_store)
    edges = {tuple(e) for e in train_store.edges.tolist()}
    rng = np.random.default_rng(3)
    for steps in (1, 2, 4, 6):
        for _ in range(10):
            walk = sampler.chain(steps, rng)
            assert walk is not None and len(walk) == steps + 1
            nodes = [int(train_store.node[r]) for r in walk]
            assert len(set(nodes)) == len(nodes)
            for a, b in zip(nodes, nodes[1:], strict=False):
                assert (a, b) in edges or (b, a) in edges
    assert sampler.chain(len(set(train_store.node.tolist())) + 5, rng) is None


def test_training_batches_are_seeded(cfg, train_store):
    training = cfg.synthesizer
    sampler = WalkSampler(train_store)

    def epoch(seed):
        return [
            w.rows for w in training_batches(sampler, training, torch.Generator().manual_seed(seed))
        ]

    a, b, c = epoch(5), epoch(5), epoch(6)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert any(len(x) != len(y) or not np.array_equal(x, y) for x, y in zip(a, c, strict=False))
    edges = {tuple(e) for e in train_store.edges.tolist()}
    lengths = set()
    for rows in a + c:
        assert 1 <= len(rows) <= training.optim.batch_size
        steps = rows.shape[1] - 1
        lengths.add(steps)
        assert steps == 1 or training.data.min_chain_steps <= steps <= training.data.max_chain_steps
        for walk in rows:
            nodes = train_store.node[walk].tolist()
            for x, y in zip(nodes, nodes[1:], strict=False):
                assert (x, y) in edges or (y, x) in edges
    assert 1 in lengths and len(lengths) > 1  # both pairs and chains
    # Without chains an epoch is every directed edge once.
    pairs_only = replace(training, data=replace(training.data, chain_fraction=0.0))
    rows = np.concatenate(
        list(
            w.rows for w in training_batches(sampler, pairs_only, torch.Generator().manual_seed(5))
        )
    )
    assert rows.shape == (2 * len(train_store.edges), 2)


def test_held_out_pairs_are_fixed(eval_store):
    a = held_out_pairs(eval_store, 10, 1)
    assert a.shape == (10, 2)
    np.testing.assert_array_equal(a, held_out_pairs(eval_store, 10, 1))
    assert len(held_out_pairs(eval_store, 10_000, 1)) == 2 * len(eval_store.edges)


# --- learning ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def trained(cfg, train_store, eval_store):
    return train_synthesizer(cfg.synthesizer, train_store, eval_store)


def test_training_beats_the_bare_reprojection_on_a_held_out_house(cfg, trained, eval_store, seeds):
    training = cfg.synthesizer
    model, history = trained
    assert [h["epoch"] for h in history] == list(range(1, training.optim.epochs + 1))
    assert history[-1]["train_loss"] < 0.9 * history[0]["train_loss"]
    assert not set(eval_store.house.tolist()) & set(seeds["train"])
    pairs = held_out_pairs(eval_store, training.eval_pairs, training.data.data_seed + 1)
    scores = fidelity_by_step(model, eval_store, pairs)
    assert set(scores) == set(VARIANTS)
    learned, bare, copy = (scores[v][0] for v in ("learned", "reprojection", "copy_memory"))
    assert learned.count == bare.count == len(pairs)
    assert learned.psnr_db > bare.psnr_db + 2.0
    assert learned.depth_error_m < bare.depth_error_m - 0.05
    assert learned.depth_error_m < copy.depth_error_m
    assert learned.psnr_db > copy.psnr_db
    # It learned: the same network before training is worse at depth and colour.
    untrained = fidelity_by_step(new_synthesizer(training), eval_store, pairs)["learned"][0]
    assert learned.depth_error_m < untrained.depth_error_m - 0.1
    assert learned.psnr_db > untrained.psnr_db
    # The history's last scores are the returned model's.
    assert history[-1]["val_psnr_db"] == pytest.approx(learned.psnr_db, rel=1e-6)
    assert history[-1]["val_reprojection_depth_error_m"] == pytest.approx(bare.depth_error_m)


def test_the_shipped_test_checkpoint_is_what_training_makes(trained):
    """Number for number (to 1 %) where this process runs the card's torch build on the same
    kernels with the same threads (``machine.same_code_paths``): a reduction summed in another
    order drifts over a training run (12 % after 4 epochs with two threads against one). On
    other code paths the run must still learn as the card's did."""
    _, history = trained
    card_file = card_path(KINDS["synthesizer"].shipped_path("test"))
    card = json.loads(card_file.read_text())
    assert len(card["history"]) == len(history)
    if same_code_paths(card.get("machine"), machine_fingerprint()):
        for ours, shipped in zip(history, card["history"], strict=True):
            for key, value in shipped.items():
                assert ours[key] == pytest.approx(value, rel=1e-2), key
    else:
        for run in (history, card["history"]):
            assert run[-1]["train_loss"] < 0.9 * run[0]["train_loss"]
            assert run[-1]["val_psnr_db"] > run[-1]["val_reprojection_psnr_db"]


def test_fidelity_by_step_imagines_from_itself_but_reprojects_the_real_source(trained, eval_store):
    model, _ = trained
    sampler = WalkSampler(eval_store)
    rng = np.random.default_rng(0)
    walks = np.array([sampler.chain(2, rng) for _ in range(6)], dtype=np.int64)
    scores = fidelity_by_step(model, eval_store, walks, batch_size=4)
    assert all(len(scores[v]) == 2 for v in VARIANTS)
    first = fidelity_by_step(model, eval_store, walks[:, :2])
    for v in VARIANTS:
        assert scores[v][0].psnr_db == pytest.approx(first[v][0].psnr_db, rel=1e-6)
    skip = fidelity_by_step(model, eval_store, walks[:, [0, 2]])
    for v in ("reprojection", "copy_memory"):
        assert scores[v][1].psnr_db == pytest.approx(skip[v][0].psnr_db, rel=1e-6)
        assert scores[v][1].depth_error_m == pytest.approx(skip[v][0].depth_error_m, rel=1e-6)
    # The learned second step reads its own first imagination, not the real source.
    assert scores["learned"][1].psnr_db != pytest.approx(skip["learned"][0].psnr_db, rel=1e-6)


def test_fidelity_by_step_counts_padded_walks_only_for_their_steps(trained, eval_store):
    model, _ = trained
    sampler = WalkSampler(eval_store)
    rng = np.random.default_rng(1)
    chains = np.array([sampler.chain(2, rng) for _ in range(4)], dtype=np.int64)
    pairs = held_out_pairs(eval_store, 3, 5)
    padded = np.concatenate([chains, np.concatenate([pairs, np.full((3, 1), -1)], axis=1)])
    scores = fidelity_by_step(model, eval_store, padded, batch_size=5)
    assert [s.count for s in scores["learned"]] == [7, 4]
    full = fidelity_by_step(model, eval_store, chains)
    for v in VARIANTS:
        assert scores[v][1].depth_error_m == pytest.approx(full[v][1].depth_error_m, rel=1e-6)
        assert scores[v][1].psnr_db == pytest.approx(full[v][1].psnr_db, rel=1e-6)


def test_the_module_runs_on_one_torch_thread(trained):
    # conftest.module_torch_threads honours TORCH_THREADS, also while module fixtures train.
    assert torch.get_num_threads() == 1
