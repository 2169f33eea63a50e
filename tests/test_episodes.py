"""ObjectNav episodes: the Habitat frame conversion, Habitat files (real ones included), the
scene ids and the episode maker."""

from __future__ import annotations

import dataclasses
import functools
import gzip
import json
import math

import numpy as np
import pytest

from effinav.episodes import (
    GoalInstance,
    ObjectNavEpisode,
    SceneUnavailableError,
    ViewPoint,
    episodes_info,
    make_episodes,
    make_episodes_for_generated,
    make_episodes_for_procthor,
    merge_episodes,
    read_episodes,
    resolve_scene,
    validate_episode,
    write_episodes,
)
from effinav.episodes.habitat_frame import (
    position_from_habitat,
    position_to_habitat,
    yaw_from_habitat,
    yaw_to_habitat,
)
from effinav.sim.categories import CATEGORIES, HM3D_CATEGORIES
from effinav.sim.house import Box, House, HouseObject, Room, Wall
from effinav.sim.navgrid import geodesic_distance, goal_cells, largest_component, navigable_grid
from effinav.types import Pose

HM3D = ("habitat", "objectnav_hm3d_v2_val_mini", "val_mini.json.gz")


def rect(x0, y0, x1, y1):
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)


def wall(x0, y0, x1, y1, h=2.5):
    return Wall(Box(((x0 + x1) / 2, (y0 + y1) / 2, h / 2), (x1 - x0, y1 - y0, h)))


def two_rooms_and_closet() -> House:
    """Two 5 x 4 m rooms joined by a 1 m doorway (x = 5, y in [1.5, 2.5]), and a sealed
    1.5 x 1.5 m closet beyond x = 10 holding a toilet nobody can reach."""
    rooms = [
        Room(0, "bedroom", rect(0, 0, 5, 4)),
        Room(1, "living room", rect(5, 0, 10, 4)),
        Room(2, "bathroom", rect(10.1, 0, 11.6, 1.5)),
    ]
    walls = [
        wall(-0.1, -0.1, 11.7, 0), wall(-0.1, 4, 10.1, 4.1), wall(-0.1, 0, 0, 4),
        wall(4.95, 0, 5.05, 1.5), wall(4.95, 2.5, 5.05, 4), wall(10, 0, 10.1, 4),
        wall(10.1, 1.5, 11.7, 1.6), wall(11.6, 0, 11.7, 1.5),
    ]
    objects = [
        HouseObject(0, "bed", Box((1.0, 2.0, 0.3), (1.8, 2.0, 0.6)), 0),
        HouseObject(1, "chair", Box((8.0, 3.0, 0.45), (0.5, 0.5, 0.9)), 1),
        HouseObject(2, "chair", Box((9.0, 0.6, 0.45), (0.5, 0.5, 0.9)), 1),
        HouseObject(3, "toilet", Box((11.0, 0.7, 0.4), (0.4, 0.6, 0.8)), 2),
        HouseObject(4, "object", Box((7.0, 1.0, 0.2), (0.3, 0.3, 0.4)), 1),
    ]
    return House("test", rooms, walls, objects)


@functools.lru_cache(maxsize=1)
def _read_cached(path: str) -> tuple[ObjectNavEpisode, ...]:
    return tuple(read_episodes(path))


@pytest.fixture
def hm3d(shared_data):
    """The real val_mini episodes, read once per session (they are not to be mutated)."""
    return list(_read_cached(str(shared_data(*HM3D))))


@pytest.fixture(scope="module")
def made():
    house = two_rooms_and_closet()
    return house, make_episodes([("test/0", house)], per_house=30, seed=7)


def assert_same_episodes(a, b):
    """Equal, except yaws, which pass through a quaternion and may differ by rounding."""
    def yaw_free(pose):
        return pose.x, pose.y

    def close_yaws(ya, yb):
        assert np.abs(np.remainder(np.subtract(ya, yb) + np.pi, 2 * np.pi) - np.pi).max(
            initial=0.0) < 1e-9

    assert len(a) == len(b)
    for ea, eb in zip(a, b, strict=True):
        plain = dict(start_pose=None, goals=None)
        assert dataclasses.replace(ea, **plain) == dataclasses.replace(eb, **plain)
        assert yaw_free(ea.start_pose) == yaw_free(eb.start_pose)
        close_yaws([ea.start_pose.yaw], [eb.start_pose.yaw])
        assert len(ea.goals) == len(eb.goals)
        for ga, gb in zip(ea.goals, eb.goals, strict=True):
            no_views = dict(view_points=())
            assert dataclasses.replace(ga, **no_views) == dataclasses.replace(gb, **no_views)
            assert [(yaw_free(v.pose), v.floor_height, v.iou) for v in ga.view_points] == [
                (yaw_free(v.pose), v.floor_height, v.iou) for v in gb.view_points]
            close_yaws([v.pose.yaw for v in ga.view_points], [v.pose.yaw for v in gb.view_points])


