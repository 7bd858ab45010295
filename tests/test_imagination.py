"""The world model's working mode on a real (generated) house: learned imagination by the shipped
test synthesizer, copy memory, and the perfect-imagination oracle; poses of imagined states,
waypoints found in them, batching, shared memory and errors."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch

from dreamwalker.checkpoint_kinds import load
from dreamwalker.config import preset
from dreamwalker.data.generate import house_seeds
from dreamwalker.perception.waypoints import predict_waypoints
from dreamwalker.world.scene import house_scene_id, load_scene
from dreamwalker.world_model.imagination import (
    CopyMemoryImagination,
    DreamState,
    LearnedImagination,
    PerfectImagination,
    facing,
)
from dreamwalker.world_model.projection import turn_equirect

TORCH_THREADS = 1
"""One torch thread for the whole module (``conftest.module_torch_threads``)."""


@pytest.fixture(scope="module")
def cfg():
    return preset("test")


@pytest.fixture(scope="module")
def scene(cfg):
    seed = house_seeds(cfg.benchmark)["val_unseen"][0]
    return load_scene(house_scene_id(seed), cfg.world)


@pytest.fixture(scope="module")
def predictor():
    return load("waypoints", None, "test")


@pytest.fixture(scope="module")
def synthesizer():
    return load("synthesizer", None, "test")


@pytest.fixture(scope="module")
def view_px(cfg):
    return cfg.world.render.view_size_px


@pytest.fixture(scope="module")
def walk(scene):
    """Three viewpoints a - b - c joined by edges, c not a's neighbour if possible."""
    graph = scene.viewpoint_graph
    for a in range(graph.num_nodes):
        for b in graph.neighbors(a):
            for c in graph.neighbors(b):
                if c != a and c not in graph.neighbors(a):
                    return [graph.positions[i].astype(np.float64) for i in (a, b, c)]
    raise AssertionError("no three-node walk")


def observation(scene, position, heading):
    panorama = scene.renderer.render(position, heading)
    return {"rgb": panorama.rgb, "depth": panorama.depth, "semantic": panorama.semantic}


def xz(position):
    return np.asarray(position, dtype=np.float64)[[0, 2]]


@pytest.fixture(scope="module")
def learned(synthesizer, predictor, view_px):
    return LearnedImagination(synthesizer, predictor, view_px)


@pytest.fixture(scope="module")
def start(scene, learned, walk):
    return learned.observe(observation(scene, walk[0], 0.4), walk[0], 0.4)


