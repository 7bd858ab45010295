"""Scene mesh file I/O: export_glb / load_scene_file round trips, foreign glTF import, errors."""

from __future__ import annotations

import json
import os
import struct

import numpy as np
import pytest
import trimesh
from PIL import Image

from dreamwalker.errors import OutputFolderError, SceneFormatError, UnknownSceneError
from dreamwalker.world.colors import linear_to_srgb_u8, srgb_to_linear
from dreamwalker.world.gltf_export import export_glb
from dreamwalker.world.gltf_import import load_scene_file
from dreamwalker.world.mesh import SceneMesh, merge_meshes
from dreamwalker.world.semantics import Material

RED, BLUE, GREEN, YELLOW = (255, 0, 0), (0, 0, 255), (0, 255, 0), (255, 255, 0)
# Quadrants of the test texture, keyed by (u half, v half) in trimesh's UV convention (v up).
QUADRANT_COLORS = {(0, 1): RED, (1, 1): BLUE, (0, 0): GREEN, (1, 0): YELLOW}


# ---- helpers ------------------------------------------------------------------------------


def labelled_mesh() -> SceneMesh:
    """Two tetrahedra sharing vertices, one unused vertex, varied semantics/materials/colours."""
    rng = np.random.default_rng(3)
    vertices = rng.uniform(-5.0, 5.0, size=(9, 3))
    faces = np.array(
        [[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2], [4, 5, 6], [4, 6, 7], [4, 7, 5], [5, 7, 6]],
        dtype=np.int32,
    )  # vertex 8 is used by no face
    return SceneMesh(
        vertices=vertices,
        faces=faces,
        face_semantic=np.array([1, 1, 2, 3, 6, 23, 31, 0], dtype=np.int16),
        face_color=rng.integers(0, 256, size=(8, 3)).astype(np.uint8),
        face_material=np.array([1, 1, 2, 3, 4, 5, 6, 0], dtype=np.uint8),
        name="two tetrahedra",
    )


def soup_mesh(num_faces: int, seed: int = 0) -> SceneMesh:
    """A triangle soup: 3 fresh vertices per face, in face order."""
    rng = np.random.default_rng(seed)
    return SceneMesh(
        vertices=rng.uniform(-10.0, 10.0, size=(3 * num_faces, 3)),
        faces=np.arange(3 * num_faces, dtype=np.int32).reshape(-1, 3),
        face_semantic=rng.integers(0, 32, size=num_faces).astype(np.int16),
        face_color=rng.integers(64, 256, size=(num_faces, 3)).astype(np.uint8),
        face_material=rng.integers(0, 7, size=num_faces).astype(np.uint8),
        name="soup",
    )


def assert_same_mesh(loaded: SceneMesh, original: SceneMesh) -> None:
    """Identical arrays (vertices at float32 precision) and dtypes."""
    expected_vertices = original.vertices.astype(np.float32).astype(np.float64)
    np.testing.assert_array_equal(loaded.vertices, expected_vertices)
    np.testing.assert_array_equal(loaded.faces, original.faces)
    np.testing.assert_array_equal(loaded.face_semantic, original.face_semantic)
    np.testing.assert_array_equal(loaded.face_color, original.face_color)
    np.testing.assert_array_equal(loaded.face_material, original.face_material)
    assert loaded.vertices.dtype == np.float64
    assert loaded.faces.dtype == np.int32
    assert loaded.face_semantic.dtype == np.int16
    assert loaded.face_color.dtype == np.uint8
    assert loaded.face_material.dtype == np.uint8


def split_glb(data: bytes) -> tuple[dict, bytes]:
    """The JSON document and BIN chunk of a .glb."""
    json_length = struct.unpack("<I", data[12:16])[0]
    document = json.loads(data[20 : 20 + json_length])
    binary_length = struct.unpack("<I", data[20 + json_length : 24 + json_length])[0]
    start = 28 + json_length
    return document, data[start : start + binary_length]


def join_glb(document: dict, binary: bytes = b"") -> bytes:
    """A .glb from a JSON document and an optional BIN chunk (already 4-byte padded)."""
    text = json.dumps(document).encode()
    text += b" " * (-len(text) % 4)
    chunks = struct.pack("<II", len(text), 0x4E4F534A) + text
    if binary:
        chunks += struct.pack("<II", len(binary), 0x004E4942) + binary
    return struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks


