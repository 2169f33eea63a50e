"""Top-down mapping: occupancy / free / explored layers from depth, frontiers, projections."""

from effinav.mapping.config import MapConfig
from effinav.mapping.frontiers import Frontier, FrontierTarget, find_frontiers, nearest_frontier
from effinav.mapping.projection import (
    camera_to_world,
    observation_camera_to_world,
    project_pixels_to_map,
)
from effinav.mapping.topdown import TopDownMap

__all__ = [
    "Frontier",
    "FrontierTarget",
    "MapConfig",
    "TopDownMap",
    "camera_to_world",
    "find_frontiers",
    "nearest_frontier",
    "observation_camera_to_world",
    "project_pixels_to_map",
]
