"""The low-level controller of the waypoint action space: reach a nearby point with VLN-CE's four
actions, seeing nothing but the agent's own pose.

In the paper the agent's decision is a waypoint (a point 0.25-3 m away, from the waypoint heatmap
or a node of its environment graph), and the agent then gets there with low-level actions only.
``WaypointController`` does that part. It is driven one action at a time by the observed pose
(``observations["pose"]``): it never reads the map, never teleports and never sets the heading, so
it runs unchanged on the procedural world and on Habitat.

Rules (``WaypointController.next_action``), with the default sizes of 0.25 m steps and 15 degree
turns:

1. within ``arrive_radius_m`` of the target (planar): done, ``arrived``;
2. if a forward step at the present heading would end within the arrive radius (on an open
   floor), step: no turn is worth an action then;
3. if the aim error (the target's bearing minus the heading) exceeds half a turn, turn toward the
   target the shorter way until it is within half a turn (7.5 degrees). A 15 degree turn always
   gets there and turning does not move the bearing, so aiming takes at most 12 turns and never
   swings back (a turn is never undone by the opposite one, whatever the environment's turns).
   While walking, a turn is started only past half a turn plus ``turn_hysteresis_rad``, unless
   the step would leave the ``corridor_m`` around the straight line to the target: without this,
   a bearing midway between two 15 degree headings makes the agent turn at every step;
4. step forward, but only if the step would end closer to the target than the agent is now;
5. after every step, re-aim: a step that slid along a wall ended off the line, and rule 3 turns
   back toward the target.

An obstacle shows only in the outcome: a step that brought the agent (almost) no closer. After
such a step the controller tries the nearest other heading of the turn grid (up to
``max_detour_turns`` turns away) whose step would still get closer, as a slide at another angle
often gets past a corner or a table leg. After ``blocked_after`` consecutive forward steps that
together gained less than ``min_progress_m`` it gives up with ``blocked``; after
``max_actions_per_waypoint`` actions with ``out_of_actions``. It never issues STOP: stopping the
episode is the agent's decision.

Why the arrive radius is 0.15 m: with the heading at most half a turn (7.5 deg) off the bearing,
a 0.25 m step brings the agent closer exactly when the distance exceeds ``step / (2 cos 7.5
deg)`` = 0.126 m. So any point farther than that can be approached, and a point is reachable to
within about half a step, but not reliably closer: the radius must be at least 0.126 m
(``ControllerConfig`` checks), and 0.15 m leaves 2.4 cm for slides and round-off (and for the
12.5 degrees the hysteresis allows: 0.128 m) while staying under the 0.25 m heatmap resolution.

``PathController`` walks a sequence of points (say, environment graph nodes along its edges) with
one ``WaypointController`` per point, passing intermediate points within the looser
``pass_radius_m``. ``drive`` steps a ``NavigationEnv`` with either until it is done, within the
episode's remaining action budget.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np

from ..actions import FORWARD_STEP_M, MAX_EPISODE_ACTIONS, TURN_ANGLE_RAD, Action
from ..geometry import relative_heading, wrap_angle
from ..protocols import NavigationEnv

IDLE = "idle"
RUNNING = "running"
ARRIVED = "arrived"
BLOCKED = "blocked"
OUT_OF_ACTIONS = "out_of_actions"
EPISODE_OVER = "episode_over"
CONTROLLER_STATUSES = (IDLE, RUNNING, ARRIVED, BLOCKED, OUT_OF_ACTIONS)
"""What ``WaypointController.status`` and ``PathController.status`` can be (``idle`` only
before the first ``start``)."""

_ANGLE_EPS = 1e-6  # radians: headings that differ by less are the same heading
_DISTANCE_EPS = 1e-6  # metres: a predicted gain smaller than this is no gain


def min_arrive_radius(forward_step_m: float, turn_angle_rad: float) -> float:
    """Smallest distance (metres) beyond which a point can always be approached on an open floor:
    ``forward_step_m / (2 cos(turn_angle_rad / 2))`` (0.126 m for 0.25 m and 15 degrees). Closer
    than this, a step with the heading up to half a turn off the bearing may overshoot."""
    return forward_step_m / (2.0 * math.cos(0.5 * turn_angle_rad))


@dataclass(frozen=True)
class ControllerConfig:
    """Sizes and limits of the waypoint controller (VLN-CE's action sizes by default)."""

    forward_step_m: float = FORWARD_STEP_M
    """Length of MOVE_FORWARD in metres (the environment's; used to predict where a step ends)."""
    turn_angle_rad: float = TURN_ANGLE_RAD
    """Angle of TURN_LEFT / TURN_RIGHT in radians (the environment's)."""
    turn_hysteresis_rad: float = math.radians(5.0)
    """Extra aim error (radians) tolerated before a walk is interrupted by a turn: turning starts
    only when the error exceeds half a turn plus this (and, once started, goes on until the error
    is within half a turn). With 0, a bearing near the middle of two 15 degree headings makes the
    agent zig-zag, turning at every step: on an open floor, targets 0.5-3 m away then cost 2.2
    turns after the first step on average (up to 10); with 5 degrees 0.7 (up to 3)."""
    corridor_m: float = 0.1
    """Half-width (metres) of the corridor around the straight line from where the walk began to
    the target within which ``turn_hysteresis_rad`` applies: a step that would end outside it is
    preceded by a turn as soon as the error exceeds half a turn, so the agent keeps near the line
    (a line of sight may pass close to a wall or a table leg). On an open floor the walk stays
    within 0.12 m of the line."""
    arrive_radius_m: float = 0.15
    """Planar distance (metres) to the target within which it counts as reached. Must be at least
    ``min_arrive_radius`` (0.126 m at the defaults): with 15 degree turns the heading can be up
    to 7.5 degrees off the bearing, and closer than that a 0.25 m step may overshoot. 0.15 m is
    that bound plus 2.4 cm for slides and round-off."""
    pass_radius_m: float = 0.2
    """Arrive radius (metres) of the intermediate points of a ``PathController`` (the last point
    uses ``arrive_radius_m``): a route through graph nodes only needs to pass near them. Kept
    small, because the next leg starts where the agent passed, and its line to the next node may
    clip a door jamb the node's own line clears (0.3 m lost 4 % of the routes of 20 houses, 0.2 m
    0.7 %, for 1 % fewer actions than 0.15 m)."""
    max_actions_per_waypoint: int = 40
    """Most actions spent on one target before giving up with ``out_of_actions``. A 3 m target
    straight behind takes 12 turns + 12 steps + up to 3 re-aiming turns; 40 leaves room for
    slides and detours."""
    blocked_after: int = 3
    """Give up with ``blocked`` after this many consecutive forward steps that together brought
    the agent less than ``min_progress_m`` closer to the target (walking into a wall, or sliding
    along one without getting nearer)."""
    max_detour_turns: int = 3
    """After a step that gained (almost) nothing, the controller tries the nearest untried heading
    at most this many turns (15 degrees each) from the blocked one whose step would still get
    closer: a slide along the obstacle at another angle often gets past a corner."""
    min_progress_m: float = 0.05
    """Metres closer a run of forward steps must get (see ``blocked_after``) to count as
    progress: a fifth of a step, so a slide that still approaches the target is not a block."""

    def __post_init__(self) -> None:
        if not self.forward_step_m > 0.0:
            raise ValueError(f"forward_step_m must be positive, got {self.forward_step_m}")
        if not 0.0 < self.turn_angle_rad < math.pi:
            raise ValueError(f"turn_angle_rad must be in (0, pi), got {self.turn_angle_rad}")
        least = min_arrive_radius(self.forward_step_m, self.turn_angle_rad)
        for name in ("arrive_radius_m", "pass_radius_m"):
            value = getattr(self, name)
            if not value >= least - 1e-9:
                raise ValueError(
                    f"{name} = {value} m is below {least:.4f} m, the accuracy "
                    f"{self.forward_step_m} m steps and {math.degrees(self.turn_angle_rad):g} deg "
                    "turns can guarantee (forward_step / (2 cos(turn / 2)))"
                )
        if self.max_actions_per_waypoint < 1:
            raise ValueError("max_actions_per_waypoint must be at least 1")
        if self.blocked_after < 1:
            raise ValueError("blocked_after must be at least 1")
        if self.max_detour_turns < 0:
            raise ValueError("max_detour_turns must not be negative")
        if self.min_progress_m < 0.0:
            raise ValueError("min_progress_m must not be negative")


def _planar_point(point, what: str) -> np.ndarray:
    """``[2]`` float64 (x, z) from a planar ``[2]`` or a 3D ``[3]`` point."""
    p = np.asarray(point, dtype=np.float64).reshape(-1)
    if p.shape == (2,):
        return p.copy()
    if p.shape == (3,):
        return p[[0, 2]].copy()
    raise ValueError(f"{what} must be a planar (x, z) [2] or a position (x, y, z) [3], got {p}")


def _forward_xz(heading_rad: float) -> tuple[float, float]:
    """Planar unit forward (x, z) at this heading (0 faces -z, left turns increase it)."""
    return -math.sin(heading_rad), -math.cos(heading_rad)


class WaypointController:
    """Reach one planar point with MOVE_FORWARD / TURN_LEFT / TURN_RIGHT from the observed pose.

    Usage: ``start(target_xz)``, then call ``next_action(position, heading)`` with the pose after
    each action it returned (every returned action must be executed before the next call) until
    it returns ``None``; ``status`` then says why (``arrived``, ``blocked`` or
    ``out_of_actions``). It keeps only its own bookkeeping (no map, nothing global); one instance
    can be reused with another ``start``.

    Args:
        config: action sizes, radius and limits.
    """

    def __init__(self, config: ControllerConfig | None = None):
        self.config = config or ControllerConfig()
        self._target = np.zeros(2)
        self._status = IDLE
        self._actions = 0
        self._stalled = 0
        self._anchor = math.inf
        self._stepped_from: float | None = None
        self._distance = math.inf
        self._heading = 0.0
        self._step_heading = 0.0
        self._futile: list[float] = []
        self._detour: float | None = None
        self._origin: np.ndarray | None = None
        self._turn_sign = 0

    # --- state ------------------------------------------------------------------------------
    @property
    def status(self) -> str:
        """``running``, ``arrived``, ``blocked`` or ``out_of_actions`` (``idle`` before the first
        ``start``)."""
        return self._status

    @property
    def actions_taken(self) -> int:
        """Actions returned since the last ``start``."""
        return self._actions

    @property
    def target_xz(self) -> np.ndarray:
        """The target ``[2]`` (x, z) metres."""
        return self._target.copy()

    @property
    def done(self) -> bool:
        """Whether the controller has finished (any status but ``running``)."""
        return self._status != RUNNING

    def start(self, target_xz) -> None:
        """Head for ``target_xz``: a planar point ``[2]`` (x, z) metres (a position ``[3]`` is
        accepted and its y ignored). Resets the status, budget and block detection."""
        self._target = _planar_point(target_xz, "target_xz")
        self._status = RUNNING
        self._actions = 0
        self._stalled = 0
        self._anchor = math.inf
        self._stepped_from = None
        self._futile = []
        self._detour = None
        self._origin = None
        self._turn_sign = 0

    # --- decisions --------------------------------------------------------------------------
    def distance_to(self, position) -> float:
        """Planar distance (metres) from ``position`` (``[3]`` or ``[2]``) to the target."""
        p = _planar_point(position, "position")
        return math.hypot(self._target[0] - p[0], self._target[1] - p[1])

    def next_action(self, position, heading: float) -> int | None:
        """The next action id (1 MOVE_FORWARD, 2 TURN_LEFT, 3 TURN_RIGHT) from the observed pose,
        or ``None`` when done (see ``status``). The caller must execute the action before the
        next call; it counts toward ``actions_taken``.

        Args:
            position: the agent's position ``[3]`` (x, y, z) metres (or planar ``[2]`` (x, z)),
                observed after the previous action was executed.
            heading: the agent's heading in radians (0 faces -z, left turns increase it).
        """
        action = self.peek(position, heading)
        if action is not None:
            self._commit(action)
        return action

    def peek(self, position, heading: float) -> int | None:
        """What ``next_action`` would return, without issuing it (nothing is counted). When the
        answer is ``None`` the controller is done and ``status`` says why, as with
        ``next_action``. Used to tell, once a caller's budget is spent, whether the controller
        had arrived anyway."""
        if self._status == IDLE:
            raise RuntimeError("WaypointController: call start(target_xz) first")
        if self._status != RUNNING:
            return None
        cfg = self.config
        p = _planar_point(position, "position")
        dx, dz = self._target[0] - p[0], self._target[1] - p[1]
        distance = math.hypot(dx, dz)
        if self._stepped_from is not None:
            self._judge_step(distance)
        self._distance = distance
        if distance <= cfg.arrive_radius_m:
            return self._finish(ARRIVED)
        if self._stalled >= cfg.blocked_after:
            return self._finish(BLOCKED)
        if self._actions >= cfg.max_actions_per_waypoint:
            return self._finish(OUT_OF_ACTIONS)
        heading = self._heading = float(heading)
        if self._origin is None:
            self._origin = p
        if self._detour is not None:  # turning onto a heading chosen to get past an obstacle
            delta = float(wrap_angle(self._detour - heading))
            if abs(delta) > _ANGLE_EPS:
                return self._turn(1 if delta > 0.0 else -1)
            return int(Action.MOVE_FORWARD)
        futile = self._tried(heading)
        if not futile and self._step_distance(dx, dz, heading) <= cfg.arrive_radius_m:
            return int(Action.MOVE_FORWARD)  # this step arrives: no turn is worth an action
        error = float(wrap_angle(relative_heading(p, self._target) - heading))
        sign = 1 if error >= 0.0 else -1
        slack = cfg.turn_hysteresis_rad
        fx, fz = _forward_xz(heading)
        landing = (p[0] + cfg.forward_step_m * fx, p[1] + cfg.forward_step_m * fz)
        if self._turn_sign or self._off_line(landing) > cfg.corridor_m:
            slack = 0.0
        # Turning never moves the bearing, so with the environment's turn angle the error only
        # shrinks and its sign never flips. If it does (a turn angle other than the configured
        # one), the aim is as good as it gets: never swing back. Nor turn onto a heading whose
        # step just gained nothing: walk on at this one (still closer, rule 4).
        off_aim = abs(error) > 0.5 * cfg.turn_angle_rad + slack + _ANGLE_EPS
        swing_back = self._turn_sign == -sign
        if off_aim and not swing_back and not self._tried(heading + sign * cfg.turn_angle_rad):
            return self._turn(sign)
        if futile:  # (only right after that step: turns never lead onto such a heading)
            # A step at this very heading gained (almost) nothing: something is in the way.
            # Head for the nearest untried heading of the turn grid whose step would still get
            # closer (on an open floor); a slide along the obstacle may then get past it.
            detour = self._pick_detour(dx, dz, distance, heading, error)
            if detour is None:
                return self._finish(BLOCKED)
            self._detour = detour
            delta = float(wrap_angle(detour - heading))
            return self._turn(1 if delta > 0.0 else -1)
        if self._step_distance(dx, dz, heading) < distance - _DISTANCE_EPS:
            return int(Action.MOVE_FORWARD)
        return self._finish(BLOCKED)  # no step at a reachable heading gets closer

    def _pick_detour(
        self, dx: float, dz: float, distance: float, heading: float, error: float
    ) -> float | None:
        """The heading of the turn grid (``heading`` plus whole turns, at most
        ``max_detour_turns`` away) nearest the bearing that was not tried since the last
        progress and whose unobstructed step gets closer; ``None`` if there is none."""
        turn = self.config.turn_angle_rad
        ks = [k for j in range(1, self.config.max_detour_turns + 1) for k in (j, -j)]
        ks.sort(key=lambda k: (abs(wrap_angle(error - k * turn)), abs(k)))
        for k in ks:
            candidate = float(wrap_angle(heading + k * turn))
            if self._tried(candidate):
                continue
            if self._step_distance(dx, dz, candidate) < distance - _DISTANCE_EPS:
                return candidate
        return None

    def _tried(self, heading: float) -> bool:
        """Whether a step at ``heading`` gained (almost) nothing since the last progress."""
        return any(abs(wrap_angle(heading - h)) < _ANGLE_EPS for h in self._futile)

    def _off_line(self, p) -> float:
        """Distance (metres) of planar point ``p`` from the straight line through the point the
        walk began at and the target."""
        ux, uz = self._target[0] - self._origin[0], self._target[1] - self._origin[1]
        length = math.hypot(ux, uz)
        if length < 1e-9:
            return 0.0
        return abs((p[0] - self._origin[0]) * uz - (p[1] - self._origin[1]) * ux) / length

    @staticmethod
    def _turn(sign: int) -> int:
        return int(Action.TURN_LEFT if sign > 0 else Action.TURN_RIGHT)

    def _commit(self, action: int) -> None:
        """Book ``action`` (just returned by ``peek`` for the present pose) as issued."""
        self._actions += 1
        if action == Action.MOVE_FORWARD:
            self._stepped_from = self._distance
            self._step_heading = self._heading
            self._detour = None
            self._turn_sign = 0
        else:
            self._turn_sign = 1 if action == Action.TURN_LEFT else -1

    def _step_distance(self, dx: float, dz: float, heading: float) -> float:
        """Distance to the target after one unobstructed forward step at ``heading``, given the
        offset (dx, dz) from the agent to the target."""
        fx, fz = _forward_xz(heading)
        step = self.config.forward_step_m
        return math.hypot(dx - step * fx, dz - step * fz)

    def _judge_step(self, distance: float) -> None:
        """Book the forward step just taken, which started ``_stepped_from`` metres away and ended
        ``distance`` away: a run of steps since the last real progress that together gained less
        than ``min_progress_m`` counts toward ``blocked_after``, and the headings of its steps are
        not tried again (``_pick_detour``) until there is progress."""
        if self._stalled == 0:
            self._anchor = self._stepped_from
        self._stepped_from = None
        if self._anchor - distance >= self.config.min_progress_m:
            self._stalled = 0
            self._futile = []
        else:
            self._stalled += 1
            self._futile.append(self._step_heading)

    def _finish(self, status: str) -> None:
        self._status = status
        self._stepped_from = None
        return None


class PathController:
    """Walk through planar points one after another with a ``WaypointController`` per point.

    Intermediate points count as passed within ``config.pass_radius_m``, the last one as reached
    within ``config.arrive_radius_m``; each point has its own budget of
    ``config.max_actions_per_waypoint`` actions. A point that cannot be reached (``blocked`` or
    ``out_of_actions``) ends the walk with that status. Same interface as
    ``WaypointController``.

    Args:
        config: action sizes, radii and limits.
    """

    def __init__(self, config: ControllerConfig | None = None):
        self.config = config or ControllerConfig()
        self._points = np.zeros((0, 2))
        self._index = 0
        self._passing = WaypointController(
            replace(self.config, arrive_radius_m=self.config.pass_radius_m)
        )
        self._final = WaypointController(self.config)
        self._segment = self._final
        self._done_actions = 0
        self._status = IDLE

    @property
    def status(self) -> str:
        """``running``, ``arrived`` (the last point reached), ``blocked`` or ``out_of_actions``
        (``idle`` before the first ``start``)."""
        return self._status

    @property
    def actions_taken(self) -> int:
        """Actions returned since the last ``start``, over all points."""
        return self._done_actions + self._segment.actions_taken

    @property
    def index(self) -> int:
        """Index of the point being walked to (``len(points)`` once the last one is reached)."""
        return self._index

    @property
    def points_xz(self) -> np.ndarray:
        """The points ``[K, 2]`` (x, z) metres."""
        return self._points.copy()

    @property
    def target_xz(self) -> np.ndarray:
        """The last point ``[2]`` (x, z) metres."""
        return self._points[-1].copy()

    @property
    def done(self) -> bool:
        """Whether the controller has finished (any status but ``running``)."""
        return self._status != RUNNING

    def start(self, points) -> None:
        """Walk through ``points``: ``[K, 2]`` (x, z) metres, K >= 1 (``[K, 3]`` positions are
        accepted and their y ignored)."""
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[0] < 1 or pts.shape[1] not in (2, 3):
            raise ValueError(f"points must be [K, 2] (x, z) or [K, 3] with K >= 1, got {pts.shape}")
        self._points = pts[:, [0, 2]].copy() if pts.shape[1] == 3 else pts.copy()
        self._done_actions = 0
        self._status = RUNNING
        self._begin(0)

    def _begin(self, index: int) -> None:
        self._index = index
        last = index == len(self._points) - 1
        self._segment = self._final if last else self._passing
        self._segment.start(self._points[index])

    def next_action(self, position, heading: float) -> int | None:
        """The next action id toward the current point, moving on to the next point whenever one
        is passed, or ``None`` when the walk is over (see ``status``). Arguments as in
        ``WaypointController.next_action``."""
        action = self.peek(position, heading)
        if action is not None:
            self._segment._commit(action)
        return action

    def peek(self, position, heading: float) -> int | None:
        """What ``next_action`` would return, without issuing it (as
        ``WaypointController.peek``; points already passed are moved past)."""
        if self._status == IDLE:
            raise RuntimeError("PathController: call start(points) first")
        while self._status == RUNNING:
            action = self._segment.peek(position, heading)
            if action is not None:
                return action
            self._done_actions += self._segment.actions_taken
            if self._segment.status == ARRIVED and self._index < len(self._points) - 1:
                self._begin(self._index + 1)
                continue
            self._status = self._segment.status
            if self._status == ARRIVED:
                self._index = len(self._points)
            self._segment = WaypointController(self.config)  # spent: counts no more actions
        return None


class Controller(Protocol):
    """What ``drive`` needs of a controller (``WaypointController`` and ``PathController``)."""

    @property
    def status(self) -> str: ...

    @property
    def actions_taken(self) -> int: ...

    @property
    def target_xz(self) -> np.ndarray: ...

    def next_action(self, position, heading: float) -> int | None: ...

    def peek(self, position, heading: float) -> int | None: ...


@dataclass(frozen=True)
class ControllerRun:
    """What ``drive`` did.

    actions: the action ids it issued, in order (never STOP). status: ``arrived``, ``blocked``,
    ``out_of_actions`` (the controller's budget, ``max_actions`` or the episode's remaining
    budget ran out) or ``episode_over`` (the environment ended the episode). final_position:
    ``[3]`` metres. final_heading: radians. path_length_m: length walked during the run (sum of
    the straight moves between poses, metres). distance_to_target_m: planar distance from the
    final position to the controller's (last) target.
    """

    actions: list[int]
    status: str
    final_position: np.ndarray
    final_heading: float
    path_length_m: float
    distance_to_target_m: float
    forward_steps: int = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "forward_steps", sum(1 for a in self.actions if a == Action.MOVE_FORWARD)
        )

    @property
    def num_actions(self) -> int:
        return len(self.actions)

    @property
    def arrived(self) -> bool:
        return self.status == ARRIVED


