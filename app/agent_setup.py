"""From ``--agent`` (and its options) to an Agent instance."""

from __future__ import annotations

import argparse

from effinav.agents.base import Agent
from effinav.perception.gt_detector import GroundTruthDetector
from effinav.settings import RunConfig

AGENTS = ("effinav", "frontier", "random")


def add_agent_args(parser: argparse.ArgumentParser, default: str = "frontier") -> None:
    parser.add_argument("--agent", default=default, choices=AGENTS,
                        help=f"which policy drives the robot (default {default})")


def build_agent(args: argparse.Namespace, config: RunConfig) -> Agent:
    if args.agent == "random":
        from effinav.agents.random_agent import RandomAgent

        return RandomAgent(seed=args.seed)
    if args.agent == "frontier":
        from effinav.agents.frontier import FrontierAgent

        return FrontierAgent(GroundTruthDetector(config.gt_detector), config.agent)
    raise ValueError(f"agent {args.agent!r} is not available yet")
