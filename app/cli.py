"""The ``effinav`` command: one console script, one subcommand per tool.

Each subcommand lives in its own module under ``app/commands`` and exposes ``register`` (adds
its parser, with an example in the epilog) and ``main(args) -> int``. Errors the user can fix
(bad files, unknown names, bad config keys) are printed as one clear line, not a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from effinav.config import ConfigError
from effinav.episodes.scenes import SceneUnavailableError
from effinav.optional import DeviceUnavailableError, MissingExtraError
from effinav.vlm.prompts import PromptError

USER_ERRORS = (ConfigError, FileNotFoundError, ValueError, SceneUnavailableError, PromptError,
               MissingExtraError, DeviceUnavailableError)
"""Errors that mean "fix your input", printed as one line instead of a traceback."""

COMMANDS = ["demo", "run", "episodes", "bench", "config", "inspect", "compare", "replay", "eval",
            "live", "whatif"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="effinav",
        description="Training-free VLM object-goal navigation, and its Rerun debugger.",
        epilog="example: effinav demo   (then: rerun recordings/<file>.rrd)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMANDS:
        module = importlib.import_module(f"app.commands.{name}")
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code = int(args.handler(args) or 0)
        sys.stdout.flush()  # here, so that a closed pipe is caught below rather than at exit
        return code
    except USER_ERRORS as exc:
        print(f"effinav {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"effinav {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (``effinav episodes info F | head -1``): nothing is wrong, and
        # Python's flush of stdout at exit must not raise again, so stdout goes to devnull.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


def _one_line(exc: Exception) -> str:
    """The error as the user should read it. A FileNotFoundError raised by ``open`` itself reads
    "[Errno 2] No such file or directory: 'x'"; it becomes "no file at x". Our own messages
    (which carry no errno) are kept as they are."""
    if isinstance(exc, FileNotFoundError) and exc.errno is not None and exc.filename:
        return f"no file at {exc.filename}"
    return str(exc)


def console() -> None:
    """The console script: ``main``, then exit with its code. A process holding a recording
    whose writer died exits at once, its output flushed, skipping Python's teardown: that
    would drop the stream, which can wait forever on the dead writer."""
    code = main()
    from app.logger import holds_cut_short_recordings

    if holds_cut_short_recordings():
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    console()
