"""Writing a ``SceneMesh`` as a binary glTF 2.0 (.glb) scene file (layout in ``gltf_format``)."""

from __future__ import annotations

import json
import os
import struct

import numpy as np

from dreamwalker.paths import atomic_write_bytes
from dreamwalker.world.colors import u8_srgb_to_linear_table
from dreamwalker.world.gltf_format import (
    CHUNK_BIN,
    CHUNK_JSON,
    COMPONENT_DTYPES,
    FORMAT_NAME,
    FORMAT_VERSION,
    GLB_MAGIC,
)
from dreamwalker.world.mesh import SceneMesh

_ARRAY_BUFFER = 34962
_UBYTE, _SHORT, _UINT, _FLOAT = 5121, 5122, 5125, 5126


def export_glb(mesh: SceneMesh, path: str | os.PathLike) -> None:
    """Write ``mesh`` to ``path`` as a binary glTF 2.0 file (layout in ``gltf_format``).

    Viewers show the face colours (COLOR_0); ``load_scene_file`` restores the mesh exactly,
    except that vertices pass through float32. The parent folder is created if missing; the file
    is written to a temporary name and renamed, so readers never see half a file. Raises
    ``ValueError`` for an inconsistent or empty mesh and ``OutputFolderError`` when the folder
    cannot be created or written.
    """
    _check_exportable(mesh)
    atomic_write_bytes(path, _encode_glb(mesh))


def _check_exportable(mesh: SceneMesh) -> None:
    """Raise ``ValueError`` naming the first array whose shape or values break the contract."""
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    n = f.shape[0] if f.ndim == 2 else -1
    if v.ndim != 2 or v.shape[1] != 3 or not np.isfinite(v).all():
        raise ValueError(f"vertices must be a finite [V, 3] array, got shape {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or n == 0:
        raise ValueError(f"faces must be a non-empty [F, 3] array, got shape {f.shape}")
    if f.min() < 0 or f.max() >= len(v):
        raise ValueError(f"faces index vertices outside [0, {len(v)})")
    expected = {
        "face_semantic": (n,),
        "face_color": (n, 3),
        "face_material": (n,),
    }
    for field, shape in expected.items():
        got = np.shape(getattr(mesh, field))
        if got != shape:
            raise ValueError(f"{field} must have shape {shape}, got {got}")


def _encode_glb(mesh: SceneMesh) -> bytes:
    """The .glb bytes of a checked mesh."""
    builder = _GlbBuilder()
    faces = np.asarray(mesh.faces, dtype=np.int64)
    num_faces, num_vertices = len(faces), len(mesh.vertices)
    corner = faces.reshape(-1)
    positions = np.asarray(mesh.vertices, dtype=np.float32)[corner]
    face_color = np.asarray(mesh.face_color, dtype=np.uint8)
    attributes = {
        "POSITION": builder.add_vertex_positions(positions),
        "COLOR_0": builder.add_vertex_colors(np.repeat(face_color, 3, axis=0)),
    }
    attributes.update(builder.add_face_labels(mesh.face_semantic, mesh.face_material))
    extras: dict = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "name": mesh.name,
        "num_vertices": num_vertices,
        "num_faces": num_faces,
        "face_color": builder.add_accessor(face_color, _UBYTE, "VEC3"),
    }
    if num_vertices != 3 * num_faces or not np.array_equal(corner, np.arange(3 * num_faces)):
        extras["faces"] = builder.add_accessor(corner.astype(np.uint32), _UINT, "SCALAR")
    loose = np.ones(num_vertices, dtype=bool)
    loose[corner] = False
    if loose.any():
        loose_xyz = np.asarray(mesh.vertices, dtype=np.float32)[loose]
        extras["loose_vertices"] = builder.add_accessor(loose_xyz, _FLOAT, "VEC3")
    return builder.finish(attributes, extras)


