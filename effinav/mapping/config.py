"""Settings of the agent's top-down map."""

from __future__ import annotations

from dataclasses import dataclass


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

    def __post_init__(self) -> None:
        if self.resolution <= 0:
            raise ValueError(f"map resolution must be positive, got {self.resolution}")
        if not 0 <= self.obstacle_min_height < self.obstacle_max_height:
            raise ValueError(
                "map obstacle band must satisfy 0 <= obstacle_min_height < obstacle_max_height, "
                f"got {self.obstacle_min_height}..{self.obstacle_max_height}"
            )
        if self.max_range <= 0 or self.explored_range <= 0:
            raise ValueError(
                f"map max_range and explored_range must be positive, got {self.max_range}, "
                f"{self.explored_range}"
            )
        if self.pixel_stride < 1:
            raise ValueError(f"map pixel_stride must be >= 1, got {self.pixel_stride}")
        if self.clear_ratio <= 0:
            raise ValueError(f"map clear_ratio must be positive, got {self.clear_ratio}")
        if self.initial_size <= 0 or self.growth_margin < 0:
            raise ValueError(
                f"map initial_size must be positive and growth_margin >= 0, got "
                f"{self.initial_size}, {self.growth_margin}"
            )
