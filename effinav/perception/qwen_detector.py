"""The goal detector of the paper's finalisation: Qwen2.5-VL grounding through any VLM backend.

The RGB frame goes to the VLM with the ``detect`` prompt (prompts/detect.txt, field ``goal``),
the prompt the Qwen team recommends, and the answer is a JSON list of
``{"bbox_2d": [x1, y1, x2, y2], "label": "..."}``.

**Coordinates.** Qwen2.5-VL does not see the image it is sent: its processor resizes it so that
both sides are multiples of 28 px (14 px patches merged 2 x 2) and the pixel count lies in
``[min_pixels, max_pixels]`` (:func:`smart_resize`), and the model answers in *absolute pixels
of that resized image*. The detector computes the same size from the sent image and scales
the boxes back to the frame: a 640 x 480 frame is seen as 644 x 476, so x is multiplied by
640 / 644 and y by 480 / 476. The defaults are those of Qwen2.5-VL's released processor
configuration (min 3136, max 12845056 pixels); a server started with other limits needs the
same limits here. Models that answer on a 0..1000 grid instead (Qwen2-VL, Qwen3-VL) are read
with ``coordinates="norm1000"``.

**Parsing.** Model answers come fenced in ```json blocks, as one object instead of a list,
with prose around them, with single quotes, with numbers as strings, or cut off mid-object.
So the answer is scanned for objects holding a ``bbox_2d`` (or ``bbox``) of four numbers
rather than parsed as strict JSON; anything else in the answer is ignored, and an answer with
no readable box gives no detections, never an exception. Boxes are normalised (x2 < x1
swapped), clipped to the frame, and dropped when nothing of them is left. A label naming
another category is kept as it is: whether a "sofa" box can be the goal "bed" is the agent's
decision (the paper's Category Mismatch), not the parser's. A box without a label gets the goal.

The question and answer are kept in ``last_exchange`` (a VQAExchange, module ``detect``) for
the agent's StepTrace.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import cv2
import numpy as np

from effinav.perception.segmenter import Segmenter
from effinav.trace import Detection
from effinav.types import Observation
from effinav.vlm.base import VLM, VQAExchange
from effinav.vlm.prompts import render
from effinav.vlm.vqa import ask_text

QWEN_PATCH_FACTOR = 28
"""Side multiple of Qwen2.5-VL's resized images: 14 px patches, merged 2 x 2."""
QWEN_MIN_PIXELS = 56 * 56
"""Qwen2.5-VL's processor default ``min_pixels``."""
QWEN_MAX_PIXELS = 16384 * 28 * 28
"""``max_pixels`` of the released Qwen2.5-VL processor configuration (12845056)."""

COORDINATE_FRAMES = ("resized", "norm1000")
"""``resized``: absolute pixels of the smart-resized image (Qwen2.5-VL); ``norm1000``: a
0..1000 grid over the image (Qwen2-VL, Qwen3-VL)."""


def smart_resize(
    height: int, width: int, factor: int = QWEN_PATCH_FACTOR,
    min_pixels: int = QWEN_MIN_PIXELS, max_pixels: int = QWEN_MAX_PIXELS,
) -> tuple[int, int]:
    """The (height, width) Qwen's processor resizes an image to: each side rounded to a
    multiple of ``factor``, then scaled (keeping the aspect) into ``[min_pixels, max_pixels]``.
    The rule of transformers' Qwen2-VL image processor, which vLLM and SGLang servers run."""
    if min(height, width) <= 0:
        raise ValueError(f"image size must be positive, got {height} x {width}")
    if max(height, width) / min(height, width) > 200:
        raise ValueError(f"Qwen cannot take an aspect ratio above 200, got {height} x {width}")
    h_bar = round(height / factor) * factor
    w_bar = round(width / factor) * factor
    if h_bar * w_bar > max_pixels:
        beta = math.sqrt(height * width / max_pixels)
        h_bar = max(factor, math.floor(height / beta / factor) * factor)
        w_bar = max(factor, math.floor(width / beta / factor) * factor)
    elif h_bar * w_bar < min_pixels:
        beta = math.sqrt(min_pixels / (height * width))
        h_bar = math.ceil(height * beta / factor) * factor
        w_bar = math.ceil(width * beta / factor) * factor
    return h_bar, w_bar