# --- the Habitat frame ----------------------------------------------------------------------

def habitat_forward(quat_xyzw):
    """Where a Habitat rotation turns the -z axis, by the rotation matrix of the quaternion."""
    x, y, z, w = quat_xyzw
    m = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    return m @ np.array([0.0, 0.0, -1.0])


def test_positions_convert_and_round_trip():
    assert position_from_habitat([1.0, 2.0, 3.0]) == (1.0, -3.0, 2.0)
    assert position_to_habitat((1.0, -3.0, 2.0)) == [1.0, 2.0, 3.0]
    p = (0.3, -7.25, 1.5)
    assert position_from_habitat(position_to_habitat(p)) == p


@pytest.mark.parametrize("theta", [0.0, 0.4, math.pi / 2, 2.0, -2.9, math.pi])
def test_rotation_theta_about_up_is_yaw_theta_plus_half_pi(theta):
    quat = [0.0, math.sin(theta / 2), 0.0, math.cos(theta / 2)]
    yaw = yaw_from_habitat(quat)
    assert math.remainder(yaw - (theta + math.pi / 2), 2 * math.pi) == pytest.approx(0, abs=1e-12)
    # The Habitat forward vector, carried into our frame, is our heading.
    fx, _, fz = habitat_forward(quat)
    np.testing.assert_allclose(position_from_habitat([fx, 0.0, fz])[:2], Pose(0, 0, yaw).heading(),
                               atol=1e-12)
    assert math.remainder(yaw_from_habitat(yaw_to_habitat(yaw)) - yaw, 2 * math.pi) == (
        pytest.approx(0, abs=1e-12))


def test_identity_faces_plus_y_and_quaternion_sign_does_not_matter():
    assert yaw_from_habitat([0, 0, 0, 1]) == pytest.approx(math.pi / 2)
    assert yaw_from_habitat([0, -0.6, 0, -0.8]) == pytest.approx(yaw_from_habitat([0, 0.6, 0, 0.8]))
    with pytest.raises(ValueError, match="quaternion"):
        yaw_from_habitat([0, 0, 0, 0])


# --- real Habitat files ---------------------------------------------------------------------

def test_real_hm3d_val_mini_loads(shared_data):
    path = shared_data(*HM3D)
    episodes = read_episodes(path)
    info = episodes_info(path)
    assert len(episodes) == 30 and info["episodes"] == 30
    assert sorted(info["scenes"].values()) == [15, 15]
    assert set(info["categories"]) <= set(HM3D_CATEGORIES)
    assert sum(info["categories"].values()) == 30
    for episode in episodes:
        validate_episode(episode, categories=HM3D_CATEGORIES)
        assert episode.scene_id.endswith(".basis.glb")
        assert episode.geodesic_distance > 0 and "euclidean_distance" in episode.info
        assert all(g.object_category == episode.object_category for g in episode.goals)


def test_real_split_folder_reads_too(shared_data, hm3d):
    folder = shared_data(*HM3D).parent
    assert [e.episode_id for e in read_episodes(folder)] == [e.episode_id for e in hm3d]
    assert episodes_info(folder)["episodes"] == 30


def test_real_view_points_face_their_object(hm3d):
    """Habitat's view points look at the object: a check of the rotation conversion on data."""
    errors = []
    for episode in hm3d:
        for goal in episode.goals:
            for vp in goal.view_points[:3]:
                bearing = math.atan2(goal.position[1] - vp.pose.y, goal.position[0] - vp.pose.x)
                errors.append(abs(math.remainder(bearing - vp.pose.yaw, 2 * math.pi)))
    assert len(errors) > 50 and max(errors) < math.radians(1)


