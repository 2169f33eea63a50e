"""Scene building: floor triangulation (non-convex rooms too) and the per-geometry tables."""

from __future__ import annotations

import numpy as np
import pytest
from sim_fixtures import rect, two_room_house

from effinav.sim import categories
from effinav.sim.house import Box, House, HouseObject, Room
from effinav.sim.scene import Part, box_mesh, build_scene, triangle_normals
from effinav.sim.triangulate import signed_area, triangulate_polygon

L_SHAPE = np.array([[0, 0], [4, 0], [4, 2], [2, 2], [2, 4], [0, 4]], dtype=float)


def triangle_areas(vertices, triangles):
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    ab, ac = b - a, c - a
    return 0.5 * (ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0])


@pytest.mark.parametrize("polygon", [L_SHAPE, L_SHAPE[::-1], rect(0, 0, 3, 2)])
def test_triangulation_covers_the_polygon_counter_clockwise(polygon):
    vertices, triangles = triangulate_polygon(polygon)
    areas = triangle_areas(vertices, triangles)
    assert len(triangles) == len(vertices) - 2
    assert np.all(areas > 0)
    assert areas.sum() == pytest.approx(abs(signed_area(polygon)))


def test_triangulation_drops_closing_and_collinear_corners():
    square = np.array([[0, 0], [1, 0], [2, 0], [2, 2], [0, 2], [0, 0]], dtype=float)
    vertices, triangles = triangulate_polygon(square)
    assert len(vertices) == 4 and len(triangles) == 2


def test_degenerate_polygon_is_rejected():
    with pytest.raises(ValueError, match="at least 3"):
        triangulate_polygon(np.array([[0, 0], [1, 1], [2, 2]], dtype=float))


def test_box_normals_point_outwards():
    box = Box((1.0, 2.0, 0.5), (1.0, 2.0, 1.0), yaw=0.4)
    vertices, triangles = box_mesh(box)
    normals = triangle_normals(vertices, triangles)
    centres = vertices[triangles].mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", normals, centres - np.array(box.center)) > 0)


def test_scene_tables_follow_geometry_ids():
    house = two_room_house()
    house.objects.append(HouseObject(42, "sofa", Box((2, 2, 0.4), (1.8, 0.9, 0.8)), room_id=0))
    scene = build_scene(house)
    n = len(house.objects) + len(house.walls) + 2 * len(house.rooms)
    assert scene.num_geometries == n
    assert scene.part[0] == Part.OBJECT and scene.instance[0] == 42
    assert scene.semantic[0] == categories.category_index("sofa")
    assert tuple(scene.color[0]) == categories.category_color("sofa")
    assert np.all(scene.semantic[scene.part != Part.OBJECT] == -1)
    assert np.all(scene.instance[scene.part != Part.OBJECT] == -1)
    assert np.count_nonzero(scene.part == Part.CEILING) == len(house.rooms)
    floor = np.flatnonzero(scene.part == Part.FLOOR)[0]
    assert tuple(scene.color[floor]) == categories.floor_color("bedroom")
    exterior = np.flatnonzero((scene.part == Part.WALL) & (scene.room_id == -1))[0]
    assert tuple(scene.color[exterior]) == categories.wall_color(None)


def test_l_shaped_room_floor_is_renderable():
    house = House("l", [Room(0, "kitchen", L_SHAPE)], [], [], wall_height=2.5)
    scene = build_scene(house)
    assert scene.tri_normal.shape[0] == 2 * (len(L_SHAPE) - 2)
    floor_normals = scene.tri_normal[: len(L_SHAPE) - 2]
    ceiling_normals = scene.tri_normal[len(L_SHAPE) - 2 :]
    assert np.allclose(floor_normals, [0, 0, 1]) and np.allclose(ceiling_normals, [0, 0, -1])


def test_empty_house_is_rejected():
    with pytest.raises(ValueError, match="no rooms"):
        build_scene(House("empty", [], [], []))
