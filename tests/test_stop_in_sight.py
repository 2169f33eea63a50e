"""``agent.stop_in_sight``: the goal approach stops only in sight of the goal over the walls.

The first tests' map is built from real simulator views of ProcTHOR house 15 (episode 42 of
the fourth 4 m draw; see ``tests/test_behind_walls.py``), where a toilet stands against the
bathroom wall with an arm of the bedroom on the wall's other side; the others use analytic
depth of boxes and hand-made grids.
"""

from __future__ import annotations

import numpy as np
import pytest

from effinav.agents.exploring import plannable
from effinav.agents.navigator import Navigator
from effinav.envs.sim_env import SimEnv
from effinav.mapping import TopDownMap
from effinav.perception.goal_region import goal_points
from effinav.planning import unseen_pockets
from effinav.planning.sight import visible_distance
from effinav.trace import StepTrace
from effinav.types import Action, Pose
from tests.test_behind_walls import TOILET, episode_in

BEDROOM_SPOT = Pose(3.38, 6.0, 0.0)
"""In the bedroom, facing the wall the toilet stands against: 0.45 m from the toilet's points."""
BATHROOM_SPOT = Pose(4.26, 6.80, -1.57)
"""In the bathroom, facing the toilet: 0.62 m from it."""
BEDROOM_BACK = Pose(2.7, 6.0, 0.0)
"""Further back in the bedroom. From 0.3 m the camera (0.88 m up) sees the wall no higher than
1.1 m, under ``map.wall_min_height``: a robot comes from further away and sees more."""


@pytest.fixture(scope="module")
def toilet_map(procthor_train):
    """The agent's map after a full spin at each spot, and the toilet's points as the agent
    lifts them from the bathroom view (its visible surface, from the true instance mask)."""
    house, navgrid, _episode = episode_in(*procthor_train, *TOILET)
    env = SimEnv(house, navgrid=navgrid)
    topdown = TopDownMap()
    for spot in (BATHROOM_SPOT, BEDROOM_BACK, BEDROOM_SPOT):
        observation = env.reset_to(spot)
        if spot is BATHROOM_SPOT:
            points = goal_points(observation.instance == 16, observation)
        for _turn in range(12):
            topdown.update(observation)
            observation = env.step(Action.TURN_LEFT)
    env.close()
    assert len(points) > 100
    return topdown, points


def approach(points, in_sight: bool, label: str = "toilet") -> Navigator:
    navigator = Navigator(in_sight=in_sight)
    navigator.set_target(points, 0.75, label)
    return navigator


def cell(topdown, pose):
    return topdown.spec.to_cell(*pose.xy)


def test_the_wall_between_is_on_the_map(toilet_map):
    """The straight line from the bedroom spot to the toilet's nearest point crosses wall
    cells (the corner where the bathroom's two bedroom walls meet)."""
    topdown, points = toilet_map
    nearest = points[np.argmin(np.linalg.norm(points - BEDROOM_SPOT.xy, axis=1))]
    line = np.linspace(BEDROOM_SPOT.xy, nearest, 50)
    assert topdown.walls[topdown.spec.to_cell(line[:, 0], line[:, 1])].any()
    assert topdown.free[cell(topdown, BEDROOM_SPOT)] and topdown.free[cell(topdown, BATHROOM_SPOT)]


