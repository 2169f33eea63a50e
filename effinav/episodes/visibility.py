"""What a camera can see of a goal, for the episode maker.

Two questions, both answered by rendering the house:

* :class:`VisibilityCheck`: can an instance be seen at all, from its success region? Box-model
  houses can hide an object completely (ProcTHOR pillows inside a bed's bounding box); an
  episode asking for one could only be won by luck.
* :class:`StartSpinCheck`: would the ground-truth detector report the goal during the initial
  360-degree spin from a start? An episode whose goal is in view from the start tests the
  approach, not the exploration decisions; the paper's real-world comparison with the
  nearest-frontier agent chose starts from which the goal could not be seen.

The scene is built on first use, so houses whose categories are all unusable for other reasons
cost nothing.
"""

from __future__ import annotations

import math

import numpy as np

from effinav.perception.gt_detector import GroundTruthDetector
from effinav.sim.config import SimConfig
from effinav.sim.house import House, HouseObject
from effinav.sim.navgrid import NavGrid
from effinav.types import Observation, Pose

VISIBLE_PIXELS = 200
"""Pixels of a 640 x 480 frame an instance must fill to count as visible: the ground-truth
detector's ``min_pixels``, so a visible goal is one it can report."""
VISIBILITY_VIEWS = 8
"""Cells of the success region rendered from when checking that an instance is visible."""
VISIBILITY_WIDTH = 160
"""Width of the visibility renders (pixels; VISIBLE_PIXELS scales with the area)."""


class HouseRenders:
    """Renderers of one house, one per image size, sharing a scene built on first use."""

    def __init__(self, house: House) -> None:
        self.house = house
        self._scene = None
        self._renderers: dict[tuple[int, int], object] = {}

    def renderer(self, config: SimConfig):
        from effinav.sim.render import Renderer
        from effinav.sim.scene import build_scene

        key = (config.width, config.height)
        if key not in self._renderers:
            if self._scene is None:
                self._scene = build_scene(self.house)
            self._renderers[key] = Renderer(self._scene, config)
        return self._renderers[key]


class VisibilityCheck:
    """``check(navgrid, obj, cells)``: whether ``obj`` shows in some frame rendered from a few
    of ``cells`` (its reachable success region), facing it."""

    def __init__(self, renders: HouseRenders) -> None:
        self.renders = renders

    def __call__(self, navgrid: NavGrid, obj: HouseObject, cells: np.ndarray) -> bool:
        flat = np.flatnonzero(cells)
        if flat.size == 0:
            return False
        width = VISIBILITY_WIDTH
        config = SimConfig(width=width, height=width * 3 // 4)
        renderer = self.renders.renderer(config)
        least = VISIBLE_PIXELS * (config.width * config.height) / (640 * 480)
        picks = flat[np.linspace(0, flat.size - 1, min(VISIBILITY_VIEWS, flat.size)).astype(int)]
        rows, cols = np.unravel_index(picks, cells.shape)
        xs, ys = navgrid.spec.to_world(rows, cols)
        cx, cy = obj.box.center[0], obj.box.center[1]
        for x, y in zip(xs, ys, strict=True):
            pose = Pose(float(x), float(y), math.atan2(cy - y, cx - x))
            frame = renderer.render(pose)
            if np.count_nonzero(frame.instance == obj.instance_id) >= least:
                return True
        return False


SPIN_VIEWS = 12
"""Headings rendered for the start spin: the agents' initial spin (12 turns of 30 degrees)."""


class StartSpinCheck:
    """``check(pose, category)``: whether the ground-truth detector, with its defaults, reports
    an instance of ``category`` in any frame of a spin on the spot at ``pose``, rendered at the
    built-in simulator's default camera (``config``)."""

    def __init__(self, renders: HouseRenders, config: SimConfig | None = None) -> None:
        self.renders = renders
        self.config = config or SimConfig()
        self.detector = GroundTruthDetector()

    def __call__(self, pose: Pose, category: str) -> bool:
        renderer = self.renders.renderer(self.config)
        for k in range(SPIN_VIEWS):
            view = Pose(pose.x, pose.y, pose.yaw + 2 * math.pi * k / SPIN_VIEWS)
            frame = renderer.render(view)
            observation = Observation(
                rgb=frame.rgb, depth=frame.depth, pose=view, intrinsics=renderer.intrinsics,
                camera_height=self.config.camera_height,
                camera_pitch=math.radians(self.config.camera_pitch_deg),
                semantic=frame.semantic, instance=frame.instance,
            )
            if self.detector.detect(observation, category):
                return True
        return False
