"""The saved blueprints show the entity paths the logger writes (DESIGN.md conventions)."""

from __future__ import annotations

import rerun.blueprint as rrb

from app.blueprint import compare_blueprint, episode_blueprint

DESIGN_ORIGINS = {"/camera", "/map", "/log", "/metrics", "/agent/mode", "/description",
                  "/vlm/ego/image", "/vlm/ego/prompt", "/vlm/ego/answer", "/vlm/check/image",
                  "/vlm/check/prompt", "/vlm/check/answer", "/episode/outcome"}


def views(container) -> list:
    found = []
    for item in container.contents:
        found += views(item) if isinstance(item, rrb.Container) else [item]
    return found


def test_episode_blueprint_shows_every_part_of_the_run():
    shown = views(episode_blueprint().root_container)
    assert DESIGN_ORIGINS <= {str(v.origin) for v in shown}
    kinds = {type(v).__name__ for v in shown}
    assert {"Spatial2DView", "TimeSeriesView", "TextLogView", "StateTimelineView",
            "TextDocumentView"} <= kinds
    camera = next(v for v in shown if str(v.origin) == "/camera" and v.name == "camera")
    assert "$origin/candidates/**" in camera.contents and "$origin/detections" in camera.contents
    choices = next(v for v in shown if v.name == "choices")
    assert isinstance(choices, rrb.DataframeView) and str(choices.origin) == "/agent/choice"
    map_view = next(v for v in shown if str(v.origin) == "/map")
    assert {"$origin/path", "$origin/agent/**", "$origin/frontiers"} <= set(map_view.contents)


def test_compare_blueprint_puts_the_runs_side_by_side():
    root = compare_blueprint().root_container
    assert isinstance(root, rrb.Horizontal)
    run_a, run_b = (views(column) for column in root.contents[:2])
    assert {str(v.origin) for v in run_a} == {
        str(v.origin).replace("/b/", "/a/", 1) for v in run_b}
    assert all(str(v.origin).startswith("/a/") for v in run_a)
    overlaid = [v for v in views(root.contents[2]) if isinstance(v, rrb.TimeSeriesView)]
    assert "/b/metrics/distance_to_goal" in overlaid[0].contents
