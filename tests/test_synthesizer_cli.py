"""`dreamwalker train synthesizer` on the tiny `test` preset: the checkpoint and its card, the
run folder a rerun resumes from, and the errors of loading a bad synthesizer checkpoint."""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict

import numpy as np
import pytest
import torch

from dreamwalker.checkpoint_kinds import KINDS, load
from dreamwalker.config import preset
from dreamwalker.errors import CheckpointError
from dreamwalker.training.synthesizer import KIND, VARIANTS, fidelity_by_step, held_out_pairs
from dreamwalker.training.synthesizer_data import PanoramaStore
from dreamwalker.world_model.synthesizer import EquirectBatch
from test_cli import invoke, one_line_error

TORCH_THREADS = 1
"""One torch thread for the whole module (``conftest.module_torch_threads``)."""


def train_command(run, weights, epochs):
    return ("train", "synthesizer", "--preset", "test", "--run-dir", run, "--weights", weights,
            "--epochs", str(epochs), "--workers", "1")  # fmt: skip


@pytest.fixture(scope="module")
def one_epoch(tmp_path_factory):
    folder = tmp_path_factory.mktemp("synth")
    run, weights = folder / "run", folder / "s.safetensors"
    result = invoke(*train_command(run, weights, 1))
    assert result.exit_code == 0, result.output
    return run, weights, result.output


def read_card(weights):
    return json.loads(weights.with_suffix(".json").read_text())


def test_train_synthesizer_writes_weights_and_card(one_epoch):
    run, weights, output = one_epoch
    cfg = preset("test")
    assert weights.stat().st_size > 1000
    card = read_card(weights)
    assert card["kind"] == KIND == "scene_synthesizer"
    assert card["command"] == (
        f"dreamwalker train synthesizer --preset test --run-dir {run} --weights {weights} "
        "--epochs 1 --workers 1"
    )
    assert card["config"] == json.loads(json.dumps(asdict(cfg.synthesizer.model)))
    assert card["training"]["optim"]["epochs"] == 1
    data = card["data"]
    assert data["train_house_seeds"] == [1, 2] and data["val_unseen_house_seeds"] == [3001]
    assert data["data_seed"] == cfg.synthesizer.data.data_seed
    assert data["benchmark_seed"] == cfg.benchmark.seed
    assert data["train_panoramas"] > 0 and data["train_edges"] > 0
    scores = card["metrics"]["val_unseen_one_step"]
    assert set(scores) == set(VARIANTS)
    for variant in VARIANTS:
        assert set(scores[variant]) == {"psnr_db", "ssim", "depth_error_m", "miou", "count"}
        assert scores[variant]["count"] > 0
    assert len(card["history"]) == 1 and card["history"][0]["epoch"] == 1
    assert card["history"][0]["val_psnr_db"] == pytest.approx(scores["learned"]["psnr_db"])
    assert json.loads((run / "metrics.json").read_text())["val_unseen_one_step"] == scores
    for name in ("state.pt", "history.jsonl", "data/train/house_00001.npz",
                 "data/train/house_00002.npz", "data/val_unseen/house_03001.npz"):  # fmt: skip
        assert (run / name).is_file(), name
    assert "reprojection" in output and "copy_memory" in output


def test_the_written_weights_are_the_scored_ones(one_epoch):
    run, weights, _ = one_epoch
    cfg = preset("test").synthesizer
    model = load("synthesizer", weights)
    assert model.config == cfg.model and not model.training
    store = PanoramaStore.from_npz(run / "data" / "val_unseen" / "house_03001.npz")
    pairs = held_out_pairs(store, cfg.eval_pairs, cfg.data.data_seed + 1)
    scores = fidelity_by_step(model, store, pairs)
    card = read_card(weights)["metrics"]["val_unseen_one_step"]
    for variant in VARIANTS:
        for key, value in card[variant].items():
            assert scores[variant][0].to_dict()[key] == pytest.approx(value, rel=1e-5), key


def test_a_rerun_resumes_instead_of_training_again(one_epoch, tmp_path):
    run, weights, _ = one_epoch
    before = read_card(weights)
    state_before = (run / "state.pt").read_bytes()
    again = invoke(*train_command(run, weights, 1))
    assert again.exit_code == 0, again.output
    after = read_card(weights)
    assert after["history"] == before["history"]
    assert after["metrics"] == before["metrics"]
    assert (run / "state.pt").read_bytes() == state_before  # no epoch ran
    # Asking for one more epoch continues from the saved one.
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    longer = invoke(*train_command(copy, tmp_path / "s2.safetensors", 2))
    assert longer.exit_code == 0, longer.output
    history = read_card(tmp_path / "s2.safetensors")["history"]
    assert [h["epoch"] for h in history] == [1, 2]
    assert history[0] == before["history"][0]
    # The second epoch really trained (learning itself is test_synthesizer's).
    assert history[1]["train_loss"] != history[0]["train_loss"]
    assert (copy / "state.pt").read_bytes() != state_before
    lines = (copy / "history.jsonl").read_text().splitlines()
    assert [json.loads(line)["epoch"] for line in lines] == [1, 2]


