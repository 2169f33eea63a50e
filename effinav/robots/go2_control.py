"""Discrete actions as bounded, odometry-closed velocity commands: the Go2's control logic.

Kept free of DDS and of clocks so it can be tested with plain numbers: the driver
(:mod:`effinav.robots.go2`) feeds it odometry samples and sends what it returns. A turn of
30 degrees or a 0.25 m step is not timed open-loop (the gait slips, and latency varies);
it is driven until odometry says it is done, at speeds never above the limits, and given up
with a stop when the odometry goes stale (watchdog) or the action overruns its time budget.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from effinav.config import NON_NEGATIVE, POSITIVE, Bound, SettingError, check_settings
from effinav.types import Action, Pose, wrap_angle


@dataclass
class Go2ControlConfig:
    """Step sizes, speed limits and safety timeouts of the discrete-action controller."""

    turn_angle_deg: float = 30.0
    """One TURN_LEFT / TURN_RIGHT, degrees (the paper's 30)."""
    forward_distance: float = 0.25
    """One MOVE_FORWARD, metres (Habitat's step)."""
    max_linear_speed: float = 0.3
    """Cap on |vx|, m/s: walking pace indoors, well under the Go2's 1.5+ m/s."""
    max_angular_speed: float = 0.6
    """Cap on |vyaw|, rad/s: a 30 degree turn in about a second."""
    min_linear_speed: float = 0.05
    """Floor on |vx| while moving: below it the gait stalls short of the target."""
    min_angular_speed: float = 0.15
    """Floor on |vyaw| while turning, for the same reason."""
    linear_gain: float = 1.5
    """Proportional gain, (m/s) per metre of remaining distance."""
    angular_gain: float = 2.0
    """Proportional gain, (rad/s) per radian of remaining angle."""
    distance_tolerance: float = 0.03
    """A step is done within this many metres of its target."""
    angle_tolerance_deg: float = 3.0
    """A turn is done within this many degrees of its target."""
    watchdog_s: float = 0.25
    """No odometry newer than this many seconds -> stop: never drive blind."""
    action_timeout_s: float = 4.0
    """An action still unfinished after this long is abandoned with a stop (blocked, slipping)."""
    rate_hz: float = 20.0
    """How often the driver re-sends the velocity command (the Go2 wants a steady stream)."""

    BOUNDS: ClassVar[dict[str, Bound]] = {
        "turn_angle_deg": POSITIVE, "forward_distance": POSITIVE,
        "max_linear_speed": POSITIVE, "max_angular_speed": POSITIVE,
        "min_linear_speed": NON_NEGATIVE, "min_angular_speed": NON_NEGATIVE,
        "linear_gain": POSITIVE, "angular_gain": POSITIVE, "distance_tolerance": POSITIVE,
        "angle_tolerance_deg": POSITIVE, "watchdog_s": POSITIVE, "action_timeout_s": POSITIVE,
        "rate_hz": POSITIVE,
    }
    """A zero speed cap never finishes an action, a zero watchdog stops every one."""

    def check(self) -> None:
        for floor, cap in (("min_linear_speed", "max_linear_speed"),
                           ("min_angular_speed", "max_angular_speed")):
            low, high = getattr(self, floor), getattr(self, cap)
            if low > high:  # the floor would push the robot past its cap
                raise SettingError(floor, f"must be at most {cap} = {high:g}, got {low:g}")


@dataclass(frozen=True)
class Odometry:
    """One sport-mode state sample: position and IMU yaw in the robot's odometry frame."""

    x: float
    y: float
    yaw: float
    stamp: float
    """Seconds on the driver's monotonic clock when the sample arrived."""


@dataclass(frozen=True)
class Velocity:
    """One body-frame velocity command (SportClient.Move's vx, vy, vyaw)."""

    vx: float = 0.0
    vy: float = 0.0
    vyaw: float = 0.0


STOP = Velocity()


def map_pose(sample: Odometry, origin: Odometry) -> Pose:
    """The sample in the map frame: the pose at connect is the map's origin facing +x, as the
    simulator's episodes start, so maps from real and simulated runs compare."""
    dx, dy = sample.x - origin.x, sample.y - origin.y
    c, s = math.cos(-origin.yaw), math.sin(-origin.yaw)
    return Pose(c * dx - s * dy, s * dx + c * dy, wrap_angle(sample.yaw - origin.yaw))


class ActionController:
    """One discrete action at a time: ``start`` it at a pose, then call ``update`` with each
    fresh pose until it reports done; every command is within the configured limits."""

    def __init__(self, config: Go2ControlConfig | None = None):
        self.config = config or Go2ControlConfig()
        check_settings(self.config, "go2.")  # refuse to drive with bad limits
        self.action: Action | None = None
        self.reason = ""
        """Why the last action ended: reached, timeout, stale_odometry, stop."""
        self._start: Pose | None = None
        self._started_at = 0.0
        self._target_yaw = 0.0

    def start(self, action: Action, pose: Pose, now: float) -> None:
        action = Action.parse(action)
        self.action, self._start, self._started_at, self.reason = action, pose, now, ""
        turn = math.radians(self.config.turn_angle_deg)
        offset = {Action.TURN_LEFT: turn, Action.TURN_RIGHT: -turn}.get(action, 0.0)
        self._target_yaw = wrap_angle(pose.yaw + offset)

    def update(self, pose: Pose | None, pose_age: float, now: float) -> tuple[Velocity, bool]:
        """(command, done) for the current pose; ``pose_age`` is seconds since the pose's
        sample arrived. A stale pose or an overrun ends the action with STOP."""
        if self.action is None or self._start is None:
            raise RuntimeError("start an action before updating the controller")
        cfg = self.config
        if self.action == Action.STOP:
            return self._finish("stop")
        if pose is None or pose_age > cfg.watchdog_s:
            return self._finish("stale_odometry")
        if now - self._started_at > cfg.action_timeout_s:
            return self._finish("timeout")
        if self.action == Action.MOVE_FORWARD:
            return self._forward(pose)
        return self._turn(pose)

    def _forward(self, pose: Pose) -> tuple[Velocity, bool]:
        cfg, start = self.config, self._start
        assert start is not None
        travelled = float((pose.xy - start.xy) @ start.heading())
        remaining = cfg.forward_distance - travelled
        if remaining <= cfg.distance_tolerance:
            return self._finish("reached")
        vx = _bounded(cfg.linear_gain * remaining, cfg.min_linear_speed, cfg.max_linear_speed)
        heading_error = wrap_angle(start.yaw - pose.yaw)  # hold the heading it started with
        vyaw = max(-cfg.max_angular_speed, min(cfg.max_angular_speed,
                                               cfg.angular_gain * heading_error))
        return Velocity(vx=vx, vyaw=vyaw), False

    def _turn(self, pose: Pose) -> tuple[Velocity, bool]:
        cfg = self.config
        error = wrap_angle(self._target_yaw - pose.yaw)
        if abs(error) <= math.radians(cfg.angle_tolerance_deg):
            return self._finish("reached")
        magnitude = _bounded(cfg.angular_gain * abs(error), cfg.min_angular_speed,
                             cfg.max_angular_speed)
        return Velocity(vyaw=math.copysign(magnitude, error)), False

    def _finish(self, reason: str) -> tuple[Velocity, bool]:
        self.reason = reason
        return STOP, True


def _bounded(value: float, low: float, high: float) -> float:
    """``value`` clamped into [low, high] (speeds here are magnitudes)."""
    return max(low, min(high, value))
