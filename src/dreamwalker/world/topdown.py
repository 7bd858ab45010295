"""Top-down maps of scenes for people: rooms, walls, doors, furniture, navigable area, paths.

Image orientation: x grows to the right and z grows downward, so north (-z) is up and an agent
at heading 0 looks "up" the image; a heading increase (turn left) turns it counter-clockwise on
the picture. Pixel ``(row, col)`` covers world
``x in [x0 + col / px_per_m, x0 + (col + 1) / px_per_m)``, ``z`` likewise with rows, where
``(x0, z0)`` is ``map_frame(...)[0:2]``.

With a ``HouseLayout`` the map is a floor plan: rooms filled with their room type colour and
labelled at their north edge, furniture footprints in their class colour, walls dark with gaps
at doors, windows light blue. Without one (a scene from a .glb made elsewhere) it shows a
projection of the mesh between 0.1 m and 2 m above the floor (the highest surface in that band at each
pixel), coloured by face semantics (face colour where the class is unknown). The navigable area is a translucent blue overlay; paths are
polylines (the reference path under the others), with a green start and a red goal marker; a
band below the map keys every path and marker and holds a scale bar in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from .grid import NavGrid
from .layout import HouseLayout
from .mesh import SceneMesh
from .semantics import SEMANTIC_CLASSES, semantic_palette

BACKGROUND = (245, 245, 245)
WALL_COLOR = (55, 55, 60)
WINDOW_COLOR = (150, 205, 255)
NAV_COLOR = (70, 150, 255)
NAV_ALPHA = 0.25
PATH_COLOR = (20, 20, 110)
START_COLOR = (0, 170, 0)
GOAL_COLOR = (220, 0, 0)
POINT_COLOR = (255, 200, 0)
SCALE_COLOR = (0, 0, 0)
EXTRA_PATH_COLORS = (
    (255, 127, 14),
    (148, 103, 189),
    (23, 190, 207),
    (140, 86, 75),
    (227, 119, 194),
    (188, 189, 34),
)
_MARGIN_M = 0.5
_MESH_BAND_M = (0.1, 2.0)
_MAX_LATTICE_STEPS = 600


@dataclass(frozen=True)
class MapFrame:
    """Where a map lies in the world: ``x0``, ``z0`` metres at the top-left corner of pixel
    (0, 0), ``px_per_m`` pixels per metre, ``width`` and ``height`` in pixels."""

    x0: float
    z0: float
    px_per_m: float
    width: int
    height: int

    def to_px(self, xz: np.ndarray) -> np.ndarray:
        """Planar points ``[..., 2]`` (x, z) metres -> pixel coordinates ``[..., 2]`` (col, row)
        as floats (pixel centres at +0.5)."""
        xz = np.asarray(xz, dtype=np.float64)
        return np.stack(
            [(xz[..., 0] - self.x0) * self.px_per_m, (xz[..., 1] - self.z0) * self.px_per_m],
            axis=-1,
        )


def map_frame(
    layout: HouseLayout | None,
    grid: NavGrid | None,
    mesh: SceneMesh | None,
    px_per_m: float = 40.0,
) -> MapFrame:
    """The frame covering the layout and the grid (or the mesh when there is neither), with a
    0.5 m margin. Raises ``ValueError`` when all three are ``None``."""
    boxes = []
    if layout is not None:
        boxes.append(layout.bounds_xz)
    if grid is not None:
        nz, nx = grid.shape
        gx, gz = grid.origin_xz
        boxes.append((gx, gz, gx + nx * grid.cell_m, gz + nz * grid.cell_m))
    if not boxes and mesh is not None:
        lo, hi = mesh.bounds
        boxes.append((lo[0], lo[2], hi[0], hi[2]))
    if not boxes:
        raise ValueError("topdown_map needs a layout, a grid or a mesh")
    b = np.array(boxes, dtype=np.float64)
    x0, z0 = b[:, 0].min() - _MARGIN_M, b[:, 1].min() - _MARGIN_M
    x1, z1 = b[:, 2].max() + _MARGIN_M, b[:, 3].max() + _MARGIN_M
    width = max(1, math.ceil((x1 - x0) * px_per_m))
    height = max(1, math.ceil((z1 - z0) * px_per_m))
    return MapFrame(float(x0), float(z0), float(px_per_m), width, height)


def _rect_px(frame: MapFrame, x0: float, z0: float, x1: float, z1: float) -> list[float]:
    """A world rectangle as PIL's ``[left, top, right, bottom]`` (inclusive corner pixels)."""
    (c0, r0), (c1, r1) = frame.to_px(np.array([[x0, z0], [x1, z1]]))
    return [float(c0), float(r0), float(c1) - 1.0, float(r1) - 1.0]


