"""Drive to a target region on the agent's map: plan, follow, replan.

A target is a set of world points and a reach distance: the navigator is done once the agent
is within ``reach`` of any point. This one shape serves a frontier cell (reach of a step), an
accepted exploration region (its projected cells) and a goal object (its surface points with
the 0.75 m stop threshold), so the replanning rules live in one place:

* plan when there is no path, when the target changes, every ``replan_every`` steps (the map
  keeps growing), and after the follower's stuck recovery;
* replan at once when a newly seen obstacle cuts the remaining path;
* "no path" is reported, never raised: the caller picks another target.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from effinav.mapping.topdown import TopDownMap
from effinav.planning.follower import FollowerConfig, PathFollower
from effinav.planning.plan import PlannedPath, path_blocked, plan
from effinav.trace import StepTrace
from effinav.types import Action, Pose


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
                 replan_every: int = 10) -> None:
        self.body_radius = body_radius
        self.follower = PathFollower(follower)
        self.replan_every = replan_every
        self.points: np.ndarray | None = None
        self.reach = 0.0
        self.label = ""
        self.path: PlannedPath | None = None
        self._since_plan = 0

    def set_target(self, points_xy, reach: float, label: str) -> None:
        self.points = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
        self.reach = float(reach)
        self.label = label
        self.path = None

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
        if self.distance(pose) <= self.reach:
            return NavStatus(None, "arrived")
        spec = topdown.spec
        need_plan = self.path is None or self._since_plan >= self.replan_every
        if self.path is not None and not need_plan:
            ahead = self.path.cells_in(spec)[self._progress_index(pose):]
            if path_blocked(ahead[1:], free):
                trace.event("replan", f"new obstacle cuts the path to {self.label}", "INFO")
                need_plan = True
        for _attempt in range(2):
            if need_plan:
                self.path = plan(topdown, (pose.x, pose.y), self.target_mask(topdown, free),
                                 body_radius=self.body_radius, free=free)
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

    def target_mask(self, topdown: TopDownMap, free: np.ndarray,
                    reach: float | None = None) -> np.ndarray:
        """Traversable cells within ``reach`` (default: the target's; less half a cell) of a
        target point."""
        spec = topdown.spec
        mask = spec.mask_of(self.points).astype(np.uint8)
        reach = self.reach if reach is None else reach
        radius = max(0, int(reach / spec.resolution - 0.5))
        if radius > 0:
            kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1,) * 2)
            mask = cv2.dilate(mask, kernel)
        return mask.astype(bool) & free

    def _progress_index(self, pose: Pose) -> int:
        xy = self.path.xy
        return int(np.argmin(np.linalg.norm(xy - pose.xy, axis=1)))
