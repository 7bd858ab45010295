"""English navigation instructions in the style of R2R, generated from a ``PathDescription``.

``generate_instruction(description, rng, config)`` turns the language-free events of
``data/path_description.py`` into one instruction: several phrasings per kind of step (leaving a
room, entering one, turning, passing a landmark, stopping), optional details (which side a
landmark or door is on, "the second door", the room being left), occasional omissions of a middle
step, and varied sentence joins. It names only rooms and landmarks that the description holds, so
every named thing is on the path or at the goal, and it never states coordinates. The result has
``min_words`` to ``max_words`` words: details are dropped when it is too long, added when short.

All choices come from the ``numpy.random.Generator`` passed in, so a fixed seed gives a fixed text.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .path_description import (
    AHEAD,
    AROUND,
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
    DoorEvent,
    Event,
    LandmarkEvent,
    PathDescription,
    StartEvent,
    StopEvent,
    TurnEvent,
    WalkEvent,
)

# Other words people use for a room type or a landmark class (the first is the canonical name).
ROOM_SYNONYMS: dict[str, tuple[str, ...]] = {
    "living room": ("living room", "living room", "lounge", "family room"),
    "kitchen": ("kitchen",),
    "dining room": ("dining room",),
    "bedroom": ("bedroom",),
    "bathroom": ("bathroom", "bathroom", "restroom"),
    "hallway": ("hallway", "hallway", "hall", "corridor"),
    "office": ("office", "office", "study"),
    "laundry room": ("laundry room", "laundry room", "laundry"),
    "entryway": ("entryway", "entryway", "foyer", "entrance hall"),
    "closet": ("closet",),
}
LANDMARK_SYNONYMS: dict[str, tuple[str, ...]] = {
    "sofa": ("sofa", "couch"),
    "tv": ("tv", "television"),
    "fridge": ("fridge", "fridge", "refrigerator"),
    "picture": ("picture", "painting"),
    "plant": ("plant", "plant", "potted plant"),
    "shelf": ("shelf", "bookshelf"),
    "washer": ("washer", "washing machine"),
    "stove": ("stove", "stove", "oven"),
    "dining table": ("dining table", "table"),
    "coffee table": ("coffee table",),
    "wardrobe": ("wardrobe",),
    "dresser": ("dresser",),
}
CORRIDOR_ROOMS: tuple[str, ...] = ("hallway", "entryway")

TURN_PHRASES: dict[str, tuple[str, ...]] = {
    LEFT: ("turn left", "turn left", "make a left", "go left", "take a left", "turn to your left"),
    RIGHT: (
        "turn right",
        "turn right",
        "make a right",
        "go right",
        "take a right",
        "turn to your right",
    ),
    AROUND: ("turn around", "turn around", "turn all the way around", "make a u-turn"),
}
START_TURN_PHRASES: tuple[str, ...] = (
    "walk to your {s}",
    "head {s}",
    "go to your {s}",
    "face {s}",
    "walk towards your {s}",
)
START_AROUND_PHRASES: tuple[str, ...] = (
    "turn around",
    "turn around",
    "spin around",
    "face the other way",
    "do a u-turn",
    "turn to face the opposite direction",
)
START_PREFIXES: tuple[str, ...] = ("first, ", "to start, ", "from where you stand, ", "okay, ")
SLIGHT_TURN_PHRASES: tuple[str, ...] = ("veer {s}", "bear {s}", "turn slightly {s}")
START_FORWARD: tuple[str, ...] = (
    "walk forward",
    "go straight ahead",
    "walk straight",
    "head forward",
)
EXIT_PHRASES: tuple[str, ...] = (
    "exit the {a}",
    "exit the {a}",
    "leave the {a}",
    "walk out of the {a}",
    "go out of the {a}",
    "step out of the {a}",
    "head out of the {a}",
)
EXIT_ROOM_PHRASES: tuple[str, ...] = ("exit the room", "leave the room", "walk out of the room")
ENTER_PHRASES: tuple[str, ...] = (
    "enter the {b}",
    "go into the {b}",
    "head into the {b}",
    "walk into the {b}",
    "step into the {b}",
    "continue into the {b}",
)
EXIT_INTO_PHRASES: tuple[str, ...] = (
    "walk out of the {a} into the {b}",
    "go from the {a} into the {b}",
    "leave the {a} and enter the {b}",
    "exit the {a} into the {b}",
    "exit the {a} and go into the {b}",
)
STRAIGHT_INTO_PHRASES: tuple[str, ...] = (
    "continue straight into the {b}",
    "go straight into the {b}",
    "keep going straight into the {b}",
)
SIDE_DOOR_PHRASES: tuple[str, ...] = (
    "go through the door on your {s}",
    "take the door on your {s}",
    "walk through the doorway on the {s}",
    "use the door to your {s}",
)
ORDINAL_DOOR_PHRASES: tuple[str, ...] = (
    "take the {o} door on your {s}",
    "go through the {o} door on the {s}",
    "head for the {o} door on your {s} and go through it",
)
DOOR_INTO_SUFFIXES: tuple[str, ...] = (" into the {b}", " and enter the {b}", " to the {b}")
SAME_ROOM_DOOR_PHRASES: tuple[str, ...] = (
    "continue through the doorway",
    "go through the next doorway",
    "keep going through the doorway",
)
BEHIND_DOOR_PHRASES: tuple[str, ...] = (
    "go through the door behind you",
    "take the door behind you",
    "turn around and go through the door",
)
AHEAD_DOOR_PHRASES: tuple[str, ...] = (
    "go through the door in front of you",
    "walk straight through the doorway",
    "go through the door ahead",
)
CORRIDOR_WALK_PHRASES: tuple[str, ...] = (
    "walk down the {r}",
    "go down the {r}",
    "follow the {r}",
    "continue down the {r}",
    "walk along the {r}",
)
ROOM_WALK_PHRASES: tuple[str, ...] = (
    "walk through the {r}",
    "cross the {r}",
    "go through the {r}",
    "continue through the {r}",
    "walk across the {r}",
)
PASS_PHRASES: tuple[str, ...] = (
    "walk past the {l}",
    "walk past the {l}",
    "pass the {l}",
    "go by the {l}",
    "continue past the {l}",
    "go past the {l}",
    "walk by the {l}",
)
TOWARD_PHRASES: tuple[str, ...] = (
    "walk toward the {l}",
    "head toward the {l}",
    "go towards the {l}",
)
OVER_PHRASES: tuple[str, ...] = ("walk across the {l}", "cross the {l}", "walk over the {l}")
SIDE_SUFFIXES: tuple[str, ...] = (" on your {s}", " on the {s}", " to your {s}")
STOP_VERBS: tuple[str, ...] = ("stop", "stop", "stop", "wait", "wait", "stand", "stop and wait")
RELATION_PHRASES: dict[str, tuple[str, ...]] = {
    NEXT_TO: ("next to", "beside", "near", "by"),
    BY: ("by", "near", "next to", "close to"),
    IN_FRONT_OF: ("in front of", "in front of", "just in front of"),
    FOOT_OF: ("at the foot of", "at the end of"),
    ON_TOP: ("on",),
}
STOP_AT_LANDMARK: tuple[str, ...] = (
    "{v} {rel} the {l}",
    "{v} {rel} the {l}",
    "{v} {rel} the {l} in the {r}",
    "{v} in the {r} {rel} the {l}",
    "{v} once you reach the {l}",
    "{v} when you get to the {l}",
)
STOP_IN_ROOM: tuple[str, ...] = (
    "{v} in the {r}",
    "{v} inside the {r}",
    "{v} once you are in the {r}",
    "{v} when you reach the {r}",
)
STOP_JUST_INSIDE: tuple[str, ...] = (
    "{v} just inside the {r}",
    "{v} as soon as you enter the {r}",
    "{v} once you enter the {r}",
    "{v} just inside the door of the {r}",
)
STOP_VAGUE: tuple[str, ...] = ("{v} there", "{v} once you are there", "{v} inside")
STOP_VAGUE_JUST_INSIDE: tuple[str, ...] = ("{v} just inside", "{v} as soon as you are inside")
STOP_NO_LAYOUT: tuple[str, ...] = ("stop", "stop there", "wait there", "stop and wait")
WALK_NO_LAYOUT: tuple[str, ...] = (
    "walk forward about {d}",
    "go straight for about {d}",
    "walk straight ahead roughly {d}",
    "move forward around {d}",
    "walk about {d}",
    "continue about {d} forward",
)
SHORT_WALK_NO_LAYOUT: tuple[str, ...] = ("walk forward a little", "take a few steps forward")
PADDING_LAYOUT: tuple[str, ...] = (
    "wait there",
    "that is your goal",
    "you should now be in the {r}",
    "stay there",
    "you will have reached the goal",
)
PADDING_NO_LAYOUT: tuple[str, ...] = (
    "wait there",
    "that is your goal",
    "you are done",
    "stay where you are",
    "you should be at the goal now",
)
JOINERS: tuple[str, ...] = (", ", " and ", ", then ", " then ", " and then ", ", and ")
ORDINALS: tuple[str, ...] = ("first", "second", "third", "fourth", "fifth")
NUMBER_WORDS: tuple[str, ...] = (
    "zero",
    "one",
    "two",
    "three",
    "four",
    "five",
    "six",
    "seven",
    "eight",
    "nine",
    "ten",
    "eleven",
    "twelve",
)


@dataclass(frozen=True)
class InstructionConfig:
    """Knobs of ``generate_instruction``; probabilities are per occasion."""

    min_words: int = 15
    """Fewest words an instruction may have (details and a closing remark are added if short)."""
    max_words: int = 60
    """Most words an instruction may have (optional parts are dropped if long)."""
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
    p_stop_room: float = 0.3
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


@dataclass(frozen=True)
class _Detail:
    """Detail switches for one rendering attempt: ``level`` 1 is verbose, 0 normal, -1 terse,
    -2 minimal."""

    level: int

    def scale(self, p: float) -> float:
        """A detail probability at this level."""
        if self.level > 0:
            return 1.0
        if self.level < 0:
            return 0.0
        return p


class _Namer:
    """Chooses a synonym once per name, so one instruction keeps calling a thing the same."""

    def __init__(self, rng: np.random.Generator) -> None:
        self._rng = rng
        self._chosen: dict[str, str] = {}

    def room(self, name: str) -> str:
        return self._pick(name, ROOM_SYNONYMS.get(name, (name,)))

    def landmark(self, name: str) -> str:
        return self._pick(name, LANDMARK_SYNONYMS.get(name, (name,)))

    def _pick(self, name: str, options: tuple[str, ...]) -> str:
        if name not in self._chosen:
            self._chosen[name] = _choice(self._rng, options)
        return self._chosen[name]


def _choice(rng: np.random.Generator, options: Sequence[str]) -> str:
    """One of ``options``, uniformly."""
    return options[int(rng.integers(len(options)))]


def _chance(rng: np.random.Generator, p: float) -> bool:
    """True with probability ``p`` (always draws, so the stream does not depend on ``p``)."""
    return bool(rng.random() < p)


def room_names(room: str) -> tuple[str, ...]:
    """Every word the generator may use for a room type (canonical name first)."""
    return tuple(dict.fromkeys(ROOM_SYNONYMS.get(room, (room,))))


def landmark_names(name: str) -> tuple[str, ...]:
    """Every word the generator may use for a landmark class, singular and plural."""
    names = LANDMARK_SYNONYMS.get(name, (name,))
    return tuple(dict.fromkeys([*names, *(_plural(n) for n in names)]))


def _plural(noun: str) -> str:
    """English plural of a furniture noun."""
    if noun.endswith("shelf"):
        return noun[:-1] + "ves"
    if noun.endswith(("ch", "sh", "s")):
        return noun + "es"
    return noun + "s"


# --------------------------------------------------------------------------------------------
# Clauses for each kind of event
# --------------------------------------------------------------------------------------------


def _turn_clause(direction: str, angle_deg: float, rng: np.random.Generator) -> str:
    """A turn in words; gentle turns sometimes become "veer left"."""
    if direction in (LEFT, RIGHT) and abs(angle_deg) < 55.0 and _chance(rng, 0.6):
        return _choice(rng, SLIGHT_TURN_PHRASES).format(s=direction)
    return _choice(rng, TURN_PHRASES[direction])


def _start_clause(
    event: StartEvent, rng: np.random.Generator, config: InstructionConfig, detail: _Detail
) -> str | None:
    """The start's turn, or "walk forward" sometimes when none is needed."""
    if event.turn == STRAIGHT:
        p = detail.scale(config.p_start_forward) if detail.level >= 0 else 0.0
        return _choice(rng, START_FORWARD) if _chance(rng, p) else None
    if event.turn == AROUND:
        return _choice(rng, START_AROUND_PHRASES)
    if _chance(rng, 0.35):
        return _choice(rng, START_TURN_PHRASES).format(s=event.turn)
    return _turn_clause(event.turn, event.angle_deg, rng)


