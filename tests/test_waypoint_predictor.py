"""The waypoint predictor: its view layout, exact augmentation, checkpoints, and that it learns
(the ``test`` preset trained end to end by ``dreamwalker train waypoints`` beats the depth
baseline on a held-out house)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from dreamwalker.checkpoint_kinds import load
from dreamwalker.cli import app
from dreamwalker.config import preset
from dreamwalker.errors import CheckpointError
from dreamwalker.perception.encoders import EncoderConfig
from dreamwalker.perception.waypoint_targets import true_neighbours, waypoint_target
from dreamwalker.perception.waypoints import (
    WaypointPredictor,
    WaypointPredictorConfig,
    neighbour_attention_mask,
    predict_waypoints,
)
from dreamwalker.training.checkpoint import load_weights, save_checkpoint
from dreamwalker.training.loop import OptimConfig, train
from dreamwalker.training.waypoints import augment, rotate_and_mirror
from dreamwalker.world.scene import house_scene_id, load_scene
from test_cli import invoke

TINY = WaypointPredictorConfig(
    encoder=EncoderConfig(
        input_size_px=16, rgb_channels=(4, 8), depth_channels=(4, 8), rgb_dim=8, depth_dim=8
    ),
    d_model=16,
    heads=2,
    layers=1,
    dropout=0.0,
)


def random_panoramas(batch: int, size: int = 16, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    rgb = torch.randint(0, 256, (batch, 12, size, size, 3), generator=g, dtype=torch.uint8)
    depth = torch.rand((batch, 12, size, size), generator=g) * 5.0
    return rgb, depth


def test_attention_mask_lets_each_view_see_itself_and_its_two_neighbours():
    blocked = neighbour_attention_mask()
    allowed = ~blocked
    assert allowed.sum(dim=1).tolist() == [3] * 12
    assert allowed[0, 11] and allowed[0, 1] and allowed[0, 0] and not allowed[0, 2]
    assert allowed[11, 0] and allowed[11, 10]


def test_a_view_changes_only_the_angle_bins_of_itself_and_its_neighbours():
    """With one transformer layer, view 6 reaches views 5..7, whose bins are 10k-5 .. 10k+4."""
    torch.manual_seed(0)
    model = WaypointPredictor(TINY).eval()
    rgb, depth = random_panoramas(1)
    before = model(rgb, depth)[0]
    rgb2, depth2 = rgb.clone(), depth.clone()
    rgb2[0, 6] = 255 - rgb2[0, 6]
    depth2[0, 6] = depth2[0, 6] + 2.0
    changed = (model(rgb2, depth2)[0] - before).abs().amax(dim=1) > 1e-6
    expected = torch.zeros(120, dtype=torch.bool)
    expected[45:75] = True  # views 5, 6, 7 -> bins 45..74
    assert torch.equal(changed, expected)


def test_augmentation_matches_a_panorama_rendered_at_the_rotated_heading(test_config):
    scene = load_scene(house_scene_id(1), test_config.world)
    graph = scene.viewpoint_graph
    node = 0
    position = graph.positions[node]
    heading = 0.3
    near = true_neighbours(graph, scene.navigator, position, node)
    shift = 2
    a = scene.renderer.render(position, heading)
    b = scene.renderer.render(position, heading - shift * math.pi / 6)
    ta = waypoint_target(scene.navigator, position, heading, near)
    tb = waypoint_target(scene.navigator, position, heading - shift * math.pi / 6, near)

    r2, d2, t2 = rotate_and_mirror(
        torch.from_numpy(a.rgb), torch.from_numpy(a.depth), torch.from_numpy(ta), shift, False
    )
    assert np.abs(d2.numpy() - b.depth).max() < 0.05
    assert np.mean(np.abs(r2.numpy().astype(int) - b.rgb.astype(int)) > 8) < 0.02
    assert np.abs(t2.numpy() - tb).max() < 0.2  # bins are quantised; peaks agree
    assert t2.numpy().max() > 0.9


def test_mirror_is_an_involution_and_reverses_angles():
    rgb, depth = random_panoramas(1)
    target = torch.rand(120, 12)
    once = rotate_and_mirror(rgb[0], depth[0], target, 0, True)
    twice = rotate_and_mirror(*once, 0, True)
    for x, y in zip(twice, (rgb[0], depth[0], target), strict=True):
        assert torch.equal(x, y)
    assert torch.equal(once[2][1], target[119]) and torch.equal(once[2][0], target[0])
    assert torch.equal(once[0][1], rgb[0, 11].flip(1)) and torch.equal(
        once[0][0], rgb[0, 0].flip(1)
    )


def test_random_augmentation_of_a_batch_is_seeded():
    rgb, depth = random_panoramas(4)
    target = torch.rand(4, 120, 12)
    a = augment(rgb, depth, target, torch.Generator().manual_seed(5))
    b = augment(rgb, depth, target, torch.Generator().manual_seed(5))
    assert all(torch.equal(x, y) for x, y in zip(a, b, strict=True))
    assert a[2].sum().item() == pytest.approx(target.sum().item(), rel=1e-5)


def test_checkpoint_round_trip_and_clear_errors(tmp_path):
    torch.manual_seed(1)
    model = WaypointPredictor(TINY).eval()
    from dataclasses import asdict

    weights = save_checkpoint(
        tmp_path / "w.safetensors", model, {"kind": "waypoint_predictor", "config": asdict(TINY)}
    )
    loaded = load("waypoints", weights)
    rgb, depth = random_panoramas(2)
    assert torch.equal(loaded(rgb, depth), model(rgb, depth))
    card = json.loads((tmp_path / "w.json").read_text())
    assert card["kind"] == "waypoint_predictor" and "created" in card

    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(weights.read_bytes()[:100])
    (tmp_path / "bad.json").write_text((tmp_path / "w.json").read_text())
    with pytest.raises(CheckpointError, match="bad.safetensors"):
        load("waypoints", bad)
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(CheckpointError, match="bad.json"):
        load("waypoints", bad)
    other = WaypointPredictor(
        WaypointPredictorConfig(encoder=TINY.encoder, d_model=24, heads=2, layers=1)
    )
    with pytest.raises(CheckpointError, match="shape"):
        load_weights(weights, other)
    with pytest.raises(CheckpointError, match="not found"):
        load("waypoints", tmp_path / "missing.safetensors")


def test_training_resumes_to_the_same_weights_as_an_uninterrupted_run(tmp_path):
    torch.manual_seed(0)
    x = torch.randn(64, 4)
    y = x @ torch.tensor([1.0, -2.0, 0.5, 3.0]) + 0.1

    def batches(generator):
        order = torch.randperm(64, generator=generator)
        for i in range(0, 64, 16):
            yield x[order[i : i + 16]], y[order[i : i + 16]]

    def loss_fn(model, batch):
        return (model(batch[0]).squeeze(-1) - batch[1]).square().mean()

    def fresh():
        torch.manual_seed(3)
        return torch.nn.Sequential(torch.nn.Linear(4, 8), torch.nn.ReLU(), torch.nn.Linear(8, 1))

    optim = OptimConfig(epochs=4, learning_rate=1e-2)
    straight = fresh()
    history = train(straight, optim, batches, loss_fn, tmp_path / "a", steps_per_epoch=4)
    assert history[-1]["train_loss"] < history[0]["train_loss"]

    class Killed(Exception):
        pass

    def kill_in_third_epoch(epoch, step, loss):
        if epoch == 2 and step == 1:
            raise Killed

    with pytest.raises(Killed):
        train(
            fresh(),
            optim,
            batches,
            loss_fn,
            tmp_path / "b",
            on_step=kill_in_third_epoch,
            steps_per_epoch=4,
        )
    saved = torch.load(tmp_path / "b" / "state.pt", weights_only=True)
    assert saved["epoch"] == 2
    resumed = fresh()
    again = train(resumed, optim, batches, loss_fn, tmp_path / "b", steps_per_epoch=4)
    assert [h["epoch"] for h in again] == [1, 2, 3, 4]
    for a, b in zip(resumed.state_dict().values(), straight.state_dict().values(), strict=True):
        assert torch.equal(a, b)


def test_train_waypoints_command_learns_and_beats_the_depth_baseline(tmp_path):
    """The ``test`` preset end to end: 2 train houses, scored on the held-out val_unseen house."""
    weights = tmp_path / "wp.safetensors"
    run = tmp_path / "run"
    args = ("train", "waypoints", "--preset", "test", "--run-dir", run, "--weights", weights)
    result = invoke(*args, "--workers", "1")
    assert result.exit_code == 0, result.output
    card = json.loads(weights.with_suffix(".json").read_text())
    assert card["command"] == (
        f"dreamwalker train waypoints --preset test --run-dir {run} --weights {weights} --workers 1"
    )
    history = card["history"]
    assert history[-1]["train_loss"] < 0.6 * history[0]["train_loss"]
    learned = card["metrics"]["val_unseen"]["learned"]
    baseline = card["metrics"]["val_unseen"]["baseline"]
    assert learned["recall_within_1m"] > baseline["recall_within_1m"]
    assert learned["mean_nearest_distance_m"] < baseline["mean_nearest_distance_m"]

    model = load("waypoints", weights)
    scene = load_scene(
        house_scene_id(preset("test").benchmark.seed * 10_000 + 3_001), preset("test").world
    )
    panorama = scene.renderer.render(scene.viewpoint_graph.positions[0], 0.0)
    (prediction,) = predict_waypoints(model, {"rgb": panorama.rgb, "depth": panorama.depth})
    assert prediction.heatmap.shape == (120, 12)
    assert 0 < len(prediction.candidates) <= 5
    assert prediction.feature.shape == (model.config.encoder.view_dim,)


def test_experiments_waypoints_writes_the_table_and_pictures(tmp_path):
    """With the shipped ``test`` checkpoint: the markdown has the three rows and the sweep, and
    both pictures are real PNGs."""
    out = tmp_path / "waypoints.md"
    result = CliRunner().invoke(
        app,
        [
            "experiments",
            "waypoints",
            "--preset",
            "test",
            "--out",
            str(out),
            "--images",
            str(tmp_path / "img"),
            "--workers",
            "1",
        ],
        catch_exceptions=False,
    )
    assert result.exit_code == 0, result.output
    text = out.read_text()
    for row in ("learned, raw NMS candidates", "free-space check", "depth baseline", "(used)"):
        assert row in text
    for name in ("waypoints_topdown.png", "waypoint_heatmap.png"):
        data = (tmp_path / "img" / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    metrics = json.loads(out.with_suffix(".json").read_text())["val_unseen"]
    assert set(metrics) >= {"learned", "learned_raw", "baseline", "heatmap_mse"}


def test_stored_panoramas_shrink_by_area_and_keep_no_hit_far():
    from dreamwalker.training.waypoint_data import shrink_panorama

    rgb = np.zeros((12, 8, 8, 3), dtype=np.uint8)
    rgb[:, :4] = 200  # top half bright
    depth = np.full((12, 8, 8), 2.0, dtype=np.float32)
    depth[:, :, :4] = 0.0  # left half: nothing within range
    small_rgb, small_depth = shrink_panorama(rgb, depth, 4, max_depth_m=10.0)
    assert small_rgb.shape == (12, 4, 4, 3) and small_rgb.dtype == np.uint8
    assert (small_rgb[:, :2] == 200).all() and (small_rgb[:, 2:] == 0).all()
    assert np.allclose(small_depth[:, :, :2], 10.0) and np.allclose(small_depth[:, :, 2:], 2.0)
    same_rgb, same_depth = shrink_panorama(rgb, depth, 16, max_depth_m=10.0)
    assert same_rgb is rgb and same_depth is depth
