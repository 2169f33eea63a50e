"""Where the agent's centre may be in a house, and how far it has to drive between two places.

The navigable grid is the simulator's ground truth for collisions, episode making and the
geodesic distances behind SPL. It is a configuration-space grid: a cell is ``free`` when the
agent's centre may stand there, i.e. the cell is on a room floor and every cell within the body
radius is clear of walls and objects.

Move rule (the A* planner must agree with it): from a free cell the agent may step to any of
its 8 neighbours that is free; an orthogonal step costs one cell size, a diagonal step
``sqrt(2)`` cell sizes, and a diagonal step is refused when *both* cells it passes between are
blocked (it would squeeze through a gap of zero width). One free cell beside the corner is
enough, because the grid is already eroded by the body radius. A consequence worth knowing:
two cells are connected under this rule exactly when they are 4-connected, so
:func:`largest_component` uses 4-connectivity and always agrees with the distances.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from effinav.grid import GridSpec
from effinav.polygon import distance_to_polygon
from effinav.sim.house import House, HouseObject, Room

_OVERLAP = 0.499
"""Obstacle margin in cells: just under half, so that touching a cell edge is not overlap."""


@dataclass
class NavGrid:
    """The navigable grid of one house (arrays indexed ``[row, col]``, see effinav.grid)."""

    free: np.ndarray
    """bool: the agent's centre may be in this cell."""
    floor: np.ndarray
    """bool: the cell centre lies inside some room's floor polygon."""
    obstacles: np.ndarray
    """bool: a wall or object footprint in the body's height band overlaps the cell (comes
    within just under half a cell of its centre: a footprint that only touches a cell's edge
    does not count, and a wall thinner than a cell still leaves an unbroken line)."""
    spec: GridSpec
    body_radius: float
    """The radius the free space was eroded by, metres."""

    def is_free(self, x, y):
        """Whether the agent's centre may be at world (x, y); False outside the grid."""
        row, col = self.spec.to_cell(x, y)
        inside = self.spec.contains(row, col)
        r = np.where(inside, row, 0)
        c = np.where(inside, col, 0)
        return inside & self.free[r, c]


def navigable_grid(
    house: House,
    resolution: float = 0.05,
    body_radius: float = 0.18,
    height_band: tuple[float, float] = (0.05, 1.0),
) -> NavGrid:
    """Rasterise a house into its navigable grid.

    ``height_band`` is the z range (metres) the robot's body occupies: a wall piece or object
    blocks only if its box overlaps it. Rugs lie below the band and pictures, shelves and the
    wall above a doorway hang above it, so none of them closes a passage. ``floor`` marks cell
    centres inside a room polygon; ``free`` is ``floor`` minus ``obstacles``, eroded by a disk
    of ``body_radius`` (cells outside the grid count as blocked).
    """
    spec = GridSpec.covering(*house.bounds(), resolution, margin=2 * resolution)
    floor = np.zeros(spec.shape, dtype=bool)
    for room in house.rooms:
        _mark_cells_near(floor, spec, room.polygon, 0.0)
    obstacles = np.zeros(spec.shape, dtype=bool)
    low, high = height_band
    for box in [w.box for w in house.walls] + [o.box for o in house.objects]:
        if box.z_min < high and box.z_max > low:
            _mark_cells_near(obstacles, spec, box.footprint(), _OVERLAP * resolution)
    passable = (floor & ~obstacles).astype(np.uint8)
    free = cv2.erode(
        passable, _disk(body_radius / resolution), borderType=cv2.BORDER_CONSTANT, borderValue=0
    )
    return NavGrid(free.astype(bool), floor, obstacles, spec, body_radius)


def largest_component(free: np.ndarray) -> np.ndarray:
    """The largest connected region of ``free`` (all False when nothing is free).

    4-connected on purpose: under the move rule of this module that is exactly the set of cells
    reachable from one another (see the module docstring).
    """
    labels, count = ndimage.label(free)
    if count == 0:
        return np.zeros_like(free, dtype=bool)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    return labels == int(np.argmax(sizes))


