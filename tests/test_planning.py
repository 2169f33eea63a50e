"""A*, snapping, inflation, planning on the agent's map, and the path follower."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from effinav.mapping import MapConfig, TopDownMap, camera_to_world
from effinav.planning import (
    FollowerConfig,
    PathFollower,
    astar,
    astar_to_mask,
    distance_map,
    distance_map_until,
    inflate,
    path_blocked,
    path_length_m,
    plan,
    snap_to_free,
    traversable,
    unseen_pockets,
)
from effinav.planning.bench import benchmark_grid
from effinav.types import Action, CameraIntrinsics, Pose

MAPS = ["17DRP5sb8fy", "van-gogh-room"]


def octile_graph(free):
    """The planner's graph built independently: 8-connected, octile costs, a diagonal only
    when both orthogonal cells it passes between are free."""
    rows, cols = free.shape
    index = np.arange(rows * cols).reshape(rows, cols)
    src, dst, weight = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        r0, r1 = 0, rows - dr
        c0, c1 = max(0, -dc), cols - max(0, dc)
        a = free[r0:r1, c0:c1]
        b = free[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        ok = a & b
        if dr and dc:
            ok &= free[r0 + dr : r1 + dr, c0:c1] & free[r0:r1, c0 + dc : c1 + dc]
        src.append(index[r0:r1, c0:c1][ok])
        dst.append(index[r0 + dr : r1 + dr, c0 + dc : c1 + dc][ok])
        weight.append(np.full(ok.sum(), math.sqrt(2.0) if dr and dc else 1.0))
    src, dst, weight = map(np.concatenate, (src, dst, weight))
    return csr_matrix((weight, (src, dst)), shape=(rows * cols, rows * cols))


def assert_valid_path(path, free, start, goal):
    assert path[0] == tuple(start) and path[-1] == tuple(goal)
    for (r, c) in path:
        assert free[r, c]
    for (r0, c0), (r1, c1) in zip(path, path[1:], strict=False):
        dr, dc = r1 - r0, c1 - c0
        assert max(abs(dr), abs(dc)) == 1, "steps must be 8-adjacent"
        if dr and dc:
            assert free[r0 + dr, c0] and free[r0, c0 + dc], "diagonal cut a corner"


def load_map(shared_data, name):
    return np.load(shared_data("maps", f"{name}_topdown_binary.npy")).astype(bool)


def map_graph_cells(shared_data, name):
    """A real navigable map, its graph built independently, and its free cells."""
    free = load_map(shared_data, name)
    return free, octile_graph(free), np.argwhere(free)


@pytest.mark.parametrize("name", MAPS)
def test_astar_matches_dijkstra_on_real_maps(shared_data, name):
    free, graph, cells = map_graph_cells(shared_data, name)
    rng = np.random.default_rng(0)
    starts = cells[rng.choice(len(cells), 12, replace=False)]
    unreachable = 0
    for start in starts:
        dist = dijkstra(graph, directed=False, indices=start[0] * free.shape[1] + start[1])
        for goal in cells[rng.choice(len(cells), 15, replace=False)]:
            path = astar(free, tuple(start), tuple(goal))
            expected = dist[goal[0] * free.shape[1] + goal[1]]
            if np.isinf(expected):
                assert path is None
                unreachable += 1
                continue
            assert path is not None
            assert_valid_path(path, free, start, goal)
            assert math.isclose(path_length_m(path, 1.0), expected, rel_tol=1e-9, abs_tol=1e-9)
        reached = distance_map(free, tuple(start))
        assert np.allclose(reached.ravel(), dist, rtol=1e-9, atol=1e-9, equal_nan=False)
    if name == "17DRP5sb8fy":  # two components: some seeded pairs cross between them
        assert unreachable > 0


def test_astar_matches_dijkstra_on_the_benchmark_house():
    free = benchmark_grid(size=150, rooms=3, seed=1)
    graph = octile_graph(free)
    cells = np.argwhere(free)
    rng = np.random.default_rng(1)
    for start in cells[rng.choice(len(cells), 4, replace=False)]:
        dist = dijkstra(graph, directed=False, indices=start[0] * free.shape[1] + start[1])
        for goal in cells[rng.choice(len(cells), 25, replace=False)]:
            path = astar(free, tuple(start), tuple(goal))
            expected = dist[goal[0] * free.shape[1] + goal[1]]
            assert path is not None and math.isclose(path_length_m(path, 1.0), expected,
                                                     rel_tol=1e-9)


@pytest.mark.parametrize("name", MAPS)
def test_distance_map_until_is_dijkstra_cut_at_the_nearest_goal(shared_data, name):
    free, graph, cells = map_graph_cells(shared_data, name)
    rng = np.random.default_rng(2)
    cut_somewhere = False
    for start in cells[rng.choice(len(cells), 6, replace=False)]:
        full = dijkstra(graph, directed=False, indices=start[0] * free.shape[1] + start[1])
        full = full.reshape(free.shape)
        goal = np.zeros_like(free)
        for r, c in cells[rng.choice(len(cells), 3, replace=False)]:
            goal[max(r - 2, 0) : r + 3, max(c - 2, 0) : c + 3] = True  # blocked cells too
        dist, nearest = distance_map_until(free, tuple(start), goal)
        expected_nearest = full[goal & free].min()
        assert math.isclose(nearest, expected_nearest, rel_tol=1e-9, abs_tol=1e-9)
        kept = full <= nearest + 1e-9
        assert np.allclose(dist[kept], full[kept], rtol=1e-9, atol=1e-9)
        assert np.isinf(dist[~kept]).all()
        cut_somewhere |= bool(np.isfinite(full[~kept]).any())
    assert cut_somewhere, "every search ran to the end: the test proves nothing about the cut"


def test_distance_map_until_without_a_reachable_goal_is_the_whole_map():
    free = np.ones((6, 9), bool)
    free[:, 4] = False  # a wall: the right half cannot be reached from the left
    goal = np.zeros_like(free)
    goal[2, 7] = True
    dist, nearest = distance_map_until(free, (0, 0), goal)
    assert nearest == math.inf
    assert np.array_equal(dist, distance_map(free, (0, 0)))
    dist, nearest = distance_map_until(free, (0, 0), np.zeros_like(free))
    assert nearest == math.inf and np.isfinite(dist[:, :4]).all()
    dist, nearest = distance_map_until(free, (0, 4), goal)  # a blocked start
    assert nearest == math.inf and np.isinf(dist).all()
    assert distance_map_until(free, (0, 0), free)[1] == 0.0  # the start is a goal itself
    with pytest.raises(ValueError, match="goal mask shape"):
        distance_map_until(free, (0, 0), np.zeros((3, 3), bool))


def test_corner_rule_blocks_diagonal_between_two_obstacles():
    free = np.ones((3, 3), bool)
    free[0, 1] = free[1, 0] = False
    assert astar(free, (0, 0), (1, 1)) is None
    free[1, 0] = True  # one orthogonal cell free is not enough either
    path = astar(free, (0, 0), (1, 1))
    assert path == [(0, 0), (1, 0), (1, 1)]


def test_astar_edge_cases():
    free = np.ones((5, 5), bool)
    free[2, 2] = False
    assert astar(free, (0, 0), (0, 0)) == [(0, 0)]
    assert astar(free, (2, 2), (0, 0)) is None, "a blocked start is not silently snapped"
    assert astar(free, (0, 0), (2, 2)) is None
    assert astar(free, (0, 0), (9, 9)) is None
    with pytest.raises(ValueError):
        astar(np.ones(5, bool), (0,), (1,))


def test_astar_to_mask_reaches_the_nearest_goal_cell(shared_data):
    free = load_map(shared_data, "17DRP5sb8fy")
    graph = octile_graph(free)
    cells = np.argwhere(free)
    rng = np.random.default_rng(3)
    start = tuple(cells[rng.integers(len(cells))])
    goals = np.zeros_like(free)
    for r, c in cells[rng.choice(len(cells), 6, replace=False)]:
        goals[r, c] = True
    path = astar_to_mask(free, start, goals)
    dist = dijkstra(graph, directed=False, indices=start[0] * free.shape[1] + start[1])
    best = dist.reshape(free.shape)[goals].min()
    if np.isinf(best):
        assert path is None
    else:
        assert goals[path[-1]] and math.isclose(path_length_m(path, 1.0), best, rel_tol=1e-9)
    assert astar_to_mask(free, start, np.zeros_like(free)) is None


@pytest.mark.parametrize("name", MAPS)
def test_snap_to_free_finds_the_nearest_free_cell(shared_data, name):
    free = load_map(shared_data, name)
    cells = np.argwhere(free)
    blocked = np.argwhere(~free)
    rng = np.random.default_rng(0)
    for r, c in blocked[rng.choice(len(blocked), 40, replace=False)]:
        snapped = snap_to_free(free, (r, c))
        best = ((cells - (r, c)) ** 2).sum(axis=1).min()
        assert free[snapped]
        assert (snapped[0] - r) ** 2 + (snapped[1] - c) ** 2 == best
    r, c = cells[0]
    assert snap_to_free(free, (r, c)) == (r, c)
    outside = snap_to_free(free, (-5, -5))
    assert outside is not None and free[outside]
    assert snap_to_free(free, (-50, -50), max_distance=3) is None
    assert snap_to_free(np.zeros((4, 4), bool), (1, 1)) is None


def test_inflate_is_a_disk_of_the_body_radius():
    obstacles = np.zeros((21, 21), bool)
    obstacles[10, 10] = True
    grown = inflate(obstacles, 0.18, 0.05)  # 3.6 cells
    rows, cols = np.nonzero(grown)
    radius = np.hypot(rows - 10, cols - 10)
    assert radius.max() <= 3.6 and grown[10, 13] and grown[12, 12] and not grown[10, 14]
    assert not grown[13, 13]  # sqrt(18) = 4.24 cells
    assert (inflate(obstacles, 0.02, 0.05) == obstacles).all()


def test_unseen_pockets_are_shut_in_stretches_with_no_floor_seen_to_stand_on():
    """A planner's grid cut by obstacle rings: the robot's room, seen free, and the unseen
    space beyond its doorway; a counter's inside, unseen but for two cells at its front edge;
    a room shut off by a ring (a doorway closed by a collision mark) whose floor was seen.
    Only the counter's inside is a pocket. A ring whose cells touch only at a corner still
    shuts it in, as the planner's corner rule says; a gap of one cell does not."""
    free = np.ones((60, 60), bool)
    seen = np.zeros_like(free)
    seen[:, :20] = True
    free[:, 20] = False
    free[28:33, 20] = True  # the doorway to the unseen rest
    free[5, 25:46] = free[25, 25:46] = free[5:26, 25] = free[5:26, 45] = False  # the counter
    seen[24, 30:32] = True
    free[30, 25:56] = free[55, 25:56] = free[30:56, 25] = free[30:56, 55] = False  # the room
    seen[35:49, 30:44] = True
    pockets = unseen_pockets(free, seen, 0.25, 0.05)
    assert pockets[6:25, 26:45].all() and pockets.sum() == 19 * 19
    assert not pockets[:, :20].any() and not pockets[40, 50] and not pockets[2, 58]
    corner = free.copy()
    corner[25, 45] = True  # the ring's corner open: its two sides touch only at a corner
    assert unseen_pockets(corner, seen, 0.25, 0.05)[10, 30]
    gap = free.copy()
    gap[25, 35] = True  # a real gap in the ring: the inside joins the robot's stretch
    assert not unseen_pockets(gap, seen, 0.25, 0.05).any()


