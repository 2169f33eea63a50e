"""Hand-made houses for the renderer and kinematics tests: geometry simple enough that the
expected depth, labels and collisions can be worked out on paper."""

from __future__ import annotations

import numpy as np

from effinav.sim.house import Box, House, HouseObject, Room, Wall

WALL_T = 0.1
"""Wall thickness; walls stand outside the floor polygon, so their inner faces lie on it."""


def rect(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)


def enclosing_walls(x0, y0, x1, y1, height, room_id=0) -> list[Wall]:
    """Four wall boxes whose inner faces are the rectangle's sides."""
    t, zc = WALL_T, height / 2
    xm, ym, lx, ly = (x0 + x1) / 2, (y0 + y1) / 2, x1 - x0 + 2 * t, y1 - y0 + 2 * t
    boxes = [
        Box((x1 + t / 2, ym, zc), (t, ly, height)),
        Box((x0 - t / 2, ym, zc), (t, ly, height)),
        Box((xm, y1 + t / 2, zc), (lx, t, height)),
        Box((xm, y0 - t / 2, zc), (lx, t, height)),
    ]
    return [Wall(b, room_id) for b in boxes]


def box_room(
    size_x: float = 4.0, size_y: float = 3.0, objects: list[HouseObject] | None = None,
    room_type: str = "bedroom", wall_height: float = 2.7,
) -> House:
    """One rectangular room [0, size_x] x [0, size_y] with walls all round."""
    room = Room(0, room_type, rect(0, 0, size_x, size_y))
    walls = enclosing_walls(0, 0, size_x, size_y, wall_height)
    return House("box_room", [room], walls, list(objects or []), wall_height=wall_height)


def two_room_house() -> House:
    """Two rooms of different types side by side, split by a wall with a 1 m doorway."""
    h = 2.7
    rooms = [Room(0, "bedroom", rect(0, 0, 4, 4)), Room(1, "kitchen", rect(4, 0, 8, 4))]
    walls = enclosing_walls(0, 0, 8, 4, h, room_id=-1)
    walls += [
        Wall(Box((4.0, 0.75, h / 2), (0.1, 1.5, h)), 0),
        Wall(Box((4.0, 3.25, h / 2), (0.1, 1.5, h)), 1),
    ]
    return House("two_rooms", rooms, walls, [], wall_height=h)


def furnished_house(rooms_x: int = 4, rooms_y: int = 3, objects_per_room: int = 16,
                    seed: int = 0) -> House:
    """A grid of 4 m x 4 m rooms with doorways and random furniture: a stand-in for a
    realistic house in the renderer benchmark (about 200 boxes)."""
    rng = np.random.default_rng(seed)
    h, size = 2.7, 4.0
    types = ["bedroom", "kitchen", "living_room", "bathroom"]
    rooms, walls, objects = [], [], []
    for i in range(rooms_x):
        for j in range(rooms_y):
            rid = i * rooms_y + j
            x0, y0 = i * size, j * size
            rooms.append(Room(rid, types[rid % len(types)], rect(x0, y0, x0 + size, y0 + size)))
            for _ in range(objects_per_room):
                sx, sy, sz = rng.uniform(0.3, 1.2, 3)
                cx, cy = rng.uniform(x0 + 0.7, x0 + size - 0.7, 2)
                box = Box((cx, cy, sz / 2), (sx, sy, sz), float(rng.uniform(0, np.pi)))
                objects.append(HouseObject(len(objects), "chair", box, rid))
    walls += enclosing_walls(0, 0, rooms_x * size, rooms_y * size, h)
    for i in range(1, rooms_x):  # interior walls along x = i * size, doorway in each room
        for j in range(rooms_y):
            y0 = j * size
            walls.append(Wall(Box((i * size, y0 + 0.75, h / 2), (0.1, 1.5, h)), i * rooms_y + j))
            walls.append(Wall(Box((i * size, y0 + 3.25, h / 2), (0.1, 1.5, h)), i * rooms_y + j))
    for j in range(1, rooms_y):
        for i in range(rooms_x):
            x0 = i * size
            walls.append(Wall(Box((x0 + 0.75, j * size, h / 2), (1.5, 0.1, h)), i * rooms_y + j))
            walls.append(Wall(Box((x0 + 3.25, j * size, h / 2), (1.5, 0.1, h)), i * rooms_y + j))
    return House("furnished", rooms, walls, objects, wall_height=h)
