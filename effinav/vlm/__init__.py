"""VLM backends, prompt templates and answer parsing: the agent's window onto the model.

``make_vlm("openai" | "transformers" | "replay:FILE" | ...)`` builds a backend; ``ask_choice``
and ``ask_yes_no`` run the paper's ask -> summarise -> parse protocol and return a
``VQAExchange`` for the StepTrace.
"""

from effinav.vlm.base import VLM, RetryableVLMError, VLMAnswer, VLMError, VQAExchange
from effinav.vlm.factory import available_backends, make_vlm, register_backend
from effinav.vlm.parsing import parse_choice, parse_yes_no
from effinav.vlm.prompts import PromptError, load_prompt, render
from effinav.vlm.vqa import ask_choice, ask_text, ask_yes_no

__all__ = [
    "VLM",
    "VLMAnswer",
    "VLMError",
    "RetryableVLMError",
    "VQAExchange",
    "PromptError",
    "ask_choice",
    "ask_text",
    "ask_yes_no",
    "available_backends",
    "load_prompt",
    "make_vlm",
    "parse_choice",
    "parse_yes_no",
    "register_backend",
    "render",
]
