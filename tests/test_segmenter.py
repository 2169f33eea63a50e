"""Box-prompted segmenters: the depth-consistent default on real and rendered frames, and
MobileSAM's error paths (plus a run with random weights where the package is installed)."""

from __future__ import annotations

import builtins
import importlib.util
import sys

import cv2
import numpy as np
import pytest
from sim_fixtures import box_room

from effinav.envs.sim_env import SimEnv
from effinav.perception.segmenter import (
    DepthBoxSegmenter,
    MobileSAMSegmenter,
    Segmenter,
    box_pixels,
    make_segmenter,
)
from effinav.sim.config import SimConfig
from effinav.sim.house import Box, HouseObject
from effinav.types import CameraIntrinsics, Observation, Pose

PRIMESENSE = CameraIntrinsics(640, 480, 525.0, 525.0, 319.5, 239.5)
"""Redwood's and TUM's camera (camera_primesense.json)."""


UNKNOWN_HEIGHT = DepthBoxSegmenter(floor_margin=None)
"""For the real frames, which come without the camera's height above the floor."""


def real_frame(color_path, depth_path, depth_scale: float) -> Observation:
    rgb = cv2.cvtColor(cv2.imread(str(color_path)), cv2.COLOR_BGR2RGB)
    raw = cv2.imread(str(depth_path), cv2.IMREAD_UNCHANGED)
    depth = raw.astype(np.float32) / depth_scale
    return Observation(rgb, depth, Pose(0.0, 0.0, 0.0), PRIMESENSE)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


def test_redwood_chair_seat_is_a_depth_consistent_blob(shared_data):
    """The seat of the Redwood chair, about 1.25 m away, in front of a wall at about 1.9 m:
    the box holds both; the mask is the seat alone."""
    root = shared_data("rgbd", "redwood")
    obs = real_frame(root / "color" / "00000.jpg", root / "depth" / "00000.png", 1000.0)
    box = (385, 232, 612, 300)
    mask = UNKNOWN_HEIGHT.segment(obs, box)
    x0, y0, x1, y1 = box
    inside = np.zeros_like(mask)
    inside[y0:y1, x0:x1] = True
    assert mask.dtype == bool and mask.shape == (480, 640)
    assert not (mask & ~inside).any()
    assert 0.6 < mask.sum() / inside.sum() < 0.95  # most of the box, not all of it
    seat = obs.depth[mask & (obs.depth > 0)]
    p5, p95 = np.percentile(seat, [5, 95])
    assert p95 - p5 < 0.25 and 1.1 < np.median(seat) < 1.4
    background = obs.depth[inside & (obs.depth > 1.7)]
    assert background.size > 1000  # the wall behind is in the box, and excluded
    assert not (mask & (obs.depth > 1.7)).any()
    assert mask[266, 500]  # the middle of the seat


def test_tum_office_chair_excludes_the_room_behind_it(shared_data):
    root = shared_data("rgbd", "tum")
    obs = real_frame(root / "TUM_color.png", root / "TUM_depth.png", 5000.0)
    box = (0, 250, 240, 475)
    mask = UNKNOWN_HEIGHT.segment(obs, box)
    chair = obs.depth[mask & (obs.depth > 0)]
    assert mask.sum() > 0.3 * 240 * 225
    assert np.percentile(chair, 95) - np.percentile(chair, 5) < 0.7
    far = (obs.depth > 2.3) & (np.arange(640) < 240)[None, :] & (np.arange(480) >= 250)[:, None]
    assert far.sum() > 1000 and not (mask & far).any()
    assert mask[330, 100]  # the chair's back


