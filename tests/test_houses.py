"""Houses: the category vocabulary, the procedural generator and the ProcTHOR loader.

Reachability is checked the way a robot would feel it: walls (and, where asked, furniture)
in the body's height band are rasterised, every cell closer than the body radius to them is
removed, and the rooms must lie in the start's connected free component.
"""

from __future__ import annotations

import copy
import gzip
import json
import math
import warnings

import cv2
import numpy as np
import pytest
from scipy import ndimage

from effinav.grid import GridSpec
from effinav.polygon import distance_to_polygon
from effinav.sim import categories as cat
from effinav.sim.house import Box, House
from effinav.sim.procedural import generate_house
from effinav.sim.procthor import (
    house_from_procthor,
    load_asset_sizes,
    load_asset_types,
    load_procthor_house,
    read_procthor_houses,
)
from effinav.sim.walls import Opening, wall_pieces

BODY_RADIUS = 0.18
BODY_TOP = 1.0
"""Boxes reaching below this height (and above the floor) block the body."""
RES = 0.05


# -- helpers ---------------------------------------------------------------------------------

def _reachable(house: House, with_objects: bool = False) -> tuple[GridSpec, np.ndarray]:
    """The grid and the cells the body can reach from ``house.start``."""
    spec = GridSpec.covering(*house.bounds(), RES, margin=0.5)
    blocked = np.zeros(spec.shape, np.uint8)
    boxes = [w.box for w in house.walls] + ([o.box for o in house.objects] if with_objects
                                            else [])
    for box in boxes:
        if box.z_min < BODY_TOP and box.z_max > 0.05:
            cv2.fillPoly(blocked, [_pixels(box.footprint(), spec)], 1, shift=4)
    clearance = ndimage.distance_transform_edt(blocked == 0) * RES
    labels, _ = ndimage.label(clearance > BODY_RADIUS - RES / 2)  # half a cell of rounding
    row, col = spec.to_cell(house.start[0], house.start[1])
    assert labels[row, col] != 0, f"{house.house_id}: the start is not in free space"
    return spec, labels == labels[row, col]


def _pixels(polygon: np.ndarray, spec: GridSpec) -> np.ndarray:
    """World polygon -> cv2 points (col, row) in 1/16 pixel, pixel centres at integers."""
    pts = (polygon - (spec.origin_x, spec.origin_y)) / spec.resolution - 0.5
    return np.round(pts * 16).astype(np.int32)


def _room_mask(room_polygon: np.ndarray, spec: GridSpec) -> np.ndarray:
    mask = np.zeros(spec.shape, np.uint8)
    cv2.fillPoly(mask, [_pixels(room_polygon, spec)], 1, shift=4)
    return mask.astype(bool)


def _inside(box: Box, point, tolerance: float = 1e-6) -> bool:
    dx, dy, dz = (p - c for p, c in zip(point, box.center, strict=True))
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    local = (c * dx + s * dy, -s * dx + c * dy, dz)
    return all(abs(v) <= h / 2 + tolerance for v, h in zip(local, box.size, strict=True))


def _aabb(box: Box) -> np.ndarray:
    foot = box.footprint()
    return np.array([*foot.min(axis=0), box.z_min, *foot.max(axis=0), box.z_max])


def _fingerprint(house: House) -> tuple:
    return (
        house.house_id, house.start,
        [(r.room_id, r.room_type, r.polygon.round(9).tolist()) for r in house.rooms],
        [(w.room_id, w.box) for w in house.walls],
        [(o.instance_id, o.category, o.room_id, o.box) for o in house.objects],
    )


# -- categories ------------------------------------------------------------------------------

def test_vocabulary_has_hm3d_goals_with_habitat_ids_and_a_long_tail():
    assert len(cat.CATEGORIES) >= 26
    assert [cat.category_index(c) for c in cat.HM3D_CATEGORIES] == [0, 1, 2, 3, 4, 5]
    assert [cat.CATEGORY_INFO[c].index for c in cat.CATEGORIES] == list(range(len(cat.CATEGORIES)))
    for name in ("table lamp", "kitchen cabinet", "shelf", "bathtub", "sink", "refrigerator",
                 "dining table", "desk", "wardrobe", "bookshelf"):
        assert name in cat.CATEGORIES


def test_aliases_resolve_and_unknown_categories_name_the_valid_ones():
    assert cat.category_index("tv") == cat.category_index("tv_monitor")
    assert cat.category_index("Potted Plant") == cat.category_index("plant")
    assert cat.category_index("couch") == cat.category_index("sofa")
    assert cat.canonical_category("beds") == "bed"
    with pytest.raises(ValueError, match="unknown category 'spaceship'.*chair, bed"):
        cat.category_index("spaceship")


