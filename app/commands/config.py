"""``effinav config``: print the resolved configuration with a line of help per key."""

from __future__ import annotations

import json

from app.commands.common import add_config_args, add_parser
from effinav.config import describe, resolve, to_dict
from effinav.settings import RunConfig


def register(sub) -> None:
    parser = add_parser(
        sub, "config", "Show every setting, its value and what it does.",
        "effinav config --set sim.hfov_deg=79 --json",
    )
    add_config_args(parser)
    parser.add_argument("--json", action="store_true", help="print the resolved config as JSON")
    parser.set_defaults(handler=main)


def main(args) -> int:
    config = resolve(RunConfig(), args.config, args.overrides)
    if args.json:
        print(json.dumps(to_dict(config)))
        return 0
    for key, value, doc in describe(config):
        print(f"{key} = {value!r}\n    {doc}")
    return 0
