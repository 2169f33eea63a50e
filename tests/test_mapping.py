"""Top-down map: analytic depth frames, the real Redwood frames, and the simulator."""

from __future__ import annotations

import math

import cv2
import numpy as np

from effinav.grid import GridSpec
from effinav.mapping import (
    MapConfig,
    TopDownMap,
    camera_to_world,
    find_frontiers,
    nearest_frontier,
    project_pixels_to_map,
)
from effinav.mapping.frontiers import frontier_cells
from effinav.types import CameraIntrinsics, Observation, Pose

K = CameraIntrinsics.from_hfov(640, 480, 90.0)
HEIGHT = 0.88


def cast(intrinsics, cam_to_world, boxes, floor=True):
    """Analytic depth of axis-aligned boxes ((x0, x1), (y0, y1), (z0, z1)) and the floor;
    0 where a ray hits nothing."""
    v, u = np.mgrid[0 : intrinsics.height, 0 : intrinsics.width].astype(np.float64)
    cam = np.stack([(u - intrinsics.cx) / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy,
                    np.ones_like(u)], axis=-1)
    rays = cam @ cam_to_world[:3, :3].T
    origin = cam_to_world[:3, 3]
    t = np.full(u.shape, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        if floor:
            t_floor = -origin[2] / rays[..., 2]
            t = np.where(t_floor > 0, t_floor, t)
        for box in boxes:
            near, far = np.zeros(u.shape), np.full(u.shape, np.inf)
            for axis, (lo, hi) in enumerate(box):
                t1 = (lo - origin[axis]) / rays[..., axis]
                t2 = (hi - origin[axis]) / rays[..., axis]
                near = np.maximum(near, np.minimum(t1, t2))
                far = np.minimum(far, np.maximum(t1, t2))
            t = np.where((near <= far) & (near > 0) & (near < t), near, t)
    return np.where(np.isfinite(t), t, 0.0).astype(np.float32)


def observe(pose, boxes, pitch=0.0, floor=True):
    matrix = camera_to_world(pose, HEIGHT, pitch)
    depth = cast(K, matrix, boxes, floor)
    rgb = np.zeros(depth.shape + (3,), np.uint8)
    return Observation(rgb, depth, pose, K, camera_height=HEIGHT, camera_pitch=pitch)


WALL = ((3.02, 3.2), (-4.0, 4.0), (0.0, 2.5))
"""A wall whose face (x = 3.02) lies inside the cell column x in [3.00, 3.05)."""


def world_xy(topdown, mask):
    rows, cols = np.nonzero(mask)
    return np.stack(topdown.spec.to_world(rows, cols), axis=1)


def test_wall_at_known_distance_lands_in_its_cells():
    topdown = TopDownMap()
    topdown.update(observe(Pose(0.0, 0.0, 0.0), [WALL]))
    obstacle_xy = world_xy(topdown, topdown.obstacle)
    assert len(obstacle_xy) > 0
    assert np.allclose(obstacle_xy[:, 0], 3.025), "wall cells: exactly the x = 3.0..3.05 column"
    # the whole visible stretch of the wall (90 degree field of view: |y| <= 3 m) is marked
    rows, cols = topdown.spec.to_cell(np.full(100, 3.025), np.linspace(-2.5, 2.5, 100))
    assert topdown.obstacle[rows, cols].all()
    # the floor in front of it is free and explored, nothing behind it is
    free_xy, explored_xy = world_xy(topdown, topdown.free), world_xy(topdown, topdown.explored)
    assert free_xy[:, 0].max() < 3.05 and explored_xy[:, 0].max() < 3.10
    rows, cols = topdown.spec.to_cell(np.linspace(1.3, 2.9, 30), np.linspace(-0.5, 0.5, 30))
    assert topdown.free[rows, cols].all() and topdown.explored[rows, cols].all()
    # no free space behind the camera, which saw only forward
    assert free_xy[:, 0].min() > -0.1


def test_floor_only_marks_free_and_ceiling_marks_nothing():
    ceiling = ((-10, 10), (-10, 10), (2.5, 2.6))
    topdown = TopDownMap()
    topdown.update(observe(Pose(0.0, 0.0, 0.0), [ceiling], pitch=0.2))
    assert not topdown.obstacle.any()
    assert topdown.free.sum() > 1000


def test_invalid_depth_never_marks_obstacles():
    obs = observe(Pose(0.0, 0.0, 0.0), [WALL])
    rng = np.random.default_rng(0)
    depth = obs.depth.copy()
    wall_pixels = depth > 0
    bad = rng.choice([0.0, np.nan, np.inf, 7.5, -1.0], size=depth.shape).astype(np.float32)
    depth[wall_pixels] = bad[wall_pixels]
    topdown = TopDownMap()
    topdown.integrate_depth(depth, K, camera_to_world(obs.pose, HEIGHT, 0.0))
    assert not topdown.obstacle.any()
    assert not topdown.free.any() and not topdown.explored.any()


def test_points_beyond_max_range_mark_nothing():
    far_wall = ((6.02, 6.2), (-8.0, 8.0), (0.0, 2.5))
    topdown = TopDownMap(MapConfig(max_range=5.0))
    topdown.update(observe(Pose(0.0, 0.0, 0.0), [far_wall]))
    assert not topdown.obstacle.any()
    assert world_xy(topdown, topdown.free)[:, 0].max() <= 5.05


def test_grid_grows_and_keeps_earlier_cells():
    topdown = TopDownMap(MapConfig(initial_size=6.0))
    topdown.update(observe(Pose(0.0, 0.0, 0.0), [WALL]))
    before = {tuple(p) for p in np.round(world_xy(topdown, topdown.obstacle), 4)}
    free_before = topdown.free.sum()
    spec_before = topdown.spec
    far_wall = ((-20.2, -20.02), (-4.0, 4.0), (0.0, 2.5))
    topdown.update(observe(Pose(-17.0, 0.0, math.pi), [far_wall]))
    spec_after = topdown.spec
    assert spec_after.origin_x < spec_before.origin_x and spec_after.cols > spec_before.cols
    # the grid shifted by whole cells: old cells keep their world position
    shift = (spec_before.origin_x - spec_after.origin_x) / spec_after.resolution
    assert abs(shift - round(shift)) < 1e-6
    after = {tuple(p) for p in np.round(world_xy(topdown, topdown.obstacle), 4)}
    assert before <= after
    assert topdown.free.sum() > free_before
    assert np.isclose(np.round(world_xy(topdown, topdown.obstacle)[:, 0].min(), 4), -20.025)


def test_phantom_obstacle_seen_free_later_is_cleared():
    phantom = ((2.02, 2.3), (-0.2, 0.2), (0.0, 0.5))
    topdown = TopDownMap()
    topdown.update(observe(Pose(0.0, 0.0, 0.0), [phantom, WALL]))
    rows, cols = topdown.spec.to_cell(2.05, 0.0)
    assert topdown.obstacle[rows, cols]
    for _ in range(3):
        topdown.update(observe(Pose(0.0, 0.0, 0.0), [WALL]))
    assert not topdown.obstacle[rows, cols]
    assert topdown.obstacle[topdown.spec.to_cell(3.025, 0.0)]


def test_obstacle_in_blind_zone_is_kept():
    """A low box seen from afar stays an obstacle when the camera comes so close that it
    drops below the field of view (the camera then "sees through" its cell)."""
    box = ((2.02, 2.3), (-0.2, 0.2), (0.0, 0.3))
    topdown = TopDownMap()
    topdown.update(observe(Pose(0.0, 0.0, 0.0), [box, WALL]))
    cell = topdown.spec.to_cell(2.05, 0.0)
    assert topdown.obstacle[cell]
    near = Pose(1.7, 0.0, 0.0)
    assert not (cast(K, camera_to_world(near, HEIGHT, 0.0), [box], floor=False) > 0).any()
    for _ in range(5):
        topdown.update(observe(near, [box, WALL]))
    assert topdown.obstacle[cell]


def test_explored_range_limits_only_the_explored_layer():
    topdown = TopDownMap(MapConfig(explored_range=2.0))
    topdown.update(observe(Pose(0.0, 0.0, 0.0), [WALL]))
    explored_r = np.hypot(*world_xy(topdown, topdown.explored).T)
    assert explored_r.max() <= 2.0 + 0.05
    assert world_xy(topdown, topdown.free)[:, 0].max() > 2.9
    frontiers = find_frontiers(topdown.explored, topdown.free, topdown.obstacle)
    assert frontiers and max(f.size for f in frontiers) > 20, "the explored edge is a frontier"


def test_marked_collision_points_become_obstacles():
    topdown = TopDownMap()
    topdown.update(observe(Pose(0.0, 0.0, 0.0), [WALL]))
    cell = topdown.spec.to_cell(1.0, 0.0)
    assert topdown.free[cell]
    topdown.mark_obstacles_xy(np.array([[1.0, 0.0], [30.0, 0.0]]))
    cell = topdown.spec.to_cell(1.0, 0.0)
    assert topdown.obstacle[cell] and not topdown.free[cell]
    assert topdown.obstacle[topdown.spec.to_cell(30.0, 0.0)], "the grid grew to hold it"


def test_a_bump_takes_effect_on_floor_seen_free_many_times_and_heals_after():
    """Something too low for the camera, or a map shifted by drift: the bumped cell has been
    seen free in every frame so far. The mark must still make it an obstacle at once, and it
    takes ``clear_ratio * weight`` further free views to clear it again."""
    topdown = TopDownMap()
    view = observe(Pose(0.0, 0.0, 0.0), [WALL])
    for _ in range(20):
        topdown.update(view)
    cell = topdown.spec.to_cell(2.0, 0.0)
    assert topdown.misses[cell] == 20 and topdown.free[cell], "seen free once a frame"
    topdown.mark_obstacles_xy(np.array([[2.0, 0.0]]), weight=2)
    assert topdown.obstacle[cell] and not topdown.free[cell]
    views_to_heal = int(topdown.config.clear_ratio * 2) + 1
    for _ in range(views_to_heal - 1):
        topdown.update(view)
    assert topdown.obstacle[cell], "a few free views after the bump do not erase it"
    for _ in range(2):
        topdown.update(view)
    assert topdown.free[cell], "seen free often enough after the bump, it heals"
    topdown.mark_obstacles_xy(np.array([[2.0, 0.0]]))
    assert topdown.obstacle[cell]
    topdown.forget_marks()
    assert topdown.free[cell] and not topdown.marks.any()


def test_forgetting_marks_keeps_what_the_camera_saw():
    topdown = TopDownMap()
    topdown.update(observe(Pose(0.0, 0.0, 0.0), [WALL]))
    wall = topdown.spec.to_cell(3.025, 0.0)
    assert topdown.obstacle[wall]
    hits_before = topdown.hits.copy()
    topdown.mark_obstacles_xy(np.array([[1.0, 0.0], [3.025, 0.0], [1.0, 0.0]]))
    assert topdown.obstacle[topdown.spec.to_cell(1.0, 0.0)]
    topdown.mark_obstacles_xy(np.array([[30.0, 0.0]]))  # the grid grows: marks move with it
    far = topdown.spec.to_cell(30.0, 0.0)
    assert topdown.obstacle[far]
    assert topdown.forget_marks() == 3, "three cells held marks"
    wall = topdown.spec.to_cell(3.025, 0.0)
    assert not topdown.hits[far] and topdown.hits.sum() == hits_before.sum()
    assert topdown.free[topdown.spec.to_cell(1.0, 0.0)] and topdown.obstacle[wall]
    assert topdown.forget_marks() == 0, "nothing is left to forget"


def test_walls_are_the_obstacles_that_stand_on_the_floor_above_table_height():
    """A wall, a table-high box and a vase on the table reaching above the wall height: all
    are obstacles, only the wall is a wall (the vase's cells hold no point near the floor);
    after the grid grows (a bump far away) the wall layer still sits on the wall."""
    table = ((1.5, 2.0), (-1.6, -0.6), (0.0, 0.75))
    vase = ((1.7, 1.85), (-1.2, -1.05), (0.75, 1.35))
    topdown = TopDownMap()
    topdown.update(observe(Pose(0.0, 0.0, 0.0), [WALL, table, vase]))
    cells = {name: topdown.spec.to_cell(*xy) for name, xy in
             (("wall", (3.025, 0.5)), ("table", (1.525, -1.1)), ("vase", (1.725, -1.125)))}
    assert all(topdown.obstacle[cell] for cell in cells.values())
    assert [bool(topdown.walls[cell]) for cell in cells.values()] == [True, False, False]
    assert not (topdown.walls & ~topdown.obstacle).any()
    assert np.allclose(world_xy(topdown, topdown.walls)[:, 0], 3.025)
    topdown.mark_obstacles_xy(np.array([[-30.0, 0.0], [3.025 - 1.0, 0.5]]))
    assert not topdown.walls[topdown.spec.to_cell(-30.0, 0.0)], "a bump is never a wall"
    assert topdown.walls[topdown.spec.to_cell(3.025, 0.5)]
    assert topdown.walls.sum() == topdown.walls[:, topdown.spec.to_cell(3.025, 0.0)[1]].sum()
    low = TopDownMap(MapConfig(wall_min_height=0.7))
    low.update(observe(Pose(0.0, 0.0, 0.0), [WALL, table, vase]))
    assert low.walls[low.spec.to_cell(1.525, -1.1)], "below 0.75 m the table is a wall too"
    assert not low.walls[low.spec.to_cell(1.725, -1.125)]


def test_pitch_and_yaw_place_points_consistently():
    """The same wall seen with the camera pitched down and turned lands in the same column."""
    for yaw in (0.3, -0.3):
        topdown = TopDownMap()
        topdown.update(observe(Pose(0.0, 0.0, yaw), [WALL], pitch=-0.35))
        xs = world_xy(topdown, topdown.obstacle)[:, 0]
        assert len(xs) > 0 and np.allclose(xs, 3.025)


def test_camera_to_world_conventions():
    matrix = camera_to_world(Pose(1.0, 2.0, math.pi / 2), 0.9, math.radians(10))
    forward, down = matrix[:3, 2], matrix[:3, 1]
    assert np.allclose(forward, [0, math.cos(math.radians(10)), math.sin(math.radians(10))])
    assert down[2] < 0 and np.allclose(matrix[:3, 3], [1.0, 2.0, 0.9])
    assert np.allclose(matrix[:3, :3] @ matrix[:3, :3].T, np.eye(3))
    assert np.isclose(np.linalg.det(matrix[:3, :3]), 1.0)
    assert np.allclose(matrix[:3, 0], [1, 0, 0])  # camera x = right of a +y heading = +x


def test_project_pixels_uses_depth_or_far_distance():
    obs = observe(Pose(0.0, 0.0, 0.0), [WALL])
    spec = GridSpec(-10.0, -10.0, 0.05, 400, 400)
    mask = np.zeros(obs.depth.shape, bool)
    u = 330
    mask[100, u] = True  # upper part of the image: the wall, at depth 3.02
    lateral = -(u - K.cx) / K.fx  # world y per metre of depth (camera x points to -y here)
    cells = project_pixels_to_map(obs.depth, mask, obs, spec)
    assert cells.tolist() == [list(spec.to_cell(3.02, 3.02 * lateral))]
    no_return = np.zeros_like(obs.depth)
    cells = project_pixels_to_map(no_return, mask, obs, spec, far_depth=4.0)
    assert cells.tolist() == [list(spec.to_cell(4.0, 4.0 * lateral))]
    too_far = np.full_like(obs.depth, 9.0)
    cells = project_pixels_to_map(too_far, mask, obs, spec, far_depth=4.0)
    assert cells.tolist() == [list(spec.to_cell(4.0, 4.0 * lateral))]
    assert project_pixels_to_map(obs.depth, np.zeros_like(mask), obs, spec).shape == (0, 2)


def test_frontiers_of_a_room_with_an_open_door():
    explored = np.zeros((60, 60), bool)
    explored[10:40, 10:40] = True
    free = explored.copy()
    free[10, 10:40] = free[39, 10:40] = free[10:40, 10] = free[10:40, 39] = False  # walls
    free[20:26, 39] = True  # a doorway in the east wall, unknown beyond
    free[12, 12] = True
    explored[12, 11] = False  # a one-cell hole: too small to be a frontier cluster
    frontiers = find_frontiers(explored, free, min_size=4)
    assert len(frontiers) == 1
    (door,) = frontiers
    assert sorted(map(tuple, door.cells)) == [(r, 39) for r in range(20, 26)]
    assert door.representative in {(22, 39), (23, 39)}
    assert frontier_cells(explored, free)[12, 12]
    # with the obstacle layer, cells touching the door jambs drop out, the rest stays
    obstacle = explored & ~free
    (door,) = find_frontiers(explored, free, obstacle, min_size=3)
    assert sorted(map(tuple, door.cells)) == [(r, 39) for r in range(21, 25)]


def test_nearest_frontier_is_nearest_by_path():
    free = np.zeros((50, 50), bool)
    free[5:45, 5:45] = True
    free[5:40, 25] = False  # a wall with a gap at the bottom (rows 40-44)
    explored = np.ones_like(free)
    explored[10, 26:29] = False  # unknown pocket just across the wall from the start
    explored[10, 5:8] = False  # unknown pocket farther away, on the start's own side
    free &= explored
    frontiers = find_frontiers(explored, free, min_size=1)
    assert len(frontiers) == 2
    start = (10, 22)
    target = nearest_frontier(frontiers, free, start)
    assert target is not None
    assert target.cell[1] < 25, "the pocket behind the wall is closer in a straight line only"
    assert target.cell == (10, 8) and np.isclose(target.distance, 14.0)
    walled = free.copy()
    walled[:, 9] = walled[:, 24] = False
    assert nearest_frontier(frontiers, walled, start) is None


# ---------------------------------------------------------------------------- real frames
def read_trajectory_log(path):
    """Redwood / Open3D trajectory.log: per frame a header line, then a 4x4 camera-to-world."""
    lines = [line.split() for line in path.read_text().splitlines() if line.strip()]
    return [np.array(lines[i + 1 : i + 5], dtype=np.float64) for i in range(0, len(lines), 5)]


def floor_alignment(depth, intrinsics, cam_to_world):
    """A rigid transform from the Redwood world (arbitrary axes) to the map's world frame
    (z up, floor at z = 0): fit a plane to the lowest points along the camera's "up", the way a
    robot calibrates its floor once."""
    rows, cols = np.nonzero(depth > 0)
    z = depth[rows, cols].astype(np.float64)
    cam = np.stack([(cols - intrinsics.cx) / intrinsics.fx * z,
                    (rows - intrinsics.cy) / intrinsics.fy * z, z], axis=1)
    points = cam @ cam_to_world[:3, :3].T + cam_to_world[:3, 3]
    up = -cam_to_world[:3, 1]  # the camera's "up" (-y), roughly vertical for a hand-held camera
    height = points @ up
    low = points[height < np.percentile(height, 1) + 0.05]
    centre = low.mean(axis=0)
    normal = np.linalg.svd(low - centre, full_matrices=False)[2][2]
    normal *= np.sign(normal @ up)
    x_axis = np.cross([0.0, 0.0, 1.0] if abs(normal[2]) < 0.9 else [1.0, 0.0, 0.0], normal)
    x_axis /= np.linalg.norm(x_axis)
    rotation = np.stack([x_axis, np.cross(normal, x_axis), normal])
    align = np.eye(4)
    align[:3, :3] = rotation
    align[:3, 3] = -rotation @ centre
    return align, low


def load_redwood(shared_data):
    root = shared_data("rgbd", "redwood")
    intrinsics = CameraIntrinsics(640, 480, 525.0, 525.0, 319.5, 239.5)
    poses = read_trajectory_log(root / "trajectory.log")
    depths = [cv2.imread(str(root / "depth" / f"{i:05d}.png"), cv2.IMREAD_UNCHANGED)
              .astype(np.float32) / 1000.0 for i in range(len(poses))]
    align, floor_points = floor_alignment(depths[0], intrinsics, poses[0])
    return intrinsics, depths, [align @ pose for pose in poses], align, floor_points


def lattice_cells(topdown, mask):
    """Cells of ``mask`` as integer world-lattice indices, comparable across maps."""
    spec = topdown.spec
    rows, cols = np.nonzero(mask)
    row0 = round(spec.origin_y / spec.resolution)
    col0 = round(spec.origin_x / spec.resolution)
    return {(int(r) + row0, int(c) + col0) for r, c in zip(rows, cols, strict=True)}


def dilate_set(cells):
    return {(r + dr, c + dc) for r, c in cells for dr in (-1, 0, 1) for dc in (-1, 0, 1)}


def test_redwood_floor_alignment_is_sane(shared_data):
    _, _, poses, align, floor_points = load_redwood(shared_data)
    floor_z = floor_points @ align[:3, :3].T + align[:3, 3]
    assert np.abs(floor_z[:, 2]).max() < 0.05
    for pose in poses:
        assert 0.3 < pose[2, 3] < 1.5, "camera height above the floor"
        assert abs(pose[2, 2]) < 0.5, "the optical axis is roughly horizontal"


def test_redwood_frames_agree_on_obstacles(shared_data):
    """The same surfaces seen from the first and the last frame land in the same cells."""
    intrinsics, depths, poses, _, _ = load_redwood(shared_data)
    maps = []
    for depth, pose in zip(depths, poses, strict=True):
        topdown = TopDownMap()
        topdown.integrate_depth(depth, intrinsics, pose)
        maps.append(topdown)
    first, last = maps[0], maps[-1]
    common = lattice_cells(first, first.explored) & lattice_cells(last, last.explored)
    obstacles_first = lattice_cells(first, first.obstacle) & dilate_set(common)
    obstacles_last = lattice_cells(last, last.obstacle) & dilate_set(common)
    assert len(obstacles_first) > 100 and len(obstacles_last) > 100
    agree_first = len(obstacles_first & dilate_set(obstacles_last)) / len(obstacles_first)
    agree_last = len(obstacles_last & dilate_set(obstacles_first)) / len(obstacles_last)
    assert agree_first > 0.9 and agree_last > 0.9, (agree_first, agree_last)
    exact = len(obstacles_first & obstacles_last) / len(obstacles_first | obstacles_last)
    assert exact > 0.5, exact

    fused = TopDownMap()
    for depth, pose in zip(depths, poses, strict=True):
        fused.integrate_depth(depth, intrinsics, pose)
    fused_cells = dilate_set(lattice_cells(fused, fused.obstacle))
    for topdown in maps:
        own = lattice_cells(topdown, topdown.obstacle)
        assert len(own & fused_cells) / len(own) > 0.9
    assert fused.free.sum() > maps[0].free.sum()


# ---------------------------------------------------------------------------- simulator
def test_fused_obstacles_match_the_true_grid_in_a_generated_house():
    """Precision and recall of obstacle cells against the house's true obstacle raster (same
    height band), over the area the camera explored, with a one-cell tolerance."""
    from effinav.sim.config import SimConfig
    from effinav.sim.navgrid import navigable_grid
    from effinav.sim.procedural import generate_house
    from effinav.sim.render import Renderer
    from effinav.sim.scene import build_scene

    config = MapConfig()
    band = (config.obstacle_min_height, config.obstacle_max_height)
    sim = SimConfig()
    for seed in (0, 1):
        house = generate_house(seed)
        truth = navigable_grid(house, config.resolution, sim.body_radius, height_band=band)
        renderer = Renderer(build_scene(house), sim)
        x, y, yaw = house.start
        poses = [Pose(x, y, yaw + k * math.pi / 6) for k in range(12)]
        free_cells = np.argwhere(truth.free)
        rng = np.random.default_rng(seed)
        for i in rng.choice(len(free_cells), 2, replace=False):
            px, py = truth.spec.to_world(*free_cells[i])
            poses += [Pose(float(px), float(py), k * math.pi / 3) for k in range(6)]
        topdown = TopDownMap(config)
        for pose in poses:
            frame = renderer.render(pose)
            matrix = camera_to_world(pose, sim.camera_height, math.radians(sim.camera_pitch_deg))
            topdown.integrate_depth(frame.depth, renderer.intrinsics, matrix)

        square = np.ones((3, 3), np.uint8)
        true_near = cv2.dilate(truth.obstacles.view(np.uint8), square) > 0
        mine_near = cv2.dilate(topdown.obstacle.view(np.uint8), square) > 0
        rows, cols = np.nonzero(topdown.obstacle & topdown.explored)
        t_rows, t_cols = truth.spec.to_cell(*topdown.spec.to_world(rows, cols))
        inside = truth.spec.contains(t_rows, t_cols)
        precision = true_near[t_rows[inside], t_cols[inside]].sum() / len(rows)
        rows, cols = np.nonzero(truth.obstacles)
        m_rows, m_cols = topdown.spec.to_cell(*truth.spec.to_world(rows, cols))
        inside = topdown.spec.contains(m_rows, m_cols)
        m_rows, m_cols = m_rows[inside], m_cols[inside]
        seen = topdown.explored[m_rows, m_cols]
        assert seen.sum() > 500
        recall = mine_near[m_rows[seen], m_cols[seen]].mean()
        assert precision >= 0.9 and recall >= 0.9, (seed, precision, recall)