def _darker(color: tuple[int, int, int], factor: float = 0.6) -> tuple[int, int, int]:
    return tuple(int(c * factor) for c in color)  # type: ignore[return-value]


def _font(frame: MapFrame) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    return ImageFont.load_default(size=max(10, round(frame.px_per_m * 0.3)))


def _draw_rooms(draw: ImageDraw.ImageDraw, frame: MapFrame, layout: HouseLayout) -> None:
    for room in layout.rooms:
        draw.rectangle(
            _rect_px(frame, room.x0, room.z0, room.x1, room.z1), fill=room.room_type.color
        )


def _draw_furniture(draw: ImageDraw.ImageDraw, frame: MapFrame, layout: HouseLayout) -> None:
    """Footprints in class colour with a darker outline, low things (rugs) first."""
    for item in sorted(layout.furniture, key=lambda f: f.height_m):
        color = SEMANTIC_CLASSES[item.class_id].color
        draw.rectangle(_rect_px(frame, *item.footprint), fill=color, outline=_darker(color))


def _wall_mask(frame: MapFrame, layout: HouseLayout) -> Image.Image:
    """An 'L' image, 255 on walls (room borders, thickness ``wall_thickness_m``) minus doors."""
    mask = Image.new("L", (frame.width, frame.height), 0)
    draw = ImageDraw.Draw(mask)
    h = 0.5 * max(layout.wall_thickness_m, 1.0 / frame.px_per_m)
    for r in layout.rooms:
        for x0, z0, x1, z1 in (
            (r.x0 - h, r.z0 - h, r.x1 + h, r.z0 + h),
            (r.x0 - h, r.z1 - h, r.x1 + h, r.z1 + h),
            (r.x0 - h, r.z0 - h, r.x0 + h, r.z1 + h),
            (r.x1 - h, r.z0 - h, r.x1 + h, r.z1 + h),
        ):
            draw.rectangle(_rect_px(frame, x0, z0, x1, z1), fill=255)
    for door in layout.doors:
        draw.rectangle(
            _rect_px(frame, *_opening_rect(door.center_xz, door.along, door.width_m, h)), fill=0
        )
    return mask


def _opening_rect(
    center_xz: tuple[float, float], along: str, width_m: float, half_thickness_m: float
) -> tuple[float, float, float, float]:
    """``(x0, z0, x1, z1)`` of an opening of ``width_m`` in a wall running along ``along``,
    slightly deeper than the wall so no wall pixel is left across it."""
    cx, cz = center_xz
    w, t = 0.5 * width_m, half_thickness_m * 1.5
    if along == "x":
        return (cx - w, cz - t, cx + w, cz + t)
    return (cx - t, cz - w, cx + t, cz + w)


def _draw_walls(image: Image.Image, frame: MapFrame, layout: HouseLayout) -> None:
    image.paste(WALL_COLOR, (0, 0), _wall_mask(frame, layout))
    draw = ImageDraw.Draw(image)
    h = 0.25 * layout.wall_thickness_m
    for win in layout.windows:
        x0, z0, x1, z1 = _opening_rect(win.center_xz, win.along, win.width_m, h / 1.5)
        draw.rectangle(_rect_px(frame, x0, z0, x1, z1), fill=WINDOW_COLOR)


