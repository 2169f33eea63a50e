"""``agent.squeeze_detour``: squeezing through a gap the clearance margin shuts, on the way to
a found goal, rather than driving round (episodes 2-44, 2-10 and 3-10 of the five 4 m draws).

The house: two rooms split by a wall with a 0.5 m gap in front of the start, which the
planner's margin (0.18 m body + 0.07 m) closes and the bare body (0.18 m, the simulator's too)
passes, and, in most tests, a 1 m doorway at the far end. The bed stands beyond the gap.
"""

from __future__ import annotations

import re

import numpy as np

from effinav.agents.frontier import FrontierAgent
from effinav.episodes import make_episodes
from effinav.perception.gt_detector import GroundTruthDetector
from effinav.sim.house import Box, House, HouseObject, Room, Wall
from effinav.types import Pose
from tests.sim_fixtures import enclosing_walls, rect
from tests.test_agents import run

HEIGHT = 2.7
BESIDE_THE_WALL = (3.73, 3.2)
"""A seen spot 0.22 m from the dividing wall's face, away from the gap: traversable for the
bare body (0.18 m), not with the margin (0.25 m)."""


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


def squeezing_agent(squeeze_detour: float) -> FrontierAgent:
    agent = FrontierAgent(GroundTruthDetector())
    agent.config.spin_turns = 0
    agent.config.squeeze_detour = squeeze_detour
    return agent


def drive(doorway: bool, squeeze_detour: float, max_steps: int = 200):
    house, episode = bed_beyond_a_gap(doorway)
    traces = []
    outcome = run(squeezing_agent(squeeze_detour), house, episode, max_steps=max_steps,
                  traces=traces)
    return outcome, squeeze_events(traces)


def squeeze_events(traces) -> list[tuple[int, str]]:
    return [(step, e.message) for step, t in enumerate(traces) for e in t.events
            if e.kind == "squeeze"]


def test_off_by_default_the_robot_drives_round_by_the_doorway():
    outcome, squeezes = drive(doorway=True, squeeze_detour=0.0)
    assert outcome.success and not squeezes
    assert outcome.path_length > 5.0, "through the doorway 3 m up and back down"


def test_a_way_through_the_gap_that_saves_metres_is_squeezed_through():
    outcome, squeezes = drive(doorway=True, squeeze_detour=3.0)
    assert outcome.success and outcome.collisions == 0
    assert outcome.path_length < 2.0, "straight through the gap"
    assert len(squeezes) == 1
    found = re.fullmatch(r"the way to the bed with the clearance margin ([\d.]+) m, with the "
                         r"bare body radius ([\d.]+) m: planning with the bare radius for up "
                         r"to 40 steps", squeezes[0][1])
    assert found, squeezes[0][1]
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
    plain, squeezes = drive(doorway=False, squeeze_detour=0.0)
    assert plain.success and not squeezes
    ruled, squeezes = drive(doorway=False, squeeze_detour=3.0)
    assert ruled.success and len(squeezes) == 1
    assert ruled.steps <= plain.steps / 2 and ruled.path_length <= plain.path_length


def test_the_squeeze_ends_once_it_no_longer_saves_the_metres():
    """A bump's marks across the gap, heavy enough that no view clears them, leave the
    doorway as the only way, as long for the bare body as with the margin: at the next
    scheduled plan the squeeze ends, and the robot plans with the margin again rather than
    on the bare grid for the rest of its 40 steps."""
    house, episode = bed_beyond_a_gap(doorway=True)
    agent = squeezing_agent(3.0)
    gap = np.stack(np.meshgrid(np.arange(3.85, 4.16, 0.025),
                               np.arange(3.6, 4.41, 0.025)), -1).reshape(-1, 2)
    original = agent.act

    def act(observation):
        action, trace = original(observation)
        if any(e.kind == "squeeze" for e in trace.events):
            agent.map.mark_obstacles_xy(gap, weight=200)
        return action, trace

    agent.act = act
    traces = []
    outcome = run(agent, house, episode, max_steps=200, traces=traces)
    (started, _), (ended, message) = squeeze_events(traces)
    assert message.startswith("squeezing no longer saves 3 m on the way to the bed")
    assert started < ended < started + agent.config.squeeze_steps - 10
    spot = traces[started].map.spec.to_cell(*BESIDE_THE_WALL)
    assert traces[started].map.plannable[spot], "the bare grid while squeezing"
    assert not traces[ended].map.plannable[spot], "the margin's grid again"
    assert outcome.success and outcome.path_length > 5.0, "round by the doorway"
