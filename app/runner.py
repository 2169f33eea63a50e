"""The one episode runner: any Env, any Agent, optionally a Rerun logger.

The simulator, recorded playback and the live robot all go through ``run_episode``, so what
the viewer shows for a real run and a simulated one is the same thing, step for step.
"""

from __future__ import annotations

import math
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
    max_steps: int = 500, logger=None, first_step: int = 0,
) -> EpisodeOutcome:
    """Drive ``agent`` in ``env`` from ``env.reset(episode)`` until it stops, the step limit
    is hit, the env runs out of frames, or Ctrl-C. Every step is handed to ``logger``.

    The observation after the last action is logged too, so a recording shows where the agent
    ended up. Ctrl-C ends the episode cleanly, marked ``interrupted``; the caller decides
    what to do next.
    """
    if max_steps <= 0:
        raise ValueError(f"max_steps must be positive, got {max_steps}")
    observation = env.reset(episode)
    agent.reset(goal)
    geodesic = env.geodesic_distance()
    path_length, collisions, steps = 0.0, 0, 0
    stop_reason = "max_steps"
    last_xy = _position(env, observation)
    try:
        while steps < max_steps:
            t0 = time.perf_counter()
            action, trace = agent.act(observation)
            agent_ms = (time.perf_counter() - t0) * 1000.0
            if logger is not None:
                logger.log_step(first_step + steps, observation, action, trace,
                                metrics={"agent_step_ms": agent_ms,
                                         "distance_to_goal": env.distance_to_goal()})
            if action == Action.STOP:
                stop_reason = "agent_stop"
                break
            try:
                observation = env.step(action)
            except StopIteration:
                stop_reason = "env_end"
                break
            steps += 1
            collisions += int(observation.collided)
            xy = _position(env, observation)
            path_length += math.dist(xy, last_xy)
            last_xy = xy
        else:
            if logger is not None:
                logger.log_step(first_step + steps, observation, None, None,
                                metrics={"distance_to_goal": env.distance_to_goal()})
    except KeyboardInterrupt:
        stop_reason = "interrupted"
    success = env.is_success()
    if stop_reason == "interrupted":
        success = False if success is not None else None
    spl = spl_of(success, path_length, geodesic) if success is not None and geodesic else None
    outcome = EpisodeOutcome(
        episode_id=episode_id, scene_id=scene_id, goal=goal, success=success, spl=spl,
        steps=steps, path_length=path_length, geodesic_distance=geodesic,
        collisions=collisions, distance_to_goal=env.distance_to_goal(), stop_reason=stop_reason,
    )
    if logger is not None:
        logger.log_outcome(outcome.as_json())
    return outcome


def _position(env: Env, observation) -> tuple[float, float]:
    """True position where the env knows it (metrics must not inherit odometry drift)."""
    pose = env.true_pose() or observation.pose
    return (pose.x, pose.y)
