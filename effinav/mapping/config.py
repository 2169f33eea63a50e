"""Settings of the agent's top-down map."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from effinav.config import (
    AT_LEAST_ONE,
    NON_NEGATIVE,
    POSITIVE,
    Bound,
    SettingError,
    check_settings,
)


@dataclass
class MapConfig:
    """How depth frames become map cells. Heights are metres above the floor (world ``z``)."""

    resolution: float = 0.05
    """Cell size in metres (5 cm: one cell is about a quarter of the robot's body radius)."""
    obstacle_min_height: float = 0.1
    """Points at or above this height are obstacles; lower ones are floor (0.1 m tolerates depth
    noise and rugs without losing low furniture)."""
    obstacle_max_height: float = 1.5
    """Points above this height (ceilings, lamps, high shelves) are ignored: the body passes
    under them."""
    wall_min_height: float = 1.2
    """An obstacle cell with points at or above this height (up to ``obstacle_max_height``)
    and below ``wall_foot_height`` is a wall: something standing on the floor that nobody
    sees over (a wall, a wardrobe, a fridge), unlike the tables, counters and beds that small
    goals stand on, or a vase and a plant on a counter. ``agent.stop_in_sight`` keeps the
    goal approach from stopping behind one."""
    wall_foot_height: float = 0.5
    """An obstacle cell is a wall only if it also has points below this height: walls stand
    on the floor (see ``wall_min_height``)."""
    max_range: float = 5.0
    """Horizontal distance from the camera beyond which points mark nothing (depth noise grows
    with distance; the paper treats farther space as a candidate region, not as map)."""
    explored_range: float = 5.0
    """Horizontal reach of the explored layer. Lower it to make the agent walk closer before an
    area counts as explored (and stops being a frontier)."""
    pixel_stride: int = 3
    """Use every n-th pixel in both directions. 3 keeps the sample spacing at 5 m below a cell
    for a 90 degree, 640 px wide camera, and the update inside its time budget."""
    clear_ratio: float = 2.0
    """An obstacle cell is cleared once it was seen free more than ``clear_ratio`` times as
    often as it was hit (see :mod:`effinav.mapping.topdown` for why counts, not last-seen)."""
    miss_margin: float = 0.1
    """Free-space evidence ("misses") stops this many metres short of the first hit in each
    direction, so a wall's own edge never counts against it."""
    initial_size: float = 12.0
    """Side of the square grid allocated around the first camera position, metres."""
    growth_margin: float = 4.0
    """When the camera's range leaves the grid, the grid grows by this much beyond what is
    needed on that side, so that growing (a copy of every layer) stays rare."""

    BOUNDS: ClassVar[dict[str, Bound]] = {
        "resolution": POSITIVE, "obstacle_min_height": NON_NEGATIVE,
        "obstacle_max_height": POSITIVE, "wall_min_height": POSITIVE,
        "wall_foot_height": POSITIVE, "max_range": POSITIVE,
        "explored_range": POSITIVE,
        "pixel_stride": AT_LEAST_ONE, "clear_ratio": POSITIVE, "miss_margin": NON_NEGATIVE,
        "initial_size": POSITIVE, "growth_margin": NON_NEGATIVE,
    }

    def check(self) -> None:
        if self.obstacle_min_height >= self.obstacle_max_height:
            raise SettingError("obstacle_min_height", "must be below obstacle_max_height = "
                               f"{self.obstacle_max_height:g}, got {self.obstacle_min_height:g}")
        if not self.obstacle_min_height < self.wall_foot_height <= self.wall_min_height:
            raise SettingError("wall_foot_height", "must lie above obstacle_min_height = "
                               f"{self.obstacle_min_height:g} and at most wall_min_height = "
                               f"{self.wall_min_height:g}, got {self.wall_foot_height:g}")
        if self.wall_min_height >= self.obstacle_max_height:
            raise SettingError("wall_min_height", "must be below obstacle_max_height = "
                               f"{self.obstacle_max_height:g}, got {self.wall_min_height:g}")

    def __post_init__(self) -> None:
        check_settings(self, "map.")
