"""Frontiers: where explored free space meets unknown space, grouped into clusters.

A frontier cell is free, explored, and has a 4-neighbour that is not explored (cells beyond
the grid's edge count as unexplored). Given the obstacle layer, cells touching an obstacle
(8-neighbourhood) are dropped: a free cell squeezed between a wall face and unknown space is
nearly always the unseen inside of a thick wall or a door jamb, not a way out, and a real
frontier (a doorway, the end of a corridor) only loses its two end cells. Clusters are
8-connected groups of frontier cells; clusters smaller than ``min_size`` are dropped as
noise. The nearest frontier is nearest by
PATH length over the planner's grid, not by straight line: the closest frontier through a wall
is usually the farthest one to drive to.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np

from effinav.planning.astar import astar_to_mask, path_length_m
from effinav.planning.freespace import snap_to_free

_CROSS = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=np.uint8)
_SQUARE = np.ones((3, 3), dtype=np.uint8)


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


def frontier_cells(
    explored: np.ndarray, free: np.ndarray, obstacle: np.ndarray | None = None
) -> np.ndarray:
    """bool [row, col] of frontier cells (see the module docstring)."""
    unexplored = (~np.asarray(explored, dtype=bool)).view(np.uint8)
    near_unknown = cv2.dilate(
        unexplored, _CROSS, borderType=cv2.BORDER_CONSTANT, borderValue=1
    ).astype(bool)
    cells = np.asarray(free, dtype=bool) & np.asarray(explored, dtype=bool) & near_unknown
    if obstacle is not None:
        touching = cv2.dilate(np.asarray(obstacle, dtype=bool).view(np.uint8), _SQUARE) > 0
        cells &= ~touching
    return cells


def find_frontiers(
    explored: np.ndarray, free: np.ndarray, obstacle: np.ndarray | None = None,
    min_size: int = 5,
) -> list[Frontier]:
    """Frontier clusters of at least ``min_size`` cells, largest first."""
    mask = frontier_cells(explored, free, obstacle)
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
    as the planner does. One A* run to all frontier cells at once: it stops at the first one
    reached, which is the nearest."""
    start = snap_to_free(free, start_cell)
    if start is None or not frontiers:
        return None
    owner = np.full(np.shape(free), -1, dtype=np.int64)
    for index, frontier in enumerate(frontiers):
        owner[frontier.cells[:, 0], frontier.cells[:, 1]] = index
    path = astar_to_mask(free, start, owner >= 0)
    if path is None:
        return None
    cell = path[-1]
    return FrontierTarget(frontiers[owner[cell]], cell, path_length_m(path, 1.0))
