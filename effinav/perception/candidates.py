"""Candidate regions (module a): the open, far parts of the view the robot could drive towards,
and the history-aware pruning of those that lead back into explored space.

As in the paper, a candidate is a connected group of pixels whose depth exceeds a threshold
(5 m): open space beyond the part of the room the depth camera has already measured. Pixels
with no return (0, NaN, inf) count as far too: beyond the sensor's range, or an open doorway
or window with nothing behind it in range. Depth only, no semantics, so the module runs the
same on the robot as in the simulator.

Regions are numbered 1..K from left to right (by the column of their visual centre), the order
a reader scans the numbered image in. The visual centre, where the number is drawn, is the
pixel farthest from the region's border (the maximum of its distance transform): a centroid may
fall outside a curved or ring-shaped region, and a number drawn there would point elsewhere.

History-aware pruning (the paper's): a candidate is kept while its projection lies within a
margin of the explored area's boundary and dropped once it lies deeper inside, because the
robot has already swept that space. Depth inside the explored area is the distance from an
explored cell to the nearest unexplored one (a distance transform); cells off the grid count
as unexplored, as they do for frontiers. A region is judged by the share of its projected
points deeper than the margin, so a few stray points (a ray grazing a wall) decide nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np

from effinav.grid import GridSpec
from effinav.mapping.projection import project_pixels_to_map
from effinav.types import Observation

PALETTE: tuple[tuple[int, int, int], ...] = (
    (255, 64, 64), (64, 160, 255), (255, 200, 0), (0, 220, 120), (220, 80, 255),
    (255, 140, 0), (0, 230, 230), (255, 105, 180), (160, 255, 60), (180, 180, 255),
)
"""Outline colours of regions 1, 2, ... (cycled): saturated and far apart, so neighbouring
regions read as different areas."""

LABEL_FILL = (25, 25, 25)
"""Fill of the disc behind each number: dark, so the white digits stand out on any scene."""


@dataclass(frozen=True)
class Candidate:
    """One numbered region of the image."""

    id: int
    """The number drawn on it, 1..K from left to right."""
    area: int
    """Pixel count."""
    centre: tuple[int, int]
    """(u, v) pixel inside the region, farthest from its border: where the number is drawn."""
    box: tuple[int, int, int, int]
    """Bounding box (x0, y0, x1, y1) in pixels, x1 and y1 exclusive."""


@dataclass
class CandidateRegions:
    """The candidate regions of one depth image."""

    labels: np.ndarray
    """int32 H x W: 0 outside every region, k inside region k."""
    regions: list[Candidate]
    """Region k is ``regions[k - 1]``."""

    def __len__(self) -> int:
        return len(self.regions)

    @property
    def ids(self) -> list[int]:
        return [c.id for c in self.regions]

    def mask(self, region_id: int) -> np.ndarray:
        """bool H x W of region ``region_id``."""
        return self.labels == region_id


def far_mask(depth: np.ndarray, threshold: float = 5.0) -> np.ndarray:
    """bool H x W: depth beyond ``threshold`` metres, or no return (0, NaN, inf; negative
    values are invalid too)."""
    depth = np.asarray(depth, dtype=np.float32)
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(depth) & (depth > 0)
        return ~valid | (depth > threshold)


def find_candidates(
    depth: np.ndarray, threshold: float = 5.0, *, min_area_fraction: float = 0.015,
    opening_px: int = 3,
) -> CandidateRegions:
    """Connected regions of far pixels (see :func:`far_mask`), numbered left to right.

    ``min_area_fraction`` of the image is the smallest region kept: slivers between furniture
    are no place to drive to and clutter the numbered image. ``opening_px`` is the size of a
    morphological opening applied first (0 for none), which removes speckle from depth noise
    and breaks one-pixel bridges that would merge two areas.
    """
    if min_area_fraction < 0 or opening_px < 0:
        raise ValueError(
            f"min_area_fraction and opening_px must be >= 0, got {min_area_fraction}, "
            f"{opening_px}"
        )
    far = far_mask(depth, threshold).astype(np.uint8)
    if opening_px > 1:
        kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (opening_px, opening_px))
        far = cv2.morphologyEx(far, cv2.MORPH_OPEN, kernel)
    count, components, stats, _ = cv2.connectedComponentsWithStats(far, connectivity=8)
    min_area = max(1, int(np.ceil(min_area_fraction * far.size)))
    found = []
    for component in range(1, count):
        x, y, w, h, area = (int(v) for v in stats[component])
        if area < min_area:
            continue
        inside = components[y : y + h, x : x + w] == component
        du, dv = _visual_centre(inside)
        found.append((x + du, y + dv, area, (x, y, x + w, y + h), component))
    found.sort(key=lambda f: (f[0], f[1]))
    labels = np.zeros(far.shape, dtype=np.int32)
    regions = []
    for number, (u, v, area, box, component) in enumerate(found, start=1):
        labels[components == component] = number
        regions.append(Candidate(number, area, (u, v), box))
    return CandidateRegions(labels, regions)


def _visual_centre(inside: np.ndarray) -> tuple[int, int]:
    """(u, v) of the pixel farthest from the region's border; the image border counts as a
    border too (padding), so the number is not pushed against the edge of the picture."""
    padded = np.pad(inside.astype(np.uint8), 1)
    distance = cv2.distanceTransform(padded, cv2.DIST_L2, 5)
    v, u = np.unravel_index(int(np.argmax(distance)), distance.shape)
    return int(u) - 1, int(v) - 1


def region_color(region_id: int) -> tuple[int, int, int]:
    """The outline colour of region ``region_id``."""
    return PALETTE[(region_id - 1) % len(PALETTE)]


def draw_numbered(rgb: np.ndarray, regions: CandidateRegions) -> np.ndarray:
    """The image module a shows the VLM: ``rgb`` with each region outlined in its colour and
    its number in white on a dark disc at its visual centre. Sizes follow the image size, so a
    640 x 480 frame and a 1280 x 720 one read the same. ``rgb`` is not modified."""
    image = np.ascontiguousarray(rgb, dtype=np.uint8).copy()
    side = min(image.shape[:2])
    line = max(1, round(side / 240))
    scale = max(0.35, side / 320)
    thickness = max(1, round(scale * 2))
    font = cv2.FONT_HERSHEY_SIMPLEX
    for region in regions.regions:
        mask = regions.mask(region.id).astype(np.uint8)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(image, contours, -1, region_color(region.id), line, cv2.LINE_8)
    for region in regions.regions:
        text = str(region.id)
        (width, height), _ = cv2.getTextSize(text, font, scale, thickness)
        u, v = region.centre
        radius = int(round(max(width, height) * 0.5 + 3 * thickness))
        cv2.circle(image, (u, v), radius, LABEL_FILL, -1, cv2.LINE_AA)
        cv2.circle(image, (u, v), radius, region_color(region.id), line, cv2.LINE_AA)
        origin = (u - width // 2, v + height // 2)
        cv2.putText(image, text, origin, font, scale, (0, 0, 0), thickness + 2, cv2.LINE_AA)
        cv2.putText(image, text, origin, font, scale, (255, 255, 255), thickness, cv2.LINE_AA)
    return image


def project_regions(
    regions: CandidateRegions, observation: Observation, spec: GridSpec,
    threshold: float = 5.0, max_pixels: int = 2000,
) -> dict[int, np.ndarray]:
    """Region number -> N x 2 world (x, y) centres of the map cells it projects onto.

    Far pixels are placed on their ray where the depth equals ``threshold`` (see
    :func:`effinav.mapping.projection.project_pixels_to_map`): the nearest place the open
    space could begin. At most about ``max_pixels`` pixels per region are projected, on a
    regular grid, which is plenty for cells of a few centimetres. Cells outside ``spec`` are
    dropped, so a region may project onto no cell at all (an empty array).
    """
    projected = {}
    for region in regions.regions:
        stride = max(1, int(np.sqrt(region.area / max_pixels)))
        sample = np.zeros(regions.labels.shape, dtype=bool)
        sample[::stride, ::stride] = regions.labels[::stride, ::stride] == region.id
        cells = project_pixels_to_map(
            observation.depth, sample, observation, spec, far_depth=threshold
        )
        x, y = spec.to_world(cells[:, 0], cells[:, 1])
        projected[region.id] = np.stack([x, y], axis=1)
    return projected


class PruneResult(NamedTuple):
    """The candidates that survive pruning, and why the others did not."""

    kept: list[int]
    dropped: dict[int, str]
    """Dropped id -> the reason, in words for the log."""


def explored_depth(explored: np.ndarray, resolution: float) -> np.ndarray:
    """float32 [row, col]: metres from each explored cell to the nearest unexplored cell
    (centre to centre, so an explored cell beside unknown space is one cell deep); 0 on
    unexplored cells."""
    padded = np.pad(np.asarray(explored, dtype=np.uint8), 1)
    distance = cv2.distanceTransform(padded, cv2.DIST_L2, 5)[1:-1, 1:-1]
    return distance * np.float32(resolution)


def depth_at(depth: np.ndarray, spec: GridSpec, xy: np.ndarray) -> np.ndarray:
    """The :func:`explored_depth` value under each world point (N x 2); 0 off the grid."""
    return spec.values_at(np.asarray(depth, dtype=np.float32), xy)


def prune_explored(
    region_points: dict[int, np.ndarray], explored: np.ndarray, spec: GridSpec,
    margin_m: float = 1.0, deep_fraction: float = 0.5,
) -> PruneResult:
    """Drop each region (id -> N x 2 world points) when at least ``deep_fraction`` of its
    points lie more than ``margin_m`` inside the explored area (0.5: its median point does).
    A region that projects onto no point is dropped too: there is nowhere to drive to."""
    if not 0 < deep_fraction <= 1:
        raise ValueError(f"deep_fraction must be in (0, 1], got {deep_fraction}")
    depth = explored_depth(explored, spec.resolution)
    kept, dropped = [], {}
    for region_id in sorted(region_points):
        points = region_points[region_id]
        if len(points) == 0:
            dropped[region_id] = "it projects onto no map cell"
            continue
        share = float(np.mean(depth_at(depth, spec, points) > margin_m))
        if share >= deep_fraction:
            dropped[region_id] = (
                f"{share:.0%} of its projection lies more than {margin_m:.2f} m inside the "
                "explored area"
            )
        else:
            kept.append(region_id)
    return PruneResult(kept, dropped)
