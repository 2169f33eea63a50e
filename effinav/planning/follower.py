"""Turning a planned path into discrete actions (turn left / right, move forward, stop).

Each step picks a waypoint ``lookahead`` metres further along the path than the point nearest
the agent, turns until the heading is within half a turn step of it, then drives forward.

The agent can only drive along its 360 / turn_deg headings, so a straight step towards a
waypoint round a corner cuts through the corner's inflation margin, and replanning from there
gives the same path and the same collision, forever. Given the planner's traversable grid,
the follower therefore (1) aims at the farthest waypoint within the lookahead that it can see
in a straight line through traversable cells, and (2) drives along the heading that is
closest to the waypoint among those whose next forward step stays traversable (turning
towards it first). Two cases need care, both common once odometry drifts: (3) right after a
bump it never picks the heading that was just blocked, whatever the map says there; (4) when
the body stands inside the planner's margin (a bump's mark, an obstacle seen late, drift), no
line from it is traversable all the way, so sight lines and steps count as clear when they
leave the margin and stay out, instead of the follower driving blindly at the waypoint.
Without a grid it falls back to the plain rule.

A follower that collides repeatedly or stops making progress along the path is stuck: it
turns away and steps forward (Habitat has no "back up"), then tells the caller to replan from
where it ends up. STOP here means "path done"; the agent decides whether that ends the
episode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from effinav.grid import GridSpec
from effinav.types import Action, Pose, wrap_angle


@dataclass
class FollowerConfig:
    """How the follower drives."""

    turn_deg: float = 30.0
    """Angle of one turn action; the follower drives once the heading error is within half."""
    forward_step: float = 0.25
    """Length of one move_forward, metres: the step checked against the traversable grid."""
    lookahead: float = 0.5
    """Arc length in metres from the nearest path point to the waypoint steered at (two
    forward steps: shorter oscillates, longer cuts corners into the inflation margin)."""
    goal_tolerance: float = 0.25
    """Distance in metres to the path's end at which the path is done (one forward step)."""
    max_collisions: int = 3
    """Collisions without progress after which the follower is stuck."""
    no_progress_steps: int = 15
    """Steps without progress after which the follower is stuck (a 180 degree turn in place
    takes 6 steps, so this leaves room for turning)."""
    progress_epsilon: float = 0.05
    """Metres the remaining path length must shrink by to count as progress."""
    recovery_turns: int = 3
    """Turns (in one direction, alternating between recoveries) before the recovery step."""


@dataclass(frozen=True)
class FollowerStep:
    """One decision of the follower, with what it was aiming at and why."""

    action: Action
    mode: str
    """"turn", "forward", "arrived" or "recover"."""
    reason: str
    waypoint: tuple[float, float] | None
    replan: bool = False
    """True on the last recovery action: replan from the pose it leads to."""


