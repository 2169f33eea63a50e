"""The one episode runner: any Env, any Agent, optionally a Rerun logger.

The simulator, recorded playback and the live robot all go through ``run_episode``, so what
the viewer shows for a real run and a simulated one is the same thing, step for step.
"""

from __future__ import annotations

import math
import signal
import threading
import time
from dataclasses import dataclass, field

from effinav.agents.base import Agent
from effinav.envs.base import Env
from effinav.eval.metrics import spl_of
from effinav.types import Action


@dataclass
class EpisodeOutcome:
    """What one episode came to; ``as_json`` is the one-line summary of ``effinav run``."""

    episode_id: str
    scene_id: str
    goal: str
    success: bool | None
    spl: float | None
    steps: int
    path_length: float
    geodesic_distance: float | None
    collisions: int
    distance_to_goal: float | None
    stop_reason: str
    """agent_stop, max_steps, env_end (a recording ran out) or interrupted."""
    recording: str | None = None
    extra: dict = field(default_factory=dict)

    def as_json(self) -> dict:
        def clean(v):
            return None if isinstance(v, float) and not math.isfinite(v) else v

        data = {
            "success": self.success, "spl": self.spl, "steps": self.steps,
            "path_length": round(self.path_length, 4),
            "geodesic_distance": clean(self.geodesic_distance), "collisions": self.collisions,
            "recording": self.recording, "episode_id": self.episode_id,
            "scene_id": self.scene_id, "goal": self.goal,
            "distance_to_goal": clean(self.distance_to_goal), "stop_reason": self.stop_reason,
        }
        data.update(self.extra)
        return data


def run_episode(
    env: Env, agent: Agent, episode, *, goal: str, episode_id: str, scene_id: str,
    max_steps: int = 500, logger=None, first_step: int = 0, on_step=None,
    goals: list[str] | None = None,
) -> EpisodeOutcome:
    """Drive ``agent`` in ``env`` from ``env.reset(episode)`` until it stops, the step limit
    is hit, the env runs out of frames, or Ctrl-C. Every step is handed to ``logger``, and to
    ``on_step(step, observation, action, trace)`` when given (batch evaluation gathers its
    failure evidence there without a logger); both see the final frame with action and trace
    None when the step limit ends the episode.

    ``goals`` (default: the episode's ``goal_categories``, else ``[goal]``) makes it a
    multi-goal episode: each goal is a subtask with its own ``max_steps``, started where the
    previous one stopped, with the agent's map and memory kept (GOAT-style). The outcome's
    success is "every subtask succeeded", its SPL the mean over subtasks, and
    ``extra["subtasks"]`` lists each one.

    The observation after the last action is logged too, so a recording shows where the agent
    ended up. Ctrl-C ends the episode cleanly, marked ``interrupted``; the caller decides
    what to do next.
    """
    if max_steps <= 0:
        raise ValueError(f"max_steps must be positive, got {max_steps}")
    with _CTRL_C:
        return _run_episode(env, agent, episode, goal=goal, episode_id=episode_id,
                            scene_id=scene_id, max_steps=max_steps, logger=logger,
                            first_step=first_step, on_step=on_step, goals=goals)


def _run_episode(env, agent, episode, *, goal, episode_id, scene_id, max_steps, logger,
                 first_step, on_step, goals) -> EpisodeOutcome:
    goals = list(goals or getattr(episode, "goal_categories", None) or [goal])
    observation = env.reset(episode)
    agent.start_episode(goals)
    total = _Totals(last_xy=_position(env, observation))
    subtasks: list[dict] = []
    stop_reason = "max_steps"
    first_geodesic = None
    for index, subgoal in enumerate(goals):
        if index > 0:
            start_subtask = getattr(env, "start_subtask", None)
            if start_subtask is not None:
                start_subtask(subgoal)
        agent.reset(subgoal)
        geodesic = env.geodesic_distance()
        first_geodesic = geodesic if index == 0 else first_geodesic
        before = total.path_length
        stop_reason, observation = _run_subtask(
            env, agent, observation, total, max_steps, first_step, logger, on_step)
        success = env.is_success()
        if stop_reason == "interrupted" or (stop_reason != "agent_stop"
                                            and getattr(env, "success_needs_stop", False)):
            success = False if success is not None else None
        length = total.path_length - before
        subtasks.append({
            "goal": subgoal, "success": success,
            "spl": spl_of(success, length, geodesic)
            if success is not None and geodesic is not None else None,
            "from_memory": bool(getattr(agent, "from_memory", False)),
            "steps": total.steps, "path_length": round(length, 4),
            "geodesic_distance": geodesic, "stop_reason": stop_reason,
        })
        if stop_reason in ("interrupted", "env_end"):
            break
    outcome = _outcome(episode_id, scene_id, goals, subtasks, total, first_geodesic,
                       env.distance_to_goal(), stop_reason)
    if logger is not None:
        logger.log_outcome(outcome.as_json())
    return outcome


