"""The object and room vocabulary of the simulator, with the common-sense priors behind it.

One table serves three readers, so they cannot drift apart:

* the **renderer** paints every object in its category colour and every room in its room-type
  wall and floor colours (rooms must be told apart in RGB, by a person and by a VLM);
* the **procedural generator** furnishes a room of type T with category C with probability
  ``P(C | T)`` and places it the way such an object stands (against a wall, on a desk, ...);
* the **offline stand-in VLM** reads the same ``P(C | T)`` and co-occurrences as its common
  sense ("a toilet is likely in a bathroom, next to a sink"). Because the generator samples
  houses from exactly these priors, the stand-in's common sense is right about them.

Indices are stable: the six HM3D ObjectNav goals come first with Habitat's task ids
(chair 0, bed 1, plant 2, toilet 3, tv_monitor 4, sofa 5), an OVON-like long tail follows, and
the generic ``"object"`` (anything the vocabulary has no name for, such as a ProcTHOR pen) is
last. The table is append-only: add new categories at the end so recorded semantic images keep
their meaning. Object colours are saturated; room colours are muted, so objects stand out.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class Placement(str, enum.Enum):
    """How an object of a category stands in a room (read by the procedural generator)."""

    WALL = "wall"
    """On the floor with its back against a wall (bed, wardrobe, toilet)."""
    FREE = "free"
    """On the floor away from the walls (dining table)."""
    BESIDE = "beside"
    """On the floor next to an object of a ``near`` category, aligned with it (nightstand)."""
    FACING = "facing"
    """On the floor in front of or around an object of a ``near`` category, facing it (chair)."""
    ON = "on"
    """Resting on top of an object of a ``supports`` category (table lamp on a nightstand)."""
    HUNG = "hung"
    """Mounted on a wall with its bottom at ``mount_height`` (painting, mirror)."""


@dataclass(frozen=True)
class RoomType:
    """A room type and how it looks: the colours of its walls' inner faces and of its floor."""

    name: str
    wall_color: tuple[int, int, int]
    floor_color: tuple[int, int, int]


@dataclass(frozen=True)
class Category:
    """One object category and what common sense knows about it."""

    name: str
    index: int
    """Position in CATEGORIES; the value semantic images store."""
    color: tuple[int, int, int]
    """Display RGB colour, distinct from every other category's."""
    rooms: tuple[tuple[str, float], ...]
    """(room type, probability that a room of that type holds one), most likely first."""
    size_min: tuple[float, float, float]
    """Smallest typical box: width (along the wall it backs onto), depth, height, metres."""
    size_max: tuple[float, float, float]
    """Largest typical box, same axes as ``size_min``."""
    placement: Placement
    near: tuple[str, ...] = ()
    """Categories it is usually found next to (and the anchors of BESIDE / FACING)."""
    supports: tuple[str, ...] = ()
    """Categories it rests on when its placement is ON, preferred first."""
    mount_height: tuple[float, float] = (0.0, 0.0)
    """Range of the height of its bottom above the floor when HUNG, metres."""
    max_count: int = 1
    """How many a room usually holds at most."""
    aliases: tuple[str, ...] = ()
    """Other names people (and VLMs) use for it; category_index accepts them."""


GENERIC_CATEGORY = "object"
"""The category of an object that has no name in the vocabulary. It is geometry (it blocks and
is seen) but never a sensible navigation goal."""

ROOM_TYPES: tuple[str, ...] = (
    "bedroom", "bathroom", "kitchen", "living room", "office", "hallway", "dining room",
    "laundry room",
)

_ROOM_TYPE_TABLE = (
    RoomType("bedroom", wall_color=(200, 185, 220), floor_color=(139, 115, 150)),
    RoomType("bathroom", wall_color=(175, 215, 225), floor_color=(225, 225, 215)),
    RoomType("kitchen", wall_color=(240, 225, 165), floor_color=(115, 120, 130)),
    RoomType("living room", wall_color=(225, 205, 175), floor_color=(165, 120, 75)),
    RoomType("office", wall_color=(185, 210, 180), floor_color=(85, 95, 120)),
    RoomType("hallway", wall_color=(215, 215, 205), floor_color=(120, 80, 50)),
    RoomType("dining room", wall_color=(230, 185, 170), floor_color=(195, 160, 105)),
    RoomType("laundry room", wall_color=(200, 220, 245), floor_color=(160, 185, 165)),
)
ROOM_TYPE_INFO: dict[str, RoomType] = {r.name: r for r in _ROOM_TYPE_TABLE}

