"""The phrase tables of the instruction generator (``data/instructions.py``).

Templates take ``{a}`` (room left), ``{b}`` (room entered), ``{r}`` (a room), ``{l}`` (a
landmark), ``{s}`` (a side), ``{o}`` (an ordinal), ``{v}`` (a stop verb), ``{rel}`` (a stop
relation), ``{d}`` (a distance) and ``{c}`` (a colour). A phrase listed twice is drawn twice as
often. Synonyms never use a word that is also a room type or a landmark class elsewhere ("closet"
is a room type, so a wardrobe is never a closet; an armchair is never a "chair").
"""

from __future__ import annotations

from .path_events import (
    AROUND,
    BY,
    CARPET_FLOOR,
    FOOT_OF,
    IN_FRONT_OF,
    LARGE,
    LARGER,
    LARGEST,
    LEFT,
    LONG,
    METAL,
    NARROW,
    NEXT_TO,
    ON_TOP,
    RIGHT,
    SMALL,
    SMALLER,
    SMALLEST,
    STRIPED,
    TALL,
    TILE_FLOOR,
    WOOD_FLOOR,
    WOODEN,
)

# Other words people use for a room type or a landmark class (the first is the canonical name).
ROOM_SYNONYMS: dict[str, tuple[str, ...]] = {
    "living room": ("living room", "living room", "lounge", "lounge", "family room", "den"),
    "kitchen": ("kitchen", "kitchen", "kitchen area"),
    "dining room": ("dining room", "dining room", "dining area", "dinette"),
    "bedroom": ("bedroom",),
    "bathroom": ("bathroom", "bathroom", "restroom", "washroom", "bath"),
    "hallway": ("hallway", "hallway", "hall", "corridor", "passage", "passageway"),
    "office": ("office", "office", "study", "home office", "workroom"),
    "laundry room": ("laundry room", "laundry room", "laundry", "utility room"),
    "entryway": ("entryway", "entryway", "foyer", "entrance", "entry"),
    "closet": ("closet", "closet", "walk-in closet"),
}
LANDMARK_SYNONYMS: dict[str, tuple[str, ...]] = {
    "sofa": ("sofa", "sofa", "couch", "couch", "settee"),
    "tv": ("tv", "television", "tv screen", "flat screen"),
    "fridge": ("fridge", "fridge", "refrigerator"),
    "picture": ("picture", "painting", "framed picture", "artwork", "wall art", "print"),
    "plant": ("plant", "plant", "potted plant", "houseplant", "pot plant"),
    "shelf": ("shelf", "bookshelf", "bookcase", "shelving unit"),
    "washer": ("washer", "washing machine", "laundry machine"),
    "stove": ("stove", "stove", "oven", "cooker", "range"),
    "dining table": ("dining table", "table"),
    "coffee table": ("coffee table", "coffee table", "low table"),
    "wardrobe": ("wardrobe", "wardrobe", "armoire"),
    "dresser": ("dresser", "dresser", "chest of drawers", "bureau"),
    "nightstand": ("nightstand", "nightstand", "bedside table", "night table", "bedside cabinet"),
    "cabinet": ("cabinet", "cabinet", "cupboard", "storage cabinet"),
    "bathtub": ("bathtub", "bathtub", "tub"),
    "sink": ("sink", "sink", "basin", "washbasin"),
    "counter": ("counter", "counter", "countertop", "work surface"),
    "toilet": ("toilet", "toilet", "toilet bowl", "commode"),
    "shower": ("shower", "shower", "shower stall", "shower cubicle"),
    "desk": ("desk", "desk", "work desk", "writing desk"),
    "chair": ("chair", "chair", "seat"),
    "rug": ("rug", "rug", "area rug"),
}
CORRIDOR_ROOMS: tuple[str, ...] = ("hallway", "entryway")

# Landmark adjectives by detail kind; sizes may have class-specific words.
SIZE_WORDS: dict[str, tuple[str, ...]] = {
    SMALL: ("small", "little"),
    LARGE: ("large", "big"),
    TALL: ("tall",),
    LONG: ("long",),
}
CLASS_SIZE_WORDS: dict[tuple[str, str], tuple[str, ...]] = {
    ("bed", SMALL): ("single", "small"),
    ("bed", LARGE): ("double", "big", "large"),
    ("lamp", TALL): ("tall", "floor"),
    ("lamp", SMALL): ("small", "table"),
    ("plant", TALL): ("tall", "big"),
    ("shelf", TALL): ("tall",),
    ("rug", LARGE): ("large", "big", "wide"),
}
MATERIAL_WORDS: dict[str, tuple[str, ...]] = {
    WOODEN: ("wooden", "wooden", "wood"),
    STRIPED: ("striped",),
    METAL: ("metal", "stainless steel", "steel"),
}
CORNER_SUFFIXES: tuple[str, ...] = (" in the corner", " in the corner", " in a corner")

