"""Agent motion on a navigable grid: step sizes, blocked moves, no tunnelling, odometry drift."""

from __future__ import annotations

import math

import numpy as np
import pytest

from effinav.grid import GridSpec
from effinav.sim.kinematics import Kinematics
from effinav.types import Action, Pose

RES = 0.05


def open_floor(size: float = 4.0) -> tuple[np.ndarray, GridSpec]:
    spec = GridSpec.covering(0.0, 0.0, size, size, RES)
    return np.ones(spec.shape, dtype=bool), spec


def block_x(free: np.ndarray, spec: GridSpec, x0: float, x1: float) -> None:
    """Block the cells whose centre has x in [x0, x1) (a wall across the whole grid)."""
    xs, _ = spec.to_world(np.zeros(spec.cols), np.arange(spec.cols))
    free[:, (xs >= x0) & (xs < x1)] = False


def test_forward_moves_one_step_along_heading():
    kin = Kinematics(*open_floor())
    kin.reset(Pose(1.0, 1.0, math.radians(30)))
    assert kin.step(Action.MOVE_FORWARD) is False
    pose = kin.true_pose
    assert math.hypot(pose.x - 1.0, pose.y - 1.0) == pytest.approx(0.25)
    assert pose.x == pytest.approx(1.0 + 0.25 * math.cos(math.radians(30)))
    assert pose.yaw == pytest.approx(math.radians(30))


def test_turns_are_thirty_degrees_and_stop_does_nothing():
    kin = Kinematics(*open_floor())
    kin.reset(Pose(1.0, 1.0, 0.0))
    kin.step("turn_left")
    assert kin.true_pose.yaw == pytest.approx(math.radians(30))
    kin.step(Action.TURN_RIGHT)
    kin.step(Action.TURN_RIGHT)
    assert kin.true_pose.yaw == pytest.approx(math.radians(-30))
    before = kin.true_pose
    assert kin.step(Action.STOP) is False
    assert kin.true_pose == before


def test_wall_blocks_and_pose_stays():
    free, spec = open_floor()
    block_x(free, spec, 2.0, 4.0)
    kin = Kinematics(free, spec)
    kin.reset(Pose(1.85, 1.0, 0.0))
    assert kin.step(Action.MOVE_FORWARD) is True
    assert kin.true_pose == Pose(1.85, 1.0, 0.0)
    assert kin.odometry_pose == Pose(1.85, 1.0, 0.0)
    for _ in range(3):
        kin.step(Action.TURN_LEFT)
    assert kin.step(Action.MOVE_FORWARD) is False  # along the wall is fine


def test_thin_obstacle_cannot_be_tunnelled_through():
    free, spec = open_floor()
    block_x(free, spec, 2.0, 2.05)  # one cell thick, far thinner than a 0.25 m step
    kin = Kinematics(free, spec)
    kin.reset(Pose(1.9, 1.0, 0.0))
    target = kin.true_pose.moved(0.25)
    assert spec.segment_free(free, target.xy, target.xy)  # the endpoint alone would pass
    assert kin.step(Action.MOVE_FORWARD) is True
    assert kin.true_pose == Pose(1.9, 1.0, 0.0)


def test_leaving_the_grid_is_a_collision():
    kin = Kinematics(*open_floor(1.0))
    kin.reset(Pose(0.9, 0.5, 0.0))
    assert kin.step(Action.MOVE_FORWARD) is True


def test_odometry_drifts_while_true_pose_stays_exact():
    kin = Kinematics(*open_floor(), odometry_noise_std=0.02, seed=3)
    kin.reset(Pose(0.5, 0.5, math.radians(45)))
    for _ in range(8):
        assert kin.step(Action.MOVE_FORWARD) is False
    kin.step(Action.TURN_LEFT)
    true, odom = kin.true_pose, kin.odometry_pose
    assert true.x == pytest.approx(0.5 + 2.0 * math.cos(math.radians(45)), abs=1e-9)
    assert true.yaw == pytest.approx(math.radians(75), abs=1e-9)
    assert odom.distance_to(true) > 1e-3
    assert abs(odom.yaw - true.yaw) > 1e-6


def test_odometry_noise_is_seeded_and_restarts_on_reset():
    def run(seed):
        kin = Kinematics(*open_floor(), odometry_noise_std=0.05, seed=seed)
        kin.reset(Pose(0.5, 0.5, 0.0))
        for action in [Action.MOVE_FORWARD, Action.TURN_LEFT, Action.MOVE_FORWARD]:
            kin.step(action)
        return kin

    a = run(1)
    assert a.odometry_pose == run(1).odometry_pose
    assert a.odometry_pose != run(2).odometry_pose
    first = a.odometry_pose
    a.reset(Pose(0.5, 0.5, 0.0))
    for action in [Action.MOVE_FORWARD, Action.TURN_LEFT, Action.MOVE_FORWARD]:
        a.step(action)
    assert a.odometry_pose == first


def test_without_noise_odometry_equals_true_pose():
    kin = Kinematics(*open_floor())
    kin.reset(Pose(1.0, 1.0, 0.3))
    for action in [Action.MOVE_FORWARD, Action.TURN_RIGHT, Action.MOVE_FORWARD]:
        kin.step(action)
    assert kin.odometry_pose == kin.true_pose


def test_mismatched_grid_and_spec_are_rejected():
    free, spec = open_floor()
    with pytest.raises(ValueError, match="does not match"):
        Kinematics(free[:-1], spec)
