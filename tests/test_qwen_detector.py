"""VLMDetector: Qwen2.5-VL grounding answers parsed, mapped back to the frame, and recorded."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_vlm_openai import FakeServer, completion

from effinav.perception.qwen_detector import (
    QWEN_MAX_PIXELS,
    VLMDetector,
    frame_box,
    parse_grounding,
    smart_resize,
)
from effinav.types import CameraIntrinsics, Observation, Pose
from effinav.vlm.base import VLM, VLMError
from effinav.vlm.openai_client import OpenAICompatibleVLM
from effinav.vlm.replay import ReplayVLM


class ScriptedVLM(VLM):
    """Answers every question with ``answer`` (or fails with ``error``) and keeps what it saw."""

    name = "scripted"

    def __init__(self, answer: str = "[]", error: str | None = None):
        super().__init__(max_retries=0)
        self.answer, self.error = answer, error
        self.seen: list[tuple[list[np.ndarray], str]] = []

    def _answer(self, images, prompt):
        self.seen.append((images, prompt))
        if self.error:
            raise VLMError(self.error)
        return self.answer


def observation(width: int = 640, height: int = 480) -> Observation:
    rgb = np.random.default_rng(0).integers(0, 256, (height, width, 3), dtype=np.uint8)
    depth = np.full((height, width), 2.0, dtype=np.float32)
    return Observation(rgb, depth, Pose(0, 0, 0), CameraIntrinsics.from_hfov(width, height, 90))


def detect(answer: str, goal: str = "bed", **kw):
    detector = VLMDetector(ScriptedVLM(answer), **kw)
    return detector.detect(observation(), goal), detector


# The model saw 644 x 476 for a 640 x 480 frame: [161, 119, 322, 238] is (160, 120, 320, 240).
BED = '{"bbox_2d": [161, 119, 322, 238], "label": "bed"}'
FRAME_BED = (160.0, 120.0, 320.0, 240.0)


@pytest.mark.parametrize(
    "answer",
    [
        f"[{BED}]",
        BED,
        f"```json\n[\n  {BED}\n]\n```",
        f"```json\n{BED}\n```",
        f"```\n[{BED}]\n```",
        f"Sure! Here is the bed:\n```json\n[{BED}]\n```\nLet me know if you need more.",
        f"[{BED}] I hope this helps.",
        f"The bed is at {BED}.",
        f"[{BED}]]}}",
        "[{'bbox_2d': [161, 119, 322, 238], 'label': 'bed'}]",
        '[{"bbox_2d": ["161", "119", "322", "238"], "label": "bed"}]',
        '[{"bbox_2d": [161.0, 119.0, 322.0, 238.0], "label": "bed"}]',
        '[{"bbox_2d": [322, 238, 161, 119], "label": "bed"}]',
        '[{"bbox_2d": [322, 119, 161, 238], "label": "bed"}]',
        '[{"label": "bed", "bbox_2d": [161, 119, 322, 238]}]',
        '[{"bbox_2d":[161,119,322,238],"label":"bed"}]',
        '[\n  {\n    "bbox_2d": [\n      161,\n      119,\n      322,\n      238\n    ],\n'
        '    "label": "bed"\n  }\n]',
        '{"objects": [{"bbox_2d": [161, 119, 322, 238], "label": "bed"}]}',
        '[{"bbox": [161, 119, 322, 238], "label": "bed"}]',
        '[{"BBOX_2D": [161, 119, 322, 238], "Label": "bed"}]',
        '[{"bbox_2d": "[161, 119, 322, 238]", "label": "bed"}]',
        '[{"bbox_2d": [161, 119, 322, 238], "label": "bed"}, {"bbox_2d": [1, 2',
        '[{"bbox_2d": [161, 119, 322, 238], "label": "bed", "sub_label": "double bed"}]',
        '<tool_call>[{"bbox_2d": [161, 119, 322, 238], "label": "bed"}]</tool_call>',
    ],
)
def test_awkward_answers_give_the_one_bed(answer):
    detections, detector = detect(answer)
    assert [d.box for d in detections] == [pytest.approx(FRAME_BED)]
    assert detections[0].label == "bed" and detections[0].score == 1.0
    assert detections[0].mask is None and detections[0].true_category is None
    assert detector.last_exchange.anomalies == []


@pytest.mark.parametrize(
    "answer",
    [
        "",
        "[]",
        "```json\n[]\n```",
        "There is no bed in the image.",
        "I cannot help with that.",
        "{",
        "[{]",
        '[{"bbox_2d": [161, 119, 322], "label": "bed"}]',
        '[{"bbox_2d": [161, 119, 322, 238, 300], "label": "bed"}]',
        '[{"bbox_2d": ["a", "b", "c", "d"], "label": "bed"}]',
        '[{"bbox_2d": [], "label": "bed"}]',
        '[{"label": "bed"}]',
        '[{"bbox_2d": [nan, 1, 2, 3], "label": "bed"}]',
        "bbox_2d",
        "\x00\xff garbage \u2603",
        '[{"point_2d": [100, 200], "label": "bed"}]',
    ],
)
def test_malformed_or_empty_answers_give_no_detections(answer):
    detections, _ = detect(answer)
    assert detections == []


def test_unreadable_answer_is_an_anomaly_but_an_empty_list_is_not():
    _, detector = detect("There is no bed in the image.")
    (anomaly,) = detector.last_exchange.anomalies
    assert "no readable bbox_2d" in anomaly and "There is no bed" in anomaly
    _, detector = detect("```json\n[]\n```")
    assert detector.last_exchange.anomalies == []
    assert detector.last_exchange.reason == "0 box(es) read"


def test_an_answer_cut_off_after_a_complete_box_keeps_it():
    cut = f'[{BED}, {{"bbox_2d": [0, 0, 644, 476], "label": "be'
    assert [d.box for d in detect(cut)[0]] == [
        pytest.approx(FRAME_BED), pytest.approx((0, 0, 640, 480))]
    assert [d.box for d in detect('[{"bbox_2d": [161, 119, 322, 238], "lab')[0]] == [
        pytest.approx(FRAME_BED)]


def test_several_boxes_keep_their_order_and_labels_even_of_other_categories():
    answer = json.dumps([
        {"bbox_2d": [161, 119, 322, 238], "label": "bed"},
        {"bbox_2d": [0, 0, 644, 476], "label": "sofa"},
        {"bbox_2d": [10, 20, 30, 40]},
    ])
    detections, _ = detect(answer)
    assert [d.label for d in detections] == ["bed", "sofa", "bed"]  # no label: the goal
    assert detections[0].box == pytest.approx(FRAME_BED)
    assert detections[1].box == pytest.approx((0, 0, 640, 480))


def test_boxes_are_clipped_to_the_frame_and_empty_ones_dropped():
    answer = json.dumps([
        {"bbox_2d": [-50, -20, 161, 119], "label": "bed"},          # clipped at 0
        {"bbox_2d": [600, 400, 900, 700], "label": "bed"},          # clipped at 640 x 480
        {"bbox_2d": [100, 100, 100, 200], "label": "bed"},          # zero width
        {"bbox_2d": [100, 100, 200, 100], "label": "bed"},          # zero height
        {"bbox_2d": [700, 10, 800, 50], "label": "bed"},            # right of the frame
        {"bbox_2d": [-90, -90, -10, -10], "label": "bed"},          # above-left of it
    ])
    detections, detector = detect(answer)
    assert [d.box for d in detections] == [
        pytest.approx((0, 0, 160, 120)),
        pytest.approx((600 * 640 / 644, 400 * 480 / 476, 640, 480)),
    ]
    assert detector.last_exchange.reason == "2 box(es) read, 4 dropped (no area inside the frame)"


def test_prompt_names_the_goal_and_the_exchange_is_recorded():
    vlm = ScriptedVLM(f"[{BED}]")
    detector = VLMDetector(vlm)
    obs = observation()
    detector.detect(obs, "stair railing")
    ((images, prompt),) = vlm.seen
    assert "stair railing" in prompt and "bbox_2d" in prompt and "{goal}" not in prompt
    assert images[0] is obs.rgb  # sent unchanged: no max_side
    exchange = detector.last_exchange
    assert exchange.module == "detect" and exchange.prompt == prompt
    assert exchange.images[0] is obs.rgb and exchange.raw_answer == f"[{BED}]"
    assert exchange.error is None and exchange.accepted is None and exchange.latency_s >= 0


def test_a_failing_vlm_gives_no_detections_and_a_failed_exchange():
    detector = VLMDetector(ScriptedVLM(error="model not found"))
    assert detector.detect(observation(), "bed") == []
    exchange = detector.last_exchange
    assert exchange.accepted is False and "model not found" in exchange.error


def test_another_prompts_dir_is_used(tmp_path):
    (tmp_path / "detect.txt").write_text("Find the {goal}. JSON with bbox_2d please.\n")
    vlm = ScriptedVLM("[]")
    VLMDetector(vlm, prompts_dir=tmp_path).detect(observation(), "toilet")
    assert vlm.seen[0][1] == "Find the toilet. JSON with bbox_2d please."


# --- smart_resize and the coordinate mapping, by hand -------------------------------------

@pytest.mark.parametrize(
    "size, expected",
    [
        ((480, 640), (476, 644)),         # 17.1 -> 17 and 22.9 -> 23 patches of 28
        ((720, 1280), (728, 1288)),       # 25.7 -> 26, 45.7 -> 46
        ((360, 640), (364, 644)),
        ((28, 28), (56, 56)),             # below min_pixels (3136): scaled up
        ((20, 30), (56, 84)),
    ],
)
def test_smart_resize_by_hand(size, expected):
    assert smart_resize(*size) == expected


def test_smart_resize_above_max_pixels_scales_down():
    # 1920 x 1080 under a 1280-token budget: beta = sqrt(1920 * 1080 / 1003520) = 1.4375,
    # 1080 / beta / 28 = 26.8 -> 26 patches, 1920 / beta / 28 = 47.7 -> 47 patches.
    assert smart_resize(1080, 1920, max_pixels=1280 * 28 * 28) == (728, 1316)
    assert smart_resize(1080, 1920) == (1092, 1932)  # within Qwen2.5-VL's own limit


def test_smart_resize_matches_transformers():
    qwen = pytest.importorskip("transformers.models.qwen2_vl.image_processing_qwen2_vl")
    rng = np.random.default_rng(1)
    sizes = [(480, 640), (720, 1280), (576, 640), (1080, 1920), (3000, 4000), (13, 2000)]
    sizes += [tuple(int(v) for v in rng.integers(20, 3000, 2)) for _ in range(200)]
    for h, w in sizes:
        for max_pixels in (QWEN_MAX_PIXELS, 1280 * 28 * 28):
            assert smart_resize(h, w, max_pixels=max_pixels) == qwen.smart_resize(
                h, w, factor=28, min_pixels=56 * 56, max_pixels=max_pixels
            ), (h, w, max_pixels)


@pytest.mark.parametrize("height, width", [(480, 640), (720, 1280), (576, 640)])
def test_smart_resize_is_the_size_qwens_image_processor_gives(height, width):
    """The processor's patch grid (14 px patches) is the image the model answers about."""
    qwen = pytest.importorskip("transformers.models.qwen2_vl.image_processing_qwen2_vl")
    processor = qwen.Qwen2VLImageProcessor(min_pixels=56 * 56, max_pixels=QWEN_MAX_PIXELS)
    grid = processor(images=[np.zeros((height, width, 3), np.uint8)], return_tensors="np")
    _, rows, cols = (int(v) for v in grid["image_grid_thw"][0])
    assert smart_resize(height, width) == (rows * 14, cols * 14)


