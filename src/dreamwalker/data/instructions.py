"""English navigation instructions in the style of R2R, generated from a ``PathDescription``.

``generate_instruction(description, rng, config)`` turns the language-free events of
``data/path_description.py`` into one instruction: several phrasings per kind of step (leaving a
room, entering one, turning, passing a landmark, stopping), optional details (which side a
landmark or door is on, "the second door", the room being left), grounded descriptors drawn now
and then (a landmark's colour, material, size or corner; a room's floor, size, shape or paint;
"at the end of the hallway", "between the bed and the dresser", "across the room", "the door at
the end of the hallway"), occasional omissions of a middle step, and varied sentence joins. It
names only rooms and landmarks that the description holds, and only details it holds, so every
named thing is on the path or at the goal and every descriptor is true; it never states
coordinates. The result has ``min_words`` to ``max_words`` words: details are dropped when it is
too long, added when short.

Phrase tables live in ``data/instruction_phrases.py``, naming (synonyms and descriptors) in
``data/instruction_names.py``, the knobs (``InstructionConfig``, importable from here too) in
``data/instruction_config.py``. All choices come from the ``numpy.random.Generator`` passed in, so
a fixed seed gives a fixed text.
"""

from __future__ import annotations

import numpy as np

from .instruction_clauses import (
    distance_words,
    door_choice,
    door_transition,
    end_door_transition,
    immediate_turn_clause,
    landmark_clause,
    start_clause,
    stop_clause,
    transition_clause,
    turn_clause,
    walk_clause,
)
from .instruction_config import InstructionConfig as InstructionConfig
from .instruction_names import (
    Detail,
    Namer,
    chance,
    choice,
    landmark_names,  # noqa: F401 (re-exported: part of this module's interface)
    room_names,
)
from .instruction_phrases import (
    AGAIN_SUFFIXES,
    PADDING_LAYOUT,
    PADDING_NO_LAYOUT,
    SAME_ROOM_DOOR_PHRASES,
    SENTENCE_OPENERS,
    SHORT_WALK_NO_LAYOUT,
    START_PREFIXES,
    STOP_NO_LAYOUT,
    WALK_NO_LAYOUT,
)
from .path_events import (
    AHEAD,
    AROUND,
    LEFT,
    ON,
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

# --------------------------------------------------------------------------------------------
# From events to clauses
# --------------------------------------------------------------------------------------------


def _clauses_with_layout(
    description: PathDescription,
    rng: np.random.Generator,
    config: InstructionConfig,
    detail: Detail,
) -> list[str]:
    """Clauses of a walk through a known house, in order; the last one is the stop."""
    names = Namer(rng, config, detail)
    events = list(description.events)
    here = description.start.room_detail  # details of the room being walked through
    last_door_m = -1e9  # arc position of the last door gone through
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
            pending_turn, pending_dir = start_clause(event, rng, config, detail), event.turn
            if pending_turn and _may_skip_start_turn(event, events, rng, config, detail):
                pending_turn = None
        elif isinstance(event, TurnEvent) and _skip_gentle(event, rng, config, detail):
            continue
        elif isinstance(event, TurnEvent):
            again = pending_turn is not None and pending_dir == event.direction
            _flush(clauses, pending_turn)
            pending_turn = turn_clause(event.direction, event.angle_deg, rng, config)
            just_through = 0.0 <= event.at_m - last_door_m <= config.immediate_turn_m
            if just_through and event.direction in (LEFT, RIGHT):
                if chance(rng, detail.scale(config.p_immediate_turn)):
                    pending_turn, again = immediate_turn_clause(event.direction, rng), False
            if again and chance(rng, 0.6):
                pending_turn += choice(rng, AGAIN_SUFFIXES)
            pending_dir = event.direction
        elif isinstance(event, DoorEvent) and event.from_room == event.to_room:
            _flush(clauses, pending_turn)
            pending_turn = None
            if chance(rng, 0.5):
                clauses.append(choice(rng, SAME_ROOM_DOOR_PHRASES))
        elif isinstance(event, DoorEvent):
            at_end = event.at_end_of_room and chance(rng, detail.boost(config.p_door_at_end))
            door = door_choice(event, rng, config, detail) if pending_turn and not at_end else None
            if door is None:
                _flush(clauses, pending_turn)
            later = walks.get(event.to_room) == i
            if at_end:
                text = end_door_transition(event, here, later, names, rng)
            elif door:
                text = door_transition(
                    event, here, door, first_door, later, names, rng, config, detail
                )
            else:
                last = event is description.transitions[-1]
                text = transition_clause(
                    event, here, first_door, later, names, rng, config, detail, last
                )
            clauses.append(text)
            pending_turn, first_door, here = None, False, event.to_detail
            last_door_m = event.at_m if event.through_door else -1e9
        elif isinstance(event, WalkEvent):
            if walks.get(event.room or "") is not None and _walk_wanted(events, i, walks):
                _flush(clauses, pending_turn)
                pending_turn = None
                clauses.append(walk_clause(event, names, rng))
        elif isinstance(event, LandmarkEvent) and i in mentioned:
            _flush(clauses, pending_turn)
            pending_turn = None
            group = [event]
            if i + 1 in mentioned and _pairable(event, events[i + 1]):
                group.append(events[i + 1])  # type: ignore[arg-type]
                skip_next = True
            clauses.append(landmark_clause(group, names, rng, config, detail))
    _flush(clauses, pending_turn)
    goal_named = bool(clauses) and names.room(description.stop.room or "") in clauses[-1]
    clauses.append(stop_clause(description.stop, goal_named, names, rng, config, detail))
    return clauses


def _skip_gentle(
    event: TurnEvent, rng: np.random.Generator, config: InstructionConfig, detail: Detail
) -> bool:
    """Whether to leave a gentle bend unsaid, as people mostly do."""
    if abs(event.angle_deg) >= config.gentle_turn_deg or detail.level > 0:
        return False
    return chance(rng, config.p_skip_gentle_turn)


def _may_skip_start_turn(
    event: StartEvent,
    events: list[Event],
    rng: np.random.Generator,
    config: InstructionConfig,
    detail: Detail,
) -> bool:
    """Whether to leave the start turn unsaid, as people do when the next step (leaving the
    room, or walking past a landmark) already shows the way."""
    if event.turn == AROUND or len(events) < 3:
        return False
    follows = events[1]
    if not isinstance(follows, (DoorEvent, LandmarkEvent)):
        return False
    return chance(rng, detail.scale(config.p_skip_start_turn))


def _pairable(first: LandmarkEvent, second: Event) -> bool:
    """Whether two landmarks can share one "walk past the A and the B" clause."""
    return (
        isinstance(second, LandmarkEvent)
        and second.room == first.room
        and first.side not in (ON, AHEAD)
        and second.side not in (ON, AHEAD)
    )


def _landmarks_to_mention(
    events: list[Event], rng: np.random.Generator, config: InstructionConfig, detail: Detail
) -> set[int]:
    """Indices of the landmark events to mention: a few, distinctive ones first."""
    usual = int(rng.integers(0, config.max_landmarks + 1)) if config.max_landmarks > 0 else 0
    budget = {1: config.max_landmarks + 1, 0: usual, -1: min(usual, 1)}.get(detail.level, 0)
    candidates = [
        i
        for i, e in enumerate(events)
        if isinstance(e, LandmarkEvent)
        and chance(rng, 1.0 if detail.level > 0 else config.p_landmark)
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
    events: list[Event], rng: np.random.Generator, config: InstructionConfig, detail: Detail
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
            and chance(rng, detail.scale(config.p_walk_through))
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
    detail: Detail,
) -> list[str]:
    """Clauses of a walk with no known rooms: turns and rounded distances."""
    clauses: list[str] = []
    last_turn = description.start.turn
    for event in description.events:
        if isinstance(event, StartEvent):
            clause = start_clause(event, rng, config, Detail(-1))
            if clause:
                clauses.append(clause)
        elif isinstance(event, TurnEvent):
            clause = turn_clause(event.direction, event.angle_deg, rng, config)
            again = event.direction == last_turn and chance(rng, 0.5)
            clauses.append(clause + " again" if again else clause)
            last_turn = event.direction
        elif isinstance(event, WalkEvent):
            if event.length_m < 0.25:
                continue
            if event.length_m < 0.75:
                clauses.append(choice(rng, SHORT_WALK_NO_LAYOUT))
            else:
                dist = distance_words(event.length_m, rng, config)
                clauses.append(choice(rng, WALK_NO_LAYOUT).format(d=dist))
        elif isinstance(event, StopEvent):
            clauses.append(choice(rng, STOP_NO_LAYOUT))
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
            and chance(rng, config.p_continue_sentence)
        ):
            current.append(choice(rng, config.joiners) + clause)
        else:
            if current:
                sentences.append("".join(current))
                if chance(rng, config.p_sentence_opener):
                    clause = choice(rng, SENTENCE_OPENERS) + clause
            current = [clause]
    if current:
        sentences.append("".join(current))
    if chance(rng, config.p_start_prefix):
        sentences[0] = choice(rng, START_PREFIXES) + sentences[0]
    text = ". ".join(s[0].upper() + s[1:] for s in sentences) + "."
    return _sloppy(text, rng, config)


