"""Where the failed episodes of a run end, against the house and the reference path, and what
``F_d`` read there.

For every episode of a run that fails (its stop is more than the success radius from the goal),
the scorer classifies the end point by the house's own rooms and the reference path, taking the
first class that fits, in this order:

- ``passed_goal`` (the issue's "overshot"): the agent came within the success radius of the
  goal at some point (oracle success) and stopped elsewhere;
- ``goal_room``: it stopped in the goal's own room, but not by the goal (the wrong landmark);
- ``short_on_path``: it stopped within ``ON_PATH_M`` of the reference path, short of the goal
  along it;
- ``same_type_room``: in another room of the goal room's type;
- ``other_type_room``: in a room of another type;
- ``other``: in no room (a door opening or wall gap the lookup cannot place) or the house has
  no layout.

Rooms are read as the generator describes a path (``room_reached``): a walk ends in the room
it last was inside of by more than half a wall's thickness, so a goal on the line of a door
belongs to the room the reference path entered last, the room its instruction names.

Beside the class, the room-only view (the stop's room against the goal's, whatever the path),
and what ``F_d`` read at the last traced decision (``distance_probe``, labelled with true
distances by the runner after the episode): the stop probability and ``F_d`` of the node the
agent stopped on, and the **goal node**: of the nodes of its graph (visited or candidate)
truly within the success radius of the goal, the one ``F_d`` ranks best (the truly nearest
node when none is within it): its true distance, its ``F_d`` rank among all nodes of the graph
(1 = least ``F_d``), its stop probability, and whether it was visited.

Scorer-side only: the goal, reference path, layout and true distances are read after the run;
no agent saw them. An analysis of a finished run; it runs no agent.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..actions import SUCCESS_DISTANCE_M
from ..world.layout import HouseLayout, Room

CLASSES = (
    "passed_goal",
    "goal_room",
    "short_on_path",
    "same_type_room",
    "other_type_room",
    "other",
)
"""Failure classes, in the order they are tried (the first that fits is taken)."""
CLASS_LABELS = {
    "passed_goal": "came within 3 m, stopped elsewhere (overshot)",
    "goal_room": "the goal's room, wrong landmark",
    "short_on_path": "on the reference path, short of the goal",
    "same_type_room": "another room of the goal's type",
    "other_type_room": "a room of another type",
    "other": "other (no room found)",
}
ROOM_VIEWS = ("goal_room", "same_type_room", "other_type_room", "no_room")
"""The room-only view of a stop: the goal's room, another of its type, another type, none."""
ON_PATH_M = 1.5
"""A stop this close (m, in the plane) to the reference path counts as on it."""
PATH_END_SLACK_M = 0.5
"""A stop projecting within this arc length (m) of the path's end is not short of the goal."""


@dataclass(frozen=True)
class StopReading:
    """What ``F_d`` read at the last traced decision of an episode (``None`` where untraced).

    stop_p / fd_m / true_m: of the node the agent stopped on (the chosen stop, or where it
    stood when the budget ran out). goal_*: of the **goal node**: among the graph's nodes
    truly within the success radius of the goal, the one with the least ``F_d`` (the truly
    nearest node when none is within it); goal_rank is 1 + the number of nodes with less
    ``F_d``, out of ``nodes`` (1: ``F_d``'s best node is within the radius).
    """

    stop_p: float | None
    fd_m: float | None
    true_m: float | None
    nodes: int
    goal_true_m: float | None
    goal_rank: int | None
    goal_stop_p: float | None
    goal_visited: bool | None


@dataclass(frozen=True)
class EpisodeFailure:
    """One failed episode: its class, the room view, geometry and ``F_d``'s reading.

    ne_m: the run's navigation error (m, geodesic). off_path_m: the stop's planar distance to
    the reference path (m); path_fraction: where its projection falls along the path (0 = start,
    1 = goal). stopped: whether the agent chose to stop (not the action budget).
    """

    episode_id: str
    scene_id: str
    failure: str
    room_view: str
    stop_room: str | None
    goal_room: str | None
    ne_m: float
    tl_m: float
    off_path_m: float
    path_fraction: float
    stopped: bool
    reading: StopReading


