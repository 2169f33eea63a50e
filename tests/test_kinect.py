"""The Azure Kinect path: software depth registration, and the real recording end to end.

The registration tests build a calibration by hand and need no SDK. The recording tests play
../shared/data/kinect/recording.mkv through the Kinect worker in .venv-kinect (pyk4a needs
numpy < 2, this venv has numpy 2), so they skip, saying why, where that venv or the data is
absent; ``./quickstart.sh test`` makes the venv.
"""

from __future__ import annotations

import json
import shlex

import cv2
import numpy as np
import pytest

from effinav.robots import kinect_bridge
from effinav.robots.kinect import (
    DepthRegistration,
    KinectCalibration,
    KinectConfig,
    decode_colour,
    zbuffer,
)
from tests.conftest import shared_path
from tests.test_cli import effinav


def flat_calibration(translation=(0.0, 0.0, 0.0)) -> KinectCalibration:
    """Two distortion-free cameras: depth 64 x 48 (f 50), colour 128 x 72 (f 80)."""
    return KinectCalibration(
        depth_matrix=np.array([[50.0, 0, 31.5], [0, 50.0, 23.5], [0, 0, 1]]),
        depth_distortion=np.zeros(8), depth_size=(64, 48),
        colour_matrix=np.array([[80.0, 0, 63.5], [0, 80.0, 35.5], [0, 0, 1]]),
        colour_distortion=np.zeros(8), colour_size=(128, 72),
        rotation=np.eye(3), translation=np.array(translation, float),
    )


def test_registered_wall_keeps_its_depth_and_intrinsics_scale():
    registration = DepthRegistration(flat_calibration(), KinectConfig(width=64, height=36))
    k = registration.intrinsics
    assert (k.width, k.height) == (64, 36) and k.fx == pytest.approx(40.0)
    depth = registration.depth(np.full((48, 64), 2000, np.uint16))
    assert depth.shape == (36, 64) and depth.dtype == np.float32
    valid = depth[depth > 0]
    assert valid.size > 0.5 * depth.size
    np.testing.assert_allclose(valid, 2.0, atol=1e-5)


def test_baseline_shifts_the_registered_image():
    """A colour camera 0.1 m to the depth camera's left sees the wall 2 px further right at
    2 m (f 40 at the output size): the extrinsics are applied, not ignored."""
    config = KinectConfig(width=64, height=36)
    centred = DepthRegistration(flat_calibration(), config).depth(np.full((48, 64), 2000,
                                                                          np.uint16))
    shifted = DepthRegistration(flat_calibration((0.1, 0.0, 0.0)), config).depth(
        np.full((48, 64), 2000, np.uint16))
    first = [np.flatnonzero(img[18] > 0)[0] for img in (centred, shifted)]
    assert first[1] - first[0] == 2


def test_out_of_range_depth_is_no_return():
    registration = DepthRegistration(flat_calibration(), KinectConfig(width=64, height=36))
    raw = np.full((48, 64), 100, np.uint16)  # 0.1 m: nearer than the sensor's range
    assert not registration.depth(raw).any()
    with pytest.raises(ValueError, match="does not match"):
        registration.depth(np.zeros((10, 10), np.uint16))


def test_zbuffer_keeps_the_nearest_point():
    out = zbuffer(np.array([0, 0, 3]), np.array([2.0, 1.0, 4.0]), 2, 2)
    np.testing.assert_allclose(out, [[1.0, 0.0], [0.0, 4.0]])


def test_decode_colour_mjpg_and_bgra():
    class Fmt:
        def __init__(self, name):
            self.name = name

    rgb = np.zeros((8, 8, 3), np.uint8)
    rgb[..., 0] = 200  # red
    ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert ok
    decoded = decode_colour(jpeg.ravel(), Fmt("COLOR_MJPG"))
    assert decoded.shape == (8, 8, 3) and decoded[..., 0].mean() > 150
    bgra = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGRA)
    np.testing.assert_array_equal(decode_colour(bgra, Fmt("COLOR_BGRA32")), rgb)
    with pytest.raises(ValueError, match="MJPG or BGRA32"):
        decode_colour(rgb, Fmt("COLOR_NV12"))


def test_missing_kinect_venv_names_the_setup_script(monkeypatch, tmp_path):
    monkeypatch.setenv(kinect_bridge.KINECT_PYTHON_ENV, str(tmp_path / "no-python"))
    bridge = kinect_bridge.KinectBridge(tmp_path / "clip.mkv")
    with pytest.raises(ImportError, match="setup-kinect-venv.sh"):
        bridge.open()


@pytest.fixture
def recording():
    path = shared_path("kinect", "recording.mkv")
    if not kinect_bridge.pyk4a_in_process() and kinect_bridge.kinect_python() is None:
        pytest.skip("no Kinect venv (.venv-kinect): run scripts/setup-kinect-venv.sh "
                    "(./quickstart.sh test does)")
    return path


