"""Azure Kinect RGB-D through pyk4a: a live device or a recorded ``.mkv``, as aligned frames.

The agent wants what the simulator gives: an RGB image, a depth image of the same size in
metres along the optical axis, and one pinhole camera for both. The Kinect gives neither
directly: its colour and depth cameras are separate, distorted lenses, and pyk4a's own
depth-to-colour transform needs OpenGL and returns None on a headless machine. So the
registration is done here in numpy from the device calibration:

1. every depth pixel is unprojected once (at open) to a unit-depth ray through the depth
   camera's distortion model (pixels where the model does not invert are dropped);
2. per frame, rays x depth give points, the depth->colour extrinsics move them into the colour
   camera, and they are projected with the *undistorted* colour intrinsics at the output size;
3. a z-buffer keeps the nearest point per output pixel.

The colour image is undistorted (and resized) to those same intrinsics, so the Observation's
pinhole model is exact for both images. Default output: the 1280 x 720 colour stream at
640 x 360, intrinsics scaled from the calibration.

pyk4a is imported lazily, so the rest of effinav installs without the Azure Kinect SDK. It
needs numpy < 2, so it lives in its own venv (``scripts/setup-kinect-venv.sh``) and the main
one reaches it through :mod:`effinav.robots.kinect_bridge`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from effinav.optional import DeviceUnavailableError, MissingExtraError
from effinav.types import CameraIntrinsics

MISSING_EXTRA = (
    "the Azure Kinect needs pyk4a-bundle, which imports only with numpy < 2: run "
    "scripts/setup-kinect-venv.sh (it makes .venv-kinect from scripts/kinect-requirements.txt)"
)


def import_pyk4a():
    """pyk4a, or an ImportError naming the extra to install (it is never a core dependency)."""
    try:
        import pyk4a
    except ImportError as exc:  # also raised when pyk4a is present but numpy is 2.x
        raise MissingExtraError(f"{MISSING_EXTRA} ({exc})") from exc
    return pyk4a


@dataclass
class KinectConfig:
    """How frames are produced from the Kinect's streams."""

    width: int = 640
    """Output width in pixels; the colour stream is resized to it (720p -> 640 x 360)."""
    height: int = 360
    """Output height in pixels; keep the colour stream's aspect ratio."""
    min_depth: float = 0.25
    """Depth readings nearer than this (metres) are dropped: the NFOV mode starts at 0.25 m."""
    max_depth: float = 10.0
    """Depth readings farther than this (metres) are dropped as no return."""
    device_id: int = 0
    """Which attached Kinect to open (live only)."""


@dataclass(frozen=True)
class KinectCalibration:
    """What registration needs from the device calibration, in OpenCV conventions.

    Distortion vectors are OpenCV's rational model ``[k1, k2, p1, p2, k3, k4, k5, k6]`` (the
    Kinect's Brown-Conrady model is that), the extrinsics map depth-camera points (metres)
    into the colour camera: ``p_colour = rotation @ p_depth + translation``.
    """

    depth_matrix: np.ndarray
    depth_distortion: np.ndarray
    depth_size: tuple[int, int]
    """(width, height) of the depth image in the recorded depth mode."""
    colour_matrix: np.ndarray
    colour_distortion: np.ndarray
    colour_size: tuple[int, int]
    """(width, height) of the colour image in the recorded colour resolution."""
    rotation: np.ndarray
    translation: np.ndarray

    @classmethod
    def from_pyk4a(cls, calibration, depth_size: tuple[int, int],
                   colour_size: tuple[int, int]) -> KinectCalibration:
        """Read a ``pyk4a.Calibration`` (already specific to the depth mode and resolution)."""
        from pyk4a import CalibrationType

        rotation, translation = calibration.get_extrinsic_parameters(
            CalibrationType.DEPTH, CalibrationType.COLOR)
        return cls(
            depth_matrix=np.asarray(calibration.get_camera_matrix(CalibrationType.DEPTH), float),
            depth_distortion=np.asarray(
                calibration.get_distortion_coefficients(CalibrationType.DEPTH), float),
            depth_size=tuple(depth_size),
            colour_matrix=np.asarray(calibration.get_camera_matrix(CalibrationType.COLOR), float),
            colour_distortion=np.asarray(
                calibration.get_distortion_coefficients(CalibrationType.COLOR), float),
            colour_size=tuple(colour_size),
            rotation=np.asarray(rotation, float).reshape(3, 3),
            translation=np.asarray(translation, float).reshape(3),  # pyk4a gives metres
        )

    def depth_intrinsics(self) -> CameraIntrinsics:
        k = self.depth_matrix
        return CameraIntrinsics(self.depth_size[0], self.depth_size[1], k[0, 0], k[1, 1],
                                k[0, 2], k[1, 2])

    def colour_intrinsics(self) -> CameraIntrinsics:
        k = self.colour_matrix
        return CameraIntrinsics(self.colour_size[0], self.colour_size[1], k[0, 0], k[1, 1],
                                k[0, 2], k[1, 2])


