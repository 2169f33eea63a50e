"""What every map-building agent does, whatever decides where to explore.

Per step: integrate the frame into the top-down map; spin 360 degrees at the start (DESIGN.md
step 1); look for the goal; once found, drive to it with no more exploration decisions and
stop within the reach threshold (step 9); otherwise ask the subclass where to explore and
drive there. Subclasses implement only ``choose_exploration`` (nearest frontier, or the VLM
modules a-c).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import ClassVar

import cv2
import numpy as np

from effinav.agents.base import Agent
from effinav.agents.memory import ObjectMemory
from effinav.agents.navigator import Navigator
from effinav.config import AT_LEAST_ONE, NON_NEGATIVE, POSITIVE, Bound, SettingError
from effinav.mapping.config import MapConfig
from effinav.mapping.frontiers import find_frontiers, nearest_frontier
from effinav.mapping.topdown import TopDownMap
from effinav.perception.goal_region import goal_points
from effinav.planning.astar import distance_map_until
from effinav.planning.follower import FollowerConfig, Traversable
from effinav.planning.freespace import inflate, snap_to_free
from effinav.trace import FALLBACK_PREFIX, MapLayers, StepTrace
from effinav.types import Action, Observation

EXPLORED_ALL = "no reachable frontier or region left"
"""How the reason of the give-up stop begins: effinav.eval.failures reads it as Constraint Map."""


@dataclass
class ExplorationTarget:
    """Where to drive next: world points to come within ``reach`` of, and why."""

    points: np.ndarray
    reach: float
    label: str
    reason: str
    fallback: bool = False
    """The nearest frontier, taken because a decision loop accepted nothing: the steps to it
    carry :attr:`StepTrace.fallback`, and their reason starts with ``FALLBACK_PREFIX``."""


@dataclass
class AgentConfig:
    spin_turns: int = 12
    """Turns of a look-around spin (12 x 30 degrees = 360); 0: no initial spin. Fewer than a
    full circle is refused: the views of a spin are meant to cover every direction."""
    turn_deg: float = 30.0
    """Angle of one turn action, degrees: the body's (``sim.turn_deg``, ``go2.turn_angle_deg``),
    which a run checks; change ``spin_turns`` with it."""
    forward_step: float = 0.25
    """Length of one move_forward, metres: the body's (``sim.forward_step``,
    ``go2.forward_distance``), which a run checks. The planner tests each step against the
    map with it."""
    body_radius: float = 0.18
    """Robot radius, metres."""
    clearance: float = 0.07
    """Extra margin added to the body radius when inflating obstacles for planning: map cells
    are 5 cm, so a path planned with the bare radius grazes door jambs and collides."""
    reach_distance: float = 0.75
    """Stop when the map distance to the goal region is below this (15 px at 5 cm)."""
    stop_distance_max: float = 0.9
    """When no path leads to within ``reach_distance`` of the goal (a pillow in the middle of
    a bed, the bed against a wall), stop at the reachable cell closest to it instead if that
    is within this distance, rather than give up the goal and explore (see also
    ``stop_detour``). Kept 0.1 m under the 1 m success distance: 4 of 8 stops at 0.93 m in
    the quality runs ended just outside it, and an approach can end up to ~0.2 m beyond its
    stop distance (``_stop_at_goal``); ``reach_distance`` turns both off."""
    stop_detour: float = 1.0
    """Stop up to ``stop_distance_max`` from the goal, rather than ``reach_distance``, when
    that saves at least this much driving, metres: a pillow seen across its bed is within
    the success distance from the near side, while the nearest spot within 0.75 m may be
    round the bed, through unexplored space. 0 would always take the further stop; a large
    value turns the rule off (the relaxed stop then comes only when nothing within
    ``reach_distance`` is reachable)."""
    stop_in_sight: bool = False
    """Stop only in sight of the goal: within the stop distance counts only where a straight
    line to a goal point that near crosses no wall of the map (``agent.map.wall_min_height``;
    tables and beds are seen over). Off, the stop can be behind the wall of the goal's room,
    where Habitat would score a failure (``episode.success_in_room``). Where the map holds no
    cell in sight at all, the stop is as without it (event ``stop_out_of_sight``). Off by
    default because every table of the README was measured without it."""
    redetect_every: int = 5
    """While approaching a found goal, re-run the detector every this many steps."""
    redecide_every: int = 20
    """Choose a new exploration target after this many steps even if not yet reached."""
    replan_every: int = 10
    """Re-run A* to the current target at least this often (the map keeps changing)."""
    squeeze_steps: int = 40
    """When nothing is reachable with the clearance margin (a narrow passage), plan with the
    bare body radius for this many steps before trying the margin again."""
    squeeze_detour: float = 0.0
    """Squeeze (plan with the bare body radius for ``squeeze_steps``) on the way to a found
    goal as soon as that way is at least this much shorter, metres, than the way with the
    clearance margin, or there is no way with the margin at all (event ``squeeze``). A 0.5 m
    gap shuts out the body with the margin (0.25 m) but not the bare body (0.18 m); without
    the rule the robot may drive a long way round (13 m in two of the quality episodes), or
    explore on until nothing at all is reachable with the margin. 0 (the default) turns it
    off: every table of the README was measured without it."""
    look_around_spacing: float = 0.0
    """Spin 360 degrees before choosing a new target at least this many metres from every
    earlier spin; 0 (the default): only the initial spin, as the paper's frontier baseline.
    The EffiNav agent has its own ``effinav.look_around_spacing``; this one lets the frontier
    agent look around too, to tell what the spins gain from what the VLM's choices gain."""
    frontier_min_size: int = 5
    """Frontier clusters smaller than this many cells are ignored."""
    frontier_reach: float = 0.3
    """Distance to a frontier cell at which it counts as reached, metres."""
    max_idle_decisions: int = 12
    """Stop after this many consecutive steps with no reachable target at all, turning in
    place meanwhile: one more look all round before concluding that all reachable space is
    explored. A count of turns (12 x 30 degrees); fewer than make a full circle of
    ``turn_deg`` are refused."""
    forget_bumps: int = 2
    """Times per subtask the agent may forget the obstacles its collisions marked when,
    after the last look round, nothing is left reachable, and explore on rather than stop
    (event ``bumps_forgotten``). A bump marks an arc in front of the body, where the camera
    may never have looked (closer than a Kinect's 0.5 m minimum depth, say); marked across a
    doorway, that arc can seal the way on. 0: stop as before."""
    memory_every: int = 5
    """Look for the episode's other goal categories every this many steps (object memory)."""
    memory_merge_distance: float = 1.0
    """Detections of one category closer than this (metres) are remembered as one object."""
    map: MapConfig = field(default_factory=MapConfig)
    """The agent's top-down map."""

    BOUNDS: ClassVar[dict[str, Bound]] = {
        "spin_turns": NON_NEGATIVE, "turn_deg": Bound(0.0, 180.0, low_open=True),
        "forward_step": POSITIVE,
        "body_radius": POSITIVE, "clearance": NON_NEGATIVE, "reach_distance": POSITIVE,
        "stop_distance_max": NON_NEGATIVE, "stop_detour": NON_NEGATIVE,
        "redetect_every": AT_LEAST_ONE, "redecide_every": AT_LEAST_ONE,
        "replan_every": AT_LEAST_ONE, "squeeze_steps": AT_LEAST_ONE,
        "squeeze_detour": NON_NEGATIVE,
        "look_around_spacing": NON_NEGATIVE, "frontier_min_size": AT_LEAST_ONE,
        "frontier_reach": POSITIVE, "max_idle_decisions": AT_LEAST_ONE,
        "forget_bumps": NON_NEGATIVE, "memory_every": AT_LEAST_ONE,
        "memory_merge_distance": NON_NEGATIVE,
    }

    def check(self) -> None:
        """The spin and the last look before giving up are full circles: with 15 degree
        turns the default 12 turns look at half the room and say nothing."""
        needed = math.ceil(360.0 / self.turn_deg - 1e-9)
        idle_short = self.max_idle_decisions < needed
        also = f" and agent.max_idle_decisions={needed}" if idle_short else ""
        turned = self.spin_turns * self.turn_deg
        if 0 < self.spin_turns < needed:
            raise SettingError("spin_turns", f"= {self.spin_turns} turns of agent.turn_deg = "
                               f"{self.turn_deg:g} make {turned:g} degrees, not a full look "
                               f"around; set agent.spin_turns={needed} (or 0 for no "
                               f"spin){also}")
        if idle_short:
            raise SettingError("max_idle_decisions", f"= {self.max_idle_decisions} turns of "
                               f"agent.turn_deg = {self.turn_deg:g} make "
                               f"{self.max_idle_decisions * self.turn_deg:g} degrees, not a "
                               f"full last look around; set agent.max_idle_decisions={needed}")


