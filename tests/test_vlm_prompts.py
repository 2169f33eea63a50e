"""The prompt templates load from prompts/, fill their fields, and fail loudly when misused."""

from __future__ import annotations

import re

import pytest

from effinav.vlm.prompts import (
    PROMPTS_DIR_ENV,
    PromptError,
    available_prompts,
    default_prompts_dir,
    load_prompt,
    render,
    template_fields,
)
from tests.conftest import shared_path

SHIPPED = {
    "ego_select": {"goal", "num_options"},
    "global_check": {"goal"},
    "summarise_number": {"goal", "num_options", "answer"},
    "summarise_yes_no": {"goal", "answer"},
    "detect": {"goal"},
}


def test_shipped_templates_are_found_beside_the_package(monkeypatch):
    monkeypatch.delenv(PROMPTS_DIR_ENV, raising=False)
    assert default_prompts_dir().name == "prompts"
    assert set(SHIPPED) <= set(available_prompts())


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_template_uses_the_documented_fields(name):
    assert set(template_fields(load_prompt(name))) <= SHIPPED[name] | {"question"}
    assert SHIPPED[name] <= set(template_fields(load_prompt(name)))


def test_ego_prompt_follows_the_paper_wording():
    text = render("ego_select", goal="bed", num_options=4)
    question = "To find the bed, which of the given areas (numbered 1 to 4) is the best to reach?"
    assert question in text
    assert "{" not in text


def test_check_prompt_asks_about_the_coloured_area_and_explains_the_map():
    text = render("global_check", goal="toilet")
    assert "Is the coloured area a good option to find the toilet?" in text
    assert "grey" in text and "explored" in text


def test_detect_prompt_keeps_its_json_example_braces():
    text = render("detect", goal="chair")
    assert '{"bbox_2d": [x1, y1, x2, y2], "label": "chair"}' in text


def test_summary_prompts_embed_the_answer():
    assert "Area 3 looks like a bedroom." in render(
        "summarise_number", goal="bed", num_options=3, answer="Area 3 looks like a bedroom."
    )
    assert "yes or no" in render("summarise_yes_no", goal="bed", answer="It is good.")


def test_missing_fields_are_named_with_the_template():
    with pytest.raises(PromptError, match=r"'ego_select' needs field\(s\) num_options, goal"):
        render("ego_select")
    with pytest.raises(PromptError, match=r"'ego_select'.*num_options"):
        render("ego_select", goal="bed")


def test_unused_fields_are_ignored():
    assert render("global_check", goal="bed", num_options=3).count("bed") >= 1


def test_unknown_template_lists_the_available_ones():
    with pytest.raises(PromptError, match=r"no prompt template 'egoo'.*ego_select.*global_check"):
        load_prompt("egoo")


def test_prompts_dir_argument_and_environment_override(tmp_path, monkeypatch):
    (tmp_path / "ego_select.txt").write_text("Find {goal} among {num_options}: {goal}!\n")
    assert render("ego_select", tmp_path, goal="sofa", num_options=2) == "Find sofa among 2: sofa!"
    monkeypatch.setenv(PROMPTS_DIR_ENV, str(tmp_path))
    assert available_prompts() == ["ego_select"]
    assert load_prompt("ego_select") == "Find {goal} among {num_options}: {goal}!"
    with pytest.raises(PromptError, match="available: ego_select"):
        load_prompt("global_check")


def shipped_copy(folder, **changed: str):
    """The shipped templates copied into ``folder``, with ``changed`` ones rewritten (an
    empty text deletes that template)."""
    for name in available_prompts():
        text = changed.get(name, load_prompt(name))
        if text:
            (folder / f"{name}.txt").write_text(text + "\n", encoding="utf-8")
    return folder


@pytest.mark.parametrize("changed, words", [
    ({"ego_select_views": ""}, "no prompt template 'ego_select_views'"),
    ({"summarise_yes_no": "Is {answer} a yes about the {colour} area?"},
     "prompt template 'summarise_yes_no' needs field(s) colour"),
    ({"ego_select": "Which of the {num_options} areas, {mood}?"},
     "prompt template 'ego_select' needs field(s) mood"),
])
def test_a_broken_template_stops_the_agent_before_it_runs(tmp_path, monkeypatch, capsys,
                                                          changed, words):
    """Was found only at the first decision (after the spin), or in every episode of an
    evaluation as an error line: now the agent, and `effinav eval` before any worker, refuse."""
    from app.cli import main
    from effinav.agents.effinav_agent import EffiNavAgent, check_prompts
    from effinav.perception.gt_detector import GroundTruthDetector
    from effinav.vlm.oracle import OracleVLM

    check_prompts()  # the shipped templates pass
    monkeypatch.setenv(PROMPTS_DIR_ENV, str(shipped_copy(tmp_path, **changed)))
    with pytest.raises(PromptError, match=re.escape(words)):
        check_prompts()
    with pytest.raises(PromptError, match=re.escape(words)):
        EffiNavAgent(OracleVLM(), GroundTruthDetector())
    out = tmp_path / "run"
    episodes = shared_path("habitat", "objectnav_hm3d_v2_val_mini", "val_mini.json.gz")
    assert main(["eval", "--episodes", str(episodes), "--agent", "effinav",
                 "--out", str(out)]) == 2
    assert words in capsys.readouterr().err
    assert not out.exists()


def test_a_broken_detect_template_stops_the_vlm_detector_before_it_runs(tmp_path,
                                                                        monkeypatch):
    from effinav.perception.qwen_detector import VLMDetector
    from effinav.vlm.replay import ReplayVLM

    answers = tmp_path / "answers.jsonl"
    answers.write_text('{"answer": "[]"}\n')
    monkeypatch.setenv(PROMPTS_DIR_ENV, str(shipped_copy(
        tmp_path, detect="Find the {goal} in {colour}.")))
    with pytest.raises(PromptError, match="'detect' needs field.s. colour"):
        VLMDetector(ReplayVLM(answers))
