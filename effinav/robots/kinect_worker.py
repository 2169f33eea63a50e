"""The Kinect side of :mod:`effinav.robots.kinect_bridge`, run in the numpy < 2 Kinect venv.

Protocol, one request per line on stdin, replies on stdout: at start a ``hello`` JSON line
(intrinsics of the output and of the depth camera, the stream configuration); ``next`` ->
a ``frame`` JSON line then rgb (uint8 H x W x 3) and depth (little-endian float32 H x W) raw
bytes, or an ``end`` line when a recording is over; ``quit`` -> exit. Any failure is one
``error`` line (type and message), so the parent raises it instead of hanging on a pipe.
It imports only numpy, OpenCV, pyk4a and effinav.robots.kinect (no rerun, no numba).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict

import numpy as np

from effinav.robots.kinect import KinectConfig, KinectDevice, KinectPlayback


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--recording", help=".mkv to play back (default: the live device)")
    parser.add_argument("--config", default="{}", help="KinectConfig fields as JSON")
    args = parser.parse_args(argv)
    out = sys.stdout.buffer
    try:
        config = KinectConfig(**json.loads(args.config))
        source = KinectPlayback(args.recording, config) if args.recording else KinectDevice(
            config)
        source.open()
    except Exception as exc:  # reported to the parent, which raises it
        _reply(out, {"kind": "error", "type": type(exc).__name__, "message": str(exc)})
        return 1
    try:
        registration = source.registration
        _reply(out, {
            "kind": "hello", "intrinsics": asdict(registration.intrinsics),
            "depth_intrinsics": asdict(registration.calibration.depth_intrinsics()),
            "colour_intrinsics": asdict(registration.calibration.colour_intrinsics()),
            "config": asdict(config), "recording": args.recording,
        })
        for line in sys.stdin:
            command = line.strip()
            if command == "quit":
                break
            if command != "next":
                raise ValueError(f"unknown Kinect worker command {command!r}")
            frame = source.read()
            if frame is None:
                _reply(out, {"kind": "end"})
                continue
            height, width = frame.depth.shape
            _reply(out, {"kind": "frame", "height": height, "width": width,
                         "timestamp": frame.timestamp, "intrinsics": asdict(frame.intrinsics)},
                   np.ascontiguousarray(frame.rgb, np.uint8).tobytes(),
                   np.ascontiguousarray(frame.depth, "<f4").tobytes())
    except Exception as exc:
        _reply(out, {"kind": "error", "type": type(exc).__name__, "message": str(exc)})
        return 1
    finally:
        source.close()
    return 0


def _reply(out, header: dict, *payload: bytes) -> None:
    out.write(json.dumps(header, default=float).encode() + b"\n")
    for chunk in payload:
        out.write(chunk)
    out.flush()


if __name__ == "__main__":
    sys.exit(main())
