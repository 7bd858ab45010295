"""Procedural houses: determinism, programme, doors, furniture rules and size."""

from __future__ import annotations

import itertools
from collections import deque

import numpy as np
import pytest
from scipy import ndimage

from dreamwalker.world.house import (
    HouseConfig,
    build_house,
    house_statistics,
    room_type_table_markdown,
    semantic_class_table_markdown,
)
from dreamwalker.world.layout import HouseLayout
from dreamwalker.world.semantics import ROOM_TYPE_BY_NAME, ROOM_TYPES, SEMANTIC_CLASSES, Material

SEEDS = range(30)
CONFIG = HouseConfig()


@pytest.fixture(scope="module")
def houses() -> list[HouseLayout]:
    return [build_house(seed) for seed in SEEDS]


def _overlap(a, b, eps=1e-6) -> bool:
    return min(a[2], b[2]) - max(a[0], b[0]) > eps and min(a[3], b[3]) - max(a[1], b[1]) > eps


def _is_rug(f) -> bool:
    return f.height_m < 0.05


def test_same_seed_same_house_and_different_seeds_differ():
    assert build_house(7) == build_house(7)
    assert build_house(7) != build_house(8)
    assert build_house(7).rooms != build_house(8).rooms


def test_room_counts_and_types_within_bounds(houses):
    counts = [len(h.rooms) for h in houses]
    assert min(counts) >= CONFIG.min_rooms and max(counts) <= CONFIG.max_rooms
    assert len(set(counts)) >= 5  # the count varies
    for h in houses:
        names = [r.name for r in h.rooms]
        assert names.count("living room") == 1 and names.count("kitchen") == 1
        assert 1 <= names.count("bedroom") and 1 <= names.count("bathroom") <= names.count(
            "bedroom"
        )
        assert names.count("closet") <= names.count("bedroom")
        if len(names) >= 5:
            assert "hallway" in names


def test_room_sizes_follow_the_type_table(houses):
    hall = ROOM_TYPE_BY_NAME["hallway"].id
    for h in houses:
        for r in h.rooms:
            short, long_ = sorted(r.size_xz)
            if r.type_id == hall:
                assert CONFIG.hallway_width_range_m[0] - 1e-9 <= short
                assert long_ <= CONFIG.hallway_length_range_m[1] + 1e-9
            else:
                rt = ROOM_TYPES[r.type_id]
                assert rt.min_side_m - 1e-9 <= short and long_ <= rt.max_side_m + 1e-9
            assert r.floor == r.room_type.floor


def test_rooms_do_not_overlap(houses):
    for h in houses:
        rects = [(r.x0, r.z0, r.x1, r.z1) for r in h.rooms]
        assert not any(_overlap(a, b) for a, b in itertools.combinations(rects, 2))


def _door_graph(h: HouseLayout) -> dict[int, set[int]]:
    graph: dict[int, set[int]] = {r.index: set() for r in h.rooms}
    for d in h.doors:
        a, b = d.rooms
        graph[a].add(b)
        graph[b].add(a)
    return graph


def test_every_room_is_reachable_through_doors(houses):
    for h in houses:
        graph = _door_graph(h)
        seen, todo = {0}, deque([0])
        while todo:
            for nxt in graph[todo.popleft()] - seen:
                seen.add(nxt)
                todo.append(nxt)
        assert seen == set(graph), f"house {h.seed}: unreachable rooms {set(graph) - seen}"


def test_decision_points_and_loops(houses):
    with_branch = [max(len(v) for v in _door_graph(h).values()) >= 2 for h in houses]
    assert all(with_branch)
    with_three = [max(len(v) for v in _door_graph(h).values()) >= 3 for h in houses]
    assert np.mean(with_three) >= 0.7
    loops = [len(h.doors) - len(h.rooms) + 1 for h in houses]
    assert np.mean([n > 0 for n in loops]) >= 0.3


def test_doors_sit_on_shared_walls_with_margins(houses):
    lo, hi = CONFIG.door_width_range_m
    for h in houses:
        for d in h.doors:
            a, b = (h.rooms[i] for i in d.rooms)
            assert lo - 1e-9 <= d.width_m <= hi + 1e-9 and d.height_m == CONFIG.door_height_m
            cx, cz = d.center_xz
            if d.along == "x":
                assert {a.z0, a.z1} & {b.z0, b.z1} and (a.z0 == cz or a.z1 == cz)
                shared = (max(a.x0, b.x0), min(a.x1, b.x1))
                u = cx
            else:
                assert a.x0 == cx or a.x1 == cx
                shared = (max(a.z0, b.z0), min(a.z1, b.z1))
                u = cz
            margin = CONFIG.door_margin_m - 1e-6
            assert (
                shared[0] + margin <= u - d.width_m / 2 and u + d.width_m / 2 <= shared[1] - margin
            )


