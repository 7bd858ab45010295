"""The clauses of an instruction, one kind of step at a time (``data/instructions.py`` puts
them in order): the start turn, turns, doors and room transitions, walks through rooms, landmarks
passed and the stop. Each draws its phrasing from ``data/instruction_phrases.py`` and names
things through a ``Namer`` (``data/instruction_names.py``), so it only says what the
description holds.
"""

from __future__ import annotations

import numpy as np

from .instruction_config import InstructionConfig
from .instruction_names import (
    Detail,
    Namer,
    chance,
    choice,
)
from .instruction_phrases import (
    ACROSS_PHRASES,
    AHEAD_DOOR_PHRASES,
    BEHIND_DOOR_PHRASES,
    CORRIDOR_ROOMS,
    CORRIDOR_WALK_PHRASES,
    DOOR_INTO_SUFFIXES,
    END_DOOR_PHRASES,
    ENTER_PHRASES,
    EXIT_INTO_PHRASES,
    EXIT_PHRASES,
    EXIT_ROOM_PHRASES,
    FIRST_DOOR_PHRASES,
    IMMEDIATE_TURN_PHRASES,
    NUMBER_WORDS,
    ORDINAL_DOOR_PHRASES,
    ORDINALS,
    OVER_PHRASES,
    PASS_PHRASES,
    RELATION_PHRASES,
    RIGHT_ANGLE_PHRASES,
    ROOM_WALK_PHRASES,
    SHARP_TURN_PHRASES,
    SIDE_DOOR_PHRASES,
    SIDE_PASS_PHRASES,
    SIDE_SUFFIXES,
    SKIP_DOOR_PHRASES,
    SLIGHT_TURN_PHRASES,
    START_AROUND_PHRASES,
    START_FORWARD,
    START_TURN_PHRASES,
    STOP_AT_END,
    STOP_AT_LANDMARK,
    STOP_BETWEEN,
    STOP_HALFWAY,
    STOP_IN_MIDDLE,
    STOP_IN_ROOM,
    STOP_JUST_INSIDE,
    STOP_NO_LAYOUT,
    STOP_VAGUE,
    STOP_VAGUE_JUST_INSIDE,
    STOP_VERBS,
    STRAIGHT_INTO_PHRASES,
    TO_END_PHRASES,
    TOWARD_PHRASES,
    TURN_PHRASES,
)
from .path_events import (
    AHEAD,
    AROUND,
    BEHIND,
    BY,
    LEFT,
    ON,
    RIGHT,
    STRAIGHT,
    DoorEvent,
    LandmarkEvent,
    RoomDetail,
    StartEvent,
    StopEvent,
    WalkEvent,
)


def turn_clause(
    direction: str, angle_deg: float, rng: np.random.Generator, config: InstructionConfig
) -> str:
    """A turn in words; gentle turns sometimes become "veer left", sharp ones "a sharp left"."""
    if direction in (LEFT, RIGHT) and abs(angle_deg) < 55.0 and chance(rng, 0.6):
        return choice(rng, SLIGHT_TURN_PHRASES).format(s=direction)
    if direction in (LEFT, RIGHT) and abs(angle_deg) >= config.sharp_turn_deg and chance(rng, 0.4):
        return choice(rng, SHARP_TURN_PHRASES).format(s=direction)
    if direction in (LEFT, RIGHT) and 80.0 <= abs(angle_deg) <= 100.0 and chance(rng, 0.06):
        return choice(rng, RIGHT_ANGLE_PHRASES).format(s=direction)
    return choice(rng, TURN_PHRASES[direction])


def immediate_turn_clause(direction: str, rng: np.random.Generator) -> str:
    """A turn made right after going through a door ("take an immediate left")."""
    return choice(rng, IMMEDIATE_TURN_PHRASES).format(s=direction)


def start_clause(
    event: StartEvent, rng: np.random.Generator, config: InstructionConfig, detail: Detail
) -> str | None:
    """The start's turn, or "walk forward" sometimes when none is needed."""
    if event.turn == STRAIGHT:
        p = detail.scale(config.p_start_forward) if detail.level >= 0 else 0.0
        return choice(rng, START_FORWARD) if chance(rng, p) else None
    if event.turn == AROUND:
        return choice(rng, START_AROUND_PHRASES)
    if chance(rng, 0.35):
        return choice(rng, START_TURN_PHRASES).format(s=event.turn)
    return turn_clause(event.turn, event.angle_deg, rng, config)


