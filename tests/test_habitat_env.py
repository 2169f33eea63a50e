"""The Habitat backend without habitat-sim: its conversions on the real HM3D v2 val_mini
episodes, its error paths, and the Env's bookkeeping against a stand-in ``habitat_sim`` module
(habitat-sim cannot be installed here, so nothing of the real simulator runs in these tests)."""

from __future__ import annotations

import gzip
import json
import math
import subprocess
import sys
import types

import numpy as np
import pytest

from effinav.envs.habitat_env import (
    HABITAT_SIM_MISSING,
    HabitatConfig,
    HabitatEnv,
    HabitatUnavailableError,
    goal_view_points,
    habitat_action,
    observation_from_habitat,
    pose_from_habitat,
    pose_to_habitat,
    scene_paths,
    start_state,
)
from effinav.episodes import read_episodes
from effinav.episodes.habitat_files import goals_key
from effinav.episodes.habitat_frame import position_from_habitat
from effinav.episodes.scenes import SceneUnavailableError
from effinav.types import Action, Pose
from tests.conftest import PROJECT_ROOT, shared_path

VAL_MINI = ("habitat", "objectnav_hm3d_v2_val_mini")


@pytest.fixture(scope="module")
def val_mini():
    """(episodes as effinav reads them, the raw content documents by scene basename)."""
    root = shared_path(*VAL_MINI)
    raw = {}
    for path in sorted((root / "content").glob("*.json.gz")):
        with gzip.open(path, "rt", encoding="utf-8") as f:
            raw[path.name.removesuffix(".json.gz")] = json.load(f)
    return read_episodes(root / "val_mini.json.gz"), raw


def _raw_episode(raw, episode):
    scene = episode.scene_id.rsplit("/", 1)[-1].split(".")[0]
    doc = raw[scene]
    match = [e for e in doc["episodes"] if str(e["episode_id"]) == episode.episode_id
             and e["scene_id"] == episode.scene_id]
    assert len(match) == 1
    return doc, match[0]


def test_goal_view_points_are_the_files_habitat_positions(val_mini):
    episodes, raw = val_mini
    assert len(episodes) == 30
    for episode in episodes:
        doc, _ = _raw_episode(raw, episode)
        expected = [vp["agent_state"]["position"]
                    for goal in doc["goals_by_category"][goals_key(episode.scene_id,
                                                                   episode.object_category)]
                    for vp in goal["view_points"]]
        points = goal_view_points(episode)
        assert points.dtype == np.float32 and points.shape == (len(expected), 3)
        assert len(expected) > 0
        np.testing.assert_allclose(points, np.asarray(expected), atol=1e-4)


def test_start_state_gives_back_the_files_start(val_mini):
    episodes, raw = val_mini
    for episode in episodes:
        _, entry = _raw_episode(raw, episode)
        position, rotation = start_state(episode)
        np.testing.assert_allclose(position, entry["start_position"], atol=1e-5)
        q = np.asarray(entry["start_rotation"], dtype=float)
        q /= np.linalg.norm(q)
        # q and -q are the same rotation.
        assert abs(float(np.dot(q, rotation))) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("yaw", [0.0, 0.7, math.pi / 2, -2.5, math.pi])
def test_pose_round_trip_through_habitat(yaw):
    pose = Pose(1.5, -2.25, yaw)
    position, rotation = pose_to_habitat(pose, floor_height=3.14)
    assert position == pytest.approx([1.5, 3.14, 2.25])
    back, floor = pose_from_habitat(position, rotation)
    assert floor == pytest.approx(3.14)
    assert (back.x, back.y) == pytest.approx((1.5, -2.25))
    assert math.cos(back.yaw - yaw) == pytest.approx(1.0)
    # AgentState.rotation is an np.quaternion: read by attribute, not as [w, x, y, z].
    x, y, z, w = rotation
    quat = types.SimpleNamespace(x=x, y=y, z=z, w=w)
    assert math.cos(pose_from_habitat(position, quat)[0].yaw - yaw) == pytest.approx(1.0)


def test_identity_rotation_looks_along_habitat_minus_z():
    pose, _ = pose_from_habitat([0, 0, 0], [0, 0, 0, 1])
    assert pose.yaw == pytest.approx(math.pi / 2)  # Habitat -z is our +y