def geodesic_distance_map(free: np.ndarray, spec: GridSpec, goal_cells: np.ndarray) -> np.ndarray:
    """Shortest driving distance in metres from every cell to the nearest goal cell.

    Dijkstra over the 8-connected grid graph of the move rule, started from all goal cells at
    once. Blocked cells, goal cells that are not free, and cells that cannot reach any goal get
    ``np.inf``.
    """
    return goal_field(free, spec, goal_cells).distance


@dataclass
class GoalField:
    """Dijkstra's answer from a set of goal cells, kept whole: for every cell its distance to
    the nearest goal cell, which goal cell that is, and the next cell on the way there, so a
    start's shortest path can be read back without searching again."""

    distance: np.ndarray
    """float metres, ``np.inf`` where no goal can be reached (as :func:`geodesic_distance_map`)."""
    nearest: np.ndarray
    """int64 flat index of the nearest goal cell, ``-1`` where unreachable."""
    next_cell: np.ndarray
    """int64 flat index of the next cell towards that goal cell, ``-1`` at goal cells and
    where unreachable."""

    def path_from(self, row: int, col: int) -> np.ndarray:
        """The cells ``(row, col)`` of the shortest path from a cell to its nearest goal cell,
        both ends included, shape (N, 2); empty when the cell cannot reach a goal."""
        shape = self.distance.shape
        if not np.isfinite(self.distance[row, col]):
            return np.zeros((0, 2), dtype=np.int64)
        flat = self.next_cell.ravel()
        cells = [int(np.ravel_multi_index((row, col), shape))]
        while flat[cells[-1]] >= 0:
            cells.append(int(flat[cells[-1]]))
        return np.stack(np.unravel_index(np.array(cells), shape), axis=1)


def goal_field(free: np.ndarray, spec: GridSpec, goal_cells: np.ndarray) -> GoalField:
    """Distances, nearest goal cells and paths from every cell to the free ``goal_cells``
    (see :class:`GoalField`); the nearest goal cell tells which goal instance a start is
    closest to."""
    free = np.asarray(free, dtype=bool)
    if free.shape != spec.shape or goal_cells.shape != spec.shape:
        raise ValueError(
            f"free {free.shape} and goal_cells {goal_cells.shape} must match the grid {spec.shape}"
        )
    sources = np.flatnonzero(free & goal_cells)
    if sources.size == 0:
        unreachable = np.full(spec.shape, -1, dtype=np.int64)
        return GoalField(np.full(spec.shape, np.inf), unreachable, unreachable.copy())
    distances, next_cell, nearest = dijkstra(
        _grid_graph(free, spec.resolution), directed=False, indices=sources, min_only=True,
        return_predecessors=True,
    )
    distances[~free.ravel()] = np.inf
    reachable = np.isfinite(distances)
    nearest = np.where(reachable, nearest, -1)
    next_cell = np.where(reachable & (next_cell >= 0), next_cell, -1)  # scipy marks sources -9999
    return GoalField(distances.reshape(spec.shape), nearest.reshape(spec.shape).astype(np.int64),
                     next_cell.reshape(spec.shape).astype(np.int64))


def geodesic_distance(navgrid: NavGrid, start_xy, goal_mask: np.ndarray) -> float:
    """Driving distance in metres from world point ``start_xy`` to the nearest cell of
    ``goal_mask``; ``inf`` when the start is not free or no goal cell can be reached (the start
    is not snapped: a start off the free space is a bug worth seeing)."""
    row, col = navgrid.spec.to_cell(start_xy[0], start_xy[1])
    if not navgrid.spec.contains(row, col) or not navgrid.free[row, col]:
        return math.inf
    return float(geodesic_distance_map(navgrid.free, navgrid.spec, goal_mask)[row, col])


def goal_cells(
    navgrid: NavGrid, footprints: Sequence[np.ndarray], success_distance: float = 1.0
) -> np.ndarray:
    """Free cells whose centre lies within ``success_distance`` metres of any footprint polygon:
    the places where stopping counts as success (effinav.eval.metrics uses the same test)."""
    mask = np.zeros(navgrid.spec.shape, dtype=bool)
    for footprint in footprints:
        mask |= cells_within(navgrid.spec, footprint, success_distance)
    return mask & navgrid.free


