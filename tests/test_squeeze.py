"""``agent.squeeze_detour``: squeezing through a gap the clearance margin shuts, on the way to
a found goal, rather than driving round (episodes 2-44, 2-10 and 3-10 of the five 4 m draws).

The house: two rooms split by a wall with a 0.5 m gap in front of the start, which the
planner's margin (0.18 m body + 0.07 m) closes and the bare body (0.18 m, the simulator's too)
passes, and, in most tests, a 1 m doorway at the far end. The bed stands beyond the gap.
"""

from __future__ import annotations

import re

from effinav.agents.frontier import FrontierAgent
from effinav.episodes import make_episodes
from effinav.perception.gt_detector import GroundTruthDetector
from effinav.sim.house import Box, House, HouseObject, Room, Wall
from effinav.types import Pose
from tests.sim_fixtures import enclosing_walls, rect
from tests.test_agents import run

HEIGHT = 2.7


def bed_beyond_a_gap(doorway: bool):
    """The house and a one-episode set, the robot 1.2 m before the gap, facing it."""
    rooms = [Room(0, "bedroom", rect(0, 0, 4, 8)), Room(1, "kitchen", rect(4, 0, 8, 8))]
    top = 7.0 if doorway else 8.0  # the wall above the gap ends at the doorway, if any
    walls = enclosing_walls(0, 0, 8, 8, HEIGHT, room_id=-1) + [
        Wall(Box((4.0, 1.875, HEIGHT / 2), (0.1, 3.75, HEIGHT)), 0),
        Wall(Box((4.0, (4.25 + top) / 2, HEIGHT / 2), (0.1, top - 4.25, HEIGHT)), 1),
    ]
    bed = HouseObject(1, "bed", Box((5.6, 4.0, 0.3), (1.0, 0.8, 0.6)), room_id=1)
    house = House("gap", rooms, walls, [bed], wall_height=HEIGHT)
    episode = make_episodes([("gap", house)], 1, 0, categories=["bed"],
                            geodesic_band=(0.0, 30.0))[0]
    episode.start_pose = Pose(2.8, 4.0, 0.0)
    return house, episode


def drive(doorway: bool, squeeze_detour: float | None, max_steps: int = 200):
    """Run the frontier agent (no spin) with ``agent.squeeze_detour`` (None: the default);
    the outcome and the messages of its ``squeeze`` events."""
    house, episode = bed_beyond_a_gap(doorway)
    agent = FrontierAgent(GroundTruthDetector())
    agent.config.spin_turns = 0
    if squeeze_detour is not None:
        agent.config.squeeze_detour = squeeze_detour
    traces = []
    outcome = run(agent, house, episode, max_steps=max_steps, traces=traces)
    return outcome, [e.message for t in traces for e in t.events if e.kind == "squeeze"]


def test_off_by_default_the_robot_drives_round_by_the_doorway():
    outcome, squeezes = drive(doorway=True, squeeze_detour=None)
    assert outcome.success and not squeezes
    assert outcome.path_length > 5.0, "through the doorway 3 m up and back down"


def test_a_way_through_the_gap_that_saves_metres_is_squeezed_through():
    outcome, squeezes = drive(doorway=True, squeeze_detour=3.0)
    assert outcome.success and outcome.collisions == 0
    assert outcome.path_length < 2.0, "straight through the gap"
    assert len(squeezes) == 1
    found = re.fullmatch(r"the way to the bed with the clearance margin ([\d.]+) m, with the "
                         r"bare body radius ([\d.]+) m: planning with the bare radius for 40 "
                         r"steps", squeezes[0])
    assert found, squeezes[0]
    margin, body = float(found[1]), float(found[2])
    assert body + 3.0 <= margin and body < 2.0


def test_a_saving_below_the_setting_is_not_squeezed_for():
    outcome, squeezes = drive(doorway=True, squeeze_detour=10.0)
    assert outcome.success and not squeezes and outcome.path_length > 5.0


def test_with_no_way_but_the_gap_the_rule_squeezes_before_exploring():
    """Without the doorway the only way with the margin runs through unseen space round the
    outside of the house. Without the rule the robot turns and explores until nothing is
    reachable with the margin, and only then squeezes (event ``no_path``); with it, it
    squeezes as soon as it plans to the bed, and is there in half the steps."""
    plain, squeezes = drive(doorway=False, squeeze_detour=None)
    assert plain.success and not squeezes
    ruled, squeezes = drive(doorway=False, squeeze_detour=3.0)
    assert ruled.success and len(squeezes) == 1
    assert ruled.steps <= plain.steps / 2 and ruled.path_length <= plain.path_length
