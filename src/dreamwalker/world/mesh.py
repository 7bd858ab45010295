"""Triangle meshes of scenes: the ``SceneMesh`` every other part reads, and merging them.

A ``SceneMesh`` is plain arrays in the Habitat frame (metres, y up). Each face carries a semantic
id (0 = unknown), a base colour and a procedural material (``semantics.Material``) that the
renderer evaluates at the hit point.

Scene files are written by ``gltf_export.export_glb`` and read by ``gltf_import.load_scene_file``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SceneMesh:
    """A triangle soup with per-face labels.

    vertices: ``[V, 3]`` float64, metres, Habitat frame (y up).
    faces: ``[F, 3]`` int32 vertex indices.
    face_semantic: ``[F]`` int16 semantic class ids (``semantics.SEMANTIC_CLASSES``; 0 unknown).
    face_color: ``[F, 3]`` uint8 base RGB colour.
    face_material: ``[F]`` uint8 ``semantics.Material`` ids (PLAIN for scenes made elsewhere).
    name: a human-readable name (the scene id or file name).
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_semantic: np.ndarray
    face_color: np.ndarray
    face_material: np.ndarray
    name: str = ""

    @property
    def num_faces(self) -> int:
        return int(self.faces.shape[0])

    @property
    def bounds(self) -> np.ndarray:
        """``[2, 3]``: the min and max corners of the vertices."""
        return np.stack([self.vertices.min(axis=0), self.vertices.max(axis=0)])

    def face_normals(self) -> np.ndarray:
        """``[F, 3]`` unit normals (right-hand rule over the face's vertex order)."""
        tri = self.vertices[self.faces]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        length = np.linalg.norm(n, axis=1, keepdims=True)
        return n / np.maximum(length, 1e-12)


# ---- merging ------------------------------------------------------------------------------


def merge_meshes(meshes: list[SceneMesh], name: str = "") -> SceneMesh:
    """One ``SceneMesh`` holding all faces of ``meshes`` in order (face indices offset).

    Arrays take the ``SceneMesh`` dtypes (float64, int32, int16, uint8, uint8). Raises
    ``ValueError`` for an empty list or a total beyond int32 vertex indices.
    """
    if not meshes:
        raise ValueError("merge_meshes needs at least one mesh")
    counts = np.array([len(m.vertices) for m in meshes], dtype=np.int64)
    if counts.sum() > np.iinfo(np.int32).max:
        raise ValueError(f"merged mesh would have {counts.sum()} vertices, beyond int32 indices")
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
    faces = [
        np.asarray(m.faces, dtype=np.int64) + off for m, off in zip(meshes, offsets, strict=True)
    ]
    return SceneMesh(
        vertices=np.concatenate([np.asarray(m.vertices, np.float64) for m in meshes]),
        faces=np.concatenate(faces).astype(np.int32),
        face_semantic=np.concatenate([np.asarray(m.face_semantic, np.int16) for m in meshes]),
        face_color=np.concatenate([np.asarray(m.face_color, np.uint8) for m in meshes]),
        face_material=np.concatenate([np.asarray(m.face_material, np.uint8) for m in meshes]),
        name=name,
    )
