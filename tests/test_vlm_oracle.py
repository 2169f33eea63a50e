"""The oracle stand-in VLM: its choices, its verdicts, the side channel and the factory."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from sim_fixtures import enclosing_walls, rect

from effinav.envs.sim_env import SimEnv
from effinav.grid import GridSpec
from effinav.mapping.projection import observation_camera_to_world, pixel_points_world
from effinav.mapping.topdown import TopDownMap
from effinav.perception.candidate_views import renumber
from effinav.perception.candidates import draw_numbered, find_candidates, project_regions
from effinav.perception.check_image import render_check_image
from effinav.sim.categories import category_index
from effinav.sim.config import SimConfig
from effinav.sim.house import Box, House, HouseObject, Room, Wall
from effinav.trace import MapLayers
from effinav.types import CameraIntrinsics, Observation, Pose
from effinav.vlm import (
    ask_choice,
    ask_yes_no,
    available_backends,
    make_vlm,
    parse_choice,
    parse_yes_no,
)
from effinav.vlm.oracle import OracleContext, OracleVLM, RoomAt, house_room_lookup


def split_view_house() -> House:
    """A 12 m x 8 m bedroom; from (1, 4) facing +x a pillar splits the far view in two: a bed
    far on the left, a sofa far on the right."""
    h = 2.7
    walls = enclosing_walls(0, 0, 12, 8, h) + [Wall(Box((3.0, 4.0, h / 2), (0.2, 0.8, h)), 0)]
    objects = [
        HouseObject(1, "bed", Box((10.5, 6.8, 0.3), (2.0, 1.6, 0.6)), 0),
        HouseObject(2, "sofa", Box((10.8, 1.0, 0.4), (2.0, 0.9, 0.8)), 0),
    ]
    return House("split_view", [Room(0, "bedroom", rect(0, 0, 12, 8))], walls, objects,
                 wall_height=h)


@pytest.fixture(scope="module")
def scene():
    """(context for goal "bed", the numbered image, the check image of region 1)."""
    env = SimEnv(split_view_house(), SimConfig(width=160, height=120))
    obs = env.reset_to(Pose(1.0, 4.0, 0.0))
    top = TopDownMap()
    top.update(obs)
    layers = MapLayers(top.spec, top.obstacle, top.free, top.explored)
    regions = find_candidates(obs.depth)
    assert regions.ids == [1, 2]
    projected = project_regions(regions, obs, top.spec)
    context = OracleContext("bed", obs, regions, projected, map=layers)
    check = render_check_image(layers, obs.pose, projected[1], size=128)
    return context, draw_numbered(obs.rgb, regions), check


def ask_ego(oracle, context, image, num_options=2):
    oracle.observe(context)
    return ask_choice(oracle, [image], context.goal, num_options)


def test_oracle_picks_the_area_that_shows_the_goal(scene):
    context, image, _ = scene
    exchange = ask_ego(OracleVLM(), context, image)
    assert (exchange.parsed, exchange.accepted, exchange.retries) == (1, True, 0)
    assert "bed" in exchange.raw_answer and exchange.summary_answer == "1"
    assert parse_choice(exchange.raw_answer, 2) == 1  # the free text alone is clear too
    sofa = ask_ego(OracleVLM(), dataclasses.replace(context, goal="couch"), image)
    assert sofa.parsed == 2


def test_answers_use_the_numbers_the_image_shows(scene):
    context, image, _ = scene
    swapped = ask_ego(OracleVLM(), dataclasses.replace(context, offered=[2, 1]), image)
    assert swapped.parsed == 2  # region 1, with the bed, is shown as number 2
    alone = ask_ego(OracleVLM(), dataclasses.replace(context, offered=[2]), image, 1)
    assert alone.parsed == 1


def test_error_rate_one_picks_another_area_and_flips_the_check(scene):
    context, image, check = scene
    oracle = OracleVLM(error_rate=1.0, seed=3)
    assert ask_ego(oracle, context, image).parsed == 2
    oracle.observe(dataclasses.replace(context, checking=1))
    assert ask_yes_no(oracle, [check], "bed").parsed is False


def test_errors_are_independent_across_situations_and_repeat_in_the_same_one(scene):
    """Each evaluated episode builds its own oracle: a stream seeded once would err at the
    same question numbers in every episode. Keyed on where the question is asked, the
    errors of two episodes differ, and the same episode errs the same way again."""
    context, image, _ = scene

    def errors(pose: Pose) -> list[bool]:
        oracle = OracleVLM(error_rate=0.5, seed=0)
        where = dataclasses.replace(context, observation=dataclasses.replace(
            context.observation, pose=pose))
        return [ask_ego(oracle, where, image).parsed != 1 for _ in range(40)]

    here, there = errors(Pose(1.0, 4.0, 0.0)), errors(Pose(1.0, 4.2, 0.0))
    assert here == errors(Pose(1.0, 4.0, 0.0))  # reproducible
    assert here != there  # independent: not the same question numbers
    assert 8 <= sum(here) <= 32 and 8 <= sum(there) <= 32  # about half of 40


def test_the_seed_draws_another_set_of_errors_at_the_same_rate(scene):
    """``oracle:RATE:SEED``: the same situation errs otherwise under another seed, and the
    same under the same seed, so a result at a rate can be given with its spread."""
    context, image, _ = scene

    def errors(seed: int) -> list[bool]:
        oracle = OracleVLM(error_rate=0.5, seed=seed)
        return [ask_ego(oracle, context, image).parsed != 1 for _ in range(40)]

    assert errors(3) == errors(3)
    assert errors(3) != errors(0)
    assert 8 <= sum(errors(3)) <= 32


def test_replayed_questions_count_so_a_hand_over_errs_where_the_recorded_run_did(scene, tmp_path):
    """``--vlm replay:FILE --vlm-then oracle:RATE``: the stand-in's errors are keyed on the
    question's number, so a question answered from the file must count as asked, or the
    stand-in would err at other questions than the run the file was cut from."""
    from effinav.vlm.replay import ReplayVLM

    context, image, _ = scene
    recorded = OracleVLM(error_rate=0.5, seed=0)
    first = [ask_ego(recorded, context, image) for _ in range(12)]
    replies = [reply for exchange in first[:4] for reply in exchange.replies]
    path = tmp_path / "cut.jsonl"
    path.write_text("".join(json.dumps(reply) + "\n" for reply in replies))
    handed = ReplayVLM(path, then=OracleVLM(error_rate=0.5, seed=0))
    handed.observe(context)
    again = [ask_ego(handed, context, image) for _ in range(12)]
    assert [x.parsed for x in again] == [x.parsed for x in first]
    assert len({x.parsed for x in first[4:]}) == 2  # errors and right picks after the cut


def test_global_check_accepts_new_space_and_rejects_explored_space(scene):
    context, _, check = scene
    oracle = OracleVLM()
    oracle.observe(dataclasses.replace(context, goal="toilet", checking=2))
    fresh = ask_yes_no(oracle, [check], "toilet")
    assert (fresh.parsed, fresh.accepted, fresh.summary_answer) == (True, True, "yes")
    assert parse_yes_no(fresh.raw_answer) is True and "unexplored" in fresh.raw_answer
    layers = context.map
    seen = MapLayers(layers.spec, layers.obstacle, layers.free, np.ones_like(layers.explored))
    oracle.observe(dataclasses.replace(context, goal="toilet", checking=2, map=seen))
    stale = ask_yes_no(oracle, [check], "toilet")
    assert (stale.parsed, stale.accepted, stale.summary_answer) == (False, True, "no")
    assert parse_yes_no(stale.raw_answer) is False and "already explored" in stale.raw_answer
    oracle.observe(dataclasses.replace(context, goal="sofa", checking=2, map=seen))
    assert ask_yes_no(oracle, [check], "sofa").parsed is True  # the sofa is in view there


def synthetic_context(goal: str, **kw) -> OracleContext:
    """Two regions (left half 1, right half 2) with nothing visible; region 1 projects to
    x < 0, region 2 to x > 0."""
    h, w = 40, 80
    obs = Observation(np.zeros((h, w, 3), np.uint8), np.zeros((h, w), np.float32),
                      Pose(0.0, 0.0, 0.0), CameraIntrinsics.from_hfov(w, h, 90.0),
                      semantic=np.full((h, w), -1, np.int32))
    regions = find_candidates(np.where(np.arange(w) == w // 2, 1.0, 0.0)[None].repeat(h, 0))
    assert regions.ids == [1, 2]
    line = np.linspace(1.0, 3.0, 10)
    projected = {1: np.stack([-line, line], axis=1), 2: np.stack([line, line], axis=1)}
    return OracleContext(goal, obs, regions, projected, **kw)


def kitchen_or_bedroom(x: float, y: float) -> RoomAt:
    return RoomAt("kitchen", 0) if x < 0 else RoomAt("bedroom", 1)


def test_room_priors_decide_when_nothing_is_visible():
    oracle = OracleVLM()
    for goal, expected in (("bed", 2), ("refrigerator", 1)):
        context = synthetic_context(goal, room_lookup=kitchen_or_bedroom)
        exchange = ask_ego(oracle, context, np.zeros((40, 80, 3), np.uint8))
        assert exchange.parsed == expected
    assert "bedroom" in ask_ego(oracle, synthetic_context("bed", room_lookup=kitchen_or_bedroom),
                                np.zeros((40, 80, 3), np.uint8)).raw_answer


def test_rooms_are_judged_where_the_pixels_really_are_when_odometry_drifts():
    """The regions are projected at the odometry pose; a VLM sees the room the pixels show.
    Here the robot truly faces the other way: region 2, projected into the bedroom (x > 0),
    really shows the kitchen, and region 1 the bedroom."""
    blank = np.zeros((40, 80, 3), np.uint8)
    drifted = synthetic_context("bed", room_lookup=kitchen_or_bedroom)
    drifted.observation.true_pose = Pose(0.0, 0.0, math.pi)
    exchange = ask_ego(OracleVLM(), drifted, blank)
    assert exchange.parsed == 1 and "bedroom" in exchange.raw_answer
    exact = synthetic_context("bed", room_lookup=kitchen_or_bedroom)
    exact.observation.true_pose = Pose(0.0, 0.0, 0.0)  # the truth, told: nothing changes
    assert ask_ego(OracleVLM(), exact, blank).parsed == 2


def test_objects_that_stand_near_the_goal_point_the_way():
    context = synthetic_context("toilet")
    context.observation.semantic[10:20, 60:70] = category_index("sink")
    exchange = ask_ego(OracleVLM(), context, np.zeros((40, 80, 3), np.uint8))
    assert exchange.parsed == 2 and "sink" in exchange.raw_answer


def test_explored_regions_lose_to_new_ones():
    spec = GridSpec(-5.0, -5.0, 0.05, 200, 200)
    explored = np.zeros(spec.shape, dtype=bool)
    explored[:, :100] = True  # x < 0 explored
    layers = MapLayers(spec, np.zeros_like(explored), explored, explored)
    context = synthetic_context("bed", map=layers)
    assert ask_ego(OracleVLM(), context, np.zeros((40, 80, 3), np.uint8)).parsed == 2


def test_missing_context_and_unknown_questions_fail_clearly(scene):
    context, image, check = scene
    oracle = OracleVLM()
    exchange = ask_choice(oracle, [image], "bed", 2)
    assert exchange.accepted is False and "observe" in exchange.error
    oracle.observe(context)
    exchange = ask_yes_no(oracle, [check], "bed")
    assert exchange.accepted is False and "checking" in exchange.error
    assert "summarises its own" in oracle.ask([], "Is 2 + 2 four? Reply yes or no.").error
    no_truth = dataclasses.replace(context.observation, semantic=None)
    oracle.observe(dataclasses.replace(context, observation=no_truth))
    assert "semantic" in ask_choice(oracle, [image], "bed", 2).error


def test_make_vlm_builds_the_labelled_stand_in():
    assert "oracle" in available_backends()
    oracle = make_vlm("oracle")
    assert isinstance(oracle, OracleVLM) and oracle.is_stand_in
    assert "stand-in" in repr(oracle) and oracle.error_rate == 0.0
    assert make_vlm("oracle:0.25", seed=4).error_rate == 0.25
    with pytest.raises(ValueError, match="error rate"):
        make_vlm("oracle:often")
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        make_vlm("oracle:2")
    seeded = make_vlm("oracle:0.25:7")
    assert (seeded.error_rate, seeded.seed) == (0.25, 7) and make_vlm("oracle:0.25").seed == 0
    for spec in ("oracle:0.25:", "oracle:0.25:-1", "oracle:0.25:1.5"):
        with pytest.raises(ValueError, match="seed of the errors"):
            make_vlm(spec)
    with pytest.raises(ValueError, match="error rate of 0 makes none"):
        make_vlm("oracle:0:7")



def test_a_goal_in_another_view_wins_and_numbers_run_across_views(scene):
    """A look-around question: the first view shows nothing useful for the bed, the second
    view (behind the robot, say) shows it; the answer is the second view's region, by the
    number the images show."""
    context, image, _ = scene
    nothing = dataclasses.replace(
        context.observation, semantic=np.full_like(context.observation.semantic, -1))
    shifted = renumber(context.regions, context.regions.ids, first=3)
    projected = {**context.projected, 3: context.projected[1], 4: context.projected[2]}
    both = dataclasses.replace(context, observation=nothing, projected=projected,
                               more_views=[(context.observation, shifted)])
    assert both.options == [1, 2, 3, 4]
    exchange = ask_ego(OracleVLM(), both, image, num_options=4)
    assert exchange.parsed == 3  # the bed's region in the second view
    skip = ask_ego(OracleVLM(), dataclasses.replace(both, offered=[2, 3]), image, 2)
    assert skip.parsed == 2
    oracle = OracleVLM()
    oracle.observe(dataclasses.replace(both, checking=3))
    assert ask_yes_no(oracle, [image], "bed").parsed is True
    oracle.observe(dataclasses.replace(both, checking=9))
    assert "checking" in ask_yes_no(oracle, [image], "bed").error


def test_the_room_the_robot_has_looked_around_counts_less():
    """Pillows: bedroom 0.8, living room 0.5. Standing in the bedroom (and having looked
    around it), the way into the living room wins; standing in the living room, the bedroom."""
    def lookup(x: float, y: float) -> RoomAt:
        return RoomAt("living room", 0) if x < 0 else RoomAt("bedroom", 1)

    image = np.zeros((40, 80, 3), np.uint8)
    in_bedroom = synthetic_context("pillow", room_lookup=lookup)
    assert ask_ego(OracleVLM(), in_bedroom, image).parsed == 1
    obs = dataclasses.replace(in_bedroom.observation, pose=Pose(-0.5, 0.0, 0.0))
    in_living_room = dataclasses.replace(in_bedroom, observation=obs)
    assert ask_ego(OracleVLM(), in_living_room, image).parsed == 2


def test_the_bedroom_next_door_is_not_the_one_looked_around():
    """Standing in one bedroom, the way into another bedroom beats the living room for a
    pillow: the discount is for the room the robot stands in, not for every room of its type."""
    def lookup(x: float, y: float) -> RoomAt:
        if x < 0:
            return RoomAt("living room", 0)
        return RoomAt("bedroom", 1) if y < 0.5 else RoomAt("bedroom", 2)

    image = np.zeros((40, 80, 3), np.uint8)
    context = synthetic_context("pillow", room_lookup=lookup)
    obs = dataclasses.replace(context.observation, pose=Pose(0.5, 0.0, 0.0))
    next_door = dataclasses.replace(context, observation=obs)
    exchange = ask_ego(OracleVLM(), next_door, image)
    assert exchange.parsed == 2
    assert "bedroom" in exchange.raw_answer


def test_the_house_lookup_tells_rooms_of_one_type_apart():
    """The ground truth the app gives the oracle: each room by type and id (house 0 has two
    bedrooms), None outside the house."""
    from effinav.sim.procedural import generate_house

    house = generate_house(0, num_rooms=8)
    lookup = house_room_lookup(house)
    found = [lookup(*np.mean(room.polygon, axis=0)) for room in house.rooms]
    assert found == [RoomAt(room.room_type, room.room_id) for room in house.rooms]
    bedrooms = {r.room_id for r in found if r.room_type == "bedroom"}
    assert len(bedrooms) == 2
    far = np.max([room.polygon.max(axis=0) for room in house.rooms], axis=0) + 5.0
    assert lookup(*far) is None


def surface_points(obs: Observation, labels: np.ndarray, region: int) -> np.ndarray:
    """World (x, y) of the surface each pixel of ``region`` sees, at its depth."""
    rows, cols = np.nonzero(labels == region)
    points = pixel_points_world(obs.depth[rows, cols], rows, cols, obs.intrinsics,
                                observation_camera_to_world(obs))
    return points[:, :2]


def wall_three_metres_ahead():
    """(context, spec, nothing, image): ``synthetic_context("bed")`` whose region 1 ends on a
    wall 3 m ahead (region 2 shows no return), a 20 m map grid, an empty layer of it and a
    blank image of the view's size."""
    context = synthetic_context("bed")
    depth = context.observation.depth
    h, w = depth.shape
    depth[:, : w // 2] = 3.0
    nothing = np.zeros((400, 400), bool)
    return context, GridSpec(-10.0, -10.0, 0.05, 400, 400), nothing, np.zeros((h, w, 3), np.uint8)


def test_a_wall_the_map_already_holds_is_no_way_on():
    """Region 1 ends on a wall 3 m away, region 2 shows no return (open). Before the wall is
    on the map both open onto new space (the larger, 1, wins); once the map holds it, a VLM
    sees a bare wall: region 2 is chosen and the check turns the wall down, saying why."""
    context, spec, nothing, image = wall_three_metres_ahead()
    obs = context.observation
    unmapped = dataclasses.replace(context, map=MapLayers(spec, nothing, nothing, nothing))
    assert ask_ego(OracleVLM(), unmapped, image).parsed == 1

    points = surface_points(obs, context.regions.labels, 1)
    wall = spec.mask_of(points)
    mapped = dataclasses.replace(context, map=MapLayers(spec, wall, nothing, nothing))
    assert ask_ego(OracleVLM(), mapped, image).parsed == 2
    oracle = OracleVLM()
    oracle.observe(dataclasses.replace(mapped, checking=1))
    verdict = ask_yes_no(oracle, [image], "bed")
    assert verdict.parsed is False and "wall" in verdict.raw_answer
    oracle.observe(dataclasses.replace(mapped, checking=2))
    assert ask_yes_no(oracle, [image], "bed").parsed is True


def test_a_wall_seen_again_from_a_drifted_pose_is_still_a_wall():
    """The robot truly stands at the origin, its odometry says 0.5 m further on; earlier
    frames mapped the wall 3 m ahead where it is. Seen from the drifted pose the wall's
    pixels land 0.5 m past the mapped cells and would look open; judged where the pixels
    really are (``true_map``, the frames mapped at their true poses) it is the wall again.
    The check image, the agent's own map, is left as it is."""
    context, spec, nothing, image = wall_three_metres_ahead()
    true_obs = context.observation
    wall = spec.mask_of(surface_points(true_obs, context.regions.labels, 1))
    layers = MapLayers(spec, wall, nothing, nothing)
    drifted = dataclasses.replace(true_obs, pose=Pose(0.5, 0.0, 0.0),
                                  true_pose=Pose(0.0, 0.0, 0.0))

    def verdict(observation=drifted, **kw):
        oracle = OracleVLM()
        oracle.observe(dataclasses.replace(context, observation=observation, map=layers,
                                           checking=1, **kw))
        return ask_yes_no(oracle, [image], "bed")

    assert verdict().parsed is True  # the drifted pixels miss the mapped wall
    rejected = verdict(true_map=layers)
    assert rejected.parsed is False and "wall" in rejected.raw_answer
    # where a view's odometry is exact its pixels are judged on the agent's map (here open),
    # whatever the true map holds (here a wall where those pixels land)
    exact = dataclasses.replace(drifted, true_pose=drifted.pose)
    wall_there = spec.mask_of(surface_points(exact, context.regions.labels, 1))
    assert verdict(observation=exact).parsed is True
    assert verdict(observation=exact, true_map=MapLayers(spec, wall_there, nothing,
                                                          nothing)).parsed is True


def test_the_far_wall_of_an_unexplored_room_next_door_is_a_way_on():
    """Facing -x from the bedroom, region 1 ends on a mapped wall 3 m away that stands in the
    living room next door. While the living room around that wall is unexplored (the map
    holds only the wall, seen through the doorway) the check says yes; once the map has
    explored the living room up to the wall, the wall is no way on."""

    def lookup(x: float, y: float) -> RoomAt | None:
        if x >= -1.0:
            return RoomAt("bedroom", 1)
        return RoomAt("living room", 0) if x >= -3.2 else None

    context = synthetic_context("bed", room_lookup=lookup)
    obs = dataclasses.replace(context.observation, pose=Pose(0.0, 0.0, np.pi))
    h, w = obs.depth.shape
    obs.depth[:, : w // 2] = 3.0
    wall_points = surface_points(obs, context.regions.labels, 1)
    assert np.allclose(wall_points[:, 0], -3.0, atol=0.01)
    spec = GridSpec(-10.0, -10.0, 0.05, 400, 400)
    wall = spec.mask_of(wall_points)
    projected = {**context.projected, 1: wall_points}
    image = np.zeros((h, w, 3), np.uint8)

    def verdict(explored: np.ndarray):
        mapped = dataclasses.replace(context, observation=obs, projected=projected, checking=1,
                                     map=MapLayers(spec, wall, explored & ~wall, explored))
        oracle = OracleVLM()
        oracle.observe(mapped)
        return ask_yes_no(oracle, [image], "bed")

    assert verdict(wall.copy()).parsed is True
    x, _ = spec.to_world(np.arange(400), np.arange(400))
    living_room = np.zeros((400, 400), bool)
    living_room[:, (x >= -3.2) & (x < 0.0)] = True
    rejected = verdict(living_room | wall)
    assert rejected.parsed is False and "wall" in rejected.raw_answer
