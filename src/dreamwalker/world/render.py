"""Panoramic RGB, depth and semantics by ray casting a ``SceneMesh`` (DESIGN.md, Panorama).

A panorama is 12 square pinhole views (HFOV = VFOV = 90 deg), view ``k`` centred ``k * 30 deg``
clockwise of the agent's heading (view heading = heading - k * 30 deg). In every view row 0 is
the top of the image and column 0 its left. Depth is Habitat-style z-depth: the distance along
the view's optical axis, not along the ray; it is 0 where a ray hits nothing or hits beyond
``max_depth_m``. Semantic ids come from the hit face (0 where nothing is hit). RGB and semantics
are kept for hits beyond the depth range: only the depth sensor has a range limit.

Shading: colour = texture x (ambient + diffuse * |n . l|) x fog. The light is two-sided (the
normal is taken facing the camera, and |n . l| does not depend on its sign), so brightness
depends only on a face's orientation: faces and corners differ, a room seen from inside is lit.
Texture is ``materials.texture_colors``; pixels that hit nothing are black.

All 12 views are cast in one ``RayCaster`` call (its pool splits the rays across cores); the
texture and shading stage is split across the same number of threads (numpy releases the GIL on
large arrays). Results do not depend on the thread count.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from ..geometry import NUM_VIEWS, heading_to_forward, view_heading
from .materials import plane_axes, texture_brightness
from .mesh import SceneMesh
from .raycast import RayCaster
from .semantics import semantic_palette

_MIN_PIXELS_PER_SHADE_CHUNK = 8192
_MAX_PIXELS_PER_SHADE_CHUNK = 65536


def _default_light() -> tuple[float, float, float]:
    v = np.array([0.35, 0.85, 0.40])
    return tuple(float(c) for c in v / np.linalg.norm(v))  # type: ignore[return-value]


@dataclass(frozen=True)
class RenderConfig:
    """Settings of the panorama renderer."""

    view_size_px: int = 64
    """Side of each square view in pixels (HFOV = VFOV = 90 deg)."""
    max_depth_m: float = 10.0
    """Depth range in metres; hits further away read depth 0."""
    camera_height_m: float = 1.25
    """Camera height above the agent's floor position, metres."""
    light_direction: tuple[float, float, float] = field(default_factory=_default_light)
    """Unit vector (x, y, z) toward the light: from above, slanted so that walls facing x and z
    shade differently."""
    ambient: float = 0.45
    """Light reaching every surface, as a fraction of full brightness."""
    diffuse: float = 0.55
    """Directional light weight: brightness = ambient + diffuse * |n . l|."""
    fog: float = 0.15
    """Brightness lost linearly with distance, reaching this fraction at ``max_depth_m``."""
    threads: int | None = None
    """Threads for ray casting and shading; ``None`` means all cores."""

    def __post_init__(self) -> None:
        if self.view_size_px < 1:
            raise ValueError(f"view_size_px must be >= 1, got {self.view_size_px}")
        if self.max_depth_m <= 0:
            raise ValueError(f"max_depth_m must be > 0, got {self.max_depth_m}")
        if len(self.light_direction) != 3 or not math.isclose(
            float(np.linalg.norm(self.light_direction)), 1.0, rel_tol=1e-3
        ):
            raise ValueError(f"light_direction must be a unit 3-vector, got {self.light_direction}")
        if self.threads is not None and self.threads < 1:
            raise ValueError(f"threads must be >= 1 or None, got {self.threads}")


@dataclass(frozen=True)
class View:
    """One rendered view: rgb ``[H, W, 3]`` uint8, depth ``[H, W]`` float32 metres (z-depth,
    0 = no hit / out of range), semantic ``[H, W]`` int16 class ids (0 = no hit)."""

    rgb: np.ndarray
    depth: np.ndarray
    semantic: np.ndarray


@dataclass(frozen=True)
class Panorama:
    """12 views stacked: rgb ``[12, H, W, 3]`` uint8, depth ``[12, H, W]`` float32 metres,
    semantic ``[12, H, W]`` int16. View ``k`` is centred ``k * 30 deg`` clockwise of the heading."""

    rgb: np.ndarray
    depth: np.ndarray
    semantic: np.ndarray

    @property
    def num_views(self) -> int:
        return int(self.rgb.shape[0])

    def view(self, k: int) -> View:
        """View ``k`` alone."""
        return View(rgb=self.rgb[k], depth=self.depth[k], semantic=self.semantic[k])