def same_candidates(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.angle_rad == pytest.approx(y.angle_rad, abs=1e-6)
        assert x.distance_m == pytest.approx(y.distance_m, abs=1e-5)
        assert x.score == pytest.approx(y.score, abs=1e-5)


# --- observe ----------------------------------------------------------------------------------


def test_observe_makes_a_real_state_that_joins_memory(scene, learned, predictor, walk, start):
    assert start.imagined_steps == 0 and not start.imagined
    assert len(start.memory) == 1 and start.memory[0].panorama is start.panorama
    np.testing.assert_allclose(start.position, walk[0], atol=1e-6)
    assert start.heading == pytest.approx(0.4)
    assert start.panorama.rgb.shape == (1, learned.height_px, 2 * learned.height_px, 3)
    assert torch.equal(start.panorama.valid[0], torch.from_numpy(learned.mapping.covered))
    (expected,) = predict_waypoints(predictor, start.views)
    np.testing.assert_array_equal(start.prediction.heatmap, expected.heatmap)
    same_candidates(start.prediction.candidates, expected.candidates)
    second = learned.observe(observation(scene, walk[1], 1.0), walk[1], 1.0, start.memory)
    assert len(second.memory) == 2 and second.memory[0] is start.memory[0]
    assert len(start.memory) == 1  # the first state is unchanged


def test_dream_state_is_immutable(start):
    assert isinstance(start, DreamState) and DreamState.__dataclass_params__.frozen
    with pytest.raises(dataclasses.FrozenInstanceError):
        start.imagined_steps = 3  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        start.memory = ()  # type: ignore[misc]


def test_facing_is_the_world_heading_toward_a_point():
    # Heading 0 looks along -z, a quarter turn counter-clockwise looks along -x.
    assert facing(np.zeros(2), np.array([0.0, -2.0])) == pytest.approx(0.0)
    assert facing(np.zeros(2), np.array([-1.0, 0.0])) == pytest.approx(math.pi / 2)
    assert facing(np.zeros(2), np.array([1.0, 0.0])) == pytest.approx(-math.pi / 2)
    assert abs(facing(np.zeros(2), np.array([0.0, 3.0]))) == pytest.approx(math.pi)
    assert facing(np.ones(2), np.ones(2)) == 0.0


# --- learned imagination ----------------------------------------------------------------------


def test_learned_imagination_walks_to_the_waypoint(learned, synthesizer, predictor, walk, start):
    panorama, after = learned.imagine(start, xz(walk[1]))
    assert panorama is after.panorama
    assert after.imagined_steps == 1 and after.imagined
    heading = facing(xz(walk[0]), xz(walk[1]))
    assert after.heading == pytest.approx(heading, abs=1e-6)
    expected_position = [walk[1][0], walk[0][1], walk[1][2]]  # the current floor height kept
    np.testing.assert_allclose(after.position, expected_position, atol=1e-5)
    s = learned.mapping.view_size_px
    assert after.views["rgb"].shape == (12, s, s, 3) and after.views["rgb"].dtype == np.uint8
    assert after.views["depth"].shape == (12, s, s) and after.views["depth"].dtype == np.float32
    assert after.views["semantic"].shape == (12, s, s)
    # The panorama is the synthesizer's, the views are cut from it, the waypoints read them.
    direct = synthesizer.synthesize(
        start.panorama,
        torch.tensor([expected_position], dtype=torch.float32),
        torch.tensor([heading], dtype=torch.float32),
    )
    torch.testing.assert_close(panorama.rgb, direct.rgb)
    torch.testing.assert_close(panorama.range_m, direct.range_m)
    (expected,) = predict_waypoints(predictor, after.views)
    np.testing.assert_allclose(after.prediction.heatmap, expected.heatmap, atol=1e-6)
    same_candidates(after.prediction.candidates, expected.candidates)
    assert after.memory is start.memory  # imagination adds nothing to memory
    # It goes on from its own imagination.
    _, further = learned.imagine(after, xz(walk[2]))
    assert further.imagined_steps == 2
    assert further.heading == pytest.approx(facing(xz(walk[1]), xz(walk[2])), abs=1e-5)
    assert further.memory is start.memory


def test_imagined_views_match_the_imagined_panorama(learned, walk, start):
    panorama, after = learned.imagine(start, xz(walk[1]))
    # The views are the panorama's pixels: taken back to a panorama they give it again (RGB up
    # to its rounding to uint8).
    back = learned.panorama_from_views(after.views, after.position, after.heading)
    covered = torch.from_numpy(learned.mapping.covered)
    assert torch.equal(back.semantic[0][covered], panorama.semantic[0][covered])
    torch.testing.assert_close(back.range_m[0][covered], panorama.range_m[0][covered],
                               atol=1e-4, rtol=1e-5)  # fmt: skip
    rgb_error = (back.rgb[0][covered] - panorama.rgb[0][covered]).abs().max()
    assert float(rgb_error) <= 0.5 / 255 + 1e-6


def test_imagine_many_equals_one_by_one(scene, learned, walk, start):
    other = learned.observe(observation(scene, walk[1], -2.0), walk[1], -2.0, start.memory)
    states = [start, other, start]
    targets = [xz(walk[1]), xz(walk[2]), xz(walk[2])]
    together = learned.imagine_many(states, targets)
    assert len(together) == 3
    for state, target, (panorama, after) in zip(states, targets, together, strict=True):
        alone, alone_after = learned.imagine(state, target)
        torch.testing.assert_close(panorama.rgb, alone.rgb, atol=1e-5, rtol=1e-5)
        torch.testing.assert_close(panorama.range_m, alone.range_m, atol=1e-4, rtol=1e-5)
        assert (panorama.semantic == alone.semantic).float().mean() > 0.999
        assert after.heading == pytest.approx(alone_after.heading)
        np.testing.assert_allclose(after.position, alone_after.position)
        np.testing.assert_allclose(after.prediction.heatmap, alone_after.prediction.heatmap,
                                   atol=1e-3)  # fmt: skip
        assert after.memory is state.memory
    assert learned.imagine_many([], []) == []


def test_mismatched_lengths_raise(learned, start, walk):
    with pytest.raises(ValueError, match="2 states but 1 waypoints"):
        learned.imagine_many([start, start], [xz(walk[1])])


# --- copy memory ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def copier(predictor, view_px, synthesizer):
    return CopyMemoryImagination(predictor, view_px, synthesizer.config.height_px)


def test_copy_memory_turns_the_nearest_real_panorama(scene, copier, walk):
    first = copier.observe(observation(scene, walk[0], 0.3), walk[0], 0.3)
    second = copier.observe(observation(scene, walk[2], 2.0), walk[2], 2.0, first.memory)
    # From the second viewpoint toward a point just beside the first: the first's content.
    near_first = xz(walk[0]) + np.array([0.05, -0.05])
    panorama, at_first = copier.imagine(second, near_first)
    heading = facing(xz(walk[2]), near_first)
    turn = torch.tensor([heading - 0.3], dtype=torch.float32)
    source = first.panorama
    assert torch.equal(panorama.rgb, turn_equirect(source.rgb, turn))
    assert torch.equal(panorama.range_m, turn_equirect(source.range_m, turn))
    assert torch.equal(panorama.semantic, turn_equirect(source.semantic, turn))
    assert torch.equal(panorama.valid, turn_equirect(source.valid, turn))
    assert at_first.heading == pytest.approx(heading, abs=1e-6)
    np.testing.assert_allclose(at_first.position[[0, 2]], near_first, atol=1e-5)
    assert at_first.position[1] == pytest.approx(walk[2][1], abs=1e-5)
    assert at_first.memory is second.memory and at_first.imagined_steps == 1
    # From that imagined state back toward the second viewpoint: the real second panorama, not
    # the imagined one it stands in.
    near_second = xz(walk[2]) + np.array([-0.05, 0.02])
    again, at_second = copier.imagine(at_first, near_second)
    heading2 = facing(near_first, near_second)
    turn2 = torch.tensor([heading2 - 2.0], dtype=torch.float32)
    assert torch.equal(again.rgb, turn_equirect(second.panorama.rgb, turn2))
    assert torch.equal(again.range_m, turn_equirect(second.panorama.range_m, turn2))
    assert at_second.imagined_steps == 2 and at_second.memory is second.memory
    assert all(a is b for a, b in zip(at_second.memory, second.memory, strict=True))


def test_copy_memory_needs_a_real_observation(copier, start, walk):
    empty = dataclasses.replace(start, memory=())
    with pytest.raises(ValueError, match="at least one real observation"):
        copier.imagine(empty, xz(walk[1]))


# --- the oracle -------------------------------------------------------------------------------


def test_perfect_imagination_is_the_true_render(scene, predictor, view_px, synthesizer, walk):
    height = synthesizer.config.height_px
    perfect = PerfectImagination(scene.renderer.render, predictor, view_px, height)
    assert perfect.oracle is True and perfect.name == "perfect"
    state = perfect.observe(observation(scene, walk[0], 1.1), walk[0], 1.1)
    panorama, after = perfect.imagine(state, xz(walk[1]))
    heading = facing(xz(walk[0]), xz(walk[1]))
    where = np.array([walk[1][0], walk[0][1], walk[1][2]])
    truth = observation(scene, where, heading)
    for key in ("rgb", "depth", "semantic"):
        np.testing.assert_array_equal(after.views[key], truth[key])
    expected = perfect.observe(truth, where, heading)
    for a, b in zip(panorama.tensors(), expected.panorama.tensors(), strict=True):
        torch.testing.assert_close(a, b)
    (prediction,) = predict_waypoints(predictor, truth)
    np.testing.assert_array_equal(after.prediction.heatmap, prediction.heatmap)
    same_candidates(after.prediction.candidates, prediction.candidates)
    assert after.imagined_steps == 1 and len(after.memory) == 1


def test_perfect_imagination_stands_on_the_snapped_position(scene, predictor, view_px, walk):
    snap = scene.navigator.snap_to_navigable
    perfect = PerfectImagination(scene.renderer.render, predictor, view_px, 16, snap=snap)
    state = perfect.observe(observation(scene, walk[0], 0.0), walk[0], 0.0)
    target = xz(walk[1]) + np.array([0.07, 0.03])
    _, after = perfect.imagine(state, target)
    wanted = snap(np.array([target[0], walk[0][1], target[1]]))
    np.testing.assert_allclose(after.position, wanted, atol=1e-5)
    truth = observation(scene, wanted, after.heading)
    np.testing.assert_array_equal(after.views["depth"], truth["depth"])


def test_only_the_perfect_imagination_is_an_oracle(learned, copier):
    assert learned.oracle is False and learned.name == "learned"
    assert copier.oracle is False and copier.name == "copy_memory"
    assert PerfectImagination.oracle is True


def test_learned_range_is_nearer_the_truth_than_the_unmoved_source(scene, learned, walk, start):
    # The shipped synthesizer's imagined range is far nearer the true range at the waypoint
    # than the source's own (unmoved) range is.
    panorama, after = learned.imagine(start, xz(walk[1]))
    truth = learned.observe(
        observation(scene, after.position, after.heading), after.position, after.heading
    )
    covered = truth.panorama.valid[0] & (truth.panorama.range_m[0] > 0)
    imagined_error = (panorama.range_m[0] - truth.panorama.range_m[0]).abs()[covered].mean()
    turn = torch.tensor([after.heading - start.heading])
    unmoved = turn_equirect(start.panorama.range_m, turn)[0]
    unmoved_error = (unmoved - truth.panorama.range_m[0]).abs()[covered].mean()
    assert float(imagined_error) < float(unmoved_error)
