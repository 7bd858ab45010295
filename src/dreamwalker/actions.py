"""The four VLN-CE low-level actions and their sizes (DESIGN.md, shared)."""

from __future__ import annotations

import math
from enum import IntEnum


class Action(IntEnum):
    STOP = 0
    MOVE_FORWARD = 1
    TURN_LEFT = 2
    TURN_RIGHT = 3


FORWARD_STEP_M = 0.25
TURN_ANGLE_RAD = math.radians(15.0)
MAX_EPISODE_ACTIONS = 500
SUCCESS_DISTANCE_M = 3.0
