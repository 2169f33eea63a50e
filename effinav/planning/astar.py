"""A* and Dijkstra on a boolean grid, compiled with numba.

The graph
    Nodes are the ``True`` cells of ``free`` (``[row, col]``, see :mod:`effinav.grid`). Each
    node links to its 8 neighbours: orthogonal steps cost 1, diagonal steps cost sqrt(2)
    (octile costs, in cells: multiply by the resolution for metres).

Corner rule
    A diagonal step is allowed only when BOTH orthogonal cells it passes between are free. The
    body never brushes an obstacle's corner, and two obstacles touching at a corner form a wall
    even on a grid that was not inflated (the agent's raw occupancy, a frontier mask). Other
    shortest-path code over the same grids must use this rule to give the same lengths. NOTE:
    effinav.sim.navgrid currently refuses a diagonal only when both cells are blocked (it
    argues its grid is already eroded by the body radius); on its grids that makes some of its
    distances up to ~0.6 cell shorter per corner than this planner's.

Search
    An indexed binary heap with decrease-key; the octile distance heuristic is consistent, so
    every node is expanded at most once and the result is optimal (same length as Dijkstra).
    Ties on f go to the larger g, which cuts expansions on open floors. A corner-to-corner query
    through a 400 x 400 house (``effinav.planning.bench``) takes about 6 ms on a 2-core CI
    machine; a full Dijkstra over the same grid about 20 ms. The first call in a fresh
    environment compiles for about 1 s; ``cache=True`` keeps the machine code beside this file,
    so later processes load it in milliseconds.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numba import njit

_SQRT2 = math.sqrt(2.0)
_D_ROW = np.array([-1, 1, 0, 0, -1, -1, 1, 1], dtype=np.int64)
_D_COL = np.array([0, 0, -1, 1, -1, 1, -1, 1], dtype=np.int64)


def astar(free: np.ndarray, start: tuple[int, int], goal: tuple[int, int]):
    """Shortest 8-connected path from ``start`` to ``goal`` as a list of ``(row, col)``,
    both ends included, or None when the goal cannot be reached (or either end is not free:
    snap them first, see :func:`effinav.planning.freespace.snap_to_free`)."""
    free = _as_grid(free)
    goal = (int(goal[0]), int(goal[1]))
    if not _is_free(free, goal):
        return None
    goal_mask = np.zeros(free.shape, dtype=bool)
    goal_mask[goal] = True
    return _run(free, start, goal_mask)


def astar_to_mask(free: np.ndarray, start: tuple[int, int], goal_mask: np.ndarray):
    """Shortest path from ``start`` to the nearest (by path length) free cell of
    ``goal_mask``, as :func:`astar`; None when no goal cell is reachable."""
    free = _as_grid(free)
    return _run(free, start, _free_goals(goal_mask, free))


def distance_map(free: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """Path length in cells from ``start`` to every cell (float64, inf where unreachable or
    blocked); ``start`` must be free. Same graph and corner rule as :func:`astar`."""
    free = _as_grid(free)
    return distance_map_until(free, start, np.zeros(free.shape, dtype=bool))[0]


def distance_map_until(free: np.ndarray, start: tuple[int, int],
                       goal_mask: np.ndarray) -> tuple[np.ndarray, float]:
    """Dijkstra from ``start`` that stops at the nearest free cell of ``goal_mask``: returns
    the path length in cells to every cell no further than that one (inf beyond) and that
    nearest length. When no goal cell is reachable it runs to exhaustion and returns the
    whole :func:`distance_map` with inf. For questions about cells closer than a goal (the
    agent's stop rule asks one every approach step), it searches only as far as needed.

    Why the cut is exact: the goal is taken off the heap when every queued cell is at least
    as far, and a queued cell's tentative length is never below its true one, so every length
    up to the goal's is final."""
    free = _as_grid(free)
    goals = _free_goals(goal_mask, free).view(np.uint8)
    start = (int(start[0]), int(start[1]))
    if not _is_free(free, start):
        return np.full(free.shape, np.inf), math.inf
    dist, _, found = _search(free.view(np.uint8), start[0], start[1], goals, 0, -1, 0, -1)
    if found < 0:
        return dist, math.inf
    nearest = float(dist.flat[found])
    return np.where(dist <= nearest, dist, np.inf), nearest


def path_length_m(cells, resolution: float) -> float:
    """Length of a cell path in metres (1 per orthogonal step, sqrt 2 per diagonal one)."""
    cells = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
    if len(cells) < 2:
        return 0.0
    steps = np.abs(np.diff(cells, axis=0))
    diagonal = np.minimum(steps[:, 0], steps[:, 1])
    straight = np.maximum(steps[:, 0], steps[:, 1]) - diagonal
    return float((straight.sum() + math.sqrt(2.0) * diagonal.sum()) * resolution)


def _run(free, start, goals):
    """Search from ``start`` to the goal cells that share its connected component. Under the
    corner rule two cells are connected exactly when they are 4-connected, so a 0.2 ms
    labelling answers "no path" without a search over everything reachable (the agent asks
    that often: every unreachable destination, every dilation step of one)."""
    start = (int(start[0]), int(start[1]))
    if not _is_free(free, start):
        return None
    _, labels = cv2.connectedComponents(free.view(np.uint8), connectivity=4, ltype=cv2.CV_32S)
    goals = goals & (labels == labels[start])
    rows, cols = np.nonzero(goals)
    if rows.size == 0:
        return None
    box = (int(rows.min()), int(rows.max()), int(cols.min()), int(cols.max()))
    _, parent, found = _search(free.view(np.uint8), start[0], start[1], goals.view(np.uint8),
                               *box)
    if found < 0:
        return None
    width = free.shape[1]
    path = []
    node = found
    while node >= 0:
        path.append((int(node // width), int(node % width)))
        node = parent[node]
    path.reverse()
    return path


def _as_grid(free: np.ndarray) -> np.ndarray:
    free = np.ascontiguousarray(free, dtype=bool)
    if free.ndim != 2:
        raise ValueError(f"free grid must be 2-D, got shape {free.shape}")
    return free


def _free_goals(goal_mask: np.ndarray, free: np.ndarray) -> np.ndarray:
    """The free cells of ``goal_mask``, which must match the grid's shape."""
    goal_mask = np.asarray(goal_mask, dtype=bool)
    if goal_mask.shape != free.shape:
        raise ValueError(f"goal mask shape {goal_mask.shape} does not match grid {free.shape}")
    return goal_mask & free


def _is_free(free: np.ndarray, cell: tuple[int, int]) -> bool:
    rows, cols = free.shape
    return 0 <= cell[0] < rows and 0 <= cell[1] < cols and bool(free[cell])


@njit(cache=True)
def _search(free, start_row, start_col, goal, box_r0, box_r1, box_c0, box_c1):
    """A* from the start to any cell with ``goal`` set, the heuristic being the octile
    distance to the goal cells' bounding box [box_r0..box_r1] x [box_c0..box_c1]. An empty box
    (r0 > r1) means h = 0, i.e. Dijkstra: it still stops at the first goal cell taken off the
    heap, and with no goal cells runs to exhaustion.
    Returns (distance per cell, parent per flat cell, goal node reached or -1).

    The open set is an indexed binary heap with decrease-key (``slot`` holds each cell's heap
    position, -1 never queued, -2 closed): no duplicate entries, about 2.5x faster than lazy
    deletion here. Heap order: smaller f, then larger g.
    """
    rows, cols = free.shape
    n = rows * cols
    dist = np.full(n, np.inf)
    f_key = np.empty(n)
    parent = np.full(n, -1, dtype=np.int64)
    slot = np.full(n, -1, dtype=np.int64)
    heap = np.empty(n, dtype=np.int64)
    has_goal = box_r0 <= box_r1
    source = start_row * cols + start_col
    dist[source] = 0.0
    f_key[source] = 0.0
    heap[0] = source
    slot[source] = 0
    size = 1
    while size > 0:
        node = heap[0]
        slot[node] = -2
        size -= 1
        if size > 0:  # move the last entry to the root and sift it down
            last = heap[size]
            last_f, last_g = f_key[last], dist[last]
            i = 0
            while True:
                child = 2 * i + 1
                if child >= size:
                    break
                other = child + 1
                if other < size:
                    a, b = heap[other], heap[child]
                    if f_key[a] < f_key[b] or (f_key[a] == f_key[b] and dist[a] > dist[b]):
                        child = other
                cell = heap[child]
                if f_key[cell] > last_f or (f_key[cell] == last_f and dist[cell] <= last_g):
                    break
                heap[i] = cell
                slot[cell] = i
                i = child
            heap[i] = last
            slot[last] = i
        r = node // cols
        c = node - r * cols
        if goal[r, c]:
            return dist.reshape(rows, cols), parent, node
        g = dist[node]
        for k in range(8):
            nr = r + _D_ROW[k]
            nc = c + _D_COL[k]
            if nr < 0 or nr >= rows or nc < 0 or nc >= cols or not free[nr, nc]:
                continue
            neighbour = nr * cols + nc
            if slot[neighbour] == -2:
                continue
            if k >= 4:
                if not (free[nr, c] and free[r, nc]):
                    continue
                ng = g + _SQRT2
            else:
                ng = g + 1.0
            if ng >= dist[neighbour]:
                continue
            dist[neighbour] = ng
            parent[neighbour] = node
            f = ng
            if has_goal:
                dr = max(box_r0 - nr, 0, nr - box_r1)
                dc = max(box_c0 - nc, 0, nc - box_c1)
                f += max(dr, dc) + (_SQRT2 - 1.0) * min(dr, dc)
            f_key[neighbour] = f
            i = slot[neighbour]
            if i < 0:  # not queued yet: append
                i = size
                size += 1
            while i > 0:  # sift up (f only decreases on an update)
                p = (i - 1) >> 1
                cell = heap[p]
                if f_key[cell] < f or (f_key[cell] == f and dist[cell] >= ng):
                    break
                heap[i] = cell
                slot[cell] = i
                i = p
            heap[i] = neighbour
            slot[neighbour] = i
    return dist.reshape(rows, cols), parent, -1