def test_aliases_are_unambiguous():
    owners: dict[str, str] = {}
    for info in cat.CATEGORY_INFO.values():
        for alias in (info.name, *info.aliases):
            key = " ".join(alias.lower().replace("_", " ").split())
            assert owners.setdefault(key, info.name) == info.name, f"{alias!r} is ambiguous"


def test_priors_refer_only_to_known_rooms_and_categories():
    for info in cat.CATEGORY_INFO.values():
        assert all(room in cat.ROOM_TYPES for room, _ in info.rooms), info.name
        assert all(0 < p <= 1 for _, p in info.rooms), info.name
        assert all(n in cat.CATEGORY_INFO for n in info.near + info.supports), info.name
        assert all(lo <= hi for lo, hi in zip(info.size_min, info.size_max, strict=True))
        if info.placement is cat.Placement.ON:
            assert info.supports, info.name
    for room in cat.ROOM_TYPES:
        assert cat.room_prior(room), f"{room} holds nothing"
    assert next(iter(cat.room_prior("bathroom"))) in {"toilet", "sink"}
    assert cat.likely_rooms("bed")[0][0] == "bedroom"
    assert "nightstand" in cat.co_occurring("bed") and "bed" in cat.co_occurring("nightstand")


def test_colours_tell_categories_and_rooms_apart():
    colours = np.array([cat.category_color(c) for c in cat.CATEGORIES], dtype=float)
    gaps = np.linalg.norm(colours[:, None] - colours[None], axis=-1) + np.eye(len(colours)) * 1e9
    assert gaps.min() > 30
    walls = {cat.wall_color(r) for r in cat.ROOM_TYPES}
    floors = {cat.floor_color(r) for r in cat.ROOM_TYPES}
    assert len(walls) == len(floors) == len(cat.ROOM_TYPES)
    assert cat.wall_color(None) == cat.EXTERIOR_WALL_COLOR
    assert cat.wall_color("LivingRoom") == cat.wall_color("living_room")
    with pytest.raises(ValueError, match="unknown room type 'garage'"):
        cat.floor_color("garage")


def test_procthor_maps_point_into_the_vocabulary():
    assert set(cat.PROCTHOR_OBJECT_TYPES.values()) <= set(cat.CATEGORIES)
    assert set(cat.PROCTHOR_ROOM_TYPES.values()) <= set(cat.ROOM_TYPES)
    assert cat.PROCTHOR_OBJECT_TYPES["HousePlant"] == "plant"
    assert cat.PROCTHOR_OBJECT_TYPES["Television"] == "tv_monitor"


# -- walls -----------------------------------------------------------------------------------

def test_a_window_leaves_a_sill_and_a_lintel_and_a_door_a_lintel():
    window = Opening((1.0, 0.0), (2.0, 0.0), 0.9, 2.1)
    door = Opening((3.0, 0.0), (4.0, 0.0), 0.0, 2.1)
    boxes = wall_pieces((0.0, 0.0), (5.0, 0.0), 2.7, 0.05, 0.0, [window, door])
    spans = sorted((round(b.center[0] - b.size[0] / 2, 6), round(b.z_min, 6), round(b.z_max, 6))
                   for b in boxes)
    assert spans == [(0.0, 0.0, 2.7), (1.0, 0.0, 0.9), (1.0, 2.1, 2.7), (2.0, 0.0, 2.7),
                     (3.0, 2.1, 2.7), (4.0, 0.0, 2.7)]
    off_line = Opening((1.0, 0.5), (2.0, 0.5), 0.0, 2.1)
    assert len(wall_pieces((0.0, 0.0), (5.0, 0.0), 2.7, 0.05, 0.0, [off_line])) == 1


# -- procedural houses -----------------------------------------------------------------------

def test_same_seed_same_house_and_other_seeds_differ():
    assert _fingerprint(generate_house(7, 6)) == _fingerprint(generate_house(7, 6))
    assert _fingerprint(generate_house(7, 6)) != _fingerprint(generate_house(8, 6))
    assert generate_house(3).house_id == "gen-3"