EXTERIOR_WALL_COLOR = (180, 175, 170)
"""The outer face of exterior walls (room_id -1), seen only through windows."""

_W, _F, _B, _A, _O, _H = (
    Placement.WALL, Placement.FREE, Placement.BESIDE, Placement.FACING, Placement.ON,
    Placement.HUNG,
)

# name, colour, P(category | room type), size min, size max (width, depth, height), placement,
# then keyword details. Colours were picked greedily for maximal mutual distance.
_CATEGORY_ROWS: tuple[tuple, ...] = (
    ("chair", (230, 25, 75),
     {"dining room": 0.95, "office": 0.9, "kitchen": 0.5, "living room": 0.3, "bedroom": 0.25},
     (0.42, 0.45, 0.8), (0.55, 0.6, 1.0), _A,
     dict(near=("dining table", "desk"), max_count=6, aliases=("dining chair", "office chair"))),
    ("bed", (0, 255, 255), {"bedroom": 1.0}, (1.0, 1.95, 0.45), (1.9, 2.15, 1.1), _W,
     dict(near=("nightstand", "table lamp", "pillow", "wardrobe", "dresser"))),
    ("plant", (255, 238, 0),
     {"living room": 0.7, "hallway": 0.4, "office": 0.4, "dining room": 0.4, "bedroom": 0.3,
      "kitchen": 0.2, "bathroom": 0.15},
     (0.3, 0.3, 0.5), (0.6, 0.6, 1.5), _W,
     dict(near=("sofa", "armchair"), max_count=2,
          aliases=("potted plant", "house plant", "houseplant", "flower pot", "plants"))),
    ("toilet", (0, 68, 255), {"bathroom": 1.0}, (0.38, 0.6, 0.7), (0.45, 0.75, 0.85), _W,
     dict(near=("sink", "bathtub", "towel", "shower"), aliases=("wc", "toilet bowl"))),
    ("tv_monitor", (85, 153, 0), {"living room": 0.95, "office": 0.6, "bedroom": 0.35},
     (0.5, 0.06, 0.35), (1.5, 0.12, 0.9), _O,
     dict(near=("tv stand", "sofa", "desk"), supports=("tv stand", "desk", "dresser"),
          aliases=("tv", "television", "monitor", "tv monitor", "screen",
                   "computer monitor"))),
    ("sofa", (170, 119, 255), {"living room": 1.0, "office": 0.15}, (1.6, 0.85, 0.75),
     (2.4, 1.0, 0.95), _W,
     dict(near=("coffee table", "tv_monitor", "armchair", "pillow", "side table"),
          aliases=("couch", "settee"))),
    ("table lamp", (17, 255, 0), {"bedroom": 0.7, "office": 0.6, "living room": 0.4},
     (0.2, 0.2, 0.35), (0.4, 0.4, 0.65), _O,
     dict(near=("nightstand", "desk", "side table"),
          supports=("nightstand", "desk", "side table", "dresser"),
          aliases=("desk lamp", "bedside lamp"))),
    ("floor lamp", (119, 0, 238), {"living room": 0.5, "office": 0.3, "bedroom": 0.25},
     (0.3, 0.3, 1.4), (0.45, 0.45, 1.8), _B,
     dict(near=("sofa", "armchair"), aliases=("standing lamp",))),
    ("kitchen cabinet", (255, 136, 51), {"kitchen": 1.0, "laundry room": 0.3},
     (0.6, 0.3, 0.6), (1.2, 0.4, 0.8), _H,
     dict(near=("counter", "sink", "stove"), mount_height=(1.45, 1.6), max_count=3,
          aliases=("cabinet", "cupboard", "wall cabinet", "kitchen cupboard"))),
    ("shelf", (136, 238, 119),
     {"office": 0.5, "laundry room": 0.4, "living room": 0.3, "kitchen": 0.2, "hallway": 0.2},
     (0.6, 0.3, 0.6), (1.2, 0.45, 1.2), _W,
     dict(near=("book", "plant"), aliases=("shelves", "shelving unit", "shelving"))),
    ("bathtub", (51, 170, 221), {"bathroom": 0.7}, (1.5, 0.7, 0.5), (1.8, 0.85, 0.6), _W,
     dict(near=("toilet", "sink", "towel"), aliases=("bath tub", "tub", "bath"))),
    ("sink", (136, 68, 0), {"bathroom": 1.0, "kitchen": 0.9, "laundry room": 0.4},
     (0.45, 0.4, 0.8), (0.8, 0.6, 0.9), _W,
     dict(near=("toilet", "mirror", "counter", "towel"), aliases=("washbasin", "basin"))),
    ("refrigerator", (0, 0, 136), {"kitchen": 1.0}, (0.6, 0.6, 1.6), (0.9, 0.75, 1.9), _W,
     dict(near=("counter", "stove", "kitchen cabinet"), aliases=("fridge", "freezer"))),
    ("dining table", (255, 51, 255), {"dining room": 1.0, "kitchen": 0.5, "living room": 0.15},
     (1.2, 0.8, 0.72), (1.8, 1.0, 0.78), _F,
     dict(near=("chair", "vase"), aliases=("kitchen table", "dinner table", "table"))),
    ("desk", (68, 102, 136), {"office": 1.0, "bedroom": 0.35}, (1.0, 0.55, 0.72),
     (1.6, 0.75, 0.76), _W,
     dict(near=("chair", "tv_monitor", "laptop", "table lamp"),
          aliases=("writing desk", "computer desk", "office desk"))),
    ("wardrobe", (0, 187, 68), {"bedroom": 0.7, "hallway": 0.2}, (0.9, 0.55, 1.8),
     (1.8, 0.65, 2.2), _W, dict(near=("bed", "dresser"), aliases=("closet", "armoire"))),
    ("bookshelf", (136, 0, 68), {"office": 0.7, "living room": 0.4, "bedroom": 0.2},
     (0.6, 0.28, 1.5), (1.0, 0.4, 2.0), _W,
     dict(near=("book", "desk"), aliases=("bookcase", "book shelf"))),
    ("nightstand", (170, 170, 85), {"bedroom": 0.85}, (0.4, 0.35, 0.45), (0.55, 0.45, 0.6), _B,
     dict(near=("bed", "table lamp"), max_count=2,
          aliases=("night stand", "bedside table", "nightstand table"))),
    ("dresser", (170, 68, 153), {"bedroom": 0.5}, (0.8, 0.45, 0.75), (1.4, 0.55, 1.0), _W,
     dict(near=("bed", "mirror", "wardrobe"), aliases=("chest of drawers", "drawers"))),
    ("coffee table", (102, 255, 255), {"living room": 0.8}, (0.8, 0.5, 0.4), (1.2, 0.7, 0.48),
     _A, dict(near=("sofa", "armchair"))),
    ("armchair", (102, 68, 255), {"living room": 0.55, "bedroom": 0.15, "office": 0.15},
     (0.7, 0.7, 0.8), (0.9, 0.9, 1.0), _W,
     dict(near=("sofa", "floor lamp", "coffee table", "side table"),
          aliases=("arm chair", "sofa chair", "recliner"))),
    ("stool", (255, 119, 204), {"kitchen": 0.4}, (0.35, 0.35, 0.45), (0.45, 0.45, 0.75), _A,
     dict(near=("counter",), max_count=3, aliases=("bar stool",))),
    ("counter", (51, 255, 136), {"kitchen": 1.0}, (1.2, 0.6, 0.88), (2.4, 0.65, 0.92), _W,
     dict(near=("sink", "stove", "microwave", "kitchen cabinet", "refrigerator"),
          aliases=("kitchen counter", "countertop", "counter top", "kitchen island"))),
    ("stove", (204, 0, 204), {"kitchen": 0.9}, (0.6, 0.6, 0.85), (0.8, 0.65, 0.92), _W,
     dict(near=("counter", "refrigerator"), aliases=("oven", "cooker", "range", "stovetop"))),
    ("microwave", (255, 204, 119), {"kitchen": 0.7}, (0.45, 0.35, 0.26), (0.55, 0.42, 0.32), _O,
     dict(near=("counter",), supports=("counter",), aliases=("microwave oven",))),
    ("washing machine", (221, 85, 0),
     {"laundry room": 1.0, "bathroom": 0.25, "kitchen": 0.1},
     (0.58, 0.55, 0.82), (0.62, 0.65, 0.88), _W,
     dict(near=("clothes dryer", "laundry basket"), aliases=("washer", "laundry machine"))),
    ("clothes dryer", (68, 34, 153), {"laundry room": 0.8}, (0.58, 0.55, 0.82),
     (0.62, 0.65, 0.88), _W,
     dict(near=("washing machine", "laundry basket"), aliases=("dryer", "tumble dryer"))),
    ("laundry basket", (85, 221, 17),
     {"laundry room": 0.6, "bathroom": 0.3, "bedroom": 0.2},
     (0.35, 0.3, 0.4), (0.55, 0.45, 0.65), _W,
     dict(near=("washing machine",), aliases=("laundry hamper", "hamper", "clothes basket"))),
    ("towel", (170, 221, 0), {"bathroom": 0.8, "kitchen": 0.2, "laundry room": 0.2},
     (0.3, 0.05, 0.5), (0.6, 0.08, 0.8), _H,
     dict(near=("bathtub", "sink", "toilet"), mount_height=(0.9, 1.2), max_count=2,
          aliases=("hand towel", "bath towel"))),
    ("mirror", (0, 136, 0), {"bathroom": 0.8, "hallway": 0.4, "bedroom": 0.3},
     (0.4, 0.03, 0.5), (0.9, 0.05, 1.0), _H,
     dict(near=("sink", "dresser"), mount_height=(1.0, 1.3), aliases=("wall mirror",))),
    ("painting", (0, 136, 136),
     {"living room": 0.7, "bedroom": 0.5, "hallway": 0.5, "dining room": 0.5, "office": 0.4},
     (0.4, 0.03, 0.3), (1.2, 0.06, 0.9), _H,
     dict(near=("sofa", "bed"), mount_height=(1.1, 1.5), max_count=2,
          aliases=("picture", "poster", "artwork", "picture frame", "paintings"))),
    ("trash can", (136, 119, 68), {"kitchen": 0.8, "office": 0.6, "bathroom": 0.5},
     (0.25, 0.25, 0.3), (0.4, 0.4, 0.7), _W,
     dict(near=("counter", "desk", "toilet"),
          aliases=("garbage can", "trash bin", "bin", "wastebasket", "dustbin"))),
    ("laptop", (34, 0, 255), {"office": 0.5, "bedroom": 0.15, "living room": 0.1},
     (0.32, 0.22, 0.2), (0.38, 0.26, 0.25), _O,
     dict(near=("desk",), supports=("desk", "coffee table", "dining table"),
          aliases=("notebook computer", "laptop computer"))),
    ("tv stand", (221, 255, 119), {"living room": 0.8, "bedroom": 0.2}, (1.0, 0.35, 0.45),
     (1.8, 0.5, 0.6), _W,
     dict(near=("tv_monitor", "sofa"), aliases=("tv cabinet", "media console", "tv table"))),
    ("side table", (34, 119, 255), {"living room": 0.5, "bedroom": 0.1}, (0.4, 0.4, 0.45),
     (0.6, 0.6, 0.6), _B, dict(near=("sofa", "armchair"), aliases=("end table",))),
    ("vase", (255, 68, 136), {"dining room": 0.4, "living room": 0.3}, (0.12, 0.12, 0.2),
     (0.25, 0.25, 0.45), _O,
     dict(near=("dining table",),
          supports=("dining table", "side table", "coffee table", "shelf", "dresser"))),
    ("shoe rack", (119, 187, 255), {"hallway": 0.6}, (0.6, 0.3, 0.4), (1.0, 0.35, 0.6), _W,
     dict(near=("coat rack", "bench"), aliases=("shoe cabinet", "shoe shelf"))),
    ("coat rack", (85, 187, 119), {"hallway": 0.5}, (0.4, 0.4, 1.7), (0.5, 0.5, 1.9), _W,
     dict(near=("shoe rack", "mirror"), aliases=("coat stand", "coat hanger"))),
    ("bench", (238, 187, 0), {"hallway": 0.3, "dining room": 0.15}, (1.0, 0.35, 0.42),
     (1.4, 0.45, 0.48), _W, dict(near=("shoe rack",))),
    ("filing cabinet", (0, 204, 187), {"office": 0.4}, (0.4, 0.55, 0.7), (0.5, 0.65, 1.3), _W,
     dict(near=("desk",), aliases=("file cabinet",))),
    ("shower", (0, 68, 136), {"bathroom": 0.4}, (0.8, 0.8, 2.0), (1.0, 1.0, 2.1), _W,
     dict(near=("toilet", "towel"), aliases=("shower stall", "shower cabin"))),
    ("book", (102, 136, 255), {"office": 0.6, "living room": 0.4, "bedroom": 0.3},
     (0.15, 0.2, 0.03), (0.25, 0.3, 0.06), _O,
     dict(near=("bookshelf", "shelf"),
          supports=("bookshelf", "shelf", "desk", "nightstand", "coffee table"), max_count=4,
          aliases=("books",))),
    ("pillow", (51, 221, 255), {"bedroom": 0.8, "living room": 0.5}, (0.4, 0.3, 0.12),
     (0.6, 0.45, 0.2), _O,
     dict(near=("bed", "sofa"), supports=("bed", "sofa", "armchair"), max_count=3,
          aliases=("cushion", "pillows"))),
    ("dog bed", (187, 136, 0), {"living room": 0.1, "bedroom": 0.05}, (0.6, 0.5, 0.15),
     (0.9, 0.7, 0.25), _W, dict(aliases=("pet bed",))),
    ("safe", (187, 51, 255), {"office": 0.15, "bedroom": 0.1}, (0.35, 0.35, 0.35),
     (0.5, 0.5, 0.6), _W, dict(aliases=("strongbox",))),
    ("toaster", (204, 102, 102), {"kitchen": 0.4}, (0.25, 0.15, 0.18), (0.35, 0.22, 0.22), _O,
     dict(near=("counter", "coffee machine"), supports=("counter",))),
    ("coffee machine", (187, 0, 0), {"kitchen": 0.5}, (0.2, 0.25, 0.3), (0.3, 0.4, 0.42), _O,
     dict(near=("counter", "toaster"), supports=("counter",),
          aliases=("coffee maker", "espresso machine"))),
    ("ottoman", (255, 0, 0), {"living room": 0.2}, (0.5, 0.5, 0.35), (0.8, 0.6, 0.45), _A,
     dict(near=("sofa", "armchair"), aliases=("footstool", "pouf"))),
    (GENERIC_CATEGORY, (160, 160, 160), {}, (0.1, 0.1, 0.1), (1.0, 1.0, 1.0), _F, dict()),
)