def door_choice(
    event: DoorEvent, rng: np.random.Generator, config: InstructionConfig, detail: Detail
) -> str | None:
    """A door phrase that replaces the preceding turn ("the second door on your left")."""
    if event.through_door and event.side == BEHIND and event.turn_before == AROUND:
        if chance(rng, detail.scale(config.p_door_detail)):
            return choice(rng, BEHIND_DOOR_PHRASES)
        return None
    if not event.through_door or event.side not in (LEFT, RIGHT) or event.turn_before != event.side:
        return None
    if not chance(rng, detail.scale(config.p_door_detail)):
        return None
    if 2 <= event.ordinal <= len(ORDINALS):
        ordinal, before = ORDINALS[event.ordinal - 1], event.ordinal - 1
        if chance(rng, 0.25):
            skipped = "first door" if before == 1 else f"first {NUMBER_WORDS[before]} doors"
            return choice(rng, SKIP_DOOR_PHRASES).format(k=skipped, o=ordinal, s=event.side)
        return choice(rng, ORDINAL_DOOR_PHRASES).format(o=ordinal, s=event.side)
    options = FIRST_DOOR_PHRASES + SIDE_DOOR_PHRASES if event.ordinal == 1 else SIDE_DOOR_PHRASES
    return choice(rng, options).format(s=event.side)


def transition_clause(
    event: DoorEvent,
    from_detail: RoomDetail | None,
    first: bool,
    enter_named_later: bool,
    names: Namer,
    rng: np.random.Generator,
    config: InstructionConfig,
    detail: Detail,
    last: bool = False,
) -> str:
    """Leaving one room for the next, naming the rooms as a person would; the goal room
    (``last``) is always named."""

    def a() -> str:
        return names.room_phrase(event.from_room, from_detail)

    def b() -> str:
        return names.room_phrase(event.to_room, event.to_detail)

    name_exit = chance(rng, detail.scale(config.p_name_start_room if first else config.p_name_exit))
    if enter_named_later:
        if first and not name_exit:
            return choice(rng, EXIT_ROOM_PHRASES)
        return choice(rng, EXIT_PHRASES).format(a=a())
    if name_exit and chance(rng, detail.scale(config.p_exit_into) if not first else 0.5):
        return choice(rng, EXIT_INTO_PHRASES).format(a=a(), b=b())
    if first and name_exit:
        exit_phrase = choice(rng, EXIT_PHRASES).format(a=a())
        if not last and chance(rng, 0.5 if detail.level <= 0 else 0.0):
            return exit_phrase
        return exit_phrase + " and " + _enter(event, b(), rng)
    if first and chance(rng, 0.3):
        return choice(rng, EXIT_ROOM_PHRASES) + " and " + _enter(event, b(), rng)
    return _enter(event, b(), rng)


def door_transition(
    event: DoorEvent,
    from_detail: RoomDetail | None,
    door: str,
    first: bool,
    enter_named_later: bool,
    names: Namer,
    rng: np.random.Generator,
    config: InstructionConfig,
    detail: Detail,
) -> str:
    """A transition told by its door ("take the second door on your left into the kitchen")."""
    if first and event.ordinal == 1 and chance(rng, detail.scale(config.p_name_start_room) / 2):
        a = names.room_phrase(event.from_room, from_detail)
        exit_phrase = choice(rng, EXIT_PHRASES).format(a=a)
        return f"{exit_phrase} through the door on your {event.side}"
    return _into(door, event, enter_named_later, names, rng)


def _into(
    door: str, event: DoorEvent, enter_named_later: bool, names: Namer, rng: np.random.Generator
) -> str:
    """A door phrase followed by the room it leads into, unless that is named later."""
    if enter_named_later:
        return door
    b = names.room_phrase(event.to_room, event.to_detail)
    return door + choice(rng, DOOR_INTO_SUFFIXES).format(b=b)


def end_door_transition(
    event: DoorEvent,
    from_detail: RoomDetail | None,
    enter_named_later: bool,
    names: Namer,
    rng: np.random.Generator,
) -> str:
    """Taking the door at the end of an elongated room ("the door at the end of the hall")."""
    a = names.room_phrase(event.from_room, from_detail)
    return _into(choice(rng, END_DOOR_PHRASES).format(a=a), event, enter_named_later, names, rng)


def _enter(event: DoorEvent, b: str, rng: np.random.Generator) -> str:
    """Going into room ``b``; straight on when no turn came before."""
    if event.turn_before == STRAIGHT and chance(rng, 0.35):
        if event.through_door and event.side == AHEAD and chance(rng, 0.5):
            return choice(rng, AHEAD_DOOR_PHRASES) + f" into the {b}"
        return choice(rng, STRAIGHT_INTO_PHRASES).format(b=b)
    return choice(rng, ENTER_PHRASES).format(b=b)


def walk_clause(event: WalkEvent, names: Namer, rng: np.random.Generator) -> str:
    """Crossing an intermediate room."""
    options = CORRIDOR_WALK_PHRASES if event.room in CORRIDOR_ROOMS else ROOM_WALK_PHRASES
    return choice(rng, options).format(r=names.room_phrase(event.room or "", event.room_detail))


