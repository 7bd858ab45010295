"""The thresholds of path description (``PathDescriptionConfig``).

Its own module so that ``path_description`` and the helpers it calls (``path_details``,
``path_geometry``), which all read it, need not import each other.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .color_names import ColorNamingConfig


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
    colors: ColorNamingConfig = field(default_factory=ColorNamingConfig)
    """Thresholds of the colour names given to landmarks and wall paints (none if unreliable)."""
    corner_margin_m: float = 0.4
    """A landmark this close to two perpendicular walls of its room stands "in the corner"."""
    long_room_aspect: float = 2.0
    """A room at least this many times longer than wide is long (and has no size for its type)."""
    long_room_min_m: float = 3.5
    """... and at least this long."""
    narrow_room_max_width_m: float = 2.0
    """A long room at most this wide is narrow."""
    room_size_fractions: tuple[float, float] = (0.25, 0.7)
    """A room is small up to the area of a square this far into its type's side range, large
    from the second one on."""
    large_room_min_area_m2: float = 10.0
    """No room under this area is called large."""
    relative_size_ratio: float = 1.3
    """A room is "the larger bedroom" when its area is this many times every other bedroom's
    (and "the smaller" one when each other one is this many times its area)."""
    end_min_aspect: float = 1.8
    """Only rooms at least this elongated have an "end" (of the hallway)."""
    end_margin_m: float = 1.0
    """A goal (or door) this close to an end wall of an elongated room is at its end."""
    end_min_walk_m: float = 2.0
    """... when the walk in that room came at least this far along it towards that end."""
    between_max_dist_m: float = 1.2
    """Landmarks the goal is "between" are each at most this far from it."""
    between_min_angle_deg: float = 140.0
    """... and at least this far apart in direction, seen from the goal."""
    across_min_depth_m: float = 3.0
    """The goal is "across the room" only in rooms at least this deep from the entry wall ..."""
    across_min_fraction: float = 0.7
    """... and at least this fraction of that depth away from the entry wall."""
    middle_fraction: float = 0.12
    """A goal within this fraction of its room's size from the centre (both axes; along the
    length of an elongated room) is in its middle."""
    middle_min_side_m: float = 3.0
    """Only rooms at least this wide have a middle to stop in."""
