"""A shortest-path follower in VLN-CE's four low-level actions, and R2R-CE ground truth.

``ShortestPathFollower.next_action`` aims at a look-ahead point: the farthest point, within
``lookahead_m`` along the geodesic path to the target, that the agent sees in a straight navigable
line. So it cuts corners smoothly but never aims through a wall. The path is planned ``margin_m``
(0.1 m) farther from obstacles than the agent radius wherever that costs little, so a heading up
to 7.5 degrees off does not scrape door jambs. It walks forward when the aim lies within half a
turn (7.5 degrees) of its heading and turns toward it otherwise, which cannot oscillate: turning
never moves the aim, and a 15 degree turn always brings a bearing within 7.5 degrees. If a
forward step would gain nothing (pinned at a corner), it commits to the 15-degree heading whose
step gains most, and stops when none does. It stops within ``goal_radius_m`` of the target.

``follow_path`` walks through a list of waypoints (a reference path) with the navigator's own
``step_forward`` and exact 15 degree turns, and returns R2R-CE ground truth: ``actions`` (ending
with STOP), ``locations`` (the start plus one point after each MOVE_FORWARD) and
``forward_steps``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..actions import FORWARD_STEP_M, MAX_EPISODE_ACTIONS, TURN_ANGLE_RAD, Action
from ..errors import OffNavigableError
from ..geometry import relative_heading, wrap_angle
from .navigation import Navigator

_MIN_PROGRESS_M = 0.02  # a forward step must bring the agent at least this much closer


def _xz(p: np.ndarray | list[float]) -> np.ndarray:
    q = np.asarray(p, dtype=np.float64)
    return np.array([q[0], q[2]])


class ShortestPathFollower:
    """Next low-level action toward a target along the geodesic path.

    Args:
        navigator: the scene's navigator (motion is simulated with its ``step_forward``).
        goal_radius_m: STOP once the planar distance to the target is at most this.
        lookahead_m: how far along the path the aim point may lie.
        forward_step_m, turn_angle_rad: the action sizes (VLN-CE: 0.25 m, 15 degrees).
        margin_m: paths are planned this much farther from obstacles than the agent radius
            where that costs little (``Navigator.with_margin``); 0 plans on the exact area.

    Targets off the navigable area are snapped (within the navigator's ``snap_radius_m``). The
    follower keeps a little state (a detour heading when the straight step is blocked), reset
    whenever the target changes.
    """

    def __init__(
        self,
        navigator: Navigator,
        goal_radius_m: float = 0.2,
        lookahead_m: float = 0.75,
        forward_step_m: float = FORWARD_STEP_M,
        turn_angle_rad: float = TURN_ANGLE_RAD,
        margin_m: float = 0.1,
    ):
        self.navigator = navigator
        self.margin_m = margin_m
        self.goal_radius_m = goal_radius_m
        self.lookahead_m = lookahead_m
        self.forward_step_m = forward_step_m
        self.turn_angle_rad = turn_angle_rad
        self._target_key: tuple[float, float] | None = None
        self._detour: float | None = None
        self._planner = navigator

    def _choose_planner(self, here: np.ndarray, goal: np.ndarray) -> Navigator:
        """The navigator paths to a new target are planned on: the one ``margin_m`` off the
        walls when start and goal snap onto it and its path is at most 10 % (+0.5 m) longer,
        else the exact one."""
        nav = self.navigator
        if self.margin_m <= 0:
            return nav
        safe = nav.with_margin(self.margin_m)
        try:
            detour = safe.geodesic_distance(here, goal, snap=True)
        except OffNavigableError:
            return nav
        return safe if detour <= 1.1 * nav.geodesic_distance(here, goal) + 0.5 else nav

    def _remaining(self, position: np.ndarray, target: np.ndarray) -> float:
        """Walking distance (metres) from ``position [3]`` to the target, on the planner's area
        (falling back to the exact area for the rest of this target when it cannot snap)."""
        try:
            return self._planner.geodesic_distance(position, target, snap=True)
        except OffNavigableError:
            self._planner = self.navigator
            return self.navigator.geodesic_distance(position, target, snap=True)

    def _aim(self, here: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """``[3]``: the point to head for. The goal itself when near and in sight; else the
        look-ahead point on the planner's path (see ``_choose_planner``)."""
        nav = self.navigator
        if np.linalg.norm(_xz(here) - _xz(goal)) <= self.lookahead_m and nav.line_of_sight(
            here, goal
        ):
            return goal
        self._remaining(here, goal)  # falls back to the exact area if ``here`` cannot snap
        planner = self._planner
        p = planner.require_navigable(here, snap=True)
        g = planner.require_navigable(goal, snap=True)
        return planner.lookahead_point(p, g, self.lookahead_m)

    def _turn_toward(self, heading_rad: float, desired_rad: float) -> int | None:
        """TURN_LEFT/TURN_RIGHT toward ``desired_rad``, or ``None`` when within half a turn."""
        delta = float(wrap_angle(desired_rad - heading_rad))
        if abs(delta) <= 0.5 * self.turn_angle_rad + 1e-6:
            return None
        return int(Action.TURN_LEFT if delta > 0 else Action.TURN_RIGHT)

    def _progress(self, position: np.ndarray, heading_rad: float, target: np.ndarray) -> float:
        """How much closer (metres, geodesic) one forward step at ``heading_rad`` brings: the
        larger gain of the planner's distance and the exact one (the planner's is flat where
        positions snap onto it, the exact one may prefer another way round)."""
        nav = self.navigator
        new, _ = nav.step_forward(position, heading_rad, self.forward_step_m)
        exact = nav.geodesic_distance(position, target) - nav.geodesic_distance(new, target)
        if self._planner is nav:
            return exact
        return max(exact, self._remaining(position, target) - self._remaining(new, target))

    def _best_detour(self, position: np.ndarray, heading_rad: float, target: np.ndarray) -> float:
        """The turn-grid heading whose forward step gains the most, or NaN if none gains."""
        best, best_gain = math.nan, _MIN_PROGRESS_M
        turns = int(round(2 * math.pi / self.turn_angle_rad))
        for k in sorted(range(1, turns), key=lambda k: min(k, turns - k)):
            heading = float(wrap_angle(heading_rad + k * self.turn_angle_rad))
            gain = self._progress(position, heading, target)
            if gain > best_gain + 1e-6:
                best, best_gain = heading, gain
        return best

    def next_action(
        self,
        position: np.ndarray | list[float],
        heading_rad: float,
        target: np.ndarray | list[float],
    ) -> int:
        """The next action id (0 STOP, 1 MOVE_FORWARD, 2 TURN_LEFT, 3 TURN_RIGHT) from
        ``position [3]`` at ``heading_rad`` toward ``target [3]``."""
        nav = self.navigator
        here = nav.snap_to_navigable(position)
        goal = nav.require_navigable(target, "target", snap=True)
        key = (round(float(goal[0]), 4), round(float(goal[2]), 4))
        if key != self._target_key:
            self._target_key, self._detour = key, None
            self._planner = self._choose_planner(here, goal)
        if float(np.linalg.norm(_xz(here) - _xz(goal))) <= self.goal_radius_m:
            return int(Action.STOP)
        if self._detour is not None:
            turn = self._turn_toward(heading_rad, self._detour)
            if turn is not None:
                return turn
            self._detour = None
            return int(Action.MOVE_FORWARD)
        aim = self._aim(here, goal)
        turn = self._turn_toward(heading_rad, relative_heading(_xz(here), _xz(aim)))
        if turn is not None:
            return turn
        if self._progress(here, heading_rad, goal) > _MIN_PROGRESS_M:
            return int(Action.MOVE_FORWARD)
        detour = self._best_detour(here, heading_rad, goal)
        if math.isnan(detour):
            return int(Action.STOP)  # no step gets closer
        self._detour = detour
        return int(self._turn_toward(heading_rad, detour) or Action.MOVE_FORWARD)


@dataclass(frozen=True)
class FollowResult:
    """What ``follow_path`` walked: ``actions`` (ids, ending with 0 STOP unless the budget ran
    out), ``locations`` (``[3]`` lists: the start plus the position after each MOVE_FORWARD),
    ``forward_steps`` (the number of MOVE_FORWARD), ``reached`` (stopped within the final radius
    of the last waypoint), ``final_heading_rad``."""

    actions: list[int]
    locations: list[list[float]]
    forward_steps: int
    reached: bool
    final_heading_rad: float


def follow_path(
    navigator: Navigator,
    start_position: np.ndarray | list[float],
    start_heading: float,
    waypoints: list[np.ndarray] | list[list[float]] | np.ndarray,
    max_actions: int = MAX_EPISODE_ACTIONS,
    waypoint_radius_m: float = 0.5,
    final_radius_m: float = 0.25,
    lookahead_m: float = 0.75,
) -> FollowResult:
    """Walk through ``waypoints`` (each ``[3]``) in order from the start pose.

    Intermediate waypoints count as passed within ``waypoint_radius_m``; the walk ends with STOP
    within ``final_radius_m`` of the last one (or when no step gets closer to it). Motion is
    ``navigator.step_forward`` (0.25 m, with sliding) and turns are exact 15 degrees, so the
    result replays exactly in the environment. At most ``max_actions`` actions, STOP included.
    Waypoints off the navigable area are snapped when within the navigator's ``snap_radius_m``
    (else ``OffNavigableError``).
    """
    position = navigator.require_navigable(start_position, "start", snap=True)
    targets = [navigator.require_navigable(w, "waypoint", snap=True) for w in waypoints]
    heading = float(start_heading)
    actions: list[int] = []
    locations = [position.tolist()]
    follower = ShortestPathFollower(
        navigator, goal_radius_m=final_radius_m, lookahead_m=lookahead_m
    )
    index = _next_target(position, targets, 0, waypoint_radius_m)
    while len(actions) < max_actions - 1:
        action = follower.next_action(position, heading, targets[index])
        if action == Action.STOP and index < len(targets) - 1:
            index += 1  # cannot get closer to an intermediate waypoint: go on
            continue
        if action == Action.STOP:
            break
        actions.append(action)
        if action == Action.MOVE_FORWARD:
            position, _ = navigator.step_forward(position, heading, follower.forward_step_m)
            locations.append(position.tolist())
            index = _next_target(position, targets, index, waypoint_radius_m)
        elif action == Action.TURN_LEFT:
            heading = float(wrap_angle(heading + follower.turn_angle_rad))
        else:
            heading = float(wrap_angle(heading - follower.turn_angle_rad))
    actions.append(int(Action.STOP))
    final = float(np.linalg.norm(_xz(position) - _xz(targets[-1])))
    return FollowResult(
        actions=actions,
        locations=locations,
        forward_steps=sum(1 for a in actions if a == Action.MOVE_FORWARD),
        reached=final <= final_radius_m + 1e-9,
        final_heading_rad=heading,
    )


def _next_target(
    position: np.ndarray,
    targets: list[np.ndarray],
    index: int,
    radius_m: float,
) -> int:
    """The first waypoint from ``index`` on not yet passed (the last one is never skipped)."""
    while (
        index < len(targets) - 1 and np.linalg.norm(_xz(position) - _xz(targets[index])) <= radius_m
    ):
        index += 1
    return index
