"""The root of a run's configuration: one section per layer.

``effinav config`` prints every key with its docstring; ``--config FILE.yaml`` and
``--set section.key=value`` change them (see effinav.config).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from effinav.agents.effinav_agent import EffiNavConfig
from effinav.agents.exploring import AgentConfig
from effinav.config import AT_LEAST_ONE, POSITIVE, Bound, ConfigError
from effinav.perception.gt_detector import GroundTruthDetectorConfig
from effinav.robots.go2_control import Go2ControlConfig
from effinav.sim.config import SimConfig


@dataclass
class EpisodeConfig:
    max_steps: int = 500
    """Step limit of an episode (the paper uses 500)."""
    success_distance: float = 1.0
    """An episode succeeds when the agent stops within this many metres of a goal instance's
    footprint (Habitat ObjectNav uses 1.0 m)."""
    success_needs_stop: bool = False
    """Count a success only when the agent called STOP, as habitat-lab does. By default an
    episode the step limit ends also succeeds when the agent stands within
    ``success_distance`` (every number in the README was measured so); the Habitat backend
    always needs the STOP."""
    success_in_room: bool = False
    """Count only the part of the success disk (``success_distance`` of a goal's footprint)
    inside the goal's own room, for success and for L*, in the built-in simulator. By default
    the disk reaches through walls (README, "L* behind walls"), where Habitat's view points
    never lie; the README's numbers were measured with the default unless a row says so."""

    BOUNDS: ClassVar[dict[str, Bound]] = {"max_steps": AT_LEAST_ONE,
                                          "success_distance": POSITIVE}


@dataclass
class RunConfig:
    sim: SimConfig = field(default_factory=SimConfig)
    """The built-in simulator: camera, depth model, body."""
    episode: EpisodeConfig = field(default_factory=EpisodeConfig)
    """Step limit and success rule."""
    agent: AgentConfig = field(default_factory=AgentConfig)
    """Map, spin, exploration and stopping rules shared by the map-building agents."""
    effinav: EffiNavConfig = field(default_factory=EffiNavConfig)
    """The VLM decision loop: candidate regions, pruning, modules a-c."""
    gt_detector: GroundTruthDetectorConfig = field(default_factory=GroundTruthDetectorConfig)
    """The simulator's ground-truth detector and its error rates."""
    go2: Go2ControlConfig = field(default_factory=Go2ControlConfig)
    """The Unitree Go2's discrete-action controller (``effinav live``): step sizes, speed
    limits, odometry watchdog and action timeout."""


def require_matching_body(config: RunConfig, body: str) -> None:
    """ConfigError unless the agent plans with the turn and step the body makes (``body``:
    ``sim`` or ``go2``): with ``sim.turn_deg=15`` alone the agent would plan 30 degree turns
    and spin half a circle, and nothing would say so."""
    made = {"sim": (config.sim.turn_deg, config.sim.forward_step, "turn_deg", "forward_step"),
            "go2": (config.go2.turn_angle_deg, config.go2.forward_distance, "turn_angle_deg",
                    "forward_distance")}
    if body not in made:
        raise ValueError(f"unknown body {body!r}; expected one of {sorted(made)}")
    turn, step, turn_key, step_key = made[body]
    agent = config.agent
    for key, value, planned, agent_key, what in (
            (turn_key, turn, agent.turn_deg, "turn_deg", "turn"),
            (step_key, step, agent.forward_step, "forward_step", "forward step")):
        if abs(value - planned) > 1e-9:
            raise ConfigError(f"config key '{body}.{key}' = {value:g} does not match "
                              f"'agent.{agent_key}' = {planned:g}: the agent must plan with "
                              f"the {what} the body makes; set both")
