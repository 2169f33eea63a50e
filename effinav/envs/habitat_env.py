"""A thin Env over habitat-sim for HM3D ObjectNav v1/v2, HM3D-OVON and GOAT-Bench episodes.

Why thin: the agent, the runner and the metrics are effinav's; Habitat only has to render the
scene, move the agent on its navmesh and measure geodesic distances. So this module talks to
``habitat_sim`` directly (no habitat-lab task, config system or dataset registry) and keeps
every conversion that does not need the simulator in small plain functions, testable on a
machine without habitat-sim.

habitat-sim is imported inside :class:`HabitatEnv`'s constructor, never at import time: it is
a conda package (``conda install habitat-sim -c aihabitat``) with no pip wheel for most
Pythons, and the rest of effinav must install and run without it.

Settings default to the paper's (HabitatConfig): HFOV 90 deg, 640 x 480, camera 0.88 m above
the floor, turns of 30 deg, forward steps of 0.25 m. The 500-step limit is the runner's
(effinav.settings.EpisodeConfig.max_steps), not the env's.

Success and SPL follow habitat-lab's ObjectNav measures, not our built-in simulator's:

* **Success**: the geodesic distance from the agent to the *nearest view point* of any goal
  instance is below ``success_distance`` (0.1 m, habitat-lab's ObjectNav ``success_distance``;
  strictly below, as habitat-lab's ``Success`` measure writes it). View points are the
  annotated places the object can be seen from, so 0.1 m of them means "at a good viewing
  spot". Our SimEnv instead counts 1.0 m from the object's *footprint*
  (EpisodeConfig.success_distance); the two are not interchangeable and numbers from one must
  not be compared with the other. habitat-lab also requires that STOP was called, and so does
  this env (``success_needs_stop``): an episode the step limit ends is a failure wherever the
  agent stands.
* **SPL**: habitat-lab's ``SPL`` measure, ``success * L* / max(L*, L)`` where ``L*`` is the
  geodesic distance to the view points measured *in the simulator at reset* (not the
  ``info.geodesic_distance`` of the episode file; GOAT files have none) and ``L`` sums the
  3-D Euclidean distance between consecutive agent positions. :meth:`HabitatEnv.spl` gives it
  (with effinav.eval.metrics.spl_of, the one formula); the runner computes the same from
  ``geodesic_distance()`` and the true poses, whose planar length differs from Habitat's only
  on stairs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

import numpy as np

from effinav.envs.base import Env
from effinav.episodes.habitat_frame import (
    position_from_habitat,
    position_to_habitat,
    yaw_from_habitat,
    yaw_to_habitat,
)
from effinav.episodes.model import ObjectNavEpisode
from effinav.episodes.scenes import SceneUnavailableError
from effinav.eval.metrics import spl_of
from effinav.types import Action, CameraIntrinsics, Observation, Pose

HABITAT_SIM_MISSING = (
    "the Habitat backend needs habitat-sim (conda install habitat-sim -c aihabitat); it is "
    "not installable with pip on this Python. Install it in a conda environment, or run the "
    "built-in simulator (--env sim / procthor)"
)
"""The one-line error when ``import habitat_sim`` fails."""

HABITAT_ACTIONS = {
    Action.MOVE_FORWARD: "move_forward",
    Action.TURN_LEFT: "turn_left",
    Action.TURN_RIGHT: "turn_right",
}
"""effinav actions -> habitat-sim action names. STOP has none: in Habitat it is a task
action that ends the episode, not something the simulator carries out."""

SCENE_DATASETS_PREFIX = PurePosixPath("data/scene_datasets")
"""Where habitat-lab expects scene datasets relative to its working directory; episode files
name dataset configs under it (``./data/scene_datasets/hm3d_v0.2/...``)."""


class HabitatUnavailableError(SceneUnavailableError):
    """habitat-sim is not installed. A SceneUnavailableError so that the CLI prints it as one
    line (it is something the user fixes by installing, not a bug)."""


@dataclass
class HabitatConfig:
    """The Habitat sensor and agent settings (paper defaults)."""

    width: int = 640
    """Image width in pixels."""
    height: int = 480
    """Image height in pixels."""
    hfov_deg: float = 90.0
    """Horizontal field of view of the RGB and depth cameras."""
    camera_height: float = 0.88
    """Height of both cameras above the agent's base (the floor), metres."""
    forward_step: float = 0.25
    """Distance of one move_forward, metres (Habitat's default)."""
    turn_deg: float = 30.0
    """Angle of one turn_left / turn_right, degrees."""
    agent_radius: float = 0.18
    """Collision radius of the agent on the navmesh (habitat-lab's HM3D ObjectNav value)."""
    agent_height: float = 0.88
    """Agent body height for the navmesh."""
    max_depth: float = 10.0
    """Depth beyond this many metres becomes 0 (no return), as habitat-lab's depth sensor
    clips at its ``max_depth``."""
    success_distance: float = 0.1
    """Geodesic metres to the nearest goal view point that count as success (habitat-lab)."""
    step_seconds: float = 1.0
    """Spacing of observation timestamps (simulated time, not wall time)."""
    gpu_device_id: int = 0
    """CUDA device habitat-sim renders on."""

    def intrinsics(self) -> CameraIntrinsics:
        return CameraIntrinsics.from_hfov(self.width, self.height, self.hfov_deg)


