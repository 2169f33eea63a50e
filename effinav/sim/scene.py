"""A House turned into an open3d ray-casting scene plus per-geometry label tables.

Every object box, wall box, room floor and room ceiling becomes one open3d geometry, so the
``geometry_ids`` image that ``cast_rays`` returns indexes straight into the tables kept here
(category, instance, room, colour). Ceilings sit at ``house.wall_height`` so a camera cannot
see over a wall into the next room. Triangle normals are stored once, globally, so that the
renderer can shade each triangle with a table lookup instead of per-pixel lighting.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
import open3d as o3d

from effinav.sim import categories
from effinav.sim.house import Box, House
from effinav.sim.triangulate import triangulate_polygon

CEILING_COLOR = (236, 234, 228)
"""Ceilings are one neutral off-white: they carry no information, they only block the view."""


class Part(enum.IntEnum):
    """What a geometry of the scene is."""

    OBJECT = 0
    WALL = 1
    FLOOR = 2
    CEILING = 3


def box_mesh(box: Box) -> tuple[np.ndarray, np.ndarray]:
    """(8 x 3 vertices, 12 x 3 triangles) of an oriented box, triangles wound outwards and
    listed face by face (triangles 2k and 2k + 1 make face k)."""
    foot = box.footprint()
    bottom = np.column_stack([foot, np.full(4, box.z_min)])
    top = np.column_stack([foot, np.full(4, box.z_max)])
    vertices = np.concatenate([bottom, top])
    tris = [(0, 2, 1), (0, 3, 2), (4, 5, 6), (4, 6, 7)]
    for i in range(4):
        j = (i + 1) % 4
        tris += [(i, j, 4 + j), (i, 4 + j, 4 + i)]
    return vertices, np.asarray(tris, dtype=np.int64)


def floor_mesh(polygon: np.ndarray, z: float, facing_up: bool) -> tuple[np.ndarray, np.ndarray]:
    """A flat polygon at height ``z``; triangles face up (floors) or down (ceilings)."""
    corners, tris = triangulate_polygon(polygon)
    vertices = np.column_stack([corners, np.full(len(corners), z)])
    return vertices, (tris if facing_up else tris[:, ::-1].copy())


def triangle_normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Unit normals (right-hand winding) of each triangle; degenerate triangles get +z."""
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(length > 1e-12, n / np.maximum(length, 1e-12), np.array([0.0, 0.0, 1.0]))
    return n


@dataclass
class Scene:
    """The ray-casting scene and its lookup tables, all indexed by open3d geometry id."""

    house: House
    raycaster: o3d.t.geometry.RaycastingScene
    part: np.ndarray
    """int8 [G]: the Part of each geometry."""
    semantic: np.ndarray
    """int32 [G]: category index for objects, -1 for walls, floors and ceilings."""
    instance: np.ndarray
    """int32 [G]: object instance id, -1 for walls, floors and ceilings."""
    room_id: np.ndarray
    """int32 [G]: the room the geometry belongs to (-1 unknown / exterior)."""
    color: np.ndarray
    """uint8 [G, 3]: base RGB colour."""
    tri_offset: np.ndarray
    """int64 [G]: index of each geometry's first triangle in ``tri_normal``."""
    tri_normal: np.ndarray
    """float32 [T, 3]: world-frame unit normal of every triangle of the scene."""
    tri_face: np.ndarray
    """int32 [T]: scene-wide id of the flat face each triangle belongs to (a box side, a whole
    floor), so that the renderer can outline faces."""

    @property
    def num_geometries(self) -> int:
        return len(self.part)

    def cast_rays(self, rays: o3d.core.Tensor) -> dict[str, o3d.core.Tensor]:
        """Bare open3d ray cast (what the renderer calls; also the benchmark's reference)."""
        return self.raycaster.cast_rays(rays)


class _SceneBuilder:
    """Accumulates geometries and their labels in geometry-id order."""

    def __init__(self) -> None:
        self.raycaster = o3d.t.geometry.RaycastingScene()
        self.rows: list[tuple[int, int, int, int, tuple[int, int, int]]] = []
        self.offsets: list[int] = []
        self.normals: list[np.ndarray] = []
        self.faces: list[np.ndarray] = []
        self.num_triangles = 0
        self.num_faces = 0

    def add(self, mesh, part: Part, semantic: int, instance: int, room: int, color) -> None:
        """Add one geometry; boxes (12 triangles) get a face per triangle pair, flat polygons
        a single face."""
        vertices, triangles = mesh
        local_face = np.arange(len(triangles)) // 2 if part in (Part.OBJECT, Part.WALL) else (
            np.zeros(len(triangles), dtype=np.int64)
        )
        gid = self.raycaster.add_triangles(
            o3d.core.Tensor(vertices.astype(np.float32)),
            o3d.core.Tensor(triangles.astype(np.uint32)),
        )
        if gid != len(self.rows):
            raise RuntimeError(f"open3d returned geometry id {gid}, expected {len(self.rows)}")
        self.rows.append((int(part), semantic, instance, room, tuple(int(c) for c in color)))
        self.offsets.append(self.num_triangles)
        self.normals.append(triangle_normals(vertices, triangles))
        self.faces.append(local_face + self.num_faces)
        self.num_triangles += len(triangles)
        self.num_faces += int(local_face.max()) + 1

    def build(self, house: House) -> Scene:
        if not self.rows:
            raise ValueError(f"house {house.house_id!r} has no rooms, walls or objects to render")
        part, sem, inst, room, color = zip(*self.rows, strict=True)
        return Scene(
            house=house,
            raycaster=self.raycaster,
            part=np.asarray(part, dtype=np.int8),
            semantic=np.asarray(sem, dtype=np.int32),
            instance=np.asarray(inst, dtype=np.int32),
            room_id=np.asarray(room, dtype=np.int32),
            color=np.asarray(color, dtype=np.uint8).reshape(-1, 3),
            tri_offset=np.asarray(self.offsets, dtype=np.int64),
            tri_normal=np.concatenate(self.normals).astype(np.float32),
            tri_face=np.concatenate(self.faces).astype(np.int32),
        )


def build_scene(house: House) -> Scene:
    """Build the ray-casting scene of ``house``: objects, walls, floors and ceilings."""
    room_type = {r.room_id: r.room_type for r in house.rooms}
    builder = _SceneBuilder()
    for obj in house.objects:
        builder.add(
            box_mesh(obj.box), Part.OBJECT, categories.category_index(obj.category),
            int(obj.instance_id), int(obj.room_id), categories.category_color(obj.category),
        )
    for wall in house.walls:
        color = categories.wall_color(room_type.get(wall.room_id))
        builder.add(box_mesh(wall.box), Part.WALL, -1, -1, int(wall.room_id), color)
    for r in house.rooms:
        floor = floor_mesh(r.polygon, 0.0, facing_up=True)
        builder.add(floor, Part.FLOOR, -1, -1, r.room_id, categories.floor_color(r.room_type))
        ceiling = floor_mesh(r.polygon, house.wall_height, facing_up=False)
        builder.add(ceiling, Part.CEILING, -1, -1, r.room_id, CEILING_COLOR)
    return builder.build(house)
