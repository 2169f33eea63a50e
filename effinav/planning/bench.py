"""Benchmark of a long A* query, for ``effinav bench``.

The map is 400 x 400 cells (20 x 20 m at 5 cm): a 4 x 4 grid of rooms joined by doorways, with
seeded random furniture, queried from one corner room to the opposite one, so the path winds
through doors and the search explores most of the house.
"""

from __future__ import annotations

import time

import numpy as np

from effinav.planning.astar import astar


def benchmark_grid(size: int = 400, rooms: int = 4, seed: int = 0) -> np.ndarray:
    """bool free grid of ``rooms`` x ``rooms`` rooms (at least 40 cells each) with 2-cell
    walls, one doorway to each neighbour and six pieces of furniture per room."""
    rng = np.random.default_rng(seed)
    free = np.ones((size, size), dtype=bool)
    room = size // rooms
    if room < 40:
        raise ValueError(f"benchmark rooms must be at least 40 cells, got {room}")
    margin, door = room // 10, room * 4 // 25
    for k in range(rooms + 1):
        edge = min(k * room, size - 2)
        free[edge : edge + 2, :] = False
        free[:, edge : edge + 2] = False
    for i in range(rooms):
        for j in range(rooms):
            r0, c0 = i * room, j * room
            for _ in range(6):
                h, w = rng.integers(room // 12, room * 3 // 10, size=2)
                r = rng.integers(r0 + margin, r0 + room - margin - h)
                c = rng.integers(c0 + margin, c0 + room - margin - w)
                free[r : r + h, c : c + w] = False
            if i + 1 < rooms:
                at = c0 + int(rng.integers(margin + 5, room - margin - door))
                free[r0 + room - 2 : r0 + room + 2, at : at + door] = True
            if j + 1 < rooms:
                at = r0 + int(rng.integers(margin + 5, room - margin - door))
                free[at : at + door, c0 + room - 2 : c0 + room + 2] = True
    return free


def bench_astar(repeats: int = 20) -> dict[str, float]:
    """Median milliseconds of one corner-to-corner :func:`astar` query on
    :func:`benchmark_grid`, after one warm-up call that loads or compiles the kernel."""
    free = benchmark_grid()
    start, goal = (5, 5), (free.shape[0] - 6, free.shape[1] - 6)
    if astar(free, start, goal) is None:
        raise RuntimeError("benchmark grid has no path between its corners")
    times = []
    for _ in range(repeats):
        begin = time.perf_counter()
        astar(free, start, goal)
        times.append(time.perf_counter() - begin)
    return {"astar_ms": 1000.0 * float(np.median(times))}
