"""Scripted answers from a file, in order: for tests, demos and re-running a recorded episode.

The file is JSON lines, one ``{"answer": "..."}`` per line (other keys, such as a note saying
which question the line is meant for, are ignored; blank lines are skipped). Each question,
whatever it is, takes the next line, so a module-a decision (question + summary) takes two.
When the lines run out every further answer carries an error, and the agent falls back to
frontier exploration exactly as it would with a dead server.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from effinav.jsonlines import json_lines
from effinav.vlm.base import VLM, VLMError


def read_replay_file(path: str | Path) -> list[str]:
    """The answers of a replay file, or a ValueError naming the first bad line."""
    path = Path(path)
    answers = []
    with path.open(encoding="utf-8") as lines:
        for number, record in json_lines(lines, path):
            if not isinstance(record, dict) or not isinstance(record.get("answer"), str):
                raise ValueError(
                    f'{path}:{number}: expected an object like {{"answer": "..."}}, '
                    f"got {json.dumps(record)[:200]}"
                )
            answers.append(record["answer"])
    return answers


class ReplayVLM(VLM):
    """Answers each question with the next line of a replay file, ignoring images and prompt."""

    name = "replay"

    def __init__(self, path: str | Path) -> None:
        super().__init__(timeout_s=None, max_retries=0)
        self.path = Path(path)
        self.answers = read_replay_file(self.path)
        self.used = 0
        """How many answers have been handed out."""

    def __repr__(self) -> str:
        used = f"{self.used}/{len(self.answers)}"
        return f"{type(self).__name__}(path={str(self.path)!r}, used={used})"

    def _answer(self, images: list[np.ndarray], prompt: str) -> str:
        if self.used >= len(self.answers):
            raise VLMError(f"replay file exhausted after {len(self.answers)} answers ({self.path})")
        self.used += 1
        return self.answers[self.used - 1]
