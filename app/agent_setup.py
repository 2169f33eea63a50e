"""From ``--agent`` and ``--vlm`` (and their options) to an Agent instance."""

from __future__ import annotations

import argparse

from effinav.agents.base import Agent
from effinav.perception.gt_detector import GroundTruthDetector
from effinav.settings import RunConfig

AGENTS = ("effinav", "frontier", "random")


def add_agent_args(parser: argparse.ArgumentParser, default: str = "frontier") -> None:
    parser.add_argument("--agent", default=default, choices=AGENTS,
                        help=f"which policy drives the robot (default {default})")
    vlm = parser.add_argument_group("VLM (for --agent effinav)")
    vlm.add_argument("--vlm", default="oracle",
                     help="openai | transformers | oracle[:ERROR_RATE] | replay:FILE.jsonl "
                          "(default oracle, the offline ground-truth stand-in)")
    vlm.add_argument("--vlm-url", help="OpenAI-compatible endpoint, e.g. "
                                       "http://127.0.0.1:8000/v1 (key: EFFINAV_VLM_API_KEY)")
    vlm.add_argument("--vlm-model", help="model name (openai) or local folder (transformers)")
    vlm.add_argument("--vlm-timeout", type=float, help="seconds per VLM request")


def build_agent(args: argparse.Namespace, config: RunConfig, room_lookup=None) -> Agent:
    """``room_lookup(x, y) -> room type`` is simulator ground truth, given only to the oracle
    stand-in VLM."""
    if args.agent == "random":
        from effinav.agents.random_agent import RandomAgent

        return RandomAgent(seed=args.seed)
    detector = GroundTruthDetector(config.gt_detector)
    if args.agent == "frontier":
        from effinav.agents.frontier import FrontierAgent

        return FrontierAgent(detector, config.agent)
    from effinav.agents.effinav_agent import EffiNavAgent

    return EffiNavAgent(build_vlm(args, room_lookup), detector, config.agent, config.effinav)


def build_vlm(args: argparse.Namespace, room_lookup=None):
    from effinav.vlm.factory import make_vlm

    vlm = make_vlm(args.vlm, url=args.vlm_url, model=args.vlm_model, timeout=args.vlm_timeout)
    if getattr(vlm, "is_stand_in", False) and room_lookup is not None:
        vlm.room_lookup = room_lookup
    return vlm
