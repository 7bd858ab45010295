"""Tests of the path description and the instruction generator (data/path_description.py,
data/instructions.py) on a small hand-made house."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from dreamwalker.data.color_names import COLOR_NAMES, color_name, color_words
from dreamwalker.data.instruction_names import landmark_color_words
from dreamwalker.data.instructions import (
    InstructionConfig,
    generate_instruction,
    landmark_names,
    room_names,
)
from dreamwalker.data.path_description import (
    AHEAD,
    AROUND,
    FOOT_OF,
    IN_FRONT_OF,
    LEFT,
    RIGHT,
    STRAIGHT,
    PathDescription,
    TurnEvent,
    WalkEvent,
    describe_path,
    describe_path_without_layout,
)
from dreamwalker.data.path_events import NARROW, STRIPED, WOODEN, LandmarkDetail, RoomDetail
from dreamwalker.world.house import build_house
from dreamwalker.world.layout import Box, Door, Furniture, HouseLayout, Room
from dreamwalker.world.semantics import (
    ROOM_TYPE_BY_NAME,
    SEMANTIC_CLASSES,
    FloorKind,
    Material,
    class_id,
)

# Facing +x in the Habitat frame (forward = (-sin h, -cos h) in x, z).
FACING_PLUS_X = -math.pi / 2


def _room(index: int, type_name: str, x0: float, z0: float, x1: float, z1: float) -> Room:
    return Room(
        index, ROOM_TYPE_BY_NAME[type_name].id, x0, z0, x1, z1, (200, 200, 200), FloorKind.WOOD
    )


def _furniture(name: str, room: int, footprint: tuple[float, float, float, float]) -> Furniture:
    return Furniture(class_id(name), room, footprint, 0.8, ())


@pytest.fixture(scope="module")
def layout() -> HouseLayout:
    """Bedroom (west) -> hallway (running along +x) -> kitchen (north of the hallway's east end),
    with a bathroom door on the hallway's north wall before the kitchen door."""
    rooms = (
        _room(0, "bedroom", 0.0, 0.0, 4.0, 4.0),
        _room(1, "hallway", 4.0, 1.5, 11.0, 3.5),
        _room(2, "kitchen", 7.0, -2.5, 11.0, 1.5),
        _room(3, "bathroom", 4.5, -1.0, 7.0, 1.5),
    )
    doors = (
        Door((4.0, 2.5), "z", 0.9, 2.0, (0, 1)),
        Door((9.0, 1.5), "x", 0.9, 2.0, (1, 2)),
        Door((5.5, 1.5), "x", 0.9, 2.0, (1, 3)),
    )
    furniture = (
        _furniture("bed", 0, (0.2, 1.0, 2.2, 3.0)),
        _furniture("nightstand", 0, (0.2, 0.3, 0.6, 0.8)),
        _furniture("plant", 1, (6.0, 3.0, 6.4, 3.4)),
        _furniture("fridge", 2, (8.5, -2.5, 9.5, -1.8)),
        _furniture("chair", 2, (10.0, 0.0, 10.5, 0.5)),
        _furniture("chair", 2, (10.0, -1.0, 10.5, -0.5)),
        _furniture("toilet", 3, (5.0, -1.0, 5.5, -0.4)),
    )
    return HouseLayout(0, rooms, doors, (), furniture, 2.5, 0.1)


def dense(corners: list[tuple[float, float]], step: float = 0.25) -> np.ndarray:
    """A polyline through ``corners`` sampled every ``step`` metres."""
    out = [np.asarray(corners[0], dtype=float)]
    for a, b in zip(corners[:-1], corners[1:], strict=True):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        out.extend(a + (b - a) * k / n for k in range(1, n + 1))
    return np.array(out)


@pytest.fixture(scope="module")
def forward_path() -> np.ndarray:
    """Bedroom -> east along the hallway -> left (north) into the kitchen, to the fridge."""
    return dense([(2.5, 2.5), (9.0, 2.5), (9.0, -1.0)])


@pytest.fixture(scope="module")
def forward(layout: HouseLayout, forward_path: np.ndarray) -> PathDescription:
    return describe_path(layout, forward_path, start_heading_rad=0.0)


@pytest.fixture(scope="module")
def backward(layout: HouseLayout) -> PathDescription:
    """Kitchen (facing the fridge) -> hallway -> west into the bedroom, to the foot of the bed."""
    return describe_path(layout, dense([(9.0, -1.0), (9.0, 2.5), (3.0, 2.5)]), 0.0)


# ------------------------------------------------------------------------------------------
# Path description
# ------------------------------------------------------------------------------------------


def test_room_sequence(forward: PathDescription, backward: PathDescription) -> None:
    assert forward.rooms == ("bedroom", "hallway", "kitchen")
    assert backward.rooms == ("kitchen", "hallway", "bedroom")
    assert forward.length_m == pytest.approx(10.0)


def test_initial_turn_follows_the_heading_convention(
    layout: HouseLayout, forward_path: np.ndarray
) -> None:
    # The path first goes along +x. Facing -z (heading 0), +x is to the right.
    assert describe_path(layout, forward_path, 0.0).start.turn == RIGHT
    assert describe_path(layout, forward_path, FACING_PLUS_X).start.turn == STRAIGHT
    assert describe_path(layout, forward_path, math.pi).start.turn == LEFT
    assert describe_path(layout, forward_path, math.pi / 2).start.turn == AROUND


def test_left_turn_before_the_kitchen_door(forward: PathDescription) -> None:
    turns = forward.turns
    assert [t.direction for t in turns] == [LEFT]
    assert turns[0].room == "hallway"
    exit_bedroom, enter_kitchen = forward.transitions
    assert (exit_bedroom.from_room, exit_bedroom.to_room) == ("bedroom", "hallway")
    assert exit_bedroom.turn_before == RIGHT  # the start turn
    assert (enter_kitchen.from_room, enter_kitchen.to_room) == ("hallway", "kitchen")
    assert enter_kitchen.turn_before == LEFT
    assert enter_kitchen.side == LEFT
    # The bathroom door on the same (left) side comes first.
    assert enter_kitchen.ordinal == 2


def test_right_turn_on_the_way_back(backward: PathDescription) -> None:
    assert backward.start.turn == AROUND
    assert [t.direction for t in backward.turns] == [RIGHT]
    leave_kitchen, enter_bedroom = backward.transitions
    assert leave_kitchen.turn_before == AROUND  # the start turn
    assert enter_bedroom.turn_before == RIGHT
    # The bedroom door is at the far end of the hallway: ahead once turned, not "on your right".
    assert enter_bedroom.side == AHEAD


def test_landmarks_and_their_side(forward: PathDescription, backward: PathDescription) -> None:
    plant = [e for e in forward.landmarks if e.name == "plant"]
    assert len(plant) == 1 and plant[0].side == RIGHT and plant[0].room == "hallway"
    plant_back = [e for e in backward.landmarks if e.name == "plant"]
    assert len(plant_back) == 1 and plant_back[0].side == LEFT
    # The two chairs are one landmark at most and marked as not distinctive.
    chairs = [e for e in forward.landmarks if e.name == "chair"]
    assert len(chairs) <= 1 and all(c.count_in_room == 2 for c in chairs)
    # The toilet is in a room the path never enters.
    assert all(e.name != "toilet" for e in forward.landmarks)


def test_stop_landmark_and_relation(forward: PathDescription, backward: PathDescription) -> None:
    stop = forward.stop
    assert (stop.room, stop.landmark, stop.relation, stop.just_inside, stop.at_m) == (
        "kitchen",
        "fridge",
        IN_FRONT_OF,
        False,
        forward.length_m,
    )
    assert backward.stop.room == "bedroom"
    assert backward.stop.landmark == "bed"
    assert backward.stop.relation == FOOT_OF
    # The stop landmark is not also listed as passed.
    assert all(e.name != "fridge" for e in forward.landmarks)


def test_stop_just_inside_without_a_distinctive_landmark(layout: HouseLayout) -> None:
    description = describe_path(layout, dense([(5.0, 2.5), (9.0, 2.5), (9.0, 1.0)]), 0.0)
    assert description.rooms == ("hallway", "kitchen")
    assert description.stop.landmark is None
    assert description.stop.just_inside


def test_short_blips_are_ignored(layout: HouseLayout) -> None:
    # Dips 0.25 m into the bathroom doorway while walking down the hallway.
    path = dense([(4.5, 2.5), (5.5, 2.5), (5.5, 1.25), (5.5, 2.5), (8.0, 2.5)])
    assert describe_path(layout, path, FACING_PLUS_X).rooms == ("hallway",)


def test_intermediate_room_is_a_walk(forward: PathDescription) -> None:
    walks = [e for e in forward.events if isinstance(e, WalkEvent)]
    assert [w.room for w in walks] == ["hallway"]
    assert walks[0].length_m > 4.0


def test_describe_path_without_layout(forward_path: np.ndarray) -> None:
    description = describe_path_without_layout(forward_path, 0.0)
    assert not description.has_layout and description.rooms == ()
    kinds = [type(e).__name__ for e in description.events]
    assert kinds == ["StartEvent", "WalkEvent", "TurnEvent", "WalkEvent", "StopEvent"]
    walks = [e.length_m for e in description.events if isinstance(e, WalkEvent)]
    assert walks == pytest.approx([6.5, 3.5])
    assert [e.direction for e in description.events if isinstance(e, TurnEvent)] == [LEFT]
    assert description.start.turn == RIGHT


def test_jittery_path_has_no_spurious_turns(layout: HouseLayout) -> None:
    rng = np.random.default_rng(0)
    path = dense([(4.5, 2.5), (10.5, 2.5)]) + rng.normal(0.0, 0.05, size=(25, 2))
    description = describe_path(layout, path, FACING_PLUS_X)
    assert description.turns == () and description.start.turn == STRAIGHT


# ------------------------------------------------------------------------------------------
# Instructions
# ------------------------------------------------------------------------------------------


def _words(text: str) -> list[str]:
    return re.findall(r"[a-z\-]+", text.lower())


def _mentions(text: str, names: tuple[str, ...]) -> bool:
    lower = text.lower()
    return any(re.search(rf"\b{re.escape(n)}\b", lower) for n in names)


def _texts(description: PathDescription, n: int = 200) -> list[str]:
    return [generate_instruction(description, np.random.default_rng(s)) for s in range(n)]


@pytest.mark.parametrize("which", ["forward", "backward"])
def test_instructions_over_many_seeds(which: str, request: pytest.FixtureRequest) -> None:
    description: PathDescription = request.getfixturevalue(which)
    texts = _texts(description)
    counts = [len(t.split()) for t in texts]
    assert min(counts) >= 15 and max(counts) <= 60
    goal = room_names(description.stop.room) + landmark_names(description.stop.landmark)
    assert sum(_mentions(t, goal) for t in texts) >= 0.9 * len(texts)
    assert len(set(texts)) >= 150
    assert len({t.split()[0].lower() for t in texts}) >= 8


def test_instructions_are_grounded(forward: PathDescription) -> None:
    on_path = set(forward.rooms)
    seen = {e.name for e in forward.landmarks} | {forward.stop.landmark}
    for text in _texts(forward):
        for room in ROOM_TYPE_BY_NAME:
            if room not in on_path:
                assert not _mentions(text, (room,)), (room, text)
        for cls in SEMANTIC_CLASSES:
            if cls.landmark and cls.name not in seen:
                assert not _mentions(text, (cls.name,)), (cls.name, text)
        assert not re.search(r"\d", text), text


def test_instructions_are_deterministic(forward: PathDescription) -> None:
    a = generate_instruction(forward, np.random.default_rng(7))
    b = generate_instruction(forward, np.random.default_rng(7))
    assert a == b


def test_phrasing_varies(forward: PathDescription) -> None:
    joined = " ".join(_texts(forward)).lower()
    for phrase in ("make a left", "walk down the", "second door", "on your right", ", then "):
        assert phrase in joined, phrase
    assert "exit the bedroom" in joined and "leave the bedroom" in joined


def test_word_limits_hold_for_long_and_short_walks(layout: HouseLayout) -> None:
    short = describe_path(layout, dense([(5.0, 2.5), (6.0, 2.5)]), FACING_PLUS_X)
    long_walk = describe_path(
        layout,
        dense([(2.5, 2.5), (9.0, 2.5), (9.0, -1.0), (9.0, 2.5), (3.0, 2.5), (9.0, 2.5), (9, -1)]),
        0.0,
    )
    config = InstructionConfig(min_words=15, max_words=40)
    for seed in range(100):
        for description in (short, long_walk):
            text = generate_instruction(description, np.random.default_rng(seed), config)
            assert 15 <= len(text.split()) <= 40, text


def test_instructions_without_layout(forward_path: np.ndarray) -> None:
    description = describe_path_without_layout(forward_path, 0.0)
    texts = _texts(description, 100)
    rooms = tuple(name for r in ROOM_TYPE_BY_NAME for name in room_names(r))
    for text in texts:
        assert 15 <= len(text.split()) <= 60, text
        assert not _mentions(text, rooms), text
        assert "meter" in text and re.search(r"\bleft\b", text), text
    assert len(set(texts)) >= 50


def test_procedural_houses() -> None:
    for seed in range(5):
        layout: HouseLayout = build_house(seed)
        centres = [np.asarray(r.center_xz) for r in layout.rooms[:4]]
        path = dense([tuple(c) for c in centres])
        try:
            description = describe_path(layout, path, 0.0)
        except ValueError:
            continue
        assert description.rooms[0] == layout.room_at(*centres[0]).name
        for s in range(20):
            text = generate_instruction(description, np.random.default_rng(s))
            assert 15 <= len(text.split()) <= 60, text


def test_degenerate_paths(layout: HouseLayout) -> None:
    still = np.array([[2.5, 2.5]])
    description = describe_path(layout, still, 0.0)
    assert description.rooms == ("bedroom",) and description.length_m == 0.0
    assert description.stop.landmark == "bed"
    text = generate_instruction(description, np.random.default_rng(0))
    assert 15 <= len(text.split()) <= 60
    assert (
        len(
            generate_instruction(
                describe_path_without_layout(still, 0.0), np.random.default_rng(0)
            ).split()
        )
        >= 15
    )
    with pytest.raises(ValueError):
        describe_path(layout, np.array([[50.0, 50.0]]), 0.0)


# ------------------------------------------------------------------------------------------
# Grounded detail: colours, materials, sizes, spatial phrases
# ------------------------------------------------------------------------------------------

ALL_COLOR_WORDS: set[str] = {
    w for name in COLOR_NAMES for form in color_words(name) for w in form.split()
} | {"silver"}


def _colored(
    name: str,
    room: int,
    footprint: tuple[float, float, float, float],
    color: tuple[int, int, int],
    material: Material,
    height: float = 0.85,
) -> Furniture:
    """A piece with one box part of the given base colour and material."""
    x0, z0, x1, z1 = footprint
    return Furniture(
        class_id(name),
        room,
        footprint,
        height,
        (Box((x0, 0.0, z0), (x1, height, z1), color, material),),
    )


@pytest.fixture(scope="module")
def lounge() -> HouseLayout:
    """Living room (west, 6 x 5 m, pale blue paint) -> a narrow hallway running east (7 x 2 m).
    A red striped sofa and a grey armchair flank the way east; a plant stands in a corner."""
    rooms = (
        Room(
            0,
            ROOM_TYPE_BY_NAME["living room"].id,
            0.0,
            0.0,
            6.0,
            5.0,
            (190, 212, 230),
            FloorKind.WOOD,
        ),
        Room(
            1, ROOM_TYPE_BY_NAME["hallway"].id, 6.0, 1.5, 13.0, 3.5, (200, 200, 200), FloorKind.WOOD
        ),
    )
    doors = (Door((6.0, 2.5), "z", 0.9, 2.0, (0, 1)),)
    furniture = (
        _colored("sofa", 0, (1.0, 0.8, 3.2, 1.7), (200, 40, 40), Material.STRIPES),
        _colored("armchair", 0, (4.0, 3.0, 4.8, 3.8), (128, 128, 131), Material.STRIPES),
        _colored("plant", 0, (5.4, 4.4, 5.9, 4.9), (60, 130, 50), Material.PLAIN, 1.4),
        _colored("bench", 1, (11.8, 3.0, 12.9, 3.4), (120, 80, 50), Material.WOOD, 0.45),
    )
    return HouseLayout(1, rooms, doors, (), furniture, 2.5, 0.1)


def test_color_names_are_reliable_or_absent() -> None:
    assert color_name((200, 40, 40)) == "red"
    assert color_name((60, 130, 50)) == "green"
    assert color_name((66, 89, 143)) == "blue"
    assert color_name((240, 240, 238)) == "white"
    assert color_name((30, 30, 34)) == "black"
    assert color_name((150, 105, 65)) == "brown"
    # Greys and dull colours never get a hue name.
    hues = {"red", "orange", "yellow", "green", "blue", "purple", "pink"}
    rng = np.random.default_rng(0)
    for _ in range(500):
        v = int(rng.integers(20, 250))
        grey = tuple(int(np.clip(v + rng.integers(-8, 9), 0, 255)) for _ in range(3))
        assert color_name(grey) not in hues, grey  # type: ignore[arg-type]
    assert color_name((120, 130, 150)) is None  # a greyish blue: not reliable
    assert color_name((230, 190, 60)) is None  # between orange and yellow


def test_landmark_and_room_details(lounge: HouseLayout) -> None:
    path = dense([(0.5, 2.5), (12.5, 2.5)])
    description = describe_path(lounge, path, FACING_PLUS_X)
    passed = {e.name: e.detail for e in description.landmarks}
    assert passed["sofa"] == LandmarkDetail("red", STRIPED, None, False)
    assert passed["armchair"].color == "grey" and passed["armchair"].material == STRIPED
    assert description.start.room_detail is not None
    assert description.start.room_detail.wall_color == "light blue"
    assert description.stop.room_detail is not None
    assert description.stop.room_detail.shape == NARROW
    assert description.stop.at_room_end and not description.stop.in_middle
    # The bench at the end of the hallway (the stop landmark) is wooden and brown.
    bench = description.stop.landmark_detail
    assert description.stop.landmark == "bench" and bench is not None
    assert bench.material == WOODEN and bench.color in ("brown", "dark brown")


def test_plant_in_corner_and_goal_between(lounge: HouseLayout) -> None:
    description = describe_path(lounge, dense([(0.5, 4.3), (5.2, 4.3)]), FACING_PLUS_X)
    assert description.stop.landmark == "plant"
    assert description.stop.landmark_detail is not None
    assert description.stop.landmark_detail.in_corner
    between = describe_path(lounge, dense([(0.5, 2.3), (3.6, 2.3)]), FACING_PLUS_X).stop
    assert between.between is not None and set(between.between) == {"sofa", "armchair"}


def test_end_of_hallway_only_when_true(lounge: HouseLayout) -> None:
    to_end = describe_path(lounge, dense([(0.5, 2.5), (12.5, 2.5)]), FACING_PLUS_X)
    midway = describe_path(lounge, dense([(0.5, 2.5), (9.5, 2.5)]), FACING_PLUS_X)
    assert to_end.stop.at_room_end
    assert not midway.stop.at_room_end and midway.stop.in_middle
    end_texts = _texts(to_end)
    assert any("end of the" in t.lower() for t in end_texts)
    for text in _texts(midway):
        assert "end of the" not in text.lower(), text
    assert any("halfway" in t.lower() or "middle" in t.lower() for t in _texts(midway))


def _allowed_color_words(description: PathDescription) -> set[str]:
    """Words of the colour names the description holds (landmarks and rooms)."""
    allowed: set[str] = set()
    details: list[LandmarkDetail | RoomDetail | None] = []
    for e in description.events:
        details += [getattr(e, a, None) for a in ("detail", "landmark_detail", "room_detail")]
        details.append(getattr(e, "to_detail", None))
    for d in details:
        if isinstance(d, LandmarkDetail) and d.color:
            allowed |= {w for f in landmark_color_words(d.color, d.material) for w in f.split()}
        if isinstance(d, RoomDetail) and d.wall_color:
            allowed |= {w for f in color_words(d.wall_color) for w in f.split()}
    return allowed


def _noun_color(text: str, nouns: tuple[str, ...]) -> set[str]:
    """Colour words written right before one of ``nouns`` (with at most one word between)."""
    found = set()
    for noun in nouns:
        for m in re.finditer(rf"\b([a-z\-]+) (?:([a-z\-]+) )?{re.escape(noun)}\b", text.lower()):
            found |= {w for w in m.groups() if w in ALL_COLOR_WORDS}
    return found


def test_named_colours_are_true(lounge: HouseLayout) -> None:
    description = describe_path(lounge, dense([(0.5, 2.5), (12.5, 2.5)]), FACING_PLUS_X)
    allowed = _allowed_color_words(description)
    texts = _texts(description, 300)
    sofa_colors: set[str] = set()
    for text in texts:
        words = set(_words(text))
        assert words & ALL_COLOR_WORDS <= allowed, text
        sofa_colors |= _noun_color(text, landmark_names("sofa"))
        assert _noun_color(text, landmark_names("armchair")) <= {"grey", "gray", "pale"}, text
        if "striped" in words:
            assert re.search(r"striped (sofa|couch|settee|armchair)", text.lower()), text
    assert sofa_colors == {"red"}


@pytest.mark.parametrize("which", ["forward", "backward"])
def test_details_are_grounded_in_the_plain_house(
    which: str, request: pytest.FixtureRequest
) -> None:
    """The hand-made house's furniture has no parts: no landmark colour or material may be
    said (its grey walls may be)."""
    description: PathDescription = request.getfixturevalue(which)
    allowed = _allowed_color_words(description)
    assert allowed <= {"light", "grey", "gray", "pale"}
    for text in _texts(description):
        words = set(_words(text))
        assert words & ALL_COLOR_WORDS <= allowed, text
        no_floor = re.sub(r"wood(en)? floors?", "", text.lower())
        assert not set(_words(no_floor)) & {"wooden", "striped", "metal", "steel"}, text


def test_detail_vocabulary_is_used(lounge: HouseLayout) -> None:
    description = describe_path(lounge, dense([(0.5, 2.5), (12.5, 2.5)]), FACING_PLUS_X)
    joined = " ".join(_texts(description, 300)).lower()
    for word in ("red", "striped", "narrow", "end of the"):
        assert word in joined, word
