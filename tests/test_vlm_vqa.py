"""The ask -> summarise -> parse protocol, the retry loop of the VLM seam, and the factory."""

from __future__ import annotations

import numpy as np
import pytest

from effinav.vlm import (
    VLM,
    RetryableVLMError,
    VLMError,
    ask_choice,
    ask_text,
    ask_yes_no,
    available_backends,
    make_vlm,
    register_backend,
)
from effinav.vlm.factory import _BACKENDS, check_options

IMAGE = np.full((8, 8, 3), 200, dtype=np.uint8)


class ScriptedVLM(VLM):
    """Answers from a list; an Exception in the list is raised instead of answered."""

    def __init__(self, script, **kw):
        super().__init__(**kw)
        self.script = list(script)
        self.calls = []

    def _answer(self, images, prompt):
        self.calls.append((images, prompt))
        item = self.script.pop(0)
        if isinstance(item, Exception):
            raise item
        return item


def test_choice_is_summarised_then_parsed():
    vlm = ScriptedVLM(["Area 2 shows a bed through a door.", "2"])
    exchange = ask_choice(vlm, [IMAGE], "bed", 3)
    assert (exchange.parsed, exchange.accepted, exchange.retries) == (2, True, 0)
    assert exchange.module == "ego"
    assert exchange.images[0] is IMAGE
    assert "To find the bed" in exchange.prompt and "1 to 3" in exchange.prompt
    assert exchange.raw_answer == "Area 2 shows a bed through a door."
    assert "Area 2 shows a bed through a door." in exchange.summary_prompt
    assert exchange.summary_answer == "2"
    first, second = vlm.calls
    assert first[0] == [IMAGE] and second[0] == []  # the summary question is text only


def test_anomalies_are_retried_then_accepted():
    vlm = ScriptedVLM(["hmm", "3 or 4", "Area 4, I think.", "4"])
    exchange = ask_choice(vlm, [IMAGE], "sofa", 4)
    assert (exchange.parsed, exchange.accepted, exchange.retries) == (4, True, 1)
    assert len(exchange.anomalies) == 1 and "'3 or 4'" in exchange.anomalies[0]


def test_bounded_retries_end_in_no_decision():
    vlm = ScriptedVLM(["I am not sure.", "none"] * 2)
    exchange = ask_choice(vlm, [IMAGE], "tv", 2, max_attempts=2)
    assert exchange.accepted is False and exchange.parsed is None
    assert exchange.retries == 1 and len(exchange.anomalies) == 2
    assert "no decision" in exchange.reason and not vlm.script


def test_yes_no_check():
    vlm = ScriptedVLM(["The green area is a new room, good.", "Yes."])
    exchange = ask_yes_no(vlm, [IMAGE], "bed")
    assert (exchange.parsed, exchange.accepted, exchange.module) == (True, True, "check")
    assert "Is the coloured area a good option to find the bed?" in exchange.prompt
    vlm = ScriptedVLM(["It revisits the kitchen.", "No"])
    assert ask_yes_no(vlm, [IMAGE], "bed").parsed is False


def test_vlm_failure_stops_at_once_with_the_error():
    vlm = ScriptedVLM([VLMError("HTTP 404: model not found")])
    exchange = ask_yes_no(vlm, [IMAGE], "bed")
    assert exchange.accepted is False and exchange.error == "HTTP 404: model not found"
    assert exchange.summary_prompt is None and "VLM failed" in exchange.reason


def test_ask_text_keeps_the_raw_answer_unjudged():
    exchange = ask_text(ScriptedVLM(['[{"bbox_2d": [1, 2, 3, 4]}]']), [IMAGE], "find", "detect")
    assert exchange.raw_answer.startswith("[{") and exchange.accepted is None


def test_retryable_failures_back_off_and_are_counted():
    vlm = ScriptedVLM([RetryableVLMError("busy"), RetryableVLMError("busy"), "ok"], backoff_s=0)
    answer = vlm.ask([IMAGE], "q")
    assert (answer.text, answer.retries, answer.error) == ("ok", 2, None)
    vlm = ScriptedVLM([RetryableVLMError("busy")] * 3, max_retries=1, backoff_s=0)
    answer = vlm.ask([IMAGE], "q")
    assert answer.retries == 1 and "busy" in answer.error and "2 attempt" in answer.error
    assert answer.latency_s >= 0


@pytest.mark.parametrize(
    "images",
    [
        [np.zeros((4, 4), np.uint8)],
        [np.zeros((4, 4, 3), np.float32)],
        [np.zeros((4, 4, 4), np.uint8)],
        np.zeros((4, 4, 3), np.uint8),
    ],
)
def test_wrong_images_are_a_caller_error(images):
    with pytest.raises((TypeError, ValueError)):
        ScriptedVLM(["x"]).ask(images, "q")


def test_factory_names_and_registry(monkeypatch):
    assert {"openai", "replay", "transformers"} <= set(available_backends())
    with pytest.raises(ValueError, match="unknown VLM backend 'nope'.*openai, oracle, replay"):
        make_vlm("nope")
    monkeypatch.setattr("effinav.vlm.factory._BACKENDS", dict(_BACKENDS))
    register_backend("scripted", lambda arg, **kw: ScriptedVLM([arg]))
    assert make_vlm("scripted:hello").ask([], "q").text == "hello"
    with pytest.raises(ValueError, match="already registered"):
        register_backend("scripted", lambda arg, **kw: None)


def test_options_a_backend_does_not_read_are_refused(monkeypatch):
    """``--vlm oracle --vlm-model qwen`` ran the stand-in while naming a model."""
    with pytest.raises(ValueError, match="--vlm-model: --vlm oracle does not read it; it is "
                                         "for --vlm openai or --vlm transformers"):
        make_vlm("oracle", model="qwen")
    with pytest.raises(ValueError, match="--vlm-url and --vlm-timeout: --vlm replay does not "
                                         "read them; they are for --vlm openai$"):
        make_vlm("replay:x.jsonl", url="http://h/v1", timeout=3)
    with pytest.raises(ValueError, match="--vlm-url: --vlm transformers does not read it"):
        check_options("transformers", url="http://h/v1", model="folder")
    check_options("transformers", model="folder", timeout=3)  # both read
    check_options("nope", url="http://h/v1")  # make_vlm names an unknown backend
    monkeypatch.setattr("effinav.vlm.factory._BACKENDS", dict(_BACKENDS))
    register_backend("scripted", lambda arg, **kw: ScriptedVLM([arg]))  # reads all by default
    check_options("scripted", url="http://h/v1", model="m", timeout=1)
    register_backend("picky", lambda arg, **kw: ScriptedVLM([arg]), reads=("timeout",))
    with pytest.raises(ValueError, match="--vlm-model: --vlm picky does not read it; it is "
                                         "for --vlm openai or --vlm scripted or --vlm "
                                         "transformers"):
        make_vlm("picky:x", model="m")


def test_factory_builds_the_openai_client():
    vlm = make_vlm("openai", url="http://127.0.0.1:1/v1/", model="qwen", timeout=3)
    assert (vlm.base_url, vlm.model, vlm.timeout_s) == ("http://127.0.0.1:1/v1", "qwen", 3)
    assert make_vlm("openai:qwen2.5-vl:7b").model == "qwen2.5-vl:7b"
    with pytest.raises(ValueError, match="different models"):
        make_vlm("openai:a", model="b")