def episode_budget(env: NavigationEnv) -> int:
    """Actions the environment's episode has left: its cap (``env.config.max_actions`` where the
    environment has one, else VLN-CE's 500) minus the actions taken so far (read off
    ``env.trajectory()``, which holds the start plus one position per action); 0 once over."""
    if env.episode_over:
        return 0
    config = getattr(env, "config", None)
    cap = int(getattr(config, "max_actions", MAX_EPISODE_ACTIONS))
    return max(0, cap - (len(env.trajectory()) - 1))


def drive(
    env: NavigationEnv,
    controller: Controller,
    max_actions: int | None = None,
    *,
    reserve_actions: int = 1,
) -> ControllerRun:
    """Step ``env`` with the actions of a started ``controller`` until it is done.

    The controller sees only the pose (``env.position``, ``env.heading``) after each action. The
    run ends when the controller is done, after ``max_actions`` actions (``None``: no own limit),
    or when the episode's remaining budget (``episode_budget``) minus ``reserve_actions`` is spent;
    ``reserve_actions=1`` (the default) keeps the last action of the episode for the agent's
    STOP, which ``drive`` never issues. It issues nothing once the episode is over. A controller
    still running when a limit stops it is left as it is and may be driven on later.
    """
    actions: list[int] = []
    position = np.asarray(env.position, dtype=np.float64)
    path_length = 0.0
    limit = episode_budget(env) - max(0, int(reserve_actions))
    if max_actions is not None:
        limit = min(limit, int(max_actions))
    status = None
    while status is None:
        if env.episode_over or len(actions) >= limit:
            # Spent: issue nothing, but a controller that has arrived still says so.
            done = controller.peek(position, env.heading) is None
            if done:
                status = controller.status
            else:
                status = EPISODE_OVER if env.episode_over else OUT_OF_ACTIONS
        else:
            action = controller.next_action(position, env.heading)
            if action is None:
                status = controller.status
                continue
            env.step(action)
            actions.append(int(action))
            new_position = np.asarray(env.position, dtype=np.float64)
            path_length += float(np.linalg.norm(new_position - position))
            position = new_position
    return ControllerRun(
        actions=actions,
        status=status,
        final_position=position,
        final_heading=float(env.heading),
        path_length_m=path_length,
        distance_to_target_m=float(np.linalg.norm(position[[0, 2]] - controller.target_xz)),
    )
