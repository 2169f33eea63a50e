"""Checks that an episode can run: they fail loudly, naming the episode and the field, rather
than let a bad start or an unknown category show up as a mysterious failure later."""

from __future__ import annotations

import math
from collections.abc import Collection

from effinav.episodes.model import ObjectNavEpisode
from effinav.sim.navgrid import NavGrid


def validate_episode(
    episode: ObjectNavEpisode,
    navgrid: NavGrid | None = None,
    categories: Collection[str] | None = None,
) -> None:
    """Raise ValueError if the episode is inconsistent; with ``navgrid`` also check that the
    start is navigable, with ``categories`` that every goal category is known."""
    eid = episode.episode_id
    pose = episode.start_pose
    if not all(math.isfinite(v) for v in (pose.x, pose.y, pose.yaw)):
        raise ValueError(f"episode {eid!r}: start_pose {pose} is not finite")
    if not (math.isfinite(episode.geodesic_distance) and episode.geodesic_distance >= 0):
        raise ValueError(
            f"episode {eid!r}: geodesic_distance {episode.geodesic_distance} must be finite "
            "and >= 0"
        )
    if episode.goal_categories[0] != episode.object_category:
        raise ValueError(
            f"episode {eid!r}: goal_categories {episode.goal_categories} must start with "
            f"object_category {episode.object_category!r}"
        )
    if categories is not None:
        for category in episode.goal_categories:
            if category not in categories:
                raise ValueError(
                    f"episode {eid!r}: object_category {category!r} is unknown "
                    f"(known: {', '.join(sorted(categories))})"
                )
    for category in episode.goal_categories:
        if not episode.goals_of(category):
            raise ValueError(f"episode {eid!r}: goals has no instance of {category!r}")
    if navgrid is not None and not navgrid.is_free(pose.x, pose.y):
        raise ValueError(
            f"episode {eid!r}: start_pose ({pose.x:.3f}, {pose.y:.3f}) is not navigable in "
            f"scene {episode.scene_id!r}"
        )
