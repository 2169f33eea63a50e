"""How far an episode's L* is cut short by success cells on the far side of a wall.

The success rule is straight-line: stopping within ``success_distance`` of a goal's footprint
counts (README, "Success rule"). Beside a wall, that disk reaches into the next room, and L*,
the drive to the nearest success cell, can end there: for a desk against a bedroom wall, at
the hall side of that wall, metres shorter than the way in through the door. Habitat measures
L* to view points from which the object can be seen, so its L* never ends behind a wall.

:func:`shortest_paths` gives both: L* as the simulator measures it, and L* to the part of each
goal's success region inside the goal's own room (the cells the episode maker takes view
points from). Where they differ, SPL as measured reads lower than Habitat's would for every
agent that drives into the room; the README reports by how much on its 4 m draws.
"""

from __future__ import annotations

import numpy as np

from effinav.episodes.model import ObjectNavEpisode
from effinav.sim.house import House
from effinav.sim.navgrid import NavGrid, geodesic_distance, goal_cells, in_room_goal_cells


def shortest_paths(house: House, navgrid: NavGrid, episode: ObjectNavEpisode,
                   success_distance: float = 1.0) -> tuple[float, float]:
    """(L* as measured, L* into the goals' own rooms) in metres for ``episode`` in ``house``,
    as the simulator measures them without and with ``episode.success_in_room``. The goals are
    those the episode lists, else every instance of its category."""
    listed = {goal.object_id for goal in episode.goals}
    goals = [o for o in house.objects_of(episode.object_category)
             if not listed or o.instance_id in listed]
    if not goals:
        raise ValueError(f"episode {episode.episode_id}: house {house.house_id!r} has no "
                         f"{episode.object_category} instance the episode lists")
    start = episode.start_pose.xy
    regions = goal_cells(navgrid, [o.box.footprint() for o in goals], success_distance)
    in_rooms = np.logical_or.reduce(
        [in_room_goal_cells(navgrid, house, o, success_distance)[0] for o in goals])
    return geodesic_distance(navgrid, start, regions), geodesic_distance(navgrid, start, in_rooms)
