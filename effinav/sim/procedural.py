"""Seeded procedural houses: typed rooms, walls with doorways and windows, furniture.

``generate_house(seed)`` always gives the same house for the same arguments, so an episode
is fully described by a seed. The steps:

1. **Floor plan**: up to four rooms split a rectangle recursively; from five rooms on, a
   hallway runs through the house with rooms of varied depth on both sides.
2. **Room types**: the larger rooms get the living room, dining room and bedrooms, the smaller
   the bathroom; a required category turns a room into the type that holds it.
3. **Doors** (0.9-1.1 m, enough for a 0.18 m radius robot) along a spanning tree of the rooms
   that share a wall, preferring the hallway and never passing through a bathroom when
   another way exists, so every room is reachable. **Windows** sit in exterior walls, with a
   sill piece below 0.9 m and a lintel above 2.1 m.
4. **Lanes**: strips 0.9 m wide from each door into its room (and between the doors of a
   room with several) are kept free, so furniture never cuts a route through the house.
5. **Furniture** from the priors of :mod:`effinav.sim.categories`: a room of type T gets
   category C with probability P(C | T), placed the way C stands (against a wall, on a desk,
   around a table). Boxes never intersect each other, the walls, the doorways or the lanes.
6. **Start**: a point on a lane of the hallway (or the largest room), clear of everything.

Every wall has two faces of half the thickness, one per side of the room boundary: the inner
face takes its room's id (and so its colour), the outer face of an exterior wall gets -1.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from effinav.polygon import distance_to_polygon
from effinav.sim import categories as cat
from effinav.sim.categories import Placement
from effinav.sim.house import Box, House, HouseObject, Room, Wall
from effinav.sim.walls import Opening, wall_pieces

WALL_HEIGHT = 2.7
WALL_THICKNESS = 0.1
DOOR_WIDTH = (0.9, 1.1)
DOOR_HEIGHT = 2.1
DOOR_CORNER_MARGIN = 0.25
"""Least distance from a doorway to the end of the shared wall it is cut in."""
DOOR_CLEARANCE = 0.9
"""Depth kept free of furniture on both sides of a doorway."""
WINDOW_WIDTH = (0.8, 1.4)
WINDOW_SILL = 0.9
WINDOW_HEAD = 2.1
MIN_ROOM_SIDE = 2.4
HALLWAY_FROM = 5
"""Houses with at least this many rooms get a hallway (counted among the rooms)."""
WALKWAY = 0.7
"""Free-standing furniture keeps at least this far from the walls."""
CORRIDOR_WIDTH = 0.9
"""Width of the lanes kept free of furniture (see _corridors), so that furniture never cuts
a route through the house nor shuts a room off behind its door."""
BODY_RADIUS = 0.18
START_CLEARANCE = BODY_RADIUS + 0.15
"""Distance from the start position to the nearest wall or object."""

ESSENTIAL = 0.95
"""Categories at least this likely in a room type are placed however they fit."""
_TRIES = 40
"""Random positions tried per object before giving up on it."""
_EPS = 1e-6

_SMALL_HOUSES = {
    1: (("living room",),),
    2: (("living room", "bathroom"), ("bedroom", "bathroom")),
    3: (("living room", "kitchen", "bathroom"), ("living room", "bedroom", "bathroom")),
}
_BASE_ROOMS = ("living room", "kitchen", "bedroom", "bathroom")
_EXTRA_ROOMS = ("dining room", "office", "bedroom", "laundry room", "bathroom", "bedroom")
_SIZE_RANK = {
    "living room": 0, "dining room": 1, "bedroom": 2, "kitchen": 3, "office": 4,
    "laundry room": 5, "bathroom": 6,
}
"""Larger rooms get the room types ranked first."""
_DEAD_ENDS = {"bathroom", "laundry room"}
"""Room types a door tree should not pass through."""
_STAGES = {
    Placement.WALL: 0, Placement.FREE: 0, Placement.BESIDE: 1, Placement.FACING: 1,
    Placement.ON: 2, Placement.HUNG: 3,
}
"""Furnishing order: anchors before what stands beside or on them, wall decoration last."""


@dataclass(frozen=True)
class _Rect:
    x0: float
    y0: float
    x1: float
    y1: float

    @property
    def area(self) -> float:
        return (self.x1 - self.x0) * (self.y1 - self.y0)

    def corners(self) -> np.ndarray:
        """Counter-clockwise from the lower-left corner."""
        return np.array([[self.x0, self.y0], [self.x1, self.y0], [self.x1, self.y1],
                         [self.x0, self.y1]])

    def sides(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(start, end) of the south, east, north and west sides, the room on their left."""
        c = self.corners()
        return [(c[i], c[(i + 1) % 4]) for i in range(4)]

    def shrunk(self, margin: float) -> _Rect:
        return _Rect(self.x0 + margin, self.y0 + margin, self.x1 - margin, self.y1 - margin)


