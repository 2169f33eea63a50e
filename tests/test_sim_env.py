"""SimEnv: the Env contract over the renderer and kinematics, with its episode bookkeeping."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_fixtures import box_room, two_room_house

from effinav.envs.base import Env
from effinav.envs.sim_env import SimEnv, start_pose_of
from effinav.episodes.model import ObjectNavEpisode
from effinav.sim.config import SimConfig
from effinav.sim.house import Box, HouseObject
from effinav.types import Action, Pose

SMALL = SimConfig(width=64, height=48)


def bed_room_env(**config) -> SimEnv:
    bed = HouseObject(3, "bed", Box((3.4, 1.5, 0.25), (0.8, 1.0, 0.5)), room_id=0)
    cfg = SimConfig(width=64, height=48, **config)
    return SimEnv(box_room(4.0, 3.0, objects=[bed]), cfg)


def episode(start: Pose) -> ObjectNavEpisode:
    return ObjectNavEpisode("e0", "test/box_room", start, "bed", geodesic_distance=1.0)


def test_sim_env_is_an_env_and_a_context_manager():
    with bed_room_env() as env:
        assert isinstance(env, Env)
        with pytest.raises(RuntimeError, match="before reset"):
            env.step(Action.MOVE_FORWARD)


def test_distance_to_goal_is_zero_exactly_where_stopping_succeeds():
    """The bed's success boundary (1 m from its footprint) at x = 2.01 falls inside the grid
    cell [2.00, 2.05) whose centre counts as success: from x = 2.000 to 2.009 the geodesic
    grid says 0 while stopping fails."""
    bed = HouseObject(3, "bed", Box((3.41, 1.5, 0.25), (0.8, 1.0, 0.5)), room_id=0)
    env = SimEnv(box_room(4.0, 3.0, objects=[bed]), SMALL)
    short = []
    for x in np.arange(1.990, 2.030, 0.002):
        env.reset(episode(Pose(float(x), 1.5, 0.0)))
        distance, success = env.distance_to_goal(), env.is_success()
        assert (distance == 0.0) == success, (x, distance, success)
        if 2.0 <= x < 2.009:
            short.append(distance)
    assert short and all(0.0 < d <= 0.011 for d in short)  # the straight way in


def test_reset_observation_carries_pose_ground_truth_and_room():
    env = bed_room_env()
    obs = env.reset(episode(Pose(1.0, 1.5, 0.0)))
    assert obs.rgb.shape == (48, 64, 3) and obs.depth.shape == (48, 64)
    assert obs.semantic.shape == (48, 64) and obs.instance.shape == (48, 64)
    assert 3 in obs.instance  # the bed is straight ahead
    assert obs.pose == Pose(1.0, 1.5, 0.0) and obs.timestamp == 0.0 and not obs.collided
    assert obs.extras["room_type"] == "bedroom"
    assert obs.intrinsics.width == 64


def test_moving_towards_the_goal_reaches_success():
    env = bed_room_env()
    env.reset(episode(Pose(1.0, 1.5, 0.0)))
    start_distance = env.distance_to_goal()
    assert env.geodesic_distance() == pytest.approx(start_distance)
    assert start_distance == pytest.approx(1.0, abs=0.1)
    assert env.is_success() is False
    for step in range(1, 6):
        obs = env.step(Action.MOVE_FORWARD)
        assert obs.timestamp == pytest.approx(step * env.step_seconds)
    assert env.is_success() is True
    assert env.distance_to_goal() == 0.0
    assert env.geodesic_distance() == pytest.approx(start_distance)
    assert env.path_length == pytest.approx(1.25)
    assert env.true_pose().x == pytest.approx(2.25)


def test_only_the_goals_the_episode_lists_count():
    """Two beds; the episode lists only the far one (as the maker does when the near one cannot
    be seen): L* is measured to it, and stopping beside the near one is no success. Without a
    goals list every bed counts."""
    from effinav.episodes.model import GoalInstance

    near = HouseObject(3, "bed", Box((1.2, 0.5, 0.25), (0.8, 0.6, 0.5)), room_id=0)
    far = HouseObject(4, "bed", Box((3.5, 2.5, 0.25), (0.6, 0.6, 0.5)), room_id=0)
    env = SimEnv(box_room(4.0, 3.0, objects=[near, far]), SMALL)
    start = Pose(1.2, 1.5, 0.0)  # 0.7 m from the near bed: already inside its success region
    listed = ObjectNavEpisode("e1", "test/box_room", start, "bed", geodesic_distance=1.0,
                              goals=[GoalInstance(4, "bed", far.box.center)])
    env.reset(listed)
    assert env.is_success() is False
    to_far = math.hypot(3.2 - 1.2, 2.2 - 1.5) - 1.0  # to 1 m from the far bed's corner
    assert env.geodesic_distance() == pytest.approx(to_far, rel=0.08)
    env.reset(episode(start))
    assert env.is_success() is True and env.geodesic_distance() == 0.0
    wrong = ObjectNavEpisode("e2", "test/box_room", start, "bed", geodesic_distance=1.0,
                             goals=[GoalInstance(9, "bed", (0.0, 0.0, 0.0))])
    env.reset(wrong)
    with pytest.raises(ValueError, match=r"goals \[9\] are not bed instances"):
        env.is_success()


def test_blocked_move_is_counted_and_reported():
    env = bed_room_env()
    env.reset(Pose(0.5, 1.5, math.pi))
    assert not env.step(Action.MOVE_FORWARD).collided
    obs = env.step(Action.MOVE_FORWARD)
    assert obs.collided
    assert env.collisions == 1 and env.steps == 2
    assert env.path_length == pytest.approx(0.25)
    assert obs.pose.x == pytest.approx(0.25)


def test_goal_less_reset_knows_no_distances():
    env = bed_room_env()
    env.reset_to(Pose(1.0, 1.5, 0.0))
    assert env.true_pose() == Pose(1.0, 1.5, 0.0)
    assert env.distance_to_goal() is None and env.is_success() is None
    assert env.geodesic_distance() is None


def test_start_off_the_free_space_is_rejected():
    env = bed_room_env()
    with pytest.raises(ValueError, match="not navigable"):
        env.reset(Pose(3.4, 1.5, 0.0))  # inside the bed


def test_odometry_noise_reaches_the_observation_but_not_the_true_pose():
    env = bed_room_env(odometry_noise_std=0.05)
    env.reset(Pose(1.0, 1.5, 0.0))
    obs = None
    for _ in range(3):
        obs = env.step(Action.MOVE_FORWARD)
    assert env.true_pose().x == pytest.approx(1.75)
    assert obs.pose.distance_to(env.true_pose()) > 1e-3
    assert obs.true_pose == env.true_pose()  # ground truth for the stand-ins only


def test_episodes_replay_identically_with_noise():
    env = bed_room_env(odometry_noise_std=0.05, depth_noise_std=0.02)
    runs = []
    for _ in range(2):
        env.reset(Pose(1.0, 1.5, 0.0))
        obs = env.step(Action.MOVE_FORWARD)
        runs.append((obs.pose, obs.depth.copy()))
    assert runs[0][0] == runs[1][0]
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


def test_room_type_follows_the_agent_through_a_doorway():
    env = SimEnv(two_room_house(), SMALL)
    assert env.reset(Pose(3.0, 2.0, 0.0)).extras["room_type"] == "bedroom"
    for _ in range(8):
        obs = env.step(Action.MOVE_FORWARD)
    assert obs.extras["room_type"] == "kitchen"


def test_start_pose_of_accepts_poses_triples_and_episodes():
    pose = Pose(1.0, 2.0, 0.5)
    assert start_pose_of(pose) == pose
    assert start_pose_of((1.0, 2.0, 0.5)) == pose
    assert start_pose_of(episode(pose)) == pose
    with pytest.raises(TypeError, match="start_pose"):
        start_pose_of("kitchen")
