"""Furniture of a procedural house: per room type, a recipe (``_RECIPES``) of proposers that
draw single pieces against walls or in corners and groups (bed with nightstands and a lamp, sofa
with coffee table and rug, dining table with chairs around, desk with chair, a run of kitchen
units, a tv on a low cabinet).

Each proposal is checked by the placement rules of ``house_placement.py``; a piece or group that
fails is re-sampled, up to ``furniture_tries`` times (four times as many for pieces every room of
its type has), then dropped. A room missing one of its type's key landmarks (``_KEY_CLASSES``) is
refilled from scratch, up to ``refurnish_tries`` times.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .house_config import (
    BATHROOM,
    BEDROOM,
    CLOSET,
    DINING,
    ENTRYWAY,
    HALLWAY,
    KITCHEN,
    LAUNDRY,
    LIVING,
    OFFICE,
    HouseConfig,
)
from .house_parts import _SPECS, LBox, _Frame, _lift, _Palette, _sample_dims, _Spec
from .house_placement import _add_group, _room_state, _RoomState
from .layout import Door, Furniture, Room, Window
from .semantics import class_id


def _realise(state: _RoomState, spec: _Spec, frame: _Frame, boxes: list[LBox]) -> Furniture:
    """A piece of class ``spec.cls`` from local boxes in ``frame``."""
    parts = tuple(frame.box(b) for b in boxes)
    footprint = (
        min(p.lo[0] for p in parts),
        min(p.lo[2] for p in parts),
        max(p.hi[0] for p in parts),
        max(p.hi[2] for p in parts),
    )
    return Furniture(
        class_id(spec.cls), state.room.index, footprint, max(p.hi[1] for p in parts), parts
    )


def _piece(
    state: _RoomState, pal: _Palette, name: str, frame: _Frame, dims, lift: float = 0.0
) -> Furniture:
    spec = _SPECS[name]
    return _realise(state, spec, frame, _lift(spec.build(pal, *dims), lift))


def _pick_wall(rng: np.random.Generator, state: _RoomState, min_length: float) -> _Frame | None:
    walls = [w for w in state.walls if w.length >= min_length]
    if not walls:
        return None
    lengths = np.array([w.length for w in walls])
    return walls[int(rng.choice(len(walls), p=lengths / lengths.sum()))]


def _wall_spot(
    rng: np.random.Generator, state: _RoomState, name: str, corner: bool = False
) -> tuple[tuple[float, float, float], _Frame, float] | None:
    """``(dims, wall, u)``: sizes of a ``name`` piece (w, d, h metres), a random wall it fits
    along, and where along it its back goes (``u`` metres: a random cm, or a wall end when
    ``corner``); None if no wall is long enough."""
    dims = _sample_dims(rng, _SPECS[name])
    wall = _pick_wall(rng, state, dims[0])
    if wall is None:
        return None
    if corner:
        u = 0.0 if rng.random() < 0.5 else wall.length - dims[0]
    else:
        u = round(float(rng.uniform(0.0, wall.length - dims[0])), 2)
    return dims, wall, u


def _turned(frame: _Frame, du: float, dv: float, quarter: int) -> _Frame:
    """The frame moved to local (du, dv) and turned by ``quarter`` x 90 degrees."""
    o = frame.shifted(du, dv)
    u, v = (frame.ux, frame.uz), (frame.vx, frame.vz)
    axes = [(u, v), ((-v[0], -v[1]), u), ((-u[0], -u[1]), (-v[0], -v[1])), (v, (-u[0], -u[1]))][
        quarter % 4
    ]
    return _Frame(o.ox, o.oz, axes[0][0], axes[0][1], axes[1][0], axes[1][1])


Proposal = tuple[list[Furniture], list[Furniture]] | None
Proposer = Callable[[np.random.Generator, _Palette, _RoomState], Proposal]


def _against_wall(name: str, corner: bool = False) -> Proposer:
    """A piece with its back to a random wall (at a wall end when ``corner``)."""

    def propose(rng: np.random.Generator, pal: _Palette, state: _RoomState) -> Proposal:
        spot = _wall_spot(rng, state, name, corner)
        if spot is None:
            return None
        dims, wall, u = spot
        return [_piece(state, pal, name, wall.shifted(u, 0.01), dims)], []

    return propose


def _free_spot(
    rng: np.random.Generator, state: _RoomState, w: float, d: float, reach_m: float = 0.0
) -> _Frame | None:
    """The frame of a ``w`` x ``d`` metre footprint at a random spot of the room, turned a
    random quarter or not, with ``reach_m`` kept free around it; None if the room is too small."""
    x0, z0, x1, z1 = state.inner
    quarter = int(rng.integers(2))
    if quarter == 0:
        half_x, half_z = 0.5 * w + reach_m, 0.5 * d + reach_m
    else:
        half_x, half_z = 0.5 * d + reach_m, 0.5 * w + reach_m
    if x1 - x0 < 2 * half_x or z1 - z0 < 2 * half_z:
        return None
    cx, cz = rng.uniform(x0 + half_x, x1 - half_x), rng.uniform(z0 + half_z, z1 - half_z)
    return _turned(_Frame(cx, cz, 1.0, 0.0, 0.0, 1.0), 0.0, 0.0, quarter).shifted(
        -0.5 * w, -0.5 * d
    )


def _on_floor(name: str) -> Proposer:
    """A free-standing piece at a random spot and orientation (rugs, mats)."""

    def propose(rng: np.random.Generator, pal: _Palette, state: _RoomState) -> Proposal:
        w, d, h = _sample_dims(rng, _SPECS[name])
        frame = _free_spot(rng, state, w, d)
        if frame is None:
            return None
        return [_piece(state, pal, name, frame, (w, d, h))], []

    return propose


def _picture(rng: np.random.Generator, pal: _Palette, state: _RoomState) -> Proposal:
    dims = _sample_dims(rng, _SPECS["picture"])
    wall = _pick_wall(rng, state, dims[0] + 0.2)
    if wall is None:
        return None
    u = float(rng.uniform(0.1, wall.length - dims[0] - 0.1))
    lift = float(rng.uniform(1.35, 1.65)) - 0.5 * dims[2]
    return [_piece(state, pal, "picture", wall.shifted(u, 0.0), dims, lift)], []


def _bed_group(rng: np.random.Generator, pal: _Palette, state: _RoomState) -> Proposal:
    """Bed with its headboard to a wall; nightstands, a table lamp and a picture optional."""
    x0, z0, x1, z1 = state.inner
    roomy = min(x1 - x0, z1 - z0) >= 3.2 and rng.random() < 0.8
    name = "double bed" if roomy else "single bed"
    spot = _wall_spot(rng, state, name)
    if spot is None:
        return None
    dims, wall, u = spot
    w, h = dims[0], dims[2]
    bed = _piece(state, pal, name, wall.shifted(u, 0.01), dims)
    optional = []
    lamp_side = int(rng.integers(2))
    for side, nu in enumerate((u - 0.5, u + w + 0.05)):
        ns = _sample_dims(rng, _SPECS["nightstand"])
        optional.append(_piece(state, pal, "nightstand", wall.shifted(nu, 0.01), ns))
        if side == lamp_side and rng.random() < 0.7:
            lamp = _sample_dims(rng, _SPECS["table lamp"])
            frame = wall.shifted(nu + 0.5 * (ns[0] - lamp[0]), 0.01 + 0.5 * (ns[1] - lamp[1]))
            optional.append(_piece(state, pal, "table lamp", frame, lamp, lift=ns[2]))
    if rng.random() < 0.5:
        pic = _sample_dims(rng, _SPECS["picture"])
        optional.append(
            _piece(
                state, pal, "picture", wall.shifted(u + 0.5 * (w - pic[0]), 0.0), pic, lift=h + 0.25
            )
        )
    return [bed], optional


def _sofa_group(rng: np.random.Generator, pal: _Palette, state: _RoomState) -> Proposal:
    """Sofa to a wall; a coffee table in front and a rug under it optional."""
    spot = _wall_spot(rng, state, "sofa")
    if spot is None:
        return None
    sofa, wall, u = spot
    table = _sample_dims(rng, _SPECS["coffee table"])
    tu, tv = u + 0.5 * (sofa[0] - table[0]), 0.01 + sofa[1] + 0.4
    rug_w, rug_d = min(sofa[0] + 0.6, 3.0), table[1] + 1.1
    optional = [
        _piece(state, pal, "coffee table", wall.shifted(tu, tv), table),
        _piece(
            state,
            pal,
            "rug",
            wall.shifted(u + 0.5 * (sofa[0] - rug_w), tv + 0.5 * table[1] - 0.5 * rug_d),
            (rug_w, rug_d, 0.01),
        ),
    ]
    return [_piece(state, pal, "sofa", wall.shifted(u, 0.01), sofa)], optional


def _tv_group(rng: np.random.Generator, pal: _Palette, state: _RoomState) -> Proposal:
    """A tv standing on a low cabinet against a wall."""
    spot = _wall_spot(rng, state, "tv stand")
    if spot is None:
        return None
    stand, wall, u = spot
    tv = _sample_dims(rng, _SPECS["tv"])
    tv = (min(tv[0], stand[0] - 0.1), tv[1], tv[2])
    screen = wall.shifted(u + 0.5 * (stand[0] - tv[0]), 0.1)
    return [
        _piece(state, pal, "tv stand", wall.shifted(u, 0.01), stand),
        _piece(state, pal, "tv", screen, tv, lift=stand[2]),
    ], []


def _chairs_around(
    state: _RoomState, pal: _Palette, table: _Frame, tw: float, td: float, ends: bool, rng
) -> list[Furniture]:
    """Chairs facing a table that occupies ``[0, tw] x [0, td]`` of frame ``table``."""
    chair = _sample_dims(rng, _SPECS["chair"])
    cw, cd = chair[0], chair[1]
    out = []
    n = max(1, int(tw // 0.6))
    for k in range(n):
        uc = (k + 0.5) * tw / n
        out.append(_piece(state, pal, "chair", _turned(table, uc - 0.5 * cw, -0.05 - cd, 0), chair))
        out.append(
            _piece(state, pal, "chair", _turned(table, uc + 0.5 * cw, td + 0.05 + cd, 2), chair)
        )
    if ends:
        vc = 0.5 * td
        out.append(_piece(state, pal, "chair", _turned(table, -0.05 - cd, vc + 0.5 * cw, 1), chair))
        out.append(
            _piece(state, pal, "chair", _turned(table, tw + 0.05 + cd, vc - 0.5 * cw, 3), chair)
        )
    return out


def _dining_group(name: str) -> Proposer:
    """A table at a random spot with chairs around it (chairs optional)."""

    def propose(rng: np.random.Generator, pal: _Palette, state: _RoomState) -> Proposal:
        w, d, h = _sample_dims(rng, _SPECS[name])
        table = _free_spot(rng, state, w, d, reach_m=0.6)
        if table is None:
            return None
        chairs = _chairs_around(state, pal, table, w, d, bool(rng.random() < 0.5) and w >= 1.4, rng)
        return [_piece(state, pal, name, table, (w, d, h))], chairs

    return propose


def _desk_group(rng: np.random.Generator, pal: _Palette, state: _RoomState) -> Proposal:
    """A desk against a wall with a chair in front of it (the chair optional)."""
    spot = _wall_spot(rng, state, "desk")
    if spot is None:
        return None
    desk, wall, u = spot
    chair = _sample_dims(rng, _SPECS["chair"])
    frame = _turned(wall, u + 0.5 * (desk[0] + chair[0]), 0.01 + desk[1] + 0.1 + chair[1], 2)
    return [_piece(state, pal, "desk", wall.shifted(u, 0.01), desk)], [
        _piece(state, pal, "chair", frame, chair)
    ]


_KITCHEN_RUN = ("fridge", "counter", "sink", "counter", "stove", "kitchen cabinet")


def _kitchen_run(rng: np.random.Generator, pal: _Palette, state: _RoomState) -> Proposal:
    """A row of kitchen units side by side along one wall (at least three of them)."""
    names = list(_KITCHEN_RUN if rng.random() < 0.5 else reversed(_KITCHEN_RUN))
    dims = [_sample_dims(rng, _SPECS[n]) for n in names]
    wall = _pick_wall(rng, state, 2.0)
    if wall is None:
        return None
    widths = np.cumsum([dm[0] for dm in dims])
    keep = int(np.searchsorted(widths, wall.length, side="right"))
    if keep < 3:
        return None
    u = round(float(rng.uniform(0.0, wall.length - widths[keep - 1])), 2)
    items = []
    for name, dm in zip(names[:keep], dims[:keep], strict=True):
        items.append(_piece(state, pal, name, wall.shifted(u, 0.01), dm))
        u += dm[0]
    return items, []


@dataclass(frozen=True)
class _Entry:
    """One line of a room recipe: how to propose it, its chance, how many, the classes it brings
    (for the docs) and a class whose presence in the room skips it (``unless``)."""

    propose: Proposer
    probability: float
    count: tuple[int, int]
    classes: tuple[str, ...]
    unless: str = ""


def _e(
    propose: Proposer, p: float, classes: str, count: tuple[int, int] = (1, 1), unless: str = ""
) -> _Entry:
    return _Entry(propose, p, count, tuple(classes.split(",")), unless)


_PLANT, _LAMP = _against_wall("plant", corner=True), _against_wall("lamp", corner=True)
_RECIPES: dict[int, tuple[_Entry, ...]] = {
    LIVING: (
        _e(_sofa_group, 1.0, "sofa,coffee table,rug"),
        _e(_tv_group, 0.9, "tv,cabinet"),
        _e(_against_wall("armchair"), 0.7, "armchair", (1, 2)),
        _e(_against_wall("shelf"), 0.6, "shelf"),
        _e(_PLANT, 0.7, "plant", (1, 2)),
        _e(_LAMP, 0.6, "lamp"),
        _e(_picture, 0.9, "picture", (1, 2)),
    ),
    KITCHEN: (
        _e(_kitchen_run, 1.0, "fridge,counter,sink,stove,cabinet"),
        _e(_against_wall("fridge"), 1.0, "fridge", unless="fridge"),
        _e(_against_wall("stove"), 1.0, "stove", unless="stove"),
        _e(_against_wall("sink"), 1.0, "sink", unless="sink"),
        _e(_against_wall("counter"), 0.5, "counter"),
        _e(_dining_group("small table"), 0.3, "dining table,chair"),
        _e(_PLANT, 0.3, "plant"),
        _e(_picture, 0.4, "picture"),
    ),
    DINING: (
        _e(_dining_group("dining table"), 1.0, "dining table,chair"),
        _e(_against_wall("cabinet"), 0.6, "cabinet"),
        _e(_PLANT, 0.6, "plant", (1, 2)),
        _e(_LAMP, 0.4, "lamp"),
        _e(_picture, 0.9, "picture", (1, 2)),
        _e(_against_wall("shelf"), 0.2, "shelf"),
    ),
    BEDROOM: (
        _e(_bed_group, 1.0, "bed,nightstand,lamp,picture"),
        _e(_against_wall("wardrobe"), 0.8, "wardrobe"),
        _e(_against_wall("dresser"), 0.5, "dresser"),
        _e(_desk_group, 0.25, "desk,chair"),
        _e(_against_wall("armchair"), 0.2, "armchair"),
        _e(_PLANT, 0.3, "plant"),
        _e(_on_floor("rug"), 0.3, "rug"),
        _e(_picture, 0.4, "picture"),
    ),
    BATHROOM: (
        _e(_against_wall("toilet"), 1.0, "toilet"),
        _e(_against_wall("vanity"), 1.0, "sink"),
        _e(_against_wall("bathtub", corner=True), 0.5, "bathtub"),
        _e(_against_wall("shower", corner=True), 1.0, "shower", unless="bathtub"),
        _e(_against_wall("hall cabinet"), 0.3, "cabinet"),
        _e(_PLANT, 0.2, "plant"),
    ),
    HALLWAY: (
        _e(_picture, 1.0, "picture", (1, 3)),
        _e(_against_wall("hall cabinet"), 0.4, "cabinet"),
        _e(_PLANT, 0.5, "plant"),
        _e(_LAMP, 0.3, "lamp"),
        _e(_against_wall("hall shelf"), 0.3, "shelf"),
        _e(_against_wall("bench"), 0.3, "bench"),
        _e(_on_floor("runner"), 0.4, "rug"),
    ),
    OFFICE: (
        _e(_desk_group, 1.0, "desk,chair"),
        _e(_against_wall("shelf"), 0.9, "shelf", (1, 2)),
        _e(_against_wall("cabinet"), 0.4, "cabinet"),
        _e(_against_wall("armchair"), 0.3, "armchair"),
        _e(_PLANT, 0.5, "plant"),
        _e(_LAMP, 0.5, "lamp"),
        _e(_picture, 0.6, "picture"),
    ),
    LAUNDRY: (
        _e(_against_wall("washer"), 1.0, "washer", (1, 2)),
        _e(_against_wall("sink"), 0.6, "sink"),
        _e(_against_wall("kitchen cabinet"), 0.6, "cabinet"),
        _e(_against_wall("hall shelf"), 0.5, "shelf"),
    ),
    ENTRYWAY: (
        _e(_against_wall("bench"), 0.8, "bench"),
        _e(_against_wall("hall cabinet"), 0.7, "cabinet"),
        _e(_on_floor("doormat"), 0.6, "rug"),
        _e(_PLANT, 0.6, "plant"),
        _e(_picture, 0.7, "picture"),
        _e(_LAMP, 0.3, "lamp"),
        _e(_against_wall("hall shelf"), 0.2, "shelf"),
    ),
    CLOSET: (
        _e(_against_wall("shelf"), 1.0, "shelf", (1, 3)),
        _e(_against_wall("wardrobe"), 0.5, "wardrobe"),
        _e(_against_wall("dresser"), 0.4, "dresser"),
    ),
}


def _furnish_room(
    rng: np.random.Generator, pal: _Palette, state: _RoomState, config: HouseConfig
) -> None:
    """Fill one room from its type's recipe (see the module docstring for the rules)."""
    for entry in _RECIPES[state.room.type_id]:
        p = (
            entry.probability
            if entry.probability >= 1.0
            else min(1.0, entry.probability * config.furniture_density)
        )
        if rng.random() >= p or (entry.unless and any(f.name == entry.unless for f in state.items)):
            continue
        tries = config.furniture_tries * (4 if entry.probability >= 1.0 else 1)
        for _ in range(int(rng.integers(entry.count[0], entry.count[1] + 1))):
            for _ in range(tries):
                proposal = entry.propose(rng, pal, state)
                if proposal is not None and _add_group(state, *proposal, config):
                    break