_OBJECT = re.compile(r"\{[^{}]*\}")
_BOX = re.compile(r"""["']?\bbbox(?:_2d)?["']?\s*:\s*["']?\[([^\[\]]*)\]""", re.IGNORECASE)
_LABEL = re.compile(r"""["']?\blabel["']?\s*:\s*(?:"([^"]*)"|'([^']*)')""", re.IGNORECASE)
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def parse_grounding(text: str) -> list[tuple[tuple[float, float, float, float], str | None]]:
    """The ``(box, label)`` pairs of a grounding answer, in answer order, coordinates as the
    model wrote them; label None when the object has none. Objects whose box is not four
    numbers are skipped. An answer cut off inside its last object still yields that object's
    box when the box itself is complete."""
    found, end = [], 0
    for match in _OBJECT.finditer(text):
        item = _read_item(match.group(0))
        if item is not None:
            found.append(item)
        end = match.end()
    # After the last complete object an answer may be cut off inside another: there each box
    # key starts an item that runs to the next one, and a label is looked for inside it.
    tail = text[end:]
    starts = [m.start() for m in _BOX.finditer(tail)] + [len(tail)]
    items = (_read_item(tail[a:b]) for a, b in zip(starts, starts[1:], strict=False))
    return found + [item for item in items if item is not None]


def _read_item(chunk: str) -> tuple[tuple[float, float, float, float], str | None] | None:
    box = _BOX.search(chunk)
    if box is None:
        return None
    numbers = _NUMBER.findall(box.group(1))
    if len(numbers) != 4:
        return None
    x1, y1, x2, y2 = (float(n) for n in numbers)
    if not all(math.isfinite(v) for v in (x1, y1, x2, y2)):
        return None
    label = _LABEL.search(chunk)
    name = None if label is None else next(g for g in label.groups() if g is not None).strip()
    return (x1, y1, x2, y2), name or None


def frame_box(
    box: tuple[float, float, float, float], scale: tuple[float, float], width: int, height: int
) -> tuple[float, float, float, float] | None:
    """A model box in frame pixels: scaled by ``(sx, sy)``, corners ordered, clipped to the
    ``width`` x ``height`` frame; None when it has no area left."""
    sx, sy = scale
    x0, x1 = sorted((box[0] * sx, box[2] * sx))
    y0, y1 = sorted((box[1] * sy, box[3] * sy))
    x0, x1 = min(max(x0, 0.0), width), min(max(x1, 0.0), width)
    y0, y1 = min(max(y0, 0.0), height), min(max(y1, 0.0), height)
    if x1 <= x0 or y1 <= y0:
        return None
    return (x0, y0, x1, y1)


def check_detect_prompt(prompt_name: str = "detect", prompts_dir: str | Path | None = None):
    """Render the grounding template as ``detect`` does (a ``goal`` only): a PromptError
    before any run when it is missing or needs another field, not at the first frame."""
    render(prompt_name, prompts_dir, goal="object")


