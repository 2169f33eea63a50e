"""Planning on the agent's map: traversable space, one-call planning, replanning checks.

"No path" is an ordinary result (None), never an exception: the agent reacts to it (dilates a
destination, picks another frontier, gives up).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from effinav.grid import GridSpec
from effinav.mapping.topdown import TopDownMap
from effinav.planning.astar import astar, astar_to_mask, path_length_m
from effinav.planning.freespace import inflate, snap_to_free


@dataclass(frozen=True)
class PlannedPath:
    """A path of cells in the grid ``spec`` it was planned on (cells are 8-adjacent)."""

    cells: np.ndarray
    """int64 N x 2, ``(row, col)`` from start to goal."""
    spec: GridSpec

    @property
    def xy(self) -> np.ndarray:
        """World coordinates (N x 2) of the cell centres: what survives map growth."""
        x, y = self.spec.to_world(self.cells[:, 0], self.cells[:, 1])
        return np.stack([x, y], axis=1)

    @property
    def length_m(self) -> float:
        return path_length_m(self.cells, self.spec.resolution)

    def cells_in(self, spec: GridSpec) -> np.ndarray:
        """The same path indexed in another (e.g. grown) grid."""
        xy = self.xy
        rows, cols = spec.to_cell(xy[:, 0], xy[:, 1])
        return np.stack([rows, cols], axis=1)


def traversable(topdown: TopDownMap, body_radius: float) -> np.ndarray:
    """Cells a body of ``body_radius`` may be centred on: seen free, and off the obstacles
    dilated by the radius. Unknown space is not traversable: the agent plans only through
    space it has seen."""
    return topdown.free & ~inflate(topdown.obstacle, body_radius, topdown.config.resolution)


def plan(
    topdown: TopDownMap, start_xy: tuple[float, float], goal, *, body_radius: float = 0.18,
    snap_distance: float = 1.0, free: np.ndarray | None = None,
) -> PlannedPath | None:
    """Shortest path on the map from a world position to a world position ``(x, y)`` or to a
    bool goal mask in the map's current grid (the nearest reachable goal cell wins).

    The start, and a goal point, are snapped to the nearest traversable cell within
    ``snap_distance`` metres (the body may stand inside its own inflation margin after a
    collision; a goal point may sit on an obstacle). Pass ``free`` to reuse a traversable grid
    computed once per step. Returns None when there is no path.
    """
    spec = topdown.spec
    grid = traversable(topdown, body_radius) if free is None else free
    snap_cells = snap_distance / spec.resolution
    start = snap_to_free(grid, _cell(spec, start_xy), snap_cells)
    if start is None:
        return None
    goal_array = np.asarray(goal)
    if goal_array.dtype == bool and goal_array.ndim == 2:
        cells = astar_to_mask(grid, start, goal_array)
    else:
        target = snap_to_free(grid, _cell(spec, goal_array), snap_cells)
        cells = None if target is None else astar(grid, start, target)
    if cells is None:
        return None
    return PlannedPath(np.asarray(cells, dtype=np.int64).reshape(-1, 2), spec)


def path_blocked(cells, free: np.ndarray) -> bool:
    """True when any cell of the path is outside the grid or no longer free: the trigger to
    replan after new obstacles appear. Pass only the part still ahead of the agent."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    rows, cols = free.shape
    r, c = cells[:, 0], cells[:, 1]
    inside = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
    if not inside.all():
        return True
    return not bool(free[r, c].all())


def _cell(spec: GridSpec, xy) -> tuple[int, int]:
    row, col = spec.to_cell(float(xy[0]), float(xy[1]))
    return int(row), int(col)
