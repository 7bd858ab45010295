"""Someone else's scene that the agent cannot use: a wrong up axis, no floor, or a floor too
small for the agent is one line naming the file and saying what to try, in the library and in
the CLI (exit code 2, no traceback)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from typer.testing import CliRunner

from dreamwalker.cli import app
from dreamwalker.config import preset
from dreamwalker.errors import SceneFloorError, WrongUpAxisError
from dreamwalker.world.gltf_export import export_glb
from dreamwalker.world.mesh import SceneMesh
from dreamwalker.world.navgrid_build import least_clear_width_m
from dreamwalker.world.navigation import NavigationConfig, Navigator
from dreamwalker.world.scene import load_scene

runner = CliRunner()


def quads_mesh(quads: list[list[tuple[float, float, float]]], name: str) -> SceneMesh:
    """One-sided quads (corners counter-clockwise seen from the side they face), y up."""
    vertices = np.array([corner for quad in quads for corner in quad], dtype=np.float64)
    faces = np.array(
        [[4 * q, 4 * q + 1, 4 * q + 2] for q in range(len(quads))]
        + [[4 * q, 4 * q + 2, 4 * q + 3] for q in range(len(quads))],
        dtype=np.int32,
    )
    count = len(faces)
    return SceneMesh(
        vertices=vertices,
        faces=faces,
        face_semantic=np.zeros(count, np.int16),
        face_color=np.full((count, 3), 128, np.uint8),
        face_material=np.zeros(count, np.uint8),
        name=name,
    )


def floor_quad(size_x: float, size_z: float) -> list[tuple[float, float, float]]:
    """An upward-facing floor over ``[0, size_x] x [0, size_z]`` at y = 0."""
    return [(0, 0, 0), (0, 0, size_z), (size_x, 0, size_z), (size_x, 0, 0)]


def tent_stage() -> SceneMesh:
    """A y-up 4 m x 4 m tent: a floor under two 45-degree slopes meeting 2 m up. Loaded as
    z-up, every surface is vertical or slanted (no floor): numpy's "zero-size array" before."""
    slope_south = [(0, 0, 0), (4, 0, 0), (4, 2, 2), (0, 2, 2)]
    slope_north = [(0, 2, 2), (4, 2, 2), (4, 0, 4), (0, 0, 4)]
    return quads_mesh([floor_quad(4, 4), slope_south, slope_north], "tent")


def floorless_tunnel() -> SceneMesh:
    """A 4 m x 3 m ceiling 2.5 m up on two walls facing each other: no floor with either axis."""
    ceiling = [(0, 2.5, 0), (4, 2.5, 0), (4, 2.5, 3), (0, 2.5, 3)]
    west_wall = [(0, 0, 0), (0, 2.5, 0), (0, 2.5, 3), (0, 0, 3)]
    east_wall = [(4, 0, 0), (4, 0, 3), (4, 2.5, 3), (4, 2.5, 0)]
    return quads_mesh([ceiling, west_wall, east_wall], "tunnel")


@pytest.fixture(scope="module")
def stages(tmp_path_factory):
    """The test scenes as .glb files, by name."""
    folder = tmp_path_factory.mktemp("stages")
    meshes = {
        "tent.glb": tent_stage(),
        "bare_floor.glb": quads_mesh([floor_quad(3, 2)], "bare floor"),
        "tunnel.glb": floorless_tunnel(),
        "tile.glb": quads_mesh([floor_quad(0.3, 0.3)], "tile"),
        "narrow.glb": quads_mesh([floor_quad(0.45, 0.45)], "narrow"),
        "wide_enough.glb": quads_mesh([floor_quad(0.55, 0.55)], "wide enough"),
    }
    for file_name, mesh in meshes.items():
        export_glb(mesh, folder / file_name)
    return folder


@pytest.fixture(scope="module")
def world_config():
    return preset("test").world


def navigator_of(path, world_config, up_axis: str) -> Navigator:
    """The navigator of a scene file loaded with ``up_axis``."""
    return load_scene(str(path), replace(world_config, up_axis=up_axis)).navigator


def one_line(error: Exception) -> str:
    text = str(error)
    assert "\n" not in text
    return text