def test_action_mapping():
    assert habitat_action(Action.MOVE_FORWARD) == "move_forward"
    assert habitat_action(Action.TURN_LEFT) == "turn_left"
    assert habitat_action("turn_right") == "turn_right"
    assert habitat_action(Action.STOP) is None
    assert habitat_action(1) == "move_forward"


def test_habitat_obs_dict_to_observation():
    config = HabitatConfig()
    h, w = config.height, config.width
    rgba = np.zeros((h, w, 4), dtype=np.uint8)
    rgba[..., 0], rgba[..., 1], rgba[..., 2], rgba[..., 3] = 10, 20, 30, 255
    depth = np.full((h, w, 1), 2.5, dtype=np.float32)
    depth[0, 0, 0], depth[0, 1, 0], depth[0, 2, 0] = np.nan, np.inf, -1.0
    depth[0, 3, 0], depth[0, 4, 0] = 10.5, 10.0
    pose = Pose(1.0, 2.0, 0.3)
    obs = observation_from_habitat({"rgb": rgba, "depth": depth}, pose, config, timestamp=4.0,
                                   collided=True, floor_height=3.1)
    assert obs.rgb.shape == (h, w, 3) and obs.rgb.dtype == np.uint8
    assert tuple(obs.rgb[5, 5]) == (10, 20, 30)
    assert obs.depth.shape == (h, w) and obs.depth.dtype == np.float32
    assert list(obs.depth[0, :5]) == [0.0, 0.0, 0.0, 0.0, 10.0]
    assert obs.depth[10, 10] == pytest.approx(2.5)
    assert obs.pose == pose and obs.timestamp == 4.0 and obs.collided
    assert obs.camera_height == pytest.approx(0.88)
    assert obs.intrinsics.fx == pytest.approx(320.0) and obs.intrinsics.hfov_deg == \
        pytest.approx(90.0)
    assert obs.extras["floor_height"] == pytest.approx(3.1)


def test_scene_paths_resolve_under_the_dataset_root(val_mini, tmp_path):
    episode = val_mini[0][0]
    with pytest.raises(FileNotFoundError, match="not a folder"):
        scene_paths(episode, tmp_path / "missing")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        scene_paths(episode, tmp_path)
    scene = tmp_path / episode.scene_id
    scene.parent.mkdir(parents=True)
    scene.write_bytes(b"")
    assert scene_paths(episode, tmp_path) == (scene, None)
    # The file names the config as ./data/scene_datasets/hm3d_v0.2/...json.
    config = tmp_path / episode.scene_dataset_config.split("data/scene_datasets/", 1)[1]
    config.write_text("{}")
    assert scene_paths(episode, tmp_path) == (scene, config)


def test_missing_habitat_sim_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "habitat_sim", None)
    with pytest.raises(HabitatUnavailableError) as info:
        HabitatEnv(tmp_path)
    message = str(info.value)
    assert message.startswith(HABITAT_SIM_MISSING)
    assert "conda install habitat-sim -c aihabitat" in message
    assert "not installable with pip" in message
    assert isinstance(info.value, SceneUnavailableError)  # the CLI prints it as one line


def _effinav(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "app.cli", *args], cwd=PROJECT_ROOT,
                          capture_output=True, text=True, timeout=120)


def test_cli_habitat_with_missing_scenes_dir_is_one_line():
    split = shared_path(*VAL_MINI, "val_mini.json.gz")
    result = _effinav("run", "--env", "habitat", "--episodes", str(split),
                      "--scenes-dir", "/nonexistent")
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "/nonexistent" in lines[0]


def test_cli_habitat_needs_scenes_dir():
    split = shared_path(*VAL_MINI, "val_mini.json.gz")
    result = _effinav("run", "--env", "habitat", "--episodes", str(split))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "--scenes-dir" in result.stderr


# ---- the Env's bookkeeping against a stand-in habitat_sim ------------------------------------


