"""The failure taxonomy on constructed evidence: each rule, and which rule wins when several
apply; and the evidence collector on hand-made frames and traces."""

from __future__ import annotations

import numpy as np
import pytest

from effinav.eval.evidence import EpisodeEvidence, EvidenceCollector
from effinav.eval.failures import (
    CONSTRAINT_MAP,
    EXPLORED_ALL,
    FAILURE_CAUSES,
    MISMATCH,
    OTHERS,
    SEMANTIC,
    TIMEOUT,
    classify_failure,
)
from effinav.perception.gt_detector import GroundTruthDetectorConfig
from effinav.sim.categories import category_index
from effinav.trace import Detection, StepTrace
from effinav.types import CameraIntrinsics, Observation, Pose
from effinav.vlm.base import VQAExchange

GIVE_UP = f"{EXPLORED_ALL}: explored all reachable space"


def evidence(**fields) -> EpisodeEvidence:
    base = dict(goal="bed", success=False, stop_reason="max_steps", final_mode="explore",
                final_reason="nearest frontier", goal_in_view_steps=0,
                goal_recognisable_steps=0)
    return EpisodeEvidence(**{**base, **fields})


def cause(**fields) -> str | None:
    return classify_failure(evidence(**fields))[0]


def test_success_has_no_cause():
    assert classify_failure(evidence(success=True, stop_reason="agent_stop")) == (None, "")


def test_error_is_others_with_the_message():
    got, detail = classify_failure(evidence(stop_reason="error", error="KeyError: 'x'"))
    assert got == OTHERS and "KeyError" in detail


def test_constraint_map_when_the_agent_gave_up_with_nothing_left():
    assert cause(stop_reason="agent_stop", final_mode="stop", final_reason=GIVE_UP) == \
        CONSTRAINT_MAP


def test_constraint_map_says_when_collision_marks_were_forgotten():
    _, detail = classify_failure(evidence(stop_reason="agent_stop", final_mode="stop",
                                          final_reason=GIVE_UP))
    assert detail == "explored all reachable space without finding the bed"
    _, detail = classify_failure(evidence(stop_reason="agent_stop", final_mode="stop",
                                          final_reason=GIVE_UP, collision_events=4,
                                          bumps_forgotten=2))
    assert detail.endswith("(4 collisions, their marks forgotten twice)")


def test_timeout_when_the_step_limit_hits_while_exploring():
    got, detail = classify_failure(evidence(stop_reason="max_steps"))
    assert got == TIMEOUT and "explore" in detail


@pytest.mark.parametrize("stop_reason", ["agent_stop", "max_steps"])
def test_category_mismatch_when_the_goal_region_came_from_a_wrong_object(stop_reason):
    got, detail = classify_failure(evidence(
        stop_reason=stop_reason, final_mode="stop" if stop_reason == "agent_stop" else "approach",
        fed_categories=["sofa"], committed=True, goal_detected_steps=0))
    assert got == MISMATCH and "sofa" in detail


def test_no_mismatch_when_the_wrong_region_was_dropped_before_the_end():
    assert cause(fed_categories=["sofa"], committed=False) == TIMEOUT


def test_semantic_when_the_goal_was_recognisable_but_never_detected():
    got, detail = classify_failure(evidence(goal_in_view_steps=4, goal_recognisable_steps=3))
    assert got == SEMANTIC and "3 step" in detail


def test_seen_and_detected_goal_is_not_semantic():
    assert cause(goal_recognisable_steps=3, goal_detected_steps=3, committed=True,
                 fed_categories=["bed"]) == OTHERS


def test_semantic_when_the_vlm_never_chose_the_region_showing_the_goal():
    got, detail = classify_failure(evidence(goal_offered_decisions=2, goal_chosen_decisions=0))
    assert got == SEMANTIC and "VLM" in detail
    assert cause(goal_offered_decisions=2, goal_chosen_decisions=1) == TIMEOUT


@pytest.mark.parametrize("left", [None, 0.15, 1.0])
def test_others_for_stopping_at_the_real_goal_outside_the_success_distance(left):
    got, detail = classify_failure(evidence(
        stop_reason="agent_stop", final_mode="stop", committed=True, fed_categories=["bed"],
        goal_recognisable_steps=2, goal_detected_steps=2, distance_to_goal_at_end=left))
    assert got == OTHERS and "outside the success distance" in detail


def test_others_names_a_stop_metres_from_every_goal_the_episode_counts():
    """Held-out episode 75: the robot stopped beside a pillow the episode maker left out
    (unseen from its own success region), 16.9 m by path from every listed pillow."""
    got, detail = classify_failure(evidence(
        goal="pillow", stop_reason="agent_stop", final_mode="stop", committed=True,
        fed_categories=["pillow"], goal_detected_steps=7, distance_to_goal_at_end=16.9))
    assert got == OTHERS
    assert detail == ("stopped at a detected pillow 16.9 m by path from every pillow the "
                      "episode counts (another instance, or goal points far off)")