def test_real_episode_values(hm3d):
    first = hm3d[0]
    # content/TEEsavR23oF.json.gz, episode 7: start [-3.99935, 0.01338, -2.67815]
    assert (first.episode_id, first.object_category) == ("7", "bed")
    assert first.start_pose.x == -3.99935 and first.start_pose.y == 2.67815
    assert first.start_height == 0.01338 and first.geodesic_distance == 5.40846
    assert len(first.goals) == 2 and first.scene_dataset_config.endswith(".json")


def test_real_files_round_trip(hm3d, tmp_path):
    episodes = hm3d
    write_episodes(tmp_path / "hm3d.json.gz", episodes)
    assert_same_episodes(read_episodes(tmp_path / "hm3d.json.gz"), episodes)


def test_habitat_scene_mesh_is_missing(hm3d):
    episode = hm3d[0]
    with pytest.raises(SceneUnavailableError) as err:
        resolve_scene(episode)
    message = str(err.value)
    assert "TEEsavR23oF.basis.glb" in message and "not available" in message
    assert "Habitat backend" in message and "effinav[habitat]" in message


# --- our own files --------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["episodes.json.gz", "episodes.json"])
def test_made_episodes_round_trip(made, tmp_path, name):
    _, episodes = made
    write_episodes(tmp_path / name, episodes)
    assert_same_episodes(read_episodes(tmp_path / name), episodes)


def test_file_follows_habitat_schema(made, tmp_path):
    _, episodes = made
    write_episodes(tmp_path / "e.json.gz", episodes)
    with gzip.open(tmp_path / "e.json.gz", "rt") as f:
        doc = json.load(f)
    assert set(doc) == {"episodes", "category_to_task_category_id",
                        "category_to_scene_annotation_category_id", "goals_by_category"}
    assert doc["category_to_task_category_id"]["chair"] == 0  # Habitat's id
    assert doc["category_to_task_category_id"]["bed"] == 1
    raw = doc["episodes"][0]
    assert raw["goals"] == [] and "geodesic_distance" in raw["info"]
    assert len(raw["start_rotation"]) == 4 and len(raw["start_position"]) == 3
    ep = episodes[0]
    assert raw["start_position"] == [ep.start_pose.x, 0.0, -ep.start_pose.y]
    assert f"0_{ep.object_category}" in doc["goals_by_category"]  # basename of "test/0"


def test_multi_goal_categories_round_trip(tmp_path):
    goals = [GoalInstance(1, "bed", (1.0, 2.0, 0.3)), GoalInstance(2, "sofa", (3.0, 1.0, 0.4))]
    episode = ObjectNavEpisode("a", "generated/1", Pose(0.5, 0.5, 0.1), "bed", 3.0, goals,
                               goal_categories=["bed", "sofa"])
    write_episodes(tmp_path / "m.json", [episode])
    (back,) = read_episodes(tmp_path / "m.json")
    assert back.goal_categories == ["bed", "sofa"] and back.goals == goals
    assert "goal_categories" not in back.info


def test_goal_key_collision_is_refused(tmp_path):
    a = ObjectNavEpisode("a", "generated/3", Pose(0, 0, 0), "bed", 2.0,
                         [GoalInstance(1, "bed", (1.0, 1.0, 0.3))])
    b = ObjectNavEpisode("b", "procthor/houses.jsonl.gz/3", Pose(0, 0, 0), "bed", 2.0,
                         [GoalInstance(9, "bed", (4.0, 1.0, 0.3))])
    with pytest.raises(ValueError, match="separate files"):
        write_episodes(tmp_path / "x.json", [a, b])