class _CtrlC:
    """Ctrl-C as a flag the step loop checks between steps, not an exception that may land
    inside the Rerun SDK or the simulator mid-call: a recording interrupted mid-write can be
    left unreadable. A second Ctrl-C raises at once, for a run that hangs. Only the main
    thread can install signal handlers, and a process that ignores Ctrl-C (an evaluation
    worker, whose parent decides) keeps ignoring it."""

    def __init__(self) -> None:
        self.pending = False
        self._previous = None

    def __enter__(self) -> _CtrlC:
        self.pending = False
        if (threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGINT) is not signal.SIG_IGN):
            self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None
        self.pending = False

    def _handle(self, signum, frame) -> None:
        if self.pending:
            raise KeyboardInterrupt
        self.pending = True


_CTRL_C = _CtrlC()


@dataclass
class _Totals:
    """Counters that run on across the subtasks of an episode."""

    last_xy: tuple[float, float]
    steps: int = 0
    path_length: float = 0.0
    collisions: int = 0


def _run_subtask(env, agent, observation, total: _Totals, max_steps: int, first_step: int,
                 logger, on_step):
    """Steps until STOP, the subtask's step budget, the end of the env's frames or Ctrl-C;
    returns (stop reason, last observation)."""
    budget_end = total.steps + max_steps
    try:
        while total.steps < budget_end:
            if _CTRL_C.pending:
                raise KeyboardInterrupt
            t0 = time.perf_counter()
            action, trace = agent.act(observation)
            agent_ms = (time.perf_counter() - t0) * 1000.0
            step = first_step + total.steps
            if on_step is not None:
                on_step(step, observation, action, trace)
            if logger is not None:
                logger.log_step(step, observation, action, trace,
                                metrics={"agent_step_ms": agent_ms,
                                         "distance_to_goal": env.distance_to_goal(),
                                         "path_length": total.path_length})
            if action == Action.STOP:
                return "agent_stop", observation
            try:
                observation = env.step(action)
            except StopIteration:
                return "env_end", observation
            total.steps += 1
            total.collisions += int(observation.collided)
            xy = _position(env, observation)
            total.path_length += math.dist(xy, total.last_xy)
            total.last_xy = xy
        step = first_step + total.steps
        if on_step is not None:
            on_step(step, observation, None, None)
        if logger is not None:
            logger.log_step(step, observation, None, None,
                            metrics={"distance_to_goal": env.distance_to_goal(),
                                     "path_length": total.path_length})
        return "max_steps", observation
    except KeyboardInterrupt:
        return "interrupted", observation


def _outcome(episode_id, scene_id, goals, subtasks, total: _Totals, geodesic, distance,
             stop_reason) -> EpisodeOutcome:
    successes = [t["success"] for t in subtasks]
    known = None not in successes and len(subtasks) == len(goals)
    success = all(successes) if known else (False if False in successes else None)
    spls = [t["spl"] for t in subtasks]
    if len(goals) == 1:
        spl = spls[0] if spls else None
    else:
        spl = sum(s or 0.0 for s in spls) / len(goals) if None not in spls else None
    outcome = EpisodeOutcome(
        episode_id=episode_id, scene_id=scene_id, goal=",".join(goals), success=success,
        spl=spl, steps=total.steps, path_length=total.path_length, geodesic_distance=geodesic,
        collisions=total.collisions, distance_to_goal=distance, stop_reason=stop_reason,
    )
    if len(goals) > 1:
        outcome.extra["subtasks"] = [
            {k: t[k] for k in ("goal", "success", "spl", "from_memory")} for t in subtasks
        ]
    return outcome


def _position(env: Env, observation) -> tuple[float, float]:
    """True position where the env knows it (metrics must not inherit odometry drift)."""
    pose = env.true_pose() or observation.pose
    return (pose.x, pose.y)
