"""Procedural surface textures evaluated at ray hit points.

``texture_colors`` turns a face's base colour and ``semantics.Material`` into the colour seen at
each hit point. Patterns are laid out by triplanar projection: a point is mapped to the two
world axes of the plane perpendicular to its normal's dominant axis (floors and ceilings use
(x, z), walls facing x use (z, y), walls facing z use (x, y)). Noise is a cheap integer hash of
lattice coordinates, so every pattern is deterministic, continuous in world space (it does not
swim as the camera moves) and fully vectorised.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .semantics import Material

# For a dominant normal axis (0 = x, 1 = y, 2 = z): the world axes used as the (a, b) texture
# coordinates. ``a`` runs horizontally on walls, ``b`` vertically; on floors a = x, b = z.
_PLANE_AXES = np.array([[2, 1], [0, 2], [0, 1]], dtype=np.intp)

_TILE_M = 0.30
_GROUT_M = 0.01
_PLANK_M = 0.16
_STRIPE_M = 0.05


def _hash01(i: np.ndarray, j: np.ndarray, seed: int) -> np.ndarray:
    """Hash integer lattice coordinates to float32 in [0, 1).

    i, j: integer arrays of the same shape (any signed or unsigned width). seed: pattern id.
    """
    with np.errstate(over="ignore"):
        h = i.astype(np.uint32) * np.uint32(0x8DA6B343)
        h ^= j.astype(np.uint32) * np.uint32(0xD8163841)
        h ^= np.uint32((seed * 0x9E3779B1) & 0xFFFFFFFF)
        h ^= h >> np.uint32(15)
        h *= np.uint32(0x2C1B3C6D)
        h ^= h >> np.uint32(12)
        h *= np.uint32(0x297A2D39)
        h ^= h >> np.uint32(15)
    return (h >> np.uint32(8)).astype(np.float32) * np.float32(1.0 / (1 << 24))


def _lattice_table() -> np.ndarray:
    """Read-only ``[256 * 256]`` float32 table of ``_hash01`` over one lattice period."""
    ij = np.arange(_PERIOD * _PERIOD, dtype=np.uint32)
    table = _hash01(ij >> np.uint32(8), ij & np.uint32(_PERIOD - 1), seed=1)
    table.setflags(write=False)
    return table


_PERIOD = 256
_LATTICE = _lattice_table()


def _lattice(i: np.ndarray, j: np.ndarray, seed: int) -> np.ndarray:
    """Noise in [0, 1) at int32 lattice points ``i``, ``j`` (same shape), period 256 cells.

    A table lookup: the same values as a hash, several times cheaper per point. ``seed``
    shifts the lattice so different patterns do not line up.
    """
    key = ((i + seed * 97) & (_PERIOD - 1)) << 8
    key |= (j + seed * 59) & (_PERIOD - 1)
    return np.take(_LATTICE, key)


def _value_noise(a: np.ndarray, b: np.ndarray, seed: int) -> np.ndarray:
    """Smooth 2D value noise in [0, 1) at float32 lattice coordinates ``a``, ``b`` (same shape).

    The lattice has unit spacing: scale the coordinates to choose the feature size.
    """
    fa = np.floor(a)
    fb = np.floor(b)
    ta = a - fa
    tb = b - fb
    ta = ta * ta * (3.0 - 2.0 * ta)
    tb = tb * tb * (3.0 - 2.0 * tb)
    ia = fa.astype(np.int32)
    ib = fb.astype(np.int32)
    v00 = _lattice(ia, ib, seed)
    v10 = _lattice(ia + 1, ib, seed)
    v01 = _lattice(ia, ib + 1, seed)
    v11 = _lattice(ia + 1, ib + 1, seed)
    top = v00 + (v10 - v00) * ta
    bottom = v01 + (v11 - v01) * ta
    return top + (bottom - top) * tb


def _cell_noise(a: np.ndarray, b: np.ndarray, seed: int) -> np.ndarray:
    """Blocky noise in [0, 1): one value per unit cell of the float32 coordinates ``a``, ``b``."""
    return _lattice(np.floor(a).astype(np.int32), np.floor(b).astype(np.int32), seed)


def plane_axes(normals: np.ndarray) -> np.ndarray:
    """Triplanar axes ``[N, 2]`` intp: the world axes (0 x, 1 y, 2 z) used as texture
    coordinates (a, b) for each normal ``[N, 3]`` (any length or sign), by its dominant axis."""
    return _PLANE_AXES[np.argmax(np.abs(normals), axis=1)]


def planar_coordinates(points: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Triplanar texture coordinates.

    points: ``[N, 3]`` world metres. normals: ``[N, 3]`` (any length, any sign).
    Returns ``(a, b)``, each ``[N]`` float32 metres, the two world coordinates spanning the plane
    perpendicular to each normal's dominant axis (see the module docstring).
    """
    pair = plane_axes(normals)
    flat = np.ascontiguousarray(points, dtype=np.float32).reshape(-1)
    base = np.arange(0, 3 * len(pair), 3, dtype=np.intp)
    return np.take(flat, base + pair[:, 0]), np.take(flat, base + pair[:, 1])