def _door_choice(
    event: DoorEvent, rng: np.random.Generator, config: InstructionConfig, detail: _Detail
) -> str | None:
    """A door phrase that replaces the preceding turn ("the second door on your left")."""
    if event.through_door and event.side == BEHIND and event.turn_before == AROUND:
        if _chance(rng, detail.scale(config.p_door_detail)):
            return _choice(rng, BEHIND_DOOR_PHRASES)
        return None
    if not event.through_door or event.side not in (LEFT, RIGHT) or event.turn_before != event.side:
        return None
    if not _chance(rng, detail.scale(config.p_door_detail)):
        return None
    if 2 <= event.ordinal <= len(ORDINALS):
        return _choice(rng, ORDINAL_DOOR_PHRASES).format(
            o=ORDINALS[event.ordinal - 1], s=event.side
        )
    return _choice(rng, SIDE_DOOR_PHRASES).format(s=event.side)


def _transition_clause(
    event: DoorEvent,
    first: bool,
    enter_named_later: bool,
    names: _Namer,
    rng: np.random.Generator,
    config: InstructionConfig,
    detail: _Detail,
    last: bool = False,
) -> str:
    """Leaving one room for the next, naming the rooms as a person would; the goal room
    (``last``) is always named."""
    a, b = names.room(event.from_room), names.room(event.to_room)
    name_exit = _chance(
        rng, detail.scale(config.p_name_start_room if first else config.p_name_exit)
    )
    if enter_named_later:
        if first and not name_exit:
            return _choice(rng, EXIT_ROOM_PHRASES)
        return _choice(rng, EXIT_PHRASES).format(a=a)
    if name_exit and _chance(rng, detail.scale(config.p_exit_into) if not first else 0.5):
        return _choice(rng, EXIT_INTO_PHRASES).format(a=a, b=b)
    if first and name_exit:
        exit_phrase = _choice(rng, EXIT_PHRASES).format(a=a)
        if not last and _chance(rng, 0.5 if detail.level <= 0 else 0.0):
            return exit_phrase
        return exit_phrase + " and " + _enter(event, b, rng)
    if first and _chance(rng, 0.4):
        return _choice(rng, EXIT_ROOM_PHRASES) + " and " + _enter(event, b, rng)
    return _enter(event, b, rng)