class _FakeSim:
    """Moves on an empty floor (no walls, Euclidean "geodesics"): enough to check that the env
    converts states, names actions and measures distances the way it should."""

    def __init__(self, configuration):
        self.configuration = configuration
        self.previous_step_collided = False
        self.pathfinder = types.SimpleNamespace(find_path=self._find_path)
        self.closed = False
        self._state = None

    def initialize_agent(self, agent_id, state):
        self._state = state

    def get_agent(self, agent_id):
        return types.SimpleNamespace(get_state=lambda: self._state)

    def get_sensor_observations(self):
        backend, agents = self.configuration
        spec = agents.sensor_specifications[0]
        h, w = spec.resolution
        return {"rgb": np.zeros((h, w, 4), np.uint8), "depth": np.ones((h, w, 1), np.float32)}

    def step(self, name):
        actions = self.configuration[1].action_space
        amount = actions[name].actuation.amount
        pose, floor = pose_from_habitat(self._state.position, self._state.rotation)
        if name == "move_forward":
            pose = pose.moved(amount)
        else:
            pose = pose.turned(math.radians(amount) * (1 if name == "turn_left" else -1))
        position, rotation = pose_to_habitat(pose, floor)
        self._state.position = np.asarray(position, np.float32)
        self._state.rotation = _quat(rotation)
        return self.get_sensor_observations()

    def _find_path(self, path):
        ends = np.asarray(path.requested_ends, float)
        path.geodesic_distance = float(np.min(np.linalg.norm(
            ends - np.asarray(path.requested_start, float), axis=1)))
        return True

    def close(self):
        self.closed = True


def _quat(coeffs):
    x, y, z, w = coeffs
    return types.SimpleNamespace(x=x, y=y, z=z, w=w)


def _fake_habitat_sim():
    ns = types.SimpleNamespace
    agent = ns(AgentConfiguration=ns, ActuationSpec=lambda amount: ns(amount=amount),
               ActionSpec=lambda name, actuation: ns(name=name, actuation=actuation))
    common = types.ModuleType("habitat_sim.utils.common")
    common.quat_from_coeffs = _quat
    utils = types.ModuleType("habitat_sim.utils")
    utils.common = common
    module = types.ModuleType("habitat_sim")
    module.__dict__.update(
        SimulatorConfiguration=ns, CameraSensorSpec=ns, AgentState=ns, MultiGoalShortestPath=ns,
        SensorType=ns(COLOR="color", DEPTH="depth"), SensorSubType=ns(PINHOLE="pinhole"),
        Configuration=lambda backend, agents: (backend, agents[0]), Simulator=_FakeSim,
        agent=agent, utils=utils,
    )
    return {"habitat_sim": module, "habitat_sim.utils": utils, "habitat_sim.utils.common": common}


def _stand_in_scene(monkeypatch, val_mini, tmp_path):
    """The stand-in habitat_sim installed, and an empty scene file for the first val_mini
    episode under ``tmp_path``: (episode, scene path)."""
    for name, module in _fake_habitat_sim().items():
        monkeypatch.setitem(sys.modules, name, module)
    episode = val_mini[0][0]
    scene = tmp_path / episode.scene_id
    scene.parent.mkdir(parents=True)
    scene.write_bytes(b"")
    return episode, scene


def test_env_bookkeeping_with_a_stand_in_simulator(monkeypatch, val_mini, tmp_path):
    episode, scene = _stand_in_scene(monkeypatch, val_mini, tmp_path)
    env = HabitatEnv(tmp_path)
    first = env.reset(episode)
    backend, agent = env._sim.configuration
    assert backend.scene_id == str(scene) and not backend.enable_physics
    assert [s.uuid for s in agent.sensor_specifications] == ["rgb", "depth"]
    assert all(s.hfov == 90.0 and s.resolution == [480, 640] and s.position == [0, 0.88, 0]
               for s in agent.sensor_specifications)
    assert agent.action_space["turn_left"].actuation.amount == 30.0
    assert agent.action_space["move_forward"].actuation.amount == 0.25
    start = episode.start_pose
    assert (first.pose.x, first.pose.y) == pytest.approx((start.x, start.y), abs=1e-5)
    assert math.cos(first.pose.yaw - start.yaw) == pytest.approx(1.0)
    ends = goal_view_points(episode)
    here = np.asarray(start_state(episode)[0])
    nearest = float(np.min(np.linalg.norm(ends - here, axis=1)))
    assert env.geodesic_distance() == pytest.approx(nearest, rel=1e-5)
    assert env.is_success() is False and env.spl() == 0.0

    turned = env.step(Action.TURN_LEFT)
    assert math.cos(turned.pose.yaw - start.yaw - math.radians(30)) == pytest.approx(1.0)
    moved = env.step(Action.MOVE_FORWARD)
    assert moved.pose.distance_to(turned.pose) == pytest.approx(0.25, abs=1e-5)
    assert env.path_length == pytest.approx(0.25, abs=1e-5) and moved.timestamp == 2.0
    assert env.step(Action.STOP) is moved and env.stop_called

    # Teleport onto a view point: within Habitat's 0.1 m, success; SPL per habitat-lab.
    env._sim._state.position = ends[0].copy()
    assert env.distance_to_goal() == pytest.approx(0.0, abs=1e-6) and env.is_success()
    assert env.spl() == pytest.approx(nearest / max(nearest, 0.25), rel=1e-5)
    assert env.true_pose().xy == pytest.approx(position_from_habitat(ends[0])[:2], abs=1e-5)
    sim = env._sim
    env.close()
    assert sim.closed and env.true_pose() is None


