"""The exploration choices that cost the most (effinav.eval.decisions): each choice's search
moves as the evidence collector counts them, the ranking over a run, the summary and report,
and a real EffiNav episode whose choices line up with its steps."""

from __future__ import annotations

import numpy as np
import pytest

from app.logger import EpisodeLogger
from app.recording_reader import Recording, choices
from app.runner import run_episode
from app.sinks import SinkOptions, open_recording
from effinav.agents.effinav_agent import EffiNavAgent
from effinav.envs.sim_env import SimEnv
from effinav.eval.decisions import ChoiceTotals, choice_totals, costliest_decisions
from effinav.eval.evidence import EpisodeEvidence, EvidenceCollector
from effinav.eval.report import render_report
from effinav.eval.summary import summarize_run
from effinav.perception.gt_detector import GroundTruthDetector
from effinav.sim.config import SimConfig
from effinav.trace import StepTrace
from effinav.types import CameraIntrinsics, Observation, Pose
from effinav.vlm.oracle import OracleVLM, house_room_lookup
from tests.test_agents import generated_episode


def observation_at(x: float) -> Observation:
    return Observation(rgb=np.zeros((8, 8, 3), np.uint8), depth=np.ones((8, 8), np.float32),
                       pose=Pose(x, 0.0, 0.0), intrinsics=CameraIntrinsics.from_hfov(8, 8, 90.0))


def step(mode: str, reason: str = "", chose: bool = False, fallback: bool = False) -> StepTrace:
    trace = StepTrace(mode=mode, reason=reason, fallback=fallback)
    trace.chose_target = chose
    return trace


def test_each_choice_owns_the_search_moves_up_to_the_next_one():
    # 1 m moves east. Step 0 spins (no move), step 1 chooses region 2 and drives two moves
    # toward the goal; step 3 falls back to a frontier and drives one move away; step 4
    # approaches, which belongs to no choice.
    traces = [step("spin"), step("explore", "VLM chose region 2 of [1, 2]", chose=True),
              step("explore", "VLM chose region 2 of [1, 2]"),
              step("explore", "fallback: nearest frontier, 2.0 m away by path", chose=True,
                   fallback=True),
              step("approach"), step("stop")]
    xs = [0.0, 0.0, 1.0, 2.0, 3.0, 4.0]
    distances = iter([6.0, 6.0, 5.0, 4.0, 4.5, 3.5])
    collector = EvidenceCollector("bed", distance_fn=lambda: next(distances))
    for i, (x, trace) in enumerate(zip(xs, traces, strict=True)):
        collector(i, observation_at(x), None, trace)
    ev = collector.finish(True, "agent_stop")
    assert ev.decisions == [
        {"step": 1, "choice": "VLM chose region 2 of [1, 2]", "fallback": False,
         "driven_m": 2.0, "progress_m": 2.0},
        {"step": 3, "choice": "fallback: nearest frontier, 2.0 m away by path",
         "fallback": True, "driven_m": 1.0, "progress_m": -0.5},
    ]
    assert sum(d["driven_m"] for d in ev.decisions) == pytest.approx(ev.search_path_length)
    assert ev.approach_path_length == pytest.approx(1.0)
    assert EpisodeEvidence.from_json(ev.as_json()) == ev


def test_a_choice_driven_where_the_distance_was_lost_has_no_progress():
    distances = iter([3.0, None, 2.0])
    collector = EvidenceCollector("bed", distance_fn=lambda: next(distances))
    for i in range(3):
        collector(i, observation_at(float(i)), None, step("explore", "nearest frontier",
                                                          chose=i == 0))
    (decision,) = collector.finish(False, "max_steps").decisions
    assert decision["driven_m"] == pytest.approx(2.0) and decision["progress_m"] is None


def result(episode: str, decisions: list[dict], success: bool = True) -> dict:
    return {"episode_id": episode, "scene_id": "house", "goal": "bed", "success": success,
            "spl": 0.5 if success else 0.0, "path_length": 9.0, "geodesic_distance": 4.0,
            "failure": None if success else "Timeout", "evidence": {"decisions": decisions}}


def choice(step: int, driven: float, progress: float | None, fallback: bool = False) -> dict:
    return {"step": step, "choice": f"VLM chose region {step}", "fallback": fallback,
            "driven_m": driven, "progress_m": progress}


def two_episodes_and_an_old_line() -> list[dict]:
    """A success with a pick that led away, a failure with a fallback and a choice whose
    progress is unknown, and a line from before choices were listed."""
    return [result("a", [choice(12, 3.0, 3.0), choice(40, 3.0, -2.0)]),
            result("b", [choice(20, 4.0, 1.0, fallback=True), choice(30, 9.0, None)],
                   success=False),
            {"episode_id": "old", "scene_id": "house", "success": True, "evidence": {}}]


def test_the_run_lists_its_largest_excesses_first_failures_included():
    lines = two_episodes_and_an_old_line()
    top = costliest_decisions(lines)
    assert [(d.episode_id, d.step, d.excess_m) for d in top] == [
        ("a", 40, 5.0), ("b", 20, 3.0), ("a", 12, 0.0)]  # unknown progress is not ranked
    assert top[1].fallback and not top[1].success
    assert [d.step for d in costliest_decisions(lines, count=1)] == [40]


