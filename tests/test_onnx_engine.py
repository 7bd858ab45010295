"""The ONNX Runtime engine: exported networks give torch's outputs within the stated tolerance,
for any batch size; exports are cached by the weights' digest; a failed check falls back to
torch (``auto``) or raises (``onnxruntime``); and agents decide the same with either engine."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import dreamwalker.onnx_engine as engine
from data_helpers import agent_settings
from dreamwalker.agent_config import AgentConfig
from dreamwalker.checkpoint_kinds import KINDS, load
from dreamwalker.evaluation.agents import build_agent
from dreamwalker.evaluation.episode_run import run_episode
from dreamwalker.evaluation.session import split_episodes
from dreamwalker.world.env import VLNCEEnv
from dreamwalker.world_model.graph import GraphArrays
from dreamwalker.world_model.synthesizer import EquirectBatch

pytest.importorskip("onnxruntime")
TORCH_THREADS = 1


def _source_panorama(height: int, seed: int) -> EquirectBatch:
    g = torch.Generator().manual_seed(seed)
    w = 2 * height
    return EquirectBatch(
        rgb=torch.rand(1, height, w, 3, generator=g),
        range_m=0.5 + 4 * torch.rand(1, height, w, generator=g),
        semantic=torch.randint(0, 32, (1, height, w), generator=g),
        valid=torch.ones(1, height, w, dtype=torch.bool),
        position=torch.tensor([[1.0, 0.0, 2.0]]),
        heading=torch.tensor([0.3]),
    )


def test_the_accelerated_synthesizer_imagines_what_torch_imagines():
    reference = load("synthesizer", None, "test", fresh=True)
    fast = engine.accelerate_synthesizer(
        load("synthesizer", None, "test", fresh=True),
        KINDS["synthesizer"].shipped_path("test"),
        "onnxruntime",
    )
    assert isinstance(fast.structure, engine.OnnxSubmodule)
    assert isinstance(fast.image, engine.OnnxSubmodule)
    h = reference.config.height_px
    # Three targets: a batch size the export never saw (it was made with two).
    source = EquirectBatch.concatenate([_source_panorama(h, s) for s in range(3)])
    positions = torch.tensor([[1.5, 0.0, 2.0], [1.0, 0.0, 3.0], [0.2, 0.0, 1.1]])
    headings = torch.tensor([0.0, 1.2, -2.0])
    expected = reference.synthesize(source, positions, headings)
    got = fast.synthesize(source, positions, headings)
    assert got.rgb.shape == expected.rgb.shape == (3, h, 2 * h, 3)
    assert float((got.rgb - expected.rgb).abs().max()) <= engine.TOLERANCE
    assert float((got.range_m - expected.range_m).abs().max()) <= 10 * engine.TOLERANCE
    agree = (got.semantic == expected.semantic).float().mean()
    assert float(agree) >= 0.999


def test_the_accelerated_waypoint_predictor_finds_the_same_heatmap():
    reference = load("waypoints", None, "test", fresh=True)
    fast = engine.accelerate_waypoint_predictor(
        load("waypoints", None, "test", fresh=True),
        KINDS["waypoints"].shipped_path("test"),
        "onnxruntime",
    )
    assert isinstance(fast.encoder.rgb, engine.OnnxSubmodule)
    g = torch.Generator().manual_seed(4)
    s = 16
    rgb = torch.randint(0, 256, (5, 12, s, s, 3), generator=g, dtype=torch.uint8)
    depth = 0.3 + 5 * torch.rand(5, 12, s, s, generator=g)
    with torch.no_grad():
        expected = reference.heatmap(rgb, depth)
        got = fast.heatmap(rgb, depth)
    assert float((got - expected).abs().max()) <= engine.TOLERANCE


def _graph(rng: np.random.Generator, nodes: int, edges: int, feature_dim: int) -> GraphArrays:
    positions = rng.uniform(-5, 5, (nodes, 2))
    index = rng.integers(0, nodes, (2, edges)) if nodes > 1 else np.zeros((2, 0), np.int64)
    visited = rng.random(nodes) < 0.4
    visited[0] = True
    return GraphArrays(
        positions,
        visited,
        (rng.standard_normal((nodes, feature_dim)) * visited[:, None]).astype(np.float32),
        index.astype(np.int64),
        rng.standard_normal((index.shape[1], 3)).astype(np.float32),
    )


def test_the_accelerated_distance_function_predicts_what_torch_predicts():
    """F_d through ONNX Runtime: graphs of any size (a lone node without edges included), one
    call or many graphs in one batch, distances and stop probabilities within the tolerance."""
    weights = KINDS["distance"].shipped_path("test")
    reference = load("distance", None, "test", fresh=True)
    fast = engine.accelerate_distance(
        load("distance", None, "test", fresh=True), weights, "onnxruntime"
    )
    assert isinstance(fast.network, engine.OnnxDistanceNetwork)
    # Waiting threads must not spin: they would take the cores from torch's between calls.
    options = fast.network.session.get_session_options()
    assert options.get_session_config_entry("session.intra_op.allow_spinning") == "0"
    rng = np.random.default_rng(0)
    width = reference.feature_dim
    graphs = [_graph(rng, n, e, width) for n, e in [(1, 0), (3, 4), (12, 24), (40, 90), (2, 2)]]
    sentence = reference.sentence("walk past the sofa and stop at the kitchen door")
    singles = [fast.predict_with_stop([g], sentence)[0] for g in graphs]
    batched = fast.predict_with_stop(graphs, sentence)
    for graph, single, together, expected in zip(
        graphs, singles, batched, reference.predict_with_stop(graphs, sentence), strict=True
    ):
        for got in (single, together):
            assert got[0].shape == (len(graph.positions),)
            np.testing.assert_allclose(got[0], expected[0], atol=engine.TOLERANCE)
            np.testing.assert_allclose(got[1], expected[1], atol=engine.TOLERANCE)
    # the torch engine leaves the network alone
    same = engine.accelerate_distance(load("distance", None, "test", fresh=True), weights, "torch")
    assert not isinstance(same.network, engine.OnnxDistanceNetwork)


def test_a_distance_function_the_export_cannot_express_keeps_torch(tmp_path):
    """Token grounding reads the instruction's token states, which the exported graph does not
    take: ``auto`` keeps torch with a warning, ``onnxruntime`` raises."""
    from dataclasses import replace

    from dreamwalker.planning.distance_model import DistanceFunction

    reference = load("distance", None, "test", fresh=True)
    config = replace(
        reference.config, network=replace(reference.config.network, token_grounding=True)
    )
    grounded = DistanceFunction(config, reference.vocab, reference.feature_dim, glove=False)
    weights = KINDS["distance"].shipped_path("test")
    with pytest.warns(UserWarning, match="torch does"):
        kept = engine.accelerate_distance(grounded, weights, "auto")
    assert not isinstance(kept.network, engine.OnnxDistanceNetwork)
    with pytest.raises(engine.EngineError, match="token grounding"):
        engine.accelerate_distance(grounded, weights, "onnxruntime")


def test_exports_are_cached_by_the_weights_digest(tmp_path, engine_cache):
    weights = KINDS["synthesizer"].shipped_path("test")
    first = engine.accelerate_synthesizer(
        load("synthesizer", None, "test", fresh=True), weights, "onnxruntime"
    )
    path = first.structure.path
    assert path.parent.parent == engine_cache and path.exists()
    stamp = path.stat().st_mtime_ns
    again = engine.accelerate_synthesizer(
        load("synthesizer", None, "test", fresh=True), weights, "onnxruntime"
    )
    assert again.structure.path == path and path.stat().st_mtime_ns == stamp  # not re-exported
    copy = tmp_path / "synthesizer_test.safetensors"
    copy.write_bytes(weights.read_bytes() + b"")
    same = engine.accelerate_synthesizer(
        load("synthesizer", None, "test", fresh=True), copy, "onnxruntime"
    )
    assert same.structure.path == path  # same bytes, same export
    changed = tmp_path / "other" / "synthesizer_test.safetensors"
    changed.parent.mkdir()
    changed.write_bytes(weights.read_bytes() + b"\0")  # other bytes: another key
    assert (
        engine.onnx_submodule(
            load("synthesizer", None, "test", fresh=True).structure,
            [torch.rand(1, 2 * 4 + 7, 16, 32)],
            changed,
            "structure",
        ).path
        != path
    )


def test_a_failed_check_falls_back_to_torch_or_raises(monkeypatch):
    monkeypatch.setattr(engine, "TOLERANCE", -1.0)  # no output can pass
    weights = KINDS["synthesizer"].shipped_path("test")
    with pytest.warns(UserWarning, match="torch runs it"):
        model = engine.accelerate_synthesizer(
            load("synthesizer", None, "test", fresh=True), weights, "auto"
        )
    assert isinstance(model.structure, torch.nn.Module)
    assert not isinstance(model.structure, engine.OnnxSubmodule)
    with pytest.raises(engine.EngineError, match="differs from torch's"):
        engine.accelerate_synthesizer(
            load("synthesizer", None, "test", fresh=True), weights, "onnxruntime"
        )


def test_the_torch_engine_changes_nothing_and_bad_names_are_refused():
    model = load("synthesizer", None, "test", fresh=True)
    structure = model.structure
    engine.accelerate_synthesizer(model, KINDS["synthesizer"].shipped_path("test"), "torch")
    assert model.structure is structure
    with pytest.raises(ValueError, match="engine must be one of"):
        engine.resolve_engine("tensorrt")
    with pytest.raises(ValueError, match="engine must be one of"):
        AgentConfig(engine="tensorrt")


@pytest.mark.parametrize("name", ["greedy", "dreamwalker"])
def test_agents_decide_the_same_with_either_engine(name, tiny_benchmark, test_config):
    env = VLNCEEnv(test_config.world, test_config.env)
    episodes = split_episodes(tiny_benchmark, "val_unseen")[:2]
    runs = {}
    for which in ("torch", "onnxruntime"):
        settings = agent_settings(f"engine={which}", "search.iterations=6", "search.horizon=2")
        agent = build_agent(name, env, settings, preset="test")
        runs[which] = [run_episode(env, agent, e, None)["actions"] for e in episodes]
    assert runs["torch"] == runs["onnxruntime"]
    assert all(len(actions) > 1 for actions in runs["torch"])


def test_checkpoints_named_by_their_bare_shipped_name_are_accelerated(test_config):
    """A config may name a shipped checkpoint by its bare name (``synthesizer_test``), as
    results folders do; the engine must find that file to digest and export it."""
    env = VLNCEEnv(test_config.world, test_config.env)
    settings = agent_settings(
        "engine=onnxruntime",
        "checkpoints.synthesizer=synthesizer_test",
        "checkpoints.waypoints=waypoints_test",
    )
    agent = build_agent("dreamwalker", env, settings, preset="test")
    synthesizer = agent.imagination.synthesizer
    assert any(isinstance(m, engine.OnnxSubmodule) for m in synthesizer.modules())
    assert any(isinstance(m, engine.OnnxSubmodule) for m in agent.predictor.modules())
    assert isinstance(agent.distance.network, engine.OnnxDistanceNetwork)
