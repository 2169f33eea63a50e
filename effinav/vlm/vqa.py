"""Ask a question, summarise the answer, read a decision: the paper's VQA protocol.

Module a asks which numbered area to reach and module b whether the coloured map area is worth
it. Both answers come as free text, so (as in the paper) a second, text-only question asks the
VLM to summarise its answer into a bare number or yes / no; only a valid value is accepted, an
anomaly is retried a bounded number of times, and after that the decision is "none", which the
agent meets with its fallback. Every exchange is kept as a :class:`VQAExchange` so the app can
show exactly what the VLM saw and said.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from effinav.vlm.base import VLM, VQAExchange
from effinav.vlm.parsing import parse_choice, parse_yes_no
from effinav.vlm.prompts import render


def ask_text(vlm: VLM, images: list[np.ndarray], prompt: str, module: str) -> VQAExchange:
    """One question, answer kept raw and unjudged (the detector parses its own ``bbox_2d``)."""
    exchange = VQAExchange(module, prompt, list(images))
    answer = vlm.ask(images, prompt)
    exchange.add_answer(answer)
    exchange.raw_answer, exchange.error = answer.text, answer.error
    if not answer.ok:
        exchange.accepted, exchange.reason = False, f"VLM failed: {answer.error}"
    return exchange


class TemplateProbe(VLM):
    """A VLM that answers "1" at once, for driving a decision's questions through every
    template they render before any run: a missing template, or one that needs a field the
    caller does not give, then fails at start-up rather than at the first decision (after
    the initial spin, or in every episode of an evaluation)."""

    name = "template probe"

    def __init__(self) -> None:
        super().__init__(None, max_retries=0)

    def _answer(self, images: list[np.ndarray], prompt: str) -> str:
        return "1"


def ask_choice(
    vlm: VLM,
    images: list[np.ndarray],
    goal: str,
    num_options: int,
    *,
    max_attempts: int = 3,
    module: str = "ego",
    prompt_name: str = "ego_select",
    summary_name: str = "summarise_number",
    prompts_dir: str | Path | None = None,
    **fields: object,
) -> VQAExchange:
    """Module a: which of the ``num_options`` numbered areas leads to ``goal``?

    ``parsed`` is the option number (1-based) when ``accepted``. Extra ``fields`` are offered to
    both templates.
    """
    if num_options < 1:
        raise ValueError(f"ask_choice needs at least one option, got num_options={num_options}")
    fields = {"goal": goal, "num_options": num_options, **fields}
    exchange = _ask_and_summarise(
        vlm, images, module, render(prompt_name, prompts_dir, **fields), summary_name,
        lambda text: parse_choice(text, num_options), f"an area number in 1..{num_options}",
        fields, max_attempts, prompts_dir,
    )
    exchange.options = num_options
    return exchange


def ask_yes_no(
    vlm: VLM,
    images: list[np.ndarray],
    goal: str,
    *,
    max_attempts: int = 3,
    module: str = "check",
    prompt_name: str = "global_check",
    summary_name: str = "summarise_yes_no",
    prompts_dir: str | Path | None = None,
    **fields: object,
) -> VQAExchange:
    """Module b: is the coloured area a good option to find ``goal``?

    ``parsed`` is True (yes) or False (no) when ``accepted``.
    """
    fields = {"goal": goal, **fields}
    return _ask_and_summarise(
        vlm, images, module, render(prompt_name, prompts_dir, **fields), summary_name,
        parse_yes_no, "yes or no", fields, max_attempts, prompts_dir,
    )


def _ask_and_summarise(
    vlm: VLM,
    images: list[np.ndarray],
    module: str,
    prompt: str,
    summary_name: str,
    parse: Callable[[str], int | bool | None],
    expected: str,
    fields: dict[str, object],
    max_attempts: int,
    prompts_dir: str | Path | None,
) -> VQAExchange:
    """Free-text question, then a text-only summary question, parsed; retried on anomalies."""
    if max_attempts < 1:
        raise ValueError(f"max_attempts must be at least 1, got {max_attempts}")
    exchange = VQAExchange(module, prompt, list(images))
    for attempt in range(1, max_attempts + 1):
        if attempt > 1:
            exchange.retries += 1
        answer = vlm.ask(images, prompt)
        exchange.add_answer(answer)
        exchange.raw_answer = answer.text
        if answer.ok:
            summary_fields = {**fields, "answer": answer.text.strip(), "question": prompt}
            exchange.summary_prompt = render(summary_name, prompts_dir, **summary_fields)
            answer = vlm.ask([], exchange.summary_prompt)  # from here on: the summary
            exchange.add_answer(answer)
            exchange.summary_answer = answer.text
        if not answer.ok:
            # The backend already retried what was worth retrying: asking again only costs time.
            exchange.accepted, exchange.error = False, answer.error
            exchange.reason = f"VLM failed: {answer.error}"
            return exchange
        value = parse(answer.text)
        if value is not None:
            exchange.parsed, exchange.accepted = value, True
            exchange.reason = f"attempt {attempt}: summary {answer.text.strip()!r} read as {value}"
            return exchange
        exchange.anomalies.append(
            f"attempt {attempt}: summary {answer.text.strip()!r} is not {expected}"
        )
    exchange.accepted = False
    exchange.reason = f"no {expected} after {max_attempts} attempt(s): no decision"
    return exchange
