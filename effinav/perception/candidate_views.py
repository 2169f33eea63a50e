"""Candidate regions over several views: what module a is shown after a look-around.

The paper's module a numbers the regions of the current camera image. Right after a 360-degree
spin the robot has seen every direction, yet the current image is only the one it happens to
face; asking about it alone can leave the VLM one region to "choose" while the doorway to the
bedroom sits behind the robot. So a decision made right after a spin offers the regions of four
views (ahead, left, behind, right: a 90-degree camera covers the circle) at once, numbered
1..K across the images, each image captioned with its direction. With one view this is exactly
the paper's question.

Region ids are unique across the views of one decision (view 1's regions are 1..k1, view 2's
continue from k1 + 1, ...), so one projection dict, one pruning pass and one id in the trace
name a region whatever view it came from.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from effinav.grid import GridSpec
from effinav.perception.candidates import (
    LABEL_FILL,
    Candidate,
    CandidateRegions,
    draw_numbered,
    find_candidates,
    project_regions,
)
from effinav.types import Observation

DIRECTIONS = ("ahead", "to the left", "behind", "to the right")
"""Caption of each view of a look-around, in the order the views are offered."""


@dataclass
class CandidateView:
    """One camera view's candidate regions, with ids unique across the decision's views."""

    observation: Observation
    regions: CandidateRegions
    direction: str
    """Where the view looks, relative to the robot's heading ("ahead", "to the left", ...)."""


def view_candidates(
    frame: Observation, direction: str, threshold: float, spec: GridSpec,
    min_area_fraction: float, first: int = 1,
) -> tuple[CandidateView, dict[int, np.ndarray]]:
    """The candidate regions of ``frame`` numbered ``first``, ``first + 1``, ..., and each
    one's map projection (id -> N x 2 world points)."""
    found = find_candidates(frame.depth, threshold, min_area_fraction=min_area_fraction)
    regions = renumber(found, found.ids, first)
    return (CandidateView(frame, regions, direction),
            project_regions(regions, frame, spec, threshold))


def renumber(regions: CandidateRegions, ids: list[int], first: int = 1) -> CandidateRegions:
    """The regions ``ids`` only, numbered ``first``, ``first + 1``, ... in that order."""
    return relabel(regions, {region_id: first + k for k, region_id in enumerate(ids)})


def relabel(regions: CandidateRegions, numbers: dict[int, int]) -> CandidateRegions:
    """The regions named in ``numbers`` (old id -> new number) only, with their new numbers."""
    labels = np.zeros_like(regions.labels)
    kept = []
    by_id = {c.id: c for c in regions.regions}
    for region_id, number in numbers.items():
        labels[regions.labels == region_id] = number
        old = by_id[region_id]
        kept.append(Candidate(number, old.area, old.centre, old.box))
    return CandidateRegions(labels, kept)


def numbered_images(views: list[CandidateView], offered: list[int]) -> list[np.ndarray]:
    """The images module a is shown: each view holding an ``offered`` region, with those
    regions outlined and numbered 1..K by their place in ``offered`` (what the VLM answers
    with). Several images are captioned with their direction; a view with nothing offered is
    left out."""
    images = []
    for view in views:
        numbers = {i: k for k, i in enumerate(offered, start=1) if i in view.regions.ids}
        if not numbers:
            continue
        image = draw_numbered(view.observation.rgb, relabel(view.regions, numbers))
        images.append(caption(image, view.direction) if len(views) > 1 else image)
    return images


def caption(image: np.ndarray, text: str) -> np.ndarray:
    """``image`` with ``text`` in white on a dark band at its top-left corner (in place)."""
    side = min(image.shape[:2])
    scale = max(0.35, side / 480)
    thickness = max(1, round(scale * 2))
    font = cv2.FONT_HERSHEY_SIMPLEX
    (width, height), base = cv2.getTextSize(text, font, scale, thickness)
    pad = max(2, round(height / 3))
    cv2.rectangle(image, (0, 0), (width + 2 * pad, height + base + 2 * pad), LABEL_FILL, -1)
    cv2.putText(image, text, (pad, pad + height), font, scale, (255, 255, 255), thickness,
                cv2.LINE_AA)
    return image