def _door_transition(
    event: DoorEvent,
    door: str,
    first: bool,
    enter_named_later: bool,
    names: _Namer,
    rng: np.random.Generator,
    config: InstructionConfig,
    detail: _Detail,
) -> str:
    """A transition told by its door ("take the second door on your left into the kitchen")."""
    a, b = names.room(event.from_room), names.room(event.to_room)
    if first and event.ordinal == 1 and _chance(rng, detail.scale(config.p_name_start_room) / 2):
        exit_phrase = _choice(rng, EXIT_PHRASES).format(a=a)
        return f"{exit_phrase} through the door on your {event.side}"
    if enter_named_later:
        return door
    return door + _choice(rng, DOOR_INTO_SUFFIXES).format(b=b)


def _enter(event: DoorEvent, b: str, rng: np.random.Generator) -> str:
    """Going into room ``b``; straight on when no turn came before."""
    if event.turn_before == STRAIGHT and _chance(rng, 0.35):
        if event.through_door and event.side == AHEAD and _chance(rng, 0.5):
            return _choice(rng, AHEAD_DOOR_PHRASES) + f" into the {b}"
        return _choice(rng, STRAIGHT_INTO_PHRASES).format(b=b)
    return _choice(rng, ENTER_PHRASES).format(b=b)