def _draw_labels(draw: ImageDraw.ImageDraw, frame: MapFrame, layout: HouseLayout) -> None:
    """Each room's name, centred just inside its north (-z) wall, with a light outline."""
    font = _font(frame)
    for room in layout.rooms:
        cx, _ = room.center_xz
        col, row = frame.to_px(np.array([cx, room.z0 + layout.wall_thickness_m]))
        draw.text((float(col), float(row) + 2), room.name, fill=(20, 20, 20), font=font,
                  anchor="mt", stroke_width=2, stroke_fill=(255, 255, 255))  # fmt: skip


def _blend_navigable(pixels: np.ndarray, frame: MapFrame, grid: NavGrid) -> None:
    """Tint ``pixels [H, W, 3]`` uint8 in place where the pixel centre is on a navigable cell."""
    cols = frame.x0 + (np.arange(frame.width) + 0.5) / frame.px_per_m
    rows = frame.z0 + (np.arange(frame.height) + 0.5) / frame.px_per_m
    xz = np.stack(np.meshgrid(cols, rows, indexing="xy"), axis=-1)
    on = grid.is_navigable_xz(xz)
    tint = np.asarray(NAV_COLOR, dtype=np.float32)
    blended = pixels[on].astype(np.float32) * (1.0 - NAV_ALPHA) + tint * NAV_ALPHA
    pixels[on] = np.round(blended).astype(np.uint8)


def _barycentric_lattice(k: int) -> np.ndarray:
    """``[P, 2]`` barycentric weights (u, v) of a regular lattice of ``k`` steps per edge
    covering a triangle, ``P = (k + 1)(k + 2) / 2``."""
    i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
    keep = i + j <= k
    return np.stack([i[keep], j[keep]], axis=1) / float(k)


