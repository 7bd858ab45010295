"""A structured, language-free description of a walk through a house, for instruction generation.

``describe_path`` reads a dense walk (planar points about 0.25 m apart) against a ``HouseLayout``
and returns a ``PathDescription``: an ordered sequence of events (the start with its initial turn,
turns, landmarks passed, doors crossed between rooms, and the stop) that
``data/instructions.py`` turns into English. Everything it names is on the path or at the goal,
and nothing in it is a coordinate, so the words made from it are grounded and leak no geometry.

``describe_path_without_layout`` does the same for scenes with no layout (a .glb made elsewhere):
turns and straight walks with their lengths only.

Its thresholds are ``PathDescriptionConfig`` (``data/path_description_config.py``, importable
from here too).

Directions follow the shared frame (``geometry.py``): heading increases turning LEFT, so a
positive heading change is a left turn and a point at a positive relative bearing is on the left.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

from ..geometry import relative_heading
from ..world.layout import Door, Furniture, HouseLayout, Room
from ..world.semantics import SEMANTIC_CLASSES
from .path_description_config import PathDescriptionConfig as PathDescriptionConfig
from .path_details import (
    door_at_room_end,
    goal_across_room,
    goal_at_room_end,
    goal_between,
    goal_in_middle,
    landmark_detail,
    room_detail,
)
from .path_events import (
    AHEAD,
    AROUND,  # noqa: F401 (re-exported: part of this module's interface)
    BEHIND,
    BY,
    FOOT_OF,
    IN_FRONT_OF,
    LEFT,
    NEXT_TO,
    ON,
    ON_TOP,
    RIGHT,
    STRAIGHT,
    WALL_FACING_CLASSES,
    DoorEvent,
    Event,
    LandmarkEvent,
    PathDescription,
    StartEvent,
    StopEvent,
    TurnEvent,
    WalkEvent,
)
from .path_geometry import (
    Corner,
    arc_lengths,
    classify_bearing,
    classify_turn,
    clean_path,
    initial_turn,
    local_heading,
    path_corners,
    point_box_distance,
)


@dataclass(frozen=True)
class _Visit:
    """One stay in a room: the room and the index range ``[first, last]`` of its path points."""

    room: Room
    first: int
    last: int


# --------------------------------------------------------------------------------------------
# Rooms
# --------------------------------------------------------------------------------------------


def _room_labels(layout: HouseLayout, path: np.ndarray, margin_m: float) -> list[Room | None]:
    """The room of each path point, ``None`` for points in walls or door openings."""
    labels: list[Room | None] = []
    for x, z in path:
        room = next((r for r in layout.rooms if r.contains(float(x), float(z), margin_m)), None)
        labels.append(room)
    return labels


def _runs(labels: list[Room | None]) -> list[_Visit]:
    """Maximal runs of consecutive points in the same room (``None`` points skipped)."""
    visits: list[_Visit] = []
    for i, room in enumerate(labels):
        if room is None:
            continue
        if visits and visits[-1].room.index == room.index and _gap_is_wall(labels, visits[-1], i):
            visits[-1] = _Visit(room, visits[-1].first, i)
        else:
            visits.append(_Visit(room, i, i))
    return visits


def _gap_is_wall(labels: list[Room | None], visit: _Visit, i: int) -> bool:
    """Whether only wall points (``None``) lie between the end of ``visit`` and point ``i``."""
    return all(label is None for label in labels[visit.last + 1 : i])


def _visits(
    labels: list[Room | None], arc: np.ndarray, config: PathDescriptionConfig
) -> list[_Visit]:
    """Room visits along the path with interior blips shorter than ``blip_min_m`` removed."""
    visits = _runs(labels)
    changed = True
    while changed and len(visits) > 2:
        changed = False
        for k in range(1, len(visits) - 1):
            v = visits[k]
            if arc[v.last] - arc[v.first] < config.blip_min_m:
                del visits[k]
                changed = True
                break
        visits = _merge_same(visits)
    return _merge_same(visits)


def _merge_same(visits: list[_Visit]) -> list[_Visit]:
    """Neighbouring visits of the same room joined into one."""
    merged: list[_Visit] = []
    for v in visits:
        if merged and merged[-1].room.index == v.room.index:
            merged[-1] = _Visit(v.room, merged[-1].first, v.last)
        else:
            merged.append(v)
    return merged


def _door_between(
    layout: HouseLayout, a: Room, b: Room, near_xz: np.ndarray
) -> tuple[int, Door] | None:
    """The door joining rooms ``a`` and ``b`` nearest to ``near_xz`` (index, door), if any."""
    best: tuple[float, int, Door] | None = None
    for k, door in enumerate(layout.doors):
        if set(door.rooms) != {a.index, b.index}:
            continue
        d = float(np.hypot(*(np.asarray(door.center_xz) - near_xz)))
        if best is None or d < best[0]:
            best = (d, k, door)
    return None if best is None else (best[1], best[2])


# --------------------------------------------------------------------------------------------
# Landmarks and the stop
# --------------------------------------------------------------------------------------------


def _class_counts(layout: HouseLayout, room_index: int) -> Counter:
    """How many pieces of each landmark class stand in a room."""
    return Counter(f.class_id for f in layout.furniture_in(room_index))


def _is_landmark(item: Furniture) -> bool:
    return SEMANTIC_CLASSES[item.class_id].landmark


def _stop_landmark(
    layout: HouseLayout, room: Room, goal: np.ndarray, config: PathDescriptionConfig
) -> Furniture | None:
    """The nearest distinctive (once-in-room) landmark whose footprint is near the goal."""
    counts = _class_counts(layout, room.index)
    best: tuple[float, Furniture] | None = None
    for item in layout.furniture_in(room.index):
        if not _is_landmark(item) or counts[item.class_id] != 1:
            continue
        d = float(point_box_distance(goal[None], item.footprint)[0])
        if d > config.stop_landmark_max_dist_m:
            continue
        # Flat rugs are a weaker sign of the goal than furniture standing near it.
        rank = d + (config.rug_stop_penalty_m if item.height_m < 0.05 and d > 0.0 else 0.0)
        if best is None or rank < best[0]:
            best = (rank, item)
    return None if best is None else best[1]


def _wall_side(room: Room, item: Furniture) -> tuple[str, float]:
    """The footprint edge nearest a room wall: axis ("x" or "z") and its outward sign."""
    x0, z0, x1, z1 = item.footprint
    gaps = {
        ("x", -1.0): x0 - room.x0,
        ("x", 1.0): room.x1 - x1,
        ("z", -1.0): z0 - room.z0,
        ("z", 1.0): room.z1 - z1,
    }
    return min(gaps, key=gaps.get)  # type: ignore[arg-type]


def _on_open_side(room: Room, item: Furniture, goal: np.ndarray) -> bool:
    """Whether the goal lies beyond the footprint edge opposite its wall (in front of it)."""
    axis, sign = _wall_side(room, item)
    x0, z0, x1, z1 = item.footprint
    if axis == "x":
        return goal[0] < x0 if sign > 0 else goal[0] > x1
    return goal[1] < z0 if sign > 0 else goal[1] > z1


def _stop_relation(room: Room, item: Furniture, goal: np.ndarray) -> str:
    """How the goal relates to the stop landmark (a relation kind)."""
    if float(point_box_distance(goal[None], item.footprint)[0]) == 0.0:
        return ON_TOP if item.name == "rug" else NEXT_TO
    if item.name == "bed":
        return FOOT_OF if _on_open_side(room, item, goal) else NEXT_TO
    if item.name in WALL_FACING_CLASSES and _on_open_side(room, item, goal):
        return IN_FRONT_OF
    return NEXT_TO if item.name in ("sofa", "armchair", "nightstand", "lamp") else BY


def _landmarks_in_visit(
    layout: HouseLayout,
    path: np.ndarray,
    arc: np.ndarray,
    visit: _Visit,
    exclude: Furniture | None,
    config: PathDescriptionConfig,
) -> list[LandmarkEvent]:
    """Landmarks passed during one room visit, distinctive and near ones first, in path order."""
    counts = _class_counts(layout, visit.room.index)
    points = path[visit.first : visit.last + 1]
    found: list[LandmarkEvent] = []
    for item in layout.furniture_in(visit.room.index):
        if not _is_landmark(item) or item is exclude:
            continue
        dist = point_box_distance(points, item.footprint)
        k = int(np.argmin(dist))
        if dist[k] > config.landmark_max_dist_m:
            continue
        found.append(_landmark_event(path, arc, visit, item, k, float(dist[k]), counts, config))
    found = [e for e in found if e.side != BEHIND]
    found.sort(key=lambda e: (e.count_in_room != 1, e.distance_m))
    kept: list[LandmarkEvent] = []
    for event in found:
        if len(kept) < config.max_landmarks_per_room and all(e.name != event.name for e in kept):
            kept.append(event)
    return sorted(kept, key=lambda e: e.at_m)


def _landmark_event(
    path: np.ndarray,
    arc: np.ndarray,
    visit: _Visit,
    item: Furniture,
    k: int,
    distance_m: float,
    counts: Counter,
    config: PathDescriptionConfig,
) -> LandmarkEvent:
    """The ``LandmarkEvent`` of ``item`` seen from the visit's ``k``-th point."""
    i = visit.first + k
    if distance_m == 0.0 and item.height_m < 0.05:
        side = ON
    else:
        heading = local_heading(path, arc, i, config.heading_window_m)
        bearing = relative_heading(path[i], np.asarray(item.center_xz)) - heading
        side = classify_bearing(bearing, config)
    return LandmarkEvent(
        item.name,
        side,
        counts[item.class_id],
        visit.room.name,
        float(arc[i]),
        distance_m,
        landmark_detail(visit.room, item, config),
    )


