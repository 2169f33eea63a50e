"""The Azure Kinect from an interpreter that cannot import pyk4a: a worker process bridge.

pyk4a-bundle (the one wheel that ships the Azure Kinect SDK) imports only with numpy < 2,
while the project's rerun-sdk needs numpy >= 2: they cannot share one virtualenv. So the
Kinect lives in its own venv (``.venv-kinect``, made by ``scripts/setup-kinect-venv.sh``) and
this module runs :mod:`effinav.robots.kinect_worker` there, reading registered frames over a
pipe. Frames cross as raw bytes behind a JSON header (not pickles, which would tie the two
numpy versions together); a 640 x 360 frame is 1.6 MB, about a millisecond through a pipe.

``open_kinect`` hides the choice: in-process where pyk4a imports, the bridge otherwise.
"""

from __future__ import annotations

import json
import os
import subprocess
from dataclasses import asdict
from pathlib import Path

import numpy as np

from effinav.optional import DeviceUnavailableError, MissingExtraError
from effinav.robots.kinect import MISSING_EXTRA, KinectConfig, KinectFrame
from effinav.types import CameraIntrinsics

PROJECT_ROOT = Path(__file__).resolve().parents[2]
KINECT_PYTHON_ENV = "EFFINAV_KINECT_PYTHON"
"""Environment variable naming the interpreter that has pyk4a (default .venv-kinect's)."""


def kinect_python() -> Path | None:
    """The interpreter of the Kinect venv: $EFFINAV_KINECT_PYTHON, else .venv-kinect beside
    the project; None when neither exists."""
    named = os.environ.get(KINECT_PYTHON_ENV)
    candidate = Path(named) if named else PROJECT_ROOT / ".venv-kinect" / "bin" / "python"
    return candidate if candidate.exists() else None


def pyk4a_in_process() -> bool:
    """Whether this interpreter can import pyk4a itself."""
    try:
        import pyk4a  # noqa: F401
    except ImportError:
        return False
    return True


def open_kinect(recording: str | Path | None = None, config: KinectConfig | None = None):
    """An opened Kinect source (``read()``, ``intrinsics``, ``close()``): a recording when
    ``recording`` is given, else the live device; in-process or through the bridge."""
    config = config or KinectConfig()
    if recording is not None and not Path(recording).is_file():
        raise FileNotFoundError(f"Kinect recording {recording} does not exist")
    if pyk4a_in_process():
        from effinav.robots.kinect import KinectDevice, KinectPlayback

        source = KinectPlayback(recording, config) if recording else KinectDevice(config)
    else:
        source = KinectBridge(recording, config)
    source.open()
    return source


class KinectBridge:
    """A Kinect source served by a worker process in the Kinect venv."""

    def __init__(self, recording: str | Path | None, config: KinectConfig | None = None,
                 python: str | Path | None = None):
        self.recording = Path(recording) if recording is not None else None
        self.config = config or KinectConfig()
        self.python = Path(python) if python else kinect_python()
        self.info: dict = {}
        """The worker's hello: output and depth-camera intrinsics, stream configuration."""
        self._process: subprocess.Popen | None = None

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return CameraIntrinsics(**self.info["intrinsics"])

    def open(self) -> None:
        if self.python is None:
            raise MissingExtraError(f"{MISSING_EXTRA}; or point ${KINECT_PYTHON_ENV} at a "
                                    "Python that has pyk4a")
        command = [str(self.python), "-m", "effinav.robots.kinect_worker",
                   "--config", json.dumps(asdict(self.config))]
        if self.recording is not None:
            command += ["--recording", str(self.recording)]
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            [str(PROJECT_ROOT), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))
        # The Kinect SDK logs its errors to stdout, which carries this bridge's headers and
        # frames: one log line (a recording it cannot parse, a dropped frame) would be read
        # as a header. Off; the worker's own errors still come back as error headers.
        env["K4A_ENABLE_LOG_TO_STDOUT"] = "0"
        self._process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                         stderr=subprocess.PIPE, env=env)
        try:
            self.info = self._header("hello")
        except BaseException:
            self.close()  # a recording it cannot open: the worker is not left behind
            raise

    def read(self) -> KinectFrame | None:
        """The next frame, or None when a recording is over."""
        if self._process is None:
            raise RuntimeError("open the Kinect bridge first")
        self._send("next")
        header = self._header("frame", "end")
        if header["kind"] == "end":
            return None
        h, w = header["height"], header["width"]
        rgb = np.frombuffer(self._exactly(h * w * 3), np.uint8).reshape(h, w, 3)
        depth = np.frombuffer(self._exactly(h * w * 4), "<f4").reshape(h, w)
        return KinectFrame(rgb=rgb.copy(), depth=depth.astype(np.float32),
                           intrinsics=CameraIntrinsics(**header["intrinsics"]),
                           timestamp=float(header["timestamp"]))

    def close(self) -> None:
        process, self._process = self._process, None
        if process is None:
            return
        try:
            self._send_to(process, "quit")
            process.wait(timeout=5)
        except (OSError, subprocess.TimeoutExpired):
            process.kill()
            process.wait()
        for stream in (process.stdin, process.stdout, process.stderr):
            if stream is not None:
                stream.close()

    def __enter__(self) -> KinectBridge:
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _send(self, command: str) -> None:
        assert self._process is not None
        self._send_to(self._process, command)

    @staticmethod
    def _send_to(process: subprocess.Popen, command: str) -> None:
        assert process.stdin is not None
        process.stdin.write(command.encode() + b"\n")
        process.stdin.flush()

    def _header(self, *kinds: str) -> dict:
        assert self._process is not None and self._process.stdout is not None
        line = self._process.stdout.readline()
        if not line:
            raise RuntimeError(f"the Kinect worker ({self.python}) stopped: {self._stderr()}")
        header = json.loads(line)
        if header.get("kind") == "error":
            raise _worker_error(header)
        if header.get("kind") not in kinds:
            raise RuntimeError(f"the Kinect worker sent {header.get('kind')!r}, expected {kinds}")
        return header

    def _exactly(self, size: int) -> bytes:
        assert self._process is not None and self._process.stdout is not None
        data = self._process.stdout.read(size)
        if len(data) != size:
            raise RuntimeError(f"the Kinect worker stopped mid-frame: {self._stderr()}")
        return data

    def _stderr(self) -> str:
        process = self._process
        if process is None or process.stderr is None:
            return ""
        try:
            process.wait(timeout=2)
        except subprocess.TimeoutExpired:
            return "(still running)"
        return process.stderr.read().decode(errors="replace").strip()[-2000:]


def _worker_error(header: dict) -> Exception:
    """The worker's error as the same exception type where it is a user error."""
    kinds = {"FileNotFoundError": FileNotFoundError, "ValueError": ValueError,
             "ImportError": ImportError, "MissingExtraError": MissingExtraError,
             "DeviceUnavailableError": DeviceUnavailableError}
    return kinds.get(header.get("type"), RuntimeError)(header.get("message", "Kinect error"))