def _walk_clause(event: WalkEvent, names: _Namer, rng: np.random.Generator) -> str:
    """Crossing an intermediate room."""
    options = CORRIDOR_WALK_PHRASES if event.room in CORRIDOR_ROOMS else ROOM_WALK_PHRASES
    return _choice(rng, options).format(r=names.room(event.room or ""))


def _landmark_noun(event: LandmarkEvent, names: _Namer) -> str:
    """The landmark's noun, plural when its room holds several of its class."""
    noun = names.landmark(event.name)
    return noun if event.count_in_room == 1 else _plural(noun)


def _landmark_clause(
    events: list[LandmarkEvent],
    names: _Namer,
    rng: np.random.Generator,
    config: InstructionConfig,
    detail: _Detail,
) -> str:
    """Passing one landmark, or two in a row ("walk past the bed and the dresser")."""
    first = events[0]
    noun = _landmark_noun(first, names)
    if first.side == ON:
        return _choice(rng, OVER_PHRASES).format(l=noun)
    if first.side == AHEAD:
        return _choice(rng, TOWARD_PHRASES).format(l=noun)
    text = _choice(rng, PASS_PHRASES).format(l=noun)
    if len(events) > 1:
        return text + " and the " + _landmark_noun(events[1], names)
    if first.count_in_room == 1 and _chance(rng, detail.scale(config.p_landmark_side)):
        text += _choice(rng, SIDE_SUFFIXES).format(s=first.side)
    return text


