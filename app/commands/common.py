"""Argument helpers shared by several subcommands."""

from __future__ import annotations

import argparse


def add_parser(sub, name: str, help_text: str, example: str) -> argparse.ArgumentParser:
    """A subcommand parser whose --help ends with a runnable example."""
    return sub.add_parser(
        name,
        help=help_text,
        description=help_text,
        epilog=f"example:\n  {example}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def add_config_args(parser: argparse.ArgumentParser) -> None:
    """--config FILE.yaml and repeatable --set section.key=value."""
    parser.add_argument("--config", metavar="FILE.yaml", help="configuration file (YAML)")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override one setting, e.g. --set sim.hfov_deg=79 (repeatable)",
    )
