"""Straight walls with door and window holes, as solid boxes.

The house model has no holes: a wall with a doorway is the solid pieces around the gap. Both
house builders (the procedural generator and the ProcTHOR loader) describe openings the same
way, as a floor segment plus a height range, and cut them here, so a door means the same gap
whichever builder made it. An opening cuts every wall it lies along, which is what a doorway
through a wall with two faces (one per room) needs.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from effinav.sim.house import Box

ON_LINE_TOLERANCE = 0.02
"""How far (metres) an opening's end points may lie off a wall's line and still cut it."""

_MIN_PIECE = 1e-3
"""Pieces thinner than this (metres) are dropped: slivers left by rounding in the input."""


class Opening(NamedTuple):
    """A hole through walls: floor end points ``a`` and ``b`` (x, y) and its height range."""

    a: tuple[float, float]
    b: tuple[float, float]
    bottom: float
    top: float


def wall_pieces(
    start: Sequence[float], end: Sequence[float], height: float, thickness: float,
    offset: float = 0.0, openings: Sequence[Opening] = (),
) -> list[Box]:
    """The solid boxes of a straight wall from ``start`` to ``end`` (floor points, x y).

    The wall stands on the floor (z from 0 to ``height``). Its centre line is the segment
    shifted by ``offset`` metres to the left of the direction start -> end, so a wall face
    can sit on one side of a room boundary. Openings lying along the segment cut gaps; the
    pieces below and above an opening (a window's sill and lintel) stay. Each box's yaw runs
    along the wall and its size is (length, thickness, height).
    """
    p0 = np.asarray(start, dtype=np.float64)
    p1 = np.asarray(end, dtype=np.float64)
    length = float(np.linalg.norm(p1 - p0))
    if length < _MIN_PIECE:
        return []
    along = (p1 - p0) / length
    left = np.array([-along[1], along[0]])
    holes = _holes_on_wall(p0, along, length, height, openings)

    cuts = sorted({0.0, length, *(h[0] for h in holes), *(h[1] for h in holes)})
    runs: list[tuple[float, float, list[tuple[float, float]]]] = []
    for a, b in itertools.pairwise(cuts):
        if b - a < _MIN_PIECE:
            continue
        middle = (a + b) / 2.0
        gaps = [(h[2], h[3]) for h in holes if h[0] < middle < h[1]]
        solid = _solid_spans(gaps, height)
        if runs and runs[-1][2] == solid and abs(runs[-1][1] - a) < _MIN_PIECE:
            runs[-1] = (runs[-1][0], b, solid)
        else:
            runs.append((a, b, solid))

    yaw = math.atan2(along[1], along[0])
    boxes = []
    for a, b, solid in runs:
        cx, cy = p0 + along * (a + b) / 2.0 + left * offset
        for z0, z1 in solid:
            boxes.append(
                Box((float(cx), float(cy), (z0 + z1) / 2.0), (b - a, thickness, z1 - z0), yaw)
            )
    return boxes


def _holes_on_wall(
    p0: np.ndarray, along: np.ndarray, length: float, height: float,
    openings: Sequence[Opening],
) -> list[tuple[float, float, float, float]]:
    """(start, end, bottom, top) along the wall of the openings that lie on its line."""
    holes = []
    for opening in openings:
        ends = np.array([opening.a, opening.b], dtype=np.float64) - p0
        off_line = np.abs(ends[:, 0] * along[1] - ends[:, 1] * along[0])
        if off_line.max() > ON_LINE_TOLERANCE:
            continue
        s0, s1 = sorted(float(s) for s in ends @ along)
        s0, s1 = max(s0, 0.0), min(s1, length)
        bottom, top = max(opening.bottom, 0.0), min(opening.top, height)
        if s1 - s0 >= _MIN_PIECE and top - bottom >= _MIN_PIECE:
            holes.append((s0, s1, bottom, top))
    return holes


def _solid_spans(gaps: list[tuple[float, float]], height: float) -> list[tuple[float, float]]:
    """The parts of [0, height] that no gap covers."""
    spans, z = [], 0.0
    for bottom, top in sorted(gaps):
        if bottom - z >= _MIN_PIECE:
            spans.append((z, bottom))
        z = max(z, top)
    if height - z >= _MIN_PIECE:
        spans.append((z, height))
    return spans