def test_path_blocked_and_length():
    free = np.ones((10, 10), bool)
    path = astar(free, (0, 0), (9, 5))
    assert not path_blocked(path, free)
    assert math.isclose(path_length_m(path, 0.05), (4 + 5 * math.sqrt(2)) * 0.05)
    free[path[4]] = False
    assert path_blocked(path, free)
    assert path_blocked([(0, 0), (-1, 0)], np.ones((3, 3), bool))
    assert path_length_m([(3, 3)], 0.05) == 0.0


# ---------------------------------------------------------------------------- on the map
K = CameraIntrinsics.from_hfov(640, 480, 90.0)


def room_map():
    """The agent's map of a 6 x 4 m room with a block in it, seen by a full spin."""
    from effinav.mapping.bench import box_room_depth

    topdown = TopDownMap(MapConfig())
    for k in range(12):
        matrix = camera_to_world(Pose(-1.5, 0.0, k * math.pi / 6), 0.88, 0.0)
        topdown.integrate_depth(box_room_depth(K, matrix), K, matrix)
    return topdown


def test_plan_on_the_agent_map():
    topdown = room_map()
    free = traversable(topdown, 0.18)
    result = plan(topdown, (-1.5, 0.0), (2.4, 0.0), free=free)
    assert result is not None
    cells = [tuple(c) for c in result.cells]
    assert_valid_path(cells, free, cells[0], cells[-1])
    assert np.allclose(result.xy[0], (-1.475, 0.025)) or np.linalg.norm(
        result.xy[0] - (-1.5, 0.0)) < 0.1
    assert result.length_m > 3.9, "the block between start and goal forces a detour"
    assert not path_blocked(result.cells, free)
    # a goal behind the wall, in unknown space, is unreachable: "no path" is None
    assert plan(topdown, (-1.5, 0.0), (4.5, 0.0), free=free) is None
    # a goal point on the block snaps to free space beside it
    on_block = plan(topdown, (-1.5, 0.0), (1.3, 0.0), free=free, snap_distance=1.0)
    assert on_block is not None and np.linalg.norm(on_block.xy[-1] - (1.3, 0.0)) < 0.6
    mask = np.zeros(topdown.spec.shape, bool)
    mask[topdown.spec.to_cell(2.4, 1.5)] = True
    assert plan(topdown, (-1.5, 0.0), mask, free=free) is not None