def test_a_runs_choices_add_up_with_the_costliest_tenths_share():
    lines = two_episodes_and_an_old_line()
    totals = choice_totals(lines)
    # Excesses 5, 3 and 0 (the unknown progress has none); the costliest tenth is one choice.
    assert totals.as_json() == {"episodes": 2, "choices": 4, "fallbacks": 1, "driven_m": 19.0,
                                "excess_m": 8.0, "costliest_tenth_m": 5.0,
                                "costliest_tenth_share": 0.625}
    assert ChoiceTotals.from_json(totals.as_json()) == totals
    assert totals.text() == ("4 choices in 2 episodes (1 of them fallbacks no VLM chose), "
                             "19.0 m driven on them, 8.0 m of excess; the costliest tenth of "
                             "the choices holds 62 % of it.")
    assert choice_totals([lines[2]]) is None


def test_summary_and_report_name_the_costliest_choices():
    kept = {**result("b", [choice(7, 2.0, 0.0)], success=False),
            "recording": "/runs/x/recordings/effinav-house-b.rrd"}
    lines = [result("a", [choice(12, 3.0, 3.0), choice(40, 3.0, -2.0)]), kept]
    summary = summarize_run(lines, {"agent": "effinav", "vlm": "oracle"})
    assert summary["costliest_decisions"][0] == {
        "scene_id": "house", "episode_id": "a", "goal": "bed", "success": True, "step": 40,
        "choice": "VLM chose region 40", "fallback": False, "driven_m": 3.0,
        "progress_m": -2.0, "excess_m": 5.0, "recording": None}
    assert summary["costliest_decisions"][1]["recording"] == kept["recording"]
    assert summary["choice_totals"] == choice_totals(lines).as_json()
    report = render_report(summary)
    assert choice_totals(lines).text() in report
    assert "## Costliest decisions" in report and "effinav inspect REC.rrd --step N" in report
    assert "| a | `house` | bed | yes | 40 | VLM chose region 40 | 3.0 | -2.0 | 5.0 | - |" in report
    assert ("| b | `house` | bed | no | 7 | VLM chose region 7 | 2.0 | 0.0 | 2.0 | "
            "`recordings/effinav-house-b.rrd` |") in report
    none = summarize_run([result("a", [])], {"agent": "frontier"})
    assert none["costliest_decisions"] == [] and "Costliest" not in render_report(none)


@pytest.mark.parametrize("odometry_noise", [0.0, 0.02])
def test_an_effinav_episodes_choices_are_the_steps_that_chose_and_cover_its_search(
        tmp_path, odometry_noise):
    """...and its recording lists the same choices with the same metres, for `inspect`, with
    drifting odometry too: the recording's path length follows the true path, as the line's."""
    house, episode = generated_episode(3)
    env = SimEnv(house, SimConfig(odometry_noise_std=odometry_noise))
    agent = EffiNavAgent(OracleVLM(room_lookup=house_room_lookup(house)), GroundTruthDetector())
    traces = {}
    collector = EvidenceCollector(episode.object_category, distance_fn=env.distance_to_goal)

    def on_step(i, observation, action, trace):
        traces[i] = trace
        collector(i, observation, action, trace)

    logger = EpisodeLogger(open_recording("effinav/test/3", SinkOptions(out=tmp_path / "3.rrd")))
    outcome = run_episode(env, agent, episode, goal=episode.object_category,
                          episode_id=episode.episode_id, scene_id=episode.scene_id,
                          max_steps=300, on_step=on_step, logger=logger)
    logger.close()
    ev = collector.finish(outcome.success, outcome.stop_reason)
    assert ev.decisions, "the episode should need at least one exploration decision"
    assert [d["step"] for d in ev.decisions] == [
        i for i, t in sorted(traces.items()) if t is not None and t.chose_target]
    for d in ev.decisions:
        trace = traces[d["step"]]
        assert d["choice"] == trace.reason and d["fallback"] == trace.fallback
        if not d["fallback"]:  # the VLM's pick: its questions were asked at that very step
            assert any(x.module == "ego" for x in trace.exchanges)
    # The initial spin drives nowhere, so every search metre belongs to some choice.
    assert sum(d["driven_m"] for d in ev.decisions) == pytest.approx(ev.search_path_length,
                                                                      abs=1e-2)
    assert sum(d["progress_m"] for d in ev.decisions) == pytest.approx(ev.search_progress,
                                                                        abs=1e-2)
    # The recording alone gives the same list: its path and distance curves are the true
    # path's and the env's distance, which the collector sampled.
    recorded = choices(Recording(tmp_path / "3.rrd"))
    assert [{k: c[k] for k in ("step", "choice", "fallback")} for c in recorded] == [
        {k: d[k] for k in ("step", "choice", "fallback")} for d in ev.decisions]
    for c, d in zip(recorded, ev.decisions, strict=True):
        assert c["driven_m"] == pytest.approx(d["driven_m"], abs=2e-3)
        assert c["progress_m"] == pytest.approx(d["progress_m"], abs=2e-3)
        assert c["excess_m"] == pytest.approx(c["driven_m"] - c["progress_m"], abs=2e-3)
    # What the logger wrote for the viewer's choices table, at each choice's step, is the same.
    logged = Recording(tmp_path / "3.rrd").rows("agent/choice/cost")
    assert [(r.step, r.first("ChoiceCost:driven_m"), r.first("ChoiceCost:excess_m"))
            for r in logged] == [(c["step"], c["driven_m"], c["excess_m"]) for c in recorded]
    # The approach's metres are in the path but in no choice.
    assert ev.approach_path_length > 0
    assert sum(c["driven_m"] for c in recorded) == pytest.approx(
        outcome.path_length - ev.approach_path_length, abs=1e-2)
