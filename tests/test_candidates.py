"""Candidate regions: far-depth components, their numbered image, projection and pruning."""

from __future__ import annotations

import math

import numpy as np
import pytest

from effinav.grid import GridSpec
from effinav.perception.candidates import (
    PALETTE,
    draw_numbered,
    explored_depth,
    far_mask,
    find_candidates,
    project_regions,
    prune_explored,
)
from effinav.types import CameraIntrinsics, Observation, Pose

H, W = 60, 80


def two_openings() -> np.ndarray:
    """A near wall (2 m) with a far opening (8 m) on the left and a no-return one on the
    right, split by the wall between them."""
    depth = np.full((H, W), 2.0, dtype=np.float32)
    depth[10:40, 5:30] = 8.0
    depth[10:40, 50:75] = 0.0
    return depth


def observation(depth: np.ndarray, pose: Pose | None = None) -> Observation:
    h, w = depth.shape
    pose = pose or Pose(0.0, 0.0, 0.0)
    rgb = np.full((h, w, 3), 128, dtype=np.uint8)
    return Observation(rgb, depth, pose, CameraIntrinsics.from_hfov(w, h, 90.0))


def test_two_far_openings_are_two_candidates_numbered_left_to_right():
    regions = find_candidates(two_openings())
    assert regions.ids == [1, 2] and len(regions) == 2
    left, right = regions.regions
    assert left.centre[0] < W // 2 < right.centre[0]
    assert left.area == 25 * 30 and left.box == (5, 10, 30, 40)
    assert regions.labels.dtype == np.int32
    assert set(np.unique(regions.labels)) == {0, 1, 2}
    assert (regions.labels[10:40, 50:75] == 2).all()  # no return counts as far


def test_no_return_and_beyond_threshold_count_as_far():
    depth = np.array([[0.0, np.nan, np.inf, -1.0, 4.9, 5.0, 5.1]], dtype=np.float32)
    assert far_mask(depth, 5.0).tolist() == [[True, True, True, True, False, False, True]]


def test_small_regions_and_speckle_are_dropped():
    depth = np.full((H, W), 2.0, dtype=np.float32)
    depth[5:9, 5:9] = 9.0  # 16 px, under 1.5 % of 4800
    depth[30:50:3, 30:70:3] = 0.0  # scattered single dropouts
    assert len(find_candidates(depth)) == 0
    regions = find_candidates(depth, min_area_fraction=0.0, opening_px=0)
    assert len(regions) > 1
    assert regions.regions[0].area == 16


def test_visual_centre_lies_inside_a_region_whose_centroid_does_not():
    depth = np.full((H, W), 2.0, dtype=np.float32)
    depth[5:55, 5:15] = 7.0  # a U: two legs and a bottom bar
    depth[5:55, 65:75] = 7.0
    depth[45:55, 5:75] = 7.0
    regions = find_candidates(depth)
    assert len(regions) == 1
    mask = regions.mask(1)
    rows, cols = np.nonzero(mask)
    assert not mask[int(rows.mean()), int(cols.mean())]
    u, v = regions.regions[0].centre
    assert mask[v, u]


def test_numbers_are_drawn_at_the_centres_without_touching_the_input():
    depth = two_openings()
    rgb = np.full((H * 4, W * 4, 3), 128, dtype=np.uint8)
    regions = find_candidates(np.kron(depth, np.ones((4, 4), dtype=np.float32)))
    image = draw_numbered(rgb, regions)
    assert image.shape == rgb.shape and image.dtype == np.uint8
    assert (rgb == 128).all()
    for region in regions.regions:
        u, v = region.centre
        assert regions.mask(region.id)[v, u]
        assert (image[v - 3 : v + 4, u - 3 : u + 4] != 128).any()
        x0, y0, x1, y1 = region.box
        outline = image[y0:y1, x0:x1].reshape(-1, 3)
        assert (outline == PALETTE[region.id - 1]).all(axis=1).any()
    assert (image[0, 0] == 128).all()


def test_far_pixels_project_to_the_threshold_along_their_ray():
    depth = np.full((H, W), 2.0, dtype=np.float32)
    depth[20:30, 35:45] = 8.0
    regions = find_candidates(depth, min_area_fraction=0.01)
    spec = GridSpec(-10.0, -10.0, 0.05, 400, 400)
    obs = observation(depth, Pose(1.0, 2.0, math.pi / 2))  # facing +y
    points = project_regions(regions, obs, spec, threshold=5.0)[1]
    assert len(points) > 0
    assert np.all(np.abs(points[:, 1] - 7.0) <= 0.05)  # 5 m ahead, not 8 m
    assert np.all(np.abs(points[:, 0] - 1.0) <= 0.6)  # within the region's +-5 px of the axis


