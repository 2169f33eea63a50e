"""Scripted answers from a file, in order: for tests, demos and re-running a recorded episode.

The file is JSON lines, one ``{"answer": "..."}`` per line, or ``{"error": "..."}`` for a
question that got no answer (a server that timed out, say); other keys, such as a note saying
which question the line is meant for, are ignored, and blank lines are skipped. Each question,
whatever it is, takes the next line, so a module-a decision (question + summary) takes two.
``effinav inspect REC --answers FILE`` writes such a file from a recording. When the lines run
out every further answer carries an error, and the agent falls back to frontier exploration
exactly as it would with a dead server; or, given a backend to hand over to (``then``), that
backend answers every further question, so a recorded run with one answer changed goes on with
the same decision maker after the change.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from effinav.jsonlines import json_lines
from effinav.vlm.base import VLM, VLMAnswer, VLMError


def read_replay_file(path: str | Path) -> list[dict]:
    """The lines of a replay file, each ``{"answer": text}`` or ``{"error": message}``, or a
    ValueError naming the first bad line."""
    path = Path(path)
    replies = []
    with path.open(encoding="utf-8") as lines:
        for number, record in json_lines(lines, path):
            kinds = [key for key in ("answer", "error")
                     if isinstance(record, dict) and isinstance(record.get(key), str)]
            if len(kinds) != 1:
                raise ValueError(
                    f'{path}:{number}: expected an object like {{"answer": "..."}} or '
                    f'{{"error": "..."}}, got {json.dumps(record)[:200]}'
                )
            replies.append({kinds[0]: record[kinds[0]]})
    return replies


class ReplayVLM(VLM):
    """Answers each question with the next line of a replay file, ignoring images and prompt."""

    name = "replay"

    def __init__(self, path: str | Path, then: VLM | None = None) -> None:
        super().__init__(timeout_s=None, max_retries=0)
        self.path = Path(path)
        self.replies = read_replay_file(self.path)
        self.used = 0
        """How many lines have been handed out."""
        self.then = then
        """The backend that answers once the lines run out (None: each question then fails)."""
        if then is not None and hasattr(then, "observe"):
            # The stand-in reads each question's ground truth through observe(); it must see
            # every one, the replayed ones too, to know the situation when it takes over.
            self.observe = then.observe

    def __repr__(self) -> str:
        used = f"{self.used}/{len(self.replies)}"
        then = f", then={self.then!r}" if self.then is not None else ""
        return f"{type(self).__name__}(path={str(self.path)!r}, used={used}{then})"

    def ask(self, images: list[np.ndarray], prompt: str) -> VLMAnswer:
        if self.then is not None:
            if self.used >= len(self.replies):
                return self.then.ask(images, prompt)
            self.then.answered_elsewhere(images, prompt)
        return super().ask(images, prompt)

    def _answer(self, images: list[np.ndarray], prompt: str) -> str:
        if self.used >= len(self.replies):
            raise VLMError(f"replay file exhausted after {len(self.replies)} answers ({self.path})")
        self.used += 1
        reply = self.replies[self.used - 1]
        if "error" in reply:
            raise VLMError(reply["error"])  # the recorded failure, once more
        return reply["answer"]