@pytest.mark.parametrize("num_rooms", range(1, 11))
def test_rooms_are_typed_connected_and_clear(num_rooms):
    house = generate_house(100 + num_rooms, num_rooms)
    assert len(house.rooms) == num_rooms
    assert all(r.room_type in cat.ROOM_TYPES for r in house.rooms)
    if num_rooms >= 5:
        assert "hallway" in {r.room_type for r in house.rooms}

    spec, reach = _reachable(house)
    for room in house.rooms:
        row, col = spec.to_cell(*room.polygon.mean(axis=0))
        assert reach[row, col], f"{house.house_id}: the {room.room_type} cannot be reached"
    spec, reach = _reachable(house, with_objects=True)
    for room in house.rooms:
        assert (reach & _room_mask(room.polygon, spec)).any(), f"furniture shuts {room}"

    ids = [o.instance_id for o in house.objects]
    assert min(ids) >= 1 and len(set(ids)) == len(ids)
    assert house.objects and all(o.category in cat.CATEGORIES for o in house.objects)


@pytest.mark.parametrize("seed", range(6))
def test_furniture_never_overlaps_walls_or_itself_and_stays_in_its_room(seed):
    house = generate_house(seed, seed + 3)
    yaws = [b.yaw for b in [o.box for o in house.objects] + [w.box for w in house.walls]]
    assert all(abs(math.sin(2 * y)) < 1e-9 for y in yaws), "the check below assumes 90 degrees"
    objects = np.array([_aabb(o.box) for o in house.objects])
    walls = np.array([_aabb(w.box) for w in house.walls])
    for i, a in enumerate(objects):
        others = np.concatenate([np.delete(objects, i, axis=0), walls])
        overlap = ((a[:3] < others[:, 3:] - 1e-6) & (others[:, :3] < a[3:] - 1e-6)).all(axis=1)
        assert not overlap.any(), f"{house.objects[i]} overlaps something"
        room = house.room(house.objects[i].room_id)
        inside = distance_to_polygon(house.objects[i].box.footprint(), room.polygon)
        assert (inside == 0).all()
        assert a[5] <= house.wall_height


def test_houses_have_windows_and_exterior_faces():
    house = generate_house(11, 6)
    assert any(w.room_id == -1 for w in house.walls)
    sills = [w for w in house.walls if w.box.z_min == 0 and abs(w.box.z_max - 0.9) < 1e-9]
    lintels = [w for w in house.walls if abs(w.box.z_min - 2.1) < 1e-9]
    assert sills and len(lintels) > len(sills)  # doors have lintels but no sill
    assert all(abs(w.box.size[1] - 0.05) < 1e-9 for w in house.walls)  # two faces of 0.05


def test_start_is_clear_of_walls_and_furniture():
    for seed in range(5):
        house = generate_house(seed, seed + 1)
        x, y, yaw = house.start
        assert -math.pi <= yaw <= math.pi
        for box in [w.box for w in house.walls] + [o.box for o in house.objects]:
            if box.z_min < BODY_TOP:
                assert distance_to_polygon((x, y), box.footprint()) >= BODY_RADIUS + 0.1


def test_every_category_can_be_required():
    for i, name in enumerate(cat.CATEGORIES):
        house = generate_house(i, i % 10 + 1, required_categories=[name])
        assert name in house.categories(), f"{name} missing from {house.house_id}"
    house = generate_house(5, 2, required_categories=["tv", "couch", "bed", "toilet", "plant",
                                                       "chair"])
    assert set(cat.HM3D_CATEGORIES) <= house.categories()


def test_bad_generator_arguments_are_refused():
    with pytest.raises(ValueError, match="num_rooms"):
        generate_house(0, 11)
    with pytest.raises(ValueError, match="unknown category 'unicorn'"):
        generate_house(0, 3, required_categories=["unicorn"])


# -- ProcTHOR --------------------------------------------------------------------------------

@pytest.fixture
def procthor(shared_data):
    """(houses JSON, asset sizes, asset types) of houses-train, or a skip without the data."""
    houses = list(read_procthor_houses(shared_data("procthor", "houses-train.jsonl.gz")))
    database = shared_data("procthor", "asset-database.json")
    return houses, load_asset_sizes(database), load_asset_types(database)


def test_all_train_houses_load_and_match_their_json(procthor):
    houses, sizes, types = procthor
    assert len(houses) == 20
    for i, data in enumerate(houses):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # ProcTHOR-10k assets all have sizes
            house = house_from_procthor(data, sizes, f"train-{i}", types)
        assert house.objects and house.metadata["skipped_objects"] == 0
        assert len(house.rooms) == len(data["rooms"])
        for room, room_json in zip(house.rooms, data["rooms"], strict=True):
            assert room.room_type == cat.PROCTHOR_ROOM_TYPES[room_json["roomType"]]
            expected = [[p["x"], p["z"]] for p in room_json["floorPolygon"]]
            assert np.allclose(room.polygon, expected)
        agent = data["metadata"]["agent"]["position"]
        assert house.start[:2] == (agent["x"], agent["z"])
        assert house.wall_height > 2.0
        assert {o.category for o in house.objects} - {cat.GENERIC_CATEGORY}


