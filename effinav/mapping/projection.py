"""Camera geometry: from an Observation's pose to a camera-to-world matrix, and from image
pixels to map cells.

Frames are those of :mod:`effinav.types`: the world (= map) frame is z-up with the floor at
``z = 0``; the camera frame is OpenCV's (x right, y down, z forward). A 4x4 ``camera_to_world``
matrix maps homogeneous camera-frame points to world points. Observations describe the camera
by a planar pose plus height and pitch; a real robot with a full 6-DoF camera pose passes its
own matrix to :meth:`TopDownMap.integrate_depth` instead.
"""

from __future__ import annotations

import math

import numpy as np

from effinav.grid import GridSpec
from effinav.types import CameraIntrinsics, Observation, Pose


def camera_to_world(pose: Pose, camera_height: float, camera_pitch: float) -> np.ndarray:
    """The 4x4 camera-to-world matrix of a camera at ``camera_height`` above the pose, looking
    along the pose's heading, tilted up by ``camera_pitch`` radians (no roll)."""
    cy, sy = math.cos(pose.yaw), math.sin(pose.yaw)
    cp, sp = math.cos(camera_pitch), math.sin(camera_pitch)
    right = (sy, -cy, 0.0)
    down = (sp * cy, sp * sy, -cp)
    forward = (cp * cy, cp * sy, sp)
    matrix = np.eye(4)
    matrix[:3, 0], matrix[:3, 1], matrix[:3, 2] = right, down, forward
    matrix[:3, 3] = (pose.x, pose.y, camera_height)
    return matrix


def observation_camera_to_world(observation: Observation) -> np.ndarray:
    """:func:`camera_to_world` of an observation's pose, camera height and pitch."""
    return camera_to_world(observation.pose, observation.camera_height, observation.camera_pitch)


def pixel_points_world(
    depth: np.ndarray, rows: np.ndarray, cols: np.ndarray, intrinsics: CameraIntrinsics,
    cam_to_world: np.ndarray,
) -> np.ndarray:
    """World points (N x 3) of pixels ``(rows, cols)`` at the given depths (metres along the
    optical axis, one per pixel)."""
    z = np.asarray(depth, dtype=np.float64)
    cam = np.stack(
        [(cols - intrinsics.cx) / intrinsics.fx * z, (rows - intrinsics.cy) / intrinsics.fy * z, z],
        axis=1,
    )
    return cam @ cam_to_world[:3, :3].T + cam_to_world[:3, 3]


def project_pixels_to_map(
    depth: np.ndarray, mask: np.ndarray, observation: Observation, spec: GridSpec, *,
    far_depth: float = 5.0, cam_to_world: np.ndarray | None = None,
) -> np.ndarray:
    """Map cells under the image pixels selected by ``mask``, as unique ``(row, col)`` rows of
    an N x 2 int64 array, restricted to ``spec``.

    A pixel with a valid depth up to ``far_depth`` lands where its 3-D point is. A pixel with no
    return (0, NaN, inf) or a depth beyond ``far_depth`` is placed on its ray where the depth
    equals ``far_depth``: candidate regions are exactly such pixels ("farther than 5 m"), and
    this puts them at the nearest place they could be. Heights are dropped (top-down view).
    ``cam_to_world`` overrides the observation's planar camera pose (6-DoF robots).
    """
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != depth.shape:
        raise ValueError(f"mask shape {mask.shape} does not match depth shape {depth.shape}")
    rows, cols = np.nonzero(mask)
    if rows.size == 0:
        return np.empty((0, 2), dtype=np.int64)
    d = depth[rows, cols].astype(np.float64)
    far = ~(np.isfinite(d) & (d > 0) & (d <= far_depth))
    d[far] = far_depth
    matrix = observation_camera_to_world(observation) if cam_to_world is None else cam_to_world
    points = pixel_points_world(d, rows, cols, observation.intrinsics, matrix)
    cell_rows, cell_cols = spec.to_cell(points[:, 0], points[:, 1])
    inside = spec.contains(cell_rows, cell_cols)
    cells = np.stack([cell_rows[inside], cell_cols[inside]], axis=1)
    return np.unique(cells, axis=0)