# Room descriptors: size words before the room noun, floor and wall phrases before or after it.
ROOM_SIZE_WORDS: dict[str, tuple[str, ...]] = {
    SMALL: ("small", "little", "small"),
    LARGE: ("large", "big", "spacious"),
    LARGER: ("larger", "bigger"),
    SMALLER: ("smaller",),
    LARGEST: ("largest", "biggest"),
    SMALLEST: ("smallest",),
}
ROOM_SHAPE_WORDS: dict[str, tuple[str, ...]] = {
    LONG: ("long",),
    NARROW: ("narrow", "long", "long narrow"),
}
FLOOR_PREFIXES: dict[str, tuple[str, ...]] = {
    TILE_FLOOR: ("tiled",),
    CARPET_FLOOR: ("carpeted",),
    WOOD_FLOOR: ("wood-floored",),
}
FLOOR_SUFFIXES: dict[str, tuple[str, ...]] = {
    TILE_FLOOR: (" with the tiled floor", " with the tile floor", " with tiles on the floor"),
    CARPET_FLOOR: (" with the carpeted floor", " with carpet on the floor", " with the carpet"),
    WOOD_FLOOR: (" with the wooden floor", " with wood floors", " with the hardwood floor"),
}
WALL_SUFFIXES: tuple[str, ...] = (" with the {c} walls", " with {c} walls", " painted {c}")

