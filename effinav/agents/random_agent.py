"""A seeded random walker: the floor every other agent must beat, and a smoke-test driver."""

from __future__ import annotations

import numpy as np

from effinav.agents.base import Agent
from effinav.trace import StepTrace
from effinav.types import Action, Observation


class RandomAgent(Agent):
    """Moves forward with probability ``p_forward``, else turns; turns away after a collision.
    Never stops by itself, so episodes end at the step limit."""

    name = "random"

    def __init__(self, seed: int = 0, p_forward: float = 0.7) -> None:
        self._rng = np.random.default_rng(seed)
        self._p_forward = p_forward

    def reset(self, goal: str) -> None:
        self.goal = goal

    def act(self, observation: Observation) -> tuple[Action, StepTrace]:
        trace = StepTrace(mode="explore")
        if observation.collided:
            trace.event("collision", "blocked; turning away", level="INFO")
            trace.reason = "collision: turn away"
            return Action.TURN_LEFT, trace
        if self._rng.random() < self._p_forward:
            trace.reason = "random forward"
            return Action.MOVE_FORWARD, trace
        trace.reason = "random turn"
        return (Action.TURN_LEFT if self._rng.random() < 0.5 else Action.TURN_RIGHT), trace