def mesh_samples(
    mesh: SceneMesh, px_per_m: float, faces: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Points on mesh faces, spaced at most half a map pixel apart in the plane.

    Each face gets a regular barycentric lattice with ``k = 2 * longest planar edge in pixels``
    steps per edge (capped at 600), so it covers the face's whole top-down footprint: areas for
    horizontal faces, lines for vertical walls. ``faces``: the face indices to sample (default
    all). Returns ``points [S, 3]`` metres and ``face [S]`` indices; deterministic.
    """
    faces = np.arange(mesh.num_faces) if faces is None else np.asarray(faces, dtype=np.int64)
    tri = mesh.vertices[mesh.faces[faces]]
    e1 = tri[:, 1] - tri[:, 0]
    e2 = tri[:, 2] - tri[:, 0]
    edges = np.stack([e1, e2, tri[:, 2] - tri[:, 1]], axis=1)[:, :, [0, 2]]
    edge_px = np.linalg.norm(edges, axis=2).max(axis=1) * px_per_m
    steps = np.clip(np.ceil(2.0 * edge_px), 1, _MAX_LATTICE_STEPS).astype(np.int64)
    points, owner = [], []
    for k in np.unique(steps):
        sel = np.flatnonzero(steps == k)
        uv = _barycentric_lattice(int(k))
        p = (
            tri[sel, 0][:, None]
            + uv[None, :, :1] * e1[sel][:, None]
            + uv[None, :, 1:] * e2[sel][:, None]
        )
        points.append(p.reshape(-1, 3))
        owner.append(np.repeat(faces[sel], len(uv)))
    if not points:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    return np.concatenate(points), np.concatenate(owner)


def _draw_mesh_projection(
    pixels: np.ndarray, frame: MapFrame, mesh: SceneMesh, floor_y: float
) -> None:
    """Paint ``pixels [H, W, 3]`` in place with the highest mesh sample of each pixel between
    0.1 m and 2 m above ``floor_y``, in its semantic colour (face colour when unknown)."""
    y = mesh.vertices[mesh.faces][:, :, 1] - floor_y
    band = (y.max(axis=1) > _MESH_BAND_M[0]) & (y.min(axis=1) < _MESH_BAND_M[1])
    points, face = mesh_samples(mesh, frame.px_per_m, np.flatnonzero(band))
    height = points[:, 1] - floor_y
    keep = (height > _MESH_BAND_M[0]) & (height < _MESH_BAND_M[1])
    points, face, height = points[keep], face[keep], height[keep]
    px = np.floor(frame.to_px(points[:, [0, 2]])).astype(np.int64)
    inside = (
        (px[:, 0] >= 0) & (px[:, 0] < frame.width) & (px[:, 1] >= 0) & (px[:, 1] < frame.height)
    )
    px, face, height = px[inside], face[inside], height[inside]
    if face.size == 0:  # nothing in the band (a bare floor)
        return
    key = px[:, 1] * frame.width + px[:, 0]
    order = np.lexsort((height, key))  # by pixel, then by height
    key, face = key[order], face[order]
    last = np.r_[key[1:] != key[:-1], True]  # the highest sample of each pixel
    palette = np.array(semantic_palette(), dtype=np.uint8)
    sem = mesh.face_semantic[face[last]].astype(np.int64)
    known = (sem > 0) & (sem < len(palette))
    colors = np.where(
        known[:, None], palette[np.clip(sem, 0, len(palette) - 1)], mesh.face_color[face[last]]
    )
    pixels.reshape(-1, 3)[key[last]] = colors


def _draw_path(
    draw: ImageDraw.ImageDraw,
    frame: MapFrame,
    path_xz: np.ndarray,
    color: tuple[int, int, int],
    width: int,
) -> None:
    pts = frame.to_px(np.asarray(path_xz, dtype=np.float64).reshape(-1, 2))
    if len(pts) >= 2:
        draw.line([tuple(p) for p in pts.tolist()], fill=color, width=width, joint="curve")


def _draw_marker(
    draw: ImageDraw.ImageDraw,
    frame: MapFrame,
    xz: np.ndarray,
    color: tuple[int, int, int],
    radius: float,
) -> None:
    col, row = frame.to_px(np.asarray(xz, dtype=np.float64))
    draw.ellipse(
        [col - radius, row - radius, col + radius, row + radius], fill=color, outline=(0, 0, 0)
    )


@dataclass(frozen=True)
class KeyEntry:
    """One line of a map's key: ``name``, ``color`` and ``kind`` (``"path"``: a line,
    ``"marker"``: a dot)."""

    name: str
    color: tuple[int, int, int]
    kind: str


def map_key(
    path_xz: np.ndarray | None,
    extra_paths: dict[str, np.ndarray] | None,
    has_start: bool,
    has_goal: bool,
    points_key: str | None = None,
) -> list[KeyEntry]:
    """The key of a map with these overlays: the extra paths (in order), the reference path,
    the start and goal markers and, with ``points_key``, the yellow named points."""
    entries = [
        KeyEntry(name, EXTRA_PATH_COLORS[i % len(EXTRA_PATH_COLORS)], "path")
        for i, name in enumerate(extra_paths or {})
    ]
    if path_xz is not None and len(path_xz) > 0:
        entries.append(KeyEntry("reference path", PATH_COLOR, "path"))
    if has_start:
        entries.append(KeyEntry("start", START_COLOR, "marker"))
    if has_goal:
        entries.append(KeyEntry("goal", GOAL_COLOR, "marker"))
    if points_key:
        entries.append(KeyEntry(points_key, POINT_COLOR, "marker"))
    return entries


def scale_bar_m(frame: MapFrame) -> float:
    """The scale bar's length in metres: the longest of 0.5, 1, 2, 5, 10 and 20 m that takes at
    most a quarter of the map's width (0.5 m on very narrow maps)."""
    width_m = frame.width / frame.px_per_m
    fitting = [m for m in (0.5, 1.0, 2.0, 5.0, 10.0, 20.0) if m <= width_m / 4]
    return fitting[-1] if fitting else 0.5