def test_planned_path_survives_map_growth():
    topdown = room_map()
    result = plan(topdown, (-1.5, 0.0), (2.4, 1.0))
    spec_before = topdown.spec
    matrix = camera_to_world(Pose(-30.0, 0.0, 0.0), 0.88, 0.0)
    topdown.integrate_depth(np.full((480, 640), 2.0, np.float32), K, matrix)
    assert topdown.spec != spec_before
    moved = result.cells_in(topdown.spec)
    x, y = topdown.spec.to_world(moved[:, 0], moved[:, 1])
    assert np.allclose(np.stack([x, y], axis=1), result.xy)
    assert not path_blocked(moved, traversable(topdown, 0.18))


# ---------------------------------------------------------------------------- follower
TURN = math.radians(30)


def drive(follower, pose, world_free=None, max_steps=200, step=0.25, turn=TURN):
    """Run the follower with ideal kinematics; ``world_free(x, y)`` decides collisions."""
    collided, actions = False, []
    for _ in range(max_steps):
        result = follower.step(pose, collided)
        actions.append(result)
        collided = False
        if result.action == Action.STOP:
            break
        if result.action == Action.MOVE_FORWARD:
            moved = pose.moved(step)
            if world_free is None or world_free(moved.x, moved.y):
                pose = moved
            else:
                collided = True
        elif result.action == Action.TURN_LEFT:
            pose = pose.turned(turn)
        else:
            pose = pose.turned(-turn)
    return pose, actions


