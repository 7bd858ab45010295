"""Triangle meshes of scenes: the ``SceneMesh`` every other part reads, and .glb/.gltf I/O.

A ``SceneMesh`` is plain arrays in the Habitat frame (metres, y up). Each face carries a semantic
id (0 = unknown), a base colour and a procedural material (``semantics.Material``) that the
renderer evaluates at the hit point.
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
