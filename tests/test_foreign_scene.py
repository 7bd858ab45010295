"""Scenes made elsewhere: a .glb built with trimesh (z-up, vertex colours, no labels) works in
the whole task; a house exported to .glb and loaded back renders identically."""

from __future__ import annotations

from dataclasses import replace
from functools import partial

import numpy as np
import pytest
import trimesh

from dreamwalker.config import preset
from dreamwalker.data.generate import BenchmarkConfig, records_to_splits, scene_paths
from dreamwalker.evaluation.agents import agent_factory
from dreamwalker.evaluation.run_identity import RunIdentity
from dreamwalker.evaluation.runner import EvalConfig, run_evaluation
from dreamwalker.execution import ExecutionConfig
from dreamwalker.world.env import VLNCEEnv
from dreamwalker.world.gltf_export import export_glb
from dreamwalker.world.gltf_import import load_scene_file
from dreamwalker.world.house import build_house
from dreamwalker.world.house_mesh import house_to_mesh
from dreamwalker.world.render import PanoramaRenderer, RenderConfig
from dreamwalker.world.scene import load_scene

WALL = (0.9, 0.85, 0.7)


def _box(lo, hi, rgb) -> trimesh.Trimesh:
    """A box between corners given in a y-up frame, coloured per vertex."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    box = trimesh.creation.box(extents=hi - lo)
    box.apply_translation((lo + hi) / 2)
    box.visual.vertex_colors = np.tile([*(np.asarray(rgb) * 255).astype(int), 255], (8, 1))
    return box


def two_room_flat_z_up(path) -> None:
    """Write a 12 m x 4 m flat of two rooms joined by a 1 m doorway, as a z-up .glb."""
    parts = [
        _box((-0.1, -0.1, -0.1), (12.1, 0.0, 4.1), (0.5, 0.35, 0.2)),  # floor
        _box((-0.1, 2.6, -0.1), (12.1, 2.7, 4.1), (0.95, 0.95, 0.95)),  # ceiling
        _box((-0.1, 0.0, -0.1), (12.1, 2.6, 0.0), WALL),
        _box((-0.1, 0.0, 4.0), (12.1, 2.6, 4.1), WALL),
        _box((-0.1, 0.0, 0.0), (0.0, 2.6, 4.0), WALL),
        _box((12.0, 0.0, 0.0), (12.1, 2.6, 4.0), WALL),
        _box((5.95, 0.0, 0.0), (6.05, 2.6, 1.5), (0.3, 0.5, 0.8)),  # dividing wall ...
        _box((5.95, 0.0, 2.5), (6.05, 2.6, 4.0), (0.3, 0.5, 0.8)),  # ... with a doorway
        _box((2.0, 0.0, 1.5), (3.0, 0.8, 2.5), (0.8, 0.1, 0.1)),  # a table-like block
    ]
    y_up_to_z_up = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], float)
    scene = trimesh.Scene()
    for index, part in enumerate(parts):
        scene.add_geometry(part, node_name=f"part{index}", transform=y_up_to_z_up)
    scene.export(path)


@pytest.fixture(scope="module")
def flat_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("flat") / "flat.glb"
    two_room_flat_z_up(path)
    return path


@pytest.fixture(scope="module")
def world():
    config = preset("test")
    return replace(config.world, up_axis="z", render=RenderConfig(view_size_px=24))


def test_foreign_scene_renders_and_navigates(flat_path, world):
    scene = load_scene(str(flat_path), world)
    assert scene.layout is None
    assert set(np.unique(scene.mesh.face_semantic)) == {0}
    grid = scene.navigator.grid
    area = grid.navigable.sum() * grid.cell_m**2
    free_floor = 12 * 4 - 1.0  # minus the table block
    assert 0.7 * free_floor < area < free_floor
    assert scene.navigator.floor_y == pytest.approx(0.0, abs=0.03)
    panorama = scene.renderer.render(np.array([4.0, 0.0, 2.0]), 0.0)
    assert (panorama.depth > 0).all(), "the flat is closed: every ray hits"
    assert panorama.rgb.reshape(-1, 3).std(axis=0).min() > 5, "colours come from the file"
    # The two rooms connect only through the doorway (z in [1.5, 2.5]): around its corner,
    # kept 0.1 m (the agent radius) away, the walk is two straight legs.
    a, b = np.array([3.0, 0.0, 0.5]), np.array([9.0, 0.0, 0.5])
    assert not scene.navigator.line_of_sight(a, b)
    around_corner = 2 * np.hypot(3.0, 1.5 + 0.1 - 0.5)
    assert around_corner <= scene.navigator.geodesic_distance(a, b) <= 1.03 * around_corner


def test_foreign_scene_episodes_and_oracle(flat_path, world, tmp_path):
    scene = load_scene(str(flat_path), world)
    config = BenchmarkConfig(instructions_per_path=1)
    records = scene_paths(scene, {"val_unseen": 4}, config)
    assert len(records) == 4
    splits, _ = records_to_splits(records)
    episodes = [episode for episode, _ in splits["val_unseen"]]
    for episode in episodes:
        assert 4 <= len(episode.reference_path) <= 7
        assert 5.0 <= episode.geodesic_distance <= 20.0
        assert "meter" in episode.instruction.instruction_text
    summary = run_evaluation(
        EvalConfig(RunIdentity("val_unseen", "oracle"), str(tmp_path)),
        ExecutionConfig(workers=1, progress=False),
        episodes,
        partial(VLNCEEnv, world, preset("test").env),
        agent_factory("oracle"),
    )
    assert summary.metrics["sr"] == 1.0


def test_exported_house_renders_identically(tmp_path):
    mesh = house_to_mesh(build_house(7))
    export_glb(mesh, tmp_path / "house.glb")
    loaded = load_scene_file(tmp_path / "house.glb")
    config = RenderConfig(view_size_px=32)
    original, reloaded = PanoramaRenderer(mesh, config), PanoramaRenderer(loaded, config)
    rng = np.random.default_rng(0)
    x0, z0, x1, z1 = build_house(7).bounds_xz
    for _ in range(3):
        position = np.array([rng.uniform(x0 + 1, x1 - 1), 0.0, rng.uniform(z0 + 1, z1 - 1)])
        heading = rng.uniform(-np.pi, np.pi)
        a, b = original.render(position, heading), reloaded.render(position, heading)
        np.testing.assert_array_equal(a.semantic, b.semantic)
        np.testing.assert_allclose(a.depth, b.depth, atol=1e-4)
        assert np.abs(a.rgb.astype(int) - b.rgb.astype(int)).max() <= 1