CATEGORY_INFO: dict[str, Category] = {
    row[0]: Category(
        name=row[0], index=i, color=row[1],
        rooms=tuple(sorted(row[2].items(), key=lambda kv: -kv[1])),
        size_min=row[3], size_max=row[4], placement=row[5], **row[6],
    )
    for i, row in enumerate(_CATEGORY_ROWS)
}
CATEGORIES: tuple[str, ...] = tuple(CATEGORY_INFO)
"""All category names, in index order."""

HM3D_CATEGORIES: tuple[str, ...] = ("chair", "bed", "plant", "toilet", "tv_monitor", "sofa")
"""The six HM3D ObjectNav goals; their indices equal Habitat's task category ids."""

PROCTHOR_OBJECT_TYPES: dict[str, str] = {
    "ArmChair": "armchair", "Bed": "bed", "Book": "book", "Chair": "chair",
    "ClothesDryer": "clothes dryer", "CoffeeMachine": "coffee machine",
    "CoffeeTable": "coffee table", "CounterTop": "counter", "Desk": "desk",
    "DeskLamp": "table lamp", "Desktop": "tv_monitor", "DiningTable": "dining table",
    "DogBed": "dog bed", "Dresser": "dresser", "FloorLamp": "floor lamp",
    "Footstool": "ottoman", "Fridge": "refrigerator", "GarbageCan": "trash can",
    "HandTowel": "towel", "HousePlant": "plant", "Laptop": "laptop",
    "LaundryHamper": "laundry basket", "Microwave": "microwave", "Ottoman": "ottoman",
    "Painting": "painting", "Pillow": "pillow", "Safe": "safe", "ShelvingUnit": "shelf",
    "SideTable": "side table", "Sink": "sink", "Sofa": "sofa", "Stool": "stool",
    "TVStand": "tv stand", "Television": "tv_monitor", "Toaster": "toaster",
    "Toilet": "toilet", "Towel": "towel", "Vase": "vase", "WashingMachine": "washing machine",
}
"""ProcTHOR objectType -> category. Every other type (pens, apples, boxes, ...) becomes
GENERIC_CATEGORY: it stays in the house as an obstacle but is no goal."""

