"""RGB-D + ground-truth frames ray-cast from a Scene.

Speed is the point of this module: open3d's ``cast_rays`` is the unavoidable cost, and the
frame around it must cost little more (see effinav.sim.bench). So:

* camera-frame ray directions are computed once, scaled to ``z = 1``, which makes open3d's
  hit parameter ``t_hit`` the z-depth along the optical axis without any per-pixel division;
* each frame two numba loops run: one rotates the directions into a reused ray buffer that an
  open3d tensor shares, one turns the hit arrays into depth, colour and labels in a single pass;
* lighting is flat (a fixed key light, a fill light and ambient, Lambert) and therefore constant
  per triangle, so it is precomputed per triangle and a pixel's colour is one table lookup,
  blended towards a light haze with distance to help a person judge depth; pixels where one
  flat face meets another are darkened, which outlines objects and room corners.

Semantic image: the category index of the object hit, ``-1`` for walls, floors, ceilings and no
hit. Instance image: the object's instance id, ``-1`` likewise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
import open3d as o3d

from effinav.sim.config import SimConfig
from effinav.sim.scene import Scene
from effinav.types import CameraIntrinsics, Pose

_INVALID_ID = np.uint32(o3d.t.geometry.RaycastingScene.INVALID_ID)

AMBIENT = 0.45
"""Light every surface gets, so faces turned away from both lights stay readable."""
KEY_LIGHT = (0.30, 0.60, 0.74)
"""Direction towards the key light in the world frame: from above and off-axis so that, with
the fill light, the four side faces of a box get four clearly different brightnesses."""
KEY_STRENGTH = 0.42
FILL_LIGHT = (-0.63, -0.20, 0.75)
"""Direction towards the weaker fill light."""
FILL_STRENGTH = 0.30
HAZE_COLOR = (196, 204, 216)
"""Colour distant surfaces fade towards; also the colour of rays that hit nothing."""
HAZE_STRENGTH = 0.45
"""Largest fraction of the haze colour mixed in (reached only far away)."""
HAZE_DISTANCE = 12.0
"""Metres over which the haze builds up (exponentially)."""
EDGE_SHADE = 0.72
"""Brightness kept on a pixel where one flat face meets another: outlines separate surfaces
that happen to get the same shade (adjacent faces of a box turned 45 degrees, say)."""


@dataclass
class Frame:
    """One rendered camera frame (all H x W)."""

    rgb: np.ndarray
    """uint8 H x W x 3."""
    depth: np.ndarray
    """float32 metres along the optical axis, 0 = no return (after the depth sensor model)."""
    semantic: np.ndarray
    """int32 category index, -1 for non-objects and no hit."""
    instance: np.ndarray
    """int32 object instance id, -1 for non-objects and no hit."""


def camera_rotation(yaw: float, pitch: float) -> np.ndarray:
    """3 x 3 rotation taking OpenCV camera-frame vectors to the world frame.

    At zero pitch the optical axis (camera z) is the heading ``(cos yaw, sin yaw, 0)``, camera
    x points to the agent's right and camera y straight down; positive pitch tilts the axis up.
    """
    cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    right = (sy, -cy, 0.0)
    down = (sp * cy, sp * sy, -cp)
    forward = (cp * cy, cp * sy, sp)
    return np.array([right, down, forward], dtype=np.float64).T


def camera_ray_directions(intrinsics: CameraIntrinsics) -> np.ndarray:
    """float32 (H*W) x 3 camera-frame directions ``((u-cx)/fx, (v-cy)/fy, 1)``, row-major."""
    u = (np.arange(intrinsics.width) - intrinsics.cx) / intrinsics.fx
    v = (np.arange(intrinsics.height) - intrinsics.cy) / intrinsics.fy
    uu, vv = np.meshgrid(u, v)
    return np.stack([uu, vv, np.ones_like(uu)], axis=-1).reshape(-1, 3).astype(np.float32)


def shade_triangles(scene: Scene) -> np.ndarray:
    """float32 T x 3 lit colour of every triangle (base colour x flat Lambert lighting)."""
    key = np.asarray(KEY_LIGHT) / np.linalg.norm(KEY_LIGHT)
    fill = np.asarray(FILL_LIGHT) / np.linalg.norm(FILL_LIGHT)
    n = scene.tri_normal.astype(np.float64)
    light = AMBIENT + KEY_STRENGTH * np.clip(n @ key, 0, None)
    light += FILL_STRENGTH * np.clip(n @ fill, 0, None)
    counts = np.diff(np.append(scene.tri_offset, len(n)))
    base = np.repeat(scene.color.astype(np.float64), counts, axis=0)
    return np.clip(base * light[:, None], 0, 255).astype(np.float32)


@numba.njit(cache=True, fastmath=True)
def _fill_rays(dirs_cam, rot, origin, rays):
    for i in range(dirs_cam.shape[0]):
        x, y, z = dirs_cam[i, 0], dirs_cam[i, 1], dirs_cam[i, 2]
        rays[i, 0] = origin[0]
        rays[i, 1] = origin[1]
        rays[i, 2] = origin[2]
        for k in range(3):
            rays[i, 3 + k] = rot[k, 0] * x + rot[k, 1] * y + rot[k, 2] * z


@numba.njit(cache=True, fastmath=True)
def _compose(t_hit, geom, prim, width, tri_offset, tri_rgb, tri_face, geom_semantic,
             geom_instance, haze, haze_strength, inv_haze_distance, depth, rgb, semantic,
             instance, face):
    """Hits -> depth, labels, hazed flat colour; then darken pixels on a face boundary."""
    for i in range(t_hit.shape[0]):
        g = geom[i]
        if g == _INVALID_ID:
            depth[i] = 0.0
            semantic[i] = -1
            instance[i] = -1
            face[i] = -1
            for c in range(3):
                rgb[i, c] = np.uint8(haze[c])
            continue
        t = t_hit[i]
        depth[i] = t
        semantic[i] = geom_semantic[g]
        instance[i] = geom_instance[g]
        tri = tri_offset[g] + prim[i]
        face[i] = tri_face[tri]
        f = haze_strength * (1.0 - math.exp(-t * inv_haze_distance))
        for c in range(3):
            rgb[i, c] = np.uint8(tri_rgb[tri, c] * (1.0 - f) + haze[c] * f + 0.5)
    rows = t_hit.shape[0] // width
    for r in range(rows):
        below = width if r + 1 < rows else 0
        for col in range(width):
            i = r * width + col
            right = 1 if col + 1 < width else 0
            if face[i] != face[i + right] or face[i] != face[i + below]:
                for c in range(3):
                    rgb[i, c] = np.uint8(rgb[i, c] * EDGE_SHADE)


def apply_depth_model(depth: np.ndarray, config: SimConfig, rng: np.random.Generator) -> None:
    """The depth sensor model, in place: multiplicative Gaussian noise, then range clipping
    (outside [depth_min, depth_max] -> 0), then random dropout. Each step draws from ``rng``
    only when enabled, so a frame is reproducible from the generator's seed."""
    if config.depth_noise_std > 0:
        noise = rng.standard_normal(depth.shape, dtype=np.float32)
        noise *= np.float32(config.depth_noise_std)
        noise += np.float32(1.0)
        depth *= noise
    if config.depth_clip:
        depth[(depth < config.depth_min) | (depth > config.depth_max)] = 0.0
    if config.depth_dropout > 0:
        depth[rng.random(depth.shape, dtype=np.float32) < config.depth_dropout] = 0.0


