"""The Go2 driver: the pure controller against a simulated base, the safety paths of Go2Robot
with a fake transport, and the real DDS stack against a fake Go2 process on the loopback
interface (skipped, saying why, where unitree_sdk2py is not installed: the 'go2' extra)."""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time

import pytest

from effinav.robots.go2 import Go2Robot, Go2Transport
from effinav.robots.go2_control import (
    ActionController,
    Go2ControlConfig,
    Odometry,
    Velocity,
    map_pose,
)
from effinav.types import Action, Pose
from tests.conftest import PROJECT_ROOT
from tests.signals import default_sigint


class SimClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class SimBase(Go2Transport):
    """A point-mass Go2 in simulated time: integrates each Move for one control period."""

    def __init__(self, clock: SimClock, start=(1.0, 2.0, 0.5), stale_after: float | None = None):
        self.clock, (self.x, self.y, self.yaw) = clock, start
        self.velocity = Velocity()
        self.commands: list[Velocity] = []
        self.stops = 0
        self.stale_after = stale_after
        self._stamp = 0.0

    def connect(self) -> None:
        pass

    def odometry(self) -> Odometry:
        if self.stale_after is None or self.clock.now < self.stale_after:
            self._stamp = self.clock.now
        return Odometry(self.x, self.y, self.yaw, self._stamp)

    def move(self, velocity: Velocity) -> None:
        self.commands.append(velocity)
        self.velocity = velocity

    def stop(self) -> None:
        self.stops += 1
        self.velocity = Velocity()

    def disconnect(self) -> None:
        pass

    def advance(self, dt: float) -> None:
        v = self.velocity
        self.x += v.vx * math.cos(self.yaw) * dt
        self.y += v.vx * math.sin(self.yaw) * dt
        self.yaw += v.vyaw * dt
        self.clock.now += dt


def sim_robot(**kwargs) -> tuple[Go2Robot, SimBase]:
    clock = SimClock()
    base = SimBase(clock, **kwargs)
    robot = Go2Robot(base, Go2ControlConfig(), clock=clock, sleep=base.advance)
    robot.connect()
    return robot, base


def test_map_frame_starts_at_the_connect_pose():
    origin = Odometry(1.0, 2.0, math.pi / 2, 0.0)
    pose = map_pose(Odometry(1.0, 3.0, math.pi / 2, 0.0), origin)  # 1 m ahead of the origin
    assert pose.x == pytest.approx(1.0) and pose.y == pytest.approx(0.0, abs=1e-9)
    assert pose.yaw == pytest.approx(0.0)


def test_turn_and_step_reach_their_targets_within_the_speed_limits():
    robot, base = sim_robot()
    assert robot.execute(Action.TURN_LEFT) == "reached"
    assert robot.pose().yaw == pytest.approx(math.radians(30), abs=math.radians(3))
    assert robot.execute(Action.MOVE_FORWARD) == "reached"
    pose = robot.pose()
    assert math.hypot(pose.x, pose.y) == pytest.approx(0.25, abs=0.03)
    assert math.atan2(pose.y, pose.x) == pytest.approx(math.radians(30), abs=math.radians(4))
    assert robot.execute(Action.TURN_RIGHT) == "reached"
    assert robot.pose().yaw == pytest.approx(0.0, abs=math.radians(3))
    cfg = robot.config
    assert all(abs(c.vx) <= cfg.max_linear_speed and abs(c.vyaw) <= cfg.max_angular_speed
               for c in base.commands)
    assert base.stops == 3 and base.velocity == Velocity()  # each action ends in a stop


def test_stale_odometry_stops_the_robot():
    robot, base = sim_robot(stale_after=0.3)
    assert robot.execute(Action.MOVE_FORWARD) == "stale_odometry"
    assert base.stops == 1 and base.velocity == Velocity()
    assert base.clock.now < 0.3 + 2 * robot.config.watchdog_s


def test_blocked_robot_times_out_and_stops():
    robot, base = sim_robot()
    base.advance = lambda dt: setattr(base.clock, "now", base.clock.now + dt)  # never moves
    robot._sleep = base.advance
    assert robot.execute(Action.TURN_LEFT) == "timeout"
    assert base.stops == 1


