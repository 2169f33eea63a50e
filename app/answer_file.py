"""A recording's VLM replies as a replay file: ask a recorded run again, with one answer changed.

To find out what a decision cost, run the episode again with that one answer otherwise:

    effinav inspect A.rrd --answers answers.jsonl     # every reply, in the order asked
    (edit the line of the step to change)
    effinav run ... --vlm replay:answers.jsonl --out B.rrd   # the same episode, same flags
    effinav compare A.rrd B.rrd                        # the first step where they part

(``inspect`` prints that ``run`` command, the recording's own: app.rerun_command.)

Unchanged, the file drives the same run again step for step: each question takes the next
line, and a question that got no answer is an ``{"error": ...}`` line that fails again. Each
line also names the step, the module and which of the exchange's replies it is (other keys are
ignored by the replay backend), so the line to edit is easy to find.

``--change N=ANSWER`` does the edit: exchange N (as ``effinav inspect`` numbers them) answers
ANSWER, and the file ends there, since after a changed answer the run asks other questions
than the recorded ones; ``--vlm-then`` with the recording's backend answers from there on, so
the two runs differ by that one answer only.
"""

from __future__ import annotations

import json
from pathlib import Path

from app.commands.common import require_writable_file
from effinav.vlm.factory import backend_name
from effinav.vlm.parsing import parse_choice, parse_yes_no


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
        lines += _labelled(exchange, replies)
    return lines


def _labelled(exchange: dict, replies: list[dict], **extra) -> list[dict]:
    """``replies`` as replay lines, each naming the exchange's step and module and which of
    its replies it is (``1/2``, ``2/2``), plus ``extra``; the replay backend ignores them."""
    return [{**reply, "step": exchange["step"], "module": exchange["module"],
             "reply": f"{index}/{len(replies)}", **extra}
            for index, reply in enumerate(replies, 1)]


def parse_change(text: str) -> tuple[int, str]:
    """``--change N=ANSWER``: the exchange's number and the answer to give it."""
    number, sep, answer = text.partition("=")
    if not sep or not number.strip().isdigit() or int(number) < 1 or not answer.strip():
        raise ValueError(f"--change wants N=ANSWER, N the number effinav inspect lists the "
                         f"exchange by (--change 2=yes, --change 1=3), got {text!r}")
    return int(number), answer.strip()


def changed_replies(exchange: dict, answer: str) -> list[dict]:
    """The replies that make ``exchange`` decide ``answer``: a decision's question and its
    summary both get it (so the summary reads it as it stands), a grounding question gets it
    as its raw answer; a ValueError for an answer the decision could not read."""
    module, number = exchange["module"], exchange["number"]
    where = f"--change {number}={answer}: exchange {number} (step {exchange['step']})"
    if module == "detect":
        return [{"answer": answer}]
    if module == "check":
        if parse_yes_no(answer) is None:
            raise ValueError(f"{where} is module b's check; {answer!r} reads as neither yes "
                             "nor no")
    elif module == "ego":
        options = exchange.get("options")
        if options is None:
            raise ValueError(f"{where} was recorded before effinav kept how many areas module "
                             "a offered: record the run again to change it")
        if parse_choice(answer, options) is None:
            raise ValueError(f"{where} is module a's choice among areas 1 to {options}; "
                             f"{answer!r} picks none of them")
    else:
        raise ValueError(f"{where} is of module {module!r}, whose answers cannot be changed")
    return [{"answer": answer}, {"answer": answer}]


def changed_lines(exchanges: list[dict], number: int, answer: str, source: str) -> list[dict]:
    """The replay lines up to exchange ``number``, which answers ``answer``; none after it."""
    if number > len(exchanges):
        raise ValueError(f"--change {number}={answer}: {source} holds {len(exchanges)} VLM "
                         "exchange(s); effinav inspect lists them by number")
    exchange = exchanges[number - 1]
    replies = changed_replies(exchange, answer)
    return replay_lines(exchanges[:number - 1], source) + _labelled(exchange, replies,
                                                                    changed=True)


def write_answer_file(exchanges: list[dict], path: Path, source: str,
                      change: tuple[int, str] | None = None) -> dict:
    """Write the replay file of ``exchanges``, or with ``change`` = (number, answer) the one
    that changes that exchange and ends there; what was written, for inspect's report."""
    if change is None:
        lines = replay_lines(exchanges, source)
    else:
        lines = changed_lines(exchanges, *change, source)
    require_writable_file(path, "--answers")
    path.write_text("".join(json.dumps(line) + "\n" for line in lines), encoding="utf-8")
    written = {"file": str(path), "lines": len(lines)}
    if change is not None:
        exchange = exchanges[change[0] - 1]
        written["changed"] = {"number": change[0], "step": exchange["step"],
                              "module": exchange["module"], "answer": change[1],
                              "recorded": exchange.get("summary_answer")
                              if exchange["module"] != "detect" else exchange.get("raw_answer")}
    return written


def hand_over_spec(asked: dict | None) -> str | None:
    """The ``--vlm-then`` that answers as the recorded run was answered: the recording's own
    ``--vlm-then``, else its ``--vlm`` (unless that was a replay); None when the recording
    does not say (made before it kept which VLM answered, or a replay that handed over to
    nothing)."""
    if not asked:
        return None
    if asked.get("vlm_then"):
        return asked["vlm_then"]
    vlm = asked.get("vlm")
    return vlm if vlm and backend_name(vlm) != "replay" else None
