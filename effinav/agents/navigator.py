"""Drive to a target region on the agent's map: plan, follow, replan.

A target is a set of world points and a reach distance: the navigator is done once the agent
is within ``reach`` of any point. This one shape serves a frontier cell (reach of a step), an
accepted exploration region (its projected cells) and a goal object (its surface points with
the 0.75 m stop threshold), so the replanning rules live in one place:

* plan when there is no path, when the target changes, every ``replan_every`` steps (the map
  keeps growing), and after the follower's stuck recovery;
* replan at once when a newly seen obstacle cuts the remaining path;
* "no path" is reported, never raised: the caller picks another target.

Within ``reach`` is a straight-line distance on the map, and 0.75 m from a toilet can be on the
far side of the bathroom wall. A navigator made with ``in_sight=True`` (the goal approach under
``agent.stop_in_sight``) also asks for a straight line of sight over the map's walls
(:attr:`TopDownMap.walls`; tables and beds are seen over): a cell counts only if a target cell
within ``reach`` of it is in sight (:mod:`effinav.planning.sight`).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from effinav.mapping.topdown import TopDownMap
from effinav.planning.follower import FollowerConfig, PathFollower
from effinav.planning.freespace import unseen_pockets
from effinav.planning.plan import PlannedPath, path_blocked, plan
from effinav.planning.sight import visible_distance
from effinav.trace import StepTrace
from effinav.types import Action, Pose


def reach_cells(reach: float, resolution: float) -> int:
    """How many cells out a target's ``reach`` goes: less half a cell, so that a cell counts
    when its centre is within reach."""
    return max(0, int(reach / resolution - 0.5))


@dataclass
class NavStatus:
    """What one navigator step decided."""

    action: Action | None
    """The action to take, or None when arrived or there is no path."""
    state: str
    """"moving", "arrived" or "no_path"."""


class Navigator:
    """Stateful driver to one target at a time."""

    def __init__(self, body_radius: float = 0.18, follower: FollowerConfig | None = None,
                 replan_every: int = 10, in_sight: bool = False) -> None:
        self.body_radius = body_radius
        self.in_sight = in_sight
        self.follower = PathFollower(follower)
        self.replan_every = replan_every
        self.points: np.ndarray | None = None
        self.reach = 0.0
        self.label = ""
        self.path: PlannedPath | None = None
        self._since_plan = 0
        self.sight_waived = False
        """Under ``in_sight``: the last plan found no cell in sight on the map (:meth:`_plan`)."""
        self._told_wall = self._told_waived = False

    def set_target(self, points_xy, reach: float, label: str) -> None:
        self.points = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
        self.reach = float(reach)
        self.label = label
        self.path = None
        self.sight_waived = False
        self._told_wall = self._told_waived = False

    def clear(self) -> None:
        self.points, self.path, self.label = None, None, ""

    @property
    def has_target(self) -> bool:
        return self.points is not None and len(self.points) > 0

    def distance(self, pose: Pose) -> float:
        """Straight-line distance from the pose to the nearest target point."""
        if not self.has_target:
            return float("inf")
        return float(np.min(np.linalg.norm(self.points - pose.xy, axis=1)))

    def step(self, topdown: TopDownMap, free: np.ndarray, pose: Pose, collided: bool,
             trace: StepTrace) -> NavStatus:
        """One step towards the target over the traversable grid ``free`` of ``topdown``."""
        if not self.has_target:
            return NavStatus(None, "no_path")
        if self.within_reach(topdown, pose):
            return NavStatus(None, "arrived")
        if self.looks and not self._told_wall and self.distance(pose) <= self.reach:
            self._told_wall = True
            trace.event("wall_between", f"{self.distance(pose):.2f} m from the {self.label}, "
                        "but a wall of the map stands between: driving round it", "INFO")
        spec = topdown.spec
        need_plan = self.plan_due
        if self.path is not None and not need_plan:
            ahead = self.path.cells_in(spec)[self._progress_index(pose):]
            if path_blocked(ahead[1:], free):
                trace.event("replan", f"new obstacle cuts the path to {self.label}", "INFO")
                need_plan = True
        for _attempt in range(2):
            if need_plan:
                self.path = self._plan(topdown, free, pose, trace)
                self._since_plan = 0
                if self.path is None:
                    return NavStatus(None, "no_path")
                if len(self.path.cells) <= 1:
                    return NavStatus(None, "arrived")
                self.follower.set_path(self.path.xy)
            follow = self.follower.step(pose, collided, free, topdown.spec)
            if follow.mode == "recover":
                trace.event("stuck_recovery", follow.reason, "WARN")
                if follow.replan:
                    self.path = None
                return NavStatus(follow.action, "moving")
            if follow.action != Action.STOP:
                self._since_plan += 1
                return NavStatus(follow.action, "moving")
            need_plan = True  # path done but not within reach: plan again from here
        return NavStatus(None, "arrived")

    @property
    def plan_due(self) -> bool:
        """Whether the next :meth:`step` plans anew, as far as the schedule says (a newly seen
        obstacle cutting the path makes it plan too)."""
        return self.path is None or self._since_plan >= self.replan_every

    @property
    def looks(self) -> bool:
        """Whether stops must be in sight of the target now: ``in_sight``, unless the last plan
        found no cell in sight on the map (:meth:`_plan`)."""
        return self.in_sight and not self.sight_waived

    def _plan(self, topdown: TopDownMap, free: np.ndarray, pose: Pose,
              trace: StepTrace) -> PlannedPath | None:
        """A path to the target mask. Under ``in_sight``, when the map holds no traversable
        cell in sight of the target at all (a plant on a wardrobe, seen from below: the map
        cannot tell that the camera sees over the wardrobe's edge), to the plain mask instead,
        saying so once; every plan tries the cells in sight first again. Cells in sight that
        are only unreachable for now waive nothing: the robot explores on, as for any target
        it has no path to. Cells in unseen pockets (:func:`unseen_pockets`: the inside of a
        counter a plant stands on) count as none: no way reaches them."""
        within = self.reach_mask(topdown, free)
        target, pocketed = within, False
        if self.in_sight:
            target = within & self.sight(topdown)
            if target.any():
                target &= ~unseen_pockets(free, topdown.free, self.body_radius,
                                          topdown.spec.resolution)
                pocketed = not target.any()
        self.sight_waived = self.in_sight and not target.any()
        if self.sight_waived:
            target = within
        path = plan(topdown, (pose.x, pose.y), target, body_radius=self.body_radius, free=free)
        if self.sight_waived:
            if path is None:
                self.sight_waived = False
            elif not self._told_waived:
                self._told_waived = True
                where = " but in unseen pockets no way reaches" if pocketed else ""
                trace.event("stop_out_of_sight", f"the map holds no cell in sight of the "
                            f"{self.label} within {self.reach:.2f} m{where}: stopping within "
                            "reach of it regardless", "INFO")
        return path

    def within_reach(self, topdown: TopDownMap, pose: Pose) -> bool:
        """Whether the pose is within reach of the target (and, ``in_sight``, in sight of it)."""
        if self.distance(pose) > self.reach:
            return False
        if not self.looks:
            return True
        row, col = topdown.spec.to_cell(*pose.xy)
        sight = self.sight(topdown)
        inside = 0 <= row < sight.shape[0] and 0 <= col < sight.shape[1]
        return bool(inside and sight[row, col])

    def target_mask(self, topdown: TopDownMap, free: np.ndarray, reach: float | None = None,
                    seen: np.ndarray | None = None) -> np.ndarray:
        """Traversable cells within ``reach`` (default: the target's; less half a cell) of a
        target point (and, ``in_sight``, in sight of one that near; ``seen``: a
        :meth:`sight_distance` field already computed out to ``reach`` or further)."""
        mask = self.reach_mask(topdown, free, reach)
        if self.looks:
            mask &= self.sight(topdown, reach, seen)
        return mask

    def reach_mask(self, topdown: TopDownMap, free: np.ndarray,
                   reach: float | None = None) -> np.ndarray:
        """Traversable cells within ``reach`` (default: the target's; less half a cell) of a
        target point in a straight line, walls or not."""
        spec = topdown.spec
        mask = spec.mask_of(self.points).astype(np.uint8)
        radius = reach_cells(self.reach if reach is None else reach, spec.resolution)
        if radius > 0:
            kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1,) * 2)
            mask = cv2.dilate(mask, kernel)
        return mask.astype(bool) & free

    def sight(self, topdown: TopDownMap, reach: float | None = None,
              seen: np.ndarray | None = None) -> np.ndarray:
        """bool [row, col]: cells in sight of a target cell no further than ``reach``
        (default: the target's), give or take the cell the dilation of :meth:`target_mask`
        rounds by, so that where no wall stands near, this takes nothing from it. ``seen``
        is a :meth:`sight_distance` field out to ``reach`` or further, when one is at hand:
        a field's distances do not depend on how far out it was computed."""
        reach = self.reach if reach is None else reach
        if seen is None:
            seen = self.sight_distance(topdown, reach)
        return seen <= reach_cells(reach, topdown.spec.resolution) + 1

    def sight_distance(self, topdown: TopDownMap, reach: float) -> np.ndarray:
        """float [row, col]: cells from each cell to the nearest target cell in a straight
        line over no wall of the map (:func:`effinav.planning.sight.visible_distance`), out to
        ``reach`` and the cell of rounding; inf beyond."""
        spec = topdown.spec
        return visible_distance(topdown.walls, spec.mask_of(self.points),
                                reach_cells(reach, spec.resolution) + 1)

    def _progress_index(self, pose: Pose) -> int:
        xy = self.path.xy
        return int(np.argmin(np.linalg.norm(xy - pose.xy, axis=1)))