def test_ctrl_c_and_errors_mid_action_stop_the_robot():
    robot, base = sim_robot()

    def interrupted(dt):
        raise KeyboardInterrupt

    robot._sleep = interrupted
    with pytest.raises(KeyboardInterrupt):
        robot.execute(Action.MOVE_FORWARD)
    assert base.stops == 1 and base.commands  # it had started moving, then stopped
    base.move = lambda velocity: (_ for _ in ()).throw(OSError("link down"))
    with pytest.raises(OSError):
        robot.execute(Action.TURN_LEFT)
    assert base.stops == 2
    robot.disconnect()
    assert base.stops == 3 and not robot.connected


def test_controller_refuses_to_update_before_start():
    with pytest.raises(RuntimeError):
        ActionController().update(Pose(0, 0, 0), 0.0, 0.0)


@pytest.mark.parametrize("setting, message", [
    ({"max_linear_speed": 0.0}, "'go2.max_linear_speed' must be > 0, got 0.0"),
    ({"watchdog_s": -1.0}, "'go2.watchdog_s' must be > 0, got -1.0"),
    ({"rate_hz": float("nan")}, "'go2.rate_hz' must be > 0, got nan"),
    ({"min_angular_speed": 0.8},
     "'go2.min_angular_speed' must be at most max_angular_speed = 0.6, got 0.8"),
    ({"min_linear_speed": -0.1}, "'go2.min_linear_speed' must be >= 0, got -0.1"),
])
def test_a_controller_setting_that_would_misdrive_the_robot_is_refused(setting, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        ActionController(Go2ControlConfig(**setting))
    ActionController(Go2ControlConfig())  # the defaults are sound


def test_live_refuses_a_bad_go2_setting_before_opening_the_camera(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "app.cli", "live", "--robot", "none",
         "--recording", str(tmp_path / "absent.mkv"), "--set", "go2.max_angular_speed=0"],
        cwd=PROJECT_ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    # the setting is named; the missing recording (opened next) is not reached
    assert result.stderr.strip().splitlines() == [
        "effinav live: error: config key 'go2.max_angular_speed' must be > 0, got 0.0"]


# --- the DDS stack, against a fake Go2 process on the loopback interface -----------------

def _dds_domain() -> int:
    """A DDS domain of its own per test run (0 is the robot's; ids go up to 232)."""
    return 100 + os.getpid() % 100


@pytest.fixture
def fake_go2(tmp_path):
    pytest.importorskip("unitree_sdk2py", reason="the 'go2' extra (unitree_sdk2py) is absent")
    domain, log = _dds_domain(), tmp_path / "requests.jsonl"
    process = subprocess.Popen(
        [sys.executable, str(PROJECT_ROOT / "tests" / "fake_go2.py"), "--domain", str(domain),
         "--log", str(log), "--duration", "90"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=PROJECT_ROOT)
    assert process.stdout.readline().strip() == "ready", process.stderr.read()
    yield domain, log
    process.terminate()
    process.wait(timeout=10)


def _requests(log) -> list[dict]:
    return [json.loads(line) for line in log.read_text().splitlines()] if log.exists() else []


def _driver_line(driver: subprocess.Popen) -> str:
    """The driver script's next own line ("pose ..." or "driving"), passing over what the
    SDK prints on the same stdout (its "[Reader]" and RPC complaints when the machine is
    loaded); empty at end of output."""
    for line in driver.stdout:
        if line.startswith(("pose", "driving")):
            return line.strip()
    return ""


def test_dds_driver_turns_on_odometry_and_stops_when_interrupted(fake_go2):
    domain, log = fake_go2
    env = dict(os.environ, PYTHONPATH=str(PROJECT_ROOT))
    driver = subprocess.Popen([sys.executable, str(PROJECT_ROOT / "tests" / "go2_drive.py"),
                               str(domain)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, cwd=PROJECT_ROOT, env=env,
                              preexec_fn=default_sigint)
    pose_line = _driver_line(driver).split()
    assert pose_line[:1] == ["pose"], driver.stderr.read()
    assert float(pose_line[3]) == pytest.approx(math.radians(30), abs=math.radians(5))
    assert abs(float(pose_line[1])) < 0.05 and pose_line[4] == "reached"
    assert _driver_line(driver) == "driving"
    time.sleep(1.0)  # walking now
    interrupted_at = time.time()
    driver.send_signal(signal.SIGINT)
    driver.wait(timeout=20)
    assert driver.returncode != 0  # the KeyboardInterrupt went on after the stop
    time.sleep(0.5)
    requests = _requests(log)
    moves = [json.loads(r["parameter"]) for r in requests if r["api_id"] == 1008]
    assert any(m["x"] > 0 for m in moves), "no forward Move arrived before the interrupt"
    assert all(abs(m["x"]) <= 0.3 and abs(m["z"]) <= 0.6 for m in moves)
    stops_after = [r for r in requests if r["api_id"] == 1003 and r["t"] >= interrupted_at]
    assert stops_after, "no StopMove arrived after Ctrl-C"
    last_move = [r for r in requests if r["api_id"] == 1008][-1]
    assert json.loads(last_move["parameter"]) == {"x": 0.0, "y": 0.0, "z": 0.0}


def _live(domain: int, *extra: str) -> subprocess.CompletedProcess:
    from tests.conftest import shared_path

    recording = shared_path("kinect", "recording.mkv")
    from effinav.robots import kinect_bridge

    if not kinect_bridge.pyk4a_in_process() and kinect_bridge.kinect_python() is None:
        pytest.skip("no Kinect venv (.venv-kinect): run scripts/setup-kinect-venv.sh")
    return subprocess.run(
        [sys.executable, "-m", "app.cli", "live", "--robot", "go2", "--network-interface", "lo",
         "--dds-domain", str(domain), "--recording", str(recording), "--agent", "frontier",
         "--goal", "teddy bear", "--no-save", "--json", *extra],
        cwd=PROJECT_ROOT, capture_output=True, text=True, timeout=120)


def test_live_dry_run_sends_no_motion(fake_go2):
    domain, log = fake_go2
    result = _live(domain)
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["motion"] is False and summary["actions"] == ["turn_left"]
    assert summary["stop_reason"] == "env_end"
    moves = [json.loads(r["parameter"]) for r in _requests(log) if r["api_id"] == 1008]
    assert all(m == {"x": 0.0, "y": 0.0, "z": 0.0} for m in moves)  # only the final stop


def test_live_with_motion_turns_the_fake_robot_and_stops_at_the_end(fake_go2):
    domain, log = fake_go2
    # The run config's go2 section drives the controller: a lower turn-rate cap than the
    # default 0.6 rad/s, and a watchdog that a loaded test machine's DDS delivery never trips
    # (the fake publishes at 50 Hz; 0.25 s was once exceeded with two suites on two cores).
    result = _live(domain, "--allow-motion", "--set", "go2.max_angular_speed=0.4",
                   "--set", "go2.watchdog_s=1.0")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["motion"] is True and summary["action_outcomes"] == ["reached"]
    requests = _requests(log)
    turn_rates = [json.loads(r["parameter"])["z"] for r in requests if r["api_id"] == 1008]
    assert max(turn_rates) == pytest.approx(0.4)  # capped by the setting, not the default
    assert requests[-1]["api_id"] == 1003  # the run ended with a StopMove


class _SilentBase(SimBase):
    """A Go2 that never publishes odometry (wrong interface or DDS domain)."""

    def odometry(self):
        return None


def test_no_odometry_at_connect_is_a_device_error_the_cli_prints_as_one_line():
    from app.cli import USER_ERRORS
    from effinav.optional import DeviceUnavailableError

    clock = SimClock()
    base = _SilentBase(clock)
    robot = Go2Robot(base, Go2ControlConfig(), clock=clock, sleep=base.advance)
    with pytest.raises(DeviceUnavailableError, match="no Go2 odometry .* within 5 s"):
        robot.connect()
    assert not robot.connected and issubclass(DeviceUnavailableError, USER_ERRORS)