def _landmark_noun(event: LandmarkEvent, names: Namer) -> str:
    """The landmark's noun phrase, plural when its room holds several of its class."""
    return names.landmark_phrase(event.name, event.detail, plural_form=event.count_in_room != 1)


def landmark_clause(
    events: list[LandmarkEvent],
    names: Namer,
    rng: np.random.Generator,
    config: InstructionConfig,
    detail: Detail,
) -> str:
    """Passing one landmark, or two in a row ("walk past the bed and the dresser")."""
    first = events[0]
    noun = _landmark_noun(first, names)
    if first.side == ON:
        return choice(rng, OVER_PHRASES).format(l=noun)
    if first.side == AHEAD:
        return choice(rng, TOWARD_PHRASES).format(l=noun)
    if len(events) > 1:
        text = choice(rng, PASS_PHRASES).format(l=noun)
        return text + " and the " + _landmark_noun(events[1], names)
    if first.count_in_room == 1 and chance(rng, detail.scale(config.p_landmark_side)):
        if chance(rng, 0.5):
            return choice(rng, SIDE_PASS_PHRASES).format(l=noun, s=first.side)
        return choice(rng, PASS_PHRASES).format(l=noun) + choice(rng, SIDE_SUFFIXES).format(
            s=first.side
        )
    return choice(rng, PASS_PHRASES).format(l=noun)


def stop_clause(
    event: StopEvent,
    goal_room_named: bool,
    names: Namer,
    rng: np.random.Generator,
    config: InstructionConfig,
    detail: Detail,
) -> str:
    """The stop, naming the goal landmark and/or room so the goal can be recognised, and now
    and then where the goal is in its room (at its end, across it, between two landmarks)."""
    verb = choice(rng, STOP_VERBS)
    if event.room is None:
        return choice(rng, STOP_NO_LAYOUT)
    room = names.room_phrase(event.room, event.room_detail)
    between = event.between
    if (
        between is not None
        and chance(rng, detail.boost(config.p_between))
        and (goal_room_named or event.landmark in between)
    ):
        first, second = (names.landmark_phrase(n, None) for n in between)
        return choice(rng, STOP_BETWEEN).format(v=verb, l=first, m=second)
    if event.in_middle and chance(rng, detail.boost(config.p_middle)):
        shape = event.room_detail.shape if event.room_detail else None
        forms = STOP_HALFWAY if shape is not None else STOP_IN_MIDDLE
        return choice(rng, forms).format(v=verb, r=room)
    at_end = event.at_room_end and chance(rng, detail.boost(config.p_room_end))
    if at_end and event.landmark is None:
        return choice(rng, STOP_AT_END).format(v=verb, r=room)
    template = ""
    if at_end:
        template = choice(rng, TO_END_PHRASES)
    elif event.across_room and chance(rng, detail.boost(config.p_across)):
        template = choice(rng, ACROSS_PHRASES)
    prefix = template.format(r=room) + " and " if template else ""
    goal_room_named = goal_room_named or "{r}" in template
    if event.landmark is not None:
        rel = choice(rng, RELATION_PHRASES[event.relation or BY])
        with_room = chance(rng, detail.scale(config.p_stop_room)) and not goal_room_named
        forms = STOP_AT_LANDMARK if with_room and not prefix else None
        form = choice(rng, forms) if forms else "{v} {rel} the {l}"
        landmark = names.landmark_phrase(event.landmark, event.landmark_detail)
        text = form.format(v=verb, rel=rel, l=landmark, r=room)
        return prefix + text.replace(" corner in the ", " corner of the ")
    if prefix:
        return prefix + (
            verb if goal_room_named else choice(rng, STOP_IN_ROOM).format(v=verb, r=room)
        )
    if goal_room_named and chance(rng, config.p_vague_stop if detail.level <= 0 else 0.0):
        vague = STOP_VAGUE_JUST_INSIDE if event.just_inside else STOP_VAGUE
        return choice(rng, vague).format(v=verb)
    forms = STOP_JUST_INSIDE if event.just_inside else STOP_IN_ROOM
    return choice(rng, forms).format(v=verb, r=room)


def distance_words(length_m: float, rng: np.random.Generator, config: InstructionConfig) -> str:
    """A rounded distance: "3 meters", "three meters", "a meter"."""
    metres = max(1, int(round(length_m)))
    if metres == 1:
        return choice(rng, ("a meter", "one meter"))
    if metres < len(NUMBER_WORDS) and chance(rng, config.p_number_words):
        return f"{NUMBER_WORDS[metres]} meters"
    return f"{metres} meters"
