"""The run's settings are the config: an agent's whole setting lives in ``Config.agent``, flags
and ``--set`` override its fields, and a results folder records the resolved config whole."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
from typer.testing import CliRunner

from dreamwalker.agent_config import AgentConfig, CheckpointsConfig, GreedyConfig
from dreamwalker.cli import app
from dreamwalker.config import apply_overrides, preset
from dreamwalker.evaluation.session import load_run
from dreamwalker.planning.mcts import SearchConfig

TORCH_THREADS = 1


def test_overrides_set_nested_fields_with_their_types():
    config = apply_overrides(
        preset("cpu"),
        [
            "agent.search.iterations=30",
            "agent.search.gamma=0.9",
            "agent.patience=3",
            "agent.semantics=ground-truth",
            "agent.checkpoints.distance=x.safetensors",
        ],
    )
    agent = config.agent
    assert agent.search.iterations == 30 and isinstance(agent.search.iterations, int)
    assert agent.search.gamma == 0.9 and agent.patience == 3
    assert agent.semantics == "ground-truth" and agent.checkpoints.distance == "x.safetensors"
    assert apply_overrides(config, ["agent.patience=none"]).agent.patience is None
    untouched = preset("cpu").agent
    assert untouched.search.iterations == 50 and untouched.patience is None, "preset untouched"
    # Each of these was chosen on val_unseen (docs/protocol.md).
    tuned = replace(
        SearchConfig(), step_cost_per_m=0.1, horizon=2, reward="progress", root_stops=False
    )
    ten_times_the_houses = CheckpointsConfig(distance="distance_cpu_data10x")
    greedy = GreedyConfig(patience=None, stop_probability=0.9)
    assert untouched == replace(
        AgentConfig(),
        search=tuned,
        checkpoints=ten_times_the_houses,
        scope="neighbours",
        stop_probability=0.9,
        tuned_greedy=greedy,
    )
    assert untouched.greedy == GreedyConfig(), "greedy as shipped stays as shipped"


def test_overrides_set_tuple_fields_item_by_item():
    """A half-width synthesizer from the command line (``--set ...=8,16,32,48``)."""
    config = apply_overrides(
        preset("cpu"),
        ["synthesizer.model.structure_channels=[8, 16, 32, 48]",
         "synthesizer.model.image_channels=8,16,32,48"],
    )  # fmt: skip
    model = config.synthesizer.model
    assert model.structure_channels == model.image_channels == (8, 16, 32, 48)
    assert all(isinstance(width, int) for width in model.image_channels)
    assert preset("cpu").synthesizer.model.image_channels == (16, 32, 64, 96), "preset untouched"


@pytest.mark.parametrize(
    ("assignment", "fragment"),
    [
        ("synthesizer.model.image_channels=8,wide", "'wide' is not an integer"),
        ("agent.search.iteration=3", "SearchConfig has no field 'iteration'"),
        ("agent.search.iterations=many", "'many' is not an integer"),
        ("agent.semantics=oracle", "semantics must be one of predicted, ground-truth"),
        ("agent.search", "expected FIELD=VALUE"),
    ],
)
def test_a_bad_override_names_the_field(assignment, fragment):
    with pytest.raises(ValueError, match="--set") as error:
        apply_overrides(preset("cpu"), [assignment])
    assert fragment in str(error.value)


def test_presets_carry_the_agent_setting():
    """``--preset paper`` is the paper's search (50 iterations, horizon 4, gamma 0.98, C 1)."""
    search = preset("paper").agent.search
    assert (search.iterations, search.horizon, search.gamma, search.exploration) == (
        50,
        4,
        0.98,
        1.0,
    )
    assert preset("paper").agent.semantics == "predicted"


def test_a_results_folder_records_and_rebuilds_the_resolved_config(tiny_benchmark, tmp_path):
    out = tmp_path / "run"
    result = CliRunner().invoke(
        app,
        [
            "eval", "--data", str(tiny_benchmark), "--agent", "dreamwalker", "--preset", "test",
            "--max-episodes", "1", "--workers", "1", "--out", str(out), "--iterations", "3",
            "--set", "agent.search.horizon=1", "--set", "agent.search.gamma=0.9",
        ],
        catch_exceptions=False,
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    recorded = json.loads((out / "config.json").read_text())
    search = recorded["config"]["agent"]["search"]
    assert (search["iterations"], search["horizon"], search["gamma"]) == (3, 1, 0.9)
    assert recorded["config"]["world"]["render"]["view_size_px"] == 16
    assert (
        recorded["identity"]["benchmark"]
        == json.loads((tiny_benchmark / "benchmark.json").read_text())["digest"]["benchmark"]
    )
    setup = load_run(out)
    assert setup.config.agent.search.gamma == 0.9 and setup.config.agent.semantics == "predicted"
    # Resuming with another setting is refused rather than mixing two agents in one folder.
    again = CliRunner().invoke(
        app,
        [
            "eval", "--data", str(tiny_benchmark), "--agent", "dreamwalker", "--preset", "test",
            "--max-episodes", "1", "--workers", "1", "--out", str(out), "--iterations", "4",
        ],
    )  # fmt: skip
    assert again.exit_code != 0 and "identity.setting.search" in " ".join(again.output.split())


def test_loading_checkpoints_for_inference_imports_no_training_code():
    code = (
        "import sys\n"
        "from dreamwalker.evaluation.agents import build_agent, make_eval_env\n"
        "from dreamwalker.agent_config import AgentConfig\n"
        "from dreamwalker.checkpoint_kinds import KINDS, load\n"
        "for kind in KINDS:\n"
        "    load(kind, None, 'test')\n"
        "loaded = sorted(m for m in sys.modules if m.startswith('dreamwalker.training'))\n"
        "print(','.join(loaded))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"inference imported {out.stdout.strip()}"


def test_shipped_checkpoints_are_named_without_a_machine_path(tmp_path, monkeypatch):
    """Cards and pages name a shipped checkpoint by its bare name, which reads back as the
    same file; a file under the working folder by its relative path."""
    from dreamwalker.checkpoint_io import SHIPPED_DIR, checkpoint_path, portable_name

    shipped = SHIPPED_DIR / "waypoints_cpu.safetensors"
    assert portable_name(shipped) == "waypoints_cpu"
    assert checkpoint_path(portable_name(shipped)) == shipped
    monkeypatch.chdir(tmp_path)
    (tmp_path / "runs").mkdir()
    assert portable_name(tmp_path / "runs" / "f.safetensors") == "runs/f.safetensors"
    assert checkpoint_path("runs/f.safetensors") == Path("runs/f.safetensors")
    for card in SHIPPED_DIR.glob("*.json"):
        assert "/home/" not in card.read_text() and "/work/main/" not in card.read_text()
