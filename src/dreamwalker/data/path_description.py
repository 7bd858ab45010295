"""A structured, language-free description of a walk through a house, for instruction generation.

``describe_path`` reads a dense walk (planar points about 0.25 m apart) against a ``HouseLayout``
and returns a ``PathDescription``: an ordered sequence of events (the start with its initial turn,
turns, landmarks passed, doors crossed between rooms, and the stop) that
``data/instructions.py`` turns into English. Everything it names is on the path or at the goal,
and nothing in it is a coordinate, so the words made from it are grounded and leak no geometry.

``describe_path_without_layout`` does the same for scenes with no layout (a .glb made elsewhere):
turns and straight walks with their lengths only.

Directions follow the shared frame (``geometry.py``): heading increases turning LEFT, so a
positive heading change is a left turn and a point at a positive relative bearing is on the left.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

from ..geometry import relative_heading, wrap_angle
from ..world.layout import Door, Furniture, HouseLayout, Room
from ..world.semantics import SEMANTIC_CLASSES

LEFT, RIGHT, STRAIGHT, AROUND = "left", "right", "straight", "around"
AHEAD, BEHIND, ON = "ahead", "behind", "on"

# Stop relations (language-free kinds; the generator words them).
NEXT_TO, IN_FRONT_OF, FOOT_OF, ON_TOP, BY = "next_to", "in_front_of", "foot_of", "on", "by"

# Furniture that stands against a wall and is used from one open side.
WALL_FACING_CLASSES: tuple[str, ...] = (
    "fridge",
    "stove",
    "counter",
    "sink",
    "toilet",
    "tv",
    "shelf",
    "cabinet",
    "wardrobe",
    "dresser",
    "desk",
    "washer",
    "shower",
    "bathtub",
    "picture",
)


@dataclass(frozen=True)
class PathDescriptionConfig:
    """Thresholds of ``describe_path``."""

    blip_min_m: float = 0.5
    """Interior runs of one room shorter than this (metres of path) are ignored."""
    wall_margin_m: float | None = None
    """Points this close to a room border count as in a wall; ``None``: half the wall thickness."""
    turn_threshold_deg: float = 35.0
    """Heading changes smaller than this are walking straight."""
    around_threshold_deg: float = 135.0
    """Heading changes larger than this are turning around."""
    simplify_tolerance_m: float = 0.25
    """Ramer-Douglas-Peucker tolerance used to remove the follower's jitter before finding turns."""
    turn_merge_m: float = 1.0
    """Corners closer than this along the path are one turn (their angles add up)."""
    landmark_max_dist_m: float = 1.2
    """Furniture whose footprint is this close to the path in its room is passed."""
    max_landmarks_per_room: int = 2
    """At most this many landmarks are kept per room visit (distinctive and near ones first)."""
    stop_landmark_max_dist_m: float = 2.0
    """The stop landmark's footprint must be this close to the goal."""
    rug_stop_penalty_m: float = 1.0
    """A flat landmark (rug) the goal is not on counts as this much further from the goal."""
    door_pass_max_dist_m: float = 1.5
    """A door of the current room this close to the path is passed (for "the second door")."""
    door_near_turn_m: float = 2.5
    """A door further than this from the turn before it is "ahead" after the turn, not beside."""
    ahead_half_angle_deg: float = 25.0
    """Things within this bearing of the walking direction are ahead, not left or right."""
    heading_window_m: float = 0.5
    """Half-length of the path window the local walking direction is measured over."""
    just_entered_m: float = 1.5
    """A goal reached within this much path after entering its room is "just inside" it."""
    min_leg_m: float = 0.5
    """Without a layout, straight legs shorter than this are folded into the next turn."""


@dataclass(frozen=True)
class StartEvent:
    """The start: the turn from the start heading to the first walking direction, and the room
    the agent starts in (``None`` without a layout)."""

    turn: str
    angle_deg: float
    room: str | None
    at_m: float = 0.0


@dataclass(frozen=True)
class TurnEvent:
    """A turn while walking: ``direction`` (left/right/around), its signed ``angle_deg`` (positive
    left), the room it happens in and its arc position ``at_m``."""

    direction: str
    angle_deg: float
    room: str | None
    at_m: float


@dataclass(frozen=True)
class LandmarkEvent:
    """A piece of furniture passed: class ``name``, ``side`` of the walking direction (left,
    right, ahead, or on for a rug walked over), ``count_in_room`` of its class in that room
    (1: distinctive), the room, and the arc position of the closest approach."""

    name: str
    side: str
    count_in_room: int
    room: str
    at_m: float
    distance_m: float