def _draw_scale_bar(draw: ImageDraw.ImageDraw, frame: MapFrame, right: float, top: float,
                    font) -> None:  # fmt: skip
    """A solid bar of ``scale_bar_m`` (exactly that many map pixels) ending at ``right``, with
    end ticks and its length written above it."""
    length_m = scale_bar_m(frame)
    length_px = round(length_m * frame.px_per_m)
    left = right - length_px
    bar_top = top + int(getattr(font, "size", 10)) + 6
    draw.rectangle([left, bar_top, left + length_px - 1, bar_top + 3], fill=SCALE_COLOR)
    for x in (left, left + length_px - 1):
        draw.line([(x, bar_top - 3), (x, bar_top + 6)], fill=SCALE_COLOR, width=1)
    label = f"{length_m:g} m"
    draw.text((left + length_px / 2, bar_top - 4), label, fill=SCALE_COLOR, font=font,
              anchor="mb")  # fmt: skip


def _with_key(image: Image.Image, frame: MapFrame, entries: list[KeyEntry]) -> Image.Image:
    """The map with a white band below it: the ``entries`` in aligned columns, row by row, and a
    scale bar at the right (the map itself is untouched, so pixel rows of the map keep their
    world meaning)."""
    font = _font(frame)
    line = int(getattr(font, "size", 10)) + 8
    swatch = 2 * line
    bar_room = round(scale_bar_m(frame) * frame.px_per_m) + 16
    draw = ImageDraw.Draw(image)
    column = swatch + 6 + max((draw.textlength(e.name, font=font) for e in entries), default=0)
    column += 16
    per_row = max(1, int((image.width - bar_room - 6) // column))
    places = [(e, 6 + (i % per_row) * column, i // per_row) for i, e in enumerate(entries)]
    row = places[-1][2] if places else 0
    rows = max(row + 1, 2)
    out = Image.new("RGB", (image.width, image.height + line * rows + 8), (255, 255, 255))
    out.paste(image, (0, 0))
    draw = ImageDraw.Draw(out)
    for entry, x, row in places:
        middle = image.height + 4 + row * line + line // 2
        if entry.kind == "path":
            draw.line([(x, middle), (x + swatch, middle)], fill=entry.color, width=4)
        else:
            r = line / 2 - 3
            centre = x + swatch / 2
            draw.ellipse([centre - r, middle - r, centre + r, middle + r], fill=entry.color,
                         outline=(0, 0, 0))  # fmt: skip
        draw.text((x + swatch + 6, middle), entry.name, fill=(0, 0, 0), font=font, anchor="lm")
    _draw_scale_bar(draw, frame, image.width - 8, image.height + 4, font)
    return out


def _draw_overlays(
    image: Image.Image,
    frame: MapFrame,
    path_xz: np.ndarray | None,
    extra_paths: dict[str, np.ndarray] | None,
    marks: dict[str, np.ndarray | None],
    points: dict[str, tuple[float, float]] | None,
) -> None:
    """Draw the main path, then the extra paths from the last to the first (so the first is on
    top), the start and goal markers of ``marks`` (``"start"``, ``"goal"``: ``[2]`` or None),
    and the named points."""
    draw = ImageDraw.Draw(image)
    width = max(2, round(frame.px_per_m / 13))
    radius = max(4.0, frame.px_per_m / 6)
    if path_xz is not None and len(path_xz) > 0:
        _draw_path(draw, frame, np.asarray(path_xz, dtype=np.float64), PATH_COLOR, width)
    named = list((extra_paths or {}).items())
    for i in reversed(range(len(named))):
        color = EXTRA_PATH_COLORS[i % len(EXTRA_PATH_COLORS)]
        _draw_path(draw, frame, named[i][1], color, width)
    for name, color in (("start", START_COLOR), ("goal", GOAL_COLOR)):
        if marks.get(name) is not None:
            _draw_marker(draw, frame, np.asarray(marks[name]), color, radius)
    font = _font(frame)
    for name, xz in (points or {}).items():
        _draw_marker(draw, frame, np.asarray(xz), POINT_COLOR, radius * 0.6)
        col, row = frame.to_px(np.asarray(xz, dtype=np.float64))
        draw.text((col + radius + 2, row), name, fill=(0, 0, 0), font=font, anchor="lm",
                  stroke_width=2, stroke_fill=(255, 255, 255))  # fmt: skip


def _ends(path_xz: np.ndarray | None) -> tuple[np.ndarray | None, np.ndarray | None]:
    if path_xz is None or len(path_xz) == 0:
        return None, None
    path = np.asarray(path_xz, dtype=np.float64).reshape(-1, 2)
    return path[0], path[-1]


def topdown_map(
    layout: HouseLayout | None,
    grid: NavGrid | None,
    mesh: SceneMesh | None,
    *,
    path_xz: np.ndarray | None = None,
    extra_paths: dict[str, np.ndarray] | None = None,
    points: dict[str, tuple[float, float]] | None = None,
    points_key: str | None = None,
    start_xz: np.ndarray | None = None,
    goal_xz: np.ndarray | None = None,
    px_per_m: float = 40.0,
) -> np.ndarray:
    """A top-down picture ``[H, W, 3]`` uint8 of a scene (orientation: see the module docstring).

    The map covers ``map_frame(layout, grid, mesh, px_per_m)``; with a path (``path_xz`` or
    ``extra_paths``) a key band is added below it (so ``H`` is then larger than the frame's
    height) naming every path and marker (``map_key``) beside a scale bar of ``scale_bar_m``.

    layout: the floor plan, or ``None`` for scenes made elsewhere (then ``mesh`` is projected).
    grid: the navigable area, drawn as a translucent overlay, or ``None``.
    mesh: used only when ``layout`` is ``None``; heights are measured from ``grid.floor_y``
        (0 without a grid).
    path_xz: ``[N, 2]`` planar (x, z) metres: the reference path, keyed "reference path",
        drawn under the extra paths.
    extra_paths: name -> ``[N, 2]`` planar paths in other colours, named in the key; the first
        is drawn on top.
    points: name -> (x, z): yellow markers with their names; ``points_key`` names them in the
        key.
    start_xz, goal_xz: ``[2]`` planar metres of the green start and the red goal marker
        (default: the ends of ``path_xz``).
    px_per_m: map scale.
    """
    frame = map_frame(layout, grid, mesh, px_per_m)
    image = Image.new("RGB", (frame.width, frame.height), BACKGROUND)
    if layout is not None:
        draw = ImageDraw.Draw(image)
        _draw_rooms(draw, frame, layout)
        _draw_furniture(draw, frame, layout)
    pixels = np.array(image)
    if layout is None and mesh is not None:
        _draw_mesh_projection(pixels, frame, mesh, grid.floor_y if grid is not None else 0.0)
    if grid is not None:
        _blend_navigable(pixels, frame, grid)
    image = Image.fromarray(pixels)
    if layout is not None:
        _draw_walls(image, frame, layout)
        _draw_labels(ImageDraw.Draw(image), frame, layout)
    first, last = _ends(path_xz)
    marks = {
        "start": first if start_xz is None else np.asarray(start_xz, dtype=np.float64),
        "goal": last if goal_xz is None else np.asarray(goal_xz, dtype=np.float64),
    }
    _draw_overlays(image, frame, path_xz, extra_paths, marks, points)
    if (path_xz is not None and len(path_xz) > 0) or extra_paths:
        key = map_key(path_xz, extra_paths, marks["start"] is not None,
                      marks["goal"] is not None, points_key)  # fmt: skip
        image = _with_key(image, frame, key)
    return np.array(image)


def save_png(image: np.ndarray, path: str | Path) -> Path:
    """Write an ``[H, W, 3]`` uint8 image as PNG (creating folders); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.asarray(image, dtype=np.uint8)).save(path)
    return path
