"""The Agent contract (habitat-lab style): ``reset(goal)`` then ``act(observation)`` per step.

``act`` returns the action and a StepTrace. Agents never log; the app logs the trace.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

from effinav.trace import StepTrace
from effinav.types import Action, Observation


class Agent(ABC):
    """An object-goal navigation policy."""

    name: str = "agent"

    @abstractmethod
    def reset(self, goal: str) -> None:
        """Start a new (sub)task: find ``goal``. Agents with memory keep it across resets."""

    @abstractmethod
    def act(self, observation: Observation) -> tuple[Action, StepTrace]:
        """Choose the next action from the newest observation."""