def _stop_clause(
    event: StopEvent,
    goal_room_named: bool,
    names: _Namer,
    rng: np.random.Generator,
    config: InstructionConfig,
    detail: _Detail,
) -> str:
    """The stop, naming the goal landmark and/or room so the goal can be recognised."""
    verb = _choice(rng, STOP_VERBS)
    if event.room is None:
        return _choice(rng, STOP_NO_LAYOUT)
    room = names.room(event.room)
    if event.landmark is not None:
        rel = _choice(rng, RELATION_PHRASES[event.relation or BY])
        with_room = _chance(rng, detail.scale(config.p_stop_room)) and not goal_room_named
        forms = STOP_AT_LANDMARK if with_room else None
        form = _choice(rng, forms) if forms else "{v} {rel} the {l}"
        return form.format(v=verb, rel=rel, l=names.landmark(event.landmark), r=room)
    if goal_room_named and _chance(rng, config.p_vague_stop if detail.level <= 0 else 0.0):
        vague = STOP_VAGUE_JUST_INSIDE if event.just_inside else STOP_VAGUE
        return _choice(rng, vague).format(v=verb)
    forms = STOP_JUST_INSIDE if event.just_inside else STOP_IN_ROOM
    return _choice(rng, forms).format(v=verb, r=room)


def _distance_words(length_m: float, rng: np.random.Generator, config: InstructionConfig) -> str:
    """A rounded distance: "3 meters", "three meters", "a meter"."""
    metres = max(1, int(round(length_m)))
    if metres == 1:
        return _choice(rng, ("a meter", "one meter"))
    if metres < len(NUMBER_WORDS) and _chance(rng, config.p_number_words):
        return f"{NUMBER_WORDS[metres]} meters"
    return f"{metres} meters"