class PathFollower:
    """Stateful follower of one path at a time (``set_path`` starts over)."""

    def __init__(self, config: FollowerConfig | None = None):
        self.config = config or FollowerConfig()
        self._path = np.empty((0, 2))
        self._arc = np.empty(0)
        self._index = 0
        self._best_remaining = math.inf
        self._idle_steps = 0
        self._collisions = 0
        self._recovery: list[Action] = []
        self._recovery_reason = ""
        self._recover_left = True

    def set_path(self, path_xy: np.ndarray) -> None:
        """Follow the world points ``path_xy`` (N x 2, e.g. ``PlannedPath.xy``)."""
        path = np.asarray(path_xy, dtype=np.float64).reshape(-1, 2)
        if len(path) == 0:
            raise ValueError("cannot follow an empty path")
        self._path = path
        steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
        self._arc = np.concatenate([[0.0], np.cumsum(steps)])
        self._index = 0
        self._best_remaining = math.inf
        self._idle_steps = 0
        self._collisions = 0
        self._recovery = []

    @property
    def remaining_xy(self) -> np.ndarray:
        """The part of the path not yet passed (check it with ``path_blocked``)."""
        return self._path[self._index :]

    def step(
        self, pose: Pose, collided: bool = False, free: np.ndarray | None = None,
        spec: GridSpec | None = None,
    ) -> FollowerStep:
        """The next action from the current pose; ``collided`` is the last observation's flag.
        ``free`` (the planner's traversable grid) and its ``spec`` let the follower keep its
        steps inside traversable space (see the module docstring)."""
        if len(self._path) == 0:
            raise RuntimeError("PathFollower.step called before set_path")
        if (free is None) != (spec is None):
            raise ValueError("PathFollower.step needs both free and spec, or neither")
        if self._recovery:
            return self._recover_step()
        cfg = self.config
        here = np.array([pose.x, pose.y])
        self._advance(here)
        end = self._path[-1]
        if np.linalg.norm(end - here) <= cfg.goal_tolerance:
            return FollowerStep(Action.STOP, "arrived", "path done", (float(end[0]),
                                                                      float(end[1])))
        stuck = self._stuck_reason(here, collided)
        if stuck:
            return self._start_recovery(stuck)
        grid = None if free is None else Traversable(free, spec)
        waypoint = self._waypoint(here, grid)
        turns = self._turns_to_best_heading(pose, waypoint, grid, blocked_ahead=collided)
        if turns == 0:
            return FollowerStep(Action.MOVE_FORWARD, "forward", "heading on waypoint",
                                (float(waypoint[0]), float(waypoint[1])))
        action = Action.TURN_LEFT if turns > 0 else Action.TURN_RIGHT
        error = wrap_angle(math.atan2(waypoint[1] - pose.y, waypoint[0] - pose.x) - pose.yaw)
        reason = f"heading error {math.degrees(error):.0f} deg"
        if grid is not None:
            reason += f", best clear heading {turns:+d} turns"
        return FollowerStep(action, "turn", reason, (float(waypoint[0]), float(waypoint[1])))

    def _waypoint(self, here: np.ndarray, grid: Traversable | None) -> np.ndarray:
        """The path point ``lookahead`` further along; with a grid, the farthest point up to
        there that is in straight-line sight (``Traversable.segment_clear``)."""
        target_arc = self._arc[self._index] + self.config.lookahead
        j = min(int(np.searchsorted(self._arc, target_arc)), len(self._path) - 1)
        if grid is not None:
            for k in range(j, self._index, -1):
                if grid.segment_clear(here, self._path[k]):
                    return self._path[k]
            return self._path[min(self._index + 1, len(self._path) - 1)]
        return self._path[j]

    def _turns_to_best_heading(self, pose: Pose, waypoint: np.ndarray,
                               grid: Traversable | None, blocked_ahead: bool = False) -> int:
        """Signed number of turns (positive = left) to the heading to drive along next.

        Without a grid: the heading nearest the bearing to the waypoint, so the follower turns
        until the error is within half a turn step. With a grid: among headings whose next
        step is clear (see ``Traversable.segment_clear``) and gets closer to the waypoint, the
        one whose step ends nearest to it (fewer turns on ties); none such: the plain rule.
        ``blocked_ahead`` (the last forward step collided) rules the current heading out.
        """
        cfg = self.config
        turn = math.radians(cfg.turn_deg)
        error = wrap_angle(math.atan2(waypoint[1] - pose.y, waypoint[0] - pose.x) - pose.yaw)
        plain = int(round(error / turn - 1e-9 * np.sign(error)))
        if grid is None:
            return plain
        if blocked_ahead and plain == 0:
            plain = 1 if error >= 0 else -1
        here = np.array([pose.x, pose.y])
        now = float(np.linalg.norm(waypoint - here))
        half = int(round(math.pi / turn))
        best, best_distance = plain, math.inf
        for turns in sorted(range(-half + 1, half + 1), key=abs):
            if blocked_ahead and turns == 0:
                continue
            heading = pose.yaw + turns * turn
            stop = here + cfg.forward_step * np.array([math.cos(heading), math.sin(heading)])
            distance = float(np.linalg.norm(waypoint - stop))
            if distance < min(now, best_distance) - 1e-9 and grid.segment_clear(here, stop):
                best, best_distance = turns, distance
        return best

    def _advance(self, here: np.ndarray) -> None:
        """Move the progress index to the nearest path point within reach along the path
        (a window, so a path doubling back behind a thin wall cannot make it jump)."""
        window_end = np.searchsorted(self._arc, self._arc[self._index] + 2 * self.config.lookahead,
                                     side="right")
        window = self._path[self._index : max(window_end, self._index + 1)]
        self._index += int(np.argmin(np.linalg.norm(window - here, axis=1)))

    def _stuck_reason(self, here: np.ndarray, collided: bool) -> str:
        cfg = self.config
        remaining = self._arc[-1] - self._arc[self._index] + float(
            np.linalg.norm(self._path[self._index] - here)
        )
        if remaining < self._best_remaining - cfg.progress_epsilon:
            self._best_remaining = remaining
            self._idle_steps = 0
            self._collisions = 0
        else:
            self._idle_steps += 1
        self._collisions += int(collided)
        if self._collisions >= cfg.max_collisions:
            return f"{self._collisions} collisions without progress"
        if self._idle_steps >= cfg.no_progress_steps:
            return f"no progress for {self._idle_steps} steps"
        return ""

    def _start_recovery(self, reason: str) -> FollowerStep:
        turn = Action.TURN_LEFT if self._recover_left else Action.TURN_RIGHT
        self._recover_left = not self._recover_left
        self._recovery = [turn] * self.config.recovery_turns + [Action.MOVE_FORWARD]
        self._recovery_reason = f"stuck: {reason}"
        return self._recover_step()

    def _recover_step(self) -> FollowerStep:
        action = self._recovery.pop(0)
        done = not self._recovery
        if done:
            self._best_remaining = math.inf
            self._idle_steps = 0
            self._collisions = 0
        return FollowerStep(action, "recover", self._recovery_reason, None, replan=done)


class Traversable:
    """Straight-line checks on a traversable grid, sampled every half cell like the
    simulator's collision test."""

    def __init__(self, free: np.ndarray, spec: GridSpec):
        self.free = np.asarray(free, dtype=bool)
        self.spec = spec

    def segment_clear(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Whether the body can go straight from ``a`` to ``b``: traversable all the way, or,
        from a start inside the margin, from where the segment first leaves the margin to its
        end (it gets out and stays out; going deeper, or crossing an obstacle once out, is
        not clear). From a traversable start this is ``GridSpec.segment_free``."""
        free = self.spec.values_at(self.free, self.spec.segment_samples(a, b), outside=False)
        if not free[-1]:
            return False
        return bool(free[int(np.argmax(free)):].all())
