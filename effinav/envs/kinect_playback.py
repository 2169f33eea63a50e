"""An Env over a recorded Azure Kinect clip: real frames through the same runner as the sim.

Actions cannot change what a recording shows, so ``step`` records the action (``actions``)
and returns the next frame; the end of the clip raises StopIteration, which the runner turns
into the ``env_end`` stop reason. A recording has no odometry either: the pose stays at the
identity start (0, 0, 0), so the map is what the camera saw from one place. That is what this
backend is for: checking perception, registration, mapping and the VLM's decisions on real
images before the robot moves.
"""

from __future__ import annotations

from pathlib import Path

from effinav.envs.base import Env
from effinav.robots.kinect import KinectConfig, KinectFrame
from effinav.types import Action, Observation, Pose


class KinectPlaybackEnv(Env):
    """Frames of ``recording`` (.mkv) as Observations, one per step."""

    def __init__(self, recording: str | Path, config: KinectConfig | None = None,
                 camera_height: float = 0.88, camera_pitch: float = 0.0):
        self.recording = Path(recording)
        if not self.recording.is_file():
            raise FileNotFoundError(f"Kinect recording {self.recording} does not exist")
        self.config = config or KinectConfig()
        self.camera_height = camera_height
        """Optical centre above the floor, metres (0.88: a Kinect on a Go2's back mount)."""
        self.camera_pitch = camera_pitch
        self.actions: list[Action] = []
        """Every action the agent asked for, in order (logged, never executed)."""
        self.frames = 0
        self._source = None

    def reset(self, episode=None) -> Observation:
        """Rewind to the first frame (reopening the clip) and return it."""
        from effinav.robots.kinect_bridge import open_kinect

        self.close()
        self._source = open_kinect(self.recording, self.config)
        self.actions, self.frames = [], 0
        frame = self._source.read()
        if frame is None:
            raise ValueError(f"Kinect recording {self.recording} has no frame with both "
                             "colour and depth")
        return self._observation(frame)

    def step(self, action: Action) -> Observation:
        if self._source is None:
            raise RuntimeError("reset the Kinect playback env first")
        self.actions.append(Action.parse(action))
        frame = self._source.read()
        if frame is None:
            raise StopIteration(f"{self.recording.name} ended after {self.frames} frames")
        return self._observation(frame)

    def close(self) -> None:
        source, self._source = self._source, None
        if source is not None:
            source.close()

    def _observation(self, frame: KinectFrame) -> Observation:
        self.frames += 1
        return Observation(
            rgb=frame.rgb, depth=frame.depth, pose=Pose(0.0, 0.0, 0.0),
            intrinsics=frame.intrinsics, camera_height=self.camera_height,
            camera_pitch=self.camera_pitch, timestamp=frame.timestamp,
            extras={"source": "kinect-playback", "frame": self.frames},
        )