def camera_rays(size_px: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit ray directions of one 90 deg pinhole view in its camera frame.

    Camera frame: x right, y up, looking along -z. Returns ``(directions [H*W, 3]`` float32 in
    row-major pixel order, row 0 at the top, ``cos_axis [H*W]`` float32: the cosine between each
    ray and the optical axis, so z-depth = ray length x cos_axis).
    """
    centres = (np.arange(size_px, dtype=np.float64) + 0.5) / size_px * 2.0 - 1.0
    u = np.broadcast_to(centres[None, :], (size_px, size_px))  # right, by column
    v = np.broadcast_to(-centres[:, None], (size_px, size_px))  # up, by row
    d = np.stack([u, v, -np.ones_like(u)], axis=-1).reshape(-1, 3)
    norm = np.linalg.norm(d, axis=1)
    return (d / norm[:, None]).astype(np.float32), (1.0 / norm).astype(np.float32)


def _yaw_matrix(heading_rad: float) -> np.ndarray:
    """``[3, 3]`` rotation about +y taking the camera frame to a view at this heading.

    Columns are the view's right, up and backward (+z camera) axes in the world frame.
    """
    fwd = heading_to_forward(heading_rad)
    right = np.array([-fwd[2], 0.0, fwd[0]])
    return np.stack([right, np.array([0.0, 1.0, 0.0]), -fwd], axis=1)


def panorama_rays(size_px: int, heading_rad: float = 0.0, num_views: int = NUM_VIEWS) -> np.ndarray:
    """World-frame unit ray directions ``[num_views * H * W, 3]`` float32 of a panorama.

    View ``k`` (outermost index) is rotated to ``geometry.view_heading(heading_rad, k)``.
    """
    local, _ = camera_rays(size_px)
    mats = np.stack([_yaw_matrix(view_heading(heading_rad, k)) for k in range(num_views)])
    return (
        np.einsum("kij,nj->kni", mats, local.astype(np.float64)).reshape(-1, 3).astype(np.float32)
    )


def _rotate_yaw(directions: np.ndarray, heading_rad: float) -> np.ndarray:
    """Rotate float32 directions ``[N, 3]`` about +y by ``heading_rad`` (counter-clockwise from
    above, as a heading increases). Returns a new ``[N, 3]`` float32 array."""
    c = np.float32(math.cos(heading_rad))
    s = np.float32(math.sin(heading_rad))
    out = np.empty_like(directions)
    x = directions[:, 0]
    z = directions[:, 2]
    # R_y(h) = [[c, 0, s], [0, 1, 0], [-s, 0, c]].
    np.multiply(x, c, out=out[:, 0])
    out[:, 0] += s * z
    out[:, 1] = directions[:, 1]
    np.multiply(z, c, out=out[:, 2])
    out[:, 2] -= s * x
    return out


class PanoramaRenderer:
    """Renders panoramas (and single views) of one mesh.

    Args:
        mesh: the scene.
        config: view size, depth range, lighting, threads.
    """

    def __init__(self, mesh: SceneMesh, config: RenderConfig | None = None):
        self.mesh = mesh
        self.config = config or RenderConfig()
        self.threads = max(1, self.config.threads or os.cpu_count() or 1)
        self._caster = RayCaster(mesh, threads=self.threads)
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None
        size = self.config.view_size_px
        _, cos_axis = camera_rays(size)
        self._pano_dirs = panorama_rays(size, 0.0)
        self._pano_cos = np.tile(cos_axis, NUM_VIEWS)
        self._view_dirs = self._pano_dirs[: size * size]
        self._view_cos = cos_axis
        # Per-face tables, so the per-pixel work is gathers and a few float32 passes.
        normals = mesh.face_normals()
        light = np.asarray(self.config.light_direction, dtype=np.float64)
        shade = self.config.ambient + self.config.diffuse * np.abs(normals @ light)
        self._face_shade = shade.astype(np.float32)
        self._face_color = np.ascontiguousarray(mesh.face_color, dtype=np.float32)
        self._face_material = np.ascontiguousarray(mesh.face_material, dtype=np.uint8)
        self._face_semantic = np.ascontiguousarray(mesh.face_semantic, dtype=np.int16)
        axes = plane_axes(normals)
        self._face_axis_a = np.ascontiguousarray(axes[:, 0], dtype=np.intp)
        self._face_axis_b = np.ascontiguousarray(axes[:, 1], dtype=np.intp)

    def close(self) -> None:
        """Stop the shading threads (the renderer stays usable single-threaded)."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def render(self, position: np.ndarray | list[float], heading_rad: float) -> Panorama:
        """Panorama at ``position`` ``[3]`` metres (y = the agent's floor height), heading in rad."""
        rgb, depth, sem = self._render_rays(position, heading_rad, self._pano_dirs, self._pano_cos)
        s = self.config.view_size_px
        return Panorama(
            rgb=rgb.reshape(NUM_VIEWS, s, s, 3),
            depth=depth.reshape(NUM_VIEWS, s, s),
            semantic=sem.reshape(NUM_VIEWS, s, s),
        )

    def render_view(self, position: np.ndarray | list[float], heading_rad: float) -> View:
        """One view looking along ``heading_rad`` (the same pixels as view 0 of ``render``)."""
        rgb, depth, sem = self._render_rays(position, heading_rad, self._view_dirs, self._view_cos)
        s = self.config.view_size_px
        return View(rgb=rgb.reshape(s, s, 3), depth=depth.reshape(s, s), semantic=sem.reshape(s, s))

    def _render_rays(
        self,
        position: np.ndarray | list[float],
        heading_rad: float,
        base_dirs: np.ndarray,
        cos_axis: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cast and shade rays ``base_dirs [N, 3]`` (heading 0) rotated to ``heading_rad``.

        Returns rgb ``[N, 3]`` uint8, depth ``[N]`` float32, semantic ``[N]`` int16.
        """
        eye = np.asarray(position, dtype=np.float64).copy()
        eye[1] += self.config.camera_height_m
        dirs = _rotate_yaw(base_dirs, heading_rad)
        hits = self._caster.cast(eye.astype(np.float32), dirs)
        n = dirs.shape[0]
        rgb = np.zeros((n, 3), dtype=np.uint8)
        depth = np.zeros(n, dtype=np.float32)
        sem = np.zeros(n, dtype=np.int16)
        chunks = self._chunks(n)
        eye32 = eye.astype(np.float32)

        def work(bounds: tuple[int, int]) -> None:
            lo, hi = bounds
            self._shade(eye32, dirs[lo:hi], cos_axis[lo:hi], hits.distance_m[lo:hi],
                        hits.face[lo:hi], rgb[lo:hi], depth[lo:hi], sem[lo:hi])  # fmt: skip

        if self._pool is None or len(chunks) == 1:  # the same chunks either way
            for c in chunks:
                work(c)
        else:
            list(self._pool.map(work, chunks))
        return rgb, depth, sem

    def _chunks(self, n: int) -> list[tuple[int, int]]:
        """Split ``n`` pixels into contiguous ranges: at most ``_MAX_PIXELS_PER_SHADE_CHUNK``
        each (so the temporaries stay in cache), at least one per thread for large batches."""
        per_thread = min(self.threads, max(1, n // _MIN_PIXELS_PER_SHADE_CHUNK))
        count = max(per_thread, -(-n // _MAX_PIXELS_PER_SHADE_CHUNK))
        edges = np.linspace(0, n, count + 1).astype(int)
        return [(int(edges[i]), int(edges[i + 1])) for i in range(count)]

    def _shade(
        self,
        eye: np.ndarray,
        dirs: np.ndarray,
        cos_axis: np.ndarray,
        distance: np.ndarray,
        face: np.ndarray,
        rgb_out: np.ndarray,
        depth_out: np.ndarray,
        sem_out: np.ndarray,
    ) -> None:
        """Fill one chunk's outputs in place.

        eye ``[3]`` float32 camera centre; dirs ``[M, 3]`` unit rays; cos_axis ``[M]``;
        distance ``[M]`` metres (inf on miss); face ``[M]`` (-1 on miss); outputs ``[M, 3]``
        uint8, ``[M]`` float32 and ``[M]`` int16, zero on entry.
        """
        hit = face >= 0
        if hit.all():  # closed scenes: skip compaction
            idx, f, t, d, c = slice(None), face, distance, dirs, cos_axis
        else:
            idx = np.flatnonzero(hit)
            if idx.size == 0:
                return
            f, t = np.take(face, idx), np.take(distance, idx)
            d, c = np.take(dirs, idx, axis=0), np.take(cos_axis, idx)
        z = t * c
        depth_out[idx] = np.where(z <= np.float32(self.config.max_depth_m), z, np.float32(0.0))
        sem_out[idx] = np.take(self._face_semantic, f)
        a, b = self._texture_coordinates(eye, d, t, f)
        factor = texture_brightness(np.take(self._face_material, f), a, b)
        rgb = np.take(self._face_color, f, axis=0)
        rgb *= factor[:, None]
        np.minimum(rgb, np.float32(255.0), out=rgb)
        rgb *= (np.take(self._face_shade, f) * self._fog(t))[:, None]
        rgb += np.float32(0.5)
        rgb_out[idx] = rgb.astype(np.uint8)

    def _texture_coordinates(
        self, eye: np.ndarray, dirs: np.ndarray, distance: np.ndarray, face: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Triplanar coordinates ``(a, b)`` ``[M]`` float32 metres of the hit points
        ``eye + dirs * distance`` (only the two needed world coordinates are computed)."""
        flat = np.ascontiguousarray(dirs).reshape(-1)
        base = np.arange(0, flat.size, 3, dtype=np.intp)
        out = []
        for axis in (np.take(self._face_axis_a, face), np.take(self._face_axis_b, face)):
            coord = np.take(flat, base + axis)
            coord *= distance
            coord += np.take(eye, axis)
            out.append(coord)
        return out[0], out[1]

    def _fog(self, distance: np.ndarray) -> np.ndarray:
        """Fog factor ``[M]``: 1 at the camera, ``1 - fog`` at ``max_depth_m`` and beyond."""
        cfg = self.config
        near = np.minimum(distance, np.float32(cfg.max_depth_m))
        return 1.0 - np.float32(cfg.fog / cfg.max_depth_m) * near


# ----------------------------------------------------------------------------- pictures


def strip_order(num_views: int = NUM_VIEWS) -> list[int]:
    """View indices left to right in a strip: from straight behind, through the left, ahead
    (view 0, in the middle), to the right: ``[6, 7, ..., 11, 0, 1, ..., 5]`` for 12 views.

    A person reading the strip left to right sweeps clockwise, as if turning their head from
    left to right, so what is left of the agent is on the left of the picture.
    """
    half = num_views // 2
    return [(k + half) % num_views for k in range(num_views)]


def depth_colormap(depth: np.ndarray, max_depth_m: float = 10.0) -> np.ndarray:
    """Depth ``[...]`` metres -> ``[..., 3]`` uint8 (viridis, near dark, far bright); 0 -> black."""
    from matplotlib import colormaps

    lut = (colormaps["viridis"](np.linspace(0.0, 1.0, 256))[:, :3] * 255.0).astype(np.uint8)
    level = np.clip(depth / max_depth_m * 255.0, 0, 255).astype(np.uint8)
    image = lut[level]
    image[depth <= 0] = 0
    return image


def semantic_colormap(semantic: np.ndarray) -> np.ndarray:
    """Semantic ids ``[...]`` -> ``[..., 3]`` uint8 via ``semantics.semantic_palette()``
    (ids outside the table are drawn magenta)."""
    palette = np.array(semantic_palette() + [(255, 0, 255)], dtype=np.uint8)
    ids = np.where((semantic >= 0) & (semantic < len(palette) - 1), semantic, len(palette) - 1)
    return palette[ids]


def panorama_strip(
    panorama: Panorama, channel: str = "rgb", max_depth_m: float = 10.0
) -> np.ndarray:
    """One channel of a panorama as an image ``[H, 12 * W, 3]`` uint8, views in ``strip_order``.

    channel: ``"rgb"``, ``"depth"`` (viridis over 0..max_depth_m, no-hit black) or
    ``"semantic"`` (semantic palette).
    """
    if channel == "rgb":
        views = panorama.rgb
    elif channel == "depth":
        views = depth_colormap(panorama.depth, max_depth_m)
    elif channel == "semantic":
        views = semantic_colormap(panorama.semantic)
    else:
        raise ValueError(f"channel must be 'rgb', 'depth' or 'semantic', got {channel!r}")
    order = strip_order(panorama.num_views)
    return np.concatenate([views[k] for k in order], axis=1)