def test_unknown_preset_is_one_line(tmp_path):
    result = invoke("train", "synthesizer", "--preset", "nope", "--run-dir", tmp_path / "r")
    one_line_error(result, "unknown preset 'nope'")
    assert not (tmp_path / "r").exists()


# --- loading ----------------------------------------------------------------------------------


@pytest.fixture
def shipped_copy(tmp_path):
    source = KINDS["synthesizer"].shipped_path("test")
    weights = tmp_path / "synth.safetensors"
    shutil.copyfile(source, weights)
    shutil.copyfile(source.with_suffix(".json"), weights.with_suffix(".json"))
    return weights


def test_the_shipped_test_synthesizer_loads(shipped_copy):
    a, b = load("synthesizer", None, "test"), load("synthesizer", shipped_copy)
    for (name, x), (_, y) in zip(a.state_dict().items(), b.state_dict().items(), strict=True):
        assert torch.equal(x, y), name
    assert not a.training


def test_corrupt_weights_name_the_file(shipped_copy):
    shipped_copy.write_bytes(b"not a checkpoint at all")
    with pytest.raises(CheckpointError, match="synth.safetensors"):
        load("synthesizer", shipped_copy)
    shipped_copy.write_bytes(KINDS["synthesizer"].shipped_path("test").read_bytes()[:500])
    with pytest.raises(CheckpointError, match="not a readable safetensors file"):
        load("synthesizer", shipped_copy)


def test_a_card_of_another_kind_or_config_is_refused(shipped_copy):
    card_file = shipped_copy.with_suffix(".json")
    card = json.loads(card_file.read_text())
    card_file.write_text(json.dumps({**card, "kind": "waypoint_predictor"}))
    with pytest.raises(CheckpointError, match="expected 'scene_synthesizer'"):
        load("synthesizer", shipped_copy)
    wider = {**card, "config": {**card["config"], "structure_channels": [8, 16, 32]}}
    card_file.write_text(json.dumps(wider))
    with pytest.raises(CheckpointError, match="synth.safetensors.*shape"):
        load("synthesizer", shipped_copy)
    bad = {**card, "config": {**card["config"], "height_px": 18}}  # not divisible by 4
    card_file.write_text(json.dumps(bad))
    with pytest.raises(CheckpointError, match="field 'config'"):
        load("synthesizer", shipped_copy)
    card_file.unlink()
    with pytest.raises(CheckpointError, match="card not found"):
        load("synthesizer", shipped_copy)


def test_a_missing_checkpoint_says_how_to_make_one(tmp_path):
    with pytest.raises(CheckpointError, match="not found"):
        load("synthesizer", tmp_path / "absent.safetensors")
    with pytest.raises(CheckpointError, match="train synthesizer --preset nope"):
        load("synthesizer", None, "nope")


def test_the_loaded_synthesizer_imagines_deterministically(shipped_copy):
    model = load("synthesizer", shipped_copy)
    g = torch.Generator().manual_seed(0)
    h = model.config.height_px
    source = EquirectBatch(
        rgb=torch.rand(1, h, 2 * h, 3, generator=g),
        range_m=torch.rand(1, h, 2 * h, generator=g) * 5 + 0.5,
        semantic=torch.randint(0, 32, (1, h, 2 * h), generator=g),
        valid=torch.ones(1, h, 2 * h, dtype=torch.bool),
        position=torch.zeros(1, 3),
        heading=torch.zeros(1),
    )
    target = torch.tensor([[0.5, 0.0, -1.0]])
    a = model.synthesize(source, target, torch.tensor([0.3]))
    again = load("synthesizer", shipped_copy, fresh=True)  # read anew, not the cached one
    b = again.synthesize(source, target, torch.tensor([0.3]))
    for x, y in zip(a.tensors(), b.tensors(), strict=True):
        assert torch.equal(x, y)
    assert np.isfinite(a.range_m.numpy()).all()


def test_a_width_variant_is_trained_by_set_and_loads_with_its_widths(tmp_path):
    """``--set synthesizer.model.image_channels=...`` trains a narrower synthesizer; its card
    records the widths and loading rebuilds it with them."""
    run, weights = tmp_path / "run", tmp_path / "narrow.safetensors"
    widths = "synthesizer.model.image_channels=4,8"
    result = invoke(*train_command(run, weights, 1), "--set", widths)
    assert result.exit_code == 0, result.output
    card = read_card(weights)
    assert card["config"]["image_channels"] == [4, 8]
    assert card["command"].endswith(f"--set {widths}")
    # A variant needs its own run folder (the default one holds the preset's training), so
    # the command that remakes it names it.
    assert f"--run-dir {run} " in card["command"]
    model = load("synthesizer", weights, "test")
    assert [block.conv2.out_channels for block in model.image.down] == [4, 8]
    assert (
        model.structure.down[0].conv2.out_channels
        == preset("test").synthesizer.model.structure_channels[0]
    )