def quadrant_texture() -> Image.Image:
    """8x8 image: red top-left, blue top-right, green bottom-left, yellow bottom-right."""
    pixels = np.zeros((8, 8, 3), dtype=np.uint8)
    pixels[:4, :4], pixels[:4, 4:] = RED, BLUE
    pixels[4:, :4], pixels[4:, 4:] = GREEN, YELLOW
    return Image.fromarray(pixels)


def textured_box() -> tuple[trimesh.Trimesh, list[tuple[int, int, int]]]:
    """A unit box (unshared vertices) whose face ``i`` maps into texture quadrant ``i % 4``,
    its UVs shifted by ``i // 4 - 1`` whole turns in u (to exercise REPEAT wrapping).
    Returns the box and each face's expected colour."""
    box = trimesh.creation.box()
    box.unmerge_vertices()
    uv = np.zeros((len(box.vertices), 2))
    expected = []
    quadrants = list(QUADRANT_COLORS)
    for i, face in enumerate(box.faces):
        qu, qv = quadrants[i % 4]
        corner = np.array([0.5 * qu + (i // 4 - 1), 0.5 * qv])
        uv[face] = corner + np.array([[0.1, 0.1], [0.4, 0.1], [0.1, 0.4]])
        expected.append(QUADRANT_COLORS[(qu, qv)])
    material = trimesh.visual.material.PBRMaterial(baseColorTexture=quadrant_texture())
    box.visual = trimesh.visual.TextureVisuals(uv=uv, material=material)
    return box, expected


def vertex_colored_box() -> tuple[trimesh.Trimesh, list[tuple[int, int, int]]]:
    """A unit box whose vertices with x > 0 are red and the others black (linear COLOR_0).

    A face's colour is the sRGB of the mean linear red of its corners: 0, 1/3, 2/3 or 1 of red.
    """
    box = trimesh.creation.box()
    colors = np.zeros((len(box.vertices), 4), dtype=np.uint8)
    colors[:, 3] = 255
    colors[box.vertices[:, 0] > 0, 0] = 255
    box.visual = trimesh.visual.ColorVisuals(box, vertex_colors=colors)
    srgb_of_thirds = {0: 0, 1: 156, 2: 213, 3: 255}  # sRGB of linear 0, 1/3, 2/3, 1
    red_corners = (box.vertices[box.faces][:, :, 0] > 0).sum(axis=1)
    return box, [(srgb_of_thirds[int(n)], 0, 0) for n in red_corners]


def factor_box() -> tuple[trimesh.Trimesh, list[tuple[int, int, int]]]:
    """A unit box coloured only by baseColorFactor (linear 0.5, 0.25, 1.0)."""
    box = trimesh.creation.box()
    material = trimesh.visual.material.PBRMaterial(baseColorFactor=[0.5, 0.25, 1.0, 1.0])
    box.visual = trimesh.visual.TextureVisuals(material=material)
    return box, [(188, 137, 255)] * len(box.faces)  # sRGB of linear (128, 64, 255)/255


def rotation_y(angle_rad: float) -> np.ndarray:
    return trimesh.transformations.rotation_matrix(angle_rad, [0.0, 1.0, 0.0])


def translation(x: float, y: float, z: float) -> np.ndarray:
    return trimesh.transformations.translation_matrix([x, y, z])


def foreign_scene() -> tuple[trimesh.Scene, np.ndarray, np.ndarray, np.ndarray]:
    """Three boxes made with trimesh: textured under a two-level node hierarchy, vertex
    coloured at the origin, factor coloured under a mirroring transform.

    Returns the scene, and for every face of it (in no particular order) the expected world
    triangle ``[F, 3, 3]`` (y up; corners reordered under the mirror so that the winding stays
    outward), the expected colour ``[F, 3]`` and its box centre ``[F, 3]``.
    """
    scene = trimesh.Scene()
    triangles, colors, centres = [], [], []

    def add(made, world, node, parent="world", parent_world=None) -> None:
        box, expected = made
        local = world if parent_world is None else np.linalg.inv(parent_world) @ world
        scene.add_geometry(box, node_name=node, parent_node_name=parent, transform=local)
        faces = box.faces if np.linalg.det(world[:3, :3]) > 0 else box.faces[:, [0, 2, 1]]
        triangles.append(trimesh.transform_points(box.vertices, world)[faces])
        colors.extend(expected)
        centres.append(np.tile(world[:3, 3], (len(box.faces), 1)))

    group_world = translation(10.0, 0.0, 0.0)
    scene.graph.update(frame_from="world", frame_to="group", matrix=group_world)
    textured_world = group_world @ rotation_y(np.pi / 2) @ translation(0.0, 1.0, 0.0)
    add(textured_box(), textured_world, "textured", parent="group", parent_world=group_world)
    add(vertex_colored_box(), np.eye(4), "vertex colours")
    mirror = translation(0.0, 0.0, -4.0) @ np.diag([-1.0, 1.0, 1.0, 1.0])
    add(factor_box(), mirror, "factor")
    return scene, np.concatenate(triangles), np.array(colors), np.concatenate(centres)


def match_faces(loaded: SceneMesh, triangles: np.ndarray) -> np.ndarray:
    """Index into ``triangles`` of each loaded face, matched by centroid."""
    expected_centroids = triangles.mean(axis=1)
    loaded_centroids = loaded.vertices[loaded.faces].mean(axis=1)
    distance = np.linalg.norm(loaded_centroids[:, None] - expected_centroids[None], axis=2)
    match = distance.argmin(axis=1)
    assert distance.min(axis=1).max() < 1e-5
    assert len(set(match.tolist())) == len(triangles) == loaded.num_faces
    return match


# ---- round trip ---------------------------------------------------------------------------


def test_round_trip_restores_shared_vertices_labels_and_unused_vertex(tmp_path):
    mesh = labelled_mesh()
    path = tmp_path / "scene.glb"
    export_glb(mesh, path)
    loaded = load_scene_file(path)
    assert_same_mesh(loaded, mesh)
    assert loaded.name == "two tetrahedra"
    assert load_scene_file(path, name="other").name == "other"


def test_round_trip_of_a_soup_stores_no_face_indices(tmp_path):
    mesh = soup_mesh(500)
    path = tmp_path / "soup.glb"
    export_glb(mesh, path)
    assert_same_mesh(load_scene_file(path), mesh)
    document, _ = split_glb(path.read_bytes())
    marker = document["asset"]["extras"]["dreamwalker"]
    assert "faces" not in marker and "loose_vertices" not in marker
    # POSITION + COLOR_0 + labels + exact colour: about 63 bytes a face, plus the JSON.
    assert path.stat().st_size < 70 * mesh.num_faces + 4096


def test_export_overwrites_and_leaves_no_temporary_file(tmp_path):
    path = tmp_path / "out" / "scene.glb"  # the folder is created
    export_glb(soup_mesh(3, seed=1), path)
    export_glb(labelled_mesh(), path)
    assert sorted(p.name for p in path.parent.iterdir()) == ["scene.glb"]
    assert_same_mesh(load_scene_file(path), labelled_mesh())


def test_export_is_viewable_as_plain_gltf_with_the_face_colours(tmp_path):
    """With our marker removed the file loads as any viewer sees it: COLOR_0 in linear RGB."""
    mesh = soup_mesh(200, seed=2)
    path = tmp_path / "scene.glb"
    export_glb(mesh, path)
    document, binary = split_glb(path.read_bytes())
    assert document["asset"]["version"] == "2.0"
    del document["asset"]["extras"]
    plain = tmp_path / "plain.glb"
    plain.write_bytes(join_glb(document, binary))
    seen = load_scene_file(plain)
    assert seen.num_faces == mesh.num_faces
    np.testing.assert_allclose(seen.vertices[seen.faces], mesh.vertices[mesh.faces], atol=1e-5)
    difference = np.abs(seen.face_color.astype(int) - mesh.face_color.astype(int))
    assert difference.max() <= 2
    assert not seen.face_semantic.any()
    assert (seen.face_material == Material.PLAIN).all()


def test_export_rejects_an_empty_or_inconsistent_mesh(tmp_path):
    mesh = labelled_mesh()
    empty = SceneMesh(mesh.vertices, np.zeros((0, 3), np.int32), *[np.zeros(0)] * 3)
    with pytest.raises(ValueError, match="faces"):
        export_glb(empty, tmp_path / "empty.glb")
    short = SceneMesh(mesh.vertices, mesh.faces, mesh.face_semantic[:3], mesh.face_color,
                      mesh.face_material)  # fmt: skip
    with pytest.raises(ValueError, match="face_semantic"):
        export_glb(short, tmp_path / "short.glb")
    assert not list(tmp_path.iterdir())


# ---- foreign files ------------------------------------------------------------------------


def test_trimesh_glb_flattens_nodes_and_colours_each_face(tmp_path):
    scene, triangles, colors, centres = foreign_scene()
    path = tmp_path / "foreign.glb"
    scene.export(path)
    loaded = load_scene_file(path)
    match = match_faces(loaded, triangles)
    np.testing.assert_allclose(loaded.vertices[loaded.faces], triangles[match], atol=1e-5)
    difference = np.abs(loaded.face_color.astype(int) - colors[match])
    assert difference.max() <= 1
    # Winding stays outward, the mirrored box included.
    outward = loaded.vertices[loaded.faces].mean(axis=1) - centres[match]
    assert (np.einsum("fc,fc->f", loaded.face_normals(), outward) > 0).all()
    assert not loaded.face_semantic.any()
    assert (loaded.face_material == Material.PLAIN).all()
    assert loaded.name == "foreign"


def test_texture_halves_give_their_colours_to_the_faces_mapped_there(tmp_path):
    box, _ = textured_box()
    path = tmp_path / "halves.glb"
    trimesh.Scene(box).export(path)
    loaded = load_scene_file(path)
    left = loaded.face_color[[0, 2, 4, 6, 8, 10]]  # u in the left half: red or green
    right = loaded.face_color[[1, 3, 5, 7, 9, 11]]  # right half: blue or yellow
    assert {tuple(c) for c in left} == {RED, GREEN}
    assert {tuple(c) for c in right} == {BLUE, YELLOW}


def test_texture_and_factor_multiply_in_linear_rgb(tmp_path):
    box = trimesh.creation.box()
    grey = Image.fromarray(np.full((4, 4, 3), 128, dtype=np.uint8))  # sRGB 128 = linear 0.216
    material = trimesh.visual.material.PBRMaterial(
        baseColorTexture=grey, baseColorFactor=[0.5, 1.0, 0.25, 1.0]
    )
    box.visual = trimesh.visual.TextureVisuals(uv=np.full((8, 2), 0.5), material=material)
    path = tmp_path / "tinted.glb"
    trimesh.Scene(box).export(path)
    loaded = load_scene_file(path)
    # linear 0.216 * (128, 255, 64) / 255 = (0.108, 0.216, 0.054) -> sRGB (93, 128, 66)
    difference = np.abs(loaded.face_color.astype(int) - np.array([93, 128, 66]))
    assert difference.max() <= 1


def test_z_up_file_is_rotated_to_y_up(tmp_path):
    scene, *_ = foreign_scene()
    scene.add_geometry(trimesh.creation.box(), node_name="raised", transform=translation(0, 0, 7))
    path = tmp_path / "zup.glb"
    scene.export(path)
    y_up = load_scene_file(path, up_axis="y")
    z_up = load_scene_file(path, up_axis="z")
    x, y, z = y_up.vertices.T
    np.testing.assert_allclose(z_up.vertices, np.stack([x, z, -y], axis=1))
    np.testing.assert_array_equal(z_up.faces, y_up.faces)
    np.testing.assert_array_equal(z_up.face_color, y_up.face_color)
    assert z_up.bounds[1, 1] == pytest.approx(7.5)  # the box 7 m up the file's z is 7 m up y
    # A rotation, not a mirror: normals turn with the vertices.
    rotated = y_up.face_normals()[:, [0, 2, 1]] * np.array([1.0, 1.0, -1.0])
    np.testing.assert_allclose(z_up.face_normals(), rotated, atol=1e-9)


def test_gltf_with_separate_bin_loads_like_the_glb(tmp_path):
    scene, *_ = foreign_scene()
    scene.export(tmp_path / "same.glb")
    folder = tmp_path / "gltf"
    folder.mkdir()
    for file_name, data in trimesh.exchange.gltf.export_gltf(scene).items():
        (folder / file_name).write_bytes(data)
    assert list(folder.glob("*.bin"))
    from_gltf = load_scene_file(folder / "model.gltf")
    from_glb = load_scene_file(tmp_path / "same.glb")
    np.testing.assert_allclose(from_gltf.vertices, from_glb.vertices)
    np.testing.assert_array_equal(from_gltf.faces, from_glb.faces)
    np.testing.assert_array_equal(from_gltf.face_color, from_glb.face_color)


def test_missing_texture_image_falls_back_to_mid_grey(tmp_path):
    box, _ = textured_box()
    files = trimesh.exchange.gltf.export_gltf(trimesh.Scene(box))
    document = json.loads(files.pop("model.gltf"))
    document["images"] = [{"uri": "no_such_image.png"}]
    for file_name, data in files.items():
        (tmp_path / file_name).write_bytes(data)
    (tmp_path / "scene.gltf").write_text(json.dumps(document))
    loaded = load_scene_file(tmp_path / "scene.gltf")
    assert loaded.num_faces == 12
    assert (loaded.face_color == 128).all()


# ---- errors -------------------------------------------------------------------------------


def test_missing_file_is_an_unknown_scene(tmp_path):
    with pytest.raises(UnknownSceneError, match="nothing.glb"):
        load_scene_file(tmp_path / "nothing.glb")


def test_unknown_up_axis_is_a_value_error(tmp_path):
    path = tmp_path / "scene.glb"
    export_glb(labelled_mesh(), path)
    with pytest.raises(ValueError, match="up_axis"):
        load_scene_file(path, up_axis="x")


def write_corrupt_files(folder) -> dict[str, bytes]:
    """Broken files by name, each a different way to be wrong."""
    rng = np.random.default_rng(0)
    scene, *_ = foreign_scene()
    good = scene.export(file_type="glb")
    ours = folder / "ours.glb"
    export_glb(labelled_mesh(), ours)
    document, binary = split_glb(ours.read_bytes())
    document["asset"]["extras"]["dreamwalker"]["num_faces"] = 10**6
    dangling = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 3}}]}],
    }
    return {
        "random.glb": rng.bytes(4096),
        "random.gltf": rng.bytes(4096),
        "empty.glb": b"",
        "truncated.glb": good[: len(good) // 2],
        "header_only.glb": good[:12],
        "dangling_accessor.glb": join_glb(dangling),
        "points_only.glb": trimesh.Scene(trimesh.PointCloud(rng.random((9, 3)))).export(
            file_type="glb"
        ),
        "bad_marker.glb": join_glb(document, binary),
    }


def test_corrupt_truncated_or_empty_files_raise_scene_format_error_naming_the_file(tmp_path):
    for file_name, data in write_corrupt_files(tmp_path).items():
        path = tmp_path / file_name
        path.write_bytes(data)
        with pytest.raises(SceneFormatError) as raised:
            load_scene_file(path)
        message = str(raised.value)
        assert file_name in message and "\n" not in message, message
        if file_name == "truncated.glb":
            assert "truncated" in message
        if file_name == "points_only.glb":
            assert "no triangles" in message


def test_output_folder_under_a_file_is_an_output_folder_error(tmp_path):
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("x")
    with pytest.raises(OutputFolderError, match="not_a_folder"):
        export_glb(labelled_mesh(), blocker / "scene.glb")


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root writes anywhere")
def test_read_only_output_folder_is_an_output_folder_error(tmp_path):
    folder = tmp_path / "read_only"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        with pytest.raises(OutputFolderError, match="read_only"):
            export_glb(labelled_mesh(), folder / "scene.glb")
        assert not list(folder.iterdir())
    finally:
        folder.chmod(0o755)


# ---- merging and colour helpers -----------------------------------------------------------


def test_merge_offsets_face_indices_and_keeps_labels():
    first, second = labelled_mesh(), soup_mesh(4)
    merged = merge_meshes([first, second], name="both")
    assert merged.name == "both"
    assert merged.num_faces == first.num_faces + second.num_faces
    np.testing.assert_array_equal(merged.faces[8:], second.faces + len(first.vertices))
    np.testing.assert_array_equal(merged.vertices[merged.faces[8:]], second.vertices[second.faces])
    np.testing.assert_array_equal(merged.face_semantic[:8], first.face_semantic)
    np.testing.assert_array_equal(merged.face_color[8:], second.face_color)
    assert merged.faces.dtype == np.int32
    with pytest.raises(ValueError):
        merge_meshes([])


def test_srgb_conversion_round_trips_every_byte():
    codes = np.arange(256)
    np.testing.assert_array_equal(linear_to_srgb_u8(srgb_to_linear(codes / 255.0)), codes)
    assert srgb_to_linear(np.array([0.5]))[0] == pytest.approx(0.214, abs=1e-3)
