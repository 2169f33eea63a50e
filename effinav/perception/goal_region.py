"""From a segmented goal in the image to a goal region on the map.

The mask's pixels are lifted to 3-D with their depth and dropped onto the floor plane. Masks
bleed over object edges, where depth jumps to the wall behind, so only pixels whose depth lies
within ``depth_tolerance`` of the mask's median depth are kept: the object is one surface
cluster, the background is not. Each kept pixel's depth is then the median of the object's
pixels round it: a depth camera's per-pixel noise would otherwise put the nearest of the
hundreds of points a region holds several standard deviations nearer than the object, and
the agent stops measuring to that nearest point.
"""

from __future__ import annotations

import numpy as np

from effinav.mapping.projection import observation_camera_to_world, pixel_points_world
from effinav.types import Observation

SMOOTHING_RADIUS = 2
"""Half-width, in pixels, of the window whose median replaces each goal pixel's depth (5 x 5).
Measured under Kinect-like noise (1 %): docs/quality-log.md, "Why goal points are lifted from
smoothed depth"."""


def goal_points(
    mask: np.ndarray, observation: Observation, depth_tolerance: float = 0.5,
    max_points: int = 400, smoothing_radius: int = SMOOTHING_RADIUS,
) -> np.ndarray:
    """World (x, y) points (N x 2) of the goal's visible surface; empty when the mask has no
    valid depth. At most ``max_points``, evenly subsampled, to keep later distance tests cheap.
    ``smoothing_radius`` 0 lifts each pixel with its own depth."""
    mask = np.asarray(mask, dtype=bool)
    depth = observation.depth
    if mask.shape != depth.shape:
        raise ValueError(f"goal mask shape {mask.shape} does not match depth {depth.shape}")
    rows, cols = np.nonzero(mask & np.isfinite(depth) & (depth > 0))
    d = depth[rows, cols].astype(np.float64)
    if d.size:
        keep = np.abs(d - np.median(d)) <= depth_tolerance
        rows, cols, d = rows[keep], cols[keep], d[keep]
    if rows.size == 0:  # no valid depth, or two equal surfaces with the median between them
        return np.empty((0, 2))
    top, left = rows.min(), cols.min()
    surface = np.full((rows.max() - top + 1, cols.max() - left + 1), np.nan)
    surface[rows - top, cols - left] = d
    if rows.size > max_points:
        pick = np.linspace(0, rows.size - 1, max_points).astype(np.int64)
        rows, cols = rows[pick], cols[pick]
    d = local_median(surface, rows - top, cols - left, smoothing_radius)
    points = pixel_points_world(d, rows, cols, observation.intrinsics,
                                observation_camera_to_world(observation))
    return points[:, :2]


def local_median(surface: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                 radius: int) -> np.ndarray:
    """The median of ``surface`` (NaN off the object and where depth was lost) over the
    (2r+1)^2 window round each pixel (rows, cols). Of 25 pixels it shrinks independent noise
    to about a quarter; on a plane seen head-on it is the pixel's own depth, and the object's
    edge pixels take the median of the object side only."""
    padded = np.pad(surface, radius, constant_values=np.nan)
    side = 2 * radius + 1
    windows = np.lib.stride_tricks.sliding_window_view(padded, (side, side))[rows, cols]
    return np.nanmedian(windows.reshape(len(rows), -1), axis=1)


def distance_to_points(xy, points: np.ndarray) -> float:
    """Straight-line distance from ``xy`` to the nearest of ``points`` (inf when empty)."""
    if len(points) == 0:
        return float("inf")
    return float(np.min(np.linalg.norm(points - np.asarray(xy, dtype=np.float64), axis=1)))