def plannable(topdown: TopDownMap, radius: float) -> np.ndarray:
    """Cells the planner may route the robot's centre through: off the inflated obstacles and
    either seen free or not yet seen at all. Planning through unknown space is what lets a
    region projected 5 m away, beyond what the depth camera has measured, be a destination;
    the navigator replans as soon as a newly seen obstacle cuts the path (DESIGN.md step 8)."""
    blocked = inflate(topdown.obstacle, radius, topdown.config.resolution)
    return ~blocked & (topdown.free | ~topdown.explored)


SNAP_DISTANCE_M = 1.0
"""How far the robot's cell may be snapped to the nearest traversable one, as
``effinav.planning.plan.plan`` does: after a bump the body may stand inside its own margin."""

INITIAL_SPIN = "initial spin"
"""Why the first spin of an episode turns (DESIGN.md step 1); it always turns all the way."""

BUMP_WEIGHT = 5
"""Hits a collision adds to each bumped cell on top of those that outweigh the free views so
far: a few passing free views after the bump must not erase it."""


class ExploringAgent(Agent):
    """Map, spin, explore, find, approach, stop. ``detector.detect(obs, goal)`` finds the goal."""

    def __init__(self, detector, config: AgentConfig | None = None) -> None:
        self.config = config or AgentConfig()
        self.detector = detector
        self.goal = ""
        self.memory = ObjectMemory(self.config.memory_merge_distance)
        self.remember: list[str] = []
        self.start_episode([])
        self.reset("")

    def start_episode(self, goals: list[str]) -> None:
        self.map: TopDownMap | None = None
        self.memory.clear()
        self.remember = list(dict.fromkeys(goals))
        self.step_count = 0
        self._last_memory_look = -10**9
        self.spin_spots: list[np.ndarray] = []
        """World (x, y) of every spin of the episode so far."""

    def reset(self, goal: str) -> None:
        """A new subtask: keep the map and the memory, drop the targets. The first subtask of
        an episode spins; a goal already in memory is driven to directly."""
        cfg = self.config
        self.goal = goal
        if goal and goal not in self.remember:
            self.remember.append(goal)
        follower = FollowerConfig(turn_deg=cfg.turn_deg, forward_step=cfg.forward_step)
        radius = cfg.body_radius + cfg.clearance
        self.explorer = Navigator(radius, follower, cfg.replan_every)
        self.approacher = Navigator(radius, follower, cfg.replan_every,
                                    in_sight=cfg.stop_in_sight)
        self.start_spin(cfg.spin_turns if self.map is None else 0)
        self.goal_xy: np.ndarray | None = None
        self.from_memory = False
        self._frontiers: list = []
        self._explore_target: ExplorationTarget | None = None
        self._steps_on_target = 0
        self._idle = 0
        self._squeeze_steps = 0
        self._bumps_forgotten = 0
        self._last_detect = -10**9
        self._stop_reach = cfg.reach_distance
        """How far from the goal the approach stops, worked out again every step
        (``_update_stop_distance``); an event says so only when it changes."""

    # -- the step -------------------------------------------------------------------------
    def act(self, observation: Observation) -> tuple[Action, StepTrace]:
        trace = StepTrace()
        t0 = time.perf_counter()
        if self.map is None:
            self.map = TopDownMap(self.config.map)
        self.map.update(observation)
        if observation.collided:
            self._mark_bump(observation)
        map_ms = (time.perf_counter() - t0) * 1000.0
        if observation.collided:
            trace.event("collision", "the last move was blocked", "INFO")
        self._recall(observation, trace)
        self._look_for_goal(observation, trace)
        self._look_for_others(observation, trace)
        t1 = time.perf_counter()
        free = self._traversable(observation, trace)
        trace.timings_ms["map"] = map_ms + (time.perf_counter() - t1) * 1000.0
        action = self._decide(observation, free, trace)
        self.step_count += 1
        self._fill_trace(trace, free)
        trace.timings_ms["step"] = (time.perf_counter() - t0) * 1000.0
        return action, trace

    def _traversable(self, observation: Observation, trace: StepTrace) -> np.ndarray:
        """This step's grid for both navigators: the body with the clearance margin, or the
        bare body while squeezing (``squeeze_steps`` after no way at all with the margin, or
        after :meth:`_squeeze_pays` for the way to a found goal)."""
        cfg = self.config
        squeezing = self._squeeze_steps > 0
        self._squeeze_steps = max(0, self._squeeze_steps - 1)
        if squeezing or cfg.clearance == 0:
            return plannable(self.map, cfg.body_radius)
        free = plannable(self.map, cfg.body_radius + cfg.clearance)
        if not self._weighs_squeeze():
            return free
        bare = plannable(self.map, cfg.body_radius)
        ways = self._squeeze_pays(observation, free, bare)
        if ways is None:
            return free
        self._squeeze_steps = cfg.squeeze_steps - 1  # this step is the first of them
        self.approacher.path = None
        margin, body = (f"{way:.1f} m" if math.isfinite(way) else "none" for way in ways)
        trace.event("squeeze", f"the way to the {self.goal} with the clearance margin {margin}, "
                    f"with the bare body radius {body}: planning with the bare radius for "
                    f"{cfg.squeeze_steps} steps", "INFO")
        return bare

    def _weighs_squeeze(self) -> bool:
        """Whether ``squeeze_detour`` weighs the two ways to the goal this step: it is on, a
        goal is found and the approach is about to plan, so a way being driven is not
        second-guessed every step."""
        cfg = self.config
        return (cfg.squeeze_detour > 0 and self.goal_xy is not None and self.spins_left == 0
                and self.approacher.plan_due)

    def _squeeze_pays(self, observation: Observation, free: np.ndarray,
                      bare: np.ndarray) -> tuple[float, float] | None:
        """(with the margin, with the bare body radius) metres to the found goal's stop, over
        ``free`` and ``bare``, when the bare way is ``squeeze_detour`` shorter or the only
        one; None otherwise."""
        body = self._way_over(observation, bare)
        if not math.isfinite(body):
            return None
        margin = self._way_over(observation, free)
        return (margin, body) if body + self.config.squeeze_detour <= margin else None

    def _way_over(self, observation: Observation, free: np.ndarray) -> float:
        """Metres from the robot to the approach's target mask over ``free``; inf if none."""
        start = self.robot_cell(free, observation)
        if start is None:
            return math.inf
        _, nearest = distance_map_until(free, start, self.approacher.target_mask(self.map, free))
        return nearest * self.map.spec.resolution

    def robot_cell(self, free: np.ndarray, observation: Observation) -> tuple[int, int] | None:
        """The robot's cell on ``free``, snapped to the nearest traversable one within
        ``SNAP_DISTANCE_M`` as :func:`effinav.planning.plan.plan` does; None if none is."""
        spec = self.map.spec
        return snap_to_free(free, spec.to_cell(*observation.pose.xy),
                            SNAP_DISTANCE_M / spec.resolution)

    def _mark_bump(self, observation: Observation) -> None:
        """A blocked move means something is just ahead that the map may not hold (too low or
        too close for the camera): mark a short arc in front of the body as obstacle, with
        weight, so passing views do not clear it at once."""
        pose = observation.pose
        reach = self.config.body_radius + 0.5 * self.config.map.resolution
        angles = pose.yaw + np.radians([-30.0, -15.0, 0.0, 15.0, 30.0])
        arc = np.stack([pose.x + reach * np.cos(angles), pose.y + reach * np.sin(angles)], 1)
        self.map.mark_obstacles_xy(arc, weight=BUMP_WEIGHT)

    def start_spin(self, turns: int, why: str = INITIAL_SPIN) -> None:
        """Turn left ``turns`` times before anything else, keeping each frame seen on the way
        (``spin_frames``): the views a decision right after the spin may look at."""
        self.spins_left = turns
        self._spin_why = why
        self.spin_frames: list[Observation] = []
        self._spin_end_step = -1

    def panorama(self, observation: Observation) -> list[Observation]:
        """The frames looking ahead, left, behind and right, when a full spin ended just
        before this step (the robot has not moved since); otherwise just ``observation``."""
        frames = self.spin_frames
        quarter = round(90.0 / self.config.turn_deg)
        if (self.step_count != self._spin_end_step or quarter < 1
                or len(frames) < 3 * quarter + 1
                or len(frames) * self.config.turn_deg < 360.0 - 1e-6):
            return [observation]
        return [observation] + [frames[k * quarter] for k in (1, 2, 3)]

    def look_around_first(self, observation: Observation) -> bool:
        """Whether to spin before the next exploration decision: when ``look_around_spacing``
        is set and no spin has been made that close (the frontier agent's default, 0, spins
        only at the start of an episode, as the paper's baseline does)."""
        return self.far_from_spins(observation, self.config.look_around_spacing)

    def far_from_spins(self, observation: Observation, spacing: float) -> bool:
        """At least ``spacing`` metres (> 0) from every spin of the episode so far."""
        if spacing <= 0:
            return False
        here = np.asarray(observation.pose.xy, dtype=float)
        return all(np.hypot(*(here - spot)) >= spacing for spot in self.spin_spots)

    def _spin(self, observation: Observation, trace: StepTrace) -> Action:
        if not self.spin_frames:
            self.spin_spots.append(np.array(observation.pose.xy, dtype=float))
        self.spin_frames.append(observation)
        self.spins_left -= 1
        if self.spins_left == 0:
            self._spin_end_step = self.step_count + 1
        trace.mode, trace.reason = "spin", f"{self._spin_why}, {self.spins_left} turns left"
        return Action.TURN_LEFT

    def _decide(self, observation: Observation, free: np.ndarray, trace: StepTrace) -> Action:
        if self.spins_left > 0 and self.goal_xy is not None and self._spin_why != INITIAL_SPIN:
            self.spins_left = 0  # a look-around has done its job once the goal is in sight
        if self.spins_left > 0:
            return self._spin(observation, trace)
        if self.goal_xy is not None:
            self._update_stop_distance(observation, free, trace)
            status = self.approacher.step(self.map, free, observation.pose,
                                          observation.collided, trace)
            if status.state == "arrived":
                distance = self.approacher.distance(observation.pose)
                if self._one_step_short(observation, distance):
                    trace.mode, trace.reason = "approach", (
                        f"path done {distance:.2f} m from the {self.goal}: one more step to "
                        f"within {self.approacher.reach:.2f} m")
                    return Action.MOVE_FORWARD
                return self._stop_at_goal(distance, trace)
            if status.action is not None:
                trace.mode, trace.reason = "approach", f"driving to the {self.goal}"
                return status.action
            trace.event("no_path", f"the {self.goal} region is not reachable yet; exploring")
        return self._explore(observation, free, trace)

    def _update_stop_distance(self, observation: Observation, free: np.ndarray,
                              trace: StepTrace) -> None:
        """Work out, on this step's map, how far from the goal to stop: ``reach_distance``,
        unless a stop further out (up to ``stop_distance_max``, inside the 1 m success
        distance) saves at least ``stop_detour`` of driving, or is the only one reachable.
        Then the stop is the cell closest to the goal among those, and the approacher's reach
        is set to just include it. One search from the robot, out to the plain stop, answers it."""
        cfg, nav, spec = self.config, self.approacher, self.map.spec
        if cfg.stop_distance_max <= cfg.reach_distance:
            return
        start = self.robot_cell(free, observation)
        goal = spec.mask_of(self.goal_xy)
        if start is None or not goal.any():
            return
        if nav.looks:  # how far the nearest goal point in sight is: none behind a wall
            cells_away = nav.sight_distance(self.map, cfg.stop_distance_max)
        else:
            cells_away = cv2.distanceTransform((~goal).astype(np.uint8), cv2.DIST_L2, 5)
        # Only cells nearer than the plain stop can save driving: search no further than it.
        within = nav.target_mask(self.map, free, cfg.reach_distance,
                                 seen=cells_away if nav.looks else None)
        drive, near = distance_map_until(free, start, within)
        drive, near = drive * spec.resolution, near * spec.resolution
        reachable = np.isfinite(drive)
        # The reach whose target mask (Navigator.target_mask) just includes each cell.
        reach_for = (np.ceil(cells_away) + 0.5 + 1e-6) * spec.resolution
        options = reachable & (reach_for <= cfg.stop_distance_max)
        options &= drive <= near - cfg.stop_detour
        reach = cfg.reach_distance
        if options.any():
            reach = max(reach, float(reach_for[options].min()))
        if abs(reach - self._stop_reach) >= 0.5 * spec.resolution:
            nav.path = None
            if reach > cfg.reach_distance:
                drive_there = float(drive[reachable & (reach_for <= reach)].min())
                why = (f"{near - drive_there:.1f} m less driving than to within "
                       f"{cfg.reach_distance:.2f} m" if np.isfinite(near) else
                       f"nothing within {cfg.reach_distance:.2f} m is reachable")
                trace.event("stop_relaxed", f"stopping {reach:.2f} m from the {self.goal}: "
                            f"{why}", "INFO")
        nav.reach = self._stop_reach = reach

    def _stop_at_goal(self, distance: float, trace: StepTrace) -> Action:
        """Stop where the approach ended, ``distance`` from the goal, saying so truthfully. The
        follower calls a path done within a step of its end, and the one extra step of
        ``_one_step_short`` goes straight ahead only, so a robot not facing the goal can stop
        beyond its stop distance; then an event says so, a warning beyond
        ``stop_distance_max`` (the furthest stop meant to be inside the success distance)."""
        reach = self.approacher.reach
        trace.mode = "stop"
        if distance <= reach:
            trace.reason = f"within {reach:.2f} m of the {self.goal} region"
            return Action.STOP
        trace.reason = (f"path to the {self.goal} region done {distance:.2f} m from it "
                        f"(stop distance {reach:.2f} m)")
        level = "WARN" if distance > self.config.stop_distance_max else "INFO"
        trace.event("stop_short", f"stopping {distance:.2f} m from the {self.goal}, beyond "
                    f"the {reach:.2f} m stop distance, where the path to it ended", level)
        return Action.STOP

    def _one_step_short(self, observation: Observation, distance: float) -> bool:
        """Whether a relaxed approach that ended ``distance`` from the goal is a step short of
        its stop distance, and one step straight ahead, clear for the bare body, closes it.
        The follower calls a path done within a step of its end: at the plain 0.75 m that
        still stops inside the success distance (an extra step would only lengthen the path),
        at a relaxed 0.9 m it might not."""
        nav, pose = self.approacher, observation.pose
        if (nav.reach <= self.config.reach_distance or observation.collided
                or distance <= nav.reach):
            return False
        step = nav.follower.config.forward_step
        here = np.asarray(pose.xy, dtype=float)
        ahead = here + step * np.array([np.cos(pose.yaw), np.sin(pose.yaw)])
        if np.min(np.linalg.norm(nav.points - ahead, axis=1)) > nav.reach:
            return False
        body_free = Traversable(plannable(self.map, self.config.body_radius), self.map.spec)
        return body_free.segment_clear(here, ahead)

    def _explore(self, observation: Observation, free: np.ndarray, trace: StepTrace) -> Action:
        """Keep driving to the current exploration target; choose a new one when it is
        reached, unreachable, or has been pursued for ``redecide_every`` steps."""
        nav, pose = self.explorer, observation.pose
        keep = nav.has_target and self._steps_on_target < self.config.redecide_every
        for _attempt in range(2):
            if not keep:
                if self.look_around_first(observation):
                    nav.clear()
                    self.start_spin(self.config.spin_turns, "looking around before deciding")
                    return self._spin(observation, trace)
                target = self.choose_exploration(observation, free, trace)
                self._steps_on_target = 0
                if target is None:
                    break
                nav.set_target(target.points, target.reach, target.label)
                self._explore_target = target
            keep = False
            status = nav.step(self.map, free, pose, observation.collided, trace)
            if status.action is not None:
                self._idle = 0
                trace.chose_target = self._steps_on_target == 0
                self._steps_on_target += 1
                chosen = self._explore_target
                prefix = FALLBACK_PREFIX if chosen.fallback else ""
                trace.mode, trace.reason = "explore", prefix + chosen.reason
                trace.fallback = chosen.fallback
                return status.action
            nav.clear()
        self._idle += 1
        if self._squeeze_steps == 0 and self.config.clearance > 0:
            self._squeeze_steps = self.config.squeeze_steps
            trace.event("no_path", "nothing reachable with the clearance margin; planning "
                        f"with the bare body radius for {self.config.squeeze_steps} steps")
        elif self._idle >= self.config.max_idle_decisions:
            if not self._forget_bumps(trace):
                trace.mode = "stop"
                trace.reason = f"{EXPLORED_ALL}: explored all reachable space"
                return Action.STOP
            self._idle = 0
        trace.mode, trace.reason = "explore", "nothing reachable to explore: turning to look"
        return Action.TURN_LEFT

    def _forget_bumps(self, trace: StepTrace) -> bool:
        """Forget the collision marks (``forget_bumps``), if any are left to forget; True if
        the map changed, so that the next step plans on it afresh."""
        if self._bumps_forgotten >= self.config.forget_bumps:
            return False
        cells = self.map.forget_marks()
        if not cells:
            return False
        self._bumps_forgotten += 1
        trace.event("bumps_forgotten", f"nothing reachable: forgetting the {cells} cells "
                    "collisions marked, which may close the way on "
                    f"({self._bumps_forgotten} of {self.config.forget_bumps})", "WARN")
        return True

    def choose_exploration(self, observation: Observation, free: np.ndarray,
                           trace: StepTrace) -> ExplorationTarget | None:
        """Where to explore next; None when there is nowhere. The base rule: nearest frontier."""
        return self.nearest_frontier_target(observation, free, trace)

    def nearest_frontier_target(self, observation, free, trace) -> ExplorationTarget | None:
        """The frontier nearest by path, ignoring frontier cells the agent already stands
        at: those stay frontiers until the camera looks their way, and choosing one again
        would be "arrived" at once, forever."""
        frontiers = find_frontiers(self.map.explored, self.map.free, self.map.obstacle,
                                   min_size=self.config.frontier_min_size)
        self._frontiers = frontiers
        spec = self.map.spec
        start = spec.to_cell(observation.pose.x, observation.pose.y)
        start = (int(start[0]), int(start[1]))
        near = 2 * self.config.frontier_reach / spec.resolution
        far_enough = []
        for frontier in frontiers:
            keep = np.hypot(*(frontier.cells - np.array(start)).T) > near
            if keep.any():
                far_enough.append(dataclasses.replace(frontier, cells=frontier.cells[keep]))
        # Frontiers come from the seen floor, not the inflated grid: a doorway glimpsed at an
        # angle is a sliver narrower than the inflation. Its cells may be ends of a path (the
        # navigator then drives to within reach of them over the inflated grid).
        reachable = free.copy()
        for frontier in far_enough:
            reachable[frontier.cells[:, 0], frontier.cells[:, 1]] = True
        best = nearest_frontier(far_enough, reachable, start)
        if best is None:
            return None
        x, y = spec.to_world(best.cell[0], best.cell[1])
        distance = best.distance * spec.resolution
        return ExplorationTarget(np.array([[x, y]]), self.config.frontier_reach, "frontier",
                                 f"nearest frontier, {distance:.1f} m away by path")

    # -- goal -----------------------------------------------------------------------------
    def _look_for_goal(self, observation: Observation, trace: StepTrace) -> None:
        approaching = self.goal_xy is not None
        if approaching and self.step_count - self._last_detect < self.config.redetect_every:
            return
        self._last_detect = self.step_count
        detections = self._detect(observation, self.goal, trace)
        trace.detections = detections
        points = [goal_points(d.mask, observation) for d in detections if d.mask is not None]
        points = [p for p in points if len(p)]
        if not points:
            return
        merged = np.concatenate(points)
        self.memory.add(self.goal, merged, self.step_count)
        if not approaching:
            trace.event("detector_fired", f"{self.goal} detected ({len(detections)} box(es)); "
                        "driving to it with no more exploration decisions", "INFO")
            self.goal_xy = merged
        else:
            trace.event("goal_updated", f"{self.goal} re-detected; goal region updated", "INFO")
            self.goal_xy = np.concatenate([self.goal_xy, merged])[-2000:]
        self.approacher.set_target(self.goal_xy, self._stop_reach, self.goal)
        trace.goal_mask = np.any([d.mask for d in detections if d.mask is not None], axis=0)

    def _recall(self, observation: Observation, trace: StepTrace) -> None:
        """At the start of a subtask, a goal seen earlier in the episode becomes the target."""
        if self.goal_xy is not None or self.from_memory:
            return
        known = self.memory.nearest(self.goal, observation.pose.xy)
        if known is None:
            return
        self.from_memory = True
        self.start_spin(0)
        self.goal_xy = known.points.copy()
        self.approacher.set_target(self.goal_xy, self._stop_reach, self.goal)
        centre = known.centre
        trace.event("memory_hit", f"{self.goal} remembered at ({centre[0]:.1f}, {centre[1]:.1f})"
                    f", seen {known.sightings} time(s); driving there directly", "INFO")

    def _look_for_others(self, observation: Observation, trace: StepTrace) -> None:
        """Remember the episode's other goal categories when they come into view (every
        ``memory_every`` steps: a real detector costs a call per category)."""
        others = [c for c in self.remember if c != self.goal]
        if not others or self.step_count - self._last_memory_look < self.config.memory_every:
            return
        self._last_memory_look = self.step_count
        for category in others:
            for detection in self._detect(observation, category, trace):
                if detection.mask is None:
                    continue
                points = goal_points(detection.mask, observation)
                if len(points):
                    self.memory.add(category, points, self.step_count)

    def _detect(self, observation: Observation, category: str, trace: StepTrace) -> list:
        """The detector's detections of ``category``. A detector that asks a VLM keeps the
        question in ``last_exchange``; it goes into the step's trace like the decisions'
        exchanges, so the recording shows what the detector was asked and answered."""
        detections = self.detector.detect(observation, category)
        exchange = getattr(self.detector, "last_exchange", None)
        if exchange is not None:
            self.detector.last_exchange = None  # taken: a later step must not log it again
            self._record(trace, exchange)
        return detections

    def _record(self, trace: StepTrace, exchange) -> None:
        """Keep one VLM exchange of this step in its trace."""
        trace.exchanges.append(exchange)

    def frontier_points(self) -> np.ndarray | None:
        """World (x, y) of the last frontier clusters' representative cells, None if none."""
        if not self._frontiers:
            return None
        cells = np.array([f.representative for f in self._frontiers])
        x, y = self.map.spec.to_world(cells[:, 0], cells[:, 1])
        return np.stack([x, y], axis=1)

    # -- trace ----------------------------------------------------------------------------
    def _fill_trace(self, trace: StepTrace, free: np.ndarray) -> None:
        """What the debugger shows of this step; ``free`` is the grid the step planned on.
        ``explored`` is copied: the map's own is a view that later steps write into, and a
        trace kept past its step (a test's, a live viewer's) must show its own step."""
        m = self.map
        trace.map = MapLayers(m.spec, m.obstacle, m.free, m.explored.copy(), marked=m.marks > 0,
                              plannable=free, walls=m.walls)
        trace.frontiers = self.frontier_points()
        nav = self.approacher if self.approacher.has_target else self.explorer
        if nav.path is not None:
            trace.path = nav.path.xy
        if nav.has_target:
            centre = nav.points.mean(axis=0)
            trace.destination = (float(centre[0]), float(centre[1]))
        if self.goal_xy is not None:
            centre = self.goal_xy.mean(axis=0)
            trace.goal_xy = (float(centre[0]), float(centre[1]))
