"""The built-in simulator as an Env: ray-cast RGB-D frames plus grid kinematics in a House.

Observations carry the odometry pose; the true pose, path length and collision count are kept
here for metrics. Ground-truth semantic and instance images and the true pose ride along for the
stand-in components (oracle VLM, ground-truth detector), and ``extras["room_type"]`` names the room
under the agent (None between rooms, e.g. inside a wall's doorway).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from effinav.envs.base import Env
from effinav.polygon import distance_to_polygon
from effinav.sim.config import SimConfig
from effinav.sim.house import House, HouseObject, Room
from effinav.sim.kinematics import Kinematics
from effinav.sim.navgrid import (
    NavGrid,
    geodesic_distance_map,
    goal_cells,
    in_room_goal_cells,
    navigable_grid,
)
from effinav.sim.render import Renderer
from effinav.sim.scene import build_scene
from effinav.types import Action, Observation, Pose


def start_pose_of(episode) -> Pose:
    """The start of ``episode``: a Pose, an ``(x, y, yaw)`` triple, or any object with a
    ``start_pose`` (an ObjectNavEpisode, for instance)."""
    if isinstance(episode, Pose):
        return episode
    start = getattr(episode, "start_pose", None)
    if isinstance(start, Pose):
        return start
    if isinstance(episode, (tuple, list)) and len(episode) == 3:
        return Pose(*(float(v) for v in episode))
    raise TypeError(
        f"cannot start an episode from {type(episode).__name__}: expected a Pose, (x, y, yaw) "
        "or an object with a start_pose"
    )


def room_at(house: House, x: float, y: float) -> Room | None:
    """The room whose floor polygon contains (x, y), or None."""
    for room in house.rooms:
        if distance_to_polygon(np.array([x, y]), room.polygon) == 0.0:
            return room
    return None


class SimEnv(Env):
    """ObjectNav in one House.

    ``navgrid`` defaults to the house's navigable grid at the config's resolution and body
    radius. ``success_distance`` (metres from a goal object's footprint) defines the success
    region, as in effinav.settings.EpisodeConfig; ``success_in_room`` keeps only its part in
    the goal's own room, for success and L* alike; ``success_needs_stop`` says whether the step
    limit can end an episode in success (Env.success_needs_stop); ``step_seconds`` spaces the
    timestamps.
    """

    def __init__(
        self, house: House, config: SimConfig | None = None, navgrid: NavGrid | None = None,
        success_distance: float = 1.0, step_seconds: float = 1.0,
        success_needs_stop: bool = False, success_in_room: bool = False,
    ) -> None:
        self.house = house
        self.config = config or SimConfig()
        if navgrid is None:
            navgrid = navigable_grid(
                house, resolution=self.config.nav_resolution, body_radius=self.config.body_radius
            )
        self.navgrid = navgrid
        self.success_distance = success_distance
        self.success_needs_stop = success_needs_stop
        self.success_in_room = success_in_room
        self.step_seconds = step_seconds
        self.renderer = Renderer(build_scene(house), self.config)
        self.kinematics = Kinematics.from_config(self.navgrid.free, self.navgrid.spec, self.config)
        self.goal_category: str | None = None
        self._listed_goals: dict[str, set[int]] = {}
        """Instance ids per category of the episode's goals (see :meth:`_goal_objects`)."""
        self.steps = 0
        self.path_length = 0.0
        self.collisions = 0
        self._start: Pose | None = None
        self._distance_map: np.ndarray | None = None
        self._regions: list[_SuccessRegion] | None = None

    def reset(self, episode) -> Observation:
        """Start ``episode``: a start pose (see :func:`start_pose_of`); an episode object's
        ``object_category``, when it has one, becomes the goal of the distance methods, and
        the instances its ``goals`` list are the ones that count (see :meth:`_goal_objects`)."""
        self.goal_category = getattr(episode, "object_category", None)
        self._listed_goals = {}
        for goal in getattr(episode, "goals", None) or ():
            self._listed_goals.setdefault(goal.object_category, set()).add(int(goal.object_id))
        return self._restart(start_pose_of(episode))

    def reset_to(self, pose: Pose) -> Observation:
        """Start a goal-less episode at ``pose`` (for tools and tests)."""
        self.goal_category = None
        self._listed_goals = {}
        return self._restart(pose)

    def start_subtask(self, category: str) -> None:
        """Multi-goal episodes: the next goal is ``category``, measured from where the agent
        stands now (its geodesic distance becomes that subtask's L*)."""
        self.goal_category = category
        self._start = self.kinematics.true_pose
        self._distance_map = None
        self._regions = None

    def step(self, action: Action | str | int) -> Observation:
        if self._start is None:
            raise RuntimeError("SimEnv.step called before reset")
        before = self.kinematics.true_pose
        collided = self.kinematics.step(action)
        self.steps += 1
        self.collisions += int(collided)
        self.path_length += before.distance_to(self.kinematics.true_pose)
        return self._observe(collided)

    def true_pose(self) -> Pose | None:
        return self.kinematics.true_pose if self._start is not None else None

    def geodesic_distance(self) -> float | None:
        return None if self._start is None else self._distance_from(self._start)

    def distance_to_goal(self) -> float | None:
        """Driving distance to the success region, 0 exactly where :meth:`is_success` holds.
        The geodesic map is a grid and the success test is not: a cell whose centre is within
        ``success_distance`` of the goal also holds points a little beyond it, where the grid
        says 0 and stopping fails. There what is left is the straight way in."""
        beyond = self._beyond_success()
        if beyond is None:
            return None
        if beyond <= 0.0:
            return 0.0
        distance = self._distance_from(self.kinematics.true_pose)
        return beyond if distance == 0.0 else distance

    def is_success(self) -> bool | None:
        beyond = self._beyond_success()
        return None if beyond is None else beyond <= 0.0

    def _beyond_success(self) -> float | None:
        """How far the agent's true position lies outside the nearest goal's success region
        (<= 0: inside it); None without an episode or goal."""
        regions = self._success_regions()
        if self._start is None or regions is None:
            return None
        xy = self.kinematics.true_pose.xy
        return min((region.beyond(xy, self.success_distance) for region in regions),
                   default=math.inf)

    def _restart(self, pose: Pose) -> Observation:
        if not bool(self.navgrid.is_free(pose.x, pose.y)):
            raise ValueError(
                f"start ({pose.x:.3f}, {pose.y:.3f}) is not navigable in house "
                f"{self.house.house_id!r}"
            )
        self.kinematics.reset(pose)
        self.renderer.reseed(self.config.seed)
        self._start = pose
        self._distance_map = None
        self._regions = None
        self.steps = 0
        self.path_length = 0.0
        self.collisions = 0
        return self._observe(False)

    def _observe(self, collided: bool) -> Observation:
        true = self.kinematics.true_pose
        frame = self.renderer.render(true)
        room = room_at(self.house, true.x, true.y)
        return Observation(
            rgb=frame.rgb,
            depth=frame.depth,
            pose=self.kinematics.odometry_pose,
            intrinsics=self.renderer.intrinsics,
            camera_height=self.config.camera_height,
            camera_pitch=math.radians(self.config.camera_pitch_deg),
            timestamp=self.steps * self.step_seconds,
            collided=collided,
            semantic=frame.semantic,
            instance=frame.instance,
            true_pose=true,
            extras={"room_type": room.room_type if room is not None else None},
        )

    def _goal_objects(self) -> list[HouseObject] | None:
        """The goal instances, for success and L*: those the episode lists for the goal
        category, as in Habitat, else every instance of it (a run with only a category, such
        as ``effinav run --goal bed``); None without a goal.

        The listed ones only, because the episode maker leaves out instances no camera can
        see (a pillow inside its bed's box): counting them would let an agent succeed by
        stopping beside something it could never have found, and measure L* to it.
        """
        if self.goal_category is None:
            return None
        objects = self.house.objects_of(self.goal_category)
        listed = self._listed_goals.get(self.goal_category)
        if not listed:
            return objects
        chosen = [o for o in objects if o.instance_id in listed]
        if len(chosen) != len(listed):
            missing = sorted(listed - {o.instance_id for o in chosen})
            raise ValueError(f"the episode's {self.goal_category} goals {missing} are not "
                             f"{self.goal_category} instances of house {self.house.house_id!r}")
        return chosen

    def _success_regions(self) -> list[_SuccessRegion] | None:
        """Each goal instance's success region (computed once per goal); None without a goal.
        With ``success_in_room`` a region keeps only its part in the instance's room, unless
        none of that part is free floor (then all of it counts, as the episode maker has it)."""
        goals = self._goal_objects()
        if goals is None:
            return None
        if self._regions is None:
            self._regions = []
            for goal in goals:
                footprint = goal.box.footprint()
                if self.success_in_room:
                    cells, room = in_room_goal_cells(self.navgrid, self.house, goal,
                                                     self.success_distance)
                else:
                    cells, room = goal_cells(self.navgrid, [footprint], self.success_distance), None
                self._regions.append(_SuccessRegion(footprint, room, cells))
        return self._regions

    def _distance_from(self, pose: Pose) -> float | None:
        """Geodesic distance to the goal's success region (computed once per episode)."""
        regions = self._success_regions()
        if regions is None:
            return None
        if self._distance_map is None:
            mask = np.zeros(self.navgrid.spec.shape, dtype=bool)
            for region in regions:
                mask |= region.cells
            self._distance_map = geodesic_distance_map(self.navgrid.free, self.navgrid.spec, mask)
        row, col = self.navgrid.spec.to_cell(pose.x, pose.y)
        if not self.navgrid.spec.contains(row, col):
            return math.inf
        return float(self._distance_map[row, col])


@dataclass(frozen=True)
class _SuccessRegion:
    """Where stopping counts for one goal instance: within the success distance of its
    footprint and, when ``room`` is set, inside that room's floor."""

    footprint: np.ndarray
    room: Room | None
    cells: np.ndarray
    """The same region on the navigation grid, for L*."""

    def beyond(self, xy: np.ndarray, success_distance: float) -> float:
        """How far ``xy`` lies outside the region (<= 0: inside): past the success distance,
        or outside the room, whichever is farther."""
        past = float(distance_to_polygon(xy, self.footprint)) - success_distance
        if self.room is None:
            return past
        return max(past, float(distance_to_polygon(xy, self.room.polygon)))