class Renderer:
    """Renders frames of one Scene with the camera and depth model of a SimConfig.

    Not thread-safe: the ray buffer is shared between calls.
    """

    def __init__(self, scene: Scene, config: SimConfig) -> None:
        self.scene = scene
        self.config = config
        self.intrinsics = CameraIntrinsics.from_hfov(config.width, config.height, config.hfov_deg)
        self._dirs_cam = camera_ray_directions(self.intrinsics)
        h, w = self.intrinsics.height, self.intrinsics.width
        self._rays = np.empty((h, w, 6), dtype=np.float32)
        self._rays_tensor = o3d.core.Tensor.from_numpy(self._rays)
        self._tri_rgb = shade_triangles(scene)
        self._haze = np.asarray(HAZE_COLOR, dtype=np.float32)
        self._face = np.empty(h * w, dtype=np.int32)
        self.rng = np.random.default_rng(config.seed)

    def reseed(self, seed: int) -> None:
        """Restart the depth-noise random stream (SimEnv does this on every reset)."""
        self.rng = np.random.default_rng(seed)

    def rays(
        self, pose: Pose, camera_height: float | None = None, pitch: float | None = None
    ) -> o3d.core.Tensor:
        """The H x W x 6 ray tensor of a camera at ``pose``; ``pitch`` in radians.

        The tensor shares the renderer's buffer: the next call overwrites it.
        """
        height = self.config.camera_height if camera_height is None else camera_height
        pitch = math.radians(self.config.camera_pitch_deg) if pitch is None else pitch
        rot = camera_rotation(pose.yaw, pitch).astype(np.float32)
        origin = np.array([pose.x, pose.y, height], dtype=np.float32)
        _fill_rays(self._dirs_cam, rot, origin, self._rays.reshape(-1, 6))
        return self._rays_tensor

    def render(
        self, pose: Pose, camera_height: float | None = None, pitch: float | None = None
    ) -> Frame:
        """Render the frame seen from ``pose`` (camera height in metres, pitch in radians;
        both default to the SimConfig)."""
        hits = self.scene.cast_rays(self.rays(pose, camera_height, pitch))
        h, w = self.intrinsics.height, self.intrinsics.width
        depth = np.empty((h, w), dtype=np.float32)
        rgb = np.empty((h, w, 3), dtype=np.uint8)
        semantic = np.empty((h, w), dtype=np.int32)
        instance = np.empty((h, w), dtype=np.int32)
        scene = self.scene
        _compose(
            hits["t_hit"].numpy().reshape(-1), hits["geometry_ids"].numpy().reshape(-1),
            hits["primitive_ids"].numpy().reshape(-1), w, scene.tri_offset, self._tri_rgb,
            scene.tri_face, scene.semantic, scene.instance, self._haze,
            np.float32(HAZE_STRENGTH), np.float32(1.0 / HAZE_DISTANCE), depth.reshape(-1),
            rgb.reshape(-1, 3), semantic.reshape(-1), instance.reshape(-1), self._face,
        )
        apply_depth_model(depth, self.config, self.rng)
        return Frame(rgb, depth, semantic, instance)
