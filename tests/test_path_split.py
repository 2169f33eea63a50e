"""Where a run's metres went (effinav.eval.path_split): the split of each success's path into
searching and approaching (and, of the search, the part driven on fallbacks), summed, and
shown in the report and in --compare."""

from __future__ import annotations

import pytest

from effinav.eval.compare import compare_runs
from effinav.eval.path_split import PathSplit, episode_split, path_split
from effinav.eval.report import render_report
from effinav.eval.summary import summarize_run


def line(episode: str, success=True, start=6.0, searched=7.0, search_progress=3.0,
         approached=3.0, approach_progress=3.0, spl=None, fallback=(1.0, 0.5)) -> dict:
    """A result line, ``start`` m from the goal: ``searched`` m of searching moves brought it
    ``search_progress`` m nearer, ``approached`` m of approach the rest of the way (None:
    the env did not know the distance). ``fallback``: (driven, progress) of the search on
    fallback frontiers; None for a line written before those fields existed."""
    evidence = {"search_path_length": searched, "search_progress": search_progress,
                "approach_path_length": approached, "approach_progress": approach_progress}
    if fallback is not None:
        evidence.update(fallback_path_length=fallback[0], fallback_progress=fallback[1])
    path = searched + approached
    if spl is None:
        spl = start / max(path, start) if success else 0.0
    return {"episode_id": episode, "scene_id": "s", "goal": "bed", "success": success,
            "spl": spl, "path_length": path, "geodesic_distance": start, "steps": 60,
            "failure": None if success else "Timeout", "vlm_calls": 4, "evidence": evidence}


def test_one_episode_splits_into_searching_and_approaching():
    assert episode_split(line("a")) == (7.0, 3.0, 3.0, 3.0, 1.0, 0.5)


def test_the_fallback_share_sums_where_every_line_has_it():
    split = path_split([line("a"), line("b", fallback=(2.5, -1.0))])
    assert (split.fallback_driven, split.fallback_progress) == (3.5, -0.5)
    assert split.fallback_excess == pytest.approx(4.0)
    older = path_split([line("a"), line("b", fallback=None)])  # a run resumed across versions
    assert older.episodes == 2 and older.search_driven == pytest.approx(14.0)
    assert older.fallback_driven is None and older.fallback_excess is None
    assert PathSplit.from_json(older.as_json()) == older


def test_the_two_excesses_add_up_to_the_paths_excess_over_the_shortest():
    lines = [line("a"), line("b", start=4.0, searched=2.0, search_progress=-1.0,
                              approached=10.5, approach_progress=5.0),
             line("c", start=5.0, searched=1.0, search_progress=1.0, approached=4.0,
                  approach_progress=4.0)]
    split = path_split(lines)
    assert split.episodes == 3
    total_excess = sum(x["path_length"] - x["geodesic_distance"] for x in lines)
    assert split.search_excess + split.approach_excess == pytest.approx(total_excess)
    assert split.search_driven == pytest.approx(10.0)
    assert split.search_progress == pytest.approx(3.0)  # b's search led 1 m away
    assert split.approach_excess == pytest.approx(5.5)


@pytest.mark.parametrize("bad", [
    line("failed", success=False),
    line("no distance", search_progress=None, approach_progress=None),  # a real robot
    {"episode_id": "old", "scene_id": "s", "success": True, "spl": 0.5, "path_length": 8.0,
     "geodesic_distance": 4.0, "evidence": {"vlm_errors": 0}},  # written before the split
])
def test_lines_the_split_cannot_apply_to_are_left_out(bad):
    assert episode_split(bad) is None
    assert path_split([bad]) is None
    assert path_split([bad, line("a")]).episodes == 1


def test_summary_and_report_carry_the_split():
    lines = [line("a"), line("b", searched=2.0, search_progress=2.0, approached=4.0,
                             approach_progress=4.0)]
    summary = summarize_run(lines, {"agent": "effinav", "vlm": "oracle", "max_steps": 500})
    assert PathSplit.from_json(summary["path_split"]) == path_split(lines)
    report = render_report(summary)
    assert "## Where the path went" in report
    assert "| effinav + oracle | 2 | 9.0 | 5.0 | 4.0 | 2.0 | 1.0 | 7.0 | 7.0 | 0.0 |" in report
    older = render_report(summarize_run([line("a", fallback=None)], {"agent": "effinav"}))
    assert "| effinav | 1 | 7.0 | 3.0 | 4.0 | - | - | 3.0 | 3.0 | 0.0 |" in older
    old = summarize_run([{**x, "evidence": {}} for x in lines], {"agent": "frontier"})
    assert old["path_split"] is None and "Where the path went" not in render_report(old)


def test_compare_splits_both_runs_over_the_episodes_both_succeeded_in():
    frontier = [line(k, searched=s, success=ok, fallback=(0.0, 0.0))
                for k, s, ok in (("a", 11.0, True), ("b", 5.0, True), ("c", 7.0, False))]
    effinav = [line("a"), line("b", success=False), line("c")]
    text = compare_runs("frontier", frontier, "effinav", effinav)
    assert "Where the path went, on the 1 episodes both succeeded in." in text
    assert "| A | 1 | 11.0 | 3.0 | 8.0 | 0.0 | 0.0 | 3.0 | 3.0 | 0.0 |" in text
    assert "| B | 1 | 7.0 | 3.0 | 4.0 | 1.0 | 0.5 | 3.0 | 3.0 | 0.0 |" in text
    assert "Where the path went" not in compare_runs(
        "old", [{**x, "evidence": {}} for x in frontier], "effinav", effinav)