def test_follower_drives_an_l_shaped_path_to_its_end():
    path = np.array([[x, 0.0] for x in np.arange(0, 2.01, 0.05)]
                    + [[2.0, y] for y in np.arange(0.05, 2.01, 0.05)])
    follower = PathFollower()
    follower.set_path(path)
    pose, actions = drive(follower, Pose(0.0, 0.0, math.pi))
    assert actions[-1].action == Action.STOP and actions[-1].mode == "arrived"
    assert pose.distance_to(Pose(2.0, 2.0, 0.0)) <= 0.25
    assert actions[0].action in (Action.TURN_LEFT, Action.TURN_RIGHT)
    assert len(actions) < 40
    assert all(a.mode != "recover" for a in actions)
    assert 0 < len(follower.remaining_xy) <= 6, "only the path's last stretch is left"


def test_follower_turns_towards_the_waypoint():
    follower = PathFollower()
    follower.set_path(np.array([[0.0, 0.0], [0.0, 1.0]]))
    assert follower.step(Pose(0.0, 0.0, 0.0)).action == Action.TURN_LEFT
    follower.set_path(np.array([[0.0, 0.0], [0.0, -1.0]]))
    assert follower.step(Pose(0.0, 0.0, 0.0)).action == Action.TURN_RIGHT
    follower.set_path(np.array([[0.0, 0.0], [1.0, 0.1]]))  # 6 degrees off: within 15
    assert follower.step(Pose(0.0, 0.0, 0.0)).action == Action.MOVE_FORWARD
    with pytest.raises(ValueError):
        follower.set_path(np.empty((0, 2)))