def test_recording_frames_decode_and_depth_is_registered(recording):
    with kinect_bridge.open_kinect(recording) as source:
        frame = source.read()
        assert source.read() is None  # the clip holds one colour + depth capture
        info = getattr(source, "info", None)
    assert frame.rgb.shape == (360, 640, 3) and frame.rgb.dtype == np.uint8
    assert frame.rgb.std() > 10  # a real image, not a blank decode
    assert frame.depth.shape == (360, 640) and frame.depth.dtype == np.float32
    valid = frame.depth[frame.depth > 0]
    assert valid.size > 0.3 * frame.depth.size
    assert valid.min() > 0.2 and valid.max() < 6.0  # NFOV starts at 0.25 m (depth frame)
    in_range = (valid > 0.3) & (valid < 6.0)  # a mug on a desk sits a little nearer
    assert in_range.mean() > 0.8 and 0.3 < np.median(valid) < 6.0
    k = frame.intrinsics
    assert (k.width, k.height) == (640, 360)
    assert k.fx == pytest.approx(611.8 / 2, abs=0.5) and k.cx == pytest.approx(319.4, abs=1)
    if info is not None:  # through the bridge: the worker reports the raw calibration
        assert info["depth_intrinsics"]["fx"] == pytest.approx(504.6, abs=0.1)
        assert info["depth_intrinsics"]["fy"] == pytest.approx(504.7, abs=0.1)
        assert (info["depth_intrinsics"]["width"], info["depth_intrinsics"]["height"]) == (
            640, 576)


def test_a_file_that_is_no_kinect_recording_is_named(recording, tmp_path):
    """The SDK's own error lines go to stdout, which is the bridge's channel: before they were
    silenced, the first of them was read as a header ("Expecting ',' delimiter")."""
    fake = tmp_path / "holiday.mkv"
    fake.write_text("not a matroska file\n")
    with pytest.raises(ValueError, match=r"holiday.mkv is not a readable Azure Kinect recording"):
        kinect_bridge.open_kinect(fake)


def test_playback_env_ends_the_clip_with_stop_iteration(recording):
    from effinav.envs.kinect_playback import KinectPlaybackEnv
    from effinav.types import Action, Pose

    with KinectPlaybackEnv(recording, camera_height=0.5) as env:
        first = env.reset(None)
        assert first.pose == Pose(0.0, 0.0, 0.0) and first.camera_height == 0.5
        with pytest.raises(StopIteration):
            env.step(Action.TURN_LEFT)
        assert env.actions == [Action.TURN_LEFT]
        again = env.reset(None)  # rewinds
        np.testing.assert_array_equal(again.depth, first.depth)


def test_run_kinect_playback_writes_recording_and_summary(recording, tmp_path):
    from app.recording_reader import Recording, outcome

    out = tmp_path / "kinect.rrd"
    result = effinav("run", "--env", "kinect-playback", "--recording", str(recording),
                     "--agent", "frontier", "--goal", "teddy bear", "--max-steps", "50",
                     "--out", str(out), "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["stop_reason"] == "env_end"
    assert summary["goal"] == "teddy bear" and summary["success"] is None
    assert summary["recording"] == str(out) and out.stat().st_size > 0
    rec = Recording(out)
    assert {"camera/rgb", "camera/depth", "map/occupancy"} <= set(rec.entities())
    assert outcome(rec)["stop_reason"] == "env_end"
    plain = effinav("run", "--env", "kinect-playback", "--recording", str(recording),
                    "--agent", "frontier", "--no-save")
    assert plain.returncode == 0, plain.stderr
    assert plain.stdout.strip().splitlines()[-1] == (  # not "failure": nothing is known
        "outcome unknown (no ground truth): 0 steps, SPL none, no recording file")


def test_run_kinect_playback_refuses_the_oracle_for_decisions(recording, tmp_path):
    result = effinav("run", "--env", "kinect-playback", "--recording", str(recording),
                     "--agent", "effinav", "--vlm", "oracle", "--no-save", "--json")
    assert result.returncode == 2
    assert "ground truth" in result.stderr and "--vlm openai" in result.stderr
    answers = tmp_path / "answers.jsonl"
    answers.write_text('{"answer": "[]"}\n')
    result = effinav("run", "--recording", str(recording), "--agent", "effinav", "--vlm",
                     f"replay:{answers}", "--vlm-then", "oracle", "--no-save")
    assert result.returncode == 2  # nor may it take over from a replay
    assert "--vlm-then oracle answers from simulator ground truth" in result.stderr


def test_a_segmenter_is_taken_where_the_vlm_detector_uses_it_and_refused_elsewhere(
        recording, tmp_path):
    """On real frames with a real VLM the detector is the VLM's, whose masks --segmenter
    cuts; with --detector none it is never used, and was dropped without a word."""
    answers = tmp_path / "answers.jsonl"
    answers.write_text('{"answer": "[]"}\n')
    args = ["run", "--recording", str(recording), "--agent", "frontier", "--vlm",
            f"replay:{answers}", "--segmenter", "depth", "--no-save", "--json"]
    result = effinav(*args)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout.strip().splitlines()[-1])["stop_reason"] == "env_end"
    result = effinav("run", "--recording", str(recording), "--agent", "frontier",
                     "--detector", "none", "--segmenter", "depth", "--no-save")
    assert result.returncode == 2
    assert ("--segmenter depth is never used: it cuts the masks of --detector vlm, and this "
            "run's detector is none") in result.stderr


