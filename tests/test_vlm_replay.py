"""The replay backend hands out scripted answers in order and says so when it runs out."""

from __future__ import annotations

import json

import numpy as np
import pytest

from effinav.vlm import ask_choice, make_vlm
from effinav.vlm.replay import ReplayVLM

IMAGE = np.zeros((4, 6, 3), dtype=np.uint8)


def write_lines(path, lines):
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_answers_come_in_order_then_the_file_is_exhausted(tmp_path):
    path = write_lines(
        tmp_path / "answers.jsonl",
        [json.dumps({"answer": "Area 2 leads to a bedroom."}), "", json.dumps({"answer": "2"})],
    )
    vlm = make_vlm(f"replay:{path}")
    assert isinstance(vlm, ReplayVLM)
    assert vlm.ask([IMAGE], "which area?").text == "Area 2 leads to a bedroom."
    assert vlm.ask([], "summarise").text == "2"
    exhausted = vlm.ask([IMAGE], "which area?")
    assert not exhausted.ok and exhausted.text == ""
    assert exhausted.error.startswith("replay file exhausted after 2 answers")
    assert exhausted.retries == 0


def test_extra_keys_are_ignored(tmp_path):
    path = write_lines(tmp_path / "a.jsonl", ['{"answer": "yes", "module": "check"}'])
    assert ReplayVLM(path).ask([], "q").text == "yes"


@pytest.mark.parametrize(
    ("bad_line", "message"),
    [
        ("not json", "not valid JSON"),
        ('{"answer": 3}', 'expected an object like {"answer": "..."}'),
        ('{"reply": "3"}', 'expected an object like {"answer": "..."}'),
        ('{"answer": "3", "error": "timed out"}', 'expected an object like {"answer": "..."}'),
        ('["3"]', 'expected an object like {"answer": "..."}'),
    ],
)
def test_bad_lines_are_named_by_number(tmp_path, bad_line, message):
    path = write_lines(tmp_path / "bad.jsonl", ['{"answer": "1"}', "", bad_line])
    with pytest.raises(ValueError, match=rf"bad.jsonl:3: {message}"):
        ReplayVLM(path)


def test_a_file_that_is_not_text_is_named(tmp_path):
    path = tmp_path / "answers.jsonl"
    path.write_bytes(b'{"answer": "1"}\n\xff\xd8\xff binary')
    with pytest.raises(ValueError, match=r"answers.jsonl: not UTF-8 text"):
        ReplayVLM(path)


def test_replay_needs_a_file():
    with pytest.raises(ValueError, match="replay:FILE"):
        make_vlm("replay")


def test_exhausted_replay_gives_no_decision(tmp_path):
    path = write_lines(tmp_path / "short.jsonl", ['{"answer": "Area 1."}'])
    exchange = ask_choice(ReplayVLM(path), [IMAGE], "bed", 3)
    assert exchange.accepted is False and exchange.parsed is None
    assert "replay file exhausted after 1 answers" in exchange.error


def test_an_error_line_fails_the_question_again(tmp_path):
    """A recorded failure (a timed-out server, say) is replayed as a failure, so the agent
    falls back where it fell back before."""
    path = write_lines(tmp_path / "e.jsonl", ['{"error": "timed out (gave up after 3 attempt(s))"}',
                                              '{"answer": "1"}'])
    exchange = ask_choice(ReplayVLM(path), [IMAGE], "bed", 3)
    assert exchange.accepted is False and exchange.error == "timed out (gave up after 3 attempt(s))"
    assert exchange.replies == [{"error": "timed out (gave up after 3 attempt(s))"}]


def test_a_backend_to_hand_over_to_answers_once_the_lines_run_out(tmp_path):
    from effinav.vlm.vqa import TemplateProbe

    path = write_lines(tmp_path / "a.jsonl", ['{"answer": "2"}'])
    vlm = ReplayVLM(path, then=TemplateProbe())
    assert vlm.ask([], "q").text == "2"
    assert [vlm.ask([], "q").text for _ in range(3)] == ["1"] * 3  # the probe's answer
    assert "then=" in repr(vlm) and not hasattr(vlm, "observe")  # the probe observes nothing
