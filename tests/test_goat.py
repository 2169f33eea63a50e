"""GOAT-Bench scene files read as multi-goal ObjectNav episodes (object subtasks only)."""

from __future__ import annotations

import gzip
import json
import math
import re

import pytest

from effinav.episodes import read_episodes
from effinav.episodes.goat import episodes_from_goat, goat_category, is_goat_document

GOAT = ("habitat", "goat_bench_val_unseen", "DYehNKdT76V.json.gz")


@pytest.fixture
def goat_file(shared_data):
    return shared_data(*GOAT)


@pytest.fixture
def raw(goat_file):
    with gzip.open(goat_file, "rt", encoding="utf-8") as f:
        return json.load(f)


def test_every_episode_of_the_real_file_is_read(goat_file, raw):
    episodes = read_episodes(goat_file)
    assert len(raw["episodes"]) == 10
    assert [e.episode_id for e in episodes] == [str(r["episode_id"]) for r in raw["episodes"]]
    assert all(e.scene_id == "hm3d/val//00843-DYehNKdT76V/DYehNKdT76V.basis.glb" for e in episodes)
    assert all(e.scene_dataset_config.endswith("hm3d_annotated_basis.scene_dataset_config.json")
               for e in episodes)


def test_subtasks_are_the_object_goals_in_file_order(goat_file, raw):
    for episode, source in zip(read_episodes(goat_file), raw["episodes"], strict=True):
        objects = [(i, t[0]) for i, t in enumerate(source["tasks"]) if t[1] == "object"]
        assert episode.info["goat_task_indices"] == [i for i, _ in objects]
        assert episode.info["goat_categories"] == [c for _, c in objects]
        assert episode.goal_categories == [goat_category(c) for _, c in objects]
        assert episode.object_category == episode.goal_categories[0]
        for index in episode.info["goat_task_indices"]:
            assert source["tasks"][index][1] == "object"  # never a description or image goal


def test_the_first_episode_by_hand(goat_file):
    # tasks: microwave description, microwave object, microwave image, island description,
    # microwave object -> the object subtasks are tasks 1 and 4, microwave twice.
    first = read_episodes(goat_file)[0]
    assert first.goal_categories == ["microwave", "microwave"]
    assert first.info["goat_task_indices"] == [1, 4]
    (goal,) = first.goals
    assert goal.object_id == 238 and goal.object_name == "microwave_238"
    assert goal.object_category == "microwave"
    # Habitat [4.59917, 1.47974, -2.52614] is our (x, -z, y).
    assert goal.position == pytest.approx((4.59917, 2.52614, 1.47974))
    assert len(goal.view_points) == 10 and goal.view_points[0].iou == pytest.approx(0.88032)
    assert goal.view_points[0].pose.x == pytest.approx(4.53906)
    assert goal.view_points[0].pose.y == pytest.approx(2.05176)
    assert goal.view_points[0].floor_height == pytest.approx(0.03651)


def test_repeated_categories_stay_where_the_file_repeats_them(goat_file):
    by_id = {e.episode_id: e for e in read_episodes(goat_file)}
    assert by_id["2"].goal_categories == ["island", "island", "island"]
    assert by_id["5"].goal_categories == ["microwave", "island", "island", "microwave"]
    assert by_id["7"].goal_categories == ["microwave"] * 4
    for episode in by_id.values():  # goals hold each category's instances once
        assert sorted({g.object_category for g in episode.goals}) == sorted(
            set(episode.goal_categories))
        assert len(episode.goals) == len(set(episode.goal_categories))


def test_start_coordinates_are_converted(goat_file, raw):
    episode, source = read_episodes(goat_file)[0], raw["episodes"][0]
    hx, hy, hz = source["start_position"]  # [-4.07741, 0.03651, -5.85685]
    assert (episode.start_pose.x, episode.start_pose.y) == pytest.approx((hx, -hz))
    assert episode.start_height == pytest.approx(hy)
    # [0, 0.73477, 0, -0.67832] turns theta = 2 atan2(0.73477, -0.67832) about Habitat's up;
    # our yaw is theta + pi/2, wrapped.
    theta = 2 * math.atan2(0.73477, -0.67832)
    expected = math.remainder(theta + math.pi / 2, 2 * math.pi)
    assert episode.start_pose.yaw == pytest.approx(expected, abs=1e-4)
    assert math.isnan(episode.geodesic_distance)  # GOAT files give none


def test_categories_map_to_the_vocabulary_or_stay_as_they_are():
    assert goat_category("picture") == "painting"
    assert goat_category("microwave") == "microwave"
    assert goat_category("island") == "island"
    assert goat_category("shower dial") == "shower dial"


def small_goat(tasks, goals=None):
    scene = "hm3d/val/00001-abc/abc.basis.glb"
    goal = {"object_category": "picture", "object_id": "painting_3", "position": [1, 2, 3],
            "view_points": []}
    return {
        "episodes": [{"episode_id": 7, "scene_id": scene, "start_position": [0, 0, 0],
                      "start_rotation": [0, 0, 0, 1], "tasks": tasks}],
        "goals": goals if goals is not None else {"abc.basis.glb_picture": [goal]},
    }


def test_open_vocabulary_names_reach_goals_and_episodes_without_object_goals_are_skipped():
    doc = small_goat([["picture", "description", "painting_3"], ["picture", "object", None]])
    assert is_goat_document(doc)
    (episode,) = episodes_from_goat(doc)
    assert episode.goal_categories == ["painting"] and episode.info["goat_categories"] == [
        "picture"]
    assert episode.goals_of("painting")[0].object_id == 3
    assert episodes_from_goat(small_goat([["picture", "image", "painting_3", 0]])) == []


def test_bad_files_name_the_episode_and_field():
    with pytest.raises(ValueError, match=r"episode '7'.*no key 'abc.basis.glb_picture'"):
        episodes_from_goat(small_goat([["picture", "object"]], goals={}))
    with pytest.raises(ValueError, match=r"episode '7': tasks\[0\]"):
        episodes_from_goat(small_goat(["picture"]))
    doc = small_goat([["picture", "object"]])
    del doc["episodes"][0]["start_rotation"]
    with pytest.raises(ValueError, match="'start_rotation' is missing"):
        episodes_from_goat(doc)


def test_a_malformed_goat_file_names_the_file_and_the_episode(tmp_path):
    doc = small_goat([["picture", "object"]])
    doc["goals"]["abc.basis.glb_picture"][0]["position"] = "here"
    doc["episodes"].append("a string")
    path = tmp_path / "goat.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=re.escape(f"{path}: GOAT episode '7': ")):
        read_episodes(path)  # was a bare ValueError from deep in the coordinate conversion
    doc["goals"]["abc.basis.glb_picture"][0]["position"] = [1, 2, 3]
    path.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=re.escape(
            f"{path}: GOAT episode 2 of the file is str 'a string', not a JSON object")):
        read_episodes(path)


def test_objectnav_files_are_not_mistaken_for_goat(shared_data):
    path = shared_data("habitat", "objectnav_hm3d_v2_val_mini", "val_mini.json.gz")
    episodes = read_episodes(path)
    assert len(episodes) == 30 and all("goat_task_indices" not in e.info for e in episodes)
    assert not is_goat_document({"episodes": [], "goals_by_category": {}})