def test_smart_resize_rejects_extreme_aspect_ratios():
    with pytest.raises(ValueError, match="aspect ratio"):
        smart_resize(10, 2500)


def test_1280x720_frame_maps_from_1288x728():
    vlm = ScriptedVLM('[{"bbox_2d": [322, 182, 966, 546], "label": "sofa"}]')
    (detection,) = VLMDetector(vlm).detect(observation(1280, 720), "sofa")
    # x * 1280 / 1288 and y * 720 / 728: 322 -> 320, 966 -> 960, 182 -> 180, 546 -> 540.
    assert detection.box == pytest.approx((320, 180, 960, 540))


def test_max_side_shrinks_the_sent_image_and_boxes_map_to_the_full_frame():
    vlm = ScriptedVLM('[{"bbox_2d": [161, 91, 322, 182], "label": "sofa"}]')
    detector = VLMDetector(vlm, max_side=640)
    (detection,) = detector.detect(observation(1280, 720), "sofa")
    assert vlm.seen[0][0][0].shape == (360, 640, 3)  # sent 640 x 360, seen as 644 x 364
    # x * 1280 / 644 and y * 720 / 364: 161 -> 320, 322 -> 640, 91 -> 180, 182 -> 360.
    assert detection.box == pytest.approx((320, 180, 640, 360))
    small = observation(320, 240)
    detector.detect(small, "sofa")
    assert vlm.seen[1][0][0] is small.rgb  # never enlarged