@dataclass(frozen=True)
class DoorEvent:
    """Crossing from room ``from_room`` to ``to_room``.

    ``turn_before``: the last turn made in ``from_room`` (straight if none). ``side``: where the
    door was seen from the start of its approach (left/right/ahead/behind), measured before that
    last turn, or from the room entry (or start heading) when there was none. ``ordinal``: the
    door's rank among the doors on that side passed on the way (1 = first). ``through_door``:
    whether a real door was crossed (open-plan boundaries have none).
    """

    from_room: str
    to_room: str
    turn_before: str
    side: str
    ordinal: int
    through_door: bool
    at_m: float


@dataclass(frozen=True)
class WalkEvent:
    """A straight stretch of ``length_m`` metres (without a layout), or the crossing of a whole
    intermediate room (with one: ``room`` named, ``length_m`` its path length)."""

    length_m: float
    room: str | None
    at_m: float


@dataclass(frozen=True)
class StopEvent:
    """The stop: its ``room`` (``None`` without layout), the nearest distinctive ``landmark``
    within reach of the goal with its ``relation`` kind, and whether the goal is ``just_inside``
    the room (reached right after entering)."""

    room: str | None
    landmark: str | None
    relation: str | None
    just_inside: bool
    at_m: float


Event = StartEvent | TurnEvent | LandmarkEvent | DoorEvent | WalkEvent | StopEvent


@dataclass(frozen=True)
class PathDescription:
    """A walk as ordered events, from a ``StartEvent`` to a ``StopEvent``.

    ``rooms`` is the sequence of room names visited (empty without a layout); ``length_m`` the
    walked length; ``has_layout`` whether rooms and landmarks are known.
    """

    events: tuple[Event, ...]
    rooms: tuple[str, ...]
    length_m: float
    has_layout: bool

    @property
    def start(self) -> StartEvent:
        return self.events[0]  # type: ignore[return-value]

    @property
    def stop(self) -> StopEvent:
        return self.events[-1]  # type: ignore[return-value]

    @property
    def transitions(self) -> tuple[DoorEvent, ...]:
        return tuple(e for e in self.events if isinstance(e, DoorEvent))

    @property
    def turns(self) -> tuple[TurnEvent, ...]:
        return tuple(e for e in self.events if isinstance(e, TurnEvent))

    @property
    def landmarks(self) -> tuple[LandmarkEvent, ...]:
        return tuple(e for e in self.events if isinstance(e, LandmarkEvent))


@dataclass(frozen=True)
class _Corner:
    """A merged turn: arc position, signed angle (rad), heading before it (rad), position."""

    at_m: float
    angle_rad: float
    heading_before: float
    xz: tuple[float, float]


@dataclass(frozen=True)
class _Visit:
    """One stay in a room: the room and the index range ``[first, last]`` of its path points."""

    room: Room
    first: int
    last: int


# --------------------------------------------------------------------------------------------
# Geometry helpers
# --------------------------------------------------------------------------------------------


def _arc_lengths(path: np.ndarray) -> np.ndarray:
    """Cumulative arc length ``[N]`` of a polyline ``[N, 2]`` (0 at its first point)."""
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def _clean_path(path_xz: np.ndarray) -> np.ndarray:
    """The path as float ``[N, 2]`` with consecutive duplicate points removed."""
    path = np.asarray(path_xz, dtype=np.float64).reshape(-1, 2)
    if len(path) == 0:
        raise ValueError("a path needs at least one point")
    keep = np.concatenate([[True], np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-9])
    return path[keep]


def _simplify(path: np.ndarray, tolerance_m: float) -> np.ndarray:
    """Indices of the Ramer-Douglas-Peucker simplification of ``path`` (first and last kept)."""
    keep = np.zeros(len(path), dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, len(path) - 1)]
    while stack:
        lo, hi = stack.pop()
        if hi - lo < 2:
            continue
        a, b = path[lo], path[hi]
        ab = b - a
        norm = float(np.linalg.norm(ab))
        pts = path[lo + 1 : hi] - a
        if norm < 1e-9:
            dist = np.linalg.norm(pts, axis=1)
        else:
            dist = np.abs(ab[0] * pts[:, 1] - ab[1] * pts[:, 0]) / norm
        k = int(np.argmax(dist))
        if dist[k] > tolerance_m:
            mid = lo + 1 + k
            keep[mid] = True
            stack.extend([(lo, mid), (mid, hi)])
    return np.flatnonzero(keep)