# ---- pure helpers: no habitat_sim needed ----------------------------------------------------


def habitat_action(action: Action | str | int) -> str | None:
    """The habitat-sim action name for an effinav action; None for STOP (no simulator step)."""
    action = Action.parse(action)
    return HABITAT_ACTIONS.get(action)


def quaternion_coeffs(rotation) -> list[float]:
    """A Habitat rotation as ``[x, y, z, w]``: from a sequence already in that order (episode
    files, ``quat_to_coeffs``) or from a quaternion object with ``x, y, z, w`` attributes (the
    ``np.quaternion`` of ``AgentState.rotation``, whose array form is ``[w, x, y, z]`` and so
    must not be read as a sequence)."""
    if all(hasattr(rotation, name) for name in ("x", "y", "z", "w")):
        return [float(rotation.x), float(rotation.y), float(rotation.z), float(rotation.w)]
    coeffs = [float(v) for v in rotation]
    if len(coeffs) != 4:
        raise ValueError(f"habitat rotation {coeffs} is not 4 quaternion coefficients")
    return coeffs


def pose_from_habitat(position, rotation) -> tuple[Pose, float]:
    """A Habitat agent state -> (our map-frame Pose, floor height). The floor height is
    Habitat's y, kept apart because our Pose is planar and HM3D scenes have several floors."""
    x, y, floor = position_from_habitat(position)
    return Pose(x, y, yaw_from_habitat(quaternion_coeffs(rotation))), floor


def pose_to_habitat(pose: Pose, floor_height: float = 0.0) -> tuple[list[float], list[float]]:
    """Our Pose on a floor at ``floor_height`` -> Habitat ``(position, rotation [x, y, z, w])``."""
    position = position_to_habitat((pose.x, pose.y, floor_height))
    return position, yaw_to_habitat(pose.yaw)


def start_state(episode: ObjectNavEpisode) -> tuple[list[float], list[float]]:
    """Where Habitat places the agent for ``episode``: its start pose on its start floor."""
    return pose_to_habitat(episode.start_pose, episode.start_height)


def goal_view_points(episode: ObjectNavEpisode, category: str | None = None) -> np.ndarray:
    """Habitat positions (N x 3, float32) of every view point of every instance of
    ``category`` (default the episode's first goal): the ends of the MultiGoalShortestPath,
    as habitat-lab's ``DistanceToGoal`` with ``distance_to: VIEW_POINTS``."""
    category = category or episode.object_category
    points = [
        position_to_habitat((vp.pose.x, vp.pose.y, vp.floor_height))
        for goal in episode.goals_of(category)
        for vp in goal.view_points
    ]
    return np.asarray(points, dtype=np.float32).reshape(-1, 3)


def observation_from_habitat(
    obs: dict, pose: Pose, config: HabitatConfig, *, timestamp: float = 0.0,
    collided: bool = False, floor_height: float = 0.0,
) -> Observation:
    """habitat-sim's sensor dict (``rgb``: H x W x 4 RGBA uint8, ``depth``: H x W or
    H x W x 1 float32 metres) -> an Observation. Alpha is dropped; depth that is not finite,
    not positive or beyond ``config.max_depth`` becomes 0, our "no return"."""
    rgb = np.asarray(obs["rgb"])
    if rgb.ndim != 3 or rgb.shape[2] not in (3, 4):
        raise ValueError(f"habitat rgb must be H x W x 3 or 4, got shape {rgb.shape}")
    rgb = np.ascontiguousarray(rgb[:, :, :3], dtype=np.uint8)
    depth = np.asarray(obs["depth"], dtype=np.float32)
    if depth.ndim == 3 and depth.shape[2] == 1:
        depth = depth[:, :, 0]
    depth = np.where(np.isfinite(depth) & (depth > 0) & (depth <= config.max_depth), depth, 0.0)
    return Observation(
        rgb=rgb,
        depth=depth.astype(np.float32),
        pose=pose,
        intrinsics=config.intrinsics(),
        camera_height=config.camera_height,
        camera_pitch=0.0,
        timestamp=timestamp,
        collided=collided,
        extras={"floor_height": floor_height},
    )


