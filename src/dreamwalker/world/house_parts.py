"""Furniture pieces as local boxes: the planar ``_Frame`` that places them, the seeded colour
``_Palette``, one part builder per kind of piece and the ``_SPECS`` table (semantic class, size
ranges and builder of every named piece).

Colours: walls take a paint from a palette per room (``house.py``), furniture a base colour per
part kind (``_BASE_COLORS``); both get a seeded jitter (``_jitter``). Each part carries a
``Material`` (WOOD, STRIPES for fabric, METAL for appliances, PLAIN otherwise) so that RGB carries
more than the semantic label.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .layout import Box
from .semantics import Material


def _jitter(
    rng: np.random.Generator, color: tuple[int, int, int], sigma: float
) -> tuple[int, int, int]:
    """A colour with seeded Gaussian per-channel noise of ``sigma`` (RGB units), clipped."""
    c = np.clip(np.asarray(color, float) + rng.normal(0.0, sigma, 3), 0, 255)
    return (int(c[0]), int(c[1]), int(c[2]))


LBox = tuple[float, float, float, float, float, float, tuple[int, int, int], Material]
"""A part in an item's local frame: ``(u0, u1, v0, v1, y0, y1, color, material)``; u runs along
the item's width, v from its back (v = 0, against a wall) to its front; metres."""


@dataclass(frozen=True)
class _Frame:
    """A planar frame: world (x, z) = origin + u * (ux, uz) + v * (vx, vz)."""

    ox: float
    oz: float
    ux: float
    uz: float
    vx: float
    vz: float
    length: float = 0.0

    def shifted(self, du: float, dv: float, flip: bool = False) -> _Frame:
        """The frame moved to local (du, dv); ``flip`` turns it by 180 degrees."""
        s = -1.0 if flip else 1.0
        ox = self.ox + du * self.ux + dv * self.vx
        oz = self.oz + du * self.uz + dv * self.vz
        return _Frame(ox, oz, s * self.ux, s * self.uz, s * self.vx, s * self.vz)

    def box(self, b: LBox) -> Box:
        u0, u1, v0, v1, y0, y1, color, material = b
        xs = [self.ox + u * self.ux + v * self.vx for u in (u0, u1) for v in (v0, v1)]
        zs = [self.oz + u * self.uz + v * self.vz for u in (u0, u1) for v in (v0, v1)]
        return Box((min(xs), y0, min(zs)), (max(xs), y1, max(zs)), color, material)


_BASE_COLORS: dict[str, tuple[tuple[int, int, int], ...]] = {
    "wood": ((150, 105, 65), (181, 136, 90), (120, 80, 50), (200, 165, 120)),
    "paint": ((240, 240, 236), (60, 62, 66), (140, 160, 170), (190, 60, 50)),
    "fabric": ((120, 130, 150), (170, 80, 70), (90, 110, 90), (200, 190, 170), (70, 70, 80)),
    "bedding": ((235, 235, 240), (180, 200, 225), (220, 190, 190), (200, 210, 180)),
    "white": ((240, 240, 238), (228, 230, 232)),
    "metal": ((205, 208, 212), (170, 172, 176), (235, 235, 235)),
    "dark": ((35, 36, 40), (55, 55, 60)),
    "stone": ((210, 205, 195), (70, 70, 72), (180, 170, 160)),
    "green": ((60, 130, 50), (40, 100, 45), (90, 150, 60)),
    "pot": ((180, 95, 60), (230, 230, 225), (70, 70, 70)),
    "shade": ((245, 235, 210), (230, 230, 230), (200, 180, 150)),
    "art": ((200, 60, 60), (60, 90, 180), (230, 190, 60), (70, 160, 120), (150, 80, 170)),
    "rug": ((150, 50, 50), (60, 80, 130), (200, 170, 120), (110, 110, 110)),
    "glass": ((200, 225, 235),),
}


class _Palette:
    """Seeded colour choice: a base colour of a kind, jittered."""

    def __init__(self, rng: np.random.Generator, sigma: float):
        self.rng = rng
        self.sigma = sigma

    def __call__(self, kind: str) -> tuple[int, int, int]:
        options = _BASE_COLORS[kind]
        return _jitter(self.rng, options[int(self.rng.integers(len(options)))], self.sigma)


