"""Every DESIGN.md entity path a real run writes is there, with the archetype the table says.

One ``effinav run`` of the frontier agent in a generated house where it finds the goal, read
back with the app's reader; the scripted episode covers the VLM and candidate entities the
built-in agents never produce.
"""

from __future__ import annotations

import json

import pytest

from app.cli import main
from app.recording_reader import Recording
from tests.app_fixtures import scripted_recording

ARCHETYPES = {
    "camera/rgb": "EncodedImage", "camera/depth": "EncodedDepthImage",
    "camera/candidates": "SegmentationImage", "camera/candidates/labels": "Points2D",
    "camera/detections": "Boxes2D", "camera/goal_mask": "SegmentationImage",
    "vlm/ego/image": "EncodedImage", "vlm/ego/prompt": "TextDocument",
    "vlm/ego/answer": "TextDocument", "vlm/check/image": "EncodedImage",
    "vlm/check/prompt": "TextDocument", "vlm/check/answer": "TextDocument",
    "map/occupancy": "SegmentationImage", "map/explored": "Scalars", "map/frontiers": "Points2D",
    "map/agent": "Points2D", "map/path": "LineStrips2D", "map/destination": "Points2D",
    "map/goal": "Points2D", "agent/mode": "StateChange", "log": "TextLog",
    "events": "Event", "description": "TextDocument", "episode/outcome": "TextDocument",
}
"""DESIGN.md's "Rerun conventions" table, entity by entity (plus the structured events)."""
EVERY_RUN = {"camera/rgb", "camera/depth", "map/occupancy", "map/explored", "map/agent",
             "agent/mode", "log", "description", "episode/outcome"}
MOVING_RUN = {"map/path", "map/destination"}
"""Written once the agent plans a path, i.e. whenever it moved at all."""


@pytest.fixture(scope="module")
def frontier_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "frontier.rrd"
    assert main(["run", "--env", "sim", "--agent", "frontier", "--goal", "bed", "--seed", "2",
                 "--max-steps", "60", "--out", str(out)]) == 0
    return Recording(out)


def check_archetypes(recording: Recording) -> None:
    for entity in recording.entities():
        if not any(row.step is not None for row in recording.rows(entity)):
            continue  # static only, e.g. the candidates' annotation context
        if entity in ARCHETYPES:
            assert ARCHETYPES[entity] in recording.archetypes(entity), entity
        if entity.startswith("metrics/"):
            assert recording.archetypes(entity) == {"Scalars"}, entity


@pytest.mark.slow
def test_a_real_run_writes_the_design_entities(frontier_run):
    check_archetypes(frontier_run)
    expected = set(EVERY_RUN)
    result = json.loads(frontier_run.rows("episode/outcome")[-1].first("TextDocument:text"))
    if result["path_length"] > 0:
        expected |= MOVING_RUN
    assert expected <= set(frontier_run.entities())
    assert {"metrics/path_length", "metrics/distance_to_goal"} <= set(frontier_run.entities())
    assert frontier_run.has_blueprint


@pytest.mark.slow
def test_depth_is_lossless_png_and_rgb_is_jpeg(frontier_run):
    depth = frontier_run.rows("camera/depth")[0]
    assert depth.first("EncodedDepthImage:media_type") == "image/png"
    assert depth.first("EncodedDepthImage:meter") == 1000.0
    assert depth.blob("EncodedDepthImage:blob")[:8] == b"\x89PNG\r\n\x1a\n"
    rgb = frontier_run.rows("camera/rgb")[0]
    assert rgb.first("EncodedImage:media_type") == "image/jpeg"
    assert rgb.blob()[:2] == b"\xff\xd8"


def test_the_scripted_episode_writes_the_vlm_entities(tmp_path):
    recording = Recording(scripted_recording(tmp_path / "scripted.rrd"))
    check_archetypes(recording)
    assert set(ARCHETYPES) <= set(recording.entities())