def test_merged_draws_keep_every_episode_apart_and_pool_view_points(made, tmp_path):
    """Two draws of the same house number their episodes alike and sample the goal's view
    points with their own seed; merged, both sets survive a write and a read."""
    _, first = made
    near, far = ViewPoint(Pose(1.0, 1.0, 0.0)), ViewPoint(Pose(2.0, 1.0, 0.5))
    bed = GoalInstance(4, "bed", (1.5, 2.0, 0.3))
    draw = [ObjectNavEpisode("0", "generated/5", Pose(0, 0, 0), "bed", 2.0,
                             [dataclasses.replace(bed, view_points=(near,))])]
    other = [ObjectNavEpisode("0", "generated/5", Pose(3, 0, 0), "bed", 3.0,
                              [dataclasses.replace(bed, view_points=(far, near))])]
    with pytest.raises(ValueError, match="separate files"):  # as they were
        write_episodes(tmp_path / "x.json", draw + other)
    merged = merge_episodes([first, draw, other])
    assert [e.episode_id for e in merged] == (
        [f"1-{e.episode_id}" for e in first] + ["2-0", "3-0"])
    write_episodes(tmp_path / "merged.json.gz", merged)
    back = read_episodes(tmp_path / "merged.json.gz")
    renamed = [dataclasses.replace(e, episode_id=f"1-{e.episode_id}") for e in first]
    assert_same_episodes(back[: len(first)], renamed)
    assert [e.start_pose.x for e in back[-2:]] == [0.0, 3.0]
    assert [e.goals[0].view_points for e in merged[-2:]] == [(near, far)] * 2
    assert [[(vp.pose.x, vp.pose.y) for vp in e.goals[0].view_points] for e in back[-2:]] == (
        [[(1.0, 1.0), (2.0, 1.0)]] * 2)  # yaws pass through a quaternion: compare places
    with pytest.raises(ValueError, match="at least two"):
        merge_episodes([first])


@pytest.mark.parametrize("name, content, words", [
    ("text.json", b"not json at all", "not valid JSON"),
    ("torn.json.gz", gzip.compress(b'{"episodes": []}')[:-6], "not valid gzipped JSON"),
    ("list.json", b"[1, 2]", "expected a JSON object with an 'episodes' list"),
    ("other.json", b'{"scenes": 3}', "no 'episodes' list, and no content/ folder"),
    ("latin1.json", '{"episodes": "\xe9"}'.encode("latin-1"), "not valid JSON"),
])
def test_a_file_that_is_not_an_episode_file_is_named(tmp_path, name, content, words):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(ValueError, match=f"{path} is not an episode file") as err:
        read_episodes(path)
    assert words in str(err.value)


