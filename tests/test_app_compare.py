"""``effinav compare``: both runs under a/ and b/ on one timeline, and the first divergence."""

from __future__ import annotations

import json

import pytest

from app.cli import main
from app.commands.compare import compare
from app.recording_reader import Recording, exchanges, outcome
from tests.app_fixtures import (
    DECISION_STEP,
    LEFT_OUT_STEP,
    RETRY_STEP,
    STEPS,
    scripted_recording,
)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("runs")
    return (scripted_recording(folder / "a.rrd", choice=1),
            scripted_recording(folder / "b.rrd", choice=2, stop_reason="max_steps",
                               astray=True))


def test_first_divergence_is_the_vlm_choice(runs):
    summary = compare(Recording(runs[0]), Recording(runs[1]))
    divergence = summary["first_divergence"]
    assert divergence["step"] == DECISION_STEP and divergence["what"] == "vlm"
    assert divergence["a"][0]["parsed"] == 1 and divergence["b"][0]["parsed"] == 2
    assert summary["a"]["stop_reason"] == "agent_stop"
    assert summary["b"]["stop_reason"] == "max_steps"
    assert summary["a"]["steps"] == STEPS


def test_runs_that_offer_different_regions_diverge_there(runs, tmp_path, capsys):
    """Same actions and same VLM exchanges: only the regions left out before asking differ."""
    offered = scripted_recording(tmp_path / "kept.rrd", choice=1, left_out=False)
    divergence = compare(Recording(runs[0]), Recording(offered))["first_divergence"]
    assert divergence == {"step": LEFT_OUT_STEP, "what": "not offered",
                          "a": [[1, "unreachable", "ahead"]], "b": None}
    assert main(["compare", str(runs[0]), str(offered)]) == 0
    text = capsys.readouterr().out
    assert f"First divergence at step {LEFT_OUT_STEP}** (not offered)" in text


def test_a_run_compared_with_itself_never_diverges(runs):
    assert compare(Recording(runs[0]), Recording(runs[0]))["first_divergence"] is None


def test_runs_of_different_episodes_are_said_to_be(runs, tmp_path, capsys):
    assert compare(Recording(runs[0]), Recording(runs[1]))["same_episode"] is True
    other = scripted_recording(tmp_path / "sofa.rrd", goal="sofa")
    summary = compare(Recording(runs[0]), Recording(other))
    assert summary["same_episode"] is False
    assert summary["a"]["episode"]["goal"] == "bed" and summary["b"]["episode"]["goal"] == "sofa"
    assert main(["compare", str(runs[0]), str(other)]) == 0
    text = capsys.readouterr().out
    assert "**Not the same episode** (a: scene_id None, episode_id None, goal bed; b: " in text
    assert "the steps line up by number only" in text


def test_side_by_side_recording(runs, tmp_path, capsys):
    out = tmp_path / "ab.rrd"
    assert main(["compare", str(runs[0]), str(runs[1]), "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["first_divergence"]["step"] == DECISION_STEP
    both = Recording(out)
    assert both.has_blueprint
    for side in ("a", "b"):
        assert "EncodedImage" in both.archetypes(f"{side}/camera/rgb")
        assert "StateChange" in both.archetypes(f"{side}/agent/mode")
        assert both.rows(f"{side}/vlm/ego/answer")
    assert "TextDocument" in both.archetypes("compare/summary")
    steps = {row.step for row in both.rows("a/camera/rgb")}
    assert steps == {row.step for row in both.rows("b/camera/rgb")} == set(range(STEPS))
    assert not [e for e in both.entities() if not e.startswith(("a/", "b/", "compare/", "__"))]


def test_summary_markdown_names_the_step(runs, capsys):
    assert main(["compare", str(runs[0]), str(runs[1])]) == 0
    text = capsys.readouterr().out
    assert f"First divergence at step {DECISION_STEP}" in text
    assert "| choices | 2 | 2 |" in text  # the fallback of DECISION_STEP, the pick of RETRY_STEP
    assert "| choice_excess_m | 0.000 | 0.500 |" in text


def test_each_side_says_what_its_choices_cost(runs):
    summary = compare(Recording(runs[0]), Recording(runs[1]))
    facts = [{key: summary[side][key] for key in ("choices", "choice_excess_m",
                                                  "costliest_choice_step")} for side in "ab"]
    # a drives straight at the goal: no choice wastes a metre (a tie goes to the earlier one).
    assert facts[0] == {"choices": 2, "choice_excess_m": 0.0,
                        "costliest_choice_step": DECISION_STEP}
    # b's last pick drives 0.25 m away: 0.5 m to win back.
    assert facts[1] == {"choices": 2, "choice_excess_m": 0.5, "costliest_choice_step": RETRY_STEP}


def test_a_recording_from_before_choices_were_logged_has_no_count(runs):
    from app.commands.compare import SUMMARY_CONTENT, run_facts

    older = Recording(runs[0], [c for c in SUMMARY_CONTENT if c != "/agent/choice"])
    assert run_facts(older)["choices"] is None  # not 0: the agent did explore


def test_reader_sees_prefixed_runs_unchanged(runs, tmp_path):
    out = tmp_path / "ab.rrd"
    main(["compare", str(runs[0]), str(runs[1]), "--out", str(out)])
    original = [(e["step"], e["module"], e["parsed"]) for e in exchanges(Recording(runs[1]))]
    both = Recording(out)
    prefixed = [(row.step, json.loads(row.first("TextDocument:text"))["parsed"])
                for row in both.rows("b/vlm/ego/answer")]
    assert prefixed == [(step, parsed) for step, module, parsed in original if module == "ego"]
    assert outcome(Recording(runs[1]))["stop_reason"] == "max_steps"


def test_an_out_that_cannot_be_written_is_named(runs, tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert main(["compare", str(runs[0]), str(runs[1]), "--out", str(blocker / "ab.rrd")]) == 2
    assert "cannot write there" in capsys.readouterr().err
    assert main(["compare", str(runs[0]), str(runs[1]), "--out", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err


def test_an_out_that_is_one_of_the_runs_is_refused(runs, capsys):
    """It used to be replaced by the side-by-side recording: that run's recording was lost."""
    before = runs[1].read_bytes()
    assert main(["compare", str(runs[0]), str(runs[1]), "--out", str(runs[1])]) == 2
    assert "is one of the recordings compared" in capsys.readouterr().err
    assert runs[1].read_bytes() == before
