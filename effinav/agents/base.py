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

    def start_episode(self, goals: list[str]) -> None:
        """A new episode begins: forget the previous one. ``goals`` are all the categories
        its subtasks will ask for, in order (one for ObjectNav), so that an agent with
        memory knows what is worth remembering. The runner calls it before the first
        ``reset``. Memoryless agents need nothing here."""
        return None

    @abstractmethod
    def reset(self, goal: str) -> None:
        """Start a new (sub)task: find ``goal``. Within one episode an agent keeps its map
        and memory across resets."""

    @abstractmethod
    def act(self, observation: Observation) -> tuple[Action, StepTrace]:
        """Choose the next action from the newest observation."""
