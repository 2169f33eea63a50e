"""ObjectNav episodes: the data model, Habitat-schema files, scene ids, the episode maker.

Habitat's y-up coordinates are converted at this package's border (habitat_frame); everything
it hands out is in effinav's z-up world frame.
"""

from effinav.episodes.habitat_files import (
    episodes_info,
    goals_key,
    merge_episodes,
    read_episodes,
    write_episodes,
)
from effinav.episodes.maker import (
    make_episodes,
    make_episodes_for_generated,
    make_episodes_for_procthor,
)
from effinav.episodes.model import GoalInstance, ObjectNavEpisode, ViewPoint
from effinav.episodes.scenes import (
    SceneUnavailableError,
    generated_scene_id,
    procthor_scene_id,
    resolve_scene,
)
from effinav.episodes.validate import validate_episode

__all__ = [
    "GoalInstance",
    "ObjectNavEpisode",
    "SceneUnavailableError",
    "ViewPoint",
    "episodes_info",
    "generated_scene_id",
    "goals_key",
    "make_episodes",
    "make_episodes_for_generated",
    "make_episodes_for_procthor",
    "merge_episodes",
    "procthor_scene_id",
    "read_episodes",
    "resolve_scene",
    "validate_episode",
    "write_episodes",
]
