"""Real frames for the app benches: a short frontier-agent run in a generated house.

The logging and agent benches must measure what a run really produces (640 x 480 renders, the
map of a house being explored), not synthetic arrays that compress or plan unrealistically, so
both take their input from here. Rendering happens once, before any timing starts.
"""

from __future__ import annotations

import argparse
import copy
from dataclasses import dataclass

from app.agent_setup import build_agent
from app.episode_setup import build_episode
from effinav.settings import RunConfig
from effinav.trace import MapLayers, StepTrace
from effinav.types import Action, Observation


@dataclass
class BenchStep:
    observation: Observation
    action: Action
    trace: StepTrace


BENCH_SEED = 7
"""A generated house where the frontier agent spins, explores and finds the bed in about 40
steps, so the frames cover every mode (the benches report how many steps they got)."""


def bench_args(seed: int = BENCH_SEED, goal: str = "bed") -> argparse.Namespace:
    """The arguments ``effinav run --env sim --agent frontier`` would parse."""
    return argparse.Namespace(env="sim", goal=goal, seed=seed, rooms=None, houses=None,
                              assets=None, house_index=None, episodes=None, episode_id=None,
                              agent="frontier")


def capture_run(steps: int = 40, seed: int = BENCH_SEED, config: RunConfig | None = None
                ) -> list[BenchStep]:
    """Observations, actions and traces of up to ``steps`` frontier-agent steps.

    The agent's map layers are views of arrays it keeps updating, so each trace gets its own
    copy: a trace logged later must show the map as it was at its step.
    """
    config = config or RunConfig()
    args = bench_args(seed)
    setup = build_episode(args, config)
    agent = build_agent(args, config)
    observation = setup.env.reset(setup.episode)
    agent.reset(setup.episode.object_category)
    frames: list[BenchStep] = []
    for _ in range(steps):
        action, trace = agent.act(observation)
        if trace.map is not None:
            layers = trace.map
            trace.map = MapLayers(layers.spec, layers.obstacle.copy(), layers.free.copy(),
                                  layers.explored.copy())
        frames.append(BenchStep(observation, action, copy.copy(trace)))
        if action == Action.STOP:
            break
        observation = setup.env.step(action)
    return frames