def scene_paths(episode: ObjectNavEpisode, scenes_dir) -> tuple[Path, Path | None]:
    """The scene mesh and scene dataset config of ``episode`` under ``scenes_dir`` (the scene
    dataset root, habitat-lab's ``data/scene_datasets``).

    The scene id is relative to that root, as in habitat-lab (``hm3d_v0.2/minival/.../X.glb``);
    the dataset config is named relative to habitat-lab's working directory
    (``./data/scene_datasets/hm3d_v0.2/...json``), so that prefix is dropped. A missing config
    is None (habitat-sim then loads the bare mesh, without semantics). Raises
    FileNotFoundError naming the path when the root or the mesh is missing.
    """
    root = Path(scenes_dir)
    if not root.is_dir():
        raise FileNotFoundError(f"--scenes-dir {str(root)!r} is not a folder (it should be the "
                                "scene dataset root holding e.g. hm3d_v0.2/)")
    scene = _under(root, episode.scene_id)
    if not scene.exists():
        raise FileNotFoundError(f"episode {episode.episode_id!r}: scene {str(scene)!r} does not "
                                f"exist (scene_id {episode.scene_id!r} under {str(root)!r})")
    config = _under(root, episode.scene_dataset_config) if episode.scene_dataset_config else None
    return scene, config if config is not None and config.exists() else None


def _under(root: Path, name: str) -> Path:
    """``name`` as a path: absolute as given, else under ``root`` without a leading
    ``./data/scene_datasets``."""
    path = PurePosixPath(name)
    if path.is_absolute():
        return Path(path)
    parts = PurePosixPath(*[p for p in path.parts if p != "."])
    prefix = SCENE_DATASETS_PREFIX.parts
    if parts.parts[: len(prefix)] == prefix:
        parts = PurePosixPath(*parts.parts[len(prefix):])
    return root / parts


def import_habitat_sim():
    """``habitat_sim`` (with ``habitat_sim.utils.common``, for quaternions), or
    HabitatUnavailableError with the install line."""
    try:
        import habitat_sim
        import habitat_sim.utils.common  # noqa: F401 - a submodule the package does not load
    except ImportError as exc:
        raise HabitatUnavailableError(f"{HABITAT_SIM_MISSING} ({exc})") from exc
    return habitat_sim


# ---- the Env ---------------------------------------------------------------------------------


