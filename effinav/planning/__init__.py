"""Planning: A* on the occupancy grid, free-space snapping, path following."""

from effinav.planning.astar import (
    astar,
    astar_to_mask,
    distance_map,
    distance_map_until,
    path_length_m,
)
from effinav.planning.follower import FollowerConfig, FollowerStep, PathFollower
from effinav.planning.freespace import inflate, snap_to_free, unseen_pockets
from effinav.planning.plan import PlannedPath, path_blocked, plan, traversable

__all__ = [
    "FollowerConfig",
    "FollowerStep",
    "PathFollower",
    "PlannedPath",
    "astar",
    "astar_to_mask",
    "distance_map",
    "distance_map_until",
    "inflate",
    "path_blocked",
    "path_length_m",
    "plan",
    "snap_to_free",
    "traversable",
    "unseen_pockets",
]
