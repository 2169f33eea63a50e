"""Core value types shared by every layer: poses, cameras, observations, actions.

Frame conventions (used everywhere in effinav):

* **World / map frame**: right-handed, metres. ``x`` and ``y`` span the floor, ``z`` points up,
  the floor is ``z = 0``. A 2-D pose is ``(x, y, yaw)`` with ``yaw`` in radians,
  counter-clockwise from ``+x``.
* **Camera frame**: OpenCV convention, ``x`` right, ``y`` down, ``z`` forward (optical axis).
  A camera with zero pitch looks along the agent's heading; positive pitch looks up.
* **Image**: row ``v`` down, column ``u`` right; pixel centres at integer coordinates.

Habitat uses ``y`` up and ``-z`` forward; :mod:`effinav.episodes` converts at its border so that
nothing else has to know.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np


class Action(enum.IntEnum):
    """The discrete actions of ObjectNav (Habitat's ids, so recorded runs compare)."""

    STOP = 0
    MOVE_FORWARD = 1
    TURN_LEFT = 2
    TURN_RIGHT = 3

    @classmethod
    def parse(cls, name: str | int | Action) -> Action:
        """Accept ``"move_forward"``, ``"MOVE_FORWARD"``, ``1`` or an Action."""
        if isinstance(name, Action):
            return name
        if isinstance(name, int):
            return cls(name)
        try:
            return cls[str(name).strip().upper()]
        except KeyError:
            valid = ", ".join(a.name.lower() for a in cls)
            raise ValueError(f"unknown action {name!r}; expected one of {valid}") from None


@dataclass(frozen=True)
class Pose:
    """A planar pose in the map frame: position in metres, heading in radians (CCW from +x)."""

    x: float
    y: float
    yaw: float

    @property
    def xy(self) -> np.ndarray:
        return np.array([self.x, self.y], dtype=np.float64)

    def heading(self) -> np.ndarray:
        """Unit vector of the heading in the map frame."""
        return np.array([math.cos(self.yaw), math.sin(self.yaw)])

    def moved(self, distance: float) -> Pose:
        """The pose after driving ``distance`` metres straight ahead."""
        return Pose(
            self.x + distance * math.cos(self.yaw), self.y + distance * math.sin(self.yaw), self.yaw
        )

    def turned(self, angle: float) -> Pose:
        """The pose after turning ``angle`` radians counter-clockwise, yaw kept in (-pi, pi]."""
        return Pose(self.x, self.y, wrap_angle(self.yaw + angle))

    def distance_to(self, other: Pose) -> float:
        return math.hypot(self.x - other.x, self.y - other.y)


def wrap_angle(angle: float) -> float:
    """Wrap an angle into (-pi, pi]."""
    wrapped = math.atan2(math.sin(angle), math.cos(angle))
    return math.pi if wrapped == -math.pi else wrapped


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels for an image of ``width`` x ``height``."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        if int(self.width) <= 0 or int(self.height) <= 0:
            raise ValueError(
                f"camera width and height must be positive, got width={self.width}, "
                f"height={self.height}"
            )
        if not (self.fx > 0 and self.fy > 0):
            raise ValueError(f"camera fx and fy must be positive, got fx={self.fx}, fy={self.fy}")

    @classmethod
    def from_hfov(cls, width: int, height: int, hfov_deg: float) -> CameraIntrinsics:
        """Square pixels, principal point at the image centre, horizontal field of view given."""
        if int(width) <= 0 or int(height) <= 0:
            raise ValueError(
                f"camera width and height must be positive, got width={width}, height={height}"
            )
        if not 0 < hfov_deg < 180:
            raise ValueError(f"camera hfov_deg must be in (0, 180), got {hfov_deg}")
        f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        return cls(int(width), int(height), f, f, (width - 1) / 2.0, (height - 1) / 2.0)

    @property
    def hfov_deg(self) -> float:
        return math.degrees(2 * math.atan(self.width / (2 * self.fx)))

    def matrix(self) -> np.ndarray:
        """The 3x3 camera matrix K."""
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1]], dtype=np.float64)

    def scaled(self, width: int, height: int) -> CameraIntrinsics:
        """The same camera for an image resized to ``width`` x ``height``."""
        sx, sy = width / self.width, height / self.height
        return CameraIntrinsics(
            width, height, self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5,
            (self.cy + 0.5) * sy - 0.5,
        )


@dataclass
class Observation:
    """What the agent perceives at one step.

    Simulators may also fill the ground-truth fields; only stand-in components (the oracle VLM,
    the ground-truth detector) are allowed to read them.
    """

    rgb: np.ndarray
    """uint8 H x W x 3, RGB order."""
    depth: np.ndarray
    """float32 H x W, metres along the optical axis; 0 means no return."""
    pose: Pose
    """The agent's odometry pose in the map frame."""
    intrinsics: CameraIntrinsics
    camera_height: float = 0.88
    """Height of the optical centre above the floor, metres."""
    camera_pitch: float = 0.0
    """Camera pitch in radians, positive looks up."""
    timestamp: float = 0.0
    """Seconds since the episode started (sim) or since the epoch (robot)."""
    collided: bool = False
    """True when the last move was blocked."""
    semantic: np.ndarray | None = None
    """Ground truth, int32 H x W category index (see effinav.sim.categories); -1 for none."""
    instance: np.ndarray | None = None
    """Ground truth, int32 H x W object instance id; -1 for walls, floors and no hit."""
    true_pose: Pose | None = None
    """Ground truth, where the agent really is when ``pose`` (odometry) drifts; None: the
    backend does not know, or ``pose`` is the truth."""
    extras: dict = field(default_factory=dict)
    """Backend-specific information (for example the room type under the agent in the sim)."""

    def __post_init__(self) -> None:
        if self.rgb.ndim != 3 or self.rgb.shape[2] != 3:
            raise ValueError(f"observation rgb must be H x W x 3, got shape {self.rgb.shape}")
        if self.depth.shape != self.rgb.shape[:2]:
            raise ValueError(
                f"observation depth shape {self.depth.shape} does not match rgb "
                f"{self.rgb.shape[:2]}"
            )