def test_norm1000_coordinates_for_qwen3_style_models():
    vlm = ScriptedVLM('[{"bbox_2d": [250, 250, 500, 1000], "label": "bed"}]')
    (detection,) = VLMDetector(vlm, coordinates="norm1000").detect(observation(), "bed")
    assert detection.box == pytest.approx((160, 120, 320, 480))


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="coordinates"):
        VLMDetector(ScriptedVLM(), coordinates="normalised")
    with pytest.raises(ValueError, match="max_side"):
        VLMDetector(ScriptedVLM(), max_side=10)


def test_parse_grounding_keeps_model_coordinates_and_frame_box_orders_them():
    assert parse_grounding("[{'bbox_2d': ['1.5', 2, 3e2, -4], 'label': ' tv '}]") == [
        ((1.5, 2.0, 300.0, -4.0), "tv")
    ]
    assert frame_box((300, -4, 1.5, 2), (1.0, 1.0), 640, 480) == (1.5, 0.0, 300.0, 2.0)
    assert frame_box((10, 10, 10, 20), (1.0, 1.0), 640, 480) is None


# --- segmenter and backends ---------------------------------------------------------------

class BoxSegmenter:
    """Marks the box's pixels: shows which box the detector handed over."""

    def __init__(self):
        self.boxes = []

    def segment(self, observation, box):
        self.boxes.append(box)
        mask = np.zeros(observation.depth.shape, dtype=bool)
        x0, y0, x1, y1 = (int(round(v)) for v in box)
        mask[y0:y1, x0:x1] = True
        return mask