def generate_house(
    seed: int, num_rooms: int | None = None, required_categories: Sequence[str] = (),
) -> House:
    """A reproducible house of ``num_rooms`` (1-10, drawn from 2-8 when None) typed rooms
    holding at least one object of every category in ``required_categories``."""
    rng = np.random.default_rng(seed)
    required = list(dict.fromkeys(cat.canonical_category(c) for c in required_categories))
    if num_rooms is None:
        num_rooms = int(rng.integers(2, 9))
    if not 1 <= num_rooms <= 10:
        raise ValueError(f"num_rooms must be between 1 and 10, got {num_rooms}")
    house_id = f"gen-{seed}"

    while True:  # until the rooms share enough wall for a door tree (split plans may not)
        rects, hallway = _floor_plan(rng, num_rooms)
        types = _assign_room_types(rng, rects, hallway, required)
        doors = _doors(rng, rects, types, hallway)
        if doors is not None:
            break
    windows = _windows(rng, rects, types)
    rooms = [Room(i, types[i], r.corners()) for i, r in enumerate(rects)]
    walls = _walls(rects, doors + windows)

    start_room = hallway if hallway is not None else _largest(rects)
    lanes = _corridors(rects, doors, start_room)
    furnisher = _Furnisher(rng, rects, types, doors, windows, lanes)
    for category in required:
        if not furnisher.place_required(category):
            raise RuntimeError(f"house {house_id}: no room had space for required {category!r}")
    for room_id in range(len(rects)):
        furnisher.furnish(room_id)

    return House(
        house_id=house_id, rooms=rooms, walls=walls, objects=furnisher.objects,
        wall_height=WALL_HEIGHT, start=_start_pose(rng, lanes, walls, furnisher.objects),
        metadata={"source": "procedural", "seed": seed, "required_categories": required},
    )


# -- floor plan ------------------------------------------------------------------------------

def _floor_plan(rng: np.random.Generator, num_rooms: int) -> tuple[list[_Rect], int | None]:
    """Room rectangles and the index of the hallway (None when the house has none)."""
    if num_rooms >= HALLWAY_FROM:
        return _hallway_plan(rng, num_rooms), 0
    while True:
        rects = _split_plan(rng, num_rooms)
        if rects is not None:
            return rects, None


def _hallway_plan(rng: np.random.Generator, num_rooms: int) -> list[_Rect]:
    """A hallway along x with rooms of their own depth above and below it."""
    rooms = num_rooms - 1
    above, below = (rooms + 1) // 2, rooms // 2
    widths_above = rng.uniform(2.8, 4.2, above)
    length = float(widths_above.sum())
    weights = rng.uniform(0.85, 1.15, below)
    widths_below = length * weights / weights.sum()
    hall_width = float(rng.uniform(1.4, 1.8))
    depths_below = rng.uniform(3.0, 4.4, below)
    hall_y0 = float(depths_below.max())
    hall_y1 = hall_y0 + hall_width
    rects = [_Rect(0.0, hall_y0, length, hall_y1)]
    x = 0.0
    for width in widths_above:
        rects.append(_Rect(x, hall_y1, x + width, hall_y1 + float(rng.uniform(3.0, 4.4))))
        x += width
    x = 0.0
    for width, depth in zip(widths_below, depths_below, strict=True):
        end = length if len(rects) == num_rooms - 1 else x + width  # no rounding gap at the end
        rects.append(_Rect(x, hall_y0 - float(depth), end, hall_y0))
        x = end
    return rects