def test_wall_mounted_objects_hang_in_front_of_the_wall_and_can_be_seen(procthor):
    """ProcTHOR hangs paintings on zero-thickness wall planes; inside our 0.1 m walls they
    would be invisible. Every painting must stand clear of every wall, on the room side, and
    a camera in front of one must see it."""
    from effinav.envs.sim_env import SimEnv
    from effinav.polygon import distance_to_edges
    from effinav.sim.config import SimConfig
    from effinav.sim.procthor import WALL_THICKNESS
    from effinav.types import Pose

    houses, sizes, types = procthor
    paintings = 0
    for i, data in enumerate(houses):
        house = house_from_procthor(data, sizes, f"train-{i}", types)
        for obj in house.objects_of("painting"):
            paintings += 1
            centre = np.asarray(obj.box.center[:2])
            clear = WALL_THICKNESS / 2 + min(obj.box.size[:2]) / 2
            assert min(float(distance_to_edges(centre, r.polygon)) for r in house.rooms) \
                >= clear - 1e-9, f"train-{i} painting {obj.instance_id}"
            assert any(distance_to_polygon(centre, r.polygon) == 0 for r in house.rooms)
    assert paintings == 174
    house = house_from_procthor(houses[10], sizes, "train-10", types)
    painting = house.objects_of("painting")[0]
    yaw = painting.box.yaw
    front = np.array([-math.sin(yaw), math.cos(yaw)])
    eye = np.asarray(painting.box.center[:2]) + 1.5 * front
    env = SimEnv(house, SimConfig(width=160, height=120))
    obs = env.reset_to(Pose(float(eye[0]), float(eye[1]), math.atan2(-front[1], -front[0])))
    assert np.count_nonzero(obs.semantic == cat.category_index("painting")) > 200


def test_procthor_rooms_are_reachable_through_their_doors(procthor):
    houses, sizes, types = procthor
    for i, data in enumerate(houses):
        house = house_from_procthor(data, sizes, f"train-{i}", types)
        spec, reach = _reachable(house)
        for room in house.rooms:
            assert (reach & _room_mask(room.polygon, spec)).any(), f"train-{i} {room.room_type}"


def test_door_holes_are_gaps_in_the_walls(procthor):
    houses, sizes, types = procthor
    checked = 0
    for i, data in enumerate(houses):
        house = house_from_procthor(data, sizes, f"train-{i}", types)
        walls = {w["id"]: w for w in data["walls"]}
        for hole in data["doors"] + data["windows"]:
            if hole.get("openness", 1) == 0:
                continue
            corners = walls[hole["wall0"]]["polygon"]
            start = np.array([corners[0]["x"], corners[0]["z"]])
            end = np.array([corners[1]["x"], corners[1]["z"]])
            u = (end - start) / np.linalg.norm(end - start)
            xs = [p["x"] for p in hole["holePolygon"]]
            zs = [p["y"] for p in hole["holePolygon"]]
            cx, cy = start + u * (min(xs) + max(xs)) / 2
            centre = (cx, cy, (min(zs) + max(zs)) / 2)
            assert not any(_inside(w.box, centre) for w in house.walls), hole["id"]
            on_wall = [w for w in house.walls
                       if distance_to_polygon(w.box.center[:2], np.array([start, end])) < 0.05]
            assert len(on_wall) >= 2, hole["id"]
            if min(zs) > 0.3:  # a window: the sill below it is solid
                assert any(_inside(w.box, (cx, cy, min(zs) / 2)) for w in house.walls)
            checked += 1
    assert checked > 50


