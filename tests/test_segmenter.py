"""The semantic segmenter: shapes, the trivial baseline, that it learns (the ``test`` preset
trained end to end by ``dreamwalker train segmenter`` beats the row-and-depth baseline on the
held-out house), its checkpoint card, the shipped checkpoints, and the observation wrapper that
hands agents predicted instead of true semantics."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import asdict, replace

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from dreamwalker.checkpoint_io import card_config
from dreamwalker.checkpoint_kinds import KINDS, load
from dreamwalker.cli import app
from dreamwalker.config import preset
from dreamwalker.data.generate import house_seeds
from dreamwalker.data.schema import Episode, Instruction
from dreamwalker.errors import CheckpointError
from dreamwalker.perception.predicted_semantics import (
    PredictedSemanticsEnv,
    PredictedSemanticsObservations,
)
from dreamwalker.perception.segmenter import (
    SegmenterConfig,
    SemanticSegmenter,
    predict_panorama,
    predict_view,
    predict_views,
    prepare_inputs,
)
from dreamwalker.protocols import NavigationEnv
from dreamwalker.training.segmenter import RowDepthPrior, RowDepthPriorConfig, class_weights
from dreamwalker.world.env import VLNCEEnv
from dreamwalker.world.scene import house_scene_id, load_scene
from dreamwalker.world.semantics import NUM_SEMANTIC_CLASSES
from test_cli import invoke

TORCH_THREADS = 1
TINY = SegmenterConfig(channels=(4, 8), stem_stride=1)


def random_views(count: int, size: int = 16, seed: int = 0):
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, (count, size, size, 3), dtype=np.uint8)
    depth = (rng.random((count, size, size)) * 12.0).astype(np.float32)
    depth[depth > 10.0] = 0.0
    return rgb, depth


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """``dreamwalker train segmenter --preset test`` once: (run folder, weights, card)."""
    folder = tmp_path_factory.mktemp("segmenter")
    weights = folder / "seg.safetensors"
    args = ["train", "segmenter", "--preset", "test", "--run-dir", str(folder / "run")]
    args += ["--weights", str(weights), "--workers", "1", "--threads", "1"]
    result = invoke(*args)
    assert result.exit_code == 0, result.output
    return folder / "run", weights, json.loads(weights.with_suffix(".json").read_text())


# --- the network ------------------------------------------------------------------------------


@pytest.mark.parametrize("stem_stride", [1, 2])
@pytest.mark.parametrize("size", [16, 17, 24])
def test_predictions_have_the_view_shape_and_int16_class_ids(stem_stride, size):
    torch.manual_seed(0)
    model = SemanticSegmenter(SegmenterConfig(channels=(4, 8, 8), stem_stride=stem_stride))
    rgb, depth = random_views(12, size)
    panorama = predict_panorama(model, rgb, depth)
    assert panorama.shape == (12, size, size) and panorama.dtype == np.int16
    assert panorama.min() >= 0 and panorama.max() < NUM_SEMANTIC_CLASSES
    assert predict_view(model, rgb[3], depth[3]).shape == (size, size)
    np.testing.assert_array_equal(predict_view(model, rgb[3], depth[3]), panorama[3])
    x, d = prepare_inputs(torch.from_numpy(rgb), torch.from_numpy(depth), 10.0)
    assert model(x, d).shape == (12, NUM_SEMANTIC_CLASSES, size, size)


def test_batching_does_not_change_predictions():
    torch.manual_seed(0)
    model = SemanticSegmenter(TINY)
    rgb, depth = random_views(7)
    whole = predict_views(model, rgb, depth)
    small = SemanticSegmenter(SegmenterConfig(channels=(4, 8), stem_stride=1, batch_size=3))
    small.load_state_dict(model.state_dict())
    np.testing.assert_array_equal(predict_views(small, rgb, depth), whole)


def test_depth_inputs_read_no_hit_as_far_and_give_the_row():
    rgb = torch.zeros((1, 4, 2, 3), dtype=torch.uint8)
    depth = torch.tensor([[[0.0, 5.0], [2.5, 20.0], [1.0, 1.0], [0.0, 0.0]]])
    x, d = prepare_inputs(rgb, depth, 10.0)
    assert x.shape == (1, 3, 4, 2) and torch.allclose(x, torch.full_like(x, -0.5))
    fraction, no_hit, row = d[0]
    expected = torch.tensor([[1.0, 0.5], [0.25, 1.0], [0.1, 0.1], [1.0, 1.0]])
    assert torch.allclose(fraction, expected)
    assert no_hit.tolist() == [[1.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0]]
    assert row[:, 0].tolist() == pytest.approx([-1.0, -1 / 3, 1 / 3, 1.0])
    with pytest.raises(ValueError, match="expected rgb"):
        prepare_inputs(rgb, depth[:, :3], 10.0)


def test_bad_configs_and_inputs_name_the_field():
    with pytest.raises(ValueError, match="stem_stride"):
        SegmenterConfig(stem_stride=3)
    with pytest.raises(ValueError, match="channels"):
        SegmenterConfig(channels=())
    model = SemanticSegmenter(TINY)
    rgb, depth = random_views(11)
    with pytest.raises(ValueError, match="12-view"):
        predict_panorama(model, rgb, depth)
    with pytest.raises(ValueError, match="uint8"):
        predict_views(model, rgb.astype(np.float32), depth)


# --- the baseline and the loss weights --------------------------------------------------------


def test_row_depth_prior_predicts_the_majority_of_each_cell():
    depth = np.array([[[1.2, 0.0], [1.2, 3.1]]] * 3, dtype=np.float32)  # [3, 2, 2]
    semantic = np.array([[[3, 5], [2, 1]], [[3, 5], [2, 1]], [[1, 5], [4, 1]]], dtype=np.uint8)
    prior = RowDepthPrior(RowDepthPriorConfig(depth_bin_m=0.5), 8, 2, 10.0)
    prior.fit(depth, semantic)
    predicted = prior.predict(depth[:1])
    assert predicted.dtype == np.int16
    assert predicted[0].tolist() == [[3, 5], [2, 1]]
    # A cell never seen in training takes its row's majority: row 1 saw 2, 2, 4, 1, 1, 1.
    assert prior.predict(np.array([[[9.0, 9.0], [9.0, 9.0]]], np.float32))[0, 1].tolist() == [1, 1]
    with pytest.raises(ValueError, match="2-row"):
        prior.predict(np.zeros((1, 3, 2), np.float32))


def test_class_weights_favour_rare_classes_within_the_cap():
    config = preset("test").segmenter
    semantic = np.ones((1, 10, 100), dtype=np.uint8)
    semantic[0, :, 90:99] = 2
    semantic[0, 0, 99] = 3  # one pixel in a thousand
    weights = class_weights(semantic, config)
    assert weights.shape == (NUM_SEMANTIC_CLASSES,)
    assert weights[1] < weights[2] < weights[3] <= config.max_class_weight
    assert weights[0] == weights[4] == 1.0, "a class never seen in training keeps weight 1"
    plain = class_weights(semantic, replace(config, class_weight_power=0.0))
    assert torch.equal(plain, torch.ones(NUM_SEMANTIC_CLASSES))


# --- training end to end ----------------------------------------------------------------------


def test_training_lowers_the_loss_and_beats_the_row_depth_baseline(trained):
    """The ``test`` preset: 2 train houses of 16-pixel views, scored on the held-out house."""
    _, _, card = trained
    history = card["history"]
    assert history[-1]["train_loss"] < 0.7 * history[0]["train_loss"]
    learned = card["metrics"]["val_unseen"]["learned"]
    baseline = card["metrics"]["val_unseen"]["baseline"]
    # Over training seeds 0-5 the mIoU gap was 0.056-0.085 and the accuracy gap 0.019-0.078:
    # margins a change of CPU (a change of rounding) does not cross.
    assert learned["miou"] > baseline["miou"] + 0.03
    assert learned["pixel_accuracy"] > baseline["pixel_accuracy"]
    for name in ("wall", "floor", "ceiling"):
        assert learned["iou"][name] > 0.5, name


def test_the_card_records_how_the_checkpoint_was_made(trained):
    _, _, card = trained
    assert card["kind"] == "semantic_segmenter"
    assert card["command"] == (
        f"dreamwalker train segmenter --preset test --run-dir {trained[0]} "
        f"--weights {trained[1]} --workers 1 --threads 1"
    )
    test = preset("test")
    seeds = house_seeds(test.benchmark)
    assert card["data"]["train_house_seeds"] == seeds["train"]
    assert card["data"]["val_unseen_house_seeds"] == seeds["val_unseen"]
    assert card["training"]["data"] == asdict(test.segmenter.data)
    assert card_config(trained[1], card, SegmenterConfig) == test.segmenter.model


def test_the_loaded_checkpoint_predicts_what_was_scored(trained):
    run, weights, card = trained
    model = load("segmenter", weights)
    assert not model.training
    from dreamwalker.training.segmenter import score_segmentation
    from dreamwalker.training.segmenter_data import SegmenterViews

    (house,) = card["data"]["val_unseen_house_seeds"]
    views = SegmenterViews.from_npz(run / "data" / "val_unseen" / f"house_{house:05d}.npz")
    predicted = predict_views(model, views.rgb, views.depth.astype(np.float32))
    scores = score_segmentation(predicted, views.semantic, NUM_SEMANTIC_CLASSES)
    assert scores.miou == pytest.approx(card["metrics"]["val_unseen"]["learned"]["miou"])


def test_a_rerun_resumes_instead_of_training_again(trained, tmp_path):
    run, weights, card = trained
    again = tmp_path / "again.safetensors"
    args = ["train", "segmenter", "--preset", "test", "--run-dir", str(run)]
    result = CliRunner().invoke(app, [*args, "--weights", str(again), "--workers", "1"])
    assert result.exit_code == 0, result.output
    assert "train segmenter" in result.output
    second = json.loads(again.with_suffix(".json").read_text())
    assert second["history"] == card["history"]
    assert again.read_bytes() == weights.read_bytes()


def test_broken_checkpoints_are_one_clear_error(trained, tmp_path):
    _, weights, card = trained
    with pytest.raises(CheckpointError, match="not found"):
        load("segmenter", tmp_path / "missing.safetensors")
    corrupt = tmp_path / "corrupt.safetensors"
    corrupt.write_bytes(b"not safetensors")
    corrupt.with_suffix(".json").write_text(json.dumps(card))
    with pytest.raises(CheckpointError, match="corrupt.safetensors"):
        load("segmenter", corrupt)
    other = tmp_path / "other.safetensors"
    other.write_bytes(weights.read_bytes())
    other.with_suffix(".json").write_text(json.dumps({**card, "kind": "waypoint_predictor"}))
    with pytest.raises(CheckpointError, match="field 'kind'"):
        load("segmenter", other)
    wider = {**card, "config": {**card["config"], "channels": [8, 32]}}
    other.with_suffix(".json").write_text(json.dumps(wider))
    with pytest.raises(CheckpointError, match="shape"):
        load("segmenter", other)


def test_results_page_lists_every_class_of_the_card(trained, tmp_path):
    _, weights, card = trained
    out = tmp_path / "segmenter.md"
    args = ["experiments", "segmenter", "--preset", "test", "--weights", str(weights)]
    result = CliRunner().invoke(app, [*args, "--out", str(out)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    text = out.read_text()
    assert text.startswith("<!-- generated by `dreamwalker experiments segmenter`")
    for name in card["metrics"]["val_unseen"]["learned"]["support"]:
        assert f"| {name} |" in text
    learned = card["metrics"]["val_unseen"]["learned"]["miou"]
    assert f"| learned segmenter | {100 * learned:.1f} % |" in text
    assert (
        json.loads(out.with_suffix(".json").read_text())["val_unseen"]
        == (card["metrics"]["val_unseen"])
    )


# --- shipped checkpoints ----------------------------------------------------------------------


@pytest.mark.parametrize("name", ["test", "cpu"])
def test_shipped_checkpoints_load_are_small_and_beat_the_baseline(name):
    weights = KINDS["segmenter"].shipped_path(name)
    assert weights.stat().st_size < 20_000_000
    card = json.loads(weights.with_suffix(".json").read_text())
    assert card["command"].startswith(f"dreamwalker train segmenter --preset {name}")
    assert f"--weights src/dreamwalker/checkpoints/segmenter_{name}.safetensors" in card["command"]
    scores = card["metrics"]["val_unseen"]
    assert scores["learned"]["miou"] > scores["baseline"]["miou"]
    model = load("segmenter", preset=name)
    assert model.config == preset(name).segmenter.model


def test_loading_for_inference_imports_no_training_code():
    code = (
        "import sys\n"
        "import numpy as np\n"
        "from dreamwalker.perception.predicted_semantics import predicted_semantics_env\n"
        "from dreamwalker.checkpoint_kinds import load\n"
        "from dreamwalker.perception.segmenter import predict_panorama\n"
        "model = load('segmenter', preset='test')\n"
        "predict_panorama(model, np.zeros((12, 16, 16, 3), np.uint8), np.ones((12, 16, 16), np.float32))\n"
        "bad = sorted(m for m in sys.modules if m.startswith(('dreamwalker.training', 'dreamwalker.config')))\n"
        "print(bad)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


# --- predicted semantics for agents -----------------------------------------------------------


class CountingSegmenter:
    """Predicts one class everywhere and counts its calls."""

    def __init__(self, class_id: int):
        self.class_id = class_id
        self.calls = 0

    def __call__(self, rgb: np.ndarray, depth: np.ndarray) -> np.ndarray:
        assert rgb.dtype == np.uint8 and rgb.shape[:3] == depth.shape
        self.calls += 1
        return np.full(depth.shape, self.class_id, dtype=np.int16)


@pytest.fixture()
def episode(test_config):
    scene = load_scene(house_scene_id(1), test_config.world)
    start = tuple(float(v) for v in scene.viewpoint_graph.positions[0])
    return Episode(
        episode_id=1,
        trajectory_id=1,
        scene_id=house_scene_id(1),
        start_position=start,
        start_rotation=(0.0, 0.0, 0.0, 1.0),
        instruction=Instruction("walk ahead", (5, 6)),
    )


def test_wrapped_env_hands_out_predicted_semantics_not_the_truth(test_config, episode):
    base = VLNCEEnv(test_config.world, test_config.env)
    segment = CountingSegmenter(7)  # sofa everywhere: the renderer never says so
    env = PredictedSemanticsEnv(base, segment)
    assert isinstance(env, NavigationEnv)
    observations = env.reset(episode)
    assert isinstance(observations, PredictedSemanticsObservations)
    assert set(observations) == set(base.reset(episode))
    assert segment.calls == 0 and base.renders == 0, "nothing is computed before it is read"
    semantic = observations["semantic"]
    truth = base.reset(episode)["semantic"]
    assert semantic.dtype == np.int16 and semantic.shape == truth.shape
    assert (semantic == 7).all() and (truth != 7).any()
    assert observations["semantic"] is semantic and segment.calls == 1, "predicted once"
    np.testing.assert_array_equal(observations["rgb"], base.reset(episode)["rgb"])
    result = env.step(2)
    assert (result.observations["semantic"] == 7).all() and segment.calls == 2
    assert env.heading == base.heading and env.renders == base.renders
    np.testing.assert_array_equal(env.trajectory(), base.trajectory())


def test_the_shipped_segmenter_through_the_wrapper_is_its_own_prediction(test_config, episode):
    model = load("segmenter", preset="test")
    env = PredictedSemanticsEnv(VLNCEEnv(test_config.world, test_config.env), model)
    observations = env.reset(episode)
    expected = predict_panorama(model, observations["rgb"], observations["depth"])
    np.testing.assert_array_equal(observations["semantic"], expected)
    truth = env.env.reset(episode)["semantic"]
    assert (observations["semantic"] != truth).any(), "a 16-pixel segmenter is not perfect"
    assert (observations["semantic"] == truth).mean() > 0.5