def test_projection_subsamples_large_regions():
    depth = np.zeros((240, 320), dtype=np.float32)
    regions = find_candidates(depth)
    spec = GridSpec(-10.0, -10.0, 0.05, 400, 400)
    dense = project_regions(regions, observation(depth), spec, max_pixels=10**9)[1]
    sparse = project_regions(regions, observation(depth), spec, max_pixels=200)[1]
    assert 0 < len(sparse) < len(dense)


def test_explored_depth_counts_cells_to_the_nearest_unexplored_one():
    explored = np.zeros((9, 9), dtype=bool)
    explored[1:8, 1:8] = True
    depth = explored_depth(explored, 0.1)
    assert depth[0, 0] == 0.0
    assert depth[1, 4] == pytest.approx(0.1)
    assert depth[4, 4] == pytest.approx(0.4, abs=0.01)


def test_grid_values_at_reads_the_cell_under_each_point_and_fills_off_the_grid():
    spec = GridSpec(-1.0, -1.0, 0.5, 4, 4)
    layer = np.arange(16, dtype=np.float32).reshape(4, 4)
    points = np.array([[-0.9, -0.9], [0.6, -0.9], [-0.9, 0.1], [5.0, 0.0]])
    values = spec.values_at(layer, points, outside=-1.0)
    assert values.dtype == np.float32
    assert values.tolist() == [0.0, 3.0, 8.0, -1.0]
    assert spec.values_at(layer > 7, points, outside=False).tolist() == [False, False, True, False]


def test_pruning_drops_regions_deep_inside_explored_space_and_keeps_the_edge():
    spec = GridSpec(0.0, 0.0, 0.05, 200, 200)  # 10 m x 10 m
    explored = np.zeros(spec.shape, dtype=bool)
    explored[20:180, 20:180] = True  # explored from 1 m to 9 m
    line = np.linspace(4.0, 6.0, 20)
    region_points = {
        1: np.stack([line, np.full(20, 5.0)], axis=1),  # the middle: 3-4 m deep
        2: np.stack([np.full(20, 1.2), line], axis=1),  # 0.2 m inside the edge
        3: np.empty((0, 2)),
        4: np.stack([np.full(20, 12.0), line], axis=1),  # off the map: unknown
    }
    kept, dropped = prune_explored(region_points, explored, spec, margin_m=1.0)
    assert kept == [2, 4]
    assert sorted(dropped) == [1, 3]
    assert "1.00 m inside the explored area" in dropped[1]
    assert "no map cell" in dropped[3]
    kept, _ = prune_explored(region_points, explored, spec, margin_m=5.0)
    assert kept == [1, 2, 4]


def test_views_number_on_from_each_other_and_show_only_what_is_offered():
    from effinav.perception.candidate_views import numbered_images, view_candidates
    from effinav.perception.candidates import LABEL_FILL

    spec = GridSpec(-20.0, -20.0, 0.1, 400, 400)
    ahead, ahead_proj = view_candidates(observation(two_openings()), "ahead", 5.0, spec, 0.015)
    behind_pose = Pose(0.0, 0.0, math.pi)
    behind, behind_proj = view_candidates(observation(two_openings(), behind_pose), "behind",
                                          5.0, spec, 0.015, first=3)
    assert ahead.regions.ids == [1, 2] and behind.regions.ids == [3, 4]
    assert sorted({**ahead_proj, **behind_proj}) == [1, 2, 3, 4]
    assert np.mean(behind_proj[3][:, 0]) < 0 < np.mean(ahead_proj[1][:, 0])  # behind is -x
    images = numbered_images([ahead, behind], [2, 3])
    assert len(images) == 2  # one per view holding an offered region, each captioned
    alone = numbered_images([ahead, behind], [4])
    assert len(alone) == 1 and not np.array_equal(alone[0], behind.observation.rgb)
    assert tuple(images[1][1, 1]) == LABEL_FILL  # the caption band of "behind"
    single = numbered_images([ahead], [1, 2])  # one view: the paper's image, no caption
    assert len(single) == 1 and tuple(single[0][1, 1]) == (128, 128, 128)
