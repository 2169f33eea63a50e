"""Argument helpers shared by several subcommands."""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

DEFAULT_GOAL = "bed"
DEFAULT_CAMERA_HEIGHT = 0.88
"""Metres above the floor of the Kinect on the Go2 (and of the simulator's camera), for real
frames when ``--camera-height`` is not given."""


def given_goal(text: str | None) -> str:
    """The ``--goal`` text, stripped; ``DEFAULT_GOAL`` when the flag was not given. Given but
    empty is an error rather than the default: ``--goal "$GOAL"`` with the variable unset is
    a mistake a silent "bed" would hide."""
    text = DEFAULT_GOAL if text is None else text.strip()
    if not text:
        raise ValueError(f"--goal is empty; name a category, e.g. {DEFAULT_GOAL}")
    return text


def recording_text(path: str | None) -> str:
    """Where the run's recording went, for the closing line: ``recording PATH``, or that no
    file was written (``--no-save``, or only streamed to a viewer with --connect/--serve)."""
    return f"recording {path}" if path else "no recording file"


def given_seed(args: argparse.Namespace) -> int:
    """``--seed``, 0 when not given. Its default is None so that a seed given where nothing
    is drawn (a stored episode, a Kinect clip, a non-random agent in eval) can be refused."""
    seed = getattr(args, "seed", None)
    return 0 if seed is None else seed


def rounded(value: float | None, digits: int) -> str:
    """A number as people read it in a closing line (SPL 0.153, not 0.15314534224043494);
    ``none`` for a value not known. ``--json`` output keeps the full values."""
    return "none" if value is None else f"{value:.{digits}f}"


def comma_names(text: str, flag: str) -> list[str]:
    """``a, b,c`` as ``["a", "b", "c"]``; an empty name is a ValueError naming ``flag`` and
    the item, not a skipped item (``bed,,sofa``) or an "unknown category ''"."""
    names = [name.strip() for name in text.split(",")]
    if "" in names:
        raise ValueError(f"{flag} {text!r} has an empty name (item {names.index('') + 1}); "
                         "give comma-separated categories, e.g. bed,toilet")
    return names


def int_at_least(minimum: int):
    """An argparse ``type``: an integer no smaller than ``minimum``. A smaller one is
    argparse's one-line usage error naming the flag, not a failure deep in a seeded
    generator ("expected non-negative integer") or an empty result."""
    def integer(text: str) -> int:
        value = int(text)  # not an integer: argparse says "invalid integer value"
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}, got {value}")
        return value

    return integer


def int_from_to(low: int, high: int):
    """An argparse ``type``: an integer in ``[low, high]``, refused with the flag's name (the
    library's own check named its parameter, ``num_rooms``, not ``--rooms``)."""
    def integer(text: str) -> int:
        value = int(text)  # not an integer: argparse says "invalid integer value"
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be from {low} to {high}, got {value}")
        return value

    return integer


def float_at_least(minimum: float):
    """An argparse ``type``: a number no smaller than ``minimum``, so the message names the
    flag, not a parameter inside the library."""
    def number(text: str) -> float:
        value = _number(text)
        if not value >= minimum:  # NaN too
            raise argparse.ArgumentTypeError(f"must be at least {minimum:g}, got {text}")
        return value

    return number


def positive_float(text: str) -> float:
    """An argparse ``type``: a number above 0 (``--vlm-timeout -1`` was taken, and ignored by
    backends without a timeout)."""
    value = _number(text)
    if not value > 0:  # NaN too
        raise argparse.ArgumentTypeError(f"must be above 0, got {text}")
    return value


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None


def require_writable_file(path: Path, flag: str = "--out") -> None:
    """A ValueError naming ``flag`` when ``path`` is a folder or its folder cannot take a
    file; the folder is made if missing. Called before the work that fills the file (an
    episode draw of minutes), which used to end in a bare "[Errno 2]". Leaves no file."""
    if path.is_dir():
        raise ValueError(f"{flag} {path} is a folder; give the name of a file in it")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, prefix=".effinav-write-test-"):
            pass
    except OSError as exc:
        raise ValueError(f"{flag} {path}: cannot write there ({exc.strerror or exc})") from None


def make_folder(path: Path, flag: str) -> None:
    """``path`` made as a folder, or a ValueError naming ``flag`` (a file of that name, or
    nowhere to write) instead of an OSError traceback."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"{flag} {path}: cannot make that folder ({exc.strerror})") from None


def add_parser(sub, name: str, help_text: str, example: str) -> argparse.ArgumentParser:
    """A subcommand parser whose --help ends with a runnable example. Flags must be written
    whole: with abbreviations, ``effinav run --record all`` (eval's flag) was taken as
    ``--recording all``, a Kinect clip, and refused with a message about a flag never typed."""
    return sub.add_parser(
        name,
        help=help_text,
        description=help_text,
        epilog=f"example:\n  {example}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        allow_abbrev=False,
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


def add_run_output_args(parser: argparse.ArgumentParser) -> None:
    """--max-steps and --json, shared by the commands that run one episode."""
    parser.add_argument("--max-steps", type=int, default=None,
                        help="step limit (default episode.max_steps = 500)")
    parser.add_argument("--json", action="store_true", help="print a one-line JSON summary")


def resolve_run_config(args: argparse.Namespace):
    """The RunConfig from defaults, --config, --set and --max-steps, in that order."""
    from effinav.config import resolve
    from effinav.settings import RunConfig

    overrides = list(args.overrides)
    if getattr(args, "max_steps", None) is not None:
        overrides.append(f"episode.max_steps={args.max_steps}")
    return resolve(RunConfig(), args.config, overrides)


def cpu_cores() -> int:
    """CPU cores this process may use (the affinity mask where the OS has one): the default
    number of runs at a time of ``eval`` and ``whatif``."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1
