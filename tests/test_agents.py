"""The map-building agents in the built-in simulator: frontier baseline and EffiNav.

Episodes are real: rendered frames, the real map and planner, the real VLM plumbing (oracle
and replay backends), with outcomes judged by the simulator's success rule.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.logger import MAP_CLASSES, map_classes
from app.runner import run_episode
from effinav.agents.effinav_agent import EffiNavAgent
from effinav.agents.frontier import FrontierAgent
from effinav.envs.sim_env import SimEnv
from effinav.episodes import make_episodes
from effinav.eval.evidence import EvidenceCollector
from effinav.eval.failures import EXPLORED_ALL
from effinav.perception.gt_detector import GroundTruthDetector
from effinav.sim.house import Box, HouseObject
from effinav.trace import StepTrace
from effinav.types import Action, Pose
from effinav.vlm.oracle import OracleVLM, house_room_lookup
from effinav.vlm.replay import ReplayVLM
from tests.sim_fixtures import box_room, two_room_house


def generated_episode(seed: int, goal: str = "bed"):
    from effinav.sim.procedural import generate_house

    house = generate_house(seed, required_categories=(goal,))
    episode = make_episodes([(f"generated/{seed}", house)], 1, seed, categories=[goal])[0]
    return house, episode


def run(agent, house, episode, max_steps=400, traces=None, on_step=None):
    env = SimEnv(house)
    if traces is not None:
        original = agent.act

        def act(observation):
            action, trace = original(observation)
            traces.append(trace)
            return action, trace

        agent.act = act
    return run_episode(env, agent, episode, goal=episode.object_category,
                       episode_id=episode.episode_id, scene_id=episode.scene_id,
                       max_steps=max_steps, on_step=on_step)


def oracle_for(house):
    return OracleVLM(room_lookup=house_room_lookup(house))


def test_frontier_agent_finds_the_bed():
    house, episode = generated_episode(3)
    outcome = run(FrontierAgent(GroundTruthDetector()), house, episode)
    assert outcome.success is True and outcome.stop_reason == "agent_stop"
    assert 0 < outcome.spl <= 1


def test_goal_visible_from_the_start_succeeds_without_exploring():
    bed = HouseObject(1, "bed", Box((3.2, 1.5, 0.3), (1.2, 1.8, 0.6)), room_id=0)
    house = box_room(5.0, 3.0, [bed])
    episode = make_episodes([("box", house)], 1, 0, categories=["bed"],
                            geodesic_band=(0.0, 30.0))[0]
    episode.start_pose = Pose(0.6, 1.5, 0.0)
    traces = []
    agent = EffiNavAgent(oracle_for(house), GroundTruthDetector())
    agent.config.spin_turns = 0
    outcome = run(agent, house, episode, traces=traces)
    assert outcome.success is True
    modes = [t.mode for t in traces]
    assert "explore" not in modes and modes[-1] == "stop"
    assert not any(t.exchanges for t in traces)  # found by the detector, no VLM decision
    assert outcome.steps < 15


def test_effinav_with_oracle_records_every_exchange_and_succeeds():
    house, episode = generated_episode(6)
    traces = []
    agent = EffiNavAgent(oracle_for(house), GroundTruthDetector())
    outcome = run(agent, house, episode, traces=traces)
    assert outcome.success is True
    exchanges = [e for t in traces for e in t.exchanges]
    assert exchanges, "EffiNav should have asked the VLM at least once"
    for ex in exchanges:
        assert ex.module in ("ego", "check") and ex.images and ex.prompt
        assert ex.raw_answer and ex.summary_answer is not None
        assert ex.latency_s >= 0
    ego = [e for e in exchanges if e.module == "ego"]
    assert all(e.accepted and isinstance(e.parsed, int) for e in ego)
    decisions = [t for t in traces if t.candidate_ids]
    assert all(t.candidates is not None for t in decisions)
    assert agent.vlm_calls == 2 * len(exchanges)


def test_rejections_fall_back_to_the_nearest_frontier(tmp_path):
    """Module b says no to everything: every candidate is dropped, then the frontier."""
    answers = tmp_path / "answers.jsonl"
    lines = []
    for _ in range(40):
        lines += [{"answer": "Area 1 looks best."}, {"answer": "1"},
                  {"answer": "No, that area is already explored."}, {"answer": "no"}]
    answers.write_text("".join(json.dumps(a) + "\n" for a in lines))
    house, episode = generated_episode(6)
    traces = []
    agent = EffiNavAgent(ReplayVLM(answers), GroundTruthDetector())
    collector = EvidenceCollector("bed")
    run(agent, house, episode, max_steps=60, traces=traces, on_step=collector)
    kinds = [e.kind for t in traces for e in t.events]
    assert "all_rejected" in kinds and "frontier_fallback" in kinds
    checks = [e for t in traces for e in t.exchanges if e.module == "check"]
    assert checks and all(e.parsed is False for e in checks)
    # No VLM chose any of the search, so the evaluation counts all of it as fallback metres.
    evidence = collector.finish(None, "max_steps")
    assert evidence.fallbacks == kinds.count("frontier_fallback")
    assert evidence.fallback_path_length > 1.0
    assert evidence.fallback_path_length == pytest.approx(evidence.search_path_length)


def test_exhausted_replay_file_falls_back_and_the_run_goes_on(tmp_path):
    answers = tmp_path / "short.jsonl"
    answers.write_text('{"answer": "2"}\n')
    house, episode = generated_episode(6)
    traces = []
    outcome = run(EffiNavAgent(ReplayVLM(answers), GroundTruthDetector()), house, episode,
                  max_steps=60, traces=traces)
    assert outcome.steps > 20
    events = [e for t in traces for e in t.events]
    assert any(e.kind == "vlm_error" and "exhausted" in e.message for e in events)
    assert any(e.kind == "frontier_fallback" for e in events)


def agent_in_house_3(**effinav_settings):
    """An EffiNav agent looking for the bed in house 3, its environment and first frame."""
    house, episode = generated_episode(3)
    agent = EffiNavAgent(oracle_for(house), GroundTruthDetector())
    for key, value in effinav_settings.items():
        setattr(agent.effinav, key, value)
    agent.reset("bed")
    env = SimEnv(house)
    return agent, env, env.reset(episode)


def after_the_first_frame(**effinav_settings):
    """An EffiNav agent in house 3 that has seen its first frame, the frame, and a planning
    grid with no free cell yet (each test opens the patch of floor it needs)."""
    agent, _, observation = agent_in_house_3(**effinav_settings)
    agent.act(observation)
    row, col = agent.map.spec.to_cell(observation.pose.x, observation.pose.y)
    return agent, observation, np.zeros(agent.map.spec.shape, bool), row, col


def test_module_c_dilates_an_unreachable_destination():
    agent, observation, free, row, col = after_the_first_frame()
    spec = agent.map.spec
    free[row - 3:row + 4, col - 3:col + 20] = True
    target_xy = np.array(spec.to_world(row, col + 24))[None, :]  # 4 cells past free space
    agent.effinav.destination_dilations = 2
    assert agent.destinations({1: target_xy}, [1], free, observation) == {1: None}
    agent.effinav.destination_dilations = 5
    dest = agent.destinations({1: target_xy}, [1], free, observation)[1]
    assert dest is not None
    r, c = spec.to_cell(dest[0], dest[1])
    assert free[r, c] and c == col + 19


def first_decision_on_a_patch_of_floor(prune_unreachable: bool):
    """One decision after the first frame, planned on a 7 x 7-cell patch of free floor around
    the robot: the candidate region lies outside it, out of reach."""
    agent, observation, free, row, col = after_the_first_frame(
        use_look_around_views=False, prune_unreachable=prune_unreachable)
    free[row - 3:row + 4, col - 3:col + 4] = True
    trace, calls = StepTrace(), agent.vlm_calls
    target = agent.choose_exploration(observation, free, trace)
    return target, agent.vlm_calls - calls, trace


def test_an_unreachable_region_is_not_offered_to_the_vlm():
    target, calls, trace = first_decision_on_a_patch_of_floor(prune_unreachable=True)
    assert target is None and calls == 0 and not trace.exchanges
    assert trace.candidate_ids == [] and trace.reason == "no candidate region has a reachable cell"
    assert any(e.kind == "no_path" and "regions [1]" in e.message for e in trace.events)
    assert [(r.id, r.why) for r in trace.not_offered] == [(1, "unreachable")]
    # The paper's order asks both modules about it first.
    target, calls, trace = first_decision_on_a_patch_of_floor(prune_unreachable=False)
    assert target is None and calls == 4 and trace.candidate_ids == [1]
    assert trace.not_offered == []


def test_a_region_inside_the_explored_area_is_marked_as_pruned():
    agent, observation, free, row, col = after_the_first_frame(use_look_around_views=False)
    agent.map._explored[:] = True  # as if the robot had swept the whole map already
    trace, calls = StepTrace(), agent.vlm_calls
    agent.choose_exploration(observation, free, trace)
    assert agent.vlm_calls == calls and trace.candidate_ids == []
    assert [(r.id, r.why) for r in trace.not_offered] == [(1, "explored")]
    region = trace.candidates == 1
    u, v = (int(round(c)) for c in trace.not_offered[0].centre)
    assert region[v, u]


def test_regions_left_out_in_look_around_views_name_their_view():
    """Region numbers run on across the four views; the camera image shows only those ahead,
    so each left-out region says which view it lay in."""
    agent, env, observation = agent_in_house_3()
    for _ in range(20):  # the initial spin stores the other views
        if len(agent.panorama(observation)) == 4:
            break
        action, _ = agent.act(observation)
        observation = env.step(action)
    assert len(agent.panorama(observation)) == 4
    agent.map._explored[:] = True
    trace = StepTrace()
    agent.choose_exploration(observation, np.ones(agent.map.spec.shape, bool), trace)
    left_out = trace.not_offered
    assert {r.why for r in left_out} == {"explored"} and trace.candidate_ids == []
    assert len({r.id for r in left_out}) == len(left_out)
    assert {r.view for r in left_out} - {"ahead"}  # some lay in another view
    for region in left_out:
        if region.view == "ahead":
            u, v = (int(round(c)) for c in region.centre)
            assert trace.candidates[v, u] == region.id


def test_stop_is_the_last_action():
    house, episode = generated_episode(4)
    traces = []
    outcome = run(FrontierAgent(GroundTruthDetector()), house, episode, traces=traces)
    assert outcome.stop_reason == "agent_stop" and traces[-1].mode == "stop"


def test_multi_goal_repeat_is_driven_to_from_memory():
    from effinav.sim.procedural import generate_house

    goals = ["bed", "toilet", "bed"]
    house = generate_house(2, required_categories=tuple(goals))
    episode = make_episodes([("generated/2", house)], 1, 2, categories=["bed"])[0]
    episode.goal_categories = goals
    outcome = run(EffiNavAgent(oracle_for(house), GroundTruthDetector()), house, episode)
    subtasks = outcome.extra["subtasks"]
    assert [t["goal"] for t in subtasks] == goals
    assert all(t["success"] for t in subtasks)
    repeat = subtasks[2]
    assert repeat["from_memory"] is True and repeat["spl"] >= 0.8
    assert subtasks[0]["from_memory"] is False


def test_object_memory_merges_nearby_sightings():
    from effinav.agents.memory import ObjectMemory

    memory = ObjectMemory(merge_distance=1.0)
    memory.add("bed", np.array([[1.0, 1.0], [1.2, 1.0]]), step=3)
    memory.add("bed", np.array([[1.5, 1.1]]), step=9)
    memory.add("bed", np.array([[5.0, 5.0]]), step=12)
    memory.add("toilet", np.array([[1.1, 1.0]]), step=12)
    assert len(memory.of("bed")) == 2 and memory.of("bed")[0].sightings == 2
    assert memory.nearest("bed", (4.0, 4.0)).first_step == 12
    assert memory.nearest("sofa", (0, 0)) is None


def pillow_on_a_bed(room: tuple[float, float], bed: Box, pillow_xy: tuple[float, float],
                    start: Pose):
    """A box room of size ``room`` with a 0.5 m high bed and a 0.4 m pillow on it, and a
    one-episode set to find the pillow from ``start``."""
    pillow = Box((*pillow_xy, 0.575), (0.4, 0.4, 0.15))
    objects = [HouseObject(1, "bed", bed, room_id=0), HouseObject(2, "pillow", pillow, room_id=0)]
    house = box_room(*room, objects)
    episode = make_episodes([("box", house)], 1, 0, categories=["pillow"],
                            geodesic_band=(0.0, 30.0))[0]
    episode.start_pose = start
    return house, episode


def pillow_on_a_wide_bed():
    """A pillow 0.55 m in from the near edge of a bed that fills the room's far end, wall to
    wall: no floor cell comes within 0.75 m of it, the nearest is about 0.85 m away (inside
    the 1 m success distance)."""
    return pillow_on_a_bed((6.0, 4.0), Box((5.0, 2.0, 0.25), (2.0, 4.0, 0.5)), (4.75, 2.0),
                           Pose(1.5, 2.0, 0.0))


def test_a_goal_out_of_reach_on_furniture_is_stopped_at_from_the_nearest_floor():
    house, episode = pillow_on_a_wide_bed()
    traces = []
    agent = FrontierAgent(GroundTruthDetector())
    agent.config.spin_turns = 0
    outcome = run(agent, house, episode, traces=traces)
    assert outcome.success is True and outcome.stop_reason == "agent_stop"
    assert outcome.steps < 20
    relaxed = [e for t in traces for e in t.events if e.kind == "stop_relaxed"]
    assert len(relaxed) == 1  # re-detections work it out again, but say it only once
    stop_distance = float(traces[-1].reason.split()[1])
    assert agent.config.reach_distance < stop_distance <= agent.config.stop_distance_max


def test_without_the_relaxed_stop_a_goal_out_of_reach_is_given_up():
    house, episode = pillow_on_a_wide_bed()
    agent = FrontierAgent(GroundTruthDetector())
    agent.config.spin_turns = 0
    agent.config.stop_distance_max = agent.config.reach_distance
    outcome = run(agent, house, episode, max_steps=150)
    assert outcome.success is False  # it explores instead, and stops with nothing left


def pillow_across_a_bed():
    """A pillow near the back of a bed that stands free in the room: from the back, round
    the bed, a spot 0.55 m from it is reachable; from the front, where the robot starts, the
    nearest spot is about 0.8 m away, inside the 1 m success distance, for a third of the
    drive."""
    return pillow_on_a_bed((5.25, 5.0), Box((3.625, 2.5, 0.25), (1.25, 3.4, 0.5)), (3.75, 2.5),
                           Pose(1.0, 2.5, 0.0))


def bed_behind_a_marked_doorway(forget_bumps: int):
    """The two-room house with a bed in the kitchen, hidden from the bedroom start by the
    wall beside the doorway, and an agent whose map, after its first step, holds collision
    marks across the whole doorway, heavy enough that no view clears them (as a bump in the
    camera's blind zone is never seen through): the only way on is closed by marks alone."""
    house = two_room_house()
    house.objects.append(HouseObject(1, "bed", Box((7.2, 0.5, 0.3), (1.0, 0.8, 0.6)), 1))
    episode = make_episodes([("two_rooms", house)], 1, 0, categories=["bed"],
                            geodesic_band=(0.0, 30.0))[0]
    episode.start_pose = Pose(1.0, 0.7, 0.0)
    agent = FrontierAgent(GroundTruthDetector())
    agent.config.forget_bumps = forget_bumps
    across = np.stack(np.meshgrid(np.arange(3.85, 4.16, 0.025),
                                  np.arange(1.4, 2.61, 0.025)), -1).reshape(-1, 2)
    original = agent.act

    def act(observation):
        first = agent.map is None
        action, trace = original(observation)
        if first:
            agent.map.mark_obstacles_xy(across, weight=200)
        return action, trace

    agent.act = act
    return house, episode, agent


def test_collision_marks_that_close_the_way_on_are_forgotten_before_giving_up():
    house, episode, agent = bed_behind_a_marked_doorway(forget_bumps=0)
    traces = []
    outcome = run(agent, house, episode, max_steps=300, traces=traces)
    assert outcome.success is False and outcome.stop_reason == "agent_stop"
    assert traces[-1].reason.startswith(EXPLORED_ALL)  # what the failure rules read

    house, episode, agent = bed_behind_a_marked_doorway(forget_bumps=2)
    traces = []
    outcome = run(agent, house, episode, max_steps=300, traces=traces)
    assert outcome.success is True
    forgotten = [e for t in traces for e in t.events if e.kind == "bumps_forgotten"]
    assert len(forgotten) == 1 and "(1 of 2)" in forgotten[0].message


def test_the_logged_map_shows_collision_marks_and_the_planners_margin():
    """What the debugger's map/occupancy shows of the step's map: the marked doorway in the
    class of its own, floor seen free beside the dividing wall but too close to it for the
    body's centre, and the wall itself as a wall (seen near the floor and above
    ``map.wall_min_height``)."""
    house, episode, agent = bed_behind_a_marked_doorway(forget_bumps=0)
    traces = []
    run(agent, house, episode, max_steps=13, traces=traces)
    layers = traces[-1].map
    classes = map_classes(layers)[::-1]  # back to [row, col]
    names = {k: name for k, name, _colour in MAP_CLASSES}
    assert names[classes[layers.spec.to_cell(4.0, 2.0)]] == "obstacle marked by a collision"
    beside_wall = layers.spec.to_cell(3.82, 0.6)
    assert layers.free[beside_wall] and not layers.plannable[beside_wall]
    assert names[classes[beside_wall]] == "free, too close to an obstacle for the body"
    assert names[classes[layers.spec.to_cell(3.0, 0.6)]] == "free"
    assert names[classes[layers.spec.to_cell(3.97, 0.5)]] == (
        "wall: obstacle seen near the floor and above agent.map.wall_min_height")
    lower = layers.obstacle & ~layers.walls & ~layers.marked
    assert ((classes == 3) == lower).all()
    assert ((classes == 6) == (layers.walls & ~layers.marked)).all()


def test_a_kept_trace_shows_the_map_of_its_own_step():
    """Each layer of a step's logged map is its own array: later steps must not write into
    the traces kept of earlier ones (the map's explored layer is a live view)."""
    house, episode = generated_episode(3)
    traces = []
    run(FrontierAgent(GroundTruthDetector()), house, episode, max_steps=4, traces=traces)
    explored = [t.map.explored.sum() for t in traces]
    assert explored[0] < explored[-1], "the spin sweeps more of the house each turn"


def test_a_goal_seen_across_furniture_is_stopped_at_from_the_near_side():
    house, episode = pillow_across_a_bed()
    outcomes, events = {}, {}
    for detour in (1.0, float("inf")):
        traces = []
        agent = FrontierAgent(GroundTruthDetector())
        agent.config.spin_turns = 0
        agent.config.stop_detour = detour
        outcomes[detour] = run(agent, house, episode, traces=traces)
        events[detour] = [e.message for t in traces for e in t.events
                          if e.kind == "stop_relaxed"]
    near, round_the_bed = outcomes[1.0], outcomes[float("inf")]
    assert near.success is True and round_the_bed.success is True
    assert near.path_length < 2.5 < 4.0 < round_the_bed.path_length
    assert events[1.0] and all("less driving than to within 0.75 m" in m for m in events[1.0])
    assert events[float("inf")] == []


def test_a_stop_beyond_the_stop_distance_says_how_far_it_is():
    """The follower calls a path done within a step of its end, and the extra step is straight
    ahead only: a robot not facing the goal can stop beyond its stop distance (episode 3 of
    the random 40: 1.04 m from a vase at a 0.88 m stop, outside the success distance). The
    stop must not claim to be within it, and beyond ``stop_distance_max`` it warns."""
    agent = FrontierAgent(GroundTruthDetector())
    agent.reset("vase")
    agent.approacher.set_target([[2.0, 0.0]], reach=0.88, label="vase")
    cases = {1.2: ("within 0.88 m of the vase region", None),
             1.11: ("done 0.89 m from it (stop distance 0.88 m)", "INFO"),
             0.96: ("done 1.04 m from it (stop distance 0.88 m)", "WARN")}
    for x, (reason, level) in cases.items():
        trace = StepTrace()
        action = agent._stop_at_goal(agent.approacher.distance(Pose(x, 0.0, 0.0)), trace)
        assert action == Action.STOP and trace.mode == "stop"
        assert reason in trace.reason
        assert [e.level for e in trace.events if e.kind == "stop_short"] == (
            [level] if level else [])


class _TurnForever:
    """An agent that never calls STOP: it turns on the spot until the step limit."""

    def start_episode(self, goals):
        pass

    def reset(self, goal):
        pass

    def act(self, observation):
        return Action.TURN_LEFT, None


def test_success_at_the_step_limit_needs_stop_only_when_asked():
    bed = HouseObject(1, "bed", Box((3.2, 1.5, 0.3), (1.2, 1.8, 0.6)), room_id=0)
    house = box_room(5.0, 3.0, [bed])
    episode = make_episodes([("box", house)], 1, 0, categories=["bed"],
                            geodesic_band=(0.0, 30.0))[0]
    episode.start_pose = Pose(2.3, 1.5, 0.0)  # 0.3 m from the bed's footprint
    outcomes = {}
    for needs_stop in (False, True):
        env = SimEnv(house, success_needs_stop=needs_stop)
        outcomes[needs_stop] = run_episode(env, _TurnForever(), episode, goal="bed",
                                           episode_id="e", scene_id="box", max_steps=5)
    lenient, strict = outcomes[False], outcomes[True]
    assert lenient.stop_reason == strict.stop_reason == "max_steps"
    assert lenient.success is True and lenient.spl == 1.0
    assert strict.success is False and strict.spl == 0.0


def test_the_config_key_reaches_the_simulator():
    from app.episode_setup import sim_env
    from effinav.config import resolve
    from effinav.settings import RunConfig

    house = box_room(5.0, 3.0, [])
    assert sim_env(house, RunConfig()).success_needs_stop is False
    config = resolve(RunConfig(), None, ["episode.success_needs_stop=true"])
    assert sim_env(house, config).success_needs_stop is True
