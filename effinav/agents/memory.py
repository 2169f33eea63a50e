"""Object memory for multi-goal episodes (DESIGN.md step 10, GOAT-style).

Every detection of a category the episode asks for is remembered as world points on the map.
Detections whose centres lie within ``merge_distance`` of a remembered object's centre are the
same object seen again and are merged into it; others become a new entry. A later subtask
whose goal is already in memory is driven to directly, with no exploration.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class RememberedObject:
    category: str
    points: np.ndarray
    """N x 2 world (x, y) points of the object's seen surface."""
    sightings: int = 1
    first_step: int = 0

    @property
    def centre(self) -> np.ndarray:
        return self.points.mean(axis=0)


@dataclass
class ObjectMemory:
    merge_distance: float = 1.0
    """Detections closer than this (metres, centre to centre) are one object."""
    max_points: int = 2000
    """Points kept per object (the newest), so memory stays small on long episodes."""
    objects: list[RememberedObject] = field(default_factory=list)

    def add(self, category: str, points: np.ndarray, step: int) -> RememberedObject:
        points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        centre = points.mean(axis=0)
        for known in self.objects:
            if known.category == category and \
                    np.linalg.norm(known.centre - centre) <= self.merge_distance:
                known.points = np.concatenate([known.points, points])[-self.max_points:]
                known.sightings += 1
                return known
        entry = RememberedObject(category, points[-self.max_points:], 1, step)
        self.objects.append(entry)
        return entry

    def of(self, category: str) -> list[RememberedObject]:
        return [o for o in self.objects if o.category == category]

    def nearest(self, category: str, xy) -> RememberedObject | None:
        """The remembered ``category`` object nearest (straight line) to ``xy``."""
        candidates = self.of(category)
        if not candidates:
            return None
        here = np.asarray(xy, dtype=np.float64)
        return min(candidates, key=lambda o: float(np.linalg.norm(o.centre - here)))

    def clear(self) -> None:
        self.objects.clear()