def test_others_for_running_out_of_steps_on_the_way_to_the_real_goal():
    got, detail = classify_failure(evidence(
        final_mode="approach", committed=True, fed_categories=["bed"], goal_detected_steps=1))
    assert got == OTHERS and "did not reach" in detail


def test_others_for_episodes_cut_short():
    assert cause(stop_reason="env_end") == OTHERS


def test_precedence_error_then_mismatch_then_semantic_then_ending():
    everything = dict(stop_reason="agent_stop", final_mode="stop", final_reason=GIVE_UP,
                      fed_categories=["bed", "sofa"], committed=True,
                      goal_recognisable_steps=5, goal_offered_decisions=1)
    assert cause(**everything, error="boom") == OTHERS
    assert cause(**everything) == MISMATCH
    assert cause(**{**everything, "committed": False}) == SEMANTIC
    assert cause(**{**everything, "committed": False, "goal_recognisable_steps": 0,
                    "goal_offered_decisions": 0}) == CONSTRAINT_MAP
    semantic_over_timeout = {**everything, "committed": False, "stop_reason": "max_steps"}
    assert cause(**semantic_over_timeout) == SEMANTIC


def test_every_cause_is_one_of_the_five():
    assert len(FAILURE_CAUSES) == 5
    for fields in [{}, {"stop_reason": "env_end"}, {"error": "x"},
                   {"stop_reason": "agent_stop", "final_reason": GIVE_UP}]:
        assert cause(**fields) in FAILURE_CAUSES


def test_evidence_round_trips_through_json():
    ev = evidence(fed_categories=["sofa"], min_distance_to_goal=1.5)
    assert EpisodeEvidence.from_json(ev.as_json()) == ev


# -- the collector --------------------------------------------------------------------------
W, H = 64, 48
BED = category_index("bed")
SOFA = category_index("sofa")
DETECTOR = GroundTruthDetectorConfig(min_pixels=2000, max_depth=6.0)
"""2000 px of 640x480 is 20 px at 64x48."""


def frame(bed_pixels: int = 0, depth: float = 3.0) -> Observation:
    semantic = np.full((H, W), -1, np.int32)
    instance = np.full((H, W), -1, np.int32)
    semantic.flat[:bed_pixels] = BED
    instance.flat[:bed_pixels] = 7
    return Observation(rgb=np.zeros((H, W, 3), np.uint8),
                       depth=np.full((H, W), depth, np.float32), pose=Pose(0.0, 0.0, 0.0),
                       intrinsics=CameraIntrinsics.from_hfov(W, H, 90.0), semantic=semantic,
                       instance=instance)


def run_collector(steps, distance=lambda: 2.0) -> EvidenceCollector:
    collector = EvidenceCollector("bed", DETECTOR, distance_fn=distance)
    for i, (obs, trace) in enumerate(steps):
        collector(i, obs, None, trace)
    return collector


def test_collector_counts_a_recognisable_goal_and_ignores_far_or_tiny_ones():
    steps = [(frame(40), StepTrace()), (frame(5), StepTrace()), (frame(40, depth=9.0),
             StepTrace()), (frame(0), StepTrace())]
    ev = run_collector(steps).finish(False, "max_steps")
    assert ev.goal_in_view_steps == 3
    assert ev.goal_recognisable_steps == 1
    assert ev.goal_detected_steps == 0 and ev.distance_to_goal_at_end == 2.0
    assert classify_failure(ev)[0] == SEMANTIC


def test_collector_counts_collisions_and_forgotten_marks_into_the_constraint_map_detail():
    bumped, forgot, last = StepTrace(), StepTrace(), StepTrace(mode="stop", reason=GIVE_UP)
    bumped.event("collision", "the last move was blocked", "INFO")
    forgot.event("bumps_forgotten", "nothing reachable: forgetting the 5 cells", "WARN")
    ev = run_collector([(frame(), bumped), (frame(), bumped), (frame(), forgot),
                        (frame(), last)]).finish(False, "agent_stop")
    assert (ev.collision_events, ev.bumps_forgotten) == (2, 1)
    assert classify_failure(ev) == (
        CONSTRAINT_MAP, "explored all reachable space without finding the bed (2 collisions, "
        "their marks forgotten once)")


def test_collector_records_what_fed_the_goal_region_and_the_final_state():
    fired = StepTrace(mode="explore")
    fired.detections = [Detection((0, 0, 5, 5), "bed", true_category="sofa")]
    fired.event("detector_fired", "bed detected", "INFO")
    fired.event("vlm_error", "module a gave no decision")
    last = StepTrace(mode="stop", reason="within 0.75 m of the bed region")
    last.goal_xy = (1.0, 2.0)
    distances = iter([3.0, 0.5, float("inf")])
    collector = run_collector([(frame(), fired), (frame(), last), (frame(), None)],
                              distance=lambda: next(distances))
    ev = collector.finish(False, "agent_stop")
    assert ev.fed_categories == ["sofa"] and ev.mismatched == ["sofa"]
    assert ev.committed and ev.final_mode == "stop" and ev.goal_detected_steps == 0
    assert ev.min_distance_to_goal == 0.5 and ev.vlm_errors == 1
    assert ev.distance_to_goal_at_end is None  # the last sample: unreachable, not 0.5
    assert classify_failure(ev)[0] == MISMATCH