# --------------------------------------------------------------------------------------------
# From events to clauses
# --------------------------------------------------------------------------------------------


def _clauses_with_layout(
    description: PathDescription,
    rng: np.random.Generator,
    config: InstructionConfig,
    detail: _Detail,
) -> list[str]:
    """Clauses of a walk through a known house, in order; the last one is the stop."""
    names = _Namer(rng)
    events = list(description.events)
    walks = _walks_to_render(events, rng, config, detail)
    mentioned = _landmarks_to_mention(events, rng, config, detail)
    clauses: list[str] = []
    pending_turn: str | None = None
    pending_dir = STRAIGHT
    first_door = True
    skip_next = False
    for i, event in enumerate(events[:-1]):
        if skip_next:
            skip_next = False
            continue
        if isinstance(event, StartEvent):
            pending_turn, pending_dir = _start_clause(event, rng, config, detail), event.turn
            if pending_turn and _may_skip_start_turn(event, events, rng, config, detail):
                pending_turn = None
        elif isinstance(event, TurnEvent) and _skip_gentle(event, rng, config, detail):
            continue
        elif isinstance(event, TurnEvent):
            again = pending_turn is not None and pending_dir == event.direction
            _flush(clauses, pending_turn)
            pending_turn = _turn_clause(event.direction, event.angle_deg, rng)
            if again and _chance(rng, 0.6):
                pending_turn += " again"
            pending_dir = event.direction
        elif isinstance(event, DoorEvent) and event.from_room == event.to_room:
            _flush(clauses, pending_turn)
            pending_turn = None
            if _chance(rng, 0.5):
                clauses.append(_choice(rng, SAME_ROOM_DOOR_PHRASES))
        elif isinstance(event, DoorEvent):
            door = _door_choice(event, rng, config, detail) if pending_turn else None
            if door is None:
                _flush(clauses, pending_turn)
            later = walks.get(event.to_room) == i
            if door:
                text = _door_transition(event, door, first_door, later, names, rng, config, detail)
            else:
                last = event is description.transitions[-1]
                text = _transition_clause(
                    event, first_door, later, names, rng, config, detail, last
                )
            clauses.append(text)
            pending_turn, first_door = None, False
        elif isinstance(event, WalkEvent):
            if walks.get(event.room or "") is not None and _walk_wanted(events, i, walks):
                _flush(clauses, pending_turn)
                pending_turn = None
                clauses.append(_walk_clause(event, names, rng))
        elif isinstance(event, LandmarkEvent) and i in mentioned:
            _flush(clauses, pending_turn)
            pending_turn = None
            group = [event]
            if i + 1 in mentioned and _pairable(event, events[i + 1]):
                group.append(events[i + 1])  # type: ignore[arg-type]
                skip_next = True
            clauses.append(_landmark_clause(group, names, rng, config, detail))
    _flush(clauses, pending_turn)
    goal_named = bool(clauses) and names.room(description.stop.room or "") in clauses[-1]
    clauses.append(_stop_clause(description.stop, goal_named, names, rng, config, detail))
    return clauses


def _skip_gentle(
    event: TurnEvent, rng: np.random.Generator, config: InstructionConfig, detail: _Detail
) -> bool:
    """Whether to leave a gentle bend unsaid, as people mostly do."""
    if abs(event.angle_deg) >= config.gentle_turn_deg or detail.level > 0:
        return False
    return _chance(rng, config.p_skip_gentle_turn)


def _may_skip_start_turn(
    event: StartEvent,
    events: list[Event],
    rng: np.random.Generator,
    config: InstructionConfig,
    detail: _Detail,
) -> bool:
    """Whether to leave the start turn unsaid, as people do when the next step (leaving the
    room, or walking past a landmark) already shows the way."""
    if event.turn == AROUND or len(events) < 3:
        return False
    follows = events[1]
    if not isinstance(follows, (DoorEvent, LandmarkEvent)):
        return False
    return _chance(rng, detail.scale(config.p_skip_start_turn))


