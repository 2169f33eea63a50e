"""The global-check image (module b): the top-down map with the chosen area painted green.

The VLM judges from this picture whether the area module a chose leads somewhere new or only
back into explored space, so the picture must say exactly what ``prompts/global_check.txt``
says it shows: white unknown, light grey explored, black obstacles, purple frontier dots, a
red arrow for the robot pointing where it faces, and the candidate in green. The colours are
the constants below; change them and the prompt together.

The map is drawn north-up (world +y up, +x right), cropped to a square around the explored
area, the candidate and the robot plus a margin, and scaled with nearest-neighbour to a fixed
size, so every check image has the same shape and map cells stay crisp squares. The projected
candidate is a thin arc (its far pixels all sit at the threshold depth), so it is widened by
``candidate_radius_m`` to be seen at all once scaled.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from effinav.trace import MapLayers
from effinav.types import Pose

UNKNOWN_COLOR = (255, 255, 255)
EXPLORED_COLOR = (200, 200, 200)
OBSTACLE_COLOR = (0, 0, 0)
FRONTIER_COLOR = (150, 40, 220)
AGENT_COLOR = (230, 0, 0)
CANDIDATE_COLOR = (0, 190, 0)

_UNKNOWN, _EXPLORED, _CANDIDATE, _OBSTACLE = range(4)
_CELL_COLORS = np.array([UNKNOWN_COLOR, EXPLORED_COLOR, CANDIDATE_COLOR, OBSTACLE_COLOR],
                        dtype=np.uint8)


def render_check_image(
    map_layers: MapLayers, pose: Pose, candidate_xy: np.ndarray,
    frontiers_xy: np.ndarray | None = None, size: int = 512, *, margin_m: float = 1.0,
    candidate_radius_m: float = 0.25,
) -> np.ndarray:
    """uint8 ``size`` x ``size`` x 3 RGB map for the global check.

    ``candidate_xy`` (N x 2 world points) is the area to paint, ``frontiers_xy`` (M x 2) the
    frontier points to dot; obstacles stay black over the green, since walls are walls.
    """
    spec = map_layers.spec
    candidate_xy = np.asarray(candidate_xy, dtype=np.float64).reshape(-1, 2)
    frontiers_xy = (np.empty((0, 2)) if frontiers_xy is None
                    else np.asarray(frontiers_xy, dtype=np.float64).reshape(-1, 2))
    r0, c0, side = _window(map_layers, pose, candidate_xy, margin_m)

    codes = np.full((side, side), _UNKNOWN, dtype=np.uint8)
    inner = _overlap(r0, c0, side, spec.rows, spec.cols)
    if inner is not None:
        grid, window = inner
        codes[window][map_layers.explored[grid]] = _EXPLORED
    if len(candidate_xy):
        rows, cols = spec.to_cell(candidate_xy[:, 0], candidate_xy[:, 1])
        rows, cols = rows - r0, cols - c0
        keep = (rows >= 0) & (rows < side) & (cols >= 0) & (cols < side)
        area = np.zeros((side, side), dtype=np.uint8)
        area[rows[keep], cols[keep]] = 1
        radius = int(round(candidate_radius_m / spec.resolution))
        if radius > 0:
            disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
            area = cv2.dilate(area, disc)
        codes[area.astype(bool)] = _CANDIDATE
    if inner is not None:
        codes[window][map_layers.obstacle[grid]] = _OBSTACLE

    image = _CELL_COLORS[codes[::-1]]
    image = cv2.resize(image, (size, size), interpolation=cv2.INTER_NEAREST)
    scale = size / side

    def to_pixel(x: float, y: float) -> tuple[float, float]:
        u = ((x - spec.origin_x) / spec.resolution - c0) * scale
        v = (side - ((y - spec.origin_y) / spec.resolution - r0)) * scale
        return u, v

    dot = max(2, round(size / 120))
    for x, y in frontiers_xy:
        u, v = to_pixel(x, y)
        cv2.circle(image, (round(u), round(v)), dot, FRONTIER_COLOR, -1, cv2.LINE_AA)
    _draw_agent(image, to_pixel(pose.x, pose.y), pose.yaw, max(8.0, size / 22))
    return image


def _window(map_layers: MapLayers, pose: Pose, candidate_xy: np.ndarray,
            margin_m: float) -> tuple[int, int, int]:
    """(first row, first col, side) in grid cells of the square to draw (may reach past the
    grid): the explored cells, the candidate and the robot, plus the margin."""
    spec = map_layers.spec
    rows, cols = np.nonzero(map_layers.explored)
    pr, pc = spec.to_cell(np.array([pose.x]), np.array([pose.y]))
    rows, cols = np.concatenate([rows, pr]), np.concatenate([cols, pc])
    if len(candidate_xy):
        cr, cc = spec.to_cell(candidate_xy[:, 0], candidate_xy[:, 1])
        rows, cols = np.concatenate([rows, cr]), np.concatenate([cols, cc])
    margin = int(math.ceil(margin_m / spec.resolution))
    r_lo, r_hi = int(rows.min()) - margin, int(rows.max()) + margin + 1
    c_lo, c_hi = int(cols.min()) - margin, int(cols.max()) + margin + 1
    side = max(r_hi - r_lo, c_hi - c_lo)
    return r_lo - (side - (r_hi - r_lo)) // 2, c_lo - (side - (c_hi - c_lo)) // 2, side


def _overlap(r0: int, c0: int, side: int, rows: int, cols: int):
    """(grid slices, window slices) of the part of the window that lies on the grid."""
    top, bottom = max(r0, 0), min(r0 + side, rows)
    left, right = max(c0, 0), min(c0 + side, cols)
    if top >= bottom or left >= right:
        return None
    grid = (slice(top, bottom), slice(left, right))
    window = (slice(top - r0, bottom - r0), slice(left - c0, right - c0))
    return grid, window


def _draw_agent(image: np.ndarray, centre: tuple[float, float], yaw: float,
                length: float) -> None:
    """A red arrowhead: tip ``length`` * 0.6 ahead of the centre, base behind it. Image v
    grows downwards, so world heading (cos yaw, sin yaw) is (cos yaw, -sin yaw) here."""
    forward = np.array([math.cos(yaw), -math.sin(yaw)])
    left = np.array([-forward[1], forward[0]])
    c = np.asarray(centre)
    points = np.array([
        c + 0.6 * length * forward,
        c - 0.4 * length * forward + 0.35 * length * left,
        c - 0.15 * length * forward,
        c - 0.4 * length * forward - 0.35 * length * left,
    ])
    cv2.fillPoly(image, [np.round(points * 8).astype(np.int32)], AGENT_COLOR, cv2.LINE_AA,
                 shift=3)