@pytest.mark.parametrize(
    "obj, pose",
    [
        (HouseObject(3, "bed", Box((3.2, 1.5, 0.25), (0.8, 1.0, 0.5)), 0), Pose(1.0, 1.5, 0.0)),
        (HouseObject(3, "chair", Box((2.5, 1.5, 0.45), (0.5, 0.5, 0.9), 0.3), 0),
         Pose(0.8, 1.2, 0.2)),
        (HouseObject(3, "sofa", Box((3.0, 1.6, 0.4), (1.6, 0.8, 0.8), 0.6), 0),
         Pose(0.8, 1.2, 0.2)),
    ],
    ids=["bed-facing", "chair-turned", "sofa-end-on"],
)
def test_rendered_object_mask_matches_the_true_instance(obj, pose):
    env = SimEnv(box_room(4.0, 3.0, objects=[obj]), SimConfig())
    obs = env.reset_to(pose)
    truth = obs.instance == obj.instance_id
    rows, cols = np.nonzero(truth)
    box = (cols.min(), rows.min(), cols.max() + 1, rows.max() + 1)
    mask = DepthBoxSegmenter().segment(obs, box)
    assert iou(mask, truth) >= 0.8


def test_floor_at_the_objects_foot_is_cut_only_when_the_camera_height_is_trusted():
    obj = HouseObject(3, "sofa", Box((3.0, 1.6, 0.4), (1.6, 0.8, 0.8), 0.6), 0)
    obs = SimEnv(box_room(4.0, 3.0, objects=[obj]), SimConfig()).reset_to(Pose(0.8, 1.2, 0.2))
    truth = obs.instance == 3
    rows, cols = np.nonzero(truth)
    box = (cols.min(), rows.min(), cols.max() + 1, rows.max() + 1)
    floor = (obs.instance < 0) & (obs.semantic < 0)
    cut = DepthBoxSegmenter().segment(obs, box)
    kept = DepthBoxSegmenter(floor_margin=None).segment(obs, box)
    assert (kept & floor).sum() > 1000 and (cut & floor).sum() < 100
    assert iou(cut, truth) > iou(kept, truth)


def test_no_depth_in_the_centre_falls_back_to_the_inner_box():
    obs = Observation(np.zeros((100, 200, 3), np.uint8), np.zeros((100, 200), np.float32),
                      Pose(0, 0, 0), CameraIntrinsics.from_hfov(200, 100, 90))
    mask = DepthBoxSegmenter().segment(obs, (20.0, 10.0, 100.0, 90.0))
    rows, cols = np.nonzero(mask)
    assert (cols.min(), cols.max() + 1, rows.min(), rows.max() + 1) == (40, 80, 30, 70)


def test_boxes_off_the_image_or_reversed():
    obs = Observation(np.zeros((48, 64, 3), np.uint8), np.full((48, 64), 2.0, np.float32),
                      Pose(0, 0, 0), CameraIntrinsics.from_hfov(64, 48, 90),
                      camera_height=3.0)  # the whole image is well above the floor
    assert not DepthBoxSegmenter().segment(obs, (70, 10, 90, 20)).any()
    assert box_pixels((30.5, 20.2, 10.0, 5.9), 64, 48) == (10, 5, 31, 21)
    mask = DepthBoxSegmenter().segment(obs, (30.5, 20.2, 10.0, 5.9))
    assert mask[5:21, 10:31].all() and mask.sum() == 16 * 21


def flat_observation(depth: np.ndarray) -> Observation:
    """A synthetic frame seen from high up, so that no pixel counts as floor."""
    h, w = depth.shape
    return Observation(np.zeros((h, w, 3), np.uint8), depth.astype(np.float32), Pose(0, 0, 0),
                       CameraIntrinsics.from_hfov(w, h, 90), camera_height=10.0)


def test_the_blob_under_the_centre_wins_over_a_bigger_one():
    depth = np.full((100, 100), 5.0)
    depth[:, :40] = 2.0  # a big surface on the left at 2 m, most of it outside the centre
    depth[30:70, 45:70] = 2.5  # the object at the box centre, 2.5 m
    mask = DepthBoxSegmenter(tolerance=0.6).segment(flat_observation(depth), (0, 0, 100, 100))
    assert mask[50, 52] and not mask[50, 20] and not mask[10, 90]


def test_a_hollow_centre_picks_the_blob_filling_most_of_the_central_region():
    depth = np.full((100, 100), 5.0)
    depth[20:80, 20:80] = 2.0  # a ring-shaped object around the centre
    depth[42:58, 42:58] = 5.0  # the wall seen through it
    depth[:, :5] = 2.0  # a sliver of something else at the box edge
    mask = DepthBoxSegmenter().segment(flat_observation(depth), (0, 0, 100, 100))
    assert mask[50, 30] and mask[25, 50] and not mask[50, 50] and not mask[50, 2]


