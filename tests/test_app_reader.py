"""Recordings read back through Rerun's own reader: exchanges, events, outcome, images.

The scripted episode (tests/app_fixtures.py) goes through the real logger, so these tests
pin the contract between app/logger.py and app/recording_reader.py.
"""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from app.cli import main
from app.recording_reader import (
    Recording,
    actions,
    camera_rgb,
    choices,
    events,
    exchanges,
    not_offered,
    outcome,
    vlm_images,
    whole_messages_end,
)
from tests.app_fixtures import (
    COLLISION_STEP,
    DECISION_STEP,
    LEFT_OUT_STEP,
    RETRY_STEP,
    STEPS,
    numbered_image,
    observation,
    scripted_recording,
)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    return scripted_recording(tmp_path_factory.mktemp("rec") / "scripted.rrd")


def test_every_exchange_reads_back_in_order(recorded):
    found = exchanges(Recording(recorded))
    assert [(e["step"], e["module"]) for e in found] == [
        (DECISION_STEP, "ego"), (DECISION_STEP, "check"), (RETRY_STEP, "ego")]
    ego, check, retried = found
    assert (ego["parsed"], ego["accepted"], ego["raw_answer"]) == (1, True, "Area 1.")
    assert ego["prompt"] == "To find the bed, which area?"
    assert (check["parsed"], check["candidate"], check["latency_s"]) == (False, 1, 0.25)
    assert (retried["retries"], retried["parsed"], retried["images"]) == (1, 2, 1)


def test_events_cover_agent_and_logger_anomalies(recorded):
    found = {(e["step"], e["kind"]) for e in events(Recording(recorded))}
    assert {(DECISION_STEP, "all_rejected"), (DECISION_STEP, "frontier_fallback"),
            (RETRY_STEP, "replan"), (RETRY_STEP, "unparseable_answer"),
            (COLLISION_STEP, "collision")} <= found


def test_outcome_actions_and_steps(recorded):
    recording = Recording(recorded)
    assert outcome(recording)["stop_reason"] == "agent_stop"
    assert recording.steps() == list(range(STEPS))
    assert actions(recording)[0] == "turn_left"
    assert recording.truncated is None and recording.has_blueprint


def test_images_are_the_ones_sent(recorded):
    recording = Recording(recorded)
    names = [name for name, _ in vlm_images(recording, DECISION_STEP)]
    assert names == ["ego_1", "check_1"]
    ego = _decode(vlm_images(recording, DECISION_STEP)[0][1])
    assert np.abs(ego.astype(int) - numbered_image(DECISION_STEP)).mean() < 4  # JPEG q80
    rgb = _decode(camera_rgb(recording, DECISION_STEP))
    assert np.abs(rgb.astype(int) - observation(DECISION_STEP).rgb).mean() < 4


def test_regions_left_out_before_asking_read_back_with_their_reason(recorded):
    assert not_offered(Recording(recorded)) == [
        {"step": DECISION_STEP, "region": 2, "why": "explored", "view": "ahead"},
        {"step": DECISION_STEP, "region": 3, "why": "no map cell", "view": "to the left"},
        {"step": LEFT_OUT_STEP, "region": 1, "why": "unreachable", "view": "ahead"}]


def test_choices_read_back_with_the_metres_driven_on_each(recorded):
    # The scripted robot drives 0.25 m east per step, 0.25 m nearer the goal each time: the
    # fallback of step 2 owns the moves to steps 3 and 4, the pick of step 4 the last one.
    assert choices(Recording(recorded)) == [
        {"step": DECISION_STEP, "choice": f"scripted step {DECISION_STEP}", "fallback": True,
         "driven_m": 0.5, "progress_m": 0.5, "excess_m": 0.0},
        {"step": RETRY_STEP, "choice": f"scripted step {RETRY_STEP}", "fallback": False,
         "driven_m": 0.25, "progress_m": 0.25, "excess_m": 0.0}]


