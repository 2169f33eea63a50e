"""Benchmark of one map update on a 640x480 depth frame, for ``effinav bench``.

The frame is ray-cast analytically (a 6 x 4 m room with a block in it), so the benchmark needs
no simulator and no data files, and exercises every branch: floor, obstacle band, ceiling.
"""

from __future__ import annotations

import time

import numpy as np

from effinav.mapping.config import MapConfig
from effinav.mapping.projection import camera_to_world
from effinav.mapping.topdown import TopDownMap
from effinav.types import CameraIntrinsics, Pose

_ROOM = ((-3.0, 3.0), (-2.0, 2.0), (0.0, 2.6))
"""x, y, z extent of the benchmark room, metres."""
_BLOCK = ((1.0, 1.6), (-0.4, 0.4), (0.0, 0.75))
"""A table-sized block in front of the camera."""


def box_room_depth(intrinsics: CameraIntrinsics, cam_to_world: np.ndarray) -> np.ndarray:
    """float32 depth of the benchmark room seen from ``cam_to_world`` (inside the room)."""
    v, u = np.mgrid[0 : intrinsics.height, 0 : intrinsics.width].astype(np.float64)
    rays_cam = np.stack(
        [(u - intrinsics.cx) / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy, np.ones_like(u)],
        axis=-1,
    )
    rays = rays_cam @ cam_to_world[:3, :3].T
    origin = cam_to_world[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_room = np.full(u.shape, np.inf)
        for axis, (lo, hi) in enumerate(_ROOM):
            for bound in (lo, hi):
                t = (bound - origin[axis]) / rays[..., axis]
                t_room = np.where((t > 0) & (t < t_room), t, t_room)
        t_near = np.zeros(u.shape)
        t_far = np.full(u.shape, np.inf)
        for axis, (lo, hi) in enumerate(_BLOCK):
            t1 = (lo - origin[axis]) / rays[..., axis]
            t2 = (hi - origin[axis]) / rays[..., axis]
            t_near = np.maximum(t_near, np.minimum(t1, t2))
            t_far = np.minimum(t_far, np.maximum(t1, t2))
        t_block = np.where(t_near <= t_far, t_near, np.inf)
    # The camera z component of every ray is 1, so the ray parameter is the depth.
    return np.minimum(t_room, t_block).astype(np.float32)


def bench_map_update(repeats: int = 50) -> dict[str, float]:
    """Median milliseconds of :meth:`TopDownMap.integrate_depth` on one 640x480 frame, over
    ``repeats`` updates from slightly different poses (after one warm-up call that loads or
    compiles the numba kernel)."""
    intrinsics = CameraIntrinsics.from_hfov(640, 480, 90.0)
    frames = []
    for i in range(8):
        pose = Pose(-1.5 + 0.1 * i, 0.2 * np.sin(i), 0.15 * i - 0.5)
        matrix = camera_to_world(pose, 0.88, -0.1)
        frames.append((box_room_depth(intrinsics, matrix), matrix))
    topdown = TopDownMap(MapConfig())
    topdown.integrate_depth(frames[0][0], intrinsics, frames[0][1])
    times = []
    for i in range(repeats):
        depth, matrix = frames[i % len(frames)]
        start = time.perf_counter()
        topdown.integrate_depth(depth, intrinsics, matrix)
        times.append(time.perf_counter() - start)
    return {"map_update_ms": 1000.0 * float(np.median(times))}