def test_follower_recovers_from_repeated_collisions_and_asks_to_replan():
    follower = PathFollower(FollowerConfig(max_collisions=3, recovery_turns=3))
    follower.set_path(np.array([[x, 0.0] for x in np.arange(0, 3.01, 0.05)]))
    wall = lambda x, y: x < 0.6  # noqa: E731 - an invisible obstacle at x = 0.6
    _, actions = drive(follower, Pose(0.0, 0.0, 0.0), world_free=wall, max_steps=12)
    modes = [a.mode for a in actions]
    first = modes.index("recover")
    recovery = actions[first : first + 4]
    assert "collisions" in recovery[0].reason
    assert [a.action for a in recovery] == [Action.TURN_LEFT] * 3 + [Action.MOVE_FORWARD]
    assert [a.replan for a in recovery] == [False, False, False, True]


def test_follower_detects_no_progress():
    follower = PathFollower(FollowerConfig(no_progress_steps=5, max_collisions=100))
    follower.set_path(np.array([[0.0, 0.0], [2.0, 0.0]]))
    stuck_pose = Pose(0.0, 0.0, 0.0)
    results = [follower.step(stuck_pose) for _ in range(7)]
    assert results[5].mode == "recover" and "no progress" in results[5].reason


def test_follower_with_the_grid_keeps_its_steps_traversable():
    """Round a corner of a narrow L-shaped corridor, with headings that never line up with it:
    given the traversable grid, every step stays inside it."""
    from effinav.grid import GridSpec

    spec = GridSpec(0.0, 0.0, 0.05, 60, 60)
    free = np.zeros(spec.shape, bool)
    free[6:13, 5:50] = True  # along x, 35 cm wide
    free[6:56, 43:50] = True  # then along y
    path = astar(free, (9, 7), (52, 46))
    rows, cols = np.array(path).T
    xy = np.stack(spec.to_world(rows, cols), axis=1)

    def world_free(x, y):
        r, c = spec.to_cell(x, y)
        return bool(spec.contains(r, c) and free[r, c])

    def drive_on_grid(**grid):
        follower = PathFollower()
        follower.set_path(xy)
        pose, collided, collisions = Pose(*xy[0], 0.35), False, 0
        for _ in range(120):
            result = follower.step(pose, collided, **grid)
            if result.action == Action.STOP:
                return pose, collisions
            collided = False
            if result.action == Action.MOVE_FORWARD:
                moved = pose.moved(0.25)
                line = np.linspace(pose.xy, moved.xy, 11)
                if all(world_free(*p) for p in line):
                    pose = moved
                else:
                    collided, collisions = True, collisions + 1
            else:
                pose = pose.turned(TURN if result.action == Action.TURN_LEFT else -TURN)
        return pose, collisions

    pose, collisions = drive_on_grid(free=free, spec=spec)
    assert collisions == 0
    assert np.linalg.norm(pose.xy - xy[-1]) <= 0.25
    _, plain_collisions = drive_on_grid()
    assert plain_collisions > 0, "the corridor is meant to defeat the plain rule"
    follower = PathFollower()
    follower.set_path(xy)
    with pytest.raises(ValueError):
        follower.step(Pose(0, 0, 0), free=free)


