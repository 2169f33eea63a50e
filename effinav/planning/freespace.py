"""Free-space preparation for the planner: obstacle inflation and snapping cells into free
space."""

from __future__ import annotations

import math

import cv2
import numpy as np


def inflate(obstacles: np.ndarray, radius_m: float, resolution: float) -> np.ndarray:
    """Obstacles dilated by a disk: a cell is blocked when its centre lies within
    ``radius_m`` of the centre of an obstacle cell. Planning a point through the result keeps a
    body of that radius off the obstacles (to within half a cell)."""
    obstacles = np.asarray(obstacles, dtype=bool)
    radius = radius_m / resolution
    if radius < 1.0:
        return obstacles.copy()
    k = int(math.floor(radius))
    dy, dx = np.mgrid[-k : k + 1, -k : k + 1]
    kernel = (dx * dx + dy * dy <= radius * radius).astype(np.uint8)
    return cv2.dilate(obstacles.view(np.uint8), kernel) > 0


def snap_to_free(
    free: np.ndarray, cell: tuple[int, int], max_distance: float | None = None
) -> tuple[int, int] | None:
    """The free cell nearest (Euclidean, in cells) to ``cell``; ``cell`` itself when free.

    ``cell`` may lie outside the grid. Returns None when no free cell lies within
    ``max_distance`` cells (default: anywhere in the grid). Ties go to the first cell in
    row-major order, so the answer is deterministic.
    """
    free = np.asarray(free, dtype=bool)
    rows, cols = free.shape
    r, c = int(cell[0]), int(cell[1])
    if 0 <= r < rows and 0 <= c < cols and free[r, c]:
        return (r, c)
    far = math.hypot(max(abs(r), abs(r - rows)), max(abs(c), abs(c - cols)))
    limit = far if max_distance is None else min(float(max_distance), far)
    half = 4
    while True:
        half = min(half, int(math.ceil(limit)))
        r0, r1 = max(r - half, 0), min(r + half + 1, rows)
        c0, c1 = max(c - half, 0), min(c + half + 1, cols)
        if r0 < r1 and c0 < c1:
            fr, fc = np.nonzero(free[r0:r1, c0:c1])
            if fr.size:
                d2 = (fr + r0 - r) ** 2 + (fc + c0 - c) ** 2
                best = int(np.argmin(d2))
                # Anything outside the window is farther than `half`: the window's best is the
                # global best once it is no farther than that.
                if d2[best] <= half * half:
                    return None if d2[best] > limit * limit else (int(fr[best] + r0),
                                                                  int(fc[best] + c0))
        if half >= limit:
            return None
        half *= 2


def unseen_pockets(free: np.ndarray, seen_free: np.ndarray, radius_m: float,
                   resolution: float) -> np.ndarray:
    """bool [row, col]: cells of ``free`` (the planner's grid) whose 4-connected stretch of it
    holds no cell where a body of ``radius_m`` would stand wholly on ``seen_free`` floor:
    unseen space shut in by obstacles, such as the inside of a kitchen counter whose top the
    camera never saw (a cell or two at its edge may be seen free, never a body's width). No
    path reaches such a cell from where the robot has stood, and views seldom open one: only
    the obstacles round it are in view. A room shut off by a collision mark or a phantom
    obstacle is not a pocket: its floor was seen. (The planner steps diagonally only where
    both cells beside the step are free, so a path never leaves a 4-connected stretch.)"""
    free = np.asarray(free, dtype=bool)
    standing = free & ~inflate(~np.asarray(seen_free, dtype=bool), radius_m, resolution)
    _count, labels = cv2.connectedComponents(free.view(np.uint8), connectivity=4)
    open_labels = np.unique(labels[standing])
    return free & ~np.isin(labels, open_labels)