class _GlbBuilder:
    """Collects buffer views and accessors of one binary chunk, then writes the .glb bytes."""

    def __init__(self) -> None:
        self._blobs: list[bytes] = []
        self._size = 0
        self.buffer_views: list[dict] = []
        self.accessors: list[dict] = []

    def add_view(self, data: bytes, stride: int | None = None, vertex: bool = False) -> int:
        """Append ``data`` (padded to 4 bytes) as a buffer view; returns its index."""
        view = {"buffer": 0, "byteOffset": self._size, "byteLength": len(data)}
        if stride is not None:
            view["byteStride"] = stride
        if vertex:
            view["target"] = _ARRAY_BUFFER
        padded = data + b"\x00" * (-len(data) % 4)
        self._blobs.append(padded)
        self._size += len(padded)
        self.buffer_views.append(view)
        return len(self.buffer_views) - 1

    def add_accessor(
        self,
        values: np.ndarray,
        component: int,
        kind: str,
        view: int | None = None,
        offset: int = 0,
        normalized: bool = False,
    ) -> int:
        """Add an accessor over ``values`` ``[N]`` or ``[N, k]``; a new tight view unless
        ``view`` is given. Returns the accessor index."""
        if view is None:
            data = np.ascontiguousarray(values, dtype=COMPONENT_DTYPES[component])
            view = self.add_view(data.tobytes())
        accessor = {"bufferView": view, "componentType": component, "count": len(values)}
        accessor["type"] = kind
        if offset:
            accessor["byteOffset"] = offset
        if normalized:
            accessor["normalized"] = True
        self.accessors.append(accessor)
        return len(self.accessors) - 1

    def add_vertex_positions(self, positions: np.ndarray) -> int:
        """POSITION accessor (with the min/max glTF requires) of ``[N, 3]`` float32 metres."""
        view = self.add_view(np.ascontiguousarray(positions).tobytes(), vertex=True)
        index = self.add_accessor(positions, _FLOAT, "VEC3", view=view)
        self.accessors[index]["min"] = [float(x) for x in positions.min(axis=0)]
        self.accessors[index]["max"] = [float(x) for x in positions.max(axis=0)]
        return index

    def add_vertex_colors(self, srgb: np.ndarray) -> int:
        """COLOR_0 accessor of ``[N, 3]`` sRGB uint8 colours, stored linear RGBA8."""
        rgba = np.full((len(srgb), 4), 255, dtype=np.uint8)
        rgba[:, :3] = np.round(u8_srgb_to_linear_table()[srgb] * 255.0).astype(np.uint8)
        view = self.add_view(rgba.tobytes(), vertex=True)
        return self.add_accessor(rgba, _UBYTE, "VEC4", view=view, normalized=True)

    def add_face_labels(self, semantic: np.ndarray, material: np.ndarray) -> dict[str, int]:
        """_SEMANTIC and _MATERIAL accessors, 3 per face, interleaved at a 4-byte stride."""
        layout = np.dtype([("semantic", "<i2"), ("material", "u1"), ("pad", "u1")])
        labels = np.zeros(3 * len(semantic), dtype=layout)
        labels["semantic"] = np.repeat(np.asarray(semantic, dtype=np.int16), 3)
        labels["material"] = np.repeat(np.asarray(material, dtype=np.uint8), 3)
        view = self.add_view(labels.tobytes(), stride=4, vertex=True)
        return {
            "_SEMANTIC": self.add_accessor(labels, _SHORT, "SCALAR", view=view),
            "_MATERIAL": self.add_accessor(labels, _UBYTE, "SCALAR", view=view, offset=2),
        }

    def finish(self, attributes: dict[str, int], extras: dict) -> bytes:
        """The whole .glb: header, JSON chunk (space padded), BIN chunk (zero padded)."""
        document = {
            "asset": {
                "version": "2.0",
                "generator": f"dreamwalker {FORMAT_NAME} v{FORMAT_VERSION}",
                "extras": {"dreamwalker": extras},
            },
            "scene": 0,
            "scenes": [{"nodes": [0]}],
            "nodes": [{"mesh": 0, "name": extras["name"] or "scene"}],
            "meshes": [{"primitives": [{"attributes": attributes, "mode": 4, "material": 0}]}],
            "materials": [
                {
                    "pbrMetallicRoughness": {
                        "baseColorFactor": [1.0, 1.0, 1.0, 1.0],
                        "metallicFactor": 0.0,
                        "roughnessFactor": 1.0,
                    },
                    "doubleSided": True,
                }
            ],
            "accessors": self.accessors,
            "bufferViews": self.buffer_views,
            "buffers": [{"byteLength": self._size}],
        }
        text = json.dumps(document, separators=(",", ":")).encode("utf-8")
        text += b" " * (-len(text) % 4)
        binary = b"".join(self._blobs)
        total = 12 + 8 + len(text) + 8 + len(binary)
        return b"".join(
            [
                struct.pack("<4sII", GLB_MAGIC, 2, total),
                struct.pack("<II", len(text), CHUNK_JSON),
                text,
                struct.pack("<II", len(binary), CHUNK_BIN),
                binary,
            ]
        )