def test_a_segment_is_free_only_if_every_half_cell_sample_is():
    """The one straight-line rule the simulator's collision test and the planner share."""
    from effinav.grid import GridSpec

    spec = GridSpec(0.0, 0.0, 0.1, 10, 10)  # 1 m x 1 m, 10 cm cells
    free = np.ones(spec.shape, bool)
    free[:, 5] = False  # a wall one cell thick at x = 0.5 .. 0.6
    assert spec.segment_free(free, (0.05, 0.05), (0.45, 0.95))  # beside the wall
    assert not spec.segment_free(free, (0.05, 0.5), (0.95, 0.5))  # through it
    assert not spec.segment_free(free, (0.45, 0.5), (0.65, 0.52))  # a short hop over it
    assert spec.segment_free(free, (0.2, 0.2), (0.2, 0.2))  # a point on a free cell
    assert not spec.segment_free(free, (0.9, 0.5), (1.05, 0.5))  # off the grid


def test_follower_never_repeats_a_forward_step_that_was_just_blocked():
    """A bump the map does not show (too low for the camera, or drift has moved the map):
    even though the grid calls the heading clear, the follower turns instead of driving into
    the same obstacle again."""
    from effinav.grid import GridSpec

    spec = GridSpec(0.0, 0.0, 0.05, 60, 60)
    free = np.ones(spec.shape, bool)
    follower = PathFollower()
    follower.set_path(np.array([[x, 1.5] for x in np.arange(0.5, 2.51, 0.05)]))
    pose = Pose(0.5, 1.5, 0.0)
    assert follower.step(pose, False, free, spec).action == Action.MOVE_FORWARD
    after_bump = follower.step(pose, True, free, spec)
    assert after_bump.action in (Action.TURN_LEFT, Action.TURN_RIGHT)
    assert after_bump.mode == "turn"


def test_follower_steers_by_the_grid_from_inside_its_margin():
    """Standing inside the planner's margin near a wall's end (where a bump or drift leaves
    the body), no line from the body is traversable all the way. The follower must still
    aim a lookahead along the path, not at the path's next cell (which sends it the long way
    round), and get out and round the wall without touching it."""
    from effinav.grid import GridSpec

    spec = GridSpec(0.0, 0.0, 0.05, 60, 60)
    wall = np.zeros(spec.shape, bool)
    wall[14:36, 34:36] = True  # x 1.70 .. 1.80, y 0.70 .. 1.80
    free = ~inflate(wall, 0.25, spec.resolution)
    start, goal = Pose(1.5, 1.8, 0.0), (2.2, 1.5)
    snapped = snap_to_free(free, spec.to_cell(start.x, start.y), 10)
    cells = astar(free, snapped, spec.to_cell(*goal))
    rows, cols = np.array(cells).T
    path = np.stack(spec.to_world(rows, cols), axis=1)
    assert not free[spec.to_cell(start.x, start.y)], "the start is inside the margin"

    wall_centres = np.stack(spec.to_world(*np.nonzero(wall)), axis=1)

    def touches_wall(xy):
        return np.min(np.linalg.norm(wall_centres - xy, axis=1)) < 0.18 + 0.025

    follower = PathFollower()
    follower.set_path(path)
    first = follower.step(start, False, free, spec)
    along = np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))
    aimed = along[int(np.argmin(np.linalg.norm(path[1:] - first.waypoint, axis=1)))]
    assert aimed >= 0.4, f"aims {aimed:.2f} m along the path, not a lookahead"
    follower.set_path(path)
    pose, collided, collisions = start, False, 0
    for _ in range(80):
        result = follower.step(pose, collided, free, spec)
        if result.action == Action.STOP:
            break
        collided = False
        if result.action == Action.MOVE_FORWARD:
            moved = pose.moved(0.25)
            if any(touches_wall(p) for p in np.linspace(pose.xy, moved.xy, 6)):
                collided, collisions = True, collisions + 1
            else:
                pose = moved
        else:
            pose = pose.turned(TURN if result.action == Action.TURN_LEFT else -TURN)
    assert result.action == Action.STOP and result.mode == "arrived"
    assert collisions == 0