def _split_plan(rng: np.random.Generator, num_rooms: int) -> list[_Rect] | None:
    """A rectangle split recursively (largest room first), or None when a split got too thin."""
    area = num_rooms * float(rng.uniform(14.0, 22.0)) if num_rooms > 1 else rng.uniform(16, 30)
    aspect = float(rng.uniform(1.0, 1.5))
    width = math.sqrt(area * aspect)
    rects = [_Rect(0.0, 0.0, width, area / width)]
    while len(rects) < num_rooms:
        rects.sort(key=lambda r: -r.area)
        r = rects.pop(0)
        f = float(rng.uniform(0.35, 0.65))
        if r.x1 - r.x0 >= r.y1 - r.y0:
            x = r.x0 + f * (r.x1 - r.x0)
            parts = [_Rect(r.x0, r.y0, x, r.y1), _Rect(x, r.y0, r.x1, r.y1)]
        else:
            y = r.y0 + f * (r.y1 - r.y0)
            parts = [_Rect(r.x0, r.y0, r.x1, y), _Rect(r.x0, y, r.x1, r.y1)]
        if min(min(p.x1 - p.x0, p.y1 - p.y0) for p in parts) < MIN_ROOM_SIDE:
            return None
        rects.extend(parts)
    return rects


def _assign_room_types(
    rng: np.random.Generator, rects: list[_Rect], hallway: int | None, required: list[str],
) -> list[str]:
    """One room type per rectangle: the bigger the room, the more public its type."""
    count = len(rects) - (hallway is not None)
    if count in _SMALL_HOUSES:
        options = _SMALL_HOUSES[count]
        wanted = list(options[int(rng.integers(len(options)))])
    else:
        extras = rng.permutation(len(_EXTRA_ROOMS))[: count - 4]
        wanted = list(_BASE_ROOMS) + [_EXTRA_ROOMS[i] for i in extras]
    available = set(wanted) | ({"hallway"} if hallway is not None else set())
    homes: set[str] = set()  # room types a required category lives in: not to be replaced
    for category in required:
        rooms = dict(cat.likely_rooms(category))
        natural = {t for t, p in rooms.items() if p >= 0.5}
        if natural & available:
            homes |= natural & available
            continue
        best = next((t for t in rooms if t in _SIZE_RANK), None)  # no hallway to add
        replaceable = [i for i, t in enumerate(wanted) if t not in homes]
        if best is not None and replaceable:
            available.discard(wanted[replaceable[-1]])
            wanted[replaceable[-1]] = best
            available.add(best)
            homes.add(best)
    wanted.sort(key=lambda t: _SIZE_RANK[t])
    order = sorted((i for i in range(len(rects)) if i != hallway), key=lambda i: -rects[i].area)
    types = ["hallway"] * len(rects)
    for i, room_type in zip(order, wanted, strict=True):
        types[i] = room_type
    return types


# -- doors, windows, walls -------------------------------------------------------------------

def _largest(rects: list[_Rect]) -> int:
    return max(range(len(rects)), key=lambda i: rects[i].area)


def _shared_edge(r: _Rect, s: _Rect) -> tuple[np.ndarray, np.ndarray] | None:
    """The floor segment two rectangles share, if they touch along a side."""
    for xr, xs in ((r.x1, s.x0), (r.x0, s.x1)):
        if abs(xr - xs) < _EPS:
            lo, hi = max(r.y0, s.y0), min(r.y1, s.y1)
            if hi - lo > _EPS:
                return np.array([xr, lo]), np.array([xr, hi])
    for yr, ys in ((r.y1, s.y0), (r.y0, s.y1)):
        if abs(yr - ys) < _EPS:
            lo, hi = max(r.x0, s.x0), min(r.x1, s.x1)
            if hi - lo > _EPS:
                return np.array([lo, yr]), np.array([hi, yr])
    return None