def test_unknown_category_in_file_is_named(made, tmp_path):
    _, episodes = made
    write_episodes(tmp_path / "e.json", episodes[:1])
    doc = json.loads((tmp_path / "e.json").read_text())
    doc["episodes"][0]["object_category"] = "unicorn"
    (tmp_path / "e.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="unicorn") as err:
        read_episodes(tmp_path / "e.json")
    assert repr(episodes[0].episode_id) in str(err.value)


def test_missing_field_is_named(tmp_path):
    doc = {"episodes": [{"episode_id": "5", "scene_id": "generated/1", "object_category": "bed",
                         "info": {"geodesic_distance": 1.0}, "goals": [],
                         "start_rotation": [0, 0, 0, 1]}],
           "goals_by_category": {"1_bed": []}}
    (tmp_path / "e.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"episode '5': field 'start_position' is missing"):
        read_episodes(tmp_path / "e.json")


def _entry(**changed) -> dict:
    """One well-formed episode entry (its goal inline), with ``changed`` fields replaced."""
    entry = {"episode_id": "5", "scene_id": "generated/1", "object_category": "bed",
             "info": {"geodesic_distance": 1.0}, "start_position": [0.0, 0.0, 0.0],
             "start_rotation": [0, 0, 0, 1],
             "goals": [{"object_id": 3, "object_category": "bed", "position": [1.0, 0.0, 2.0],
                        "view_points": []}]}
    entry.update(changed)
    return entry


@pytest.mark.parametrize("doc, words", [
    ({"episodes": [_entry(), 7]}, "episode 2 of the file is int 7, not a JSON object"),
    ({"episodes": [{k: v for k, v in _entry().items() if k != "episode_id"}]},
     "episode 1 of the file: field 'episode_id' is missing"),
    ({"episodes": [_entry(info={"geodesic_distance": "far"})]},
     "episode '5': a field has the wrong kind of value (could not convert string to float"),
    ({"episodes": [_entry(info=5)]}, "episode '5': a field has the wrong kind of value"),
    ({"episodes": [_entry(goals=[{"object_category": "bed", "position": [1, 0, 2]}])]},
     "episode '5': field 'object_id' is missing"),
    ({"episodes": [_entry(goals=[])], "goals_by_category": {"1_bed": 3}},
     "goals_by_category['1_bed']: a field has the wrong kind of value"),
    ({"episodes": [_entry(start_position=[0.0])]}, "episode '5': bad start_position"),
])
def test_a_malformed_entry_names_the_file_the_episode_and_the_field(tmp_path, doc, words):
    """Each was a KeyError, TypeError or AttributeError from deep inside the reader (a
    traceback from `effinav episodes info`), naming neither the file nor the episode."""
    path = tmp_path / "e.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ValueError) as err:
        read_episodes(path)
    assert str(err.value).startswith(f"{path}: {words}"), str(err.value)


def test_the_well_formed_entry_of_those_reads(tmp_path):
    path = tmp_path / "e.json"
    path.write_text(json.dumps({"episodes": [_entry()]}))
    (episode,) = read_episodes(path)
    assert episode.episode_id == "5" and episode.goals[0].object_id == 3


# --- the episode maker ----------------------------------------------------------------------

def test_made_episodes_are_valid(made):
    house, episodes = made
    nav = navigable_grid(house)
    component = largest_component(nav.free)
    assert len(episodes) == 30 and [e.episode_id for e in episodes] == [str(i) for i in range(30)]
    assert {e.object_category for e in episodes} == {"bed", "chair"}  # toilet sealed, no object
    for episode in episodes:
        validate_episode(episode, nav, CATEGORIES)
        row, col = nav.spec.to_cell(episode.start_pose.x, episode.start_pose.y)
        assert component[row, col]
        footprints = [house.objects[g.object_id].box.footprint() for g in episode.goals]
        assert {g.object_id for g in episode.goals} == {
            o.instance_id for o in house.objects_of(episode.object_category)}
        target = goal_cells(nav, footprints, 1.0)
        d = geodesic_distance(nav, episode.start_pose.xy, target)
        assert d == pytest.approx(episode.geodesic_distance)
        assert 1.0 <= episode.geodesic_distance <= 30.0
        assert episode.info["closest_goal_object_id"] in {g.object_id for g in episode.goals}
        closest = house.objects[episode.info["closest_goal_object_id"]]
        assert episode.info["euclidean_distance"] == pytest.approx(math.dist(
            (*episode.start_pose.xy, 0.0), closest.box.center))  # Habitat's: to the centre
        for goal in episode.goals:
            assert 1 <= len(goal.view_points) <= 4
            for vp in goal.view_points:
                assert target[nav.spec.to_cell(vp.pose.x, vp.pose.y)]


def test_band_is_respected():
    house = two_rooms_and_closet()
    episodes = make_episodes([("test/0", house)], 20, seed=1, geodesic_band=(4.0, 6.0))
    assert len(episodes) == 20
    assert all(4.0 <= e.geodesic_distance <= 6.0 for e in episodes)
    assert make_episodes([("test/0", house)], 5, seed=1, geodesic_band=(50.0, 60.0)) == []


def test_reproducible_by_seed(made):
    house, episodes = made
    again = make_episodes([("test/0", house)], per_house=30, seed=7)
    assert again == episodes
    other = make_episodes([("test/0", house)], per_house=30, seed=8)
    assert [e.start_pose for e in other] != [e.start_pose for e in episodes]
    # A house's episodes do not depend on the houses before it.
    two = make_episodes([("test/1", house), ("test/0", house)], per_house=30, seed=7)
    assert [e.start_pose for e in two[30:]] == [e.start_pose for e in episodes]


def test_categories_are_checked():
    house = two_rooms_and_closet()
    only_beds = make_episodes([("t", house)], 5, seed=0, categories=["bed"])
    assert {e.object_category for e in only_beds} == {"bed"}
    assert make_episodes([("t", house)], 5, seed=0, categories=["toilet"]) == []
    aliases = make_episodes([("t", house)], 3, seed=0, categories=["beds", "couch"])
    assert {e.object_category for e in aliases} == {"bed"}  # no sofa in the house
    with pytest.raises(ValueError, match="unicorn"):
        make_episodes([("t", house)], 5, seed=0, categories=["unicorn"])
    with pytest.raises(ValueError, match="'object'"):
        make_episodes([("t", house)], 5, seed=0, categories=["object"])


def test_bad_start_names_the_episode_and_field(made):
    house, episodes = made
    nav = navigable_grid(house)
    bad = dataclasses.replace(episodes[3], start_pose=Pose(5.0, 0.5, 0.0))  # inside a wall
    with pytest.raises(ValueError, match=r"episode '3': start_pose \(5\.000, 0\.500\)"):
        validate_episode(bad, nav)
    unknown = dataclasses.replace(episodes[3], object_category="unicorn",
                                  goal_categories=["unicorn"])
    with pytest.raises(ValueError, match="episode '3': object_category 'unicorn'"):
        validate_episode(unknown, nav, CATEGORIES)
    far = dataclasses.replace(episodes[3], geodesic_distance=math.inf)
    with pytest.raises(ValueError, match="episode '3': geodesic_distance"):
        validate_episode(far)


def test_procthor_scene_needs_its_files():
    episode = ObjectNavEpisode("0", "procthor/houses-train.jsonl.gz/3", Pose(0, 0, 0), "bed", 1.0,
                               [GoalInstance(1, "bed", (0.0, 0.0, 0.0))])
    with pytest.raises(SceneUnavailableError, match="pass --houses FILE"):
        resolve_scene(episode)
    with pytest.raises(ValueError, match="not 'generated/<seed>'"):
        resolve_scene(dataclasses.replace(episode, scene_id="generated/abc"))


# --- generated and ProcTHOR houses ----------------------------------------------------------

def test_generated_episodes_rebuild_their_house():
    episodes = make_episodes_for_generated([0, 1], per_house=3, seed=0, categories=["bed"])
    assert len(episodes) == 6 and {e.scene_id for e in episodes} == {"generated/0", "generated/1"}
    for episode in episodes:
        assert episode.object_category == "bed"
        assert episode.info["generator"] == {"num_rooms": None, "required_categories": ["bed"]}
        house = resolve_scene(episode)
        assert house.house_id == f"gen-{episode.scene_id.split('/')[1]}"
        validate_episode(episode, navigable_grid(house), CATEGORIES)
        assert {g.object_id for g in episode.goals} == {o.instance_id for o in
                                                        house.objects_of("bed")}
    assert make_episodes_for_generated(2, 3, seed=0, categories=["bed"]) == episodes


def test_real_procthor_episodes(shared_data, tmp_path):
    houses = shared_data("procthor", "houses-train.jsonl.gz")
    assets = shared_data("procthor", "asset-database.json")
    episodes = make_episodes_for_procthor(houses, assets, 3, seed=0, indices=[2],
                                          categories=["chair", "bed", "sofa", "counter"])
    assert len(episodes) == 3
    assert {e.scene_id for e in episodes} == {"procthor/houses-train.jsonl.gz/2"}
    write_episodes(tmp_path / "p.json.gz", episodes)
    back = read_episodes(tmp_path / "p.json.gz")
    assert_same_episodes(back, episodes)
    house = resolve_scene(back[0], procthor_houses=houses.parent, procthor_assets=assets)
    nav = navigable_grid(house)
    for episode in back:
        validate_episode(episode, nav, CATEGORIES)
    with pytest.raises(ValueError, match=r"no house at indices \[99\]"):
        make_episodes_for_procthor(houses, assets, 1, seed=0, indices=[99])


def test_goals_no_camera_can_see_are_left_out():
    """A pillow inside the bounding box of a bed (as ProcTHOR's box model puts it) cannot be
    seen from anywhere: no episode may ask for it, unless the check is switched off."""
    from tests.sim_fixtures import box_room

    bed = HouseObject(1, "bed", Box((3.0, 1.5, 0.45), (2.0, 1.6, 0.9)), room_id=0)
    pillow = HouseObject(2, "pillow", Box((3.0, 1.5, 0.6), (0.5, 0.3, 0.12)), room_id=0)
    lamp = HouseObject(3, "floor lamp", Box((0.5, 2.5, 0.8), (0.3, 0.3, 1.6)), room_id=0)
    house = box_room(6.0, 3.0, [bed, pillow, lamp])
    band = (0.0, 30.0)
    assert make_episodes([("box", house)], 2, 0, categories=["pillow"], geodesic_band=band) == []
    hidden = make_episodes([("box", house)], 2, 0, categories=["pillow"], geodesic_band=band,
                           require_visible=False)
    assert len(hidden) == 2
    seen = make_episodes([("box", house)], 2, 0, categories=["bed", "floor lamp"],
                         geodesic_band=band)
    assert len(seen) == 2 and {e.object_category for e in seen} <= {"bed", "floor lamp"}


def _goal_seen_in_start_spin(house, episode) -> bool:
    """Spin the built-in simulator 12 x 30 degrees at the episode's start, as the agents do,
    and ask the ground-truth detector about every frame."""
    from effinav.envs.sim_env import SimEnv
    from effinav.perception.gt_detector import GroundTruthDetector

    env, detector = SimEnv(house), GroundTruthDetector()
    frames = [env.reset(episode)] + [env.step("turn_left") for _ in range(11)]
    return any(detector.detect(frame, episode.object_category) for frame in frames)


def test_every_episode_records_how_straight_it_is(made):
    """The ratio of the drive (pulled tight) to the straight line to the success region: 1 where
    a clear line joins them (a bed seen across the bedroom, or through the doorway), more where
    the drive has to turn (a chair in the living room, seen from behind the bedroom wall)."""
    from effinav.sim.taut_path import segment_free

    house, episodes = made
    nav = navigable_grid(house)
    clear, bent = [], []
    for episode in episodes:
        ratio = episode.info["geodesic_to_euclid_ratio"]
        footprints = [house.objects[g.object_id].box.footprint() for g in episode.goals]
        region = np.argwhere(goal_cells(nav, footprints, 1.0))
        start = np.array(nav.spec.to_cell(*episode.start_pose.xy))
        nearest = region[np.argmin(np.hypot(*(region - start).T))]
        (clear if segment_free(nav.free, start, nearest) else bent).append(ratio)
    assert clear and bent
    assert all(1.0 <= r < 1.005 for r in clear)
    assert all(r > 1.0 for r in bent) and max(bent) > 1.05


def test_min_path_ratio_rejects_most_near_straight_line_episodes(made):
    house, plain = made
    habitat_like = make_episodes([("test/0", house)], per_house=30, seed=7, min_path_ratio=1.05)
    assert len(habitat_like) == 30

    def near_straight(episodes):
        return sum(e.info["geodesic_to_euclid_ratio"] < 1.05 for e in episodes)

    assert near_straight(plain) >= 20  # most of this little house is in plain view
    assert near_straight(habitat_like) <= 3  # each kept with probability 0.008 to 0.1
    nav = navigable_grid(house)
    for episode in habitat_like:
        validate_episode(episode, nav, CATEGORIES)
    again = make_episodes([("test/0", house)], per_house=30, seed=7, min_path_ratio=1.05)
    assert [e.start_pose for e in again] == [e.start_pose for e in habitat_like]
    with pytest.raises(ValueError, match="min_path_ratio must be >= 1"):
        make_episodes([("test/0", house)], 1, seed=7, min_path_ratio=0.95)


def test_hidden_start_keeps_only_starts_the_goal_cannot_be_seen_from():
    """The bed stands in the bedroom; from most of the living room the doorway hides it. With
    ``hidden_start`` every start is one the agents' initial spin does not detect the bed from
    (checked in the simulator itself, not with the maker's renderer); without it, some starts
    see the bed at once, so the check has something to remove."""
    house = two_rooms_and_closet()
    plain = make_episodes([("test/0", house)], 8, 3, categories=["bed"])
    assert any(_goal_seen_in_start_spin(house, e) for e in plain)
    hidden = make_episodes([("test/0", house)], 8, 3, categories=["bed"], hidden_start=True)
    assert len(hidden) == 8
    assert [e.episode_id for e in hidden] == [str(i) for i in range(8)]
    for episode in hidden:
        assert episode.info["goal_hidden_from_start"] is True
        assert episode.start_pose.x > 5.0, "the bed is in view from anywhere in the bedroom"
        assert not _goal_seen_in_start_spin(house, episode)
    again = make_episodes([("test/0", house)], 8, 3, categories=["bed"], hidden_start=True)
    assert [e.start_pose for e in again] == [e.start_pose for e in hidden]


def test_hidden_start_in_a_single_room_gives_no_episodes():
    """A goal in view from every start of the house: no episode, rather than a visible one."""
    from tests.sim_fixtures import box_room

    bed = HouseObject(1, "bed", Box((3.0, 1.5, 0.45), (2.0, 1.6, 0.9)), room_id=0)
    house = box_room(6.0, 3.0, [bed])
    options = dict(categories=["bed"], geodesic_band=(0.0, 30.0))
    assert len(make_episodes([("box", house)], 2, 0, **options)) == 2
    assert make_episodes([("box", house)], 2, 0, hidden_start=True, **options) == []
