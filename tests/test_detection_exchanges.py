"""The VLM detector's grounding questions are part of the record, as the decisions' are.

Before, the detector kept its question in ``last_exchange`` and nobody read it: a recording of
a run that grounds the goal with a VLM (every real run) held none of the questions the
detector asked, and ``vlm_calls`` did not count them. Real parts throughout: the replay VLM
through the CLI, the real logger, recordings read back with Rerun's reader.
"""

from __future__ import annotations

import argparse
import json

from app.agent_setup import build_agent
from app.cli import main
from app.commands.compare import compare
from app.recording_reader import Recording, episode_info, events, exchanges, vlm_images
from effinav.settings import RunConfig

ANSWERS = ["[]", "I cannot see a bed here", "[]", "[]", "[]", "[]", "[]", "[]"]
"""Grounding answers: nothing found, then one the detector cannot read, then nothing."""


def answers_file(tmp_path):
    path = tmp_path / "answers.jsonl"
    path.write_text("".join(json.dumps({"answer": a}) + "\n" for a in ANSWERS))
    return path


def test_the_detectors_questions_are_recorded_in_the_order_asked(tmp_path, capsys):
    out = tmp_path / "detect.rrd"
    assert main(["run", "--env", "sim", "--agent", "frontier", "--detector", "vlm", "--vlm",
                 f"replay:{answers_file(tmp_path)}", "--goal", "bed", "--seed", "3",
                 "--max-steps", "4", "--out", str(out)]) == 0
    recording = Recording(out)
    asked = [x for x in exchanges(recording) if x["module"] == "detect"]
    assert [x["raw_answer"] for x in asked] == ANSWERS[:4]  # one question a step, in order
    assert [x["step"] for x in asked] == sorted(x["step"] for x in asked)
    assert all("bed" in x["prompt"] for x in asked)
    assert "no readable bbox_2d box" in asked[1]["anomalies"][0]
    assert any(e["kind"] == "unparseable_answer" and "vlm detect" in e["message"]
               for e in events(recording))
    names = [name for name, _ in vlm_images(recording, asked[0]["step"])]
    assert names == ["detect_1"]  # the frame exactly as sent
    capsys.readouterr()
    assert main(["inspect", str(out)]) == 0
    listed = capsys.readouterr().out
    assert "detect 0 box(es) read" in listed and "I cannot see a bed here" in listed


def test_an_effinav_agent_counts_its_grounding_questions(tmp_path):
    from effinav.episodes import write_episodes
    from tests.test_eval import lines_of, make_episodes

    episodes = tmp_path / "one.json.gz"
    write_episodes(episodes, make_episodes()[:1])
    out = tmp_path / "run"
    assert main(["eval", "--episodes", str(episodes), "--agent", "effinav", "--detector", "vlm",
                 "--vlm", f"replay:{answers_file(tmp_path)}", "--workers", "1",
                 "--max-steps", "4", "--out", str(out)]) == 0
    (line,) = lines_of(out)
    assert line["vlm_calls"] == 4  # the spin's four grounding questions, no decision yet


def test_the_agent_and_its_detector_ask_one_vlm(tmp_path):
    """Two backends would load a local model twice, and read a replay file twice from its
    first line, so the detector would get the decisions' answers."""
    args = argparse.Namespace(agent="effinav", vlm=f"replay:{answers_file(tmp_path)}",
                              vlm_url=None, vlm_model=None, vlm_timeout=None, detector="vlm",
                              segmenter=None, seed=None)
    agent = build_agent(args, RunConfig(), has_ground_truth=False)
    assert agent.detector.vlm is agent.vlm


def test_runs_whose_detector_answered_otherwise_part_at_that_step(tmp_path):
    """A grounding answer parses to no value, so compare tells two of them apart by the
    answer itself (the boxes)."""
    runs = []
    for name, answers in (("a", ANSWERS), ("b", ANSWERS[:2] + ["no idea"] + ANSWERS[3:])):
        path = tmp_path / f"{name}.jsonl"
        path.write_text("".join(json.dumps({"answer": a}) + "\n" for a in answers))
        out = tmp_path / f"{name}.rrd"
        assert main(["run", "--env", "sim", "--agent", "frontier", "--detector", "vlm",
                     "--vlm", f"replay:{path}", "--goal", "bed", "--seed", "3",
                     "--max-steps", "4", "--out", str(out)]) == 0
        runs.append(Recording(out))
    divergence = compare(*runs)["first_divergence"]
    assert divergence["what"] == "vlm" and divergence["step"] == 2
    assert divergence["b"] == [{"module": "detect", "answer": "no idea"}]


def test_grounding_questions_with_no_answer_are_counted_apart(tmp_path):
    """A grounding question that gets no answer leaves the detector blind at that step (no
    decision falls back), so it is a grounding_error, counted on its own line."""
    from effinav.episodes import write_episodes
    from tests.test_eval import lines_of, make_episodes

    episodes = tmp_path / "one.json.gz"
    write_episodes(episodes, make_episodes()[:1])
    short = tmp_path / "short.jsonl"
    short.write_text('{"answer": "[]"}\n{"answer": "[]"}\n')  # runs out after two
    out = tmp_path / "run"
    assert main(["eval", "--episodes", str(episodes), "--agent", "frontier", "--detector", "vlm",
                 "--vlm", f"replay:{short}", "--workers", "1", "--max-steps", "4",
                 "--record", "all", "--out", str(out)]) == 0
    (line,) = lines_of(out)
    assert line["evidence"]["grounding_errors"] == 2 and line["evidence"]["vlm_errors"] == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes_with_grounding_errors"] == 1
    assert summary["episodes_with_vlm_errors"] == 0
    assert "1 episode(s) had grounding questions with no answer" in \
        (out / "report.md").read_text()
    recording = Recording(line["recording"])
    kinds = [e["kind"] for e in events(recording)]
    assert kinds.count("grounding_error") == 2 and "vlm_error" not in kinds
    # The frontier agent asks no VLM, its detector does: the recording says which one.
    assert episode_info(recording)["vlm"] == {"vlm": f"replay:{short}", "vlm_then": None,
                                              "vlm_model": None}
