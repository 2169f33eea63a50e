"""``agent.stop_in_sight``: the goal approach keeps its stop on the goal's side of the walls.

The map is built from real simulator views of ProcTHOR house 15 (episode 42 of the fourth 4 m
draw; see ``tests/test_behind_walls.py``), where a toilet stands against the bathroom wall
with an arm of the bedroom on the wall's other side.
"""

from __future__ import annotations

import numpy as np
import pytest

from effinav.agents.exploring import plannable
from effinav.agents.navigator import Navigator
from effinav.envs.sim_env import SimEnv
from effinav.mapping import TopDownMap
from effinav.perception.goal_region import goal_points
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



def approach(points, in_sight: bool) -> Navigator:
    navigator = Navigator(in_sight=in_sight)
    navigator.set_target(points, 0.75, "toilet")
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
    if in_sight:  # every bedroom cell is gone, and the robot is told why it drives on
        assert not (mask & ~bathroom).any()
        trace = StepTrace()
        status = navigator.step(topdown, free, BEDROOM_SPOT, False, trace)
        assert status.state == "moving"
        assert [e.kind for e in trace.events] == ["wall_between"]
        assert "0.45 m from the toilet, but a wall of the map stands between" in (
            trace.events[0].message)


def test_a_goal_that_is_all_wall_is_reached_from_its_own_side():
    """A goal whose every cell is a wall (a fridge's face, seen from the front) still starts
    ways, on the side the robot saw it from; the wall's far side, seen from behind, stays out."""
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
