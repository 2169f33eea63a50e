"""Frontiers: where explored free space meets unknown space, grouped into clusters.

A frontier cell is free, explored, and has a 4-neighbour that is not explored (cells beyond
the grid's edge count as unexplored). Clusters are 8-connected groups of frontier cells;
clusters smaller than ``min_size`` are dropped as noise. The nearest frontier is nearest by
PATH length over the planner's grid, not by straight line: the closest frontier through a wall
is usually the farthest one to drive to.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np

from effinav.planning.astar import distance_map
from effinav.planning.freespace import snap_to_free

_CROSS = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=np.uint8)


@dataclass(frozen=True)
class Frontier:
    """One frontier cluster, in the grid it was found on."""

    cells: np.ndarray
    """int64 N x 2 ``(row, col)`` of the cluster's cells."""
    centroid: tuple[float, float]
    """Mean ``(row, col)``; may fall off the cluster when it is curved."""
    representative: tuple[int, int]
    """The cluster cell nearest the centroid: a cell to draw, name or aim at."""

    @property
    def size(self) -> int:
        return len(self.cells)


class FrontierTarget(NamedTuple):
    """The frontier to drive to, the reachable cell of it that is nearest, and the path
    length to that cell in cells (multiply by the resolution for metres)."""

    frontier: Frontier
    cell: tuple[int, int]
    distance: float


def frontier_cells(explored: np.ndarray, free: np.ndarray) -> np.ndarray:
    """bool [row, col] of frontier cells."""
    unexplored = (~np.asarray(explored, dtype=bool)).view(np.uint8)
    near_unknown = cv2.dilate(
        unexplored, _CROSS, borderType=cv2.BORDER_CONSTANT, borderValue=1
    ).astype(bool)
    return np.asarray(free, dtype=bool) & np.asarray(explored, dtype=bool) & near_unknown


def find_frontiers(explored: np.ndarray, free: np.ndarray, min_size: int = 5) -> list[Frontier]:
    """Frontier clusters of at least ``min_size`` cells, largest first."""
    mask = frontier_cells(explored, free)
    count, labels = cv2.connectedComponents(mask.view(np.uint8), connectivity=8)
    rows, cols = np.nonzero(labels)
    ids = labels[rows, cols]
    order = np.argsort(ids, kind="stable")
    rows, cols, ids = rows[order], cols[order], ids[order]
    bounds = np.searchsorted(ids, np.arange(1, count + 1))
    frontiers = []
    for k in range(count - 1):
        r, c = rows[bounds[k] : bounds[k + 1]], cols[bounds[k] : bounds[k + 1]]
        if len(r) < min_size:
            continue
        centroid = (float(r.mean()), float(c.mean()))
        nearest = int(np.argmin((r - centroid[0]) ** 2 + (c - centroid[1]) ** 2))
        frontiers.append(
            Frontier(np.stack([r, c], axis=1).astype(np.int64), centroid,
                     (int(r[nearest]), int(c[nearest])))
        )
    frontiers.sort(key=lambda f: -f.size)
    return frontiers


def nearest_frontier(
    frontiers: list[Frontier], free: np.ndarray, start_cell: tuple[int, int]
) -> FrontierTarget | None:
    """The frontier with the shortest path from ``start_cell`` over ``free`` (the planner's
    traversable grid, same graph as :func:`effinav.planning.astar.astar`), or None when none is
    reachable. A start inside an obstacle's margin is first snapped to the nearest free cell,
    as the planner does."""
    start = snap_to_free(free, start_cell)
    if start is None or not frontiers:
        return None
    dist = distance_map(free, start)
    best: FrontierTarget | None = None
    for frontier in frontiers:
        d = dist[frontier.cells[:, 0], frontier.cells[:, 1]]
        i = int(np.argmin(d))
        if np.isfinite(d[i]) and (best is None or d[i] < best.distance):
            cell = (int(frontier.cells[i, 0]), int(frontier.cells[i, 1]))
            best = FrontierTarget(frontier, cell, float(d[i]))
    return best