class DepthRegistration:
    """Depth registered to an undistorted, resized colour image, from a KinectCalibration.

    Everything that does not change per frame (rays, undistortion maps) is computed here once;
    ``depth`` and ``colour`` then cost a few milliseconds a frame.
    """

    def __init__(self, calibration: KinectCalibration, config: KinectConfig | None = None):
        self.calibration = calibration
        self.config = config or KinectConfig()
        self.intrinsics = calibration.colour_intrinsics().scaled(self.config.width,
                                                                 self.config.height)
        """The pinhole camera of both output images."""
        rays, self._ray_valid = _depth_rays(calibration)
        self._colour_rays = np.ascontiguousarray((rays @ calibration.rotation.T).T,
                                                 dtype=np.float32)
        """Each depth pixel's unit-depth ray rotated into the colour camera, one row per axis:
        a point is then ``ray * depth + translation``, three multiply-adds a pixel."""
        size = (self.config.width, self.config.height)
        k_out = self.intrinsics.matrix()
        self._map_x, self._map_y = cv2.initUndistortRectifyMap(
            k_out, calibration.colour_distortion, None, k_out, size, cv2.CV_32FC1)

    def colour(self, rgb: np.ndarray) -> np.ndarray:
        """The colour image resized to the output size and undistorted to ``intrinsics``.
        Resizing first (area filter) then undistorting keeps it cheap and alias-free; the
        distortion coefficients are in normalised coordinates, so they survive the resize."""
        size = (self.config.width, self.config.height)
        small = rgb if rgb.shape[1::-1] == size else cv2.resize(rgb, size,
                                                                interpolation=cv2.INTER_AREA)
        return cv2.remap(small, self._map_x, self._map_y, cv2.INTER_LINEAR)

    def depth(self, depth_mm: np.ndarray) -> np.ndarray:
        """float32 H x W metres along the colour camera's optical axis, 0 = no return."""
        want = self.calibration.depth_size[::-1]
        if depth_mm.shape != want:
            raise ValueError(f"depth image {depth_mm.shape} does not match the calibration's "
                             f"{want} (height, width)")
        metres = depth_mm.reshape(-1).astype(np.float32) * np.float32(0.001)
        keep = np.flatnonzero(self._ray_valid & (metres >= self.config.min_depth)
                              & (metres <= self.config.max_depth))
        d = metres[keep]
        t = self.calibration.translation
        x = self._colour_rays[0][keep] * d + np.float32(t[0])
        y = self._colour_rays[1][keep] * d + np.float32(t[1])
        z = self._colour_rays[2][keep] * d + np.float32(t[2])
        front = z > 1e-3
        x, y, z = x[front], y[front], z[front]
        k = self.intrinsics
        u = np.rint(x / z * np.float32(k.fx) + np.float32(k.cx)).astype(np.int64)
        v = np.rint(y / z * np.float32(k.fy) + np.float32(k.cy)).astype(np.int64)
        inside = (u >= 0) & (u < k.width) & (v >= 0) & (v < k.height)
        return zbuffer(v[inside] * k.width + u[inside], z[inside], k.height, k.width)


def zbuffer(index: np.ndarray, z: np.ndarray, height: int, width: int) -> np.ndarray:
    """The nearest ``z`` per flat pixel ``index`` (0 where nothing landed). ``np.minimum.at``
    is deterministic where several points hit one pixel (unlike fancy-index writes, whose
    winner is unspecified) and about 1 ms for a 640 x 576 depth image, against 150 ms for a
    lexsort by (pixel, depth)."""
    out = np.full(height * width, np.inf, np.float32)
    np.minimum.at(out, index, z.astype(np.float32, copy=False))
    out[np.isinf(out)] = 0.0
    return out.reshape(height, width)


