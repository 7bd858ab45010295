"""Embree ray casting against a ``SceneMesh``, split across threads.

embreex releases the GIL while it traces, so a small thread pool uses every core without the
cost of processes. One ``RayCaster`` per mesh; it is cheap to query and safe to share between
threads.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh

from .mesh import SceneMesh

_MIN_RAYS_PER_THREAD = 4096


@dataclass(frozen=True)
class RayHits:
    """Results for ``N`` rays.

    distance_m: ``[N]`` float32 distance along the (unit) ray to the first hit; ``inf`` on a miss.
    face: ``[N]`` int64 index of the face hit; -1 on a miss.
    """

    distance_m: np.ndarray
    face: np.ndarray

    @property
    def hit(self) -> np.ndarray:
        return self.face >= 0


class RayCaster:
    """First-hit ray queries against one mesh.

    Args:
        mesh: the scene.
        threads: worker threads for large batches (default: the number of cores).
    """

    def __init__(self, mesh: SceneMesh, threads: int | None = None):
        if mesh.num_faces == 0:
            raise ValueError(f"mesh {mesh.name!r} has no faces to cast rays against")
        self.mesh = mesh
        self.threads = max(1, threads or os.cpu_count() or 1)
        self._scene = rtcore_scene.EmbreeScene()
        triangles = np.ascontiguousarray(mesh.vertices[mesh.faces], dtype=np.float32)
        TriangleMesh(self._scene, triangles)
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None

    def _run(self, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out = self._scene.run(origins, directions, output=1)
        return out["tfar"], out["primID"]

    def cast(self, origins: np.ndarray, directions: np.ndarray) -> RayHits:
        """Trace rays ``origins [N, 3]`` along unit ``directions [N, 3]`` (metres, world frame)."""
        origins = np.ascontiguousarray(np.broadcast_to(origins, directions.shape), np.float32)
        directions = np.ascontiguousarray(directions, np.float32)
        n = directions.shape[0]
        chunks = min(self.threads, max(1, n // _MIN_RAYS_PER_THREAD))
        if chunks == 1 or self._pool is None:
            tfar, prim = self._run(origins, directions)
        else:
            bounds = np.linspace(0, n, chunks + 1).astype(int)
            parts = list(
                self._pool.map(
                    lambda k: self._run(
                        origins[bounds[k] : bounds[k + 1]], directions[bounds[k] : bounds[k + 1]]
                    ),
                    range(chunks),
                )
            )
            tfar = np.concatenate([p[0] for p in parts])
            prim = np.concatenate([p[1] for p in parts])
        face = prim.astype(np.int64)
        distance = np.where(face >= 0, tfar, np.inf).astype(np.float32)
        return RayHits(distance_m=distance, face=face)
