"""``effinav whatif``: every VLM decision of a recording answered otherwise, each run again.

Real parts: the oracle stand-in in the built-in simulator through the CLI, each alternative
a real ``effinav run`` subprocess, recordings read back with Rerun's reader, and the one
alternative checked against the same change made by hand with ``inspect --change``.
"""

from __future__ import annotations

import json
import shlex

import pytest

from app.cli import main
from app.commands.compare import compare
from app.recording_reader import Recording, exchanges
from app.what_if import alternatives
from tests.app_fixtures import scripted_recording
from tests.test_answer_file import EPISODE  # the stand-in turns its first picks down at step 12


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    folder = tmp_path_factory.mktemp("whatif")
    original = folder / "original.rrd"
    assert main(["run", *EPISODE, "--out", str(original)]) == 0
    return folder, original


def test_each_decision_gets_every_other_answer(recorded):
    _, original = recorded
    asked = exchanges(Recording(original))
    found = alternatives(asked)
    for exchange in asked:
        mine = [a.answer for a in found if a.number == exchange["number"]]
        if exchange["module"] == "check":
            assert mine == ["no" if exchange["parsed"] else "yes"]
        else:
            assert sorted(mine) == [str(k) for k in range(1, exchange["options"] + 1)
                                    if k != exchange["parsed"]]
    assert [a.number for a in alternatives(asked, {2})] == [2]


def test_every_alternative_is_run_and_scored_against_the_recording(recorded, capsys):
    folder, original = recorded
    out = folder / "sweep"
    assert main(["whatif", str(original), "--workers", "2", "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["then"] == "oracle"  # as the recording says
    results = report["alternatives"]
    assert len(results) == len(alternatives(exchanges(Recording(original))))
    for result in results:
        assert "error" not in result and result["success"] is not None
        assert result["spl_change"] == pytest.approx(result["spl"] - report["recorded"]["spl"],
                                                     abs=1e-4)
        divergence = compare(Recording(original), Recording(result["recording"]))
        if result["steps"] != report["recorded"]["steps"]:  # it changed the run: from there
            assert divergence["first_divergence"]["step"] == result["step"]
    assert any(r["spl_change"] < 0 for r in results)  # some recorded answer mattered
    # The same change made by hand (inspect --change, the printed command) scores the same.
    flip = next(r for r in results if r["module"] == "check")
    assert main(["inspect", str(original), "--answers", str(folder / "by-hand.jsonl"),
                 "--change", f"{flip['number']}={flip['answer']}"]) == 0
    (run_it,) = [x for x in capsys.readouterr().out.splitlines() if x.startswith("run it: ")]
    assert main(shlex.split(run_it.removeprefix("run it: "))[1:] + ["--json"]) == 0
    by_hand = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (by_hand["steps"], by_hand["spl"]) == (flip["steps"], flip["spl"])


def test_the_text_report_names_the_answer_that_mattered_most(recorded, capsys):
    folder, original = recorded
    assert main(["whatif", str(original), "--exchanges", "2", "--out",
                 str(folder / "one")]) == 0
    text = capsys.readouterr().out
    assert "  #2 " in text and "the recorded answer that mattered most: #2 (step 12)" in text


@pytest.mark.parametrize("flags, message", [
    (["--exchanges", "two"], "--exchanges wants exchange numbers"),
    (["--exchanges", "0"], "--exchanges wants exchange numbers"),
    (["--exchanges", "99"], "holds exchanges 1 to 6"),
    (["--vlm-then", "bogus"], "--vlm-then bogus: unknown VLM backend; available: openai,"),
])
def test_bad_exchanges_are_refused(recorded, capsys, flags, message):
    _, original = recorded
    assert main(["whatif", str(original), *flags]) == 2
    assert message in capsys.readouterr().err


def test_a_recording_without_its_command_is_refused(tmp_path, capsys):
    old = scripted_recording(tmp_path / "old.rrd", choice=1)  # no command in episode/info
    assert main(["whatif", str(old)]) == 2
    assert "does not keep the command that runs it again" in capsys.readouterr().err


def test_a_replayed_recording_needs_the_backend_to_hand_over_to(recorded, capsys):
    """Answered from a file alone, the recording names no live VLM: --vlm-then gives one."""
    folder, original = recorded
    answers = folder / "all.jsonl"
    assert main(["inspect", str(original), "--answers", str(answers)]) == 0
    replayed = folder / "replayed.rrd"
    assert main(["run", *EPISODE, "--vlm", f"replay:{answers}", "--out", str(replayed)]) == 0
    capsys.readouterr()
    assert main(["whatif", str(replayed), "--exchanges", "2"]) == 2
    assert "does not say which VLM answered it live" in capsys.readouterr().err
    assert main(["whatif", str(replayed), "--exchanges", "2", "--vlm-then", "oracle",
                 "--out", str(folder / "handed"), "--json"]) == 0
    (result,) = json.loads(capsys.readouterr().out)["alternatives"]
    assert result["command"][-5:] == ["--vlm-then", "oracle", "--out",
                                      str(folder / "handed" / "whatif-2-yes.rrd"), "--json"]


def test_a_run_without_decisions_has_nothing_to_answer_otherwise(tmp_path, capsys):
    frontier = tmp_path / "frontier.rrd"
    assert main(["run", "--env", "sim", "--agent", "frontier", "--max-steps", "3",
                 "--out", str(frontier)]) == 0
    assert main(["whatif", str(frontier), "--vlm-then", "oracle"]) == 2
    assert "holds no VLM decision to answer otherwise" in capsys.readouterr().err


def test_an_alternative_that_cannot_run_shows_its_error_and_the_command_fails(recorded,
                                                                              capsys):
    """Handed over to a local model the recorded command names no folder for: each run stops
    at its start-up check, and the row says why."""
    folder, original = recorded
    assert main(["whatif", str(original), "--exchanges", "2", "--vlm-then", "transformers",
                 "--out", str(folder / "gone"), "--json"]) == 1
    (result,) = json.loads(capsys.readouterr().out)["alternatives"]
    assert "--vlm transformers needs the model folder" in result["error"]
    assert "spl" not in result and "spl_change" not in result