def _depth_rays(calibration: KinectCalibration) -> tuple[np.ndarray, np.ndarray]:
    """Per depth pixel, the point at unit depth (x, y, 1) in the depth camera (float64 N x 3),
    and whether the distortion model inverts there: the Kinect's wide rational model does not
    converge near the corners, so a ray whose reprojection misses its pixel by over half a
    pixel is dropped instead of putting points in the wrong place."""
    width, height = calibration.depth_size
    uu, vv = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    pixels = np.stack([uu.ravel(), vv.ravel()], axis=1).reshape(-1, 1, 2)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-9)
    if hasattr(cv2, "undistortPointsIter"):  # OpenCV 4 (the Kinect venv's)
        normal = cv2.undistortPointsIter(pixels, calibration.depth_matrix,
                                         calibration.depth_distortion, None, None, criteria)
    else:  # OpenCV 5 folded the iteration criteria into undistortPoints
        normal = cv2.undistortPoints(pixels, calibration.depth_matrix,
                                     calibration.depth_distortion, criteria=criteria)
    normal = normal.reshape(-1, 2)
    rays = np.concatenate([normal, np.ones((normal.shape[0], 1))], axis=1)
    back, _ = cv2.projectPoints(rays.reshape(-1, 1, 3), np.zeros(3), np.zeros(3),
                                calibration.depth_matrix, calibration.depth_distortion)
    error = np.linalg.norm(back.reshape(-1, 2) - pixels.reshape(-1, 2), axis=1)
    valid = np.isfinite(error) & (error < 0.5)
    return rays, valid


@dataclass
class KinectFrame:
    """One registered capture: colour and depth share ``intrinsics``."""

    rgb: np.ndarray
    """uint8 H x W x 3, RGB."""
    depth: np.ndarray
    """float32 H x W metres, 0 = no return."""
    intrinsics: CameraIntrinsics
    timestamp: float
    """Device time of the depth image, seconds (playback: since the clip started)."""


def decode_colour(colour: np.ndarray, image_format) -> np.ndarray:
    """RGB from a pyk4a colour buffer: MJPG bytes are JPEG-decoded, BGRA32 reordered. Other
    formats (NV12, YUY2) are refused: record or stream with MJPG or BGRA32."""
    name = getattr(image_format, "name", str(image_format))
    if name == "COLOR_MJPG":
        bgr = cv2.imdecode(np.frombuffer(colour, np.uint8), cv2.IMREAD_COLOR)
        if bgr is None:
            raise ValueError("could not decode an MJPG colour frame")
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    if name == "COLOR_BGRA32":
        return cv2.cvtColor(colour, cv2.COLOR_BGRA2RGB)
    raise ValueError(f"unsupported Kinect colour format {name}; use MJPG or BGRA32")