@pytest.mark.parametrize("stage", ["tent.glb", "bare_floor.glb"])
def test_a_y_up_stage_loaded_as_z_up_says_to_try_up_axis_y(stages, world_config, stage):
    with pytest.raises(WrongUpAxisError) as caught:
        navigator_of(stages / stage, world_config, "z")
    message = one_line(caught.value)
    assert message.startswith(str(stages / stage))
    assert "with up axis 'z'" in message and "try --up-axis y" in message
    assert navigator_of(stages / stage, world_config, "y").navigable_area_m2 > 1.0


def test_a_z_up_file_loaded_as_y_up_says_to_try_up_axis_z(stages, world_config, tmp_path):
    z_up = tmp_path / "z_up_tent.glb"
    tent = tent_stage()
    x, y, z = tent.vertices.T
    export_glb(replace(tent, vertices=np.stack([x, -z, y], axis=1)), z_up)  # a rotation
    with pytest.raises(WrongUpAxisError, match=r"try --up-axis z"):
        navigator_of(z_up, world_config, "y")
    assert navigator_of(z_up, world_config, "z").navigable_area_m2 > 1.0


@pytest.mark.parametrize("up_axis", ["y", "z"])
def test_a_scene_without_floor_says_so(stages, world_config, up_axis):
    with pytest.raises(SceneFloorError) as caught:
        navigator_of(stages / "tunnel.glb", world_config, up_axis)
    assert not isinstance(caught.value, WrongUpAxisError)
    message = one_line(caught.value)
    assert message.startswith(str(stages / "tunnel.glb"))
    assert "no floor: no upward-facing horizontal surface" in message


@pytest.mark.parametrize("stage", ["tile.glb", "narrow.glb"])
def test_a_floor_too_small_says_how_big_it_is_and_what_the_agent_needs(stages, world_config, stage):
    with pytest.raises(SceneFloorError) as caught:
        navigator_of(stages / stage, world_config, "y")
    message = one_line(caught.value)
    assert message.startswith(str(stages / stage))
    assert "floor too small for the agent" in message and "m² navigable" in message
    assert "radius 0.10 m needs clear floor at least 0.50 m across" in message


def test_the_least_floor_named_in_the_message_is_enough(stages, world_config):
    assert least_clear_width_m(NavigationConfig()) == pytest.approx(0.5)
    navigator = navigator_of(stages / "wide_enough.glb", world_config, "y")
    assert navigator.grid.navigable.any()


def test_a_navigator_over_a_bare_mesh_raises_the_same_error():
    with pytest.raises(SceneFloorError, match=r"^tile: floor too small"):
        Navigator(quads_mesh([floor_quad(0.3, 0.3)], "tile"))
    with pytest.raises(SceneFloorError, match=r"^tunnel: no floor"):
        Navigator(floorless_tunnel())


# ---- the CLI ------------------------------------------------------------------------------


def world_command(glb, up_axis: str, out):
    arguments = ["world", "--glb", glb, "--up-axis", up_axis, "--out", out, "--preset", "test"]
    return runner.invoke(app, [str(a) for a in arguments], catch_exceptions=False)


@pytest.mark.parametrize(
    ("stage", "up_axis", "fragments"),
    [
        ("tent.glb", "z", ["no floor the agent can use with up axis 'z'", "try --up-axis y"]),
        ("tunnel.glb", "y", ["no floor: no upward-facing horizontal surface"]),
        ("tile.glb", "y", ["floor too small for the agent", "needs clear floor at least 0.50 m"]),
    ],
)
def test_the_world_command_prints_one_line_and_exits_2(stages, tmp_path, stage, up_axis, fragments):
    result = world_command(stages / stage, up_axis, tmp_path / "out")
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    text = " ".join(result.output.split())
    assert text.startswith("error:") and str(stages / stage) in text
    for fragment in fragments:
        assert fragment in text, (fragment, text)


def test_the_world_command_draws_a_bare_floor(stages, tmp_path):
    result = world_command(stages / "bare_floor.glb", "y", tmp_path / "out")
    assert result.exit_code == 0, result.output
    assert (tmp_path / "out" / "topdown.png").is_file()