W, S, M, P = Material.WOOD, Material.STRIPES, Material.METAL, Material.PLAIN


def _legs(w: float, d: float, h: float, t: float, c, m) -> list[LBox]:
    return [(u, u + t, v, v + t, 0.0, h, c, m) for u in (0.0, w - t) for v in (0.0, d - t)]


def _table(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    c = pal("wood")
    return [(0.0, w, 0.0, d, h - 0.04, h, c, W)] + _legs(w, d, h - 0.04, 0.06, c, W)


def _chair(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    c = pal("wood")
    seat = 0.45
    return [(0.0, w, 0.0, d, seat - 0.04, seat, c, W), (0.0, w, 0.0, 0.05, seat, h, c, W)] + _legs(
        w, d, seat - 0.04, 0.04, c, W
    )


def _sofa(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    c = pal("fabric")
    arm = 0.18
    return [
        (0.0, w, 0.0, d, 0.0, 0.45, c, S),
        (0.0, w, 0.0, 0.22, 0.45, h, c, S),
        (0.0, arm, 0.22, d, 0.45, 0.62, c, S),
        (w - arm, w, 0.22, d, 0.45, 0.62, c, S),
    ]


def _bed(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    frame, linen = pal("wood"), pal("bedding")
    return [
        (0.0, w, 0.0, d, 0.0, 0.3, frame, W),
        (0.0, w, 0.0, 0.08, 0.3, h, frame, W),
        (0.03, w - 0.03, 0.08, d - 0.03, 0.3, 0.52, linen, S),
        (0.1, w - 0.1, 0.12, 0.5, 0.52, 0.62, pal("white"), P),
    ]


def _cabinet(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [
        (0.0, w, 0.0, d, 0.0, h - 0.03, pal("wood"), W),
        (0.0, w, 0.0, d, h - 0.03, h, pal("wood"), W),
    ]


def _painted_cabinet(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [(0.0, w, 0.0, d, 0.0, 0.08, pal("dark"), P), (0.0, w, 0.0, d, 0.08, h, pal("paint"), P)]


def _counter(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [
        (0.0, w, 0.0, d - 0.03, 0.0, h - 0.04, pal("paint"), P),
        (0.0, w, 0.0, d, h - 0.04, h, pal("stone"), P),
    ]


def _sink(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [
        (0.0, w, 0.0, d - 0.03, 0.0, h - 0.12, pal("paint"), P),
        (0.0, w, 0.0, d, h - 0.12, h, pal("white"), P),
        (0.5 * w - 0.03, 0.5 * w + 0.03, 0.02, 0.16, h, h + 0.22, pal("metal"), M),
    ]


def _appliance(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    body = pal("metal")
    return [
        (0.0, w, 0.0, d - 0.02, 0.0, h, body, M),
        (w - 0.1, w - 0.06, d - 0.02, d, 0.35 * h, 0.9 * h, pal("dark"), M),
    ]


def _stove(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [
        (0.0, w, 0.0, d, 0.0, h - 0.02, pal("metal"), M),
        (0.03, w - 0.03, 0.05, d - 0.05, h - 0.02, h, pal("dark"), M),
    ]


def _washer(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [
        (0.0, w, 0.0, d - 0.02, 0.0, h, pal("white"), M),
        (0.15 * w, 0.85 * w, d - 0.02, d, 0.2 * h, 0.75 * h, pal("dark"), M),
    ]


def _shelf(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    c = pal("wood")
    t = 0.03
    boards = [(t, w - t, t, d, y, y + t, c, W) for y in np.linspace(0.05, h - t, 5)]
    return [
        (0.0, t, 0.0, d, 0.0, h, c, W),
        (w - t, w, 0.0, d, 0.0, h, c, W),
        (t, w - t, 0.0, t, 0.0, h, c, W),
    ] + boards


def _toilet(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    c = pal("white")
    return [(0.0, w, 0.0, 0.2, 0.0, h, c, P), (0.05, w - 0.05, 0.2, d, 0.0, 0.42, c, P)]


def _bathtub(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    c = pal("white")
    return [(0.0, w, 0.0, d, 0.0, h - 0.05, c, P), (0.0, w, 0.0, d, h - 0.05, h, c, P)]


def _shower(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [
        (0.0, w, 0.0, d, 0.0, 0.08, pal("white"), P),
        (w - 0.02, w, 0.0, d, 0.08, h, pal("glass"), P),
        (0.5 * w - 0.03, 0.5 * w + 0.03, 0.0, 0.3, h - 0.15, h - 0.1, pal("metal"), M),
    ]


def _plant(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    pot = 0.4 * min(w, d)
    cu, cv = 0.5 * w, 0.5 * d
    return [
        (cu - 0.5 * pot, cu + 0.5 * pot, cv - 0.5 * pot, cv + 0.5 * pot, 0.0, 0.35, pal("pot"), P),
        (0.0, w, 0.0, d, 0.35, h, pal("green"), P),
    ]


def _lamp(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    cu, cv = 0.5 * w, 0.5 * d
    pole = 0.02 if h > 1.0 else 0.015
    shade = 0.3 if h > 1.0 else 0.12
    return [
        (cu - 0.35 * w, cu + 0.35 * w, cv - 0.35 * d, cv + 0.35 * d, 0.0, 0.03, pal("metal"), M),
        (cu - pole, cu + pole, cv - pole, cv + pole, 0.03, h - shade, pal("metal"), M),
        (0.0, w, 0.0, d, h - shade, h, pal("shade"), P),
    ]


def _picture(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [
        (0.0, w, 0.0, 0.6 * d, 0.0, h, pal("dark"), W),
        (0.03, w - 0.03, 0.6 * d, d, 0.03, h - 0.03, pal("art"), P),
    ]


def _tv(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [
        (0.0, w, 0.0, d, 0.1, h + 0.1, pal("dark"), M),
        (0.4 * w, 0.6 * w, 0.0, d, 0.0, 0.1, pal("dark"), M),
    ]


def _rug(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [(0.0, w, 0.0, d, 0.0, h, pal("rug"), S)]


def _bench(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    c = pal("wood")
    return [
        (0.0, w, 0.0, d, h - 0.05, h, c, W),
        (0.05, 0.1, 0.0, d, 0.0, h - 0.05, c, W),
        (w - 0.1, w - 0.05, 0.0, d, 0.0, h - 0.05, c, W),
    ]


def _wardrobe(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    c = pal("wood")
    return [
        (0.0, w, 0.0, d, 0.0, 0.06, pal("dark"), P),
        (0.0, w, 0.0, d - 0.02, 0.06, h, c, W),
        (0.5 * w - 0.06, 0.5 * w - 0.03, d - 0.02, d, 0.9, 1.2, pal("metal"), M),
    ]


@dataclass(frozen=True)
class _Spec:
    """A kind of piece: semantic class name, width/depth/height ranges (m) and part builder."""

    cls: str
    w: tuple[float, float]
    d: tuple[float, float]
    h: tuple[float, float]
    build: Callable[[_Palette, float, float, float], list[LBox]]


_SPECS: dict[str, _Spec] = {
    "double bed": _Spec("bed", (1.4, 1.8), (2.0, 2.1), (0.9, 1.1), _bed),
    "single bed": _Spec("bed", (0.9, 1.1), (1.95, 2.05), (0.8, 1.0), _bed),
    "sofa": _Spec("sofa", (1.8, 2.4), (0.85, 0.95), (0.8, 0.9), _sofa),
    "armchair": _Spec("armchair", (0.75, 0.9), (0.75, 0.9), (0.8, 0.95), _sofa),
    "chair": _Spec("chair", (0.42, 0.48), (0.42, 0.48), (0.85, 0.95), _chair),
    "dining table": _Spec("dining table", (1.2, 2.0), (0.8, 1.0), (0.74, 0.78), _table),
    "small table": _Spec("dining table", (0.8, 1.1), (0.7, 0.8), (0.74, 0.76), _table),
    "coffee table": _Spec("coffee table", (0.9, 1.3), (0.5, 0.7), (0.4, 0.48), _table),
    "desk": _Spec("desk", (1.1, 1.6), (0.6, 0.75), (0.72, 0.76), _table),
    "cabinet": _Spec("cabinet", (0.8, 1.4), (0.4, 0.55), (0.75, 0.95), _cabinet),
    "hall cabinet": _Spec("cabinet", (0.8, 1.2), (0.3, 0.35), (0.8, 1.0), _painted_cabinet),
    "kitchen cabinet": _Spec("cabinet", (0.6, 1.0), (0.6, 0.6), (0.9, 0.9), _painted_cabinet),
    "tv stand": _Spec("cabinet", (1.2, 1.8), (0.4, 0.5), (0.45, 0.55), _cabinet),
    "counter": _Spec("counter", (0.6, 1.2), (0.6, 0.6), (0.9, 0.9), _counter),
    "sink": _Spec("sink", (0.6, 0.8), (0.6, 0.6), (0.9, 0.9), _sink),
    "vanity": _Spec("sink", (0.6, 0.9), (0.45, 0.55), (0.85, 0.9), _sink),
    "toilet": _Spec("toilet", (0.38, 0.42), (0.65, 0.72), (0.75, 0.8), _toilet),
    "bathtub": _Spec("bathtub", (1.5, 1.7), (0.7, 0.8), (0.55, 0.6), _bathtub),
    "shower": _Spec("shower", (0.8, 1.0), (0.8, 1.0), (2.0, 2.1), _shower),
    "tv": _Spec("tv", (0.9, 1.2), (0.06, 0.06), (0.5, 0.7), _tv),
    "shelf": _Spec("shelf", (0.8, 1.2), (0.3, 0.38), (1.6, 2.0), _shelf),
    "hall shelf": _Spec("shelf", (0.6, 1.0), (0.25, 0.3), (1.2, 1.8), _shelf),
    "plant": _Spec("plant", (0.4, 0.6), (0.4, 0.6), (0.8, 1.5), _plant),
    "lamp": _Spec("lamp", (0.35, 0.45), (0.35, 0.45), (1.4, 1.7), _lamp),
    "table lamp": _Spec("lamp", (0.22, 0.28), (0.22, 0.28), (0.4, 0.5), _lamp),
    "fridge": _Spec("fridge", (0.6, 0.8), (0.65, 0.72), (1.7, 1.9), _appliance),
    "stove": _Spec("stove", (0.6, 0.6), (0.6, 0.6), (0.9, 0.9), _stove),
    "washer": _Spec("washer", (0.6, 0.6), (0.6, 0.62), (0.85, 0.9), _washer),
    "picture": _Spec("picture", (0.4, 1.0), (0.035, 0.035), (0.3, 0.7), _picture),
    "rug": _Spec("rug", (1.6, 2.6), (1.2, 1.8), (0.01, 0.01), _rug),
    "runner": _Spec("rug", (0.7, 0.9), (1.8, 3.0), (0.01, 0.01), _rug),
    "doormat": _Spec("rug", (0.9, 1.2), (0.6, 0.8), (0.01, 0.01), _rug),
    "nightstand": _Spec("nightstand", (0.4, 0.5), (0.35, 0.42), (0.45, 0.55), _cabinet),
    "wardrobe": _Spec("wardrobe", (1.0, 1.8), (0.58, 0.62), (1.9, 2.1), _wardrobe),
    "dresser": _Spec("dresser", (0.9, 1.3), (0.45, 0.5), (0.75, 0.9), _cabinet),
    "bench": _Spec("bench", (0.9, 1.4), (0.35, 0.42), (0.42, 0.48), _bench),
}


def _sample_dims(rng: np.random.Generator, spec: _Spec) -> tuple[float, float, float]:
    """Width, depth, height (m) of a piece, each on a 1 cm grid."""
    return tuple(round(float(rng.uniform(*r)), 2) for r in (spec.w, spec.d, spec.h))  # type: ignore[return-value]


def _lift(boxes: list[LBox], dy: float) -> list[LBox]:
    return [(u0, u1, v0, v1, y0 + dy, y1 + dy, c, m) for u0, u1, v0, v1, y0, y1, c, m in boxes]