def _sloppy(text: str, rng: np.random.Generator, config: InstructionConfig) -> str:
    """Now and then drop the final period or the first capital, as people do."""
    if not chance(rng, config.p_sloppy):
        return text
    if chance(rng, 0.5):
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
    detail = Detail(level)
    if description.has_layout:
        clauses = _clauses_with_layout(description, rng, config, detail)
    else:
        clauses = _clauses_without_layout(description, rng, config, detail)
    omit = description.has_layout and level == 0 and len(clauses) > 2
    if omit and chance(rng, config.p_omit_middle):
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
    text = _attempt(description, rng, config, 0)
    if _word_count(text) > min(config.soft_max_words, config.max_words):
        # People rarely write this much: draw once more and keep the shorter one.
        other = _attempt(description, rng, config, 0)
        if _word_count(other) < _word_count(text):
            text = other
    for level in (-1, -2):
        if _word_count(text) <= config.max_words:
            break
        text = _attempt(description, rng, config, level)
    if _word_count(text) < config.min_words:
        for _ in range(2):
            longer = _attempt(description, rng, config, 1)
            if config.min_words <= _word_count(longer) <= config.max_words:
                return longer
            if _word_count(text) < _word_count(longer) <= config.max_words:
                text = longer
        text = _pad(text, description, rng, config)
    return text