@pytest.mark.parametrize("in_sight", [False, True])
def test_the_stop_behind_the_wall_counts_only_without_stop_in_sight(toilet_map, in_sight):
    topdown, points = toilet_map
    navigator = approach(points, in_sight)
    free = plannable(topdown, 0.25)  # the agent's body radius and clearance
    mask = navigator.target_mask(topdown, free)
    assert navigator.distance(BEDROOM_SPOT) < 0.5
    assert mask[cell(topdown, BEDROOM_SPOT)] is np.bool_(not in_sight)
    assert navigator.within_reach(topdown, BEDROOM_SPOT) is (not in_sight)
    assert mask[cell(topdown, BATHROOM_SPOT)] and navigator.within_reach(topdown, BATHROOM_SPOT)
    # the bathroom side keeps all of its straight-line stop: the rule only takes cells away
    plain = approach(points, False).target_mask(topdown, free)
    assert not (mask & ~plain).any()
    bathroom = np.zeros_like(mask)  # x > 3.8: east of the wall between
    bathroom[:, topdown.spec.to_cell(3.8, 0.0)[1]:] = True
    assert (mask & bathroom).sum() == (plain & bathroom).sum() > 50
    # a line-of-sight field computed further out (the relaxed stop's) gives the same mask
    wider = navigator.sight_distance(topdown, 0.9)
    assert np.array_equal(navigator.target_mask(topdown, free, seen=wider), mask)
    if in_sight:  # every bedroom cell is gone, and the robot is told why it drives on
        assert not (mask & ~bathroom).any()
        trace = StepTrace()
        status = navigator.step(topdown, free, BEDROOM_SPOT, False, trace)
        assert status.state == "moving"
        assert [e.kind for e in trace.events] == ["wall_between"]
        assert "0.45 m from the toilet, but a wall of the map stands between" in (
            trace.events[0].message)


def test_a_goal_that_is_all_wall_is_reached_from_its_own_side():
    """A goal whose every cell is a wall cell (a fridge's face, seen from the front) is in
    sight from the side the robot saw it from, since goal cells never block; the wall's far
    side, seen from behind, is not: the wall's other face blocks."""
    from tests.test_mapping import WALL, observe

    topdown = TopDownMap()
    topdown.update(observe(Pose(0.0, 0.0, 0.0), [WALL]))
    topdown.update(observe(Pose(4.5, 0.0, np.pi), [WALL]))
    face = np.stack([np.full(9, 3.02), np.linspace(-0.2, 0.2, 9)], axis=1)
    assert topdown.walls[topdown.spec.to_cell(face[:, 0], face[:, 1])].all()
    navigator = approach(face, in_sight=True)
    mask = navigator.target_mask(topdown, topdown.free)
    assert mask[topdown.spec.to_cell(2.5, 0.0)] and navigator.within_reach(
        topdown, Pose(2.5, 0.0, 0.0))
    assert topdown.free[topdown.spec.to_cell(3.5, 0.0)] and not mask[
        topdown.spec.to_cell(3.5, 0.0)]
    assert not navigator.within_reach(topdown, Pose(3.5, 0.0, np.pi))


def test_a_line_of_sight_is_blocked_by_wall_cells_but_never_by_the_goal():
    """``visible_distance`` on hand-made grids: a wall one cell thick, a goal beside it and one
    on it, a staircase of wall cells touching at corners, a goal in the corner where two walls
    meet, and the distance limit."""
    walls = np.zeros((30, 30), dtype=bool)
    walls[:, 15] = True
    beside = np.zeros_like(walls)
    beside[10, 16] = True  # a painting just off the wall's right face
    seen = visible_distance(walls, beside, 10)
    assert seen[10, 20] == 4 and seen[13, 20] == 5 and seen[10, 26] == 10
    assert np.isinf(seen[10, 27]), "beyond the limit"
    assert np.isinf(seen[10, 14]) and np.isinf(seen[2, 5]), "the far side of the wall"
    on = np.zeros_like(walls)
    on[10, 15] = True  # a goal cell that is itself a wall cell does not block its own line
    assert visible_distance(walls, on, 10)[10, 14] == 1 == visible_distance(walls, on, 10)[10, 16]
    stair = np.zeros((20, 20), dtype=bool)
    stair[np.arange(20), 19 - np.arange(20)] = True  # cells touching only at their corners
    corner = np.zeros_like(stair)
    corner[2, 2] = True
    seen = visible_distance(stair, corner, 30)
    assert seen[5, 5] == pytest.approx(np.hypot(3, 3)) and np.isinf(seen[17, 17])
    room = np.zeros((20, 20), dtype=bool)  # two walls meeting at (10, 10); the room inside
    room[10, :11] = room[:11, 10] = True
    lamp = np.zeros_like(room)
    lamp[10, 10] = True  # a floor lamp's points lifted onto the corner cell
    seen = visible_distance(room, lamp, 10)
    assert seen[5, 5] == pytest.approx(np.hypot(5, 5)), "seen from the room, into the corner"
    assert np.isinf(seen[5, 12]) and np.isinf(seen[12, 5]), "not through either wall"
    with pytest.raises(ValueError, match=r"walls \(20, 20\) and goal \(30, 30\) differ"):
        visible_distance(stair, beside, 5)


