"""From a segmented goal in the image to a goal region on the map.

The mask's pixels are lifted to 3-D with their depth and dropped onto the floor plane. Masks
bleed over object edges, where depth jumps to the wall behind, so only pixels whose depth lies
within ``depth_tolerance`` of the mask's median depth are kept: the object is one surface
cluster, the background is not.
"""

from __future__ import annotations

import numpy as np

from effinav.mapping.projection import observation_camera_to_world, pixel_points_world
from effinav.types import Observation


def goal_points(
    mask: np.ndarray, observation: Observation, depth_tolerance: float = 0.5,
    max_points: int = 400,
) -> np.ndarray:
    """World (x, y) points (N x 2) of the goal's visible surface; empty when the mask has no
    valid depth. At most ``max_points``, evenly subsampled, to keep later distance tests cheap."""
    mask = np.asarray(mask, dtype=bool)
    depth = observation.depth
    if mask.shape != depth.shape:
        raise ValueError(f"goal mask shape {mask.shape} does not match depth {depth.shape}")
    rows, cols = np.nonzero(mask & np.isfinite(depth) & (depth > 0))
    if rows.size == 0:
        return np.empty((0, 2))
    d = depth[rows, cols].astype(np.float64)
    keep = np.abs(d - np.median(d)) <= depth_tolerance
    rows, cols, d = rows[keep], cols[keep], d[keep]
    if rows.size > max_points:
        pick = np.linspace(0, rows.size - 1, max_points).astype(np.int64)
        rows, cols, d = rows[pick], cols[pick], d[pick]
    points = pixel_points_world(d, rows, cols, observation.intrinsics,
                                observation_camera_to_world(observation))
    return points[:, :2]


def distance_to_points(xy, points: np.ndarray) -> float:
    """Straight-line distance from ``xy`` to the nearest of ``points`` (inf when empty)."""
    if len(points) == 0:
        return float("inf")
    return float(np.min(np.linalg.norm(points - np.asarray(xy, dtype=np.float64), axis=1)))
