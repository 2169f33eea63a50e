"""Box-prompted segmentation: from a detector's box to the goal object's pixels.

A box is a loose hint: its corners hold wall, floor or the next object, and projecting all of
it would smear the goal region over the map. A segmenter cuts the object out of the box.

Two implementations share the :class:`Segmenter` seam:

* :class:`DepthBoxSegmenter` (the default) needs no weights: an object is one surface at one
  distance, so it keeps the pixels of the box whose depth matches the depth at the box's
  centre, cleaned with morphology, as one connected blob.
* :class:`MobileSAMSegmenter` runs MobileSAM (the paper's choice) with the box as prompt. Its
  package is the ``mobilesam`` extra and its weights ``mobile_sam.pt`` come from the MobileSAM
  project; effinav never downloads them.

``make_segmenter("depth" | "mobilesam[:PATH]")`` builds either from a CLI flag.
"""

from __future__ import annotations

import abc
import hashlib
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from effinav.mapping.projection import observation_camera_to_world, pixel_points_world
from effinav.optional import MissingExtraError
from effinav.types import Observation

Box = tuple[float, float, float, float]
"""(x0, y0, x1, y1) in image pixels, as in effinav.trace.Detection."""

DEFAULT_MOBILE_SAM_WEIGHTS = Path("~/.cache/effinav/mobile_sam.pt")
"""Where :class:`MobileSAMSegmenter` looks for ``mobile_sam.pt`` when given no path."""


class Segmenter(abc.ABC):
    """Cuts the object a box points at out of an observation."""

    @abc.abstractmethod
    def segment(self, observation: Observation, box: Box) -> np.ndarray:
        """bool H x W, True on the object's pixels (all inside the box); may be all False."""


def box_pixels(box: Box, width: int, height: int) -> tuple[int, int, int, int]:
    """The integer pixel span (x0, y0, x1, y1), ends exclusive, that a float box covers,
    clipped to the image; empty (x1 <= x0 or y1 <= y0) when the box is off the image."""
    x0, y0, x1, y1 = box
    c0 = min(max(int(math.floor(min(x0, x1))), 0), width)
    r0 = min(max(int(math.floor(min(y0, y1))), 0), height)
    c1 = min(max(int(math.ceil(max(x0, x1))), 0), width)
    r1 = min(max(int(math.ceil(max(y0, y1))), 0), height)
    return c0, r0, c1, r1


def _inner(span: tuple[int, int, int, int], fraction: float) -> tuple[int, int, int, int]:
    """The centred sub-span covering ``fraction`` of each side (at least one pixel)."""
    x0, y0, x1, y1 = span
    mx = (x1 - x0) * (1 - fraction) / 2
    my = (y1 - y0) * (1 - fraction) / 2
    c0, r0 = x0 + int(mx), y0 + int(my)
    return c0, r0, max(c0 + 1, x1 - int(mx)), max(r0 + 1, y1 - int(my))