def vlm_step(chosen: int, verdict: bool | None) -> StepTrace:
    trace = StepTrace(mode="explore")
    trace.candidates = np.zeros((H, W), np.int32)
    trace.candidates[:, :32] = 1
    trace.candidates[:, 32:] = 2
    trace.candidate_ids = [1, 2]
    trace.exchanges = [VQAExchange("ego", "which?", [], parsed=1, candidate=chosen)]
    if verdict is not None:
        trace.exchanges.append(VQAExchange("check", "good?", [], parsed=verdict,
                                           candidate=chosen))
    return trace


def test_collector_judges_vlm_decisions_against_the_visible_goal():
    # The bed fills the first rows of the left half: region 1 shows it, region 2 does not.
    bed_left = frame()
    bed_left.semantic[:, :32] = BED
    ev = run_collector([(bed_left, vlm_step(2, True)), (bed_left, vlm_step(1, False)),
                        (bed_left, vlm_step(1, None)), (frame(), vlm_step(1, True))]
                       ).finish(False, "max_steps")
    assert ev.goal_offered_decisions == 3
    assert ev.goal_chosen_decisions == 1


def test_collector_without_ground_truth_leaves_visibility_unknown():
    obs = frame()
    obs.semantic = None
    ev = run_collector([(obs, StepTrace())]).finish(False, "max_steps")
    assert ev.goal_in_view_steps is None and ev.goal_recognisable_steps is None
    assert classify_failure(ev)[0] == TIMEOUT


def test_collector_with_an_unknown_goal_category_still_collects():
    collector = EvidenceCollector("flux capacitor", DETECTOR)
    collector(0, frame(40), None, StepTrace())
    assert collector.finish(False, "max_steps").goal_in_view_steps is None


def test_sofa_pixels_are_not_the_bed():
    obs = frame()
    obs.semantic[:] = SOFA
    ev = run_collector([(obs, StepTrace())]).finish(False, "max_steps")
    assert ev.goal_in_view_steps == 0


def test_collector_splits_each_move_by_the_mode_of_the_step_that_made_it():
    # Five 1 m moves east. Steps 0-1 explore (the second one, to a fallback frontier, away
    # from the goal), step 2 explores on with a goal region held but no way to it yet, steps
    # 3-4 approach.
    modes = ["explore", "explore", "explore", "approach", "approach", "stop"]
    distances = iter([6.0, 5.0, 5.5, 4.5, 3.5, 2.5])
    steps = []
    for i, mode in enumerate(modes):
        trace = StepTrace(mode=mode)
        trace.goal_xy = (9.0, 0.0) if i >= 2 else None
        if i == 1:
            trace.fallback = True  # the flag counts, not the words of the reason
            trace.event("frontier_fallback", "going to the nearest frontier")
        obs = frame()
        obs.pose = Pose(100.0, 100.0, 0.0)  # odometry that drifted: the true pose counts
        obs.true_pose = Pose(float(i), 0.0, 0.0)
        steps.append((obs, trace))
    ev = run_collector(steps, distance=lambda: next(distances)).finish(False, "agent_stop")
    assert ev.search_path_length == pytest.approx(3.0)
    assert ev.search_progress == pytest.approx(1.5)  # 6.0 -> 4.5, over a 0.5 m detour
    assert ev.approach_path_length == pytest.approx(2.0)
    assert ev.approach_progress == pytest.approx(2.0)
    assert ev.fallback_path_length == pytest.approx(1.0)  # a share of the search
    assert ev.fallback_progress == pytest.approx(-0.5) and ev.fallbacks == 1
    assert EpisodeEvidence.from_json(ev.as_json()) == ev


@pytest.mark.parametrize("samples", [[None, None, None], [3.0, float("inf"), 2.0]],
                         ids=["no distance", "lost mid-episode"])
def test_collector_leaves_progress_unknown_where_the_env_lost_the_distance(samples):
    distance = iter(samples).__next__
    steps = []
    for i in range(3):
        obs = frame()
        obs.pose = Pose(0.0, 0.5 * i, 0.0)  # no true pose: odometry is the path
        steps.append((obs, StepTrace(mode="explore")))
    ev = run_collector(steps, distance=distance).finish(False, "max_steps")
    assert ev.search_path_length == pytest.approx(1.0) and ev.approach_path_length == 0.0
    assert ev.search_progress is None and ev.approach_progress is None
    assert ev.fallback_progress is None