PROCTHOR_ROOM_TYPES: dict[str, str] = {
    "Bedroom": "bedroom", "Bathroom": "bathroom", "Kitchen": "kitchen",
    "LivingRoom": "living room",
}
"""ProcTHOR roomType -> room type (ProcTHOR has only these four)."""


def _normalise(name: str) -> str:
    return " ".join(str(name).strip().lower().replace("_", " ").replace("-", " ").split())


_LOOKUP: dict[str, str] = {
    _normalise(alias): c.name for c in CATEGORY_INFO.values() for alias in (c.name, *c.aliases)
}


def canonical_category(name: str) -> str:
    """The vocabulary name for ``name`` or one of its aliases ("couch" -> "sofa")."""
    key = _normalise(name)
    if key in _LOOKUP:
        return _LOOKUP[key]
    if key.endswith("s") and key[:-1] in _LOOKUP:  # a plain plural: "beds"
        return _LOOKUP[key[:-1]]
    raise ValueError(
        f"unknown category {name!r}; valid categories: {', '.join(CATEGORIES)} "
        "(aliases such as 'tv', 'couch' or 'potted plant' are accepted too)"
    )


def category_index(name: str) -> int:
    """The stable integer index of a category (or alias), as stored in semantic images."""
    return CATEGORY_INFO[canonical_category(name)].index


