"""``effinav inspect --answers``: a recording's VLM replies as a replay file that drives the
same run again, step for step, or, with one answer changed, shows what that answer did.

Real parts: the oracle stand-in and the replay backend through the CLI in the built-in
simulator, the real logger, recordings read back with Rerun's reader, ``effinav compare``.
"""

from __future__ import annotations

import json
import shlex

import pytest

from app.answer_file import changed_replies, replay_lines
from app.cli import main
from app.commands.compare import compare
from app.recording_reader import Recording, exchanges

EPISODE = ["--env", "sim", "--agent", "effinav", "--goal", "bed", "--seed", "5"]
"""A generated house where the first decision after the spin rejects the stand-in's pick."""


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """(folder, the stand-in's recording, its replay file)."""
    folder = tmp_path_factory.mktemp("answers")
    original = folder / "oracle.rrd"
    assert main(["run", *EPISODE, "--out", str(original)]) == 0
    answers = folder / "answers.jsonl"
    assert main(["inspect", str(original), "--answers", str(answers)]) == 0
    return folder, original, answers


def read_lines(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_the_file_holds_every_reply_in_the_order_asked(recorded):
    _, original, answers = recorded
    lines = read_lines(answers)
    asked = exchanges(Recording(original))
    assert asked and len(lines) == sum(len(x["replies"]) for x in asked)
    assert [(line["step"], line["module"]) for line in lines[:2]] == \
        [(asked[0]["step"], asked[0]["module"])] * 2  # the question, then its summary
    assert lines[0]["answer"] == asked[0]["raw_answer"]
    assert lines[1] == {"answer": asked[0]["summary_answer"], "step": asked[0]["step"],
                        "module": asked[0]["module"], "reply": "2/2"}


def test_replayed_unchanged_it_drives_the_same_run(recorded):
    folder, original, answers = recorded
    again = folder / "replayed.rrd"
    assert main(["run", *EPISODE, "--vlm", f"replay:{answers}", "--out", str(again)]) == 0
    summary = compare(Recording(original), Recording(again))
    assert summary["first_divergence"] is None
    assert summary["a"]["steps"] == summary["b"]["steps"]
    assert summary["a"]["spl"] == summary["b"]["spl"]


def write_lines(path, lines):
    path.write_text("".join(json.dumps(line) + "\n" for line in lines))
    return path


def test_one_answer_changed_parts_the_runs_at_its_step(recorded):
    """The workflow: change module b's verdict, cut the file after it, and let the stand-in
    that made the recording answer every question after the change."""
    folder, original, answers = recorded
    lines = read_lines(answers)
    check = next(i for i, line in enumerate(lines) if line["module"] == "check")
    assert lines[check + 1]["answer"] == "no"  # the stand-in turned its first pick down
    lines[check]["answer"], lines[check + 1]["answer"] = "Yes, go there.", "yes"
    changed = write_lines(folder / "changed.jsonl", lines[:check + 2])
    other = folder / "changed.rrd"
    assert main(["run", *EPISODE, "--vlm", f"replay:{changed}", "--vlm-then", "oracle",
                 "--out", str(other)]) == 0
    divergence = compare(Recording(original), Recording(other))["first_divergence"]
    assert divergence["step"] == lines[check]["step"] and divergence["what"] == "vlm"
    assert [x["parsed"] for x in divergence["b"] if x["module"] == "check"] == [True]


def test_the_stand_in_takes_over_where_the_lines_end_as_if_it_had_answered_all(recorded):
    """Cut after the first exchange, unchanged: handed over to the stand-in, the run is the
    recorded one again (the stand-in saw every question's situation, the replayed ones too);
    without a backend to hand over to, the next question fails and the runs part there."""
    folder, original, answers = recorded
    first = read_lines(answers)[:2]
    assert first[1]["reply"] == "2/2"  # a whole exchange: the question and its summary
    cut = write_lines(folder / "cut.jsonl", first)
    handed = folder / "handed.rrd"
    assert main(["run", *EPISODE, "--vlm", f"replay:{cut}", "--vlm-then", "oracle",
                 "--out", str(handed)]) == 0
    assert compare(Recording(original), Recording(handed))["first_divergence"] is None
    alone = folder / "alone.rrd"
    assert main(["run", *EPISODE, "--vlm", f"replay:{cut}", "--out", str(alone)]) == 0
    assert compare(Recording(original), Recording(alone))["first_divergence"]["step"] == \
        first[0]["step"]


def test_change_makes_the_edit_and_says_how_to_run_it(recorded, capsys):
    """``--change N=ANSWER``: the file of the manual edit above, and the command to run."""
    folder, original, answers = recorded
    lines = read_lines(answers)
    check = next(i for i, line in enumerate(lines) if line["module"] == "check")
    asked = exchanges(Recording(original))
    number = next(x["number"] for x in asked if x["module"] == "check")
    assert main(["inspect", str(original)]) == 0
    listing = capsys.readouterr().out
    assert "VLM: oracle\n" in listing and f"#{number} " in listing
    changed = folder / "by-change.jsonl"
    assert main(["inspect", str(original), "--answers", str(changed),
                 "--change", f"{number}=yes"]) == 0
    told = capsys.readouterr().out
    assert f"exchange #{number} (check at step {lines[check]['step']}) answering 'yes' instead "\
           f"of 'no'" in told
    written = read_lines(changed)
    assert written[:check] == lines[:check] and len(written) == check + 2
    assert [(x["answer"], x["reply"], x["changed"]) for x in written[check:]] == \
        [("yes", "1/2", True), ("yes", "2/2", True)]
    # The printed command is the recorded one, asking the file and handing over to the
    # stand-in that made the recording; run as printed, it parts at the changed step.
    (run_it,) = [line for line in told.splitlines() if line.startswith("run it: ")]
    command = shlex.split(run_it.removeprefix("run it: "))
    assert command[-6:] == ["--vlm", f"replay:{changed}", "--vlm-then", "oracle",
                            "--out", str(folder / f"oracle-change{number}.rrd")]
    assert main(command[1:]) == 0
    other = folder / f"oracle-change{number}.rrd"
    summary = compare(Recording(original), Recording(other))
    assert summary["first_divergence"]["step"] == lines[check]["step"]
    assert summary["set_up"] == [["vlm", "oracle", f"replay:{changed}"],
                                 ["vlm_then", None, "oracle"]]
    assert summary["b"]["vlm"] == f"replay:{changed}, handing over to oracle"


@pytest.mark.parametrize("flags, message", [
    (["--change", "2=yes"], "--change needs --answers FILE"),
    (["--answers", "x.jsonl", "--change", "yes"], "--change wants N=ANSWER"),
    (["--answers", "x.jsonl", "--change", "0=yes"], "--change wants N=ANSWER"),
    (["--answers", "x.jsonl", "--change", "2="], "--change wants N=ANSWER"),
    (["--answers", "x.jsonl", "--change", "99=yes"], "holds 6 VLM exchange(s)"),
    (["--answers", "x.jsonl", "--change", "2=maybe"], "reads as neither yes nor no"),
    (["--answers", "x.jsonl", "--change", "1=7"], "among areas 1 to 3; '7' picks none"),
])
def test_a_change_that_cannot_be_made_is_refused(recorded, tmp_path, monkeypatch, capsys,
                                                 flags, message):
    _, original, _ = recorded
    monkeypatch.chdir(tmp_path)
    assert main(["inspect", str(original), *flags]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x.jsonl").exists()


def test_a_grounding_answer_is_changed_as_given_and_an_old_choice_is_refused():
    detect = {"number": 4, "step": 9, "module": "detect"}
    assert changed_replies(detect, "[]") == [{"answer": "[]"}]  # the detector parses it
    with pytest.raises(ValueError, match="before effinav kept how many areas"):
        changed_replies({"number": 1, "step": 9, "module": "ego"}, "2")


def test_a_stand_in_that_errs_takes_over_with_the_errors_of_the_recorded_run(tmp_path, capsys):
    """At an error rate the stand-in's errors are keyed on each question's number: the
    replayed questions count, so cut unchanged the run is the recorded one again (drawn
    anew, this house's run parted at its first decision)."""
    erring = [*EPISODE, "--vlm-then", "oracle:0.4"]
    original = tmp_path / "erring.rrd"
    assert main(["run", *EPISODE, "--vlm", "oracle:0.4", "--out", str(original)]) == 0
    answers = tmp_path / "erring.jsonl"
    assert main(["inspect", str(original), "--answers", str(tmp_path / "changed.jsonl"),
                 "--change", "1=2"]) == 0
    assert "--vlm-then oracle:0.4 --out" in capsys.readouterr().out  # the recording says which
    assert main(["inspect", str(original), "--answers", str(answers)]) == 0
    cut = write_lines(tmp_path / "cut.jsonl", read_lines(answers)[:2])
    handed = tmp_path / "handed.rrd"
    assert main(["run", *erring, "--vlm", f"replay:{cut}", "--out", str(handed)]) == 0
    assert len(exchanges(Recording(handed))) > 1  # the stand-in answered after the cut
    assert compare(Recording(original), Recording(handed))["first_divergence"] is None


def test_it_writes_the_whole_run_or_nothing(recorded, capsys):
    _, original, _ = recorded
    assert main(["inspect", str(original), "--answers", "a.jsonl", "--step", "12"]) == 2
    assert "--answers writes every reply of the run" in capsys.readouterr().err
    with pytest.raises(ValueError, match="recorded before effinav kept every VLM reply"):
        replay_lines([{"step": 3, "module": "ego", "raw_answer": "2"}], "old.rrd")


def test_a_run_that_asked_no_vlm_has_nothing_to_replay(tmp_path, capsys):
    """The frontier agent asks nothing: no command asking a replay (run would refuse its
    --vlm), but a line saying why the file is empty."""
    frontier = tmp_path / "frontier.rrd"
    assert main(["run", "--env", "sim", "--agent", "frontier", "--max-steps", "3",
                 "--out", str(frontier)]) == 0
    capsys.readouterr()
    assert main(["inspect", str(frontier), "--answers", str(tmp_path / "none.jsonl")]) == 0
    told = capsys.readouterr().out
    assert "the run asked the VLM nothing, so there is nothing to replay" in told
    assert "run it:" not in told and (tmp_path / "none.jsonl").read_text() == ""
