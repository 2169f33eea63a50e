"""goal_points: from a goal mask and depth to the goal's points on the map, and why a noisy
depth camera does not pull the region's nearest point towards the robot."""

from __future__ import annotations

import numpy as np

from effinav.perception.goal_region import distance_to_points, goal_points, local_median
from effinav.types import CameraIntrinsics, Observation, Pose

W, H = 160, 120
OBJECT = (slice(40, 80), slice(50, 110))
"""Rows and columns of the object: a 40 x 60 pixel patch round the image centre."""


def frame(depth: np.ndarray) -> Observation:
    return Observation(rgb=np.zeros((H, W, 3), np.uint8), depth=depth.astype(np.float32),
                       pose=Pose(0.0, 0.0, 0.0), intrinsics=CameraIntrinsics.from_hfov(W, H, 90))


def object_mask() -> np.ndarray:
    mask = np.zeros((H, W), bool)
    mask[OBJECT] = True
    return mask


def wall_with_object(object_depth: float = 2.0, wall_depth: float = 4.0) -> np.ndarray:
    """A plane facing the camera at ``object_depth`` in front of a wall at ``wall_depth``."""
    depth = np.full((H, W), wall_depth)
    depth[OBJECT] = object_depth
    return depth


def noisy(depth: np.ndarray, std: float = 0.01, dropout: float = 0.05, seed: int = 0):
    """Kinect-like depth: multiplicative Gaussian noise, some pixels with no return."""
    rng = np.random.default_rng(seed)
    out = depth * (1.0 + rng.normal(0.0, std, depth.shape))
    out[rng.random(depth.shape) < dropout] = 0.0
    return out


def nearest(points: np.ndarray) -> float:
    return distance_to_points((0.0, 0.0), points)


def test_exact_depth_gives_the_plane_itself():
    points = goal_points(object_mask(), frame(wall_with_object()))
    assert len(points) == 400
    assert np.allclose(points[:, 0], 2.0, atol=1e-6)  # the camera looks along +x
    assert abs(nearest(points) - 2.0) < 1e-3


def test_mask_bleeding_onto_the_wall_keeps_the_object_depth():
    """The mask spills 3 pixels over every edge, onto the wall 2 m behind: those pixels are
    dropped, and the object's edge pixels take medians of object pixels only."""
    mask = np.zeros((H, W), bool)
    mask[37:83, 47:113] = True
    points = goal_points(mask, frame(wall_with_object()))
    assert np.allclose(points[:, 0], 2.0, atol=1e-6)


def test_depth_noise_does_not_pull_the_nearest_point_in():
    """With 1 % noise (2 cm at 2 m) the nearest of 400 raw points lies several centimetres in
    front of the object (4 to 7 cm over these seeds); the smoothed ones 1 to 1.5 cm."""
    mask = object_mask()
    raw_bias, smoothed_bias = [], []
    for seed in range(5):
        observation = frame(noisy(wall_with_object(), seed=seed))
        raw_bias.append(2.0 - nearest(goal_points(mask, observation, smoothing_radius=0)))
        smoothed_bias.append(2.0 - nearest(goal_points(mask, observation)))
    assert min(raw_bias) > 0.04
    assert max(smoothed_bias) < 0.02


def test_a_mask_split_between_two_depths_gives_no_points():
    """Half the mask at 1 m, half at 3 m: the median depth, 2 m, is on neither surface, so no
    pixel is kept and there is no goal region (not an error)."""
    depth = wall_with_object()
    depth[40:80, 50:80] = 1.0
    depth[40:80, 80:110] = 3.0
    assert goal_points(object_mask(), frame(depth)).shape == (0, 2)


def test_local_median_ignores_pixels_without_depth():
    surface = np.full((5, 5), 3.0)
    surface[2, :] = np.nan  # lost pixels and pixels off the object
    surface[0, 0] = 1.0  # one outlier among 19 values
    rows, cols = np.array([2, 0]), np.array([2, 4])
    assert np.allclose(local_median(surface, rows, cols, 2), [3.0, 3.0])
    assert np.allclose(local_median(surface, np.array([0]), np.array([0]), 0), [1.0])
