"""``agent.stop_in_sight`` takes no unseen stop beyond a wall, even where nothing is in sight.

Where the map holds no cell in sight of the goal, the option stops as without it
(``tests/test_stop_in_sight.py``), but only on cells the map has seen. The planner drives
through unknown space, so a book on a bed against a wall, whose cells within the 0.75 m stop
distance all lie on the wall's far side, was otherwise "reached" by a way round the wall's end
(episode 3-11 of the five 4 m draws: a book on a bed against the house's outer wall, and a way
round the outside of the house). The maps here are built from analytic depth of boxes, seen
from one pose.
"""

from __future__ import annotations

import numpy as np
import pytest

from effinav.agents.exploring import plannable
from effinav.agents.navigator import Navigator
from effinav.mapping import TopDownMap
from effinav.trace import StepTrace
from effinav.types import Pose
from tests.test_mapping import WALL, observe

START = Pose(0.0, 0.0, 0.0)
BED = ((2.1, 3.02), (-0.6, 0.6), (0.0, 0.45))
"""Against the wall's face (x = 3.02), 0.92 m deep. Its top (0.45 m) is below
``map.wall_foot_height``, so its back edge gives the wall cells behind it their foot: the map
holds the wall behind the bed too, as it held the wall behind the bed of 3-11."""
BOOK = np.array([[2.95, 0.0]])
"""On the bed, 7 cm from the wall: nothing on the room's side is within 0.75 m of it (the bed
and the body's 0.25 m margin round it), the cells beyond the wall are."""


@pytest.fixture(scope="module")
def bedroom():
    topdown = TopDownMap()
    topdown.update(observe(START, [WALL, BED]))
    return topdown


def first_step(topdown, points, in_sight):
    navigator = Navigator(0.25, in_sight=in_sight)
    navigator.set_target(points, 0.75, "book")
    trace = StepTrace()
    status = navigator.step(topdown, plannable(topdown, 0.25), START, False, trace)
    return navigator, status, trace


def test_the_wall_behind_the_bed_is_on_the_map(bedroom):
    spec = bedroom.spec
    behind = spec.to_cell(np.full(5, 3.025), np.linspace(-0.5, 0.5, 5))
    assert bedroom.walls[behind].all()
    beyond = spec.to_cell(3.4, 0.0)
    assert not bedroom.free[beyond] and not bedroom.explored[beyond], "never seen"


def test_without_stop_in_sight_the_way_ends_beyond_the_wall(bedroom):
    """As documented: the plain approach knows no walls."""
    navigator, status, trace = first_step(bedroom, BOOK, in_sight=False)
    assert status.state == "moving" and not trace.events
    end = navigator.path.xy[-1]
    assert end[0] > 3.2 and navigator.distance(Pose(*end, 0.0)) <= 0.75
    assert navigator.path.length_m > 6.0, "round the wall's end at y = +-4 m"


def test_with_stop_in_sight_that_stop_is_none_and_the_robot_is_told(bedroom):
    """No cell within reach is in sight, so the sight is waived; the plain mask's cells are
    all unseen, so no stop is left: no path, and the robot explores on."""
    navigator, status, trace = first_step(bedroom, BOOK, in_sight=True)
    assert status.state == "no_path" and navigator.path is None
    assert not navigator.sight_waived, "nothing to waive for: the next plan tries sight again"
    assert [e.kind for e in trace.events] == ["stop_beyond_wall"]
    assert trace.events[0].message == (
        "no cell within 0.75 m of the book is in sight of it, and none the map has seen is "
        "reachable: no stop yet, exploring on")
    again = StepTrace()
    assert navigator.step(bedroom, plannable(bedroom, 0.25), START, False, again).state == (
        "no_path")
    assert not again.events, "said once per target"


def test_a_stop_the_map_has_seen_is_planned_to_as_before(bedroom):
    """A book at the bed's foot: its stop is on the seen floor in front of the bed, in sight,
    and the plan is the plain one."""
    foot = np.array([[2.15, 0.0]])
    plain, _, _ = first_step(bedroom, foot, in_sight=False)
    ruled, status, trace = first_step(bedroom, foot, in_sight=True)
    assert status.state == "moving" and not trace.events
    assert bedroom.free[bedroom.spec.to_cell(*ruled.path.xy[-1])]
    assert np.array_equal(plain.path.cells, ruled.path.cells)


def test_an_unseen_stop_in_sight_of_the_goal_is_kept():
    """A book at the far edge of a low table in the open: the floor behind the table is
    unseen, and its stop is there, but no wall stands between: the plan is the plain one,
    round the table."""
    table = ((1.5, 2.3), (-0.7, 0.7), (0.0, 0.45))
    topdown = TopDownMap()
    topdown.update(observe(START, [table]))
    book = np.array([[2.25, 0.0]])
    plain, _, _ = first_step(topdown, book, in_sight=False)
    ruled, status, trace = first_step(topdown, book, in_sight=True)
    end = ruled.path.xy[-1]
    assert status.state == "moving" and not trace.events
    assert end[0] > 2.3 and not topdown.explored[topdown.spec.to_cell(*end)]
    assert np.array_equal(plain.path.cells, ruled.path.cells)