def _frac(x: np.ndarray) -> np.ndarray:
    return x - np.floor(x)


def _paint(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Brightness ``[N]`` of faint low-frequency mottling (features about 0.6 m)."""
    return 0.95 + 0.08 * _value_noise(a * 1.7, b * 1.7, seed=11)


def _wood(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Brightness ``[N]`` of wood: planks ~16 cm wide across ``b`` with wobbly grain along ``a``."""
    sb = b * np.float32(1.0 / _PLANK_M)
    plank = np.floor(sb)
    tint = _lattice(plank.astype(np.int32), np.zeros_like(plank, dtype=np.int32), seed=23)
    wobble = _value_noise(a * 1.3, b * 6.0, seed=29)
    # A triangle wave across the grain, bent by the wobble: fine lines about 1.1 cm apart.
    grain = np.abs(_frac(b * 90.0 + wobble * 4.0) - 0.5) * 2.0
    shade = 0.80 + 0.10 * grain + 0.18 * tint
    # Plank ends: a joint every 1.2 m along ``a``, staggered per plank.
    joint = _frac(a * np.float32(1.0 / 1.2) + tint * 7.0) < 0.008
    seam = ((sb - plank) < 0.06) | joint
    return np.where(seam, np.float32(0.62), shade)


def _tile(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Brightness ``[N]`` of ~30 cm square tiles with ~1 cm darker grout and a per-tile tint."""
    sa = a * np.float32(1.0 / _TILE_M)
    sb = b * np.float32(1.0 / _TILE_M)
    ia = np.floor(sa)
    ib = np.floor(sb)
    grout_frac = np.float32(_GROUT_M / _TILE_M)
    grout = ((sa - ia) < grout_frac) | ((sb - ib) < grout_frac)
    tint = _lattice(ia.astype(np.int32), ib.astype(np.int32), seed=37)
    return np.where(grout, np.float32(0.55), 0.94 + 0.10 * tint)


def _carpet(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Brightness ``[N]`` of carpet: fine 1 cm noise over a faint 15 cm mottle."""
    fine = _cell_noise(a * 100.0, b * 100.0, seed=41)
    coarse = _value_noise(a * 6.0, b * 6.0, seed=43)
    return 0.84 + 0.14 * fine + 0.08 * coarse


def _stripes(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Brightness ``[N]`` of broad 5 cm stripes running along ``a``."""
    band = np.floor(b * np.float32(1.0 / _STRIPE_M)).astype(np.int32) & 1
    return np.where(band == 1, np.float32(0.74), np.float32(1.0))


def _metal(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Brightness ``[N]`` of brushed metal: thin streaks along ``a`` (2.5 mm rows, 30 cm long)
    over a broad sheen."""
    streak = _cell_noise(a * 3.3, b * 400.0, seed=53)
    sheen = _value_noise(a * 0.8, b * 0.8, seed=61)
    return 0.86 + 0.10 * streak + 0.08 * sheen


_PATTERNS: dict[int, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
    int(Material.PAINT): _paint,
    int(Material.WOOD): _wood,
    int(Material.TILE): _tile,
    int(Material.CARPET): _carpet,
    int(Material.STRIPES): _stripes,
    int(Material.METAL): _metal,
}


def texture_brightness(material: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-point brightness factor ``[N]`` float32 (about 0.5 .. 1.1) of each point's material.

    material: ``[N]`` uint8 ``semantics.Material`` ids (unknown ids render PLAIN).
    a, b: ``[N]`` float32 triplanar coordinates in metres (``planar_coordinates``).
    """
    a = np.asarray(a, dtype=np.float32)
    b = np.asarray(b, dtype=np.float32)
    counts = np.bincount(material, minlength=256)
    present = np.flatnonzero(counts)
    if present.size == 1:
        pattern = _PATTERNS.get(int(present[0]))
        if pattern is None:
            return np.ones(material.shape, dtype=np.float32)
        return pattern(a, b).astype(np.float32, copy=False)
    factor = np.ones(material.shape, dtype=np.float32)
    for m in present:
        pattern = _PATTERNS.get(int(m))
        if pattern is None:
            continue
        idx = np.flatnonzero(material == m)
        factor[idx] = pattern(np.take(a, idx), np.take(b, idx))
    return factor


def texture_colors(
    base_color: np.ndarray, material: np.ndarray, points: np.ndarray, normals: np.ndarray
) -> np.ndarray:
    """Colours ``[N, 3]`` float32 in 0..1 of surface points.

    base_color: ``[N, 3]`` uint8 base RGB of each point's face.
    material: ``[N]`` uint8 ``semantics.Material`` id of each point's face.
    points: ``[N, 3]`` world positions in metres.
    normals: ``[N, 3]`` face normals (any sign; only the dominant axis matters).
    """
    a, b = planar_coordinates(points, normals)
    factor = texture_brightness(np.asarray(material, dtype=np.uint8), a, b)
    rgb = base_color.astype(np.float32) * np.float32(1.0 / 255.0)
    rgb *= factor[:, None]
    return np.clip(rgb, 0.0, 1.0, out=rgb)