def _doors(
    rng: np.random.Generator, rects: list[_Rect], types: list[str], hallway: int | None,
) -> list[Opening] | None:
    """Doorways along a random spanning tree of the rooms, or None if the plan is not
    connected through walls long enough for a door."""
    need = DOOR_WIDTH[1] + 2 * DOOR_CORNER_MARGIN
    edges = {}
    for i in range(len(rects)):
        for j in range(i + 1, len(rects)):
            seg = _shared_edge(rects[i], rects[j])
            if seg is not None and np.linalg.norm(seg[1] - seg[0]) >= need:
                edges[(i, j)] = seg
    root = hallway if hallway is not None else _largest(rects)
    reached, doors = {root}, []
    while len(reached) < len(rects):
        crossing = [e for e in edges if (e[0] in reached) != (e[1] in reached)]
        if not crossing:
            return None
        preferred = [e for e in crossing if hallway in e] or [
            e for e in crossing
            if types[e[0] if e[0] in reached else e[1]] not in _DEAD_ENDS
        ] or crossing
        i, j = preferred[int(rng.integers(len(preferred)))]
        reached.update((i, j))
        a, b = edges[(i, j)]
        length = float(np.linalg.norm(b - a))
        width = float(rng.uniform(*DOOR_WIDTH))
        start = float(rng.uniform(DOOR_CORNER_MARGIN, length - DOOR_CORNER_MARGIN - width))
        u = (b - a) / length
        doors.append(Opening(tuple(a + u * start), tuple(a + u * (start + width)), 0.0,
                             DOOR_HEIGHT))
    return doors


def _exterior_parts(index: int, rects: list[_Rect]) -> list[tuple[np.ndarray, np.ndarray]]:
    """The pieces of a room's sides that no other room shares: the house's outer walls."""
    parts = []
    for start, end in rects[index].sides():
        length = float(np.linalg.norm(end - start))
        u = (end - start) / length
        shared = []
        for j, other in enumerate(rects):
            seg = _shared_edge(rects[index], other) if j != index else None
            if seg is None:
                continue
            s = sorted(float((p - start) @ u) for p in seg)
            off_line = abs(float(u[0] * (seg[0][1] - start[1]) - u[1] * (seg[0][0] - start[0])))
            if off_line < _EPS and s[1] > _EPS and s[0] < length - _EPS:
                shared.append((max(s[0], 0.0), min(s[1], length)))
        t = 0.0
        for lo, hi in sorted(shared) + [(length, length)]:
            if lo - t > _EPS:
                parts.append((start + u * t, start + u * lo))
            t = max(t, hi)
    return parts


def _windows(rng: np.random.Generator, rects: list[_Rect], types: list[str]) -> list[Opening]:
    """At most one window per stretch of exterior wall long enough for one."""
    windows = []
    for i in range(len(rects)):
        chance = 0.3 if types[i] == "hallway" else 0.6
        for a, b in _exterior_parts(i, rects):
            length = float(np.linalg.norm(b - a))
            if length < WINDOW_WIDTH[0] + 0.8 or rng.random() > chance:
                continue
            width = float(rng.uniform(WINDOW_WIDTH[0], min(WINDOW_WIDTH[1], length - 0.8)))
            start = float(rng.uniform(0.4, length - 0.4 - width))
            u = (b - a) / length
            windows.append(Opening(tuple(a + u * start), tuple(a + u * (start + width)),
                                   WINDOW_SILL, WINDOW_HEAD))
    return windows


def _walls(rects: list[_Rect], openings: list[Opening]) -> list[Wall]:
    """Inner faces for every room side, outer faces (room_id -1) for the exterior parts."""
    half = WALL_THICKNESS / 2.0
    walls = []
    for i, rect in enumerate(rects):
        for start, end in rect.sides():
            boxes = wall_pieces(start, end, WALL_HEIGHT, half, half / 2.0, openings)
            walls.extend(Wall(b, i) for b in boxes)
        for start, end in _exterior_parts(i, rects):
            boxes = wall_pieces(start, end, WALL_HEIGHT, half, -half / 2.0, openings)
            walls.extend(Wall(b, -1) for b in boxes)
    return walls


