"""``results.jsonl``: one JSON line per finished episode, the single source of a run's truth.

Only the parent process writes it, one whole line per ``write`` call, flushed and fsync'd, so
a crash loses at most the episode being written. Such a crash can leave a torn last line
(no newline, or not JSON): ``load_results(repair=True)`` cuts it off, and the episode is
simply run again. An episode is keyed by ``(scene_id, episode_id)``: Habitat files reuse
episode ids across scenes.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

RESULTS_FILE = "results.jsonl"


def result_key(line: dict) -> tuple[str, str]:
    return (str(line["scene_id"]), str(line["episode_id"]))


def load_results(path, repair: bool = False) -> list[dict]:
    """The lines of a results file ([] when it does not exist).

    Only the text after the last newline can be torn (a line is written with its newline in
    one call): it is kept when it is a whole result that lost only its newline, else dropped;
    ``repair`` makes the file match (newline added, or the torn text cut off). A bad line
    before it, or the same episode twice, is damage this module never causes: ValueError.
    """
    path = Path(path)
    if not path.exists():
        return []
    data = path.read_bytes()
    body, _, tail = data.rpartition(b"\n")
    lines = [_parse(raw, path, number)
             for number, raw in enumerate(body.split(b"\n") if body else [], start=1)
             if raw.strip()]
    if tail.strip():
        try:
            lines.append(_parse(tail, path, 0))
            fix = b"\n"
        except ValueError:
            fix = None
        if repair:
            _repair(path, len(data) - len(tail), fix)
    _check_unique(path, lines)
    return lines


def _parse(raw: bytes, path: Path, number: int) -> dict:
    try:
        line = json.loads(raw)
        result_key(line)
    except (ValueError, KeyError, TypeError) as exc:
        why = f"no {exc.args[0]!r}" if isinstance(exc, KeyError) else str(exc)
        raise ValueError(f"{path}: line {number} is not a result line ({why}); a write cut "
                         "short leaves only text after the last newline, so this is other "
                         "damage: delete that line to run its episode again") from None
    return line


def _repair(path: Path, tail_start: int, fix: bytes | None) -> None:
    """End the file after its last whole line (adding ``fix``, the lost newline), durably."""
    with open(path, "r+b") as f:
        if fix is None:
            f.truncate(tail_start)
        else:
            f.seek(0, os.SEEK_END)
            f.write(fix)
        f.flush()
        os.fsync(f.fileno())


def _check_unique(path: Path, lines: list[dict]) -> None:
    seen: set[tuple[str, str]] = set()
    for line in lines:
        key = result_key(line)
        if key in seen:
            raise ValueError(f"{path}: episode {key[1]!r} of scene {key[0]!r} appears twice")
        seen.add(key)


class ResultsWriter:
    """Appends result lines durably; use as a context manager."""

    def __init__(self, path) -> None:
        self._file = open(Path(path), "a", encoding="utf-8")

    def write(self, line: dict) -> None:
        self._file.write(json.dumps(line, allow_nan=False) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> ResultsWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
