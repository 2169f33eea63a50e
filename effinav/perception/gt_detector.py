"""A ground-truth object detector for simulators, with the errors real detectors make.

It reads the simulator's semantic and instance images, so it is only a stand-in. Two error
knobs reproduce the paper's failure modes: ``miss_rate`` drops detections (the goal is seen but
not recognised), and ``confusion_rate`` makes chosen instances of look-alike categories fire
as the goal (the paper's Category Mismatch). Confusion is decided per object instance, not
per frame, because a real detector that mistakes a sofa for a bed keeps doing so.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from effinav.config import NON_NEGATIVE, POSITIVE, PROBABILITY, Bound
from effinav.sim.categories import CATEGORIES, canonical_category, category_index
from effinav.trace import Detection
from effinav.types import Observation

LOOK_ALIKES: dict[str, tuple[str, ...]] = {
    "bed": ("sofa",),
    "sofa": ("bed", "armchair", "chair"),
    "chair": ("armchair", "sofa", "stool"),
    "armchair": ("chair", "sofa"),
    "tv_monitor": ("painting", "mirror"),
    "plant": ("vase",),
    "toilet": ("sink", "bathtub"),
    "table lamp": ("floor lamp",),
    "floor lamp": ("table lamp",),
    "dining table": ("desk", "coffee table"),
    "desk": ("dining table",),
    "bookshelf": ("shelf", "wardrobe"),
    "shelf": ("bookshelf",),
}
"""Categories a detector plausibly mistakes for the goal (only those in the vocabulary count)."""


@dataclass
class GroundTruthDetectorConfig:
    min_pixels: int = 200
    """Smallest visible area, in pixels of a 640x480 image (scaled with the image), that counts
    as a detection: tiny slivers are not recognisable."""
    max_depth: float = 6.0
    """Objects whose median depth is beyond this are too far to recognise, metres."""
    miss_rate: float = 0.0
    """Probability that a visible goal instance is not reported in a frame."""
    confusion_rate: float = 0.0
    """Probability that a given instance of a look-alike category is reported as the goal."""
    seed: int = 0
    """Seed of the miss and confusion draws."""

    BOUNDS: ClassVar[dict[str, Bound]] = {"min_pixels": NON_NEGATIVE, "max_depth": POSITIVE,
                                          "miss_rate": PROBABILITY,
                                          "confusion_rate": PROBABILITY}


class GroundTruthDetector:
    """Reports visible instances of the goal category as boxes with pixel masks."""

    def __init__(self, config: GroundTruthDetectorConfig | None = None) -> None:
        self.config = config or GroundTruthDetectorConfig()
        self._rng = np.random.default_rng(self.config.seed)

    def detect(self, observation: Observation, goal: str) -> list[Detection]:
        if observation.semantic is None or observation.instance is None:
            raise ValueError(
                "the ground-truth detector needs the simulator's semantic and instance images; "
                "this observation has none (use a real detector on real data)"
            )
        goal = canonical_category(goal)
        cfg = self.config
        scale = observation.depth.size / (640 * 480)
        min_pixels = max(1, int(cfg.min_pixels * scale))
        wanted = {category_index(goal): goal}
        if cfg.confusion_rate > 0:
            for other in LOOK_ALIKES.get(goal, ()):
                if other in CATEGORIES:
                    wanted[category_index(other)] = other
        semantic, instance = observation.semantic, observation.instance
        detections: list[Detection] = []
        for index, category in wanted.items():
            hits = semantic == index
            if not hits.any():
                continue
            for instance_id in np.unique(instance[hits]):
                if instance_id < 0:
                    continue
                if category != goal and not self._confused_instance(int(instance_id)):
                    continue
                mask = hits & (instance == instance_id)
                detection = self._detection(mask, observation, goal, category, min_pixels)
                if detection is not None and self._rng.random() >= cfg.miss_rate:
                    detections.append(detection)
        return detections

    def _confused_instance(self, instance_id: int) -> bool:
        """A fixed, seeded verdict per instance: hash to [0, 1) and compare with the rate."""
        h = zlib.crc32(f"{self.config.seed}:{instance_id}".encode()) / 2**32
        return h < self.config.confusion_rate

    def _detection(self, mask, observation, goal, category, min_pixels) -> Detection | None:
        count = int(mask.sum())
        if count < min_pixels:
            return None
        depth = observation.depth[mask]
        valid = depth[depth > 0]
        if valid.size == 0 or float(np.median(valid)) > self.config.max_depth:
            return None
        rows, cols = np.nonzero(mask)
        box = (float(cols.min()), float(rows.min()), float(cols.max() + 1), float(rows.max() + 1))
        score = min(1.0, count / (4.0 * min_pixels))
        return Detection(box, goal, score, mask=mask, true_category=category)