def _pairable(first: LandmarkEvent, second: Event) -> bool:
    """Whether two landmarks can share one "walk past the A and the B" clause."""
    return (
        isinstance(second, LandmarkEvent)
        and second.room == first.room
        and first.side not in (ON, AHEAD)
        and second.side not in (ON, AHEAD)
    )


def _landmarks_to_mention(
    events: list[Event], rng: np.random.Generator, config: InstructionConfig, detail: _Detail
) -> set[int]:
    """Indices of the landmark events to mention: a few, distinctive ones first."""
    usual = int(rng.integers(0, config.max_landmarks + 1)) if config.max_landmarks > 0 else 0
    budget = {1: config.max_landmarks + 1, 0: usual, -1: min(usual, 1)}.get(detail.level, 0)
    candidates = [
        i
        for i, e in enumerate(events)
        if isinstance(e, LandmarkEvent)
        and _chance(rng, 1.0 if detail.level > 0 else config.p_landmark)
    ]
    order = rng.permutation(len(candidates))
    ranked = sorted(
        (candidates[k] for k in order),
        key=lambda i: events[i].count_in_room != 1,  # type: ignore[union-attr]
    )
    return set(ranked[:budget])


def _flush(clauses: list[str], pending: str | None) -> None:
    """Append a pending turn clause, if any."""
    if pending:
        clauses.append(pending)


def _walks_to_render(
    events: list[Event], rng: np.random.Generator, config: InstructionConfig, detail: _Detail
) -> dict[str, int]:
    """Rooms whose crossing is described, mapped to the index of the door event entering them."""
    chosen: dict[str, int] = {}
    for i, event in enumerate(events):
        if not isinstance(event, DoorEvent):
            continue
        walk = _next_walk(events, i)
        if (
            isinstance(walk, WalkEvent)
            and walk.room == event.to_room
            and _chance(rng, detail.scale(config.p_walk_through))
        ):
            chosen[event.to_room] = i
    return chosen


def _next_walk(events: list[Event], i: int) -> WalkEvent | None:
    """The walk event after event ``i`` and before the next door or the stop, if any."""
    for event in events[i + 1 :]:
        if isinstance(event, (DoorEvent, StopEvent)):
            return None
        if isinstance(event, WalkEvent):
            return event
    return None


def _walk_wanted(events: list[Event], i: int, walks: dict[str, int]) -> bool:
    """Whether the walk event ``i`` belongs to the door event recorded for its room."""
    event = events[i]
    door_i = walks.get(event.room or "")
    if door_i is None or door_i > i:
        return False
    between = events[door_i + 1 : i]
    return not any(isinstance(e, DoorEvent) for e in between)


def _clauses_without_layout(
    description: PathDescription,
    rng: np.random.Generator,
    config: InstructionConfig,
    detail: _Detail,
) -> list[str]:
    """Clauses of a walk with no known rooms: turns and rounded distances."""
    clauses: list[str] = []
    last_turn = description.start.turn
    for event in description.events:
        if isinstance(event, StartEvent):
            clause = _start_clause(event, rng, config, _Detail(-1))
            if clause:
                clauses.append(clause)
        elif isinstance(event, TurnEvent):
            clause = _turn_clause(event.direction, event.angle_deg, rng)
            again = event.direction == last_turn and _chance(rng, 0.5)
            clauses.append(clause + " again" if again else clause)
            last_turn = event.direction
        elif isinstance(event, WalkEvent):
            if event.length_m < 0.25:
                continue
            if event.length_m < 0.75:
                clauses.append(_choice(rng, SHORT_WALK_NO_LAYOUT))
            else:
                dist = _distance_words(event.length_m, rng, config)
                clauses.append(_choice(rng, WALK_NO_LAYOUT).format(d=dist))
        elif isinstance(event, StopEvent):
            clauses.append(_choice(rng, STOP_NO_LAYOUT))
    return clauses


