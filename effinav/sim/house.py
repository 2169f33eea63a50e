"""The house model every simulator part shares: rooms, walls, objects as oriented boxes.

A house is pure geometry plus labels. The procedural generator and the ProcTHOR loader both
produce one; the renderer, the navigable grid and the episode maker consume it. Coordinates
are in the world frame of :mod:`effinav.types` (z up, floor at z = 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from effinav.polygon import distance_to_polygon


@dataclass(frozen=True)
class Box:
    """An oriented box: centre (x, y, z), full size (sx, sy, sz), rotated by ``yaw`` about z."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0

    def footprint(self) -> np.ndarray:
        """The 4 floor-plane corners (x, y) of the box, counter-clockwise, shape (4, 2)."""
        cx, cy, _ = self.center
        hx, hy = self.size[0] / 2.0, self.size[1] / 2.0
        corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        rot = np.array([[c, -s], [s, c]])
        return corners @ rot.T + np.array([cx, cy])

    @property
    def z_min(self) -> float:
        return self.center[2] - self.size[2] / 2.0

    @property
    def z_max(self) -> float:
        return self.center[2] + self.size[2] / 2.0


@dataclass
class Room:
    """A room: its type (see effinav.sim.categories.ROOM_TYPES) and floor polygon (N x 2)."""

    room_id: int
    room_type: str
    polygon: np.ndarray


@dataclass
class Wall:
    """One solid wall piece. Doorways and windows are gaps between pieces, so a wall with a
    door is stored as several boxes; ``room_id`` is the room whose colour the piece takes
    (-1 for an exterior face)."""

    box: Box
    room_id: int = -1


@dataclass
class HouseObject:
    """A labelled object. ``category`` is one of effinav.sim.categories.CATEGORIES."""

    instance_id: int
    category: str
    box: Box
    room_id: int = -1
    source_type: str = ""
    """The name the object had in its source (a ProcTHOR objectType, for example)."""


@dataclass
class House:
    """A whole house. ``start`` is an optional suggested start pose ``(x, y, yaw)``."""

    house_id: str
    rooms: list[Room]
    walls: list[Wall]
    objects: list[HouseObject]
    wall_height: float = 2.7
    start: tuple[float, float, float] | None = None
    metadata: dict = field(default_factory=dict)

    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) over rooms and walls."""
        pts = [r.polygon for r in self.rooms] + [w.box.footprint() for w in self.walls]
        allp = np.concatenate(pts, axis=0)
        return (
            float(allp[:, 0].min()),
            float(allp[:, 1].min()),
            float(allp[:, 0].max()),
            float(allp[:, 1].max()),
        )

    def categories(self) -> set[str]:
        return {o.category for o in self.objects}

    def objects_of(self, category: str) -> list[HouseObject]:
        return [o for o in self.objects if o.category == category]

    def room(self, room_id: int) -> Room | None:
        for r in self.rooms:
            if r.room_id == room_id:
                return r
        return None

    def room_holding(self, obj: HouseObject) -> Room | None:
        """The room ``obj`` stands in: its ``room_id``'s, else the room whose floor holds its
        centre; None when it stands in no room."""
        room = self.room(obj.room_id)
        if room is None:
            centre = obj.box.center[:2]
            room = next((r for r in self.rooms if distance_to_polygon(centre, r.polygon) == 0),
                        None)
        return room
