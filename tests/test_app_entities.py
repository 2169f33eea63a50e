"""Every DESIGN.md entity path a real run writes is there, with the archetype the table says.

One ``effinav run`` of the frontier agent in a generated house where it finds the goal, read
back with the app's reader; the scripted episode covers the VLM and candidate entities the
built-in agents never produce.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from app.recording_reader import Recording
from tests.app_fixtures import (
    DECISION_STEP,
    HEIGHT,
    LEFT_OUT_STEP,
    WIDTH,
    scripted_recording,
)

ARCHETYPES = {
    "camera/rgb": "EncodedImage", "camera/depth": "EncodedDepthImage",
    "camera/candidates": "SegmentationImage", "camera/candidates/labels": "Points2D",
    "camera/candidates/not_offered": "Points2D", "agent/not_offered": "NotOffered",
    "agent/choice": "Choice", "agent/choice/cost": "ChoiceCost",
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


def readme_entities() -> tuple[set[str], str]:
    """The entity paths the README's table under "Entity paths:" names in its first column
    (``vlm/ego/image|prompt|answer`` stands for three), and the whole table's text."""
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    table = readme.split("Entity paths:", 1)[1].split("\n\n", 2)[1]
    names = set()
    for row in table.splitlines()[2:]:
        for name in re.findall(r"`([^`]+)`", row.split(" | ")[0]):
            base, _, last = name.rpartition("/")
            names |= {f"{base}/{part}" if base else part for part in last.split("|")}
    return names, table


def is_documented(entity: str, names: set[str], table: str) -> bool:
    if entity in names or entity.startswith("__"):  # Rerun's own recording properties
        return True
    if entity.startswith("metrics/"):  # the metrics row names each one
        row = next(r for r in table.splitlines() if r.startswith("| `metrics/...` |"))
        return f"`{entity.removeprefix('metrics/')}`" in row
    look_around = re.fullmatch(r"(vlm/\w+)/image_\d+", entity)  # one image per extra view
    return bool(look_around) and "`vlm/ego/image_2`" in table


@pytest.mark.slow
def test_the_readme_table_names_every_entity_a_recording_holds(frontier_run, tmp_path):
    """metrics/explored was documented while the logger wrote map/explored: a reader looking
    for it found nothing. Every entity of a real run and of the scripted episode must be in
    the table (metrics by name, look-around images by the first one)."""
    names, table = readme_entities()
    assert {"camera/rgb", "vlm/ego/answer", "agent/choice/cost"} <= names
    scripted = Recording(scripted_recording(tmp_path / "scripted.rrd"))
    entities = set(frontier_run.entities()) | set(scripted.entities())
    assert {e for e in entities if not is_documented(e, names, table)} == set()
    assert not is_documented("metrics/explored", names, table)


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


def test_regions_left_out_before_asking_are_grey_and_say_why(tmp_path):
    recording = Recording(scripted_recording(tmp_path / "scripted.rrd"))

    def at(entity, step):
        return next(row for row in recording.rows(entity) if row.step == step)

    classes = np.frombuffer(at("camera/candidates", DECISION_STEP).blob(
        "SegmentationImage:buffer"), np.uint8).reshape(HEIGHT, WIDTH)
    assert set(classes[0, :10]) == {255} and set(classes[0, 40:]) == {1}  # 2 grey, 1 offered
    left_out = at("camera/candidates/not_offered", DECISION_STEP)
    assert left_out.values("Points2D:labels") == ["2 not offered: explored"]  # not 3: a view
    # to the left is not this image; the structured list holds both
    assert at("agent/not_offered", DECISION_STEP).values("NotOffered:region") == [2, 3]
    assert at("camera/candidates/labels", DECISION_STEP).values("Points2D:labels") == ["1"]
    # Next step nothing is offered: the number "1" must not linger over the new image.
    assert at("camera/candidates/labels", LEFT_OUT_STEP).first("Clear:is_recursive")
    assert at("camera/candidates/not_offered", LEFT_OUT_STEP).values("Points2D:labels") == [
        "1 not offered: unreachable"]
