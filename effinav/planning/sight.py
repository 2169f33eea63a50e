"""Straight lines of sight over a map's walls, compiled with numba.

The goal approach of ``agent.stop_in_sight`` stops only where the robot could see the goal: a
cell counts by its distance to the nearest goal cell whose straight line to it crosses no wall
cell (:attr:`effinav.mapping.TopDownMap.walls`). Goal cells themselves never block, so a goal
whose points lie on a wall's face (a painting, a TV, a toilet standing against the wall) is
seen from its own room, and a fridge's far corner may be looked at across its near one; the
wall cell just behind them does block, so a toilet 0.4 m away through the bathroom wall is not
in sight from the bedroom.

A line is tested at half-cell steps between cell centres: a wall one cell thick is never
stepped over, nor slipped through where two of its cells touch at a corner. Per cell, goal
cells are tried in the order given and only those nearer than the best seen so far, so the
cost is about one distance per goal cell and a few line tests.
The first call in a fresh environment compiles for about a second; ``cache=True`` keeps the
machine code beside this file.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def visible_distance(walls: np.ndarray, goal: np.ndarray, most: float) -> np.ndarray:
    """float [row, col]: the distance, in cells, from each cell to the nearest cell of
    ``goal`` (bool, same shape) in a straight line that crosses no wall cell of ``walls``
    other than goal cells; inf where no such goal cell lies within ``most`` cells."""
    walls = np.ascontiguousarray(walls, dtype=np.bool_)
    goal = np.ascontiguousarray(goal, dtype=np.bool_)
    if walls.shape != goal.shape:
        raise ValueError(f"walls {walls.shape} and goal {goal.shape} differ in shape")
    out = np.full(goal.shape, np.inf)
    rows, cols = np.nonzero(goal)
    if rows.size:
        _fill(walls & ~goal, rows.astype(np.int64), cols.astype(np.int64), float(most), out)
    return out


@njit(cache=True)
def _fill(blocking, goal_rows, goal_cols, most, out):
    n_rows, n_cols = blocking.shape
    reach = int(math.ceil(most))
    r0 = max(goal_rows.min() - reach, 0)
    r1 = min(goal_rows.max() + reach + 1, n_rows)
    c0 = max(goal_cols.min() - reach, 0)
    c1 = min(goal_cols.max() + reach + 1, n_cols)
    most2 = most * most
    for r in range(r0, r1):
        for c in range(c0, c1):
            best2 = math.inf
            for k in range(goal_rows.shape[0]):
                dr = goal_rows[k] - r
                dc = goal_cols[k] - c
                d2 = float(dr * dr + dc * dc)
                if d2 > most2 or d2 >= best2:
                    continue
                if _clear(blocking, r, c, dr, dc):
                    best2 = d2
            out[r, c] = math.sqrt(best2)


@njit(cache=True)
def _clear(blocking, r, c, dr, dc):
    """Whether the line from cell (r, c) to the goal cell (r + dr, c + dc) steps on no
    blocking cell (the two end cells are not tested), nor passes diagonally between two that
    touch at a corner: such a pair is a wall, as for the planner (:mod:`effinav.planning.astar`).
    The last step, into the goal cell, may: goal points lifted onto the corner of two walls
    (a floor lamp standing in the corner) are seen from the room."""
    n = 2 * max(abs(dr), abs(dc))
    pr, pc = r, c
    for i in range(1, n):
        t = i / n
        rr = int(math.floor(r + 0.5 + dr * t))
        cc = int(math.floor(c + 0.5 + dc * t))
        if rr == r + dr and cc == c + dc:
            return True  # in the goal cell before the line's end
        if rr != pr and cc != pc and blocking[pr, cc] and blocking[rr, pc]:
            return False
        if (rr != r or cc != c) and blocking[rr, cc]:
            return False
        pr, pc = rr, cc
    return True