@pytest.mark.parametrize("kind", ["astray", "robot"])
def test_the_costs_logged_for_the_viewer_are_those_inspect_reads_back(tmp_path, kind):
    """The logger writes each choice's cost at the choice's step when the episode ends (for
    the viewer's choices table); inspect recomputes it from the curves. The two agree, and a
    robot's recording, with no distance to the goal, gets its driven metres only."""
    recording = Recording(scripted_recording(tmp_path / f"{kind}.rrd",
                                             astray=kind == "astray", robot=kind == "robot"))
    fields = ["driven_m"] if kind == "robot" else ["driven_m", "progress_m", "excess_m"]
    logged = [{"step": row.step, **{f: row.first(f"ChoiceCost:{f}") for f in fields}}
              for row in recording.rows("agent/choice/cost")]
    expected = [{"step": c["step"], **{f: c[f] for f in fields}} for c in choices(recording)]
    assert logged == expected and len(logged) == 2
    if kind == "astray":
        assert logged[1]["excess_m"] == 0.5
    else:
        assert recording.rows("agent/choice/cost")[0].first("ChoiceCost:excess_m") is None
        assert [c["excess_m"] for c in choices(recording)] == [None, None]


def test_a_recording_cut_short_has_choices_but_no_logged_costs(tmp_path):
    """Costs are logged only when the episode ends: a run killed before then has none there,
    and inspect still counts them from the curves."""
    from app.logger import EpisodeLogger
    from app.sinks import SinkOptions, open_recording
    from tests.app_fixtures import trace_for

    path = tmp_path / "cut.rrd"
    logger = EpisodeLogger(open_recording("scripted/cut/0", SinkOptions(out=path)))
    for step in range(RETRY_STEP + 2):
        action, trace = trace_for(step, 1)
        logger.log_step(step, observation(step), action, trace,
                        metrics={"distance_to_goal": 3.0 - 0.25 * step})
    logger.close()
    recording = Recording(path)
    assert recording.rows("agent/choice/cost") == []
    assert [(c["step"], c["driven_m"]) for c in choices(recording)] == [
        (DECISION_STEP, 0.5), (RETRY_STEP, 0.25)]


