"""The knobs of instruction generation (``InstructionConfig``).

Its own module so that ``instructions`` and the helpers it calls (``instruction_clauses``,
``instruction_names``), which all read it, need not import each other.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .instruction_phrases import JOINERS


@dataclass(frozen=True)
class InstructionConfig:
    """Knobs of ``generate_instruction``; probabilities are per occasion."""

    min_words: int = 15
    """Fewest words an instruction may have (details and a closing remark are added if short)."""
    max_words: int = 60
    """Most words an instruction may have (optional parts are dropped if long)."""
    soft_max_words: int = 35
    """An instruction longer than this is drawn a second time and the shorter one kept."""
    p_name_start_room: float = 0.75
    """Name the room being left at the start ("exit the bedroom" rather than "exit the room")."""
    p_landmark: float = 0.5
    """Consider mentioning each landmark passed (at most ``max_landmarks`` are)."""
    max_landmarks: int = 2
    """Most landmarks passed that one instruction names (the stop landmark aside)."""
    gentle_turn_deg: float = 55.0
    """Turns under this many degrees are gentle bends ("veer left"), often left unsaid."""
    p_skip_gentle_turn: float = 0.6
    """Leave a gentle bend unsaid."""
    p_skip_start_turn: float = 0.3
    """Leave the start turn unsaid when leaving the room or a landmark comes next."""
    p_landmark_side: float = 0.35
    """Say which side a landmark passed is on."""
    p_door_detail: float = 0.5
    """Say which door to take ("the door on your left", "the second door") when known."""
    p_exit_into: float = 0.35
    """Name both rooms of a transition in one clause ("out of the bedroom into the hallway")."""
    p_name_exit: float = 0.3
    """Name the room being left at a transition after the first one."""
    p_walk_through: float = 0.35
    """Describe crossing an intermediate room ("walk down the hallway")."""
    p_omit_middle: float = 0.25
    """Leave out one middle step, as people often do."""
    p_stop_room: float = 0.25
    """Name the goal room in the stop clause as well as the landmark."""
    p_start_forward: float = 0.35
    """Start with "walk forward" when no turn is needed first."""
    p_vague_stop: float = 0.5
    """End with "stop there" when the clause before named the goal room (and no landmark is
    near the goal)."""
    p_continue_sentence: float = 0.55
    """Append the next clause to the current sentence instead of starting a new one."""
    max_clauses_per_sentence: int = 3
    """Most clauses joined into one sentence."""
    p_start_prefix: float = 0.08
    """Open with "first, " or the like."""
    p_sloppy: float = 0.06
    """Write like a hurried person: no final period or a lower-case start."""
    p_number_words: float = 0.4
    """Without a layout, write distances in words ("three meters") rather than digits."""
    joiners: tuple[str, ...] = field(default=JOINERS)
    """Ways to join clauses inside a sentence."""
    p_sentence_opener: float = 0.08
    """Open a sentence after the first with "after that, ", "next, " or the like."""
    immediate_turn_m: float = 1.5
    """A turn this soon (metres of path) after going through a door is "an immediate left"."""
    p_immediate_turn: float = 0.4
    """Say "take an immediate left" for such a turn."""
    sharp_turn_deg: float = 115.0
    """Turns (left or right) of at least this many degrees are sometimes "a sharp left"."""
    p_landmark_color: float = 0.3
    """Give a landmark its colour ("the blue couch") when its colour name is reliable."""
    p_landmark_material: float = 0.15
    """Give a landmark its material ("the wooden table", "the striped rug") when true."""
    p_landmark_size: float = 0.2
    """Give a landmark its size ("the tall plant", "the double bed") when clearly big or small."""
    max_landmark_adjectives: int = 2
    """Most adjectives before one landmark noun."""
    p_corner: float = 0.3
    """Say that a landmark in a room corner is "in the corner"."""
    p_room_detail: float = 0.15
    """Describe a room at its first mention: its floor ("the tiled kitchen"), size ("the small
    bathroom"), shape ("the long hallway") or paint ("the light blue bedroom")."""
    p_relative_room_size: float = 0.5
    """Call a room "the larger bedroom" (or "the smallest") at its first mention when it is
    clearly so among the house's rooms of its type."""
    p_room_end: float = 0.6
    """Say the goal is "at the end of the hallway" when it is (an elongated room walked along)."""
    p_door_at_end: float = 0.5
    """Say "the door at the end of the hallway" when the door taken is there."""
    p_between: float = 0.4
    """Stop "between the bed and the dresser" when the goal lies between two landmarks."""
    p_middle: float = 0.5
    """Stop "in the middle of the room" ("halfway down the hallway") when the goal is there and
    no landmark is near it."""
    p_across: float = 0.3
    """Add "walk across the room" when the goal is on the far side of the room entered."""
