"""Documentation of the house generator: the room-type and semantic-class markdown tables and
per-house statistics."""

from __future__ import annotations

from .house_config import HALLWAY, HouseConfig
from .house_furniture import _RECIPES
from .layout import HouseLayout
from .semantics import ROOM_TYPES, SEMANTIC_CLASSES


def house_statistics(layout: HouseLayout) -> dict:
    """Counts for the docs: rooms, room types, doors, windows, rooms with >= 2 doors, furniture
    per class, floor area (m^2, sum of rooms) and bounding box (m)."""
    doors_per_room = [sum(r.index in d.rooms for d in layout.doors) for r in layout.rooms]
    per_class: dict[str, int] = {}
    for f in layout.furniture:
        per_class[f.name] = per_class.get(f.name, 0) + 1
    types: dict[str, int] = {}
    for r in layout.rooms:
        types[r.name] = types.get(r.name, 0) + 1
    x0, z0, x1, z1 = layout.bounds_xz
    return {
        "rooms": len(layout.rooms),
        "room_types": types,
        "doors": len(layout.doors),
        "windows": len(layout.windows),
        "rooms_with_2plus_doors": sum(n >= 2 for n in doors_per_room),
        "furniture": len(layout.furniture),
        "furniture_per_class": dict(sorted(per_class.items())),
        "floor_area_m2": round(sum((r.x1 - r.x0) * (r.z1 - r.z0) for r in layout.rooms), 2),
        "bounds_m": (round(x1 - x0, 2), round(z1 - z0, 2)),
    }


def _recipe_classes(type_id: int) -> list[str]:
    seen: list[str] = []
    for entry in _RECIPES[type_id]:
        seen.extend(c for c in entry.classes if c not in seen)
    return seen


def room_type_table_markdown(config: HouseConfig = HouseConfig()) -> str:
    """A markdown table of room types: id, name, floor, side range and furniture classes."""
    rows = ["| id | room type | floor | sides (m) | furniture |", "|---|---|---|---|---|"]
    for rt in ROOM_TYPES:
        if rt.id == HALLWAY:
            lo, hi = config.hallway_width_range_m
            sides = f"{lo:g}–{hi:g} wide, {config.hallway_length_range_m[0]:g}–{config.hallway_length_range_m[1]:g} long"
        else:
            sides = f"{rt.min_side_m:g}–{rt.max_side_m:g}"
        furniture = ", ".join(_recipe_classes(rt.id))
        rows.append(f"| {rt.id} | {rt.name} | {rt.floor.name.lower()} | {sides} | {furniture} |")
    return "\n".join(rows)


def semantic_class_table_markdown() -> str:
    """A markdown table of semantic classes: id, name, landmark flag, map colour and rooms."""
    rows = ["| id | class | landmark | map colour | rooms |", "|---|---|---|---|---|"]
    for c in SEMANTIC_CLASSES:
        rooms = [rt.name for rt in ROOM_TYPES if c.name in _recipe_classes(rt.id)]
        where = ", ".join(rooms) if rooms else ("every room" if 1 <= c.id <= 3 else "—")
        if c.id in (4, 5):
            where = "door openings" if c.id == 4 else "exterior walls"
        colour = "#{:02x}{:02x}{:02x}".format(*c.color)
        rows.append(
            f"| {c.id} | {c.name} | {'yes' if c.landmark else 'no'} | `{colour}` | {where} |"
        )
    return "\n".join(rows)