def test_inspect_json(recorded, capsys):
    assert main(["inspect", str(recorded), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert {"exchanges", "anomalies", "not_offered", "choices", "outcome"} <= set(report)
    assert len(report["exchanges"]) == 3
    assert len(report["not_offered"]) == 3
    assert [c["step"] for c in report["choices"]] == [DECISION_STEP, RETRY_STEP]
    assert report["outcome"]["steps"] == STEPS


def test_inspect_lists_the_regions_never_offered_at_a_step(recorded, capsys):
    """Explored pruning makes no event: without this line only the viewer would say it."""
    assert main(["inspect", str(recorded), "--step", str(LEFT_OUT_STEP)]) == 0
    out = capsys.readouterr().out
    assert "regions not offered to the VLM: 1" in out
    assert f"step {LEFT_OUT_STEP:4d} region   1 unreachable (view ahead)" in out
    assert "explored" not in out  # region 2 was left out at another step
    assert "path 1.00 m, SPL 0.500" in out  # rounded for reading; --json keeps the value


def test_inspect_marks_the_costliest_choice(tmp_path, capsys):
    astray = scripted_recording(tmp_path / "astray.rrd", astray=True)
    assert main(["inspect", str(astray)]) == 0
    out = capsys.readouterr().out
    assert "exploration choices: 2 (1 of them fallbacks no VLM chose), 0.8 m driven" in out
    assert (f"step {DECISION_STEP:4d} fallback driven   0.50 m progress   0.50 m "
            "excess   0.00 m  scripted step 2\n") in out
    assert (f"step {RETRY_STEP:4d} chosen   driven   0.25 m progress  -0.25 m "
            "excess   0.50 m  scripted step 4  <- costliest") in out


def test_a_recording_from_before_choices_were_logged_says_so(recorded, capsys):
    from app.commands.inspect import SUMMARY_CONTENT, print_report, summarise

    older = Recording(recorded, content=[c for c in SUMMARY_CONTENT if c != "/agent/choice"])
    report = summarise(older)
    assert report["choices"] == [] and report["choices_logged"] is False
    print_report(report)
    assert "exploration choices: none logged" in capsys.readouterr().out
    assert summarise(Recording(recorded))["choices_logged"] is True


def test_inspect_costliest_keeps_those_choices_and_what_was_asked_at_them(tmp_path, capsys):
    astray = scripted_recording(tmp_path / "astray.rrd", astray=True)
    assert main(["inspect", str(astray), "--costliest", "1", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert [(c["step"], c["excess_m"]) for c in report["choices"]] == [(RETRY_STEP, 0.5)]
    assert {e["step"] for e in report["exchanges"]} == {RETRY_STEP}
    assert {a["step"] for a in report["anomalies"]} == {RETRY_STEP}
    assert main(["inspect", str(astray), "--costliest", "5"]) == 0
    out = capsys.readouterr().out
    assert "exploration choices, the 2 costliest (1 of them fallbacks no VLM chose)" in out
    first, second = f"step {RETRY_STEP:4d} chosen", f"step {DECISION_STEP:4d} fallback"
    assert out.index(first) < out.index(second)  # costliest first
    for flags, words in ((["--costliest", "0"], "--costliest must be at least 1, got 0"),
                         (["--costliest", "1", "--step", "2"], "give --step N or --costliest N")):
        assert main(["inspect", str(astray), *flags]) == 2
        assert words in capsys.readouterr().err
    from app.commands.inspect import SUMMARY_CONTENT, summarise

    robot = Recording(astray, [c for c in SUMMARY_CONTENT if c != "/metrics/distance_to_goal"])
    with pytest.raises(ValueError, match="holds no distance to it"):
        summarise(robot, costliest=1)


def test_inspect_dump_writes_png(recorded, tmp_path, capsys):
    assert main(["inspect", str(recorded), "--step", str(DECISION_STEP), "--dump",
                 str(tmp_path)]) == 0
    written = sorted(p.name for p in tmp_path.iterdir())
    assert written == ["step0002_camera_rgb.png", "step0002_exchanges.json",
                       "step0002_vlm_check_1.png", "step0002_vlm_ego_1.png"]
    ego = cv2.imread(str(tmp_path / "step0002_vlm_ego_1.png"))[:, :, ::-1]
    assert np.abs(ego.astype(int) - numbered_image(DECISION_STEP)).mean() < 4
    assert "wrote" in capsys.readouterr().out


def test_inspect_dump_onto_a_file_is_one_line(recorded, tmp_path, capsys):
    blocker = tmp_path / "taken"
    blocker.write_text("")
    assert main(["inspect", str(recorded), "--step", str(DECISION_STEP), "--dump",
                 str(blocker)]) == 2
    err = capsys.readouterr().err
    assert f"--dump {blocker}: cannot make that folder" in err and "Traceback" not in err


def test_inspect_rejects_unknown_step_and_missing_file(recorded, tmp_path, capsys):
    assert main(["inspect", str(recorded), "--step", "99", "--dump", str(tmp_path)]) == 2
    assert main(["inspect", str(tmp_path / "none.rrd")]) == 2
    assert "error" in capsys.readouterr().err
    assert main(["inspect", str(recorded), "--step", "99"]) == 2  # not an empty report
    assert "step 99 is not in" in capsys.readouterr().err
    text = tmp_path / "notes.rrd"
    text.write_text("not a recording\n")
    assert main(["inspect", str(text)]) == 2
    assert "notes.rrd is not a readable Rerun recording" in capsys.readouterr().err


def test_torn_tail_reads_up_to_the_last_whole_message(recorded, tmp_path):
    """A killed writer leaves no footer and may leave its last message half written."""
    data = recorded.read_bytes()
    torn = tmp_path / "torn.rrd"
    torn.write_bytes(data[: whole_messages_end(data) - 50])
    recording = Recording(torn)
    assert recording.truncated is not None
    assert 0 < len(recording.steps()) <= STEPS


def _decode(blob: bytes) -> np.ndarray:
    return cv2.imdecode(np.frombuffer(blob, np.uint8), cv2.IMREAD_COLOR)[:, :, ::-1]