def test_frames_are_not_mirrored():
    """ProcTHOR rotation y turns +z towards +x (clockwise from above): the agent at 90
    degrees looks along +x (our yaw 0); a box turned 90 degrees has its x side along our y."""
    data = {
        "rooms": [{"id": "room|1", "roomType": "Bedroom", "floorPolygon": [
            {"x": 0, "y": 0, "z": 0}, {"x": 4, "y": 0, "z": 0}, {"x": 4, "y": 0, "z": 4},
            {"x": 0, "y": 0, "z": 4}]}],
        "walls": [], "doors": [], "windows": [],
        "objects": [{"id": "a", "assetId": "Bed_16", "position": {"x": 2, "y": 0.5, "z": 2},
                     "rotation": {"x": 0, "y": 90, "z": 0}}],
        "metadata": {"agent": {"position": {"x": 1, "y": 0.9, "z": 1},
                               "rotation": {"x": 0, "y": 90, "z": 0}}},
    }
    house = house_from_procthor(data, {"Bed_16": (2.0, 1.0, 0.5)}, "tiny")
    assert house.start == pytest.approx((1.0, 1.0, 0.0))
    spread = np.ptp(house.objects[0].box.footprint(), axis=0)
    assert spread == pytest.approx([0.5, 2.0])
    assert house.objects[0].category == cat.GENERIC_CATEGORY  # no objectType given or known
    assert house.objects[0].room_id == 0


def test_objaverse_objects_without_sizes_are_skipped_with_one_warning(shared_data):
    path = shared_data("procthor", "houses-objaverse-train.jsonl.gz")
    database = shared_data("procthor", "asset-database.json")
    sizes = load_asset_sizes(database)
    data = next(iter(read_procthor_houses(path)))

    def count_missing(objects):
        return sum((o["assetId"] not in sizes) + count_missing(o.get("children", []))
                   for o in objects)

    with pytest.warns(UserWarning, match=r"skipped \d+ objects") as record:
        house = house_from_procthor(data, sizes, "objaverse-0")
    assert len(record) == 1
    assert house.metadata["skipped_objects"] == count_missing(data["objects"]) > 0
    assert house.objects


def test_loading_by_path_and_index(shared_data, tmp_path):
    path = shared_data("procthor", "houses-train.jsonl.gz")
    house = load_procthor_house(path, 3)
    assert house.house_id == "houses-train-3" and house.objects
    with pytest.raises(ValueError, match="index 20 is out of range, the file holds 20"):
        load_procthor_house(path, 20)

    with gzip.open(path, "rt") as f:
        first = json.loads(f.readline())
    single = tmp_path / "one.json"
    single.write_text(json.dumps(first))
    listed = tmp_path / "many.json"
    listed.write_text(json.dumps([first, first]))
    plain = tmp_path / "lines.jsonl"
    plain.write_text(json.dumps(first) + "\n\n" + "{not json\n")
    assert len(list(read_procthor_houses(single))) == 1
    assert len(list(read_procthor_houses(listed))) == 2
    with pytest.raises(ValueError, match=r"lines.jsonl:3: not valid JSON"):
        list(read_procthor_houses(plain))
    torn = tmp_path / "torn.jsonl.gz"  # a download cut short
    torn.write_bytes(path.read_bytes()[:5000])
    with pytest.raises(ValueError, match=r"torn.jsonl.gz: not readable as gzipped UTF-8 text"):
        list(read_procthor_houses(torn))
    binary = tmp_path / "assets.json"
    binary.write_bytes(b"\xff\xd8\xff\xe0 a jpeg, say")
    with pytest.raises(ValueError, match=r"assets.json: not valid JSON"):
        load_asset_sizes(binary)
    sizes = load_asset_sizes(shared_data("procthor", "asset-database.json"))
    assert house_from_procthor(first, sizes, "plain").rooms


@pytest.mark.parametrize("break_it, message", [
    (lambda h: h.pop("rooms"), r"house bad: missing field 'rooms'"),
    (lambda h: h["walls"][0].update(polygon=h["walls"][0]["polygon"][:3]),
     r"wall 'wall\|.*': polygon has 3 corners, expected 4"),
    (lambda h: h["objects"][0]["position"].update(x="left"),
     r"object '4\|0\|0': position.x: expected a number, got 'left'"),
    (lambda h: h["rooms"][0]["floorPolygon"][1].update(z=None),
     r"room 'room\|4': floorPolygon\[1\].z: expected a number"),
    (lambda h: h["doors"][0].update(wall0="wall|nowhere"),
     r"door 'door\|4\|5': wall0 'wall\|nowhere' is no wall"),
    (lambda h: h["objects"][0].pop("assetId"), r"object '4\|0\|0': missing field 'assetId'"),
    (lambda h: h["rooms"][0].update(roomType="Garage"), r"room 'room\|4'.*unknown room type"),
    (lambda h: h.update(walls={}), r"house bad: walls: expected a list"),
])
def test_malformed_houses_raise_clear_errors(procthor, break_it, message):
    houses, sizes, types = procthor
    data = copy.deepcopy(houses[0])
    break_it(data)
    with pytest.raises(ValueError, match=message):
        house_from_procthor(data, sizes, "bad", types)