# --------------------------------------------------------------------------------------------
# From clauses to text
# --------------------------------------------------------------------------------------------


def _omit_middle(clauses: list[str], rng: np.random.Generator, keep: tuple[str, ...]) -> list[str]:
    """Drop one clause that is neither the first, the last, nor names any of ``keep``."""
    candidates = [k for k in range(1, len(clauses) - 1) if not any(w in clauses[k] for w in keep)]
    if not candidates:
        return clauses
    drop = candidates[int(rng.integers(len(candidates)))]
    return clauses[:drop] + clauses[drop + 1 :]


def _join(clauses: list[str], rng: np.random.Generator, config: InstructionConfig) -> str:
    """Clauses grouped into sentences with varied joins, capitalised and punctuated."""
    sentences: list[str] = []
    current: list[str] = []
    for clause in clauses:
        if (
            current
            and len(current) < config.max_clauses_per_sentence
            and _chance(rng, config.p_continue_sentence)
        ):
            current.append(_choice(rng, config.joiners) + clause)
        else:
            if current:
                sentences.append("".join(current))
            current = [clause]
    if current:
        sentences.append("".join(current))
    if _chance(rng, config.p_start_prefix):
        sentences[0] = _choice(rng, START_PREFIXES) + sentences[0]
    text = ". ".join(s[0].upper() + s[1:] for s in sentences) + "."
    return _sloppy(text, rng, config)


def _sloppy(text: str, rng: np.random.Generator, config: InstructionConfig) -> str:
    """Now and then drop the final period or the first capital, as people do."""
    if not _chance(rng, config.p_sloppy):
        return text
    if _chance(rng, 0.5):
        return text[:-1]
    return text[0].lower() + text[1:]


def _word_count(text: str) -> int:
    return len(text.split())


def _pad(
    text: str, description: PathDescription, rng: np.random.Generator, config: InstructionConfig
) -> str:
    """Add closing remarks (true of any walk) until ``min_words`` is reached."""
    room = description.stop.room
    options = list(PADDING_LAYOUT if room else PADDING_NO_LAYOUT)
    rng.shuffle(options)
    base = text.rstrip(".")
    for remark in options:
        if _word_count(base) >= config.min_words:
            break
        remark = remark.format(r=room_names(room)[0] if room else "")
        base += ". " + remark[0].upper() + remark[1:]
    return base + "."


def _attempt(
    description: PathDescription,
    rng: np.random.Generator,
    config: InstructionConfig,
    level: int,
) -> str:
    """One rendering of the description at a detail level."""
    detail = _Detail(level)
    if description.has_layout:
        clauses = _clauses_with_layout(description, rng, config, detail)
    else:
        clauses = _clauses_without_layout(description, rng, config, detail)
    omit = description.has_layout and level == 0 and len(clauses) > 2
    if omit and _chance(rng, config.p_omit_middle):
        goal = description.stop.room
        clauses = _omit_middle(clauses, rng, room_names(goal) if goal else ())
    text = _join(clauses, rng, config)
    while level <= -2 and len(clauses) > 2 and _word_count(text) > config.max_words:
        middle = len(clauses) // 2
        clauses = clauses[:middle] + clauses[middle + 1 :]
        text = _join(clauses, rng, config)
    return text


def generate_instruction(
    description: PathDescription,
    rng: np.random.Generator,
    config: InstructionConfig | None = None,
) -> str:
    """An English instruction for the described walk, ``min_words``..``max_words`` words."""
    config = config or InstructionConfig()
    text = ""
    for level in (0, 0, -1, -2):
        text = _attempt(description, rng, config, level)
        if _word_count(text) <= config.max_words:
            break
    if _word_count(text) < config.min_words:
        for _ in range(2):
            longer = _attempt(description, rng, config, 1)
            if config.min_words <= _word_count(longer) <= config.max_words:
                return longer
            if _word_count(text) < _word_count(longer) <= config.max_words:
                text = longer
        text = _pad(text, description, rng, config)
    return text
