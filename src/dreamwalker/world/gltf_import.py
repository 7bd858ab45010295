"""Loading a .glb/.gltf scene file as one ``SceneMesh``: ours exactly, any other flattened."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import os
import struct
from pathlib import Path

import numpy as np

from dreamwalker.errors import SceneFormatError, UnknownSceneError
from dreamwalker.world.colors import linear_to_srgb_u8, u8_srgb_to_linear_table
from dreamwalker.world.gltf_format import (
    CHUNK_BIN,
    CHUNK_JSON,
    COMPONENT_DTYPES,
    FORMAT_NAME,
    FORMAT_VERSION,
    GLB_MAGIC,
)
from dreamwalker.world.mesh import SceneMesh, merge_meshes
from dreamwalker.world.semantics import Material

UP_AXES = ("y", "z")
MISSING_COLOR = (128, 128, 128)
"""Face colour (sRGB) of faces of a foreign file that carry no colour at all."""

_TYPE_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
_UNDECODABLE_EXTENSIONS = ("EXT_meshopt_compression", "KHR_draco_mesh_compression")
# Barycentric points (inside every triangle) at which a face's texture is sampled.
_TEXTURE_SAMPLE_WEIGHTS = (
    (1 / 3, 1 / 3, 1 / 3),
    (2 / 3, 1 / 6, 1 / 6),
    (1 / 6, 2 / 3, 1 / 6),
    (1 / 6, 1 / 6, 2 / 3),
)
# Rotation taking z-up coordinates (x, y, z) to y-up (x, z, -y): -90 degrees about +x, det +1.
_Z_UP_TO_Y_UP = ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, -1.0, 0.0))


def load_scene_file(
    path: str | os.PathLike, up_axis: str = "y", name: str | None = None
) -> SceneMesh:
    """Load a .glb or .gltf scene as one ``SceneMesh`` in the Habitat frame (metres, y up).

    Files written by ``export_glb`` come back exactly (vertices at float32 precision). Any other
    glTF file is flattened: every mesh instance of the default scene is moved by its node's world
    transform (winding flipped under mirroring transforms, so normals stay outward) and gets
    semantic 0 (unknown) and material PLAIN; each face's colour is the glTF base colour at the
    face: base-colour texture (sampled inside the face, REPEAT wrapping) x baseColorFactor x
    mean COLOR_0, multiplied in linear RGB and stored as sRGB; mid grey when the file gives none.

    up_axis: the file's up axis; ``"z"`` maps (x, y, z) to (x, z, -y), a proper rotation.
    name: the mesh's name; default the name stored by ``export_glb``, else the file's stem.
    Raises ``UnknownSceneError`` if there is no such file, ``SceneFormatError`` (one line,
    naming the file) if it is corrupt, truncated or holds no triangles, and ``ValueError`` for
    an unknown ``up_axis``.
    """
    if up_axis not in UP_AXES:
        raise ValueError(f"up_axis must be one of {UP_AXES}, got {up_axis!r}")
    file = Path(path)
    if not file.is_file():
        raise UnknownSceneError(f"{file}: no such scene file")
    is_glb, document, binary_at = _read_gltf_document(file)
    _check_decodable(file, document)
    marker = (document.get("asset") or {}).get("extras") or {}
    ours = marker.get("dreamwalker") if isinstance(marker, dict) else None
    if is_glb and isinstance(ours, dict) and ours.get("format") == FORMAT_NAME:
        mesh = _decode_ours(file, document, ours, binary_at)
    else:
        mesh = _load_foreign(file, is_glb)
    if up_axis == "z":
        mesh = dataclasses.replace(mesh, vertices=z_up_to_y_up(mesh.vertices))
    return mesh if name is None else dataclasses.replace(mesh, name=name)


def z_up_to_y_up(points: np.ndarray) -> np.ndarray:
    """``[N, 3]`` points (x, y, z) of a z-up frame as (x, z, -y) in the y-up Habitat frame.

    A proper rotation (-90 degrees about +x, determinant +1): handedness and winding are kept.
    """
    return np.asarray(points, dtype=np.float64) @ np.array(_Z_UP_TO_Y_UP).T


def with_other_up_axis(mesh: SceneMesh, loaded_with: str) -> SceneMesh:
    """``mesh``, loaded with up axis ``loaded_with``, as it loads with the other up axis."""
    if loaded_with not in UP_AXES:
        raise ValueError(f"up_axis must be one of {UP_AXES}, got {loaded_with!r}")
    rotation = np.array(_Z_UP_TO_Y_UP)
    # Loaded as z-up, file points p became R p: undo R. Loaded as y-up, apply R.
    vertices = mesh.vertices @ (rotation if loaded_with == "z" else rotation.T)
    return dataclasses.replace(mesh, vertices=vertices)


def _format_error(file: Path, problem: str) -> SceneFormatError:
    """A one-line ``SceneFormatError`` naming ``file``."""
    line = " ".join(str(problem).split())
    return SceneFormatError(f"{file}: {line[:300]}")


def _read_gltf_document(file: Path) -> tuple[bool, dict, tuple[int, int] | None]:
    """Parse the JSON of a .glb (by its magic) or .gltf file.

    Returns ``(is_glb, document, binary_at)`` where ``binary_at`` is ``(offset, length)`` of a
    .glb's BIN chunk (None if absent). Raises ``SceneFormatError`` for anything malformed.
    """
    with open(file, "rb") as stream:
        head = stream.read(12)
        if head[:4] == GLB_MAGIC:
            return (True, *_read_glb_chunks(file, stream, head))
        text = head + stream.read()
    if not text.strip():
        raise _format_error(file, "empty file")
    if file.suffix.lower() == ".glb":
        raise _format_error(file, "not a binary glTF file (no 'glTF' magic at the start)")
    try:
        document = json.loads(text.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise _format_error(file, f"not a glTF file: invalid JSON ({error})") from error
    if not isinstance(document, dict):
        raise _format_error(file, "not a glTF file: JSON is not an object")
    return False, document, None


def _read_glb_chunks(file: Path, stream, head: bytes) -> tuple[dict, tuple[int, int] | None]:
    """Check a .glb's header and read its JSON chunk (the stream is just past the header)."""
    size = os.fstat(stream.fileno()).st_size
    if len(head) < 12:
        raise _format_error(file, f"truncated glb: {size} bytes, shorter than its header")
    _, version, declared = struct.unpack("<4sII", head)
    if version != 2:
        raise _format_error(file, f"glTF version {version} is not supported (only 2)")
    if declared > size:
        raise _format_error(file, f"truncated glb: header says {declared} bytes, file has {size}")
    chunk = stream.read(8)
    if len(chunk) < 8:
        raise _format_error(file, "truncated glb: no JSON chunk")
    length, kind = struct.unpack("<II", chunk)
    if kind != CHUNK_JSON or 20 + length > declared:
        raise _format_error(file, "corrupt glb: the first chunk is not a complete JSON chunk")
    try:
        document = json.loads(stream.read(length).decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise _format_error(file, f"corrupt glb: invalid JSON chunk ({error})") from error
    if not isinstance(document, dict):
        raise _format_error(file, "corrupt glb: JSON chunk is not an object")
    binary_at = None
    chunk = stream.read(8)
    if len(chunk) == 8:
        length, kind = struct.unpack("<II", chunk)
        if kind == CHUNK_BIN:
            if stream.tell() + length > declared:
                raise _format_error(file, "truncated glb: BIN chunk runs past the end")
            binary_at = (stream.tell(), length)
    return document, binary_at


def _check_decodable(file: Path, document: dict) -> None:
    """Raise ``SceneFormatError`` if the file needs a compression extension we cannot decode."""
    required = document.get("extensionsRequired") or []
    for extension in _UNDECODABLE_EXTENSIONS:
        if extension not in required:
            continue
        if extension == "KHR_draco_mesh_compression" and _has_module("DracoPy"):
            continue
        raise _format_error(
            file, f"geometry uses {extension}, which cannot be decoded here (decompress it first)"
        )


def _has_module(module: str) -> bool:
    """Whether ``module`` can be imported."""
    return importlib.util.find_spec(module) is not None


# ---- import: our own files ----------------------------------------------------------------


def _decode_ours(
    file: Path, document: dict, marker: dict, binary_at: tuple[int, int] | None
) -> SceneMesh:
    """Rebuild the exact ``SceneMesh`` from a file written by ``export_glb``."""
    if marker.get("version") != FORMAT_VERSION:
        raise _format_error(file, f"unknown {FORMAT_NAME} version {marker.get('version')!r}")
    if binary_at is None:
        raise _format_error(file, "corrupt dreamwalker glb: no BIN chunk")
    with open(file, "rb") as stream:
        stream.seek(binary_at[0])
        binary = stream.read(binary_at[1])
    try:
        return _arrays_from_ours(document, marker, binary)
    except (KeyError, IndexError, TypeError, ValueError) as error:
        raise _format_error(
            file, f"corrupt dreamwalker glb: {type(error).__name__}: {error}"
        ) from error


def _arrays_from_ours(document: dict, marker: dict, binary: bytes) -> SceneMesh:
    """The ``SceneMesh`` held by our document and BIN chunk; raises on any inconsistency."""
    num_faces, num_vertices = int(marker["num_faces"]), int(marker["num_vertices"])
    attributes = document["meshes"][0]["primitives"][0]["attributes"]

    def read(index: int, rows: int) -> np.ndarray:
        values = _read_accessor(document, binary, index)
        if len(values) != rows:
            raise ValueError(f"accessor {index} has {len(values)} rows, expected {rows}")
        return values

    positions = read(attributes["POSITION"], 3 * num_faces).astype(np.float64)
    if "faces" in marker:
        corner = read(marker["faces"], 3 * num_faces).reshape(-1).astype(np.int64)
    else:
        corner = np.arange(3 * num_faces)
    if corner.size and (corner.min() < 0 or corner.max() >= num_vertices):
        raise ValueError("face indices out of range")
    vertices = np.zeros((num_vertices, 3))
    vertices[corner] = positions
    loose = np.ones(num_vertices, dtype=bool)
    loose[corner] = False
    if loose.any():
        vertices[loose] = read(marker["loose_vertices"], int(loose.sum()))
    return SceneMesh(
        vertices=vertices,
        faces=corner.reshape(-1, 3).astype(np.int32),
        face_semantic=read(attributes["_SEMANTIC"], 3 * num_faces)
        .reshape(-1)[::3]
        .astype(np.int16),
        face_color=read(marker["face_color"], num_faces).astype(np.uint8),
        face_material=read(attributes["_MATERIAL"], 3 * num_faces)
        .reshape(-1)[::3]
        .astype(np.uint8),
        name=str(marker.get("name", "")),
    )


def _read_accessor(document: dict, binary: bytes, index: int) -> np.ndarray:
    """Values ``[count, width]`` (raw component dtype) of a non-sparse accessor in ``binary``."""
    accessor = document["accessors"][index]
    view = document["bufferViews"][accessor["bufferView"]]
    if view.get("buffer", 0) != 0:
        raise ValueError(f"accessor {index} is not in the BIN chunk")
    dtype = COMPONENT_DTYPES[accessor["componentType"]]
    width = _TYPE_WIDTH[accessor["type"]]
    count = int(accessor["count"])
    stride = int(view.get("byteStride", dtype.itemsize * width))
    start = int(view.get("byteOffset", 0)) + int(accessor.get("byteOffset", 0))
    end = start + (count - 1) * stride + dtype.itemsize * width if count else start
    view_end = int(view.get("byteOffset", 0)) + int(view["byteLength"])
    if end > view_end or view_end > len(binary):
        raise ValueError(f"accessor {index} runs past its buffer view")
    values = np.ndarray(
        (count, width), dtype=dtype, buffer=binary, offset=start, strides=(stride, dtype.itemsize)
    )
    return values.copy()


# ---- import: any other glTF file ----------------------------------------------------------


def _load_foreign(file: Path, is_glb: bool) -> SceneMesh:
    """Flatten a glTF file made elsewhere with trimesh (see ``load_scene_file``)."""
    import trimesh

    try:
        scene = trimesh.load(str(file), file_type="glb" if is_glb else "gltf", force="scene")
        parts = _flatten_scene(scene)
    except Exception as error:  # trimesh raises many kinds on broken files
        raise _format_error(file, f"cannot read glTF: {type(error).__name__}: {error}") from error
    if not parts:
        raise _format_error(file, "no triangles (the scene holds no triangle meshes)")
    return merge_meshes(parts, name=file.stem)


def _flatten_scene(scene) -> list[SceneMesh]:
    """One ``SceneMesh`` per mesh instance of a trimesh ``Scene``, in world coordinates."""
    import trimesh

    parts = []
    for node in scene.graph.nodes_geometry:
        transform, geometry_name = scene.graph[node]
        geometry = scene.geometry[geometry_name]
        if not isinstance(geometry, trimesh.Trimesh) or len(geometry.faces) == 0:
            continue
        parts.append(_instance_mesh(geometry, np.asarray(transform, dtype=np.float64)))
    return parts


def _instance_mesh(geometry, transform: np.ndarray) -> SceneMesh:
    """A trimesh ``Trimesh`` placed by a ``[4, 4]`` world transform, as a PLAIN/unknown mesh."""
    vertices = np.asarray(geometry.vertices, dtype=np.float64)
    faces = np.asarray(geometry.faces, dtype=np.int64)
    world = vertices @ transform[:3, :3].T + transform[:3, 3]
    if np.linalg.det(transform[:3, :3]) < 0:
        faces = faces[:, [0, 2, 1]]
    num_faces = len(faces)
    return SceneMesh(
        vertices=world,
        faces=faces.astype(np.int32),
        face_semantic=np.zeros(num_faces, dtype=np.int16),
        face_color=_face_colors(geometry, np.asarray(geometry.faces, dtype=np.int64)),
        face_material=np.full(num_faces, int(Material.PLAIN), dtype=np.uint8),
    )


def _face_colors(geometry, faces: np.ndarray) -> np.ndarray:
    """``[F, 3]`` sRGB uint8 base colour of each face of a trimesh geometry.

    The product, in linear RGB, of whatever the file gives: texture, baseColorFactor, vertex
    colours (COLOR_0, mean of the face's corners). ``MISSING_COLOR`` when it gives none.
    """
    linear = np.ones((len(faces), 3), dtype=np.float64)
    known = False
    visual = geometry.visual
    material = getattr(visual, "material", None)
    factor = _material_factor(material)
    if factor is not None:
        linear *= factor
        known = True
    texels = _material_texels(material)
    uv = getattr(visual, "uv", None)
    if texels is not None and uv is not None and len(uv) == len(geometry.vertices):
        linear *= _sample_texture(texels, np.asarray(uv, dtype=np.float64), faces)
        known = True
    corner_colors = _vertex_colors(visual, len(geometry.vertices))
    if corner_colors is not None:
        linear *= corner_colors[faces].mean(axis=1)
        known = True
    elif getattr(visual, "kind", None) == "face":
        linear *= np.asarray(visual.face_colors, dtype=np.float64)[:, :3] / 255.0
        known = True
    if not known:
        return np.tile(np.array(MISSING_COLOR, dtype=np.uint8), (len(faces), 1))
    return linear_to_srgb_u8(linear)


def _material_factor(material) -> np.ndarray | None:
    """``[3]`` linear RGB baseColorFactor of a trimesh material, or None if it has none."""
    factor = getattr(material, "baseColorFactor", None)
    if factor is None:
        return None
    values = np.asarray(factor, dtype=np.float64).reshape(-1)[:3]
    return values / 255.0 if np.issubdtype(np.asarray(factor).dtype, np.integer) else values


def _material_texels(material) -> np.ndarray | None:
    """``[H, W, 3]`` uint8 sRGB base-colour texture of a trimesh material; None if it has none
    or the image cannot be decoded."""
    image = getattr(material, "baseColorTexture", None)
    if image is None:
        return None
    try:
        texels = np.asarray(image.convert("RGB"), dtype=np.uint8)
    except Exception:  # a missing or undecodable image: fall back to the other colour sources
        return None
    return texels if texels.ndim == 3 and texels.size else None


def _vertex_colors(visual, num_vertices: int) -> np.ndarray | None:
    """``[V, 3]`` linear vertex colours (COLOR_0) of a trimesh visual, or None."""
    colors = None
    if getattr(visual, "kind", None) == "vertex":
        colors = visual.vertex_colors
    elif hasattr(visual, "vertex_attributes") and "color" in visual.vertex_attributes:
        colors = visual.vertex_attributes["color"]
    if colors is None or len(colors) != num_vertices:
        return None
    colors = np.asarray(colors)
    scale = 255.0 if np.issubdtype(colors.dtype, np.integer) else 1.0
    return colors[:, :3].astype(np.float64) / scale


def _sample_texture(texels: np.ndarray, uv: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``[F, 3]`` mean linear colour of ``texels`` at fixed points inside each face.

    texels: ``[H, W, 3]`` uint8 sRGB. uv: ``[V, 2]`` in trimesh's convention (v up, i.e. glTF's
    v flipped); wrapped with REPEAT. Nearest-texel sampling.
    """
    height, width = texels.shape[:2]
    weights = np.asarray(_TEXTURE_SAMPLE_WEIGHTS)
    points = np.einsum("sk,fkc->fsc", weights, np.nan_to_num(uv)[faces])
    u = points[..., 0] % 1.0
    v_down = (1.0 - points[..., 1]) % 1.0
    column = np.minimum((u * width).astype(np.int64), width - 1)
    row = np.minimum((v_down * height).astype(np.int64), height - 1)
    linear = u8_srgb_to_linear_table()[texels[row, column]]
    return linear.mean(axis=1).astype(np.float64)