def test_segmenter_fills_each_mask_from_the_frame_box():
    segmenter = BoxSegmenter()
    detector = VLMDetector(ScriptedVLM(f"[{BED}, {BED}]"), segmenter=segmenter)
    detections = detector.detect(observation(), "bed")
    assert segmenter.boxes == [pytest.approx(FRAME_BED)] * 2
    assert detections[0].mask.shape == (480, 640) and detections[0].mask.dtype == bool
    assert detections[0].mask.sum() == 160 * 120


def test_replay_backend_drives_the_detector(tmp_path):
    answers = tmp_path / "answers.jsonl"
    answers.write_text(json.dumps({"answer": f"```json\n[{BED}]\n```"}) + "\n"
                       + json.dumps({"answer": "[]"}) + "\n")
    detector = VLMDetector(ReplayVLM(answers))
    assert [d.box for d in detector.detect(observation(), "bed")] == [pytest.approx(FRAME_BED)]
    assert detector.detect(observation(), "bed") == []
    assert detector.detect(observation(), "bed") == []  # exhausted: an error, no exception
    assert "exhausted" in detector.last_exchange.error


def test_detector_over_a_real_http_server(monkeypatch):
    """End to end: the frame travels as a data URL to a local OpenAI-compatible server, whose
    canned Qwen-style answer comes back as a box in frame pixels."""
    for key in ("EFFINAV_VLM_API_KEY", "OPENAI_API_KEY"):
        monkeypatch.delenv(key, raising=False)
    server = FakeServer()
    try:
        answer = '```json\n[\n\t{"bbox_2d": [322, 182, 966, 546], "label": "tv_monitor"}\n]\n```'
        server.replies = [(200, completion(answer), 0.0)]
        vlm = OpenAICompatibleVLM(server.url, model="qwen2.5-vl-7b", backoff_s=0.0)
        detector = VLMDetector(vlm)
        (detection,) = detector.detect(observation(1280, 720), "tv_monitor")
    finally:
        server.close()
    assert detection.box == pytest.approx((320, 180, 960, 540))
    assert detection.label == "tv_monitor"
    (request,) = server.requests
    content = request["json"]["messages"][0]["content"]
    assert content[0]["image_url"]["url"].startswith("data:image/png;base64,")
    assert "tv_monitor" in content[1]["text"]
    assert detector.last_exchange.raw_answer == answer