def test_the_detectors_question_on_the_real_clip_is_recorded_and_replays_the_run(
        recording, tmp_path):
    """Real frames ground the goal through the VLM: the grounding question is in the
    recording (vlm/detect, the frame as sent), and the replies written by inspect --answers
    drive the same run over the clip (one capture) again."""
    from app.commands.compare import compare
    from app.recording_reader import Recording, exchanges, vlm_images

    box = json.dumps([{"bbox_2d": [200, 150, 420, 380], "label": "teddy bear"}])
    scripted = tmp_path / "scripted.jsonl"
    scripted.write_text(json.dumps({"answer": box}) + "\n")
    first = tmp_path / "first.rrd"
    base = ["run", "--recording", str(recording), "--agent", "frontier", "--goal",
            "teddy bear"]
    result = effinav(*base, "--vlm", f"replay:{scripted}", "--out", str(first))
    assert result.returncode == 0, result.stderr
    (asked,) = [x for x in exchanges(Recording(first)) if x["module"] == "detect"]
    assert asked["raw_answer"] == box and asked["reason"] == "1 box(es) read"
    assert "teddy bear" in asked["prompt"]
    assert [name for name, _ in vlm_images(Recording(first), asked["step"])] == ["detect_1"]
    answers = tmp_path / "answers.jsonl"
    assert effinav("inspect", str(first), "--answers", str(answers)).returncode == 0
    assert [json.loads(line)["answer"] for line in answers.read_text().splitlines()] == [box]
    again = tmp_path / "again.rrd"
    result = effinav(*base, "--vlm", f"replay:{answers}", "--out", str(again))
    assert result.returncode == 0, result.stderr
    assert compare(Recording(first), Recording(again))["first_divergence"] is None
    # The grounding answer changed to "nothing there": the detector is told so, and the run
    # parts at its step. A replay that handed over to nothing names no backend to hand to.
    nothing = tmp_path / "nothing.jsonl"
    result = effinav("inspect", str(first), "--answers", str(nothing), "--change", "1=[]")
    assert result.returncode == 0, result.stderr
    assert "exchange #1 (detect at step" in result.stdout
    assert "nothing takes over after the change: add --vlm-then SPEC" in result.stdout
    (run_it,) = [x for x in result.stdout.splitlines() if x.startswith("run it: effinav ")]
    command = shlex.split(run_it.removeprefix("run it: effinav "))
    assert command[command.index("--recording") + 1] == str(recording.resolve())
    result = effinav(*command)
    assert result.returncode == 0, result.stderr
    blind = tmp_path / "first-change1.rrd"
    divergence = compare(Recording(first), Recording(blind))["first_divergence"]
    assert divergence["step"] == asked["step"]
    assert {"module": "detect", "answer": "[]"} in divergence["b"]


def test_live_without_the_kinect_venv_is_one_line(monkeypatch, tmp_path):
    monkeypatch.setenv(kinect_bridge.KINECT_PYTHON_ENV, str(tmp_path / "no-python"))
    if kinect_bridge.pyk4a_in_process():
        pytest.skip("pyk4a imports here: the Kinect venv is not needed")
    result = effinav("live", "--robot", "none", "--agent", "frontier", "--no-save")
    assert result.returncode == 2, result.stderr
    assert "setup-kinect-venv.sh" in result.stderr and "Traceback" not in result.stderr


def test_live_with_no_kinect_plugged_in_is_one_line(recording):
    """The real SDK, asked for device 0 on a machine without one (the CI machine): pyk4a
    raised a K4AException with no message, which came out as a bare traceback."""
    result = effinav("live", "--robot", "none", "--agent", "frontier", "--max-steps", "1",
                     "--no-save")
    assert "Traceback" not in result.stderr
    if result.returncode != 0:  # 0 only where an Azure Kinect is plugged in
        assert result.returncode == 2, result.stderr
        assert "no Azure Kinect could be opened (device 0)" in result.stderr
