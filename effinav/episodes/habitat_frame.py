"""Conversion between Habitat's frame and effinav's, in one place.

Habitat: y up, the agent looks along -z when its rotation is the identity, quaternions stored
as ``[x, y, z, w]``. effinav: z up, yaw counter-clockwise from +x (effinav.types).

Mapping Habitat axes to ours as ``x = hx, y = -hz, z = hy`` is a proper rotation (it keeps
handedness: ``x cross y = ex cross -ez = ey = z``), so a Habitat point ``(hx, hy, hz)`` lies at
our ``(hx, -hz, hy)``. Habitat's forward ``-hz`` is our ``+y``, i.e. yaw ``pi/2``; a rotation
of ``theta`` about Habitat's +y is a rotation of ``theta`` about our +z, counter-clockwise seen
from above, so the yaw is ``theta + pi/2``.
"""

from __future__ import annotations

import math

from effinav.episodes.model import ViewPoint
from effinav.types import Pose, wrap_angle


def position_from_habitat(position) -> tuple[float, float, float]:
    """Habitat ``[hx, hy, hz]`` -> world ``(x, y, z)`` = ``(hx, -hz, hy)``."""
    hx, hy, hz = (float(v) for v in position)
    return (hx, -hz, hy)


def position_to_habitat(position) -> list[float]:
    """World ``(x, y, z)`` -> Habitat ``[x, z, -y]``."""
    x, y, z = (float(v) for v in position)
    return [x, z, -y]


def yaw_from_habitat(rotation) -> float:
    """Habitat quaternion ``[x, y, z, w]`` -> our yaw, from where it turns the forward axis.

    The forward axis ``-hz`` turns to minus the third column of the rotation matrix; its
    ``(hx, -hz)`` components are our heading. Works for any rotation (a tilt only shortens the
    projected heading) and for unnormalised quaternions.
    """
    x, y, z, w = (float(v) for v in rotation)
    norm2 = x * x + y * y + z * z + w * w
    if not math.isfinite(norm2) or norm2 == 0:
        raise ValueError(f"habitat rotation {list(rotation)} is not a valid quaternion")
    s = 2.0 / norm2
    return wrap_angle(math.atan2(1.0 - s * (x * x + y * y), -s * (x * z + y * w)))


def yaw_to_habitat(yaw: float) -> list[float]:
    """Our yaw -> Habitat quaternion ``[x, y, z, w]``: ``yaw - pi/2`` about Habitat's +y."""
    theta = yaw - math.pi / 2
    return [0.0, math.sin(theta / 2), 0.0, math.cos(theta / 2)]


def view_points_from_habitat(raw_goal: dict) -> tuple[ViewPoint, ...]:
    """A Habitat goal's ``view_points`` (agent states, y-up) as ViewPoints in our frame."""
    view_points = []
    for vp in raw_goal.get("view_points") or []:
        state = vp["agent_state"]
        x, y, height = position_from_habitat(state["position"])
        pose = Pose(x, y, yaw_from_habitat(state["rotation"]))
        view_points.append(ViewPoint(pose, floor_height=height, iou=vp.get("iou")))
    return tuple(view_points)