# ----------------------------------------------------------------------------- geometry


def _rectangle_gap(room: Room, x: float, z: float) -> float:
    dx = max(room.x0 - x, 0.0, x - room.x1)
    dz = max(room.z0 - z, 0.0, z - room.z1)
    return math.hypot(dx, dz)


def room_near(layout: HouseLayout, x: float, z: float, reach_m: float | None = None) -> Room | None:
    """The room holding ``(x, z)``, else the nearest one within ``reach_m`` (default the wall
    thickness: a point in a door opening belongs to the nearer side), else ``None``."""
    inside = layout.room_at(x, z)
    if inside is not None:
        return inside
    reach = layout.wall_thickness_m if reach_m is None else reach_m
    gaps = [(_rectangle_gap(r, x, z), r.index) for r in layout.rooms]
    gap, index = min(gaps)
    return layout.rooms[index] if gap <= reach else None


def room_reached(layout: HouseLayout, walk_xz: np.ndarray) -> Room | None:
    """The room a walk ``[P, 2]`` ends in, as the generator describes a path: the room of its
    last point that lies inside a room by more than half a wall's thickness (a point in a door
    opening or on a shared wall line belongs to the room last entered), else ``room_near`` of
    its last point."""
    walk = np.asarray(walk_xz, dtype=np.float64).reshape(-1, 2)
    margin = 0.5 * layout.wall_thickness_m
    for x, z in walk[::-1]:
        for room in layout.rooms:
            if room.contains(float(x), float(z), margin):
                return room
    return room_near(layout, float(walk[-1, 0]), float(walk[-1, 1]))


def path_projection(path_xz: np.ndarray, point_xz: np.ndarray) -> tuple[float, float, float]:
    """``(distance m, arc m, length m)`` of ``point_xz`` ``[2]`` to the polyline ``path_xz``
    ``[P, 2]``: the planar distance to its nearest point, that point's arc length from the
    start, and the path's whole length."""
    path = np.asarray(path_xz, dtype=np.float64).reshape(-1, 2)
    point = np.asarray(point_xz, dtype=np.float64).reshape(2)
    if len(path) == 1:
        return float(np.linalg.norm(point - path[0])), 0.0, 0.0
    a, b = path[:-1], path[1:]
    seg = b - a
    lengths = np.linalg.norm(seg, axis=1)
    arcs = np.concatenate([[0.0], np.cumsum(lengths)])
    denom = np.maximum(lengths**2, 1e-12)
    t = np.clip(((point - a) * seg).sum(axis=1) / denom, 0.0, 1.0)
    nearest = a + t[:, None] * seg
    gaps = np.linalg.norm(nearest - point, axis=1)
    k = int(np.argmin(gaps))
    return float(gaps[k]), float(arcs[k] + t[k] * lengths[k]), float(arcs[-1])


# ----------------------------------------------------------------------------- F_d reading


def _value(values: Sequence[Any] | None, index: int) -> float | None:
    if values is None or index >= len(values) or values[index] is None:
        return None
    return float(values[index])


def stop_reading(
    probe: Sequence[Mapping[str, Any]] | None, success_m: float = SUCCESS_DISTANCE_M
) -> StopReading | None:
    """``F_d``'s reading at the last traced decision of an episode's ``distance_probe``."""
    if not probe:
        return None
    row = probe[-1]
    node = row.get("chosen") if row.get("chosen_stop") else row.get("current")
    node = int(row["current"] if node is None else node)
    fd = [np.nan if v is None else float(v) for v in row.get("fd") or []]
    true = [np.inf if v is None else float(v) for v in row.get("true") or []]
    nodes = len(fd)
    goal_true = goal_rank = goal_stop = goal_visited = None
    if nodes and len(true) == nodes and math.isfinite(min(true)):
        near = [i for i in range(nodes) if true[i] <= success_m]
        # The goal node: of the nodes within the radius, the one F_d ranks best; else the
        # truly nearest node.
        goal = min(near, key=lambda i: fd[i]) if near else int(np.argmin(true))
        goal_true = true[goal]
        goal_rank = 1 + int(sum(1 for v in fd if v < fd[goal]))
        goal_stop = _value(row.get("stop"), goal)
        visited = row.get("visited") or []
        goal_visited = bool(visited[goal]) if goal < len(visited) else None
    return StopReading(
        stop_p=_value(row.get("stop"), node),
        fd_m=_value(row.get("fd"), node),
        true_m=_value(row.get("true"), node),
        nodes=nodes,
        goal_true_m=goal_true,
        goal_rank=goal_rank,
        goal_stop_p=goal_stop,
        goal_visited=goal_visited,
    )


