"""``effinav demo``: one complete episode in a generated house, recorded for the viewer.

It needs no model, no data and no GPU: the house is generated from the seed, and the agent's
VLM is the offline stand-in. It ends with pointers for opening the recording and for reading
its costliest choices.
"""

from __future__ import annotations

import argparse

from app.commands.common import (
    DEFAULT_GOAL,
    add_config_args,
    add_parser,
    int_at_least,
    resolve_run_config,
)
from app.commands.run import exit_code, run_from_args
from app.sinks import add_sink_args

DEMO_AGENT = "effinav"


def register(sub) -> None:
    parser = add_parser(
        sub, "demo", "Run a demo episode in a generated house and record it.",
        "effinav demo --seed 1   (then: rerun recordings/<file>.rrd, or add --serve)",
    )
    parser.add_argument("--seed", type=int_at_least(0), default=3,
                        help="house and episode seed (default 3)")
    parser.add_argument("--goal", help=f"goal category (default {DEFAULT_GOAL})")
    parser.add_argument("--max-steps", type=int, default=300, help="step limit (default 300)")
    add_sink_args(parser)
    add_config_args(parser)
    parser.set_defaults(handler=main)


def main(args) -> int:
    config = resolve_run_config(args)
    run_args = argparse.Namespace(**vars(args), env="sim", agent=DEMO_AGENT, rooms=None,
                                  houses=None, assets=None, house_index=None, episodes=None,
                                  episode_id=None, goals=None, vlm="oracle", vlm_url=None,
                                  vlm_model=None, vlm_timeout=None, detector="gt",
                                  segmenter=None)
    outcome = run_from_args(run_args, config, run_name="demo")
    result = "found" if outcome.success else "did not find"
    print(f"demo: the {DEMO_AGENT} agent (VLM: the offline oracle stand-in) {result} the "
          f"{outcome.goal} in {outcome.steps} steps (SPL {outcome.spl or 0:.2f}).")
    if outcome.recording:
        print(f"open it with: rerun {outcome.recording}   (or: effinav replay "
              f"{outcome.recording} --serve)")
        print(f"where its choices lost most: effinav inspect {outcome.recording} --costliest 3")
    return exit_code(outcome)
