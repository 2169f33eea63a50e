"""The ObjectNav episode: where the agent starts and which objects count as found.

All coordinates are in effinav's world frame (z up, see effinav.types); Habitat's y-up frame
exists only inside effinav.episodes.habitat_frame and the file reader/writer.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from effinav.types import Pose


@dataclass(frozen=True)
class ViewPoint:
    """A place the goal can be seen from and reached: the agent's pose there."""

    pose: Pose
    floor_height: float = 0.0
    """Height of the floor under the view point (Habitat's y; 0 in our single-floor houses)."""
    iou: float | None = None
    """How much of the object the view shows (Habitat fills it; our maker leaves None)."""


@dataclass(frozen=True)
class GoalInstance:
    """One object of the goal category. Success is stopping near *any* instance. Frozen
    because the episodes of one scene and category share their goal instances."""

    object_id: int
    """The object's instance id (HouseObject.instance_id in our houses)."""
    object_category: str
    position: tuple[float, float, float]
    """Centre of the object, world frame (x, y, z up)."""
    view_points: tuple[ViewPoint, ...] = ()
    """Reachable places within the success distance; empty when none is reachable."""
    object_name: str = ""


@dataclass
class ObjectNavEpisode:
    """One ObjectNav episode, as read from or written to a Habitat-schema file."""

    episode_id: str
    scene_id: str
    """``generated/<seed>``, ``procthor/<houses file name>/<index>`` or a Habitat scene path
    (see effinav.episodes.scenes)."""
    start_pose: Pose
    object_category: str
    geodesic_distance: float
    """Shortest driving distance from the start to the nearest goal's success region, metres."""
    goals: list[GoalInstance] = field(default_factory=list)
    """Instances of every category in ``goal_categories``."""
    info: dict = field(default_factory=dict)
    """Everything else Habitat keeps in ``info`` (euclidean_distance, closest_goal_object_id,
    and for generated scenes the generator arguments under ``generator``)."""
    goal_categories: list[str] = field(default_factory=list)
    """The categories to find in order (multi-goal); defaults to ``[object_category]``."""
    start_height: float = 0.0
    """Floor height at the start (Habitat's y), kept so that Habitat files round-trip."""
    scene_dataset_config: str = ""
    """Habitat's scene dataset config path; empty for our own scenes."""

    def __post_init__(self) -> None:
        if not self.goal_categories:
            self.goal_categories = [self.object_category]

    def goals_of(self, category: str) -> list[GoalInstance]:
        return [g for g in self.goals if g.object_category == category]