def _classify_turn(angle_rad: float, config: PathDescriptionConfig) -> str:
    """left / right / straight / around for a signed heading change (positive = left)."""
    deg = abs(math.degrees(angle_rad))
    if deg < config.turn_threshold_deg:
        return STRAIGHT
    if deg > config.around_threshold_deg:
        return AROUND
    return LEFT if angle_rad > 0 else RIGHT


def _classify_bearing(bearing_rad: float, config: PathDescriptionConfig) -> str:
    """ahead / left / right / behind for a bearing relative to the walking direction."""
    deg = math.degrees(float(wrap_angle(bearing_rad)))
    if abs(deg) <= config.ahead_half_angle_deg:
        return AHEAD
    if abs(deg) >= 180.0 - config.ahead_half_angle_deg:
        return BEHIND
    return LEFT if deg > 0 else RIGHT


def _local_heading(path: np.ndarray, arc: np.ndarray, index: int, window_m: float) -> float:
    """Walking heading at point ``index``: from the point ``window_m`` behind to the one ahead."""
    lo = int(np.searchsorted(arc, arc[index] - window_m, side="left"))
    hi = int(np.searchsorted(arc, arc[index] + window_m, side="right")) - 1
    lo, hi = min(lo, index), max(hi, index)
    if hi == lo:
        hi = min(index + 1, len(path) - 1)
        lo = max(hi - 1, 0)
    if hi == lo:
        return 0.0
    return relative_heading(path[lo], path[hi])