# ----------------------------------------------------------------------------- classes


def classify_failure(
    record: Mapping[str, Any],
    layout: HouseLayout | None,
    goal_xz: np.ndarray,
    path_xz: np.ndarray,
    success_m: float = SUCCESS_DISTANCE_M,
) -> EpisodeFailure | None:
    """The failure of one run record (``None`` when the episode succeeded or has no
    metrics). ``goal_xz`` ``[2]`` and ``path_xz`` ``[P, 2]`` (the dense reference walk) are
    world metres; ``layout`` None for a scene without rooms."""
    metrics = record.get("metrics")
    if not metrics or float(metrics["sr"]) > 0.5:
        return None
    trajectory = np.asarray(record["trajectory"], dtype=np.float64).reshape(-1, 3)
    end = trajectory[-1, [0, 2]]
    off, arc, length = path_projection(path_xz, end)
    fraction = arc / length if length > 0 else 1.0
    short = off <= ON_PATH_M and arc < length - PATH_END_SLACK_M
    stop_room = goal_room = None
    if layout is not None:
        stop_room = room_reached(layout, trajectory[:, [0, 2]])
        goal_room = room_reached(layout, np.vstack([path_xz, np.reshape(goal_xz, (1, 2))]))
    if stop_room is None or goal_room is None:
        view = "no_room"
    elif stop_room.index == goal_room.index:
        view = "goal_room"
    elif stop_room.type_id == goal_room.type_id:
        view = "same_type_room"
    else:
        view = "other_type_room"
    if float(metrics["osr"]) > 0.5:
        failure = "passed_goal"
    elif view == "goal_room":
        failure = "goal_room"
    elif short:
        failure = "short_on_path"
    elif view == "no_room":
        failure = "other"
    else:
        failure = view
    reading = stop_reading(record.get("distance_probe"), success_m) or StopReading(
        None, None, None, 0, None, None, None, None
    )
    return EpisodeFailure(
        episode_id=str(record["episode_id"]),
        scene_id=str(record["scene_id"]),
        failure=failure,
        room_view=view,
        stop_room=None if stop_room is None else stop_room.name,
        goal_room=None if goal_room is None else goal_room.name,
        ne_m=float(metrics["ne"]),
        tl_m=float(metrics["tl"]),
        off_path_m=off,
        path_fraction=fraction,
        stopped=bool(record.get("stopped")),
        reading=reading,
    )


class FailureClassifier:
    """Classifies a run's records against one split of a benchmark folder: reads its goals,
    dense reference walks (ground truth) and the houses' layouts, each house built once.
    Scorer-side only."""

    def __init__(self, data, split: str, preset: str = "cpu"):
        from .session import benchmark_config, split_episodes, split_ground_truth

        self.data, self.split = data, split
        self.episodes = {str(e.episode_id): e for e in split_episodes(data, split)}
        self.truth = split_ground_truth(data, split) or {}
        self.house = benchmark_config(data, preset).world.house
        self._layouts: dict[str, HouseLayout | None] = {}

    def layout(self, scene_id: str) -> HouseLayout | None:
        """The layout of a procedural house (None for a mesh scene), built once."""
        if scene_id not in self._layouts:
            from ..world.house import build_house
            from ..world.scene import house_seed

            seed = house_seed(scene_id)
            self._layouts[scene_id] = None if seed is None else build_house(seed, self.house)
        return self._layouts[scene_id]

    def failures(self, records: Sequence[Mapping[str, Any]]) -> list[EpisodeFailure]:
        """``classify_failure`` of every record that failed, in record order. Raises
        ``ValueError`` naming the record and the field when a record's episode is not in the
        split or has no goal."""
        out = []
        for number, record in enumerate(records, start=1):
            key = str(record["episode_id"])
            episode = self.episodes.get(key)
            if episode is None or episode.goal_position is None:
                raise ValueError(
                    f"record {number} (episode {key}): field 'episode_id' names no episode "
                    f"with a goal in {self.data}'s {self.split} split"
                )
            goal = np.asarray(episode.goal_position, dtype=np.float64)[[0, 2]]
            walk = self.truth[key].locations if key in self.truth else episode.reference_path
            points = walk if walk else [episode.goal_position]
            path = np.asarray(points, dtype=np.float64)[:, [0, 2]]
            failure = classify_failure(record, self.layout(str(record["scene_id"])), goal, path)
            if failure is not None:
                out.append(failure)
        return out