class _KinectSource:
    """What playback and the live device share: turning captures into KinectFrames."""

    def __init__(self, config: KinectConfig | None):
        self.config = config or KinectConfig()
        self.registration: DepthRegistration | None = None
        self._colour_format = None

    @property
    def intrinsics(self) -> CameraIntrinsics:
        if self.registration is None:
            raise RuntimeError("open the Kinect source first")
        return self.registration.intrinsics

    def _setup(self, pyk4a_calibration, colour_format, depth_size, colour_size) -> None:
        calibration = KinectCalibration.from_pyk4a(pyk4a_calibration, depth_size, colour_size)
        self.registration = DepthRegistration(calibration, self.config)
        self._colour_format = colour_format

    def _frame(self, capture, time_origin_usec: int = 0) -> KinectFrame | None:
        """A frame from a capture, or None when it lacks colour or depth (the device drops
        one of them now and then; recordings start with such captures)."""
        colour, depth = capture.color, capture.depth
        if colour is None or depth is None or colour.size == 0 or depth.size == 0:
            return None
        assert self.registration is not None
        rgb = decode_colour(colour, self._colour_format)
        return KinectFrame(
            rgb=self.registration.colour(rgb), depth=self.registration.depth(depth),
            intrinsics=self.registration.intrinsics,
            timestamp=(capture.depth_timestamp_usec - time_origin_usec) * 1e-6,
        )

    def __enter__(self):
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def open(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def close(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError


_COLOUR_SIZES = {"RES_720P": (1280, 720), "RES_1080P": (1920, 1080), "RES_1440P": (2560, 1440),
                 "RES_1536P": (2048, 1536), "RES_2160P": (3840, 2160), "RES_3072P": (4096, 3072)}
_DEPTH_SIZES = {"NFOV_2X2BINNED": (320, 288), "NFOV_UNBINNED": (640, 576),
                "WFOV_2X2BINNED": (512, 512), "WFOV_UNBINNED": (1024, 1024)}


def _sizes(depth_mode, colour_resolution) -> tuple[tuple[int, int], tuple[int, int]]:
    try:
        return _DEPTH_SIZES[depth_mode.name], _COLOUR_SIZES[colour_resolution.name]
    except KeyError as exc:
        raise ValueError(f"the Kinect needs both colour and depth streams, got depth "
                         f"{depth_mode.name} and colour {colour_resolution.name}") from exc


class KinectPlayback(_KinectSource):
    """Frames of a recorded ``.mkv`` (k4arecorder or pyk4a), in order; ``read`` returns None at
    the end of the clip."""

    def __init__(self, path: str | Path, config: KinectConfig | None = None):
        super().__init__(config)
        self.path = Path(path)
        self._playback = None
        self._origin_usec = 0

    def open(self) -> None:
        if not self.path.is_file():
            raise FileNotFoundError(f"Kinect recording {self.path} does not exist")
        pyk4a = import_pyk4a()
        playback = pyk4a.PyK4APlayback(self.path)
        try:  # pyk4a's errors for a file that is no recording are K4A or JSON errors
            playback.open()
            conf = playback.configuration
            calibration = playback.calibration
        except Exception as exc:  # noqa: BLE001 - any of them means the same to the user
            raise ValueError(f"{self.path} is not a readable Azure Kinect recording "
                             f"({type(exc).__name__}: {exc})") from None
        self._playback = playback
        depth_size, colour_size = _sizes(conf["depth_mode"], conf["color_resolution"])
        self._setup(calibration, conf["color_format"], depth_size, colour_size)
        self._origin_usec = int(conf["start_timestamp_offset_usec"])

    def read(self) -> KinectFrame | None:
        """The next frame with both colour and depth, or None when the clip is over."""
        if self._playback is None:
            raise RuntimeError("open the playback first")
        while True:
            try:
                capture = self._playback.get_next_capture()
            except EOFError:
                return None
            frame = self._frame(capture, self._origin_usec)
            if frame is not None:
                return frame

    def close(self) -> None:
        if self._playback is not None:
            self._playback.close()
            self._playback = None


class KinectDevice(_KinectSource):
    """A live Azure Kinect: colour 720p MJPG, NFOV unbinned depth, synchronised captures.
    Not exercised by the tests (no device there); it shares every conversion with playback."""

    def __init__(self, config: KinectConfig | None = None, fps: int = 15):
        super().__init__(config)
        self.fps = fps
        self._device = None

    def open(self) -> None:
        pyk4a = import_pyk4a()
        fps = {5: pyk4a.FPS.FPS_5, 15: pyk4a.FPS.FPS_15, 30: pyk4a.FPS.FPS_30}[self.fps]
        device = pyk4a.PyK4A(pyk4a.Config(
            color_resolution=pyk4a.ColorResolution.RES_720P,
            color_format=pyk4a.ImageFormat.COLOR_MJPG,
            depth_mode=pyk4a.DepthMode.NFOV_UNBINNED, camera_fps=fps,
            synchronized_images_only=True,
        ), device_id=self.config.device_id)
        try:
            device.start()
        except pyk4a.K4AException as exc:  # pyk4a's says nothing: an empty message
            detail = f": {exc}" if str(exc) else ""
            raise DeviceUnavailableError(
                f"no Azure Kinect could be opened (device {self.config.device_id}): is it on "
                "USB 3 with its power supply, and not held by another program (k4aviewer, "
                f"another run)? ({type(exc).__name__}{detail})") from None
        self._device = device
        depth_size, colour_size = _sizes(pyk4a.DepthMode.NFOV_UNBINNED,
                                         pyk4a.ColorResolution.RES_720P)
        self._setup(device.calibration, pyk4a.ImageFormat.COLOR_MJPG, depth_size, colour_size)

    def read(self, timeout_ms: int = 2000) -> KinectFrame:
        """The latest synchronised frame (TimeoutError if none comes within ``timeout_ms``)."""
        if self._device is None:
            raise RuntimeError("open the device first")
        for _ in range(10):
            frame = self._frame(self._device.get_capture(timeout=timeout_ms))
            if frame is not None:
                return frame
        raise TimeoutError("the Kinect gave no capture with both colour and depth")

    def close(self) -> None:
        if self._device is not None:
            self._device.stop()
            self._device = None
