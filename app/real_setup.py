"""From command-line arguments to a real-data episode: a Kinect recording (and the live robot).

Real data has no house, no ground truth and no geodesic distance, so the setup carries an
episode with only what the runner and the logger read (ids, goal, identity start) and its own
description. The goal is free text: a real VLM grounds whatever it is told ("teddy bear"),
so names outside the simulator's vocabulary are kept as given.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

from app.commands.common import DEFAULT_CAMERA_HEIGHT, given_goal
from effinav.episodes.model import ObjectNavEpisode
from effinav.settings import RunConfig
from effinav.sim.categories import canonical_category
from effinav.types import Pose


def real_goal(text: str | None) -> str:
    """The vocabulary name where ``text`` is one ("couch" -> "sofa"), else the text itself."""
    text = given_goal(text)
    try:
        return canonical_category(text)
    except ValueError:
        return text


def real_episode(scene_id: str, goal: str, episode_id: str = "0") -> ObjectNavEpisode:
    return ObjectNavEpisode(episode_id=episode_id, scene_id=scene_id,
                            start_pose=Pose(0.0, 0.0, 0.0), object_category=goal,
                            geodesic_distance=math.nan)


@dataclass
class RealSetup:
    """What ``run_recorded`` needs, for an env without ground truth."""

    episode: ObjectNavEpisode
    env: object
    source: str
    """Where the frames come from, for the description (a file name, "live Go2 + Kinect")."""
    has_ground_truth: bool = False
    room_lookup = None

    @property
    def recording_name(self) -> str:
        return f"{self.episode.scene_id}-{self.episode.episode_id}".replace("/", "-")

    def describe(self, run_name: str, config: RunConfig) -> str:
        return (
            f"# EffiNav episode (real data)\n\n"
            f"* agent: **{run_name}**\n* goal: **{self.episode.object_category}**\n"
            f"* frames: {self.source}\n* pose: odometry only (a recording stays at the "
            f"identity start); no ground truth, so success and SPL are unknown\n"
            f"* step limit: {config.episode.max_steps}\n"
        )


def build_kinect_playback(args: argparse.Namespace, config: RunConfig) -> RealSetup:
    """A KinectPlaybackEnv over ``--recording`` (FileNotFoundError / ImportError if absent)."""
    from effinav.envs.kinect_playback import KinectPlaybackEnv
    from effinav.robots.kinect import KinectConfig

    if not getattr(args, "recording", None):
        raise ValueError("--env kinect-playback needs --recording FILE.mkv")
    if getattr(args, "goals", None) is not None:
        raise ValueError("--goals (multi-goal) is for simulated houses; give one --goal")
    goal = real_goal(args.goal)  # before the clip is opened: a bad goal fails at once
    path = Path(args.recording)
    height = getattr(args, "camera_height", None) or DEFAULT_CAMERA_HEIGHT
    env = KinectPlaybackEnv(path, KinectConfig(), camera_height=height)
    episode = real_episode(f"kinect/{path.stem}", goal)
    return RealSetup(episode=episode, env=env, source=f"Kinect recording `{path.name}`")