def _point_box_distance(points: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    """Distance ``[N]`` from planar points to an axis-aligned rectangle (0 inside it)."""
    x0, z0, x1, z1 = box
    dx = np.maximum(np.maximum(x0 - points[:, 0], points[:, 0] - x1), 0.0)
    dz = np.maximum(np.maximum(z0 - points[:, 1], points[:, 1] - z1), 0.0)
    return np.hypot(dx, dz)


# --------------------------------------------------------------------------------------------
# Turns
# --------------------------------------------------------------------------------------------


def _corners(
    path: np.ndarray, arc: np.ndarray, start_heading_rad: float, config: PathDescriptionConfig
) -> list[_Corner]:
    """Merged corners of the path, the first at arc 0 being the turn from the start heading."""
    idx = _simplify(path, config.simplify_tolerance_m)
    headings = [start_heading_rad] + [
        relative_heading(path[a], path[b]) for a, b in zip(idx[:-1], idx[1:], strict=True)
    ]
    raw = [
        _Corner(
            float(arc[i]),
            float(wrap_angle(headings[k + 1] - headings[k])),
            headings[k],
            (float(path[i, 0]), float(path[i, 1])),
        )
        for k, i in enumerate(idx[:-1])
    ]
    merged: list[_Corner] = []
    for corner in raw:
        if merged and corner.at_m - merged[-1].at_m < config.turn_merge_m:
            last = merged[-1]
            merged[-1] = _Corner(
                last.at_m, last.angle_rad + corner.angle_rad, last.heading_before, last.xz
            )
        else:
            merged.append(corner)
    if not merged:
        merged.append(_Corner(0.0, 0.0, start_heading_rad, (path[0, 0], path[0, 1])))
    return merged


def _initial_turn(corners: list[_Corner], config: PathDescriptionConfig) -> tuple[str, float]:
    """The start turn's kind and its angle in degrees (``corners[0]`` is at the start)."""
    angle = corners[0].angle_rad
    return _classify_turn(angle, config), math.degrees(angle)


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
        d = float(_point_box_distance(goal[None], item.footprint)[0])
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
    if float(_point_box_distance(goal[None], item.footprint)[0]) == 0.0:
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
        dist = _point_box_distance(points, item.footprint)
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
        heading = _local_heading(path, arc, i, config.heading_window_m)
        bearing = relative_heading(path[i], np.asarray(item.center_xz)) - heading
        side = _classify_bearing(bearing, config)
    return LandmarkEvent(
        item.name, side, counts[item.class_id], visit.room.name, float(arc[i]), distance_m
    )


# --------------------------------------------------------------------------------------------
# Doors
# --------------------------------------------------------------------------------------------


def _turns_in(
    corners: list[_Corner], start_m: float, door_m: float, config: PathDescriptionConfig
) -> list[_Corner]:
    """Corners in ``[start_m, door_m)`` that are real turns, or the start corner."""
    return [
        c
        for c in corners
        if start_m <= c.at_m < door_m
        and (c.at_m == 0.0 or _classify_turn(c.angle_rad, config) != STRAIGHT)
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
    side = _classify_bearing(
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
        if _classify_bearing(bearing, config) == side:
            passed += 1
    return side, passed + 1


def _door_event(
    layout: HouseLayout,
    path: np.ndarray,
    arc: np.ndarray,
    visits: list[_Visit],
    k: int,
    corners: list[_Corner],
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
        turn_before = _classify_turn(last.angle_rad, config)
        from_heading, from_xz = last.heading_before, np.asarray(last.xz)
        stretch = (turns[-2].at_m if len(turns) > 1 else entry_m, last.at_m)
    else:
        turn_before = STRAIGHT
        i = int(np.searchsorted(arc, entry_m))
        from_heading = _local_heading(path, arc, i, config.heading_window_m)
        from_xz, stretch = path[i], (entry_m, door_m)
    found = _door_between(layout, a.room, b.room, path[cross_i])
    if found is None:
        return DoorEvent(a.room.name, b.room.name, turn_before, AHEAD, 1, False, door_m)
    if turns and np.hypot(*(np.asarray(found[1].center_xz) - from_xz)) > config.door_near_turn_m:
        # Turned, then walked on to a far door: it is ahead after the turn, not beside.
        from_heading = from_heading + turns[-1].angle_rad
    side, ordinal = _door_side_and_ordinal(
        layout, path, arc, a.room.index, found[0], stretch, from_heading, from_xz, config
    )
    return DoorEvent(a.room.name, b.room.name, turn_before, side, ordinal, True, door_m)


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
    path = _clean_path(dense_path_xz)
    arc = _arc_lengths(path)
    margin = 0.5 * layout.wall_thickness_m if config.wall_margin_m is None else config.wall_margin_m
    visits = _visits(_room_labels(layout, path, margin), arc, config)
    if not visits:
        raise ValueError("no point of the path lies inside a room of the layout")
    corners = _corners(path, arc, start_heading_rad, config)
    turn_kind, turn_deg = _initial_turn(corners, config)
    events: list[Event] = [StartEvent(turn_kind, turn_deg, visits[0].room.name)]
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
            events.append(WalkEvent(length, visit.room.name, float(arc[visit.first])))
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
    corners: list[_Corner], lo_m: float, hi_m: float, room: str, config: PathDescriptionConfig
) -> list[TurnEvent]:
    """Turn events of the corners in ``(lo_m, hi_m]`` (the start corner is the StartEvent)."""
    out = []
    for c in corners:
        kind = _classify_turn(c.angle_rad, config)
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
    """The stop: final room, landmark and relation, and whether it is just past the entry."""
    last = visits[-1]
    goal = path[-1]
    entered = len(visits) > 1 and arc[-1] - arc[last.first] < config.just_entered_m
    relation = None if item is None else _stop_relation(last.room, item, goal)
    name = None if item is None else item.name
    return StopEvent(last.room.name, name, relation, bool(entered), float(arc[-1]))


def describe_path_without_layout(
    dense_path_xz: np.ndarray,
    start_heading_rad: float,
    config: PathDescriptionConfig | None = None,
) -> PathDescription:
    """Describe a walk with no floor plan: the start turn, then straight walks and turns."""
    config = config or PathDescriptionConfig()
    path = _clean_path(dense_path_xz)
    arc = _arc_lengths(path)
    corners = _corners(path, arc, start_heading_rad, config)
    turn_kind, turn_deg = _initial_turn(corners, config)
    events: list[Event] = [StartEvent(turn_kind, turn_deg, None)]
    turns = [c for c in corners[1:] if _classify_turn(c.angle_rad, config) != STRAIGHT]
    marks = [0.0] + [c.at_m for c in turns] + [float(arc[-1])]
    for k, c in enumerate(turns):
        length = marks[k + 1] - marks[k]
        if length >= config.min_leg_m:
            events.append(WalkEvent(length, None, marks[k]))
        kind = _classify_turn(c.angle_rad, config)
        events.append(TurnEvent(kind, math.degrees(c.angle_rad), None, c.at_m))
    if marks[-1] - marks[-2] >= config.min_leg_m or len(events) == 1:
        events.append(WalkEvent(marks[-1] - marks[-2], None, marks[-2]))
    events.append(StopEvent(None, None, None, False, float(arc[-1])))
    return PathDescription(tuple(events), (), float(arc[-1]), False)