def _corridors(
    rects: list[_Rect], doors: list[Opening], start_room: int,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Centre lines (start, end) of the lanes to keep free. In the start room and in every
    room with two or more doors, an L runs from each door to the room's centre, so the doors
    stay connected; in other rooms a lane runs from the door to the room's middle line, so
    furniture by the door cannot shut the room off (a dining table still fits beside it)."""
    lanes = []
    for i, r in enumerate(rects):
        hub = np.array([(r.x0 + r.x1) / 2.0, (r.y0 + r.y1) / 2.0])
        entries = [e for e in (_entry(r, door) for door in doors) if e is not None]
        through = i == start_room or len(entries) >= 2
        if i == start_room:
            lanes.append((hub, hub))  # the start room's centre is free even without doors
        for point, along_x in entries:
            corner = np.array([point[0], hub[1]]) if along_x else np.array([hub[0], point[1]])
            lanes += [(point, corner), (corner, hub)] if through else [(point, corner)]
    return lanes


def _entry(r: _Rect, door: Opening) -> tuple[np.ndarray, bool] | None:
    """Where a door of room ``r`` opens into it (half the door clearance in from the door's
    middle), and whether the door is in a wall along x; None for another room's door."""
    middle = (np.asarray(door.a) + np.asarray(door.b)) / 2.0
    x, y = middle
    step = DOOR_CLEARANCE / 2.0
    if r.x0 - _EPS <= x <= r.x1 + _EPS:
        for line, inward in ((r.y0, step), (r.y1, -step)):
            if abs(y - line) < _EPS:
                return middle + np.array([0.0, inward]), True
    if r.y0 - _EPS <= y <= r.y1 + _EPS:
        for line, inward in ((r.x0, step), (r.x1, -step)):
            if abs(x - line) < _EPS:
                return middle + np.array([inward, 0.0]), False
    return None


def _lane_zone(lane: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    half = CORRIDOR_WIDTH / 2.0
    (ax, ay), (bx, by) = lane
    return np.array([min(ax, bx) - half, min(ay, by) - half, 0.0,
                     max(ax, bx) + half, max(ay, by) + half, WALL_HEIGHT])


# -- furniture -------------------------------------------------------------------------------

_SIDE_YAWS = (0.0, math.pi / 2.0, math.pi, -math.pi / 2.0)
"""Yaw of an object backing onto the south, east, north and west wall: its local +y (front)
points into the room."""


def _extent(yaw: float, width: float, depth: float) -> tuple[float, float]:
    """Half extents in x and y of a box rotated by a multiple of 90 degrees."""
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    return (c * width + s * depth) / 2.0, (s * width + c * depth) / 2.0


def _aabb(box: Box) -> np.ndarray:
    hx, hy = _extent(box.yaw, box.size[0], box.size[1])
    x, y, _ = box.center
    return np.array([x - hx, y - hy, box.z_min, x + hx, y + hy, box.z_max])


def _opening_zone(opening: Opening, depth: float, bottom: float, top: float) -> np.ndarray:
    """The box reaching ``depth`` to both sides of an (axis-aligned) opening."""
    (ax, ay), (bx, by) = opening.a, opening.b
    dx, dy = (0.1, depth) if abs(ay - by) < _EPS else (depth, 0.1)
    return np.array([min(ax, bx) - dx, min(ay, by) - dy, bottom,
                     max(ax, bx) + dx, max(ay, by) + dy, top])


class _Furnisher:
    """Places objects one at a time, each clear of everything placed before it."""

    def __init__(
        self, rng: np.random.Generator, rects: list[_Rect], types: list[str],
        doors: list[Opening], windows: list[Opening],
        lanes: list[tuple[np.ndarray, np.ndarray]],
    ) -> None:
        self.rng = rng
        self.types = types
        self.interiors = [r.shrunk(WALL_THICKNESS / 2.0 + 0.01) for r in rects]
        self.objects: list[HouseObject] = []
        # Boxes (x0, y0, z0, x1, y1, z1) no new object may cut: the zones in front of doors,
        # in front of windows (above the sill) and along the lanes, then every object placed.
        self.taken = [_opening_zone(d, DOOR_CLEARANCE, 0.0, WALL_HEIGHT) for d in doors]
        self.taken += [_opening_zone(w, 0.6, WINDOW_SILL + 0.05, WINDOW_HEAD) for w in windows]
        self.taken += [_lane_zone(lane) for lane in lanes]

    def furnish(self, room_id: int) -> None:
        """Draw the room's furniture from P(category | room type); the room type's essentials
        (a bedroom's bed) are placed however they fit."""
        prior = cat.room_prior(self.types[room_id])
        order = sorted(prior, key=lambda c: (_STAGES[cat.CATEGORY_INFO[c].placement], -prior[c]))
        for name in order:
            if self.rng.random() < prior[name]:
                count = int(self.rng.integers(1, cat.CATEGORY_INFO[name].max_count + 1))
                for _ in range(count):
                    self.place(name, room_id, forced=prior[name] >= ESSENTIAL)

    def place_required(self, name: str) -> bool:
        """Place one ``name`` in the room that most likely holds it, else in any room."""
        prior = dict(cat.likely_rooms(name))
        rooms = sorted(range(len(self.types)), key=lambda i: -prior.get(self.types[i], 0.0))
        return any(self.place(name, room_id, forced=True) for room_id in rooms)

    def place(self, name: str, room_id: int, forced: bool = False) -> bool:
        """Try to place one object; ``forced`` tries harder, adds a support for an ON object
        that has none and puts a BESIDE / FACING / FREE object against a wall if need be."""
        info = cat.CATEGORY_INFO[name]
        if info.placement is Placement.ON and forced and not any(
            o.room_id == room_id and o.category in info.supports for o in self.objects
        ):
            self.place(info.supports[0], room_id, forced=True)
        tries = _TRIES * (3 if forced else 1)
        if self._try(info, info.placement, room_id, tries):
            return True
        fallback = info.placement in (Placement.BESIDE, Placement.FACING, Placement.FREE)
        return forced and fallback and self._try(info, Placement.WALL, room_id, tries)

    def _try(self, info: cat.Category, placement: Placement, room_id: int, tries: int) -> bool:
        for _ in range(tries):
            box = self._candidate(info, placement, room_id)
            if box is not None and self._fits(box, room_id):
                self.objects.append(HouseObject(len(self.objects) + 1, info.name, box, room_id))
                self.taken.append(_aabb(box))
                return True
        return False

    def _fits(self, box: Box, room_id: int) -> bool:
        a = _aabb(box)
        r = self.interiors[room_id]
        if a[0] < r.x0 - _EPS or a[1] < r.y0 - _EPS or a[3] > r.x1 + _EPS or a[4] > r.y1 + _EPS:
            return False
        if a[5] > WALL_HEIGHT - 0.05:
            return False
        if not self.taken:
            return True
        b = np.array(self.taken)
        overlap = (a[:3] < b[:, 3:] - _EPS) & (b[:, :3] < a[3:] - _EPS)
        return not bool(overlap.all(axis=1).any())

    def _size(self, info: cat.Category) -> tuple[float, float, float]:
        return tuple(float(v) for v in self.rng.uniform(info.size_min, info.size_max))

    def _candidate(self, info: cat.Category, placement: Placement, room_id: int) -> Box | None:
        """One random pose for an object of ``info``, or None when it has nothing to go by."""
        w, d, h = self._size(info)
        r = self.interiors[room_id]
        rng = self.rng
        if placement in (Placement.WALL, Placement.HUNG):
            side = int(rng.integers(4))
            yaw = _SIDE_YAWS[side]
            hx, hy = _extent(yaw, w, d)
            if r.x1 - r.x0 <= 2 * hx or r.y1 - r.y0 <= 2 * hy:
                return None
            x = float(rng.uniform(r.x0 + hx, r.x1 - hx))
            y = float(rng.uniform(r.y0 + hy, r.y1 - hy))
            if side == 0:
                y = r.y0 + hy
            elif side == 1:
                x = r.x1 - hx
            elif side == 2:
                y = r.y1 - hy
            else:
                x = r.x0 + hx
            bottom = float(rng.uniform(*info.mount_height)) if placement is Placement.HUNG else 0
            return Box((x, y, bottom + h / 2.0), (w, d, h), yaw)
        if placement is Placement.FREE:
            yaw = _SIDE_YAWS[int(rng.integers(2))]
            hx, hy = _extent(yaw, w, d)
            lo_x, hi_x = r.x0 + WALKWAY + hx, r.x1 - WALKWAY - hx
            lo_y, hi_y = r.y0 + WALKWAY + hy, r.y1 - WALKWAY - hy
            if lo_x > hi_x or lo_y > hi_y:
                return None
            return Box((float(rng.uniform(lo_x, hi_x)), float(rng.uniform(lo_y, hi_y)), h / 2.0),
                       (w, d, h), yaw)
        kinds = info.supports if placement is Placement.ON else info.near
        anchors = [o for o in self.objects if o.room_id == room_id and o.category in kinds]
        if not anchors:
            return None
        anchor = anchors[int(rng.integers(len(anchors)))].box
        if placement is Placement.ON:
            return _on_top(rng, anchor, w, d, h)
        if placement is Placement.BESIDE:
            return _beside(rng, anchor, w, d, h)
        return _facing(rng, anchor, w, d, h)


def _local_to_world(anchor: Box, lx: float, ly: float) -> tuple[float, float]:
    c, s = math.cos(anchor.yaw), math.sin(anchor.yaw)
    return anchor.center[0] + c * lx - s * ly, anchor.center[1] + s * lx + c * ly


def _on_top(rng: np.random.Generator, support: Box, w: float, d: float, h: float) -> Box:
    """Resting on the support's top, inside its outline, turned like it."""
    sw, sd = support.size[0], support.size[1]
    w, d = min(w, 0.9 * sw), min(d, 0.9 * sd)
    lx = float(rng.uniform(-(sw - w) / 2.0, (sw - w) / 2.0))
    ly = float(rng.uniform(-(sd - d) / 2.0, (sd - d) / 2.0))
    x, y = _local_to_world(support, lx, ly)
    return Box((x, y, support.z_max + h / 2.0), (w, d, h), support.yaw)


def _beside(rng: np.random.Generator, anchor: Box, w: float, d: float, h: float) -> Box:
    """Left or right of the anchor, backs aligned (a nightstand by a bed)."""
    side = 1.0 if rng.random() < 0.5 else -1.0
    gap = float(rng.uniform(0.02, 0.15))
    lx = side * (anchor.size[0] / 2.0 + gap + w / 2.0)
    ly = -anchor.size[1] / 2.0 + d / 2.0
    x, y = _local_to_world(anchor, lx, ly)
    return Box((x, y, h / 2.0), (w, d, h), anchor.yaw)


def _facing(rng: np.random.Generator, anchor: Box, w: float, d: float, h: float) -> Box:
    """In front of or beside the anchor, turned towards it (a chair at a table)."""
    direction = int(rng.integers(4))  # front, right, back, left in the anchor's frame
    dx, dy = ((0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0))[direction]
    reach = anchor.size[1] / 2.0 if dx == 0.0 else anchor.size[0] / 2.0
    span = anchor.size[0] / 2.0 if dx == 0.0 else anchor.size[1] / 2.0
    shift = float(rng.uniform(-1.0, 1.0)) * max(span - w / 2.0, 0.0)
    distance = reach + float(rng.uniform(0.05, 0.45)) + d / 2.0
    lx, ly = dx * distance + dy * shift, dy * distance + dx * shift
    x, y = _local_to_world(anchor, lx, ly)
    c, s = math.cos(anchor.yaw), math.sin(anchor.yaw)
    wx, wy = c * dx - s * dy, s * dx + c * dy  # the direction from the anchor, in the world
    yaw = math.atan2(wx, -wy)  # local +y (the front) points back at the anchor
    return Box((x, y, h / 2.0), (w, d, h), yaw)


# -- start pose ------------------------------------------------------------------------------

def _start_pose(
    rng: np.random.Generator, lanes: list[tuple[np.ndarray, np.ndarray]], walls: list[Wall],
    objects: list[HouseObject],
) -> tuple[float, float, float]:
    """A point on a lane (so every room is reachable from it) START_CLEARANCE from every
    wall and low object, facing a random way."""
    footprints = [w.box.footprint() for w in walls] + [
        o.box.footprint() for o in objects if o.box.z_min < 1.0
    ]
    picks = rng.integers(len(lanes), size=200)
    t = rng.uniform(0.0, 1.0, 200)[:, None]
    starts = np.array([lanes[i][0] for i in picks])
    ends = np.array([lanes[i][1] for i in picks])
    points = starts + t * (ends - starts)
    clear = np.ones(len(points), dtype=bool)
    for polygon in footprints:
        clear &= distance_to_polygon(points, polygon) >= START_CLEARANCE
    if not clear.any():
        raise RuntimeError("no free start position on the lanes of the start room")
    x, y = points[int(np.argmax(clear))]
    return float(x), float(y), float(rng.uniform(-math.pi, math.pi))
