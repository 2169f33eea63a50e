"""Which VLM decisions mattered: each one answered otherwise, the episode run again, the
outcomes side by side.

``effinav inspect --change`` asks "what would this one answer have done?" for one answer the
user picks. This asks it of every decision of a recording in turn: module b's verdict flipped,
module a's pick replaced by each other area it offered. Each alternative is one run of the
recording's own command (app.rerun_command) asking a replay file that ends at the changed
answer, handed over to the backend the recording says answered it, so each run differs from
the recording by that one answer only (app.answer_file). The decisions whose alternatives
move SPL most are the ones to look at in the viewer.
"""

from __future__ import annotations

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from app.answer_file import write_answer_file
from app.rerun_command import asking_replay

DECISIONS = ("ego", "check")
"""The modules whose answers are decisions with a known set of alternatives."""


@dataclass(frozen=True)
class Alternative:
    """One decision answered otherwise."""

    number: int
    """The exchange, as ``effinav inspect`` numbers them."""
    step: int
    module: str
    recorded: object
    """What the recorded run decided there (an area number, True / False, None: none)."""
    answer: str
    """The answer given instead."""

    @property
    def name(self) -> str:
        return f"whatif-{self.number}-{self.answer}"


def alternatives(exchanges: list[dict], numbers: set[int] | None = None) -> list[Alternative]:
    """Every other answer of each decision (of the exchanges ``numbers`` when given): the
    opposite verdict of a check, each other offered area of a pick; an exchange that decided
    nothing gets every answer."""
    found = []
    for exchange in exchanges:
        if exchange["module"] not in DECISIONS or (numbers and exchange["number"] not in numbers):
            continue
        recorded = exchange.get("parsed")
        if exchange["module"] == "check":
            answers = [a for a in ("yes", "no") if {"yes": True, "no": False}[a] != recorded]
        else:
            options = exchange.get("options") or 0  # older recordings: nothing to offer
            answers = [str(k) for k in range(1, options + 1) if k != recorded]
        found += [Alternative(exchange["number"], exchange["step"], exchange["module"],
                              recorded, answer) for answer in answers]
    return found


def run_alternatives(exchanges: list[dict], chosen: list[Alternative], command: list[str],
                     then: str, folder: Path, source: str, workers: int = 1,
                     on_done=None) -> list[dict]:
    """Run each alternative (``workers`` at a time), writing its replay file and recording
    into ``folder``; one result per alternative, in the order given. ``on_done(result)`` is
    called as each finishes."""
    folder.mkdir(parents=True, exist_ok=True)

    def one(alternative: Alternative) -> dict:
        answers = folder / f"{alternative.name}.jsonl"
        write_answer_file(exchanges, answers, source, (alternative.number, alternative.answer))
        recording = folder / f"{alternative.name}.rrd"
        run = asking_replay(command, str(answers), then, str(recording)) + ["--json"]
        done = subprocess.run([sys.executable, "-m", "app.cli", *run[1:]],
                              capture_output=True, text=True)
        result = {"number": alternative.number, "step": alternative.step,
                  "module": alternative.module, "recorded": alternative.recorded,
                  "answer": alternative.answer, "recording": str(recording), "command": run}
        if done.returncode in (0, 1):  # 1: the recording was cut short, the run stands
            outcome = json.loads(done.stdout.strip().splitlines()[-1])
            result.update({key: outcome.get(key) for key in ("success", "spl", "steps")})
        else:
            result["error"] = (done.stderr.strip().splitlines() or ["no output"])[-1]
        if on_done is not None:
            on_done(result)
        return result

    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        return list(pool.map(one, chosen))
