"""Top-down grids: how map cells relate to world metres.

Every top-down array in effinav (the simulator's navigable grid, the agent's occupancy and
explored maps, A* inputs) is indexed ``[row, col]`` with

* ``col`` growing with world ``x`` and ``row`` growing with world ``y``;
* cell ``(row, col)`` covering ``x in [origin_x + col * res, origin_x + (col + 1) * res)`` and
  the same for ``y`` with ``row``.

So ``array[row, col]`` is a plain "y-up" raster: show it flipped vertically (``array[::-1]``)
to get the usual north-up picture. The conversion lives here and nowhere else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GridSpec:
    """Placement of a ``rows`` x ``cols`` grid of square ``resolution``-metre cells."""

    origin_x: float
    origin_y: float
    resolution: float
    rows: int
    cols: int

    def __post_init__(self) -> None:
        if self.resolution <= 0:
            raise ValueError(f"grid resolution must be positive, got {self.resolution}")
        if self.rows <= 0 or self.cols <= 0:
            raise ValueError(f"grid rows and cols must be positive, got {self.rows}x{self.cols}")

    @classmethod
    def covering(
        cls, x_min: float, y_min: float, x_max: float, y_max: float, resolution: float,
        margin: float = 0.0,
    ) -> GridSpec:
        """The smallest grid covering a rectangle, with ``margin`` metres all round."""
        ox, oy = x_min - margin, y_min - margin
        cols = int(np.ceil((x_max + margin - ox) / resolution))
        rows = int(np.ceil((y_max + margin - oy) / resolution))
        return cls(ox, oy, resolution, max(rows, 1), max(cols, 1))

    @property
    def shape(self) -> tuple[int, int]:
        return (self.rows, self.cols)

    def to_cell(self, x, y):
        """World metres -> (row, col) integer indices (may lie outside the grid)."""
        col = np.floor((np.asarray(x) - self.origin_x) / self.resolution).astype(np.int64)
        row = np.floor((np.asarray(y) - self.origin_y) / self.resolution).astype(np.int64)
        return row, col

    def to_world(self, row, col):
        """(row, col) -> world (x, y) of the cell centre."""
        x = self.origin_x + (np.asarray(col, dtype=np.float64) + 0.5) * self.resolution
        y = self.origin_y + (np.asarray(row, dtype=np.float64) + 0.5) * self.resolution
        return x, y

    def contains(self, row, col):
        row, col = np.asarray(row), np.asarray(col)
        return (row >= 0) & (row < self.rows) & (col >= 0) & (col < self.cols)

    def values_at(self, layer: np.ndarray, points_xy, outside=0) -> np.ndarray:
        """The value of a ``rows`` x ``cols`` layer under each of the N x 2 world (x, y)
        points, ``outside`` for points off the grid (in the layer's dtype)."""
        points_xy = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
        rows, cols = self.to_cell(points_xy[:, 0], points_xy[:, 1])
        inside = self.contains(rows, cols)
        values = np.full(len(points_xy), outside, dtype=layer.dtype)
        values[inside] = layer[rows[inside], cols[inside]]
        return values

    def segment_free(self, free: np.ndarray, a, b) -> bool:
        """Whether every point of the straight world segment from ``a`` to ``b`` (x, y) lies
        on a True cell of ``free``, sampled at most half a cell apart, both ends included;
        off the grid is not free. The simulator's collision test and the planner's
        straight-line checks share this one rule, so a step the planner calls clear is one
        the body can make."""
        return bool(self.values_at(np.asarray(free, dtype=bool), self.segment_samples(a, b),
                                   outside=False).all())

    def segment_samples(self, a, b) -> np.ndarray:
        """Points along the straight world segment from ``a`` to ``b``, at most half a cell
        apart, both ends included (the samples ``segment_free`` checks)."""
        a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
        n = max(int(math.ceil(float(np.linalg.norm(b - a)) / (0.5 * self.resolution))), 1)
        return a + np.linspace(0.0, 1.0, n + 1)[:, None] * (b - a)

    def mask_of(self, points_xy) -> np.ndarray:
        """Boolean grid of the cells holding at least one of the N x 2 world (x, y) points;
        points outside the grid are dropped."""
        points_xy = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
        rows, cols = self.to_cell(points_xy[:, 0], points_xy[:, 1])
        inside = self.contains(rows, cols)
        mask = np.zeros(self.shape, bool)
        mask[rows[inside], cols[inside]] = True
        return mask
