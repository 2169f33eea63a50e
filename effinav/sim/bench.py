"""Renderer speed against the bare ray cast it is built on.

The renderer's budget is relative: a full frame should cost little more than open3d's
``cast_rays`` on the same rays. Both are timed frame by frame, interleaved, on identical rays,
so that load from other processes hits both alike; medians make one stall not matter.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from effinav.sim.config import SimConfig
from effinav.sim.house import House
from effinav.sim.navgrid import navigable_grid
from effinav.sim.render import Renderer
from effinav.sim.scene import build_scene
from effinav.types import Pose


def sample_poses(house: House, n: int, seed: int = 0) -> list[Pose]:
    """``n`` random poses where the agent can stand (free cells of the navigable grid), with
    random headings: the views an episode actually renders."""
    grid = navigable_grid(house)
    rows, cols = np.nonzero(grid.free)
    if rows.size == 0:
        raise ValueError(f"house {house.house_id!r} has no navigable cell to render from")
    rng = np.random.default_rng(seed)
    pick = rng.integers(0, rows.size, n)
    xs, ys = grid.spec.to_world(rows[pick], cols[pick])
    yaws = rng.uniform(-np.pi, np.pi, n)
    return [Pose(float(x), float(y), float(t)) for x, y, t in zip(xs, ys, yaws, strict=True)]


def bench_render(house: House, width: int = 640, height: int = 480, n_frames: int = 50,
                 config: SimConfig | None = None) -> dict:
    """Frames per second of the full render and of the bare ``cast_rays`` on the same rays.

    Returns ``render_fps``, ``raycast_only_fps`` (from median frame times), their ``ratio``
    (render / raycast; 1.0 would mean the frame costs nothing beyond the ray cast), the median
    milliseconds of both, and the image size.
    """
    cfg = dataclasses.replace(config or SimConfig(), width=width, height=height)
    renderer = Renderer(build_scene(house), cfg)
    poses = sample_poses(house, n_frames)
    renderer.render(poses[0])  # compile the numba kernels and warm the caches
    render_s, cast_s = [], []
    for pose in poses:
        t0 = time.perf_counter()
        renderer.render(pose)
        t1 = time.perf_counter()
        rays = renderer.rays(pose)
        t2 = time.perf_counter()
        renderer.scene.cast_rays(rays)
        t3 = time.perf_counter()
        render_s.append(t1 - t0)
        cast_s.append(t3 - t2)
    render_ms = 1000 * float(np.median(render_s))
    cast_ms = 1000 * float(np.median(cast_s))
    return {
        "width": width,
        "height": height,
        "n_frames": n_frames,
        "render_fps": 1000 / render_ms,
        "raycast_only_fps": 1000 / cast_ms,
        "ratio": cast_ms / render_ms,
        "render_ms": render_ms,
        "raycast_ms": cast_ms,
    }
