"""The renderer against geometry worked out on paper: z-depth, labels, shading, sensor model."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from sim_fixtures import box_room, two_room_house

from effinav.sim import categories
from effinav.sim.config import SimConfig
from effinav.sim.house import Box, HouseObject
from effinav.sim.render import Renderer, camera_ray_directions, camera_rotation, shade_triangles
from effinav.sim.scene import Part, build_scene
from effinav.types import Pose

W, H = 161, 121  # odd, so that the optical axis passes through the centre pixel
CENTRE = (H // 2, W // 2)
ROOM_X, ROOM_Y, CEIL = 4.0, 3.0, 2.7
CAM_H = 0.88


def config(**kw) -> SimConfig:
    return SimConfig(width=W, height=H, **kw)


def renderer(house=None, **kw) -> Renderer:
    return Renderer(build_scene(house or box_room(ROOM_X, ROOM_Y)), config(**kw))


def analytic_room(pose: Pose, pitch: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """z-depth of every pixel inside the empty box room, and which plane each pixel sees
    (0 x=0, 1 x=ROOM_X, 2 y=0, 3 y=ROOM_Y, 4 floor, 5 ceiling)."""
    intr = Renderer(build_scene(box_room(ROOM_X, ROOM_Y)), config()).intrinsics
    dirs = camera_ray_directions(intr).astype(np.float64) @ camera_rotation(pose.yaw, pitch).T
    origin = np.array([pose.x, pose.y, CAM_H])
    planes = [(0, 0.0), (0, ROOM_X), (1, 0.0), (1, ROOM_Y), (2, 0.0), (2, CEIL)]
    ts = []
    for axis, value in planes:
        with np.errstate(divide="ignore"):
            t = (value - origin[axis]) / dirs[:, axis]
        ts.append(np.where(t > 0, t, np.inf))
    ts = np.stack(ts, axis=1)
    return ts.min(axis=1).reshape(H, W), ts.argmin(axis=1).reshape(H, W)


@pytest.mark.parametrize("yaw_deg", [0.0, 90.0, 200.0])
def test_depth_is_z_depth_everywhere_including_corners(yaw_deg):
    pose = Pose(1.0, 1.5, math.radians(yaw_deg))
    frame = renderer().render(pose)
    expected, _ = analytic_room(pose)
    np.testing.assert_allclose(frame.depth, expected, atol=0.01)
    for row, col in [(0, 0), (0, W - 1), (H - 1, 0), (H - 1, W - 1)]:
        assert frame.depth[row, col] == pytest.approx(expected[row, col], abs=0.01)


def test_wall_straight_ahead_has_the_same_depth_across_the_image():
    frame = renderer().render(Pose(1.0, 1.5, 0.0))
    assert frame.depth[CENTRE] == pytest.approx(3.0, abs=0.01)
    # z-depth, not ray length: the wall is flat, so its depth is 3 m off-axis too
    assert frame.depth[CENTRE[0], W // 2 + 30] == pytest.approx(3.0, abs=0.01)


def test_pitch_moves_the_floor():
    r = renderer()
    pose = Pose(1.0, 1.5, 0.0)
    down = r.render(pose, pitch=math.radians(-30))
    up = r.render(pose, pitch=math.radians(30))
    assert down.depth[CENTRE] == pytest.approx(CAM_H / math.sin(math.radians(30)), abs=0.01)
    assert up.depth[CENTRE] == pytest.approx(3.0 / math.cos(math.radians(30)), abs=0.01)
    floor_share = {}
    for pitch in (-30, 0, 30):
        expected, plane = analytic_room(pose, math.radians(pitch))
        np.testing.assert_allclose(r.render(pose, pitch=math.radians(pitch)).depth, expected,
                                   atol=0.01)
        floor_share[pitch] = float(np.mean(plane == 4))
    assert floor_share[-30] > floor_share[0] > floor_share[30]


def test_semantic_and_instance_label_the_object_pixels():
    bed = HouseObject(7, "bed", Box((3.0, 1.5, 0.6), (0.6, 0.8, 1.2)), room_id=0)
    frame = renderer(box_room(ROOM_X, ROOM_Y, objects=[bed])).render(Pose(1.0, 1.5, 0.0))
    assert frame.instance[CENTRE] == 7
    assert frame.semantic[CENTRE] == categories.category_index("bed")
    assert frame.depth[CENTRE] == pytest.approx(1.7, abs=0.01)  # its front face at x = 2.7
    on_bed = frame.instance == 7
    np.testing.assert_array_equal(frame.semantic == categories.category_index("bed"), on_bed)
    assert np.all(frame.instance[~on_bed] == -1) and np.all(frame.semantic[~on_bed] == -1)
    # the front face spans y in [1.1, 1.9] at 1.7 m: 2 * 0.4 / 1.7 * f pixels wide
    f = (W / 2) / math.tan(math.radians(45))
    assert on_bed[CENTRE[0]].sum() == pytest.approx(2 * 0.4 / 1.7 * f, abs=2)


def test_zero_size_camera_is_a_clear_error():
    scene = build_scene(box_room())
    with pytest.raises(ValueError, match="width"):
        Renderer(scene, SimConfig(width=0, height=H))
    with pytest.raises(ValueError, match="height"):
        Renderer(scene, SimConfig(width=W, height=0))


def test_depth_clipping_zeroes_out_of_range():
    frame = renderer(depth_clip=True, depth_min=0.5, depth_max=2.0).render(Pose(1.0, 1.5, 0.0))
    valid = frame.depth > 0
    assert valid.any() and (~valid).any()
    assert frame.depth[valid].min() >= 0.5 and frame.depth[valid].max() <= 2.0
    assert frame.depth[CENTRE] == 0.0  # the wall at 3 m is out of range


def test_depth_noise_is_seeded_reproducible_and_sized():
    pose = Pose(1.0, 1.5, 0.3)
    clean = renderer().render(pose).depth
    a = renderer(depth_noise_std=0.01, seed=5).render(pose).depth
    b = renderer(depth_noise_std=0.01, seed=5).render(pose).depth
    c = renderer(depth_noise_std=0.01, seed=6).render(pose).depth
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    relative = a / clean - 1.0
    assert np.std(relative) == pytest.approx(0.01, rel=0.1)


def test_depth_dropout_is_seeded_and_reseed_replays():
    pose = Pose(1.0, 1.5, 0.3)
    r = renderer(depth_dropout=0.2, seed=2)
    first = r.render(pose).depth
    assert np.mean(first == 0) == pytest.approx(0.2, abs=0.03)
    assert not np.array_equal(first, r.render(pose).depth)  # the stream moves on
    r.reseed(2)
    np.testing.assert_array_equal(r.render(pose).depth, first)


def test_box_faces_are_shaded_differently():
    bed = HouseObject(0, "bed", Box((3.0, 1.5, 0.5), (1.0, 1.0, 1.0)), room_id=0)
    scene = build_scene(box_room(objects=[bed]))
    lit = shade_triangles(scene)
    start = scene.tri_offset[0]
    face_brightness = lit[start : start + 12 : 2].sum(axis=1)
    assert len(np.unique(np.round(face_brightness))) == 6


def test_walls_facing_different_ways_look_different():
    pose = Pose(1.0, 1.5, 0.0)
    frame = renderer().render(pose)
    _, plane = analytic_room(pose)
    front = frame.rgb[plane == 1].astype(float).mean(axis=0)
    left = frame.rgb[plane == 3].astype(float).mean(axis=0)
    assert np.abs(front - left).sum() > 30


def test_room_types_have_different_colours():
    house = two_room_house()
    scene = build_scene(house)
    rows = list(zip(scene.room_id, scene.color, scene.part, strict=True))
    floors = {int(r): tuple(c) for r, c, p in rows if p == Part.FLOOR}
    walls = {int(r): tuple(c) for r, c, p in rows if p == Part.WALL and r >= 0}
    assert floors[0] != floors[1] and walls[0] != walls[1]
    r = Renderer(scene, config())
    down = math.radians(-80)
    bedroom = r.render(Pose(2.0, 2.0, 0.0), pitch=down).rgb[CENTRE]
    kitchen = r.render(Pose(6.0, 2.0, 0.0), pitch=down).rgb[CENTRE]
    assert np.abs(bedroom.astype(int) - kitchen.astype(int)).sum() > 30


def test_no_hit_is_zero_depth_and_unlabelled():
    house = box_room()
    house = dataclasses.replace(house, walls=house.walls[1:])  # open the x = 4 side
    frame = renderer(house).render(Pose(1.0, 1.5, 0.0))
    assert frame.depth[CENTRE] == 0.0
    assert frame.semantic[CENTRE] == -1 and frame.instance[CENTRE] == -1
    assert frame.rgb.dtype == np.uint8 and frame.rgb.shape == (H, W, 3)