_KEY_CLASSES: dict[int, frozenset[str]] = {
    LIVING: frozenset({"sofa"}),
    KITCHEN: frozenset({"fridge", "stove", "sink"}),
    DINING: frozenset({"dining table"}),
    BEDROOM: frozenset({"bed"}),
    BATHROOM: frozenset({"toilet", "sink"}),
    OFFICE: frozenset({"desk"}),
    LAUNDRY: frozenset({"washer"}),
}
"""The landmarks every room of a type must show (instructions rely on them)."""


def _furnished_room(
    rng: np.random.Generator,
    pal: _Palette,
    make_state: Callable[[], _RoomState],
    config: HouseConfig,
) -> list[Furniture]:
    """A room's furniture; refilled from scratch (up to ``refurnish_tries`` times) while one of
    its type's key landmarks is missing, keeping the fill with the most of them."""
    best: tuple[int, list[Furniture]] | None = None
    for _ in range(config.refurnish_tries):
        state = make_state()
        _furnish_room(rng, pal, state, config)
        keys = _KEY_CLASSES.get(state.room.type_id, frozenset())
        found = len(keys & {f.name for f in state.items})
        if best is None or found > best[0]:
            best = (found, state.items)
        if found == len(keys):
            break
    assert best is not None
    return best[1]


def _furnish(
    rng: np.random.Generator,
    rooms: tuple[Room, ...],
    doors: tuple[Door, ...],
    windows: tuple[Window, ...],
    config: HouseConfig,
) -> tuple[Furniture, ...]:
    pal = _Palette(rng, config.color_jitter)
    out: list[Furniture] = []
    for room in rooms:
        room_doors = [d for d in doors if room.index in d.rooms]
        room_windows = [w for w in windows if w.room == room.index]
        out.extend(
            _furnished_room(
                rng,
                pal,
                lambda r=room, d=room_doors, w=room_windows: _room_state(
                    r, d, w, config.wall_thickness_m, config
                ),
                config,
            )
        )
    return tuple(out)