def test_make_segmenter():
    assert isinstance(make_segmenter(), DepthBoxSegmenter)
    assert isinstance(make_segmenter("depth"), DepthBoxSegmenter)
    assert isinstance(make_segmenter(" Depth"), DepthBoxSegmenter)
    with pytest.raises(ValueError, match=r"depth, mobilesam\[:PATH\]"):
        make_segmenter("sam2")
    with pytest.raises(FileNotFoundError, match="mobile_sam.pt"):
        make_segmenter("mobilesam:/nonexistent/mobile_sam.pt")


def test_mobilesam_without_weights_says_where_they_go(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path))
    with pytest.raises(FileNotFoundError) as info:
        MobileSAMSegmenter()
    message = str(info.value)
    assert str(tmp_path / ".cache" / "effinav" / "mobile_sam.pt") in message
    assert "MobileSAM project" in message and "--segmenter mobilesam:" in message
    assert "cannot download" in message


def test_mobilesam_without_the_package_names_the_extra(tmp_path, monkeypatch):
    weights = tmp_path / "mobile_sam.pt"
    weights.write_bytes(b"not used")
    real_import = builtins.__import__

    def no_mobile_sam(name, *args, **kwargs):
        if name == "mobile_sam" or name.startswith("mobile_sam."):
            raise ImportError(f"No module named {name!r}", name=name)
        return real_import(name, *args, **kwargs)

    monkeypatch.delitem(sys.modules, "mobile_sam", raising=False)
    monkeypatch.setattr(builtins, "__import__", no_mobile_sam)
    with pytest.raises(ImportError, match=r"'mobilesam' extra .*effinav\[mobilesam\]"):
        make_segmenter(f"mobilesam:{weights}")


needs_mobile_sam = pytest.mark.skipif(
    importlib.util.find_spec("mobile_sam") is None or importlib.util.find_spec("torch") is None,
    reason="the mobile_sam package is not installed (pip install 'effinav[mobilesam]')",
)


@pytest.fixture(scope="module")
def random_mobile_sam_weights(tmp_path_factory):
    """MobileSAM's vit_t built offline with random weights, saved as a state dict the way
    mobile_sam.pt is: the loading and prompting path of the real weights, none of their skill."""
    import torch

    from effinav.perception.segmenter import _import_mobile_sam

    _, mobile_sam = _import_mobile_sam()
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("mobilesam") / "mobile_sam.pt"
    torch.save(mobile_sam.sam_model_registry["vit_t"]().state_dict(), path)
    return path


@needs_mobile_sam
@pytest.mark.slow  # one TinyViT image embedding takes about 12 s on two CPU cores
def test_mobilesam_with_random_weights_returns_a_frame_mask(random_mobile_sam_weights):
    segmenter = make_segmenter(f"mobilesam:{random_mobile_sam_weights}", device="cpu")
    assert isinstance(segmenter, Segmenter) and segmenter.device == "cpu"
    rng = np.random.default_rng(0)
    obs = Observation(rng.integers(0, 256, (120, 160, 3), dtype=np.uint8),
                      np.full((120, 160), 2.0, np.float32), Pose(0, 0, 0),
                      CameraIntrinsics.from_hfov(160, 120, 90))
    mask = segmenter.segment(obs, (40.0, 30.0, 120.0, 90.0))
    assert mask.shape == (120, 160) and mask.dtype == bool
    key = segmenter._image_key
    segmenter.segment(obs, (10.0, 10.0, 50.0, 50.0))
    assert segmenter._image_key == key  # same frame: the embedding is reused
    assert not segmenter.segment(obs, (200.0, 10.0, 300.0, 50.0)).any()


@needs_mobile_sam
def test_mobilesam_refuses_a_file_that_is_not_its_checkpoint(tmp_path):
    bad = tmp_path / "mobile_sam.pt"
    bad.write_text("<html>404</html>")
    with pytest.raises(ValueError, match="not a MobileSAM vit_t checkpoint"):
        MobileSAMSegmenter(bad, device="cpu")