TURN_PHRASES: dict[str, tuple[str, ...]] = {
    LEFT: (
        "turn left",
        "turn left",
        "make a left",
        "go left",
        "take a left",
        "turn to your left",
        "hang a left",
        "swing left",
        "pivot left",
        "head left",
    ),
    RIGHT: (
        "turn right",
        "turn right",
        "make a right",
        "go right",
        "take a right",
        "turn to your right",
        "hang a right",
        "swing right",
        "pivot right",
        "head right",
    ),
    AROUND: (
        "turn around",
        "turn around",
        "turn all the way around",
        "make a u-turn",
        "turn back",
        "double back",
    ),
}
SHARP_TURN_PHRASES: tuple[str, ...] = (
    "make a sharp {s}",
    "turn sharply {s}",
    "take a hard {s}",
    "hook a sharp {s}",
)
START_TURN_PHRASES: tuple[str, ...] = (
    "walk to your {s}",
    "head {s}",
    "go to your {s}",
    "face {s}",
    "walk towards your {s}",
    "rotate {s}",
    "swivel {s}",
)
START_AROUND_PHRASES: tuple[str, ...] = (
    "turn around",
    "turn around",
    "spin around",
    "face the other way",
    "do a u-turn",
    "turn to face the opposite direction",
    "about-face",
    "reverse direction",
)
START_PREFIXES: tuple[str, ...] = (
    "first, ",
    "to start, ",
    "from where you stand, ",
    "okay, ",
    "alright, ",
    "from your starting point, ",
    "to begin, ",
    "ok, ",
    "starting out, ",
    "to get started, ",
)
RIGHT_ANGLE_PHRASES: tuple[str, ...] = (
    "turn ninety degrees to your {s}",
    "make a ninety degree turn to the {s}",
)
IMMEDIATE_TURN_PHRASES: tuple[str, ...] = (
    "take an immediate {s}",
    "immediately turn {s}",
    "turn {s} right away",
    "turn {s} straight after the door",
)
SENTENCE_OPENERS: tuple[str, ...] = (
    "after that, ",
    "next, ",
    "from there, ",
    "now ",
    "then ",
    "once there, ",
    "after this, ",
    "afterwards, ",
    "here, ",
    "continuing on, ",
)
SLIGHT_TURN_PHRASES: tuple[str, ...] = (
    "veer {s}",
    "bear {s}",
    "turn slightly {s}",
    "curve {s}",
    "drift {s}",
    "angle {s}",
)
START_FORWARD: tuple[str, ...] = (
    "walk forward",
    "go straight ahead",
    "walk straight",
    "head forward",
    "move forward",
    "go forward",
    "advance",
    "proceed ahead",
)
EXIT_PHRASES: tuple[str, ...] = (
    "exit the {a}",
    "exit the {a}",
    "leave the {a}",
    "leave the {a}",
    "walk out of the {a}",
    "go out of the {a}",
    "step out of the {a}",
    "head out of the {a}",
    "get out of the {a}",
    "depart the {a}",
    "come out of the {a}",
    "exit from the {a}",
    "step outside the {a}",
)
EXIT_ROOM_PHRASES: tuple[str, ...] = (
    "exit the room",
    "leave the room",
    "walk out of the room",
    "depart the room",
    "exit this room",
)
ENTER_PHRASES: tuple[str, ...] = (
    "enter the {b}",
    "enter the {b}",
    "go into the {b}",
    "head into the {b}",
    "walk into the {b}",
    "step into the {b}",
    "continue into the {b}",
    "proceed into the {b}",
    "move into the {b}",
    "keep walking until you are in the {b}",
    "go on into the {b}",
    "carry on into the {b}",
    "continue onward into the {b}",
    "cross into the {b}",
    "go inside the {b}",
    "walk inside the {b}",
    "come into the {b}",
    "step inside the {b}",
    "pass into the {b}",
    "get into the {b}",
    "duck into the {b}",
    "make your way into the {b}",
)
EXIT_INTO_PHRASES: tuple[str, ...] = (
    "walk out of the {a} into the {b}",
    "go from the {a} into the {b}",
    "leave the {a} and enter the {b}",
    "exit the {a} into the {b}",
    "exit the {a} and go into the {b}",
    "pass from the {a} into the {b}",
)
STRAIGHT_INTO_PHRASES: tuple[str, ...] = (
    "continue straight into the {b}",
    "go straight into the {b}",
    "keep going straight into the {b}",
    "walk directly into the {b}",
    "head straight into the {b}",
)
FIRST_DOOR_PHRASES: tuple[str, ...] = (
    "take the first door on your {s}",
    "go through the nearest door on your {s}",
    "take the closest door on the {s}",
    "use the next doorway on your {s}",
)
SIDE_DOOR_PHRASES: tuple[str, ...] = (
    "go through the door on your {s}",
    "go through the open doorway on your {s}",
    "walk through the door frame on your {s}",
    "go through the opening on your {s}",
    "take the door on your {s}",
    "walk through the doorway on the {s}",
    "use the door to your {s}",
    "pass through the doorway to your {s}",
)
ORDINAL_DOOR_PHRASES: tuple[str, ...] = (
    "take the {o} door on your {s}",
    "go through the {o} door on the {s}",
    "head for the {o} door on your {s} and go through it",
    "walk through the {o} doorway on your {s}",
)
DOOR_INTO_SUFFIXES: tuple[str, ...] = (
    " into the {b}",
    " into the {b}",
    " and enter the {b}",
    " to the {b}",
    " leading into the {b}",
    " that opens into the {b}",
)
SKIP_DOOR_PHRASES: tuple[str, ...] = (
    "skip the {k} on your {s} and take the {o}",
    "walk past the {k} on your {s} and go through the {o}",
    "pass the {k} on the {s}, then take the {o}",
)
END_DOOR_PHRASES: tuple[str, ...] = (
    "go through the door at the end of the {a}",
    "take the door at the end of the {a}",
    "walk through the doorway at the far end of the {a}",
    "head for the door at the end of the {a}",
)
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
    "go through the open doorway in front of you",
    "walk straight through the doorway",
    "go through the door ahead",
    "take the door straight ahead",
    "head through the doorway directly ahead",
)
CORRIDOR_WALK_PHRASES: tuple[str, ...] = (
    "walk down the {r}",
    "go down the {r}",
    "follow the {r}",
    "continue down the {r}",
    "walk along the {r}",
    "proceed down the {r}",
    "head down the {r}",
    "travel down the {r}",
    "go along the {r}",
    "traverse the {r}",
    "stroll down the {r}",
    "move down the {r}",
    "walk the length of the {r}",
    "go the length of the {r}",
    "carry on down the {r}",
    "head onwards down the {r}",
)
ROOM_WALK_PHRASES: tuple[str, ...] = (
    "walk through the {r}",
    "cross the {r}",
    "go through the {r}",
    "continue through the {r}",
    "walk across the {r}",
    "pass through the {r}",
    "traverse the {r}",
    "go across the {r}",
    "head across the {r}",
    "move through the {r}",
    "stroll through the {r}",
)
PASS_PHRASES: tuple[str, ...] = (
    "walk past the {l}",
    "walk past the {l}",
    "pass the {l}",
    "pass the {l}",
    "go by the {l}",
    "continue past the {l}",
    "go past the {l}",
    "walk by the {l}",
    "move past the {l}",
    "head past the {l}",
    "pass by the {l}",
    "go beyond the {l}",
    "skirt the {l}",
    "stroll past the {l}",
    "walk beyond the {l}",
    "pass alongside the {l}",
    "brush past the {l}",
    "carry on past the {l}",
)
SIDE_PASS_PHRASES: tuple[str, ...] = (
    "keep the {l} on your {s}",
    "pass the {l} on your {s}",
    "go past the {l} on your {s}",
    "walk by the {l} on the {s}",
    "you will pass the {l} on your {s}",
    "you will see the {l} on your {s}",
    "leave the {l} on your {s}",
)
TOWARD_PHRASES: tuple[str, ...] = (
    "walk toward the {l}",
    "head toward the {l}",
    "go towards the {l}",
    "approach the {l}",
    "move toward the {l}",
    "aim for the {l}",
    "go in the direction of the {l}",
    "head for the {l}",
)
OVER_PHRASES: tuple[str, ...] = (
    "walk across the {l}",
    "cross the {l}",
    "walk over the {l}",
    "step across the {l}",
    "step onto the {l}",
    "go over the {l}",
)
SIDE_SUFFIXES: tuple[str, ...] = (
    " on your {s}",
    " on the {s}",
    " to your {s}",
    " on your {s}-hand side",
    " on the {s} side",
)
STOP_VERBS: tuple[str, ...] = (
    "stop",
    "stop",
    "stop",
    "stop",
    "wait",
    "wait",
    "stand",
    "halt",
    "pause",
    "stay",
    "finish",
    "come to a stop",
    "remain",
    "rest",
)
RELATION_PHRASES: dict[str, tuple[str, ...]] = {
    NEXT_TO: ("next to", "beside", "near", "by", "right next to", "alongside", "adjacent to"),
    BY: ("by", "near", "next to", "close to", "beside", "right by"),
    IN_FRONT_OF: ("in front of", "in front of", "just in front of", "directly in front of"),
    FOOT_OF: ("at the foot of", "at the end of", "at the bottom of"),
    ON_TOP: ("on", "on", "on top of"),
}
STOP_AT_LANDMARK: tuple[str, ...] = (
    "{v} {rel} the {l}",
    "{v} {rel} the {l}",
    "{v} {rel} the {l} in the {r}",
    "{v} in the {r} {rel} the {l}",
    "{v} once you reach the {l}",
    "{v} when you get to the {l}",
    "your goal is {rel} the {l} in the {r}",
    "{v} as you arrive at the {l}",
    "finish by stopping {rel} the {l}",
    "position yourself {rel} the {l}",
    "end up {rel} the {l}",
)
STOP_IN_ROOM: tuple[str, ...] = (
    "{v} in the {r}",
    "{v} inside the {r}",
    "{v} once you are in the {r}",
    "{v} when you reach the {r}",
    "{v} on arriving in the {r}",
    "{v} within the {r}",
    "end up in the {r}",
)
STOP_JUST_INSIDE: tuple[str, ...] = (
    "{v} just inside the {r}",
    "{v} as soon as you enter the {r}",
    "{v} once you enter the {r}",
    "{v} just inside the door of the {r}",
    "{v} right after entering the {r}",
    "{v} immediately inside the {r}",
    "{v} a few steps inside the {r}",
)
STOP_AT_END: tuple[str, ...] = (
    "{v} at the end of the {r}",
    "{v} at the end of the {r}",
    "walk to the end of the {r} and {v}",
    "{v} when you reach the end of the {r}",
    "{v} at the far end of the {r}",
)
TO_END_PHRASES: tuple[str, ...] = (
    "walk to the end of the {r}",
    "go to the end of the {r}",
    "continue to the far end of the {r}",
    "head to the end of the {r}",
)
ACROSS_PHRASES: tuple[str, ...] = (
    "walk across the room",
    "cross the room",
    "head to the far side of the room",
    "go to the other side of the {r}",
    "walk to the opposite side of the room",
)
STOP_IN_MIDDLE: tuple[str, ...] = (
    "{v} in the middle of the {r}",
    "{v} in the center of the {r}",
    "{v} in the centre of the {r}",
    "walk to the middle of the {r} and {v}",
)
STOP_HALFWAY: tuple[str, ...] = (
    "{v} halfway down the {r}",
    "{v} about halfway along the {r}",
    "{v} in the middle of the {r}",
)
WINDOW_SUFFIXES: dict[int, tuple[str, ...]] = {
    1: (" with a window", " with the window", " with one window"),
    2: (" with two windows",),
    3: (" with three windows",),
}
STOP_BETWEEN: tuple[str, ...] = (
    "{v} between the {l} and the {m}",
    "{v} between the {l} and the {m}",
    "{v} in between the {l} and the {m}",
    "{v} in the space between the {l} and the {m}",
)
STOP_VAGUE: tuple[str, ...] = (
    "{v} there",
    "{v} once you are there",
    "{v} inside",
    "{v} right there",
    "{v} at that spot",
)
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
    "you have arrived",
    "your walk ends here",
    "you are finished",
)
PADDING_NO_LAYOUT: tuple[str, ...] = (
    "wait there",
    "that is your goal",
    "you are done",
    "stay where you are",
    "you should be at the goal now",
)
AGAIN_SUFFIXES: tuple[str, ...] = (" again", " again", " again", " once more")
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
