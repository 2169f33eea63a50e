"""The Env contract every backend satisfies: the built-in simulator, Habitat, the robot and
recorded playback. One episode runner drives any of them.

Kept as small as habitat-lab's and lerobot's: ``reset`` and ``step`` return an Observation,
``close`` releases what the backend holds, and an Env is a context manager. A few episode facts
only a simulator can know (the true pose, geodesic distances, success) are optional methods
that return None where the backend cannot know them, so that evaluation code can ask every
backend the same question.
"""

from __future__ import annotations

import abc

from effinav.types import Action, Observation, Pose


class Env(abc.ABC):
    """An environment the agent acts in, one episode at a time."""

    @abc.abstractmethod
    def reset(self, episode) -> Observation:
        """Start an episode and return its first observation. What ``episode`` may be is up to
        the backend (an ObjectNavEpisode, a start Pose, nothing for a live robot)."""

    @abc.abstractmethod
    def step(self, action: Action) -> Observation:
        """Carry out one discrete action and return the observation after it."""

    def close(self) -> None:  # noqa: B027 - optional hook, most backends hold nothing
        """Release the backend's resources (sensors, simulator, files). Safe to call twice."""

    def __enter__(self) -> Env:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def true_pose(self) -> Pose | None:
        """The agent's ground-truth pose in the map frame; None where only odometry exists."""
        return None

    def geodesic_distance(self) -> float | None:
        """Shortest driving distance in metres from the episode start to the goal's success
        region (L* of SPL); None where unknown."""
        return None

    def distance_to_goal(self) -> float | None:
        """Driving distance in metres from the agent's true position to the goal's success
        region now (0 inside it, inf if unreachable); None where unknown."""
        return None

    def is_success(self) -> bool | None:
        """Whether stopping now would count as success; None where unknown."""
        return None

    success_needs_stop: bool = False
    """Whether only the agent's STOP can end an episode in success (habitat-lab's rule). When
    False, an episode the step limit ends succeeds if the agent stands where stopping would
    (:meth:`is_success`); the episode runner applies the rule."""