def test_goat_subtasks_have_view_points_for_every_goal():
    """GOAT-Bench episodes measure each subtask to its own category's view points."""
    episodes = read_episodes(shared_path("habitat", "goat_bench_val_unseen", "DYehNKdT76V.json.gz"))
    assert episodes
    for episode in episodes[:20]:
        assert not math.isfinite(episode.geodesic_distance)  # measured at reset instead
        for category in episode.goal_categories:
            points = goal_view_points(episode, category)
            assert points.shape[1] == 3
            assert len(points) == sum(len(g.view_points) for g in episode.goals_of(category))


def test_the_habitat_agent_turns_and_steps_as_the_agent_plans(monkeypatch, val_mini, tmp_path):
    """HabitatConfig is not in the run config: `effinav run --env habitat` gives habitat-sim
    the agent's turn and step, so `--set agent.turn_deg=15` changes both sides at once."""
    import argparse

    from app.episode_setup import habitat_episode_setup
    from effinav.config import resolve
    from effinav.settings import RunConfig

    episode, _ = _stand_in_scene(monkeypatch, val_mini, tmp_path)
    config = resolve(RunConfig(), None, ["agent.turn_deg=15", "agent.spin_turns=24",
                                         "agent.max_idle_decisions=24",
                                         "agent.forward_step=0.2"])
    args = argparse.Namespace(episodes=str(shared_path(*VAL_MINI, "val_mini.json.gz")),
                              scenes_dir=str(tmp_path), episode_id=episode.episode_id)
    setup = habitat_episode_setup(args, config)
    setup.env.reset(setup.episode)
    _, agent = setup.env._sim.configuration
    assert agent.action_space["turn_left"].actuation.amount == 15.0
    assert agent.action_space["move_forward"].actuation.amount == 0.2


class _OntoTheGoal:
    """Puts the stand-in simulator's agent on a goal view point, then turns until the step
    limit or, with ``stop``, calls STOP there."""

    def __init__(self, env, point, stop: bool):
        self.env, self.point, self.stop = env, point, stop

    def start_episode(self, goals):
        pass

    def reset(self, goal):
        pass

    def act(self, observation):
        self.env._sim._state.position = self.point.copy()
        return (Action.STOP if self.stop else Action.TURN_LEFT), None


def test_habitat_success_needs_stop_as_in_habitat_lab(monkeypatch, val_mini, tmp_path):
    from app.runner import run_episode

    episode, _ = _stand_in_scene(monkeypatch, val_mini, tmp_path)
    point = goal_view_points(episode)[0]
    outcomes = {}
    for stop in (False, True):
        env = HabitatEnv(tmp_path)
        outcomes[stop] = run_episode(env, _OntoTheGoal(env, point, stop), episode,
                                     goal=episode.object_category, episode_id="e",
                                     scene_id="s", max_steps=3)
        assert env.is_success()  # standing on a view point either way
        env.close()
    assert outcomes[False].stop_reason == "max_steps" and outcomes[False].success is False
    assert outcomes[True].stop_reason == "agent_stop" and outcomes[True].success is True
