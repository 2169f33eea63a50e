"""The live robot as an Env: Kinect frames, Go2 odometry, and actions only when allowed.

``allow_motion`` False is the dry run: the agent perceives, maps and decides on live (or
recorded) frames, every action is recorded in ``actions``, and the base never receives a
velocity command. Poses come from the Go2's odometry when a robot is attached (a dry run
then still shows the map following a robot pushed by hand), else stay at the identity start.
A camera that runs out (a recording standing in for the live Kinect) ends the episode with
StopIteration, as playback does.
"""

from __future__ import annotations

from effinav.envs.base import Env
from effinav.robots.kinect import KinectFrame
from effinav.types import Action, Observation, Pose


class RobotEnv(Env):
    """``camera``: an opened Kinect source (``read()``, ``close()``); ``robot``: a connected
    Go2Robot or None for camera only. The env owns both and closes them."""

    def __init__(self, camera, robot=None, allow_motion: bool = False,
                 camera_height: float = 0.88, camera_pitch: float = 0.0):
        if allow_motion and robot is None:
            raise ValueError("allow_motion needs a robot")
        self.camera, self.robot = camera, robot
        self.allow_motion = allow_motion
        self.camera_height, self.camera_pitch = camera_height, camera_pitch
        self.actions: list[Action] = []
        """Every action the agent chose, executed or not."""
        self.outcomes: list[str] = []
        """Why each executed action ended (reached, timeout, stale_odometry)."""
        self._first: Observation | None = None

    def reset(self, episode=None) -> Observation:
        """The current frame and pose. A second reset before any step returns the same
        observation: the runner's recorder resets once for the static header and the runner
        once more, and a one-frame recording must serve both."""
        if self._first is not None and not self.actions:
            return self._first
        self.actions, self.outcomes = [], []
        try:
            self._first = self._observe()
        except StopIteration:
            raise ValueError("the camera gave no frame to start from") from None
        return self._first

    def step(self, action: Action) -> Observation:
        action = Action.parse(action)
        self.actions.append(action)
        if self.allow_motion and action != Action.STOP:
            self.outcomes.append(self.robot.execute(action))
        return self._observe()

    def close(self) -> None:
        robot, self.robot = self.robot, None
        camera, self.camera = self.camera, None
        try:
            if robot is not None:
                robot.disconnect()  # stops the base first
        finally:
            if camera is not None:
                camera.close()

    def _observe(self) -> Observation:
        if self.camera is None:
            raise RuntimeError("the robot env is closed")
        frame: KinectFrame | None = self.camera.read()
        if frame is None:
            raise StopIteration("the camera gave no more frames")
        pose = self.robot.pose() if self.robot is not None else Pose(0.0, 0.0, 0.0)
        return Observation(
            rgb=frame.rgb, depth=frame.depth, pose=pose, intrinsics=frame.intrinsics,
            camera_height=self.camera_height, camera_pitch=self.camera_pitch,
            timestamp=frame.timestamp,
            extras={"source": "live", "motion": self.allow_motion},
        )