class HabitatEnv(Env):
    """ObjectNav in Habitat scenes; one env serves many episodes and reloads the simulator
    only when the scene changes. ``scenes_dir`` is the scene dataset root."""

    success_needs_stop = True
    """habitat-lab's rule: only STOP ends an episode in success."""

    def __init__(self, scenes_dir, config: HabitatConfig | None = None) -> None:
        self.scenes_dir = Path(scenes_dir)
        self.config = config or HabitatConfig()
        self._hs = import_habitat_sim()
        self._sim = None
        self._scene: Path | None = None
        self._episode: ObjectNavEpisode | None = None
        self._ends: np.ndarray | None = None
        self._start_distance: float | None = None
        self.steps = 0
        self.path_length = 0.0
        self.stop_called = False
        self._last_position: np.ndarray | None = None
        self._last: Observation | None = None

    def reset(self, episode: ObjectNavEpisode) -> Observation:
        """Load the episode's scene if it is not loaded, place the agent at its start and
        measure L* to the view points of its first goal category."""
        scene, dataset_config = scene_paths(episode, self.scenes_dir)
        if self._sim is None or scene != self._scene:
            self.close()
            self._sim = self._hs.Simulator(self._sim_config(scene, dataset_config))
            self._scene = scene
        position, rotation = start_state(episode)
        state = self._hs.AgentState()
        state.position = np.asarray(position, dtype=np.float32)
        state.rotation = self._hs.utils.common.quat_from_coeffs(rotation)
        self._sim.initialize_agent(0, state)
        self._episode = episode
        self.steps = 0
        self.path_length = 0.0
        self.stop_called = False
        self.start_subtask(episode.object_category)
        return self._observe(self._sim.get_sensor_observations(), collided=False)

    def start_subtask(self, category: str) -> None:
        """Multi-goal (GOAT) episodes: the next goal is ``category``, measured from where the
        agent stands now, as GOAT-Bench measures each subtask as it starts."""
        if self._episode is None:
            raise RuntimeError("HabitatEnv.start_subtask called before reset")
        self._ends = goal_view_points(self._episode, category)
        self.stop_called = False
        self._last_position = self._agent_position()
        self._start_distance = self._distance_from(self._last_position)

    def step(self, action: Action | str | int) -> Observation:
        if self._sim is None or self._last is None:
            raise RuntimeError("HabitatEnv.step called before reset")
        name = habitat_action(action)
        if name is None:
            self.stop_called = True
            return self._last
        obs = self._sim.step(name)
        self.steps += 1
        position = self._agent_position()
        self.path_length += float(np.linalg.norm(position - self._last_position))
        self._last_position = position
        return self._observe(obs, collided=bool(self._sim.previous_step_collided))

    def close(self) -> None:
        if self._sim is not None:
            self._sim.close()
        self._sim = None
        self._scene = None

    def true_pose(self) -> Pose | None:
        if self._sim is None:
            return None
        state = self._sim.get_agent(0).get_state()
        return pose_from_habitat(state.position, state.rotation)[0]

    def geodesic_distance(self) -> float | None:
        return self._start_distance

    def distance_to_goal(self) -> float | None:
        if self._sim is None or self._ends is None:
            return None
        return self._distance_from(self._agent_position())

    def is_success(self) -> bool | None:
        distance = self.distance_to_goal()
        return None if distance is None else distance < self.config.success_distance

    def spl(self) -> float | None:
        """habitat-lab's SPL of the current (sub)task so far; None before reset."""
        success = self.is_success()
        if success is None or self._start_distance is None:
            return None
        return spl_of(success, self.path_length, self._start_distance)

    def _sim_config(self, scene: Path, dataset_config: Path | None):
        hs, cfg = self._hs, self.config
        backend = hs.SimulatorConfiguration()
        backend.scene_id = str(scene)
        if dataset_config is not None:
            backend.scene_dataset_config_file = str(dataset_config)
        backend.gpu_device_id = cfg.gpu_device_id
        backend.enable_physics = False
        sensors = []
        for uuid, kind in (("rgb", hs.SensorType.COLOR), ("depth", hs.SensorType.DEPTH)):
            spec = hs.CameraSensorSpec()
            spec.uuid = uuid
            spec.sensor_type = kind
            spec.sensor_subtype = hs.SensorSubType.PINHOLE
            spec.resolution = [cfg.height, cfg.width]
            spec.position = [0.0, cfg.camera_height, 0.0]
            spec.hfov = cfg.hfov_deg
            sensors.append(spec)
        agent = hs.agent.AgentConfiguration()
        agent.height = cfg.agent_height
        agent.radius = cfg.agent_radius
        agent.sensor_specifications = sensors
        actuation = {"move_forward": cfg.forward_step, "turn_left": cfg.turn_deg,
                     "turn_right": cfg.turn_deg}
        agent.action_space = {
            name: hs.agent.ActionSpec(name, hs.agent.ActuationSpec(amount=amount))
            for name, amount in actuation.items()
        }
        return hs.Configuration(backend, [agent])

    def _agent_position(self) -> np.ndarray:
        return np.asarray(self._sim.get_agent(0).get_state().position, dtype=np.float64)

    def _distance_from(self, position: np.ndarray) -> float:
        """Geodesic metres from a Habitat position to the nearest goal view point; inf when
        none is reachable (or the goal has no view points)."""
        if self._ends is None or len(self._ends) == 0:
            return math.inf
        path = self._hs.MultiGoalShortestPath()
        path.requested_start = np.asarray(position, dtype=np.float32)
        path.requested_ends = self._ends
        if not self._sim.pathfinder.find_path(path):
            return math.inf
        return float(path.geodesic_distance)

    def _observe(self, obs: dict, collided: bool) -> Observation:
        state = self._sim.get_agent(0).get_state()
        pose, floor = pose_from_habitat(state.position, state.rotation)
        self._last = observation_from_habitat(
            obs, pose, self.config, timestamp=self.steps * self.config.step_seconds,
            collided=collided, floor_height=floor,
        )
        return self._last