def test_closets_open_only_to_bedrooms_or_hallways(houses):
    closet = ROOM_TYPE_BY_NAME["closet"].id
    allowed = {ROOM_TYPE_BY_NAME["bedroom"].id, ROOM_TYPE_BY_NAME["hallway"].id}
    for h in houses:
        for d in h.doors:
            types = [h.rooms[i].type_id for i in d.rooms]
            if closet in types:
                other = types[1] if types[0] == closet else types[0]
                assert other in allowed


def test_windows_are_on_exterior_walls(houses):
    for h in houses:
        for w in h.windows:
            room = h.rooms[w.room]
            cx, cz = w.center_xz
            for o in h.rooms:
                if o.index == room.index:
                    continue
                if w.along == "x":
                    touches = (
                        cz in (o.z0, o.z1)
                        and o.x0 < cx + w.width_m / 2
                        and cx - w.width_m / 2 < o.x1
                    )
                else:
                    touches = (
                        cx in (o.x0, o.x1)
                        and o.z0 < cz + w.width_m / 2
                        and cz - w.width_m / 2 < o.z1
                    )
                assert not touches, (
                    f"house {h.seed}: window of room {room.index} faces room {o.index}"
                )


def test_furniture_inside_rooms_and_never_overlapping(houses):
    t2 = CONFIG.wall_thickness_m / 2
    for h in houses:
        for f in h.furniture:
            r = h.rooms[f.room]
            x0, z0, x1, z1 = f.footprint
            assert r.x0 + t2 - 1e-6 <= x0 and x1 <= r.x1 - t2 + 1e-6
            assert r.z0 + t2 - 1e-6 <= z0 and z1 <= r.z1 - t2 + 1e-6
        for f, g in itertools.combinations(h.furniture, 2):
            if _is_rug(f) or _is_rug(g):
                assert not (_is_rug(f) and _is_rug(g) and _overlap(f.footprint, g.footprint))
                continue
            for p, q in itertools.product(f.parts, g.parts):
                inter = [min(p.hi[k], q.hi[k]) - max(p.lo[k], q.lo[k]) for k in range(3)]
                assert min(inter) <= 1e-6, f"house {h.seed}: {f.name} overlaps {g.name}"


def test_no_furniture_in_door_clear_zones(houses):
    for h in houses:
        for d in h.doors:
            half = d.width_m / 2 + CONFIG.door_clear_extra_m
            cx, cz = d.center_xz
            depth = CONFIG.door_clear_depth_m
            zone = (
                (cx - half, cz - depth, cx + half, cz + depth)
                if d.along == "x"
                else (cx - depth, cz - half, cx + depth, cz + half)
            )
            for f in h.furniture:
                assert _is_rug(f) or not _overlap(f.footprint, zone), (
                    f"house {h.seed}: {f.name} in front of door {d.rooms}"
                )


def _free_floor_joins_doors(h: HouseLayout, room_index: int, cell=0.05, clearance=0.15) -> bool:
    """An independent check: distance transform of the free floor, doors as openings in the
    wall band."""
    r = h.rooms[room_index]
    nx, nz = round((r.x1 - r.x0) / cell), round((r.z1 - r.z0) / cell)
    blocked = np.zeros((nz, nx), bool)
    blocked[0], blocked[-1], blocked[:, 0], blocked[:, -1] = True, True, True, True
    door_cells = []
    for d in (d for d in h.doors if room_index in d.rooms):
        cx, cz = d.center_xz
        half = round(d.width_m / 2 / cell)
        if d.along == "x":
            j = round((cx - r.x0) / cell)
            i = 0 if abs(cz - r.z0) < 1e-6 else nz - 1
            blocked[i, j - half : j + half] = False
            door_cells.append((i, j))
        else:
            i = round((cz - r.z0) / cell)
            j = 0 if abs(cx - r.x0) < 1e-6 else nx - 1
            blocked[i - half : i + half, j] = False
            door_cells.append((i, j))
    for f in h.furniture_in(room_index):
        if f.height_m < 0.05 or min(p.lo[1] for p in f.parts) >= 1.5:
            continue
        x0, z0, x1, z1 = f.footprint
        j0, j1 = int(np.floor((x0 - r.x0) / cell + 1e-6)), int(np.ceil((x1 - r.x0) / cell - 1e-6))
        i0, i1 = int(np.floor((z0 - r.z0) / cell + 1e-6)), int(np.ceil((z1 - r.z0) / cell - 1e-6))
        blocked[i0:i1, j0:j1] = True
    walkable = ndimage.distance_transform_edt(~blocked) * cell > clearance + 1e-6
    labels, _ = ndimage.label(walkable)
    found = set()
    for i, j in door_cells:
        window = labels[max(0, i - 4) : i + 5, max(0, j - 4) : j + 5]
        found.add(frozenset(np.unique(window[window > 0]).tolist()))
    common = frozenset.intersection(*found) if found else frozenset()
    return bool(common)


