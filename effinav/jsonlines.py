"""Reading JSON-lines files (ProcTHOR houses, replay answers) with errors that name the line."""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from pathlib import Path


def json_lines(lines: Iterable[str], path: Path) -> Iterator[tuple[int, object]]:
    """(line number from 1, parsed value) for each non-blank line. A line that is not JSON is
    a ValueError naming ``path`` and the line; a file that is not UTF-8 text, one naming
    ``path``."""
    try:
        for number, line in enumerate(lines, start=1):
            if not line.strip():
                continue
            try:
                value = json.loads(line)
            except json.JSONDecodeError as error:
                raise ValueError(f"{path}:{number}: not valid JSON ({error.msg})") from None
            yield number, value
    except UnicodeDecodeError as error:  # decoded a buffer at a time: no reliable line number
        raise ValueError(f"{path}: not UTF-8 text ({error})") from None
