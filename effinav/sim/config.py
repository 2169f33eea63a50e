"""Settings of the built-in simulator: camera, depth sensor model and agent body."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from effinav.config import (
    AT_LEAST_ONE,
    NON_NEGATIVE,
    POSITIVE,
    PROBABILITY,
    Bound,
    SettingError,
)


@dataclass
class SimConfig:
    width: int = 640
    """Image width in pixels."""
    height: int = 480
    """Image height in pixels."""
    hfov_deg: float = 90.0
    """Horizontal field of view in degrees (the paper uses 90)."""
    camera_height: float = 0.88
    """Height of the camera above the floor in metres."""
    camera_pitch_deg: float = 0.0
    """Camera pitch in degrees; positive looks up."""
    depth_clip: bool = False
    """Clip depth to [depth_min, depth_max]: values outside become 0 (no return)."""
    depth_min: float = 0.5
    """Nearest valid depth in metres when clipping."""
    depth_max: float = 5.0
    """Farthest valid depth in metres when clipping."""
    depth_noise_std: float = 0.0
    """Standard deviation of multiplicative Gaussian depth noise (0.01 = 1 % of the range)."""
    depth_dropout: float = 0.0
    """Fraction of depth pixels randomly set to 0 (no return)."""
    forward_step: float = 0.25
    """Distance of one move_forward in metres."""
    turn_deg: float = 30.0
    """Angle of one turn_left / turn_right in degrees."""
    body_radius: float = 0.18
    """Radius of the agent's body for collisions, metres."""
    odometry_noise_std: float = 0.0
    """Standard deviation of odometry drift added per move, metres (and radians per turn)."""
    nav_resolution: float = 0.05
    """Cell size of the navigable grid in metres."""
    seed: int = 0
    """Seed of the sensor and odometry noise."""

    BOUNDS: ClassVar[dict[str, Bound]] = {
        "width": AT_LEAST_ONE, "height": AT_LEAST_ONE,
        "hfov_deg": Bound(0.0, 180.0, low_open=True, high_open=True),
        "camera_height": POSITIVE, "camera_pitch_deg": Bound(-90.0, 90.0, True, True),
        "depth_min": NON_NEGATIVE, "depth_max": POSITIVE, "depth_noise_std": NON_NEGATIVE,
        "depth_dropout": PROBABILITY, "forward_step": POSITIVE,
        "turn_deg": Bound(0.0, 180.0, low_open=True), "body_radius": POSITIVE,
        "odometry_noise_std": NON_NEGATIVE, "nav_resolution": POSITIVE,
    }

    def check(self) -> None:
        if self.depth_min >= self.depth_max:
            raise SettingError("depth_min", f"must be below depth_max = {self.depth_max:g}, "
                                            f"got {self.depth_min:g}")
