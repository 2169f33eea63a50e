"""How the simulated agent moves: discrete actions, collisions, odometry.

Collisions are decided on the navigable grid (True = the agent's *centre* may be there, the
body radius already eroded away), so a move is a point moving along a segment. The whole
segment is checked, sampled every half cell, so that a forward step longer than a thin
obstacle cannot jump over it. A blocked move leaves the agent where it was.

Two poses are kept: the true pose (ground truth, for metrics and rendering) and the odometry
pose the agent is told, which may drift by seeded Gaussian noise per action.
"""

from __future__ import annotations

import math

import numpy as np

from effinav.grid import GridSpec
from effinav.sim.config import SimConfig
from effinav.types import Action, Pose


class Kinematics:
    """The agent's body on a navigable grid ``free`` (bool [row, col]) placed by ``spec``."""

    def __init__(
        self, free: np.ndarray, spec: GridSpec, forward_step: float = 0.25,
        turn_deg: float = 30.0, odometry_noise_std: float = 0.0, seed: int = 0,
    ) -> None:
        free = np.asarray(free, dtype=bool)
        if free.shape != spec.shape:
            raise ValueError(f"free grid shape {free.shape} does not match spec {spec.shape}")
        self.free = free
        self.spec = spec
        self.forward_step = forward_step
        self.turn = math.radians(turn_deg)
        self.odometry_noise_std = odometry_noise_std
        self.seed = seed
        self.true_pose = Pose(0.0, 0.0, 0.0)
        self.odometry_pose = self.true_pose
        self._rng = np.random.default_rng(seed)

    @classmethod
    def from_config(cls, free: np.ndarray, spec: GridSpec, config: SimConfig) -> Kinematics:
        return cls(
            free, spec, config.forward_step, config.turn_deg, config.odometry_noise_std,
            config.seed,
        )

    def reset(self, pose: Pose) -> None:
        """Place the agent; odometry restarts at the true pose and its noise stream restarts
        from the seed, so an episode replays identically."""
        self.true_pose = pose
        self.odometry_pose = pose
        self._rng = np.random.default_rng(self.seed)

    def segment_free(self, start: Pose, end: Pose) -> bool:
        """Whether every point of the straight segment from ``start`` to ``end`` is free
        (``GridSpec.segment_free``: sampled at most half a cell apart, both ends included)."""
        return self.spec.segment_free(self.free, start.xy, end.xy)

    def step(self, action: Action | str | int) -> bool:
        """Apply one action; returns True when a move was blocked (the pose then stays)."""
        action = Action.parse(action)
        if action == Action.MOVE_FORWARD:
            target = self.true_pose.moved(self.forward_step)
            if not self.segment_free(self.true_pose, target):
                return True
            self.true_pose = target
            self.odometry_pose = self._drift_position(self.odometry_pose.moved(self.forward_step))
        elif action in (Action.TURN_LEFT, Action.TURN_RIGHT):
            angle = self.turn if action == Action.TURN_LEFT else -self.turn
            self.true_pose = self.true_pose.turned(angle)
            self.odometry_pose = self.odometry_pose.turned(angle + self._noise(1)[0])
        return False

    def _noise(self, n: int) -> np.ndarray:
        """``n`` draws of odometry drift (zeros, without touching the stream, when off)."""
        if self.odometry_noise_std <= 0:
            return np.zeros(n)
        return self._rng.normal(0.0, self.odometry_noise_std, n)

    def _drift_position(self, pose: Pose) -> Pose:
        """A move's drift: metres on x and y (a turn's is radians on yaw, SimConfig)."""
        dx, dy = self._noise(2)
        return Pose(pose.x + dx, pose.y + dy, pose.yaw)