# --------------------------------------------------------------------------------------------
# Doors
# --------------------------------------------------------------------------------------------


def _turns_in(
    corners: list[Corner], start_m: float, door_m: float, config: PathDescriptionConfig
) -> list[Corner]:
    """Corners in ``[start_m, door_m)`` that are real turns, or the start corner."""
    return [
        c
        for c in corners
        if start_m <= c.at_m < door_m
        and (c.at_m == 0.0 or classify_turn(c.angle_rad, config) != STRAIGHT)
    ]


def _door_side_and_ordinal(
    layout: HouseLayout,
    path: np.ndarray,
    arc: np.ndarray,
    room_index: int,
    door_index: int,
    stretch_m: tuple[float, float],
    from_heading: float,
    from_xz: np.ndarray,
    config: PathDescriptionConfig,
) -> tuple[str, int]:
    """Side of the crossed door seen from the approach start, and its rank on that side.

    The rank counts the room's doors on the same side passed along ``stretch_m`` (the straight
    walk that leads to the turn into the door, at heading ``from_heading``).
    """
    door = layout.doors[door_index]
    side = classify_bearing(
        relative_heading(from_xz, np.asarray(door.center_xz)) - from_heading, config
    )
    if side not in (LEFT, RIGHT):
        return side, 1
    lo = int(np.searchsorted(arc, stretch_m[0], side="left"))
    hi = int(np.searchsorted(arc, stretch_m[1], side="right"))
    pts = path[lo:hi]
    if len(pts) < 2:
        return side, 1
    passed = 0
    for k, other in enumerate(layout.doors):
        if k == door_index or room_index not in other.rooms:
            continue
        dist = np.hypot(*(pts - np.asarray(other.center_xz)).T)
        j = int(np.argmin(dist))
        if not 0.3 <= dist[j] <= config.door_pass_max_dist_m:
            continue
        bearing = relative_heading(pts[j], np.asarray(other.center_xz)) - from_heading
        if classify_bearing(bearing, config) == side:
            passed += 1
    return side, passed + 1