@dataclass
class DepthBoxSegmenter(Segmenter):
    """The object is the depth-consistent blob at the centre of its box.

    Pixels on the floor (lifted to the world with the observation's camera height and pitch,
    lower than ``floor_margin``) are never the object: the floor at an object's foot is as far
    away as the object and would otherwise fill the box's lower corners. The reference depth is
    the median of the remaining valid depth in the box's central region (the inner
    ``inner_fraction`` of each side), where the object almost surely is even when it is not
    box-shaped. Pixels of the box within ``max(tolerance, relative_tolerance * reference)`` of
    it are kept (a depth camera's noise grows with distance), opened and closed with a
    ``kernel``-pixel disc, and the connected component under the box's centre wins (else the
    one with most pixels in the central region, else the largest). Without valid depth in the
    centre the central region itself is returned: the best guess that keeps the background
    out. Closing fills holes without depth (dropouts) only; goal_points skips those pixels.
    """

    tolerance: float = 0.35
    """Smallest depth band kept either side of the reference, metres."""
    relative_tolerance: float = 0.1
    """Band as a share of the reference depth, when that is wider."""
    inner_fraction: float = 0.5
    """Share of the box's width and height that forms the central region."""
    kernel: int = 5
    """Diameter of the morphology disc, pixels (shrunk for small boxes)."""
    floor_margin: float | None = 0.04
    """Pixels lower than this above the floor are dropped, metres; None trusts no camera
    height (a sensor whose height or pitch is unknown). Ignored when it would leave nothing
    in the central region: a flat object lying on the floor is still an object."""

    def segment(self, observation: Observation, box: Box) -> np.ndarray:
        depth = np.asarray(observation.depth, dtype=np.float32)
        height, width = depth.shape
        mask = np.zeros((height, width), dtype=bool)
        x0, y0, x1, y1 = span = box_pixels(box, width, height)
        if x1 <= x0 or y1 <= y0:
            return mask
        i0, j0, i1, j1 = _inner(span, self.inner_fraction)
        inner = (slice(j0 - y0, j1 - y0), slice(i0 - x0, i1 - x0))
        crop = depth[y0:y1, x0:x1]
        measured = valid = np.isfinite(crop) & (crop > 0)
        if self.floor_margin is not None:
            above = valid & (self._heights(observation, crop, x0, y0) >= self.floor_margin)
            if above[inner].any():
                valid = above
        samples = crop[inner][valid[inner]]
        if samples.size == 0:
            mask[j0:j1, i0:i1] = True
            return mask
        reference = float(np.median(samples))
        band = max(self.tolerance, self.relative_tolerance * reference)
        keep = valid & (np.abs(crop - reference) <= band)
        cleaned = self._clean(keep.astype(np.uint8), min(x1 - x0, y1 - y0))
        # Closing may fill only holes without depth: a measured pixel off the band is not it.
        cleaned &= (keep | ~measured).astype(np.uint8)
        mask[y0:y1, x0:x1] = _central_component(cleaned, inner)
        return mask

    @staticmethod
    def _heights(observation: Observation, crop: np.ndarray, x0: int, y0: int) -> np.ndarray:
        """World height above the floor of each pixel of ``crop`` (any value where invalid)."""
        rows, cols = np.indices(crop.shape)
        points = pixel_points_world(
            np.nan_to_num(crop, nan=0.0, posinf=0.0).ravel(), (rows + y0).ravel(),
            (cols + x0).ravel(), observation.intrinsics, observation_camera_to_world(observation),
        )
        return points[:, 2].reshape(crop.shape)

    def _clean(self, keep: np.ndarray, side: int) -> np.ndarray:
        """Open (drops specks and thin bridges to the background), then close (fills holes
        left by depth dropouts); an opening that would erase a thin object is skipped.
        Returns uint8 0/1, which OpenCV's connected components take."""
        size = max(1, min(self.kernel, side // 8)) | 1
        if size < 3:
            return keep
        disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
        opened = cv2.morphologyEx(keep, cv2.MORPH_OPEN, disc)
        if opened.any():
            keep = opened
        return cv2.morphologyEx(keep, cv2.MORPH_CLOSE, disc)


def _central_component(keep: np.ndarray, inner: tuple[slice, slice]) -> np.ndarray:
    """The 8-connected component of ``keep`` under the box's centre pixel; else the one with
    the most pixels in ``inner`` (a chair's centre may be the floor between its legs); else
    the largest. All False when ``keep`` is empty."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(keep, connectivity=8)
    if count <= 1:
        return np.zeros(keep.shape, dtype=bool)
    best = int(labels[keep.shape[0] // 2, keep.shape[1] // 2])
    if best == 0:
        hits = np.bincount(labels[inner].ravel(), minlength=count)
        hits[0] = 0
        best = int(np.argmax(hits)) if hits.max() > 0 else 1 + int(
            np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return labels == best


def _import_mobile_sam():
    """torch and the ``mobile_sam`` package, or an ImportError that says how to get them.

    The packaged MobileSAM imports timm's deprecated module paths and re-registers timm's
    TinyViT models; those warnings say nothing about our use, so they are silenced here.
    """
    try:
        import torch
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", (FutureWarning, UserWarning))
            import mobile_sam
    except ImportError as exc:
        raise MissingExtraError(
            f"the MobileSAM segmenter needs the 'mobilesam' extra ({exc.name} is missing): "
            "pip install 'effinav[mobilesam]' (or use --segmenter depth, which needs no weights)"
        ) from exc
    return torch, mobile_sam


class MobileSAMSegmenter(Segmenter):
    """MobileSAM (the ``vit_t`` model) prompted with the detector's box.

    The image embedding is the expensive part, so it is computed once per RGB frame (told apart
    by a digest of its pixels) and reused for every box asked about the same frame.
    """

    def __init__(self, weights_path: str | Path | None = None, device: str | None = None):
        """``weights_path`` is MobileSAM's ``mobile_sam.pt`` (default
        ``~/.cache/effinav/mobile_sam.pt``); ``device`` None picks ``cuda`` when available."""
        path = Path(weights_path or DEFAULT_MOBILE_SAM_WEIGHTS).expanduser()
        if not path.is_file():
            raise FileNotFoundError(
                f"MobileSAM weights not found at {path}: download mobile_sam.pt from the "
                "MobileSAM project (github.com/ChaoningZhang/MobileSAM, weights/mobile_sam.pt) "
                f"and put it at {DEFAULT_MOBILE_SAM_WEIGHTS} or pass --segmenter "
                "mobilesam:PATH/mobile_sam.pt; effinav cannot download it"
            )
        torch, mobile_sam = _import_mobile_sam()
        self.weights_path = path
        self.device = device or ("cuda" if torch.cuda.is_available() else "cpu")
        model = mobile_sam.sam_model_registry["vit_t"]()
        try:
            state = torch.load(path, map_location="cpu", weights_only=True)
            model.load_state_dict(state)
        except Exception as exc:  # a truncated download, an HTML page, another model's file
            raise ValueError(f"{path} is not a MobileSAM vit_t checkpoint: {exc}") from exc
        model.to(self.device).eval()
        self._torch = torch
        self._predictor = mobile_sam.SamPredictor(model)
        self._image_key: bytes | None = None

    def __repr__(self) -> str:
        path = str(self.weights_path)
        return f"{type(self).__name__}(weights_path={path!r}, device={self.device!r})"

    def segment(self, observation: Observation, box: Box) -> np.ndarray:
        rgb = observation.rgb
        height, width = rgb.shape[:2]
        x0, y0, x1, y1 = box_pixels(box, width, height)
        if x1 <= x0 or y1 <= y0:
            return np.zeros((height, width), dtype=bool)
        with self._torch.inference_mode():
            key = _fingerprint(rgb)
            if key != self._image_key:
                self._predictor.set_image(np.ascontiguousarray(rgb))
                self._image_key = key
            masks, _, _ = self._predictor.predict(
                box=np.array([x0, y0, x1, y1], dtype=np.float32), multimask_output=False
            )
        return np.asarray(masks[0], dtype=bool)


def _fingerprint(rgb: np.ndarray) -> bytes:
    """A digest of the frame's pixels: a camera driver may refill the same array in place, so
    the array's identity cannot tell frames apart."""
    return hashlib.blake2b(np.ascontiguousarray(rgb).data, digest_size=16).digest()


SEGMENTER_SPECS = ("depth", "mobilesam[:PATH]")
"""What :func:`make_segmenter` accepts, for help texts and errors."""


def make_segmenter(spec: str | None = None, device: str | None = None) -> Segmenter:
    """The segmenter ``spec`` names: ``depth`` (the default, also for None or "") or
    ``mobilesam[:PATH]`` (PATH to ``mobile_sam.pt``, default ``~/.cache/effinav/mobile_sam.pt``).
    ``device`` goes to MobileSAM."""
    name, arg = parse_segmenter_spec(spec)
    if name == "depth":
        return DepthBoxSegmenter()
    return MobileSAMSegmenter(arg or None, device=device)


def parse_segmenter_spec(spec: str | None) -> tuple[str, str]:
    """``(name, arg)`` of a segmenter spec, or a ValueError for one :func:`make_segmenter`
    does not know. Cheap (nothing is loaded), so a run checks its spec before it starts."""
    name, _, arg = (spec or "depth").partition(":")
    name = name.strip().lower()
    if (name == "depth" and not arg) or name == "mobilesam":
        return name, arg
    raise ValueError(f"unknown segmenter {spec!r}; expected one of {', '.join(SEGMENTER_SPECS)}")
