"""A recording's VLM replies as a replay file: ask a recorded run again, with one answer changed.

To find out what a decision cost, run the episode again with that one answer otherwise:

    effinav inspect A.rrd --answers answers.jsonl     # every reply, in the order asked
    (edit the line of the step to change)
    effinav run ... --vlm replay:answers.jsonl --out B.rrd   # the same episode, same flags
    effinav compare A.rrd B.rrd                        # the first step where they part

Unchanged, the file drives the same run again step for step: each question takes the next
line, and a question that got no answer is an ``{"error": ...}`` line that fails again. Each
line also names the step, the module and which of the exchange's replies it is (other keys are
ignored by the replay backend), so the line to edit is easy to find.
"""

from __future__ import annotations

import json
from pathlib import Path

from app.commands.common import require_writable_file


def replay_lines(exchanges: list[dict], source: str) -> list[dict]:
    """One replay line per reply of every exchange, in the order asked; a ValueError when an
    exchange was recorded before its replies were (an older recording)."""
    lines = []
    for exchange in exchanges:
        replies = exchange.get("replies")
        if replies is None:
            raise ValueError(f"{source} was recorded before effinav kept every VLM reply (the "
                             f"exchange at step {exchange['step']} has none): record the run "
                             "again to replay it")
        for index, reply in enumerate(replies, 1):
            lines.append({**reply, "step": exchange["step"], "module": exchange["module"],
                          "reply": f"{index}/{len(replies)}"})
    return lines


def write_answer_file(exchanges: list[dict], path: Path, source: str) -> int:
    """Write the replay file of ``exchanges``; the number of lines written."""
    lines = replay_lines(exchanges, source)
    require_writable_file(path, "--answers")
    path.write_text("".join(json.dumps(line) + "\n" for line in lines), encoding="utf-8")
    return len(lines)