def in_room_goal_cells(navgrid: NavGrid, house: House, obj: HouseObject,
                       success_distance: float = 1.0) -> tuple[np.ndarray, Room | None]:
    """The part of ``obj``'s success region (:func:`goal_cells`) inside the room it stands
    in, and that room. The whole region and None when it stands in no room, or when none of
    that part is free floor: then, as the episode maker has it, all of it counts."""
    cells = goal_cells(navgrid, [obj.box.footprint()], success_distance)
    room = house.room_holding(obj)
    inside = cells & cells_within(navgrid.spec, room.polygon) if room is not None else cells
    return (inside, room) if room is not None and inside.any() else (cells, None)


def room_cells(navgrid: NavGrid, house: House, obj: HouseObject) -> np.ndarray:
    """Cells of the room the object stands in (its room_id, else the room holding its centre;
    everywhere when it is in no room)."""
    room = house.room_holding(obj)
    if room is None:
        return np.ones(navgrid.spec.shape, dtype=bool)
    return cells_within(navgrid.spec, room.polygon)


def cells_within(spec: GridSpec, polygon, distance: float = 0.0) -> np.ndarray:
    """bool mask of the cells whose centre is within ``distance`` metres of the polygon
    (``0``: inside it).

    Exact, unlike cv2.fillPoly, which rounds vertices to whole cells and so shifts edges by up
    to half a cell, always towards +x / +y for edges on cell boundaries.
    """
    mask = np.zeros(spec.shape, dtype=bool)
    _mark_cells_near(mask, spec, polygon, distance)
    return mask


def _grid_graph(free: np.ndarray, resolution: float) -> csr_matrix:
    """Undirected graph of the move rule, one node per cell (row-major), each edge once."""
    rows, cols = free.shape
    index = np.arange(rows * cols).reshape(rows, cols)
    diagonal = resolution * math.sqrt(2.0)
    # (edge exists, node of the upper-left end, node of the other end, cost)
    edges = [
        (free[:, :-1] & free[:, 1:], index[:, :-1], index[:, 1:], resolution),
        (free[:-1, :] & free[1:, :], index[:-1, :], index[1:, :], resolution),
        (
            free[:-1, :-1] & free[1:, 1:] & (free[1:, :-1] | free[:-1, 1:]),
            index[:-1, :-1], index[1:, 1:], diagonal,
        ),
        (
            free[:-1, 1:] & free[1:, :-1] & (free[:-1, :-1] | free[1:, 1:]),
            index[:-1, 1:], index[1:, :-1], diagonal,
        ),
    ]
    src = np.concatenate([a[ok] for ok, a, _, _ in edges])
    dst = np.concatenate([b[ok] for ok, _, b, _ in edges])
    cost = np.concatenate([np.full(int(ok.sum()), c) for ok, _, _, c in edges])
    return csr_matrix((cost, (src, dst)), shape=(rows * cols, rows * cols))


def _mark_cells_near(mask: np.ndarray, spec: GridSpec, polygon, margin: float) -> None:
    """Set the cells of :func:`cells_within` in ``mask``; cost grows with the polygon's box."""
    poly = np.asarray(polygon, dtype=np.float64)
    (x0, y0), (x1, y1) = poly.min(axis=0) - margin, poly.max(axis=0) + margin
    r0, c0 = (max(int(i), 0) for i in spec.to_cell(x0, y0))
    r1, c1 = spec.to_cell(x1, y1)
    r1, c1 = min(int(r1), spec.rows - 1), min(int(c1), spec.cols - 1)
    if r0 > r1 or c0 > c1:
        return
    rows, cols = np.mgrid[r0 : r1 + 1, c0 : c1 + 1]
    x, y = spec.to_world(rows, cols)
    near = distance_to_polygon(np.stack([x, y], axis=-1), poly) <= margin
    mask[r0 : r1 + 1, c0 : c1 + 1] |= near


def _disk(radius_cells: float) -> np.ndarray:
    """Structuring element of the cells whose centre is within ``radius_cells`` of the middle."""
    k = int(math.floor(radius_cells))
    dr, dc = np.mgrid[-k : k + 1, -k : k + 1]
    return (np.hypot(dr, dc) <= radius_cells).astype(np.uint8)