def test_a_goal_no_cell_sees_is_approached_as_without_the_rule():
    """A plant on top of a wardrobe, seen from below: every line to it crosses the wardrobe's
    faces, so no cell is in sight; the approach then plans to the plain stop, says so once,
    and counts it as arrived there."""
    from tests.test_mapping import observe

    wardrobe = ((2.0, 2.4), (-0.2, 0.2), (0.0, 2.0))
    topdown = TopDownMap()
    for pose in (Pose(0.0, 0.0, 0.0), Pose(4.4, 0.0, np.pi), Pose(2.2, -2.2, np.pi / 2),
                 Pose(2.2, 2.2, -np.pi / 2)):
        topdown.update(observe(pose, [wardrobe]))
    free = plannable(topdown, 0.25)
    navigator = approach(np.array([[2.2, 0.0]]), in_sight=True, label="plant")
    assert not navigator.target_mask(topdown, free).any()
    trace = StepTrace()
    status = navigator.step(topdown, free, Pose(0.5, 0.0, 0.0), False, trace)
    assert status.state == "moving" and navigator.sight_waived
    assert [e.kind for e in trace.events] == ["stop_out_of_sight"]
    assert trace.events[0].message.startswith(
        "the map holds no cell in sight of the plant within 0.75 m: stopping within reach")
    assert navigator.within_reach(topdown, Pose(1.6, 0.0, 0.0))
    again = StepTrace()
    navigator.path = None  # the next plan tries the cells in sight first again, then waives
    navigator.step(topdown, free, Pose(0.75, 0.0, 0.0), False, again)
    assert navigator.sight_waived and not again.events, "said once per target"


def test_a_pocket_inside_a_counter_waives_like_no_cell_in_sight():
    """A plant on a counter against a tall wall (episode 5-46 of the five 4 m draws): the
    camera, 0.88 m up, never sees the 0.9 m counter's top, so its inside stays unknown and
    plannable, shut in by the counter's faces. Those are the only cells in sight within
    reach; the rest lie beyond the wall. Without the pocket rule the approach had no path
    and the robot explored to the step limit; now it plans to the plain stop, as where no
    cell is in sight at all."""
    from tests.test_mapping import WALL, observe

    counter = ((1.8, 3.02), (-0.6, 0.6), (0.0, 0.9))
    plant = ((2.75, 2.95), (-0.1, 0.1), (0.9, 1.3))
    topdown = TopDownMap()
    for pose in (Pose(0.0, 0.0, 0.0), Pose(2.4, -2.2, np.pi / 2), Pose(2.4, 2.2, -np.pi / 2),
                 Pose(5.0, 0.0, np.pi)):  # the last from the next room, so the wall is a wall
        topdown.update(observe(pose, [WALL, counter, plant]))
    free = plannable(topdown, 0.25)
    inside = topdown.spec.to_cell(2.4, 0.0)
    assert free[inside] and not topdown.explored[inside], "the counter's inside: unseen"
    pockets = unseen_pockets(free, topdown.free, 0.25, topdown.spec.resolution)
    assert pockets[inside] and not pockets[topdown.spec.to_cell(1.0, 0.0)]
    navigator = approach(np.array([[2.85, 0.0]]), in_sight=True, label="plant")
    in_sight = navigator.reach_mask(topdown, free) & navigator.sight(topdown)
    assert in_sight.any() and not (in_sight & ~pockets).any(), "in sight: the pocket only"
    trace = StepTrace()
    status = navigator.step(topdown, free, Pose(0.5, 0.0, 0.0), False, trace)
    assert status.state == "moving" and navigator.sight_waived
    assert [e.kind for e in trace.events] == ["stop_out_of_sight"]
    assert "within 0.75 m but in unseen pockets no way reaches: stopping" in (
        trace.events[0].message)
    end = navigator.path.xy[-1]
    assert end[0] > WALL[0][1] and navigator.distance(Pose(*end, 0.0)) <= 0.75, (
        "the plain stop, beyond the wall")