def never_within_share(records: Sequence[Mapping[str, Any]]) -> float | None:
    """Share of the records (with metrics) that never came within the success radius of the
    goal (oracle success 0); None when no record has metrics."""
    scored = [r for r in records if r.get("metrics")]
    if not scored:
        return None
    return sum(1 for r in scored if float(r["metrics"]["osr"]) < 0.5) / len(scored)


# ----------------------------------------------------------------------------- summary


def _median(values: Sequence[float | None]) -> float | None:
    kept = [float(v) for v in values if v is not None and not math.isnan(float(v))]
    return statistics.median(kept) if kept else None


def _share(flags: Sequence[bool | None]) -> float | None:
    kept = [bool(f) for f in flags if f is not None]
    return sum(kept) / len(kept) if kept else None


def _group_summary(group: Sequence[EpisodeFailure], failures: int, episodes: int) -> dict:
    readings = [f.reading for f in group]
    in_graph = [
        None if r.goal_true_m is None else r.goal_true_m <= SUCCESS_DISTANCE_M for r in readings
    ]
    return {
        "episodes": len(group),
        "of_failures": len(group) / failures if failures else None,
        "of_all": len(group) / episodes if episodes else None,
        "median_ne_m": _median([f.ne_m for f in group]),
        "median_tl_m": _median([f.tl_m for f in group]),
        "stopped": _share([f.stopped for f in group]),
        "median_stop_p": _median([r.stop_p for r in readings]),
        "goal_in_graph": _share(in_graph),
        "median_goal_rank": _median([r.goal_rank for r in readings]),
        "goal_rank_first": _share(
            [None if r.goal_rank is None else r.goal_rank == 1 for r in readings]
        ),
        "median_goal_stop_p": _median([r.goal_stop_p for r in readings]),
    }


def summarise_failures(failures: Sequence[EpisodeFailure], episodes: int) -> dict[str, Any]:
    """Per failure class and per room view: counts, shares of the failures and of all
    ``episodes``, medians of NE, TL, the stop probability at the stop and the goal node's
    ``F_d`` rank, and how often the goal node was in the graph (within the success radius) or
    ranked first. ``"all"`` summarises every failure."""
    n = len(failures)
    return {
        "episodes": episodes,
        "failures": n,
        "classes": {
            c: _group_summary([f for f in failures if f.failure == c], n, episodes) for c in CLASSES
        },
        "room_views": {
            v: _group_summary([f for f in failures if f.room_view == v], n, episodes)
            for v in ROOM_VIEWS
        },
        "all": _group_summary(list(failures), n, episodes),
    }


def failure_json(failures: Sequence[EpisodeFailure]) -> list[dict[str, Any]]:
    """Every failure as plain JSON (rounded to cm and 1e-3)."""

    def rounded(value: Any) -> Any:
        if isinstance(value, float):
            return round(value, 3)
        if isinstance(value, dict):
            return {k: rounded(v) for k, v in value.items()}
        return value

    return [rounded(asdict(f)) for f in failures]


__all__ = [
    "CLASSES",
    "CLASS_LABELS",
    "ON_PATH_M",
    "ROOM_VIEWS",
    "EpisodeFailure",
    "FailureClassifier",
    "StopReading",
    "classify_failure",
    "failure_json",
    "never_within_share",
    "path_projection",
    "room_near",
    "room_reached",
    "stop_reading",
    "summarise_failures",
]
