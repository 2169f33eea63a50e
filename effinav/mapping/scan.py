"""The per-frame inner loop of the map update, compiled with numba.

One pass over (subsampled) depth pixels does everything that needs every pixel: back-project,
classify by height, mark hit (and of those, near-floor and tall) and floor cells in a window
around the camera, and keep, per azimuth bin around the camera, the nearest obstacle hit, the
farthest floor point and the nearest point of any kind. The caller turns those per-bin
distances into visibility polygons.

The first call in a fresh environment compiles for about 0.7 s; ``cache=True`` stores the
machine code beside this file, so later processes load it in milliseconds.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def scan_depth(
    depth, stride, fx, fy, cx, cy, cam_to_world, max_range, band_lo, band_hi, foot_hi,
    tall_lo, win_x0, win_y0, resolution, hit, foot, tall, floor, azimuth0, r_hit, r_floor,
    r_near,
):
    """Fill ``hit`` / ``foot`` / ``tall`` / ``floor`` (uint8 window rasters, 1 = marked) and
    the per-bin ranges. ``foot`` marks the hits below ``foot_hi``, ``tall`` those at or above
    ``tall_lo`` (both within the band).

    Pixels with depth 0, NaN or inf, and points farther than ``max_range`` horizontally, are
    skipped: invalid depth never marks anything. Points below the floor by more than
    ``band_lo`` (holes, stairs down, bad depth) mark nothing either. Bins split the full circle
    starting at ``azimuth0``; ``r_hit`` / ``r_near`` must start at inf, ``r_floor`` at 0.
    """
    height, width = depth.shape
    win_rows, win_cols = hit.shape
    n_bins = r_hit.shape[0]
    two_pi = 2.0 * math.pi
    tx, ty, tz = cam_to_world[0, 3], cam_to_world[1, 3], cam_to_world[2, 3]
    start = stride // 2
    for v in range(start, height, stride):
        yn = (v - cy) / fy
        for u in range(start, width, stride):
            d = depth[v, u]
            if not (d > 0.0 and d < np.inf):
                continue
            xc = (u - cx) / fx * d
            yc = yn * d
            px = cam_to_world[0, 0] * xc + cam_to_world[0, 1] * yc + cam_to_world[0, 2] * d + tx
            py = cam_to_world[1, 0] * xc + cam_to_world[1, 1] * yc + cam_to_world[1, 2] * d + ty
            pz = cam_to_world[2, 0] * xc + cam_to_world[2, 1] * yc + cam_to_world[2, 2] * d + tz
            dx = px - tx
            dy = py - ty
            r = math.sqrt(dx * dx + dy * dy)
            if r > max_range or pz < -band_lo:
                continue
            a = (math.atan2(dy, dx) - azimuth0) % two_pi
            b = min(int(a / two_pi * n_bins), n_bins - 1)
            if r < r_near[b]:
                r_near[b] = r
            col = int(math.floor((px - win_x0) / resolution))
            row = int(math.floor((py - win_y0) / resolution))
            inside = 0 <= row < win_rows and 0 <= col < win_cols
            if pz >= band_lo:
                if pz <= band_hi:
                    if inside:
                        hit[row, col] = 1
                        if pz < foot_hi:
                            foot[row, col] = 1
                        if pz >= tall_lo:
                            tall[row, col] = 1
                    if r < r_hit[b]:
                        r_hit[b] = r
            else:
                if inside:
                    floor[row, col] = 1
                if r > r_floor[b]:
                    r_floor[b] = r