def test_free_floor_connects_the_doors_of_every_room(houses):
    for h in houses:
        for r in h.rooms:
            assert _free_floor_joins_doors(h, r.index), f"house {h.seed} room {r.index} ({r.name})"


def test_free_floor_check_detects_a_blocked_room(houses):
    """The independent check must fail on a room whose doorways are walled off by a long box."""
    h = next(h for h in houses if any(len(v) >= 2 for v in _door_graph(h).values()))
    graph = _door_graph(h)
    room = h.rooms[next(i for i, v in graph.items() if len(v) >= 2)]
    from dreamwalker.world.layout import Box, Furniture

    lo, hi = (room.x0, 0.0, room.z0), (room.x1, 1.0, room.z1)
    wall_to_wall = Furniture(
        13,
        room.index,
        (room.x0, room.z0, room.x1, room.z1),
        1.0,
        (Box(lo, hi, (0, 0, 0), Material.PLAIN),),
    )
    blocked = HouseLayout(
        h.seed, h.rooms, h.doors, h.windows, (wall_to_wall,), h.wall_height_m, h.wall_thickness_m
    )
    assert not _free_floor_joins_doors(blocked, room.index)


def test_rugs_are_thin_and_furniture_is_varied(houses):
    classes = set()
    for h in houses:
        for f in h.furniture:
            classes.add(f.class_id)
            if f.name == "rug":
                assert f.height_m < 0.05
            else:
                assert f.height_m >= 0.05
    assert len(classes) >= 20
    assert all(SEMANTIC_CLASSES[c].landmark for c in classes)


def test_landmarks_follow_room_types(houses):
    expect = {
        "kitchen": {"fridge", "stove"},
        "bedroom": {"bed"},
        "bathroom": {"toilet"},
        "living room": {"sofa"},
    }
    for h in houses:
        for r in h.rooms:
            names = {f.name for f in h.furniture_in(r.index)}
            assert expect.get(r.name, set()) <= names, f"house {h.seed} {r.name} has {names}"


def test_materials_and_colours_vary(houses):
    materials = {p.material for h in houses for f in h.furniture for p in f.parts}
    assert {Material.WOOD, Material.STRIPES, Material.METAL, Material.PLAIN} <= materials
    for h in houses:
        assert len({r.wall_color for r in h.rooms}) >= len(h.rooms) - 1
    sofas = {f.parts[0].color for h in houses for f in h.furniture if f.name == "sofa"}
    assert len(sofas) >= 10


def test_house_size_and_room_distances(houses):
    distances = []
    for h in houses:
        centres = np.array([r.center_xz for r in h.rooms])
        distances += [np.linalg.norm(a - b) for a, b in itertools.combinations(centres, 2)]
        if len(h.rooms) >= 8:
            x0, z0, x1, z1 = h.bounds_xz
            assert 9.0 <= max(x1 - x0, z1 - z0) <= 22.0
    assert 5.0 <= float(np.median(distances)) <= 20.0


def test_statistics_and_doc_tables(houses):
    h = houses[0]
    stats = house_statistics(h)
    assert stats["rooms"] == len(h.rooms) and stats["doors"] == len(h.doors)
    assert sum(stats["furniture_per_class"].values()) == len(h.furniture)
    assert stats["rooms_with_2plus_doors"] >= 1
    assert stats["floor_area_m2"] == pytest.approx(
        sum(r.size_xz[0] * r.size_xz[1] for r in h.rooms), abs=0.01
    )
    rooms_md, classes_md = room_type_table_markdown(), semantic_class_table_markdown()
    assert all(rt.name in rooms_md for rt in ROOM_TYPES)
    assert len(classes_md.splitlines()) == len(SEMANTIC_CLASSES) + 2


def test_config_is_validated():
    with pytest.raises(ValueError):
        HouseConfig(min_rooms=3)
    with pytest.raises(ValueError):
        HouseConfig(min_rooms=8, max_rooms=6)
    with pytest.raises(ValueError):
        HouseConfig(rug_height_m=0.08)
    small = build_house(3, HouseConfig(min_rooms=4, max_rooms=4))
    assert len(small.rooms) == 4