class VLMDetector:
    """``detect(observation, goal) -> list[Detection]`` by asking a VLM to ground the goal.

    Works with any backend (OpenAI-compatible server, local transformers, replay), since the
    question is one image and one prompt. Detections carry the model's label, score 1.0 (the
    model gives none) and, when a ``segmenter`` is given, the object's mask cut with the box as
    prompt; without one ``mask`` stays None.
    """

    def __init__(
        self,
        vlm: VLM,
        segmenter: Segmenter | None = None,
        prompts_dir: str | Path | None = None,
        max_side: int | None = None,
        *,
        coordinates: str = "resized",
        min_pixels: int = QWEN_MIN_PIXELS,
        max_pixels: int = QWEN_MAX_PIXELS,
        prompt_name: str = "detect",
    ) -> None:
        """``max_side``: frames whose longer side exceeds it are shrunk to it before sending
        (fewer image tokens, a faster answer; smaller frames are sent as they are). ``coordinates``
        is one of :data:`COORDINATE_FRAMES`; ``min_pixels`` / ``max_pixels`` must match the
        server's processor; ``prompt_name`` picks another template with a ``goal`` field."""
        if coordinates not in COORDINATE_FRAMES:
            raise ValueError(f"coordinates must be one of {COORDINATE_FRAMES}, got {coordinates!r}")
        if max_side is not None and max_side < QWEN_PATCH_FACTOR:
            raise ValueError(f"max_side must be at least {QWEN_PATCH_FACTOR} px, got {max_side}")
        self.vlm = vlm
        self.segmenter = segmenter
        self.prompts_dir = prompts_dir
        self.max_side = max_side
        self.coordinates = coordinates
        self.min_pixels = min_pixels
        self.max_pixels = max_pixels
        self.prompt_name = prompt_name
        check_detect_prompt(prompt_name, prompts_dir)
        self.last_exchange: VQAExchange | None = None
        """The question and raw answer of the latest :meth:`detect` call."""

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(vlm={self.vlm!r}, segmenter={self.segmenter!r}, "
                f"max_side={self.max_side}, coordinates={self.coordinates!r})")

    def detect(self, observation: Observation, goal: str) -> list[Detection]:
        rgb = observation.rgb
        height, width = rgb.shape[:2]
        image = self.image_to_send(rgb)
        prompt = render(self.prompt_name, self.prompts_dir, goal=goal)
        exchange = self.last_exchange = ask_text(self.vlm, [image], prompt, module="detect")
        if exchange.error is not None:
            return []
        scale = self.scale_to_frame(image.shape[0], image.shape[1], height, width)
        parsed = parse_grounding(exchange.raw_answer)
        detections = []
        for raw_box, label in parsed:
            box = frame_box(raw_box, scale, width, height)
            if box is None:
                continue
            mask = None if self.segmenter is None else self.segmenter.segment(observation, box)
            detections.append(Detection(box, label or goal, 1.0, mask=mask))
        dropped = len(parsed) - len(detections)
        exchange.reason = f"{len(detections)} box(es) read" + (
            f", {dropped} dropped (no area inside the frame)" if dropped else "")
        if not parsed and not _is_empty_list(exchange.raw_answer):
            exchange.anomalies.append(
                f"detection answer has no readable bbox_2d box: {exchange.raw_answer.strip()!r}"
            )
        return detections

    def image_to_send(self, rgb: np.ndarray) -> np.ndarray:
        """The frame itself, or shrunk so that its longer side is ``max_side``."""
        height, width = rgb.shape[:2]
        if self.max_side is None or max(height, width) <= self.max_side:
            return rgb
        s = self.max_side / max(height, width)
        size = (max(1, round(width * s)), max(1, round(height * s)))
        return cv2.resize(rgb, size, interpolation=cv2.INTER_AREA)

    def scale_to_frame(
        self, sent_height: int, sent_width: int, height: int, width: int
    ) -> tuple[float, float]:
        """(sx, sy) that take the model's coordinates to frame pixels. The sent image covers the
        whole frame, so only the size the model saw matters, not how it got there."""
        if self.coordinates == "norm1000":
            return width / 1000.0, height / 1000.0
        seen_h, seen_w = smart_resize(sent_height, sent_width, min_pixels=self.min_pixels,
                                      max_pixels=self.max_pixels)
        return width / seen_w, height / seen_h


def _is_empty_list(answer: str) -> bool:
    """``[]``, possibly fenced: the prompt's reply for "no goal in the image"."""
    return re.sub(r"```(?:json)?|\s", "", answer) == "[]"
