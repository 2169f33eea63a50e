"""The true-frame map a stand-in VLM judges pixels on under odometry drift: built only once
the odometry is off, from the same frames at their true poses, and handed to the oracle only."""

from __future__ import annotations

import dataclasses

import numpy as np

from effinav.agents.effinav_agent import EffiNavAgent
from effinav.envs.sim_env import SimEnv
from effinav.mapping.topdown import TopDownMap
from effinav.perception.gt_detector import GroundTruthDetector
from effinav.sim.config import SimConfig
from effinav.types import Pose
from effinav.vlm.oracle import OracleVLM, house_room_lookup
from effinav.vlm.true_frame_map import TrueFrameMap
from tests.sim_fixtures import two_room_house


def test_it_is_the_agents_map_while_exact_then_the_frames_at_their_true_poses():
    env = SimEnv(two_room_house(), SimConfig(width=160, height=120))
    first = env.reset_to(Pose(1.0, 2.0, 0.0))
    second = env.step("turn_left")
    assert first.true_pose == first.pose and second.true_pose == second.pose
    drifted = dataclasses.replace(second, pose=second.pose.turned(0.3))

    truth, agent_map, reference = TrueFrameMap(), TopDownMap(), TopDownMap()
    for observation in (first, drifted):
        truth.see(observation, agent_map)
        agent_map.update(observation)
        if observation is first:
            assert truth.layers() is None  # exact so far: nothing kept, the agent's map is it
    reference.update(first)
    reference.update(second)
    layers = truth.layers()
    assert layers is not None and layers.spec == reference.spec
    assert np.array_equal(layers.obstacle, reference.obstacle)
    assert np.array_equal(layers.explored, reference.explored)
    assert not np.array_equal(agent_map.obstacle, reference.obstacle)  # the drifted one differs

    robot = TrueFrameMap()  # a real robot's frames carry no truth: nothing is ever kept
    robot.see(dataclasses.replace(drifted, true_pose=None), agent_map)
    assert robot.layers() is None


class SeeingOracle(OracleVLM):
    """The oracle, keeping every context the agent hands it."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.contexts = []

    def observe(self, context):
        self.contexts.append(context)
        super().observe(context)


def contexts_of_first_decision(odometry_noise_std: float):
    house = two_room_house()
    env = SimEnv(house, SimConfig(width=160, height=120, odometry_noise_std=odometry_noise_std))
    oracle = SeeingOracle(room_lookup=house_room_lookup(house))
    agent = EffiNavAgent(oracle, GroundTruthDetector())
    agent.reset("refrigerator")
    observation = env.reset_to(Pose(1.0, 2.0, np.pi))
    for _ in range(20):
        action, trace = agent.act(observation)
        if oracle.contexts:
            return oracle.contexts
        observation = env.step(action)
    raise AssertionError("the agent never asked the oracle")


def test_the_agent_hands_the_true_frame_map_to_the_stand_in_only_under_drift():
    assert all(c.true_map is None for c in contexts_of_first_decision(0.0))
    drifted = contexts_of_first_decision(0.02)
    assert all(c.true_map is not None for c in drifted)
    assert drifted[0].observation.true_pose != drifted[0].observation.pose
