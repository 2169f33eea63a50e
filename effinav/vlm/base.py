"""The VLM seam: ``ask(images, prompt) -> VLMAnswer``, the same for every backend, and the
``VQAExchange`` record of one decision question that the agent keeps in its StepTrace.

Retries, back-off and latency are handled here once, so that backends only say how to get one
answer and whether a failure is worth retrying. A VLM that fails never raises into the agent:
the answer carries an ``error`` and the caller falls back (frontier exploration), because a
navigation run should survive a flaky server.
"""

from __future__ import annotations

import abc
import time
from dataclasses import dataclass, field

import numpy as np


class VLMError(Exception):
    """A failure that asking again will not fix (bad request, missing model, replay exhausted)."""

    status: int | None = None
    """The HTTP status, when a server answered with an error one."""


class RetryableVLMError(VLMError):
    """A failure that may go away if asked again (timeout, connection refused, HTTP 5xx / 429)."""


@dataclass
class VLMAnswer:
    """One answer from a backend, with what it cost to get it."""

    text: str
    """The model's reply; empty when ``error`` is set."""
    latency_s: float
    """Wall-clock seconds spent in ``ask``, retries and back-off included."""
    retries: int = 0
    """How many times the question was sent again after a retryable failure."""
    error: str | None = None
    """Why no answer came back, or None on success."""

    @property
    def ok(self) -> bool:
        return self.error is None


class VLM(abc.ABC):
    """A vision-language model that answers one question about a few RGB images.

    Subclasses implement :meth:`_answer` and raise :class:`RetryableVLMError` or
    :class:`VLMError`; :meth:`ask` turns those into a :class:`VLMAnswer`.
    """

    name: str = "vlm"
    """Short backend name for logs (``openai``, ``transformers``, ``replay`` ...)."""

    def __init__(
        self, timeout_s: float | None = None, max_retries: int = 2, backoff_s: float = 0.5
    ) -> None:
        """``timeout_s`` bounds one attempt (None: no limit); after a retryable failure the
        question is sent again up to ``max_retries`` times, waiting ``backoff_s`` and then
        twice as long each time."""
        if timeout_s is not None and timeout_s <= 0:
            raise ValueError(f"VLM timeout must be positive seconds, got {timeout_s}")
        if max_retries < 0:
            raise ValueError(f"VLM max_retries must be >= 0, got {max_retries}")
        self.timeout_s = timeout_s
        self.max_retries = max_retries
        self.backoff_s = backoff_s

    @abc.abstractmethod
    def _answer(self, images: list[np.ndarray], prompt: str) -> str:
        """One attempt at an answer; raise RetryableVLMError / VLMError on failure."""

    def answered_elsewhere(self, images: list[np.ndarray], prompt: str) -> None:
        """A question of this episode was answered by another backend: a replay file, before
        it hands over to this one. Nothing to do for most backends; one whose answers depend
        on how many questions came before (the stand-in's error draws) counts it, so that a
        replay handing over part-way asks it as the recorded run did."""
        return None

    def ask(self, images: list[np.ndarray], prompt: str) -> VLMAnswer:
        """Ask ``prompt`` about ``images`` (RGB uint8, H x W x 3), retrying transient failures."""
        check_images(images)
        start = time.perf_counter()
        retries = 0
        while True:
            try:
                text = self._answer(images, prompt)
                return VLMAnswer(text, time.perf_counter() - start, retries)
            except RetryableVLMError as exc:
                if retries >= self.max_retries:
                    error = f"{exc} (gave up after {retries + 1} attempt(s))"
                    return VLMAnswer("", time.perf_counter() - start, retries, error)
                time.sleep(self.backoff_s * 2**retries)
                retries += 1
            except VLMError as exc:
                return VLMAnswer("", time.perf_counter() - start, retries, str(exc))


def check_images(images: list[np.ndarray]) -> None:
    """Reject anything but a list of RGB uint8 H x W x 3 arrays: a caller bug, not a VLM failure."""
    if not isinstance(images, (list, tuple)):
        raise TypeError(f"VLM images must be a list of arrays, got {type(images).__name__}")
    for index, image in enumerate(images):
        if not isinstance(image, np.ndarray) or image.dtype != np.uint8:
            kind = getattr(image, "dtype", type(image).__name__)
            raise TypeError(f"VLM image {index} must be a uint8 numpy array, got {kind}")
        if image.ndim != 3 or image.shape[2] != 3 or 0 in image.shape:
            raise ValueError(f"VLM image {index} must be H x W x 3 RGB, got shape {image.shape}")


@dataclass
class VQAExchange:
    """One question to the VLM and everything that came of it, for the StepTrace."""

    module: str
    """Which part of the agent asked: ``ego``, ``check``, ``detect`` ..."""
    prompt: str
    """The question exactly as sent."""
    images: list[np.ndarray]
    """The arrays sent with ``prompt``, the same objects, not copies (do not modify them); the
    summary question is text only."""
    raw_answer: str = ""
    """The free-text answer to ``prompt`` (of the last attempt)."""
    summary_prompt: str | None = None
    """The text-only follow-up that asked for a bare value (last attempt), if any."""
    summary_answer: str | None = None
    """The VLM's reply to ``summary_prompt``."""
    parsed: int | bool | None = None
    """The value read from the summary: an option number or True / False; None if none."""
    accepted: bool | None = None
    """True when a valid value was read, False when none came after every attempt (or the VLM
    failed), None when this exchange is not judged here (a raw detection answer)."""
    reason: str = ""
    """Why the exchange ended as it did, in words for the log."""
    retries: int = 0
    """Questions sent again: transport retries inside the backend plus re-asks after anomalies."""
    latency_s: float = 0.0
    """Seconds spent in the VLM over all questions of this exchange."""
    error: str | None = None
    """The backend's error when the VLM failed (no answer at all), else None."""
    anomalies: list[str] = field(default_factory=list)
    """One line per rejected attempt, each worth a WARN in the log."""
    candidate: int | None = None
    """The candidate area the exchange is about (module b), when the agent sets it."""
    options: int | None = None
    """How many numbered areas the question offered (module a); None for a yes/no or a
    grounding question. A changed answer (``effinav inspect --change``) is checked on it."""
    replies: list[dict] = field(default_factory=list)
    """Every reply to this exchange's questions in the order asked, each attempt's answer and
    summary: ``{"answer": text}``, or ``{"error": message}`` for a question that got none.
    These are the lines of a replay file (``--vlm replay:FILE``), so a recorded run can be
    asked again with the same answers, or with one of them changed (``effinav inspect
    --answers``)."""

    def add_answer(self, answer: VLMAnswer) -> None:
        """Keep one more reply, and count its latency and transport retries."""
        self.latency_s += answer.latency_s
        self.retries += answer.retries
        self.replies.append({"answer": answer.text} if answer.ok else {"error": answer.error})