def _door_event(
    layout: HouseLayout,
    path: np.ndarray,
    arc: np.ndarray,
    visits: list[_Visit],
    k: int,
    corners: list[Corner],
    config: PathDescriptionConfig,
) -> DoorEvent:
    """The crossing from ``visits[k]`` to ``visits[k + 1]``."""
    a, b = visits[k], visits[k + 1]
    cross_i = (a.last + b.first) // 2
    door_m = float(arc[cross_i])
    entry_m = 0.0 if k == 0 else float(arc[(visits[k - 1].last + a.first) // 2])
    turns = _turns_in(corners, entry_m, door_m, config)
    if turns:
        last = turns[-1]
        turn_before = classify_turn(last.angle_rad, config)
        from_heading, from_xz = last.heading_before, np.asarray(last.xz)
        stretch = (turns[-2].at_m if len(turns) > 1 else entry_m, last.at_m)
    else:
        turn_before = STRAIGHT
        i = int(np.searchsorted(arc, entry_m))
        from_heading = local_heading(path, arc, i, config.heading_window_m)
        from_xz, stretch = path[i], (entry_m, door_m)
    found = _door_between(layout, a.room, b.room, path[cross_i])
    to_detail = room_detail(layout, b.room, config)
    if found is None:
        return DoorEvent(a.room.name, b.room.name, turn_before, AHEAD, 1, False, door_m, to_detail)
    if turns and np.hypot(*(np.asarray(found[1].center_xz) - from_xz)) > config.door_near_turn_m:
        # Turned, then walked on to a far door: it is ahead after the turn, not beside.
        from_heading = from_heading + turns[-1].angle_rad
    side, ordinal = _door_side_and_ordinal(
        layout, path, arc, a.room.index, found[0], stretch, from_heading, from_xz, config
    )
    at_end = door_at_room_end(a.room, found[1], path[a.first : a.last + 1], config)
    return DoorEvent(
        a.room.name, b.room.name, turn_before, side, ordinal, True, door_m, to_detail, at_end
    )


# --------------------------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------------------------


def describe_path(
    layout: HouseLayout,
    dense_path_xz: np.ndarray,
    start_heading_rad: float,
    config: PathDescriptionConfig | None = None,
) -> PathDescription:
    """Describe a dense walk ``[N, 2]`` (x, z) through ``layout`` starting at a heading.

    Rooms come from ``layout.room_at``-style lookups with a wall margin (points in walls and door
    openings are skipped; interior blips under ``blip_min_m`` are ignored). Raises
    ``ValueError`` when no path point lies in a room.
    """
    config = config or PathDescriptionConfig()
    path = clean_path(dense_path_xz)
    arc = arc_lengths(path)
    margin = 0.5 * layout.wall_thickness_m if config.wall_margin_m is None else config.wall_margin_m
    visits = _visits(_room_labels(layout, path, margin), arc, config)
    if not visits:
        raise ValueError("no point of the path lies inside a room of the layout")
    corners = path_corners(path, arc, start_heading_rad, config)
    turn_kind, turn_deg = initial_turn(corners, config)
    first_room = visits[0].room
    events: list[Event] = [
        StartEvent(
            turn_kind, turn_deg, first_room.name, 0.0, room_detail(layout, first_room, config)
        )
    ]
    goal = path[-1]
    stop_item = _stop_landmark(layout, visits[-1].room, goal, config)
    crossings = [(visits[k].last + visits[k + 1].first) // 2 for k in range(len(visits) - 1)]
    bounds = [0.0] + [float(arc[i]) for i in crossings]
    bounds.append(float(arc[-1]) + 1.0)
    for k, visit in enumerate(visits):
        events.extend(_turns_between(corners, bounds[k], bounds[k + 1], visit.room.name, config))
        events.extend(_landmarks_in_visit(layout, path, arc, visit, stop_item, config))
        if 0 < k < len(visits) - 1:
            length = float(arc[visit.last] - arc[visit.first])
            detail = room_detail(layout, visit.room, config)
            events.append(WalkEvent(length, visit.room.name, float(arc[visit.first]), detail))
        if k + 1 < len(visits):
            events.append(_door_event(layout, path, arc, visits, k, corners, config))
    events = _order(events)
    events.append(_stop_event(layout, visits, path, arc, stop_item, config))
    return PathDescription(tuple(events), tuple(v.room.name for v in visits), float(arc[-1]), True)


def _order(events: list[Event]) -> list[Event]:
    """Events sorted by arc position; the start first, a walk before what happens in its room."""

    def key(e: Event) -> tuple[float, int]:
        rank = {StartEvent: 0, WalkEvent: 1, TurnEvent: 2, LandmarkEvent: 2, DoorEvent: 3}
        return (-1.0 if isinstance(e, StartEvent) else e.at_m, rank[type(e)])

    return sorted(events, key=key)


def _turns_between(
    corners: list[Corner], lo_m: float, hi_m: float, room: str, config: PathDescriptionConfig
) -> list[TurnEvent]:
    """Turn events of the corners in ``(lo_m, hi_m]`` (the start corner is the StartEvent)."""
    out = []
    for c in corners:
        kind = classify_turn(c.angle_rad, config)
        if c.at_m > 0.0 and lo_m <= c.at_m < hi_m and kind != STRAIGHT:
            out.append(TurnEvent(kind, math.degrees(c.angle_rad), room, c.at_m))
    return out


def _stop_event(
    layout: HouseLayout,
    visits: list[_Visit],
    path: np.ndarray,
    arc: np.ndarray,
    item: Furniture | None,
    config: PathDescriptionConfig,
) -> StopEvent:
    """The stop: final room, landmark and relation, whether it is just past the entry, and
    where the goal is in its room (at its end, between two landmarks, across it)."""
    last = visits[-1]
    room = last.room
    goal = path[-1]
    entered = len(visits) > 1 and arc[-1] - arc[last.first] < config.just_entered_m
    relation = None if item is None else _stop_relation(room, item, goal)
    name = None if item is None else item.name
    points = path[last.first :]
    return StopEvent(
        room.name,
        name,
        relation,
        bool(entered),
        float(arc[-1]),
        landmark_detail=None if item is None else landmark_detail(room, item, config),
        room_detail=room_detail(layout, room, config),
        at_room_end=goal_at_room_end(room, points, config),
        between=goal_between(layout, room, goal, config),
        across_room=len(visits) > 1 and goal_across_room(room, path[last.first], goal, config),
        in_middle=item is None and goal_in_middle(room, points, config),
    )


def describe_path_without_layout(
    dense_path_xz: np.ndarray,
    start_heading_rad: float,
    config: PathDescriptionConfig | None = None,
) -> PathDescription:
    """Describe a walk with no floor plan: the start turn, then straight walks and turns."""
    config = config or PathDescriptionConfig()
    path = clean_path(dense_path_xz)
    arc = arc_lengths(path)
    corners = path_corners(path, arc, start_heading_rad, config)
    turn_kind, turn_deg = initial_turn(corners, config)
    events: list[Event] = [StartEvent(turn_kind, turn_deg, None)]
    turns = [c for c in corners[1:] if classify_turn(c.angle_rad, config) != STRAIGHT]
    marks = [0.0] + [c.at_m for c in turns] + [float(arc[-1])]
    for k, c in enumerate(turns):
        length = marks[k + 1] - marks[k]
        if length >= config.min_leg_m:
            events.append(WalkEvent(length, None, marks[k]))
        kind = classify_turn(c.angle_rad, config)
        events.append(TurnEvent(kind, math.degrees(c.angle_rad), None, c.at_m))
    if marks[-1] - marks[-2] >= config.min_leg_m or len(events) == 1:
        events.append(WalkEvent(marks[-1] - marks[-2], None, marks[-2]))
    events.append(StopEvent(None, None, None, False, float(arc[-1])))
    return PathDescription(tuple(events), (), float(arc[-1]), False)