def category_info(name: str) -> Category:
    return CATEGORY_INFO[canonical_category(name)]


def category_color(name: str) -> tuple[int, int, int]:
    return CATEGORY_INFO[canonical_category(name)].color


def room_type(name: str) -> str:
    """The vocabulary name of a room type; accepts "living_room" and ProcTHOR's "LivingRoom"."""
    if name in PROCTHOR_ROOM_TYPES:
        return PROCTHOR_ROOM_TYPES[name]
    key = _normalise(name)
    if key in ROOM_TYPE_INFO:
        return key
    raise ValueError(f"unknown room type {name!r}; valid room types: {', '.join(ROOM_TYPES)}")


def wall_color(room_type_name: str | None) -> tuple[int, int, int]:
    """Colour of a wall face: its room type's, or EXTERIOR_WALL_COLOR for None (outside)."""
    if room_type_name is None:
        return EXTERIOR_WALL_COLOR
    return ROOM_TYPE_INFO[room_type(room_type_name)].wall_color


def floor_color(room_type_name: str) -> tuple[int, int, int]:
    return ROOM_TYPE_INFO[room_type(room_type_name)].floor_color


def room_prior(room_type_name: str) -> dict[str, float]:
    """P(category | room type) for every category that room type may hold, likeliest first."""
    rt = room_type(room_type_name)
    prior = {
        c.name: p for c in CATEGORY_INFO.values() for room, p in c.rooms if room == rt
    }
    return dict(sorted(prior.items(), key=lambda kv: -kv[1]))


def likely_rooms(category: str) -> tuple[tuple[str, float], ...]:
    """(room type, P(category | room type)) pairs, likeliest first; empty for "object"."""
    return category_info(category).rooms


def co_occurring(category: str) -> tuple[str, ...]:
    """Categories usually found near this one, in either direction of the ``near`` lists."""
    name = canonical_category(category)
    declared = CATEGORY_INFO[name].near
    mentioned_by = tuple(c.name for c in CATEGORY_INFO.values() if name in c.near)
    return tuple(dict.fromkeys(declared + mentioned_by))
