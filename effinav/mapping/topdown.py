"""The agent's top-down map: obstacle, free and explored layers built from depth and pose.

Frames and indexing
    The map frame is the world frame of :mod:`effinav.types` (metres, z up, floor at z = 0);
    layers are ``[row, col]`` arrays placed by a :class:`effinav.grid.GridSpec` (``col`` grows
    with x, ``row`` with y). The grid's origin always lies on the lattice ``k * resolution``,
    so maps built from different start poses, and the simulator's grids, share cell borders.

Growing
    The agent does not know the house size. The grid starts ``initial_size`` wide around the
    first camera position; before each frame it is grown (re-allocated, origin shifted by whole
    cells, old cells copied) until it covers the camera's range plus ``growth_margin``. Cells
    keep their world position, so a path or mask must be re-indexed after growth: keep world
    coordinates, or use :meth:`GridSpec.to_cell` of the current :attr:`TopDownMap.spec`.

Layers, per frame
    * hits: cells holding a point inside the obstacle height band;
    * foot / tall: hit cells holding a point below ``wall_foot_height`` / at or above
      ``wall_min_height``; a cell with both is a wall (see :attr:`TopDownMap.walls`);
    * free: floor points, plus the visibility polygon: per azimuth bin around the camera, the
      distance to the nearest hit or, with no hit, to the farthest floor point, filled from the
      camera outward with ``cv2.fillPoly``;
    * explored: the same polygon cut at ``explored_range`` -- the area the camera has swept --
      plus the hit cells within that range;
    * misses: the visibility polygon between the nearest point seen in that direction and
      ``miss_margin`` short of its end, minus this frame's hits.

Obstacles seen once, later seen free
    An obstacle is a cell with hits whose misses do not exceed ``clear_ratio`` times its hits.
    "Obstacle wins forever" keeps every phantom (depth noise, odometry drift smearing a wall
    across a doorway) and can seal a door shut; "last seen wins" erases real obstacles the
    moment the camera's blind zone passes over them (a chair too low and too close to be in
    view). Counting only misses from the part of the view where the full height band is
    actually observed -- beyond the nearest point seen in that direction -- makes a miss real
    evidence, and the ratio lets repeated views outvote a single bad frame either way.
    Invalid depth (0, NaN, inf, beyond ``max_range``) is no evidence at all.

Marked obstacles
    A collision marks cells the camera may never have seen (:meth:`mark_obstacles_xy`): the
    weakest evidence the map holds, a guess at where the body was stopped. Those hits are also
    counted apart, so that :meth:`forget_marks` can take them back when they are all that
    closes the way on (a bump at a door jamb the camera was too close to see, marked across
    the doorway).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from effinav.grid import GridSpec
from effinav.mapping.config import MapConfig
from effinav.mapping.projection import observation_camera_to_world
from effinav.mapping.scan import scan_depth
from effinav.trace import MapLayers
from effinav.types import CameraIntrinsics, Observation

_POLY_SHIFT = 3
"""Sub-cell precision of polygon vertices for cv2.fillPoly (1/8 cell)."""


class TopDownMap:
    """An occupancy / explored map that grows with the area the agent sees."""

    def __init__(self, config: MapConfig | None = None):
        self.config = config or MapConfig()
        self._integrated = False
        self._version = 0
        self._obstacle_cache: tuple[int, np.ndarray] | None = None
        self._allocate_around(0.0, 0.0)  # re-centred on the first camera position

    # ----------------------------------------------------------------------- layers
    @property
    def spec(self) -> GridSpec:
        """Placement of every layer; changes when the map grows."""
        res = self.config.resolution
        rows, cols = self._hits.shape
        return GridSpec(self._origin[1] * res, self._origin[0] * res, res, rows, cols)

    @property
    def obstacle(self) -> np.ndarray:
        """bool [row, col]: cells currently believed occupied (see the module docstring)."""
        if self._obstacle_cache is None or self._obstacle_cache[0] != self._version:
            hits = self._hits
            occupied = (hits > 0) & (self._misses <= self.config.clear_ratio * hits)
            self._obstacle_cache = (self._version, _read_only(occupied))
        return self._obstacle_cache[1]

    @property
    def free(self) -> np.ndarray:
        """bool [row, col]: cells seen free and not currently an obstacle."""
        return self._seen_free & ~self.obstacle

    @property
    def walls(self) -> np.ndarray:
        """bool [row, col]: obstacle cells hit both below ``wall_foot_height`` and at or above
        ``wall_min_height`` (in any frames): things standing on the floor that nobody sees
        over (walls, wardrobes, fridges), unlike a table or a bed, or a vase and a plant on a
        counter, whose cells hold no point near the floor. Collision marks are never walls."""
        return self.obstacle & (self._foot > 0) & (self._tall > 0)

    @property
    def explored(self) -> np.ndarray:
        """bool [row, col]: cells the camera has swept within ``explored_range``."""
        return _read_only(self._explored)

    @property
    def hits(self) -> np.ndarray:
        """int32 [row, col]: frames in which the cell held an obstacle-band point."""
        return _read_only(self._hits)

    @property
    def marks(self) -> np.ndarray:
        """int32 [row, col]: hits :meth:`mark_obstacles_xy` added and has not forgotten."""
        return _read_only(self._marks)

    @property
    def misses(self) -> np.ndarray:
        """int32 [row, col]: frames in which the camera saw through the cell."""
        return _read_only(self._misses)

    def layers(self) -> MapLayers:
        """The obstacle, free and explored layers as they stand now, for the VLM side (the
        check image, the oracle stand-in); the step's trace adds marks and the planner's grid."""
        return MapLayers(self.spec, self.obstacle, self.free, self.explored)

    # ----------------------------------------------------------------------- updates
    def update(self, observation: Observation) -> None:
        """Integrate one observation's depth at its pose, camera height and pitch."""
        self.integrate_depth(
            observation.depth, observation.intrinsics, observation_camera_to_world(observation)
        )

    def integrate_depth(
        self, depth: np.ndarray, intrinsics: CameraIntrinsics, cam_to_world: np.ndarray
    ) -> None:
        """Integrate a depth image (metres along the optical axis, 0 = no return) taken by a
        camera with a general 4x4 camera-to-world pose (world z up, floor at z = 0)."""
        cfg, res = self.config, self.config.resolution
        cam_to_world = np.ascontiguousarray(cam_to_world, dtype=np.float64)
        tx, ty = float(cam_to_world[0, 3]), float(cam_to_world[1, 3])
        if not self._integrated:
            self._allocate_around(tx, ty)
            self._integrated = True
        half = int(math.ceil(cfg.max_range / res)) + 2
        row, col = self.spec.to_cell(tx, ty)
        self._ensure_covers(row - half, row + half + 1, col - half, col + half + 1)
        row, col = self.spec.to_cell(tx, ty)
        r0, c0, size = int(row) - half, int(col) - half, 2 * half + 1
        win_x0, win_y0 = (self._origin[1] + c0) * res, (self._origin[0] + r0) * res

        n_bins = _azimuth_bins(intrinsics, cfg.pixel_stride)
        forward = cam_to_world[:3, 2]
        azimuth0 = math.atan2(forward[1], forward[0]) + math.pi
        hit = np.zeros((size, size), dtype=np.uint8)
        foot = np.zeros((size, size), dtype=np.uint8)
        tall = np.zeros((size, size), dtype=np.uint8)
        floor = np.zeros((size, size), dtype=np.uint8)
        r_hit = np.full(n_bins, np.inf)
        r_floor = np.zeros(n_bins)
        r_near = np.full(n_bins, np.inf)
        scan_depth(
            np.ascontiguousarray(depth, dtype=np.float32), cfg.pixel_stride,
            float(intrinsics.fx), float(intrinsics.fy), float(intrinsics.cx),
            float(intrinsics.cy), cam_to_world, cfg.max_range, cfg.obstacle_min_height,
            cfg.obstacle_max_height, cfg.wall_foot_height, cfg.wall_min_height, win_x0, win_y0,
            res, hit, foot, tall, floor, azimuth0, r_hit, r_floor, r_near,
        )

        r_free = np.where(np.isfinite(r_hit), r_hit, r_floor)
        r_near = np.where(np.isfinite(r_near), r_near, 0.0)
        centre = ((tx - win_x0) / res - 0.5, (ty - win_y0) / res - 0.5)
        fan = _FanPainter(size, centre, azimuth0, n_bins, res)
        hit_cells = hit.astype(bool)
        seen_through = fan.paint(r_free - cfg.miss_margin) & ~fan.paint(r_near) & ~hit_cells

        window = (slice(r0, r0 + size), slice(c0, c0 + size))
        self._hits[window] += hit_cells
        self._foot[window] += foot.astype(bool)
        self._tall[window] += tall.astype(bool)
        self._misses[window] += seen_through
        self._seen_free[window] |= fan.paint(r_free) | floor.astype(bool)
        # Hit cells count as explored (within range) even where the fan stops just short of
        # them, so a wall never leaves a sliver of "unknown" (a false frontier) in front of it.
        offsets = (np.arange(size) - half) * res
        near = np.hypot(offsets[:, None], offsets[None, :]) <= cfg.explored_range
        explored = fan.paint(np.minimum(r_free, cfg.explored_range)) | (hit_cells & near)
        self._explored[window] |= explored
        self._version += 1

    def mark_obstacles_xy(self, xy: np.ndarray, weight: int = 1) -> None:
        """Make the cell under each world point (N x 2) an obstacle now, e.g. where the body
        collided with something the camera could not see: the cell gets as many hits as the
        views that saw through it so far call for, plus ``weight`` per point. A bump must
        take effect even where the floor was seen free many times (something too low for the
        camera, or a map that drift has shifted); then it is outvoted like any hit once the
        camera sees through the cell ``clear_ratio * weight`` more times (a bump against
        nothing heals), and :meth:`forget_marks` takes it back."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        if xy.size == 0:
            return
        self._integrated = True
        rows, cols = self.spec.to_cell(xy[:, 0], xy[:, 1])
        self._ensure_covers(int(rows.min()), int(rows.max()) + 1, int(cols.min()),
                            int(cols.max()) + 1)
        rows, cols = self.spec.to_cell(xy[:, 0], xy[:, 1])
        added = np.zeros_like(self._hits)
        np.add.at(added, (rows, cols), int(weight))
        marked = added > 0
        outvoted_by = np.ceil(self._misses[marked] / self.config.clear_ratio).astype(np.int32)
        added[marked] += np.maximum(outvoted_by - self._hits[marked], 0)
        self._hits += added
        self._marks += added
        self._version += 1

    def forget_marks(self) -> int:
        """Take back every hit :meth:`mark_obstacles_xy` added (hits from depth stay); returns
        the number of cells that held marks."""
        marked = int(np.count_nonzero(self._marks))
        if marked:
            self._hits -= self._marks
            self._marks[:] = 0
            self._version += 1
        return marked

    # ----------------------------------------------------------------------- storage
    def _allocate_around(self, x: float, y: float) -> None:
        res = self.config.resolution
        n = max(int(math.ceil(self.config.initial_size / res)), 1)
        self._origin = (int(math.floor(y / res)) - n // 2, int(math.floor(x / res)) - n // 2)
        self._hits = np.zeros((n, n), dtype=np.int32)
        self._marks = np.zeros((n, n), dtype=np.int32)
        self._foot = np.zeros((n, n), dtype=np.int32)
        self._tall = np.zeros((n, n), dtype=np.int32)
        self._misses = np.zeros((n, n), dtype=np.int32)
        self._seen_free = np.zeros((n, n), dtype=bool)
        self._explored = np.zeros((n, n), dtype=bool)
        self._version += 1

    def _ensure_covers(self, r0: int, r1: int, c0: int, c1: int) -> None:
        """Grow so that rows [r0, r1) and cols [c0, c1) (current indices) are inside."""
        rows, cols = self._hits.shape
        if r0 >= 0 and c0 >= 0 and r1 <= rows and c1 <= cols:
            return
        margin = int(math.ceil(self.config.growth_margin / self.config.resolution))
        top, left = min(0, r0 - margin) if r0 < 0 else 0, min(0, c0 - margin) if c0 < 0 else 0
        bottom = r1 + margin if r1 > rows else rows
        right = c1 + margin if c1 > cols else cols
        shape = (bottom - top, right - left)
        inner = (slice(-top, -top + rows), slice(-left, -left + cols))
        for name in ("_hits", "_marks", "_foot", "_tall", "_misses", "_seen_free", "_explored"):
            old = getattr(self, name)
            grown = np.zeros(shape, dtype=old.dtype)
            grown[inner] = old
            setattr(self, name, grown)
        self._origin = (self._origin[0] + top, self._origin[1] + left)
        self._version += 1


class _FanPainter:
    """Fills star-shaped polygons around the camera: one radius per azimuth bin, bins with
    radius 0 collapse to the camera, so the polygon never self-intersects.

    cv2.fillPoly also fills every cell its boundary passes through, and walls often stand on
    cell borders (round coordinates, lattice-aligned grid): the boundary is pulled in by half a
    cell so that a painted cell's centre lies within the radius, never behind the hit.
    """

    def __init__(self, size, centre, azimuth0, n_bins, resolution):
        self.size = size
        edges = azimuth0 + np.arange(n_bins + 1) * (2 * math.pi / n_bins)
        self._cos = np.stack([np.cos(edges[:-1]), np.cos(edges[1:])], axis=1).ravel()
        self._sin = np.stack([np.sin(edges[:-1]), np.sin(edges[1:])], axis=1).ravel()
        self._centre = centre
        self._scale = (1 << _POLY_SHIFT) / resolution
        self._inset = 0.5 * resolution

    def paint(self, radii: np.ndarray) -> np.ndarray:
        mask = np.zeros((self.size, self.size), dtype=np.uint8)
        radii = np.repeat(np.maximum(radii - self._inset, 0.0), 2)
        if not radii.any():
            return mask.astype(bool)
        one = 1 << _POLY_SHIFT
        xs = self._centre[0] * one + radii * self._cos * self._scale
        ys = self._centre[1] * one + radii * self._sin * self._scale
        points = np.round(np.stack([xs, ys], axis=1)).astype(np.int32)
        cv2.fillPoly(mask, [points], 1, lineType=cv2.LINE_8, shift=_POLY_SHIFT)
        return mask.astype(bool)


def _azimuth_bins(intrinsics: CameraIntrinsics, stride: int) -> int:
    """Bins twice as wide as the angle between sampled columns, so none stays empty."""
    width = 2.0 * stride / intrinsics.fx
    return int(min(max(math.ceil(2 * math.pi / width), 8), 4096))


def _read_only(array: np.ndarray) -> np.ndarray:
    view = array.view()
    view.flags.writeable = False
    return view
