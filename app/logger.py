"""Turn (observation, action, StepTrace) into Rerun entities, one step at a time.

The entity paths are DESIGN.md's "Rerun conventions" table; `effinav inspect` reads them back,
so a path renamed here must be renamed there. Images that went to the VLM are logged exactly
as sent (JPEG of the same array), never re-rendered.

Map entities live in *map pixel* coordinates: the occupancy image is the grid flipped to
north-up (pixel u = col, v = rows - 1 - row), and the agent, path, frontiers and targets are
converted with the same step's GridSpec, so they overlay the image in one 2-D view even while
the map grows.
"""

from __future__ import annotations

import json
import time

import cv2
import numpy as np
import rerun as rr

from effinav.grid import GridSpec
from effinav.trace import StepTrace
from effinav.types import Action, Observation

MODE_COLOURS = {
    "spin": (120, 120, 255),
    "explore": (80, 200, 120),
    "approach": (255, 170, 0),
    "stop": (220, 60, 60),
    "interrupted": (150, 150, 150),
}
CANDIDATE_COLOURS = [
    (230, 25, 75), (60, 180, 75), (255, 225, 25), (0, 130, 200), (245, 130, 48),
    (145, 30, 180), (70, 240, 240), (240, 50, 230), (210, 245, 60), (250, 190, 212),
]
JPEG_QUALITY = 80


def encode_jpeg(rgb: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".jpg", rgb[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    if not ok:
        raise ValueError("could not JPEG-encode an image")
    return buf.tobytes()


def encode_png(image: np.ndarray) -> bytes:
    if image.ndim == 3:
        image = image[:, :, ::-1]
    ok, buf = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:
        raise ValueError("could not PNG-encode an image")
    return buf.tobytes()


def depth_png(depth: np.ndarray) -> bytes:
    """Lossless to the millimetre: uint16 mm in a PNG (0 stays 'no return')."""
    finite = np.nan_to_num(depth, nan=0.0, posinf=0.0, neginf=0.0)
    mm = np.clip(np.rint(finite * 1000.0), 0, 65535).astype(np.uint16)
    ok, buf = cv2.imencode(".png", mm, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:
        raise ValueError("could not PNG-encode a depth image")
    return buf.tobytes()


def map_image(layers) -> np.ndarray:
    """North-up RGB of the agent map: unknown mid grey, explored light grey, free white,
    obstacles near black."""
    obstacle, free, explored = layers.obstacle, layers.free, layers.explored
    img = np.full(obstacle.shape + (3,), 128, np.uint8)
    img[explored] = (200, 200, 200)
    img[free] = (245, 245, 245)
    img[obstacle] = (30, 30, 30)
    return img[::-1]


def to_map_pixels(spec: GridSpec, xy: np.ndarray) -> np.ndarray:
    """World (x, y) -> map-image pixel (u, v) for the north-up image of ``spec``."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    u = (xy[:, 0] - spec.origin_x) / spec.resolution
    v = spec.rows - (xy[:, 1] - spec.origin_y) / spec.resolution
    return np.stack([u, v], axis=1)


class EpisodeLogger:
    """Logs one episode into a RecordingStream. ``close`` flushes it."""

    def __init__(self, stream: rr.RecordingStream, category_names: list[str] | None = None):
        self.rec = stream
        self.category_names = category_names
        self._last_mode: str | None = None
        self._path_length = 0.0
        self._last_pose = None

    # -- static ---------------------------------------------------------------------------
    def log_static(self, description: str, observation: Observation, info: dict) -> None:
        """Episode description (markdown), intrinsics and annotation contexts."""
        rec = self.rec
        rec.log("description", rr.TextDocument(description, media_type="text/markdown"),
                static=True)
        rec.log("episode/info", rr.TextDocument(json.dumps(info, indent=2, default=str)),
                static=True)
        k = observation.intrinsics
        rec.log("camera", rr.Pinhole(image_from_camera=k.matrix(), width=k.width,
                                     height=k.height), static=True)
        rec.log("camera/candidates", rr.AnnotationContext(
            [(0, "none", (0, 0, 0, 0))]
            + [(i, f"candidate {i}", CANDIDATE_COLOURS[(i - 1) % len(CANDIDATE_COLOURS)])
               for i in range(1, 64)]), static=True)
        if self.category_names:
            from effinav.sim.categories import category_color

            rec.log("camera/semantic", rr.AnnotationContext(
                [(i, name, category_color(name)) for i, name in enumerate(self.category_names)]
            ), static=True)
        rec.log("agent/mode", rr.StateConfiguration(
            values=list(MODE_COLOURS), labels=list(MODE_COLOURS),
            colors=[c + (255,) for c in MODE_COLOURS.values()]), static=True)

    # -- per step -------------------------------------------------------------------------
    def log_step(
        self, step: int, observation: Observation, action: Action | None,
        trace: StepTrace | None, metrics: dict[str, float] | None = None,
    ) -> float:
        """Log one step; returns the milliseconds it took (for the step-time metric)."""
        t0 = time.perf_counter()
        rec = self.rec
        rec.set_time("step", sequence=step)
        rec.set_time("sim_time", duration=float(observation.timestamp))
        rec.log("camera/rgb", rr.EncodedImage(contents=encode_jpeg(observation.rgb),
                                              media_type="image/jpeg"))
        rec.log("camera/depth", rr.EncodedDepthImage(depth_png(observation.depth),
                                                     media_type="image/png", meter=1000.0))
        if observation.semantic is not None and self.category_names:
            rec.log("camera/semantic", rr.SegmentationImage(
                np.where(observation.semantic < 0, 0, observation.semantic).astype(np.uint16)))
        pose = observation.pose
        if self._last_pose is not None:
            self._path_length += float(np.hypot(pose.x - self._last_pose.x,
                                                pose.y - self._last_pose.y))
        self._last_pose = pose
        if trace is not None:
            self._log_trace(trace, observation)
        if action is not None:
            rec.log("agent/action", rr.TextLog(action.name.lower(), level="INFO"))
        if observation.collided:
            rec.log("log", rr.TextLog("collision: the last move was blocked", level="WARN"))
        values = {"path_length": self._path_length}
        values.update(metrics or {})
        if trace is not None:
            for ex in trace.exchanges:
                values["vlm_latency_ms"] = 1000.0 * float(getattr(ex, "latency_s", 0.0) or 0.0)
        for name, value in values.items():
            if value is not None and np.isfinite(value):
                rec.log(f"metrics/{name}", rr.Scalars(float(value)))
        elapsed = (time.perf_counter() - t0) * 1000.0
        return elapsed

    def _log_trace(self, trace: StepTrace, observation: Observation) -> None:
        rec = self.rec
        if trace.mode != self._last_mode:
            rec.log("agent/mode", rr.StateChange(state=trace.mode))
            rec.log("log", rr.TextLog(f"mode -> {trace.mode}: {trace.reason}", level="INFO"))
            self._last_mode = trace.mode
        rec.log("agent/reason", rr.TextDocument(trace.reason or ""))
        for event in trace.events:
            rec.log("log", rr.TextLog(f"[{event.kind}] {event.message}", level=event.level))
        if trace.candidates is not None:
            rec.log("camera/candidates", rr.SegmentationImage(trace.candidates.astype(np.uint16)))
            if trace.candidate_centres:
                rec.log("camera/candidates/labels", rr.Points2D(
                    np.asarray(trace.candidate_centres, dtype=np.float32),
                    labels=[str(i) for i in trace.candidate_ids],
                    class_ids=trace.candidate_ids, radii=4.0))
        if trace.detections:
            rec.log("camera/detections", rr.Boxes2D(
                array=np.asarray([d.box for d in trace.detections], dtype=np.float32),
                array_format=rr.Box2DFormat.XYXY,
                labels=[f"{d.label} {d.score:.2f}" for d in trace.detections]))
        if trace.goal_mask is not None:
            rec.log("camera/goal_mask", rr.SegmentationImage(trace.goal_mask.astype(np.uint8)))
        for ex in trace.exchanges:
            self._log_exchange(ex)
        if trace.map is not None:
            self._log_map(trace, observation)

    def _log_exchange(self, ex) -> None:
        module = getattr(ex, "module", "vlm")
        base = f"vlm/{module}"
        images = getattr(ex, "images", None) or []
        if images:
            self.rec.log(f"{base}/image", rr.EncodedImage(contents=encode_jpeg(images[0]),
                                                          media_type="image/jpeg"))
        self.rec.log(f"{base}/prompt", rr.TextDocument(str(getattr(ex, "prompt", ""))))
        record = exchange_record(ex)
        self.rec.log(f"{base}/answer", rr.TextDocument(json.dumps(record, indent=2)))
        level = "INFO" if record.get("accepted") is not False else "WARN"
        self.rec.log("log", rr.TextLog(
            f"vlm {module}: {record.get('parsed')!r} accepted={record.get('accepted')} "
            f"({record.get('latency_s', 0.0):.2f}s, retries={record.get('retries', 0)})",
            level=level))

    def _log_map(self, trace: StepTrace, observation: Observation) -> None:
        rec = self.rec
        spec = trace.map.spec
        rec.log("map/occupancy", rr.EncodedImage(contents=encode_png(map_image(trace.map)),
                                                 media_type="image/png", draw_order=0.0))
        rec.log("map/explored", rr.Scalars(float(trace.map.explored.sum()) * spec.resolution**2))
        pose = observation.pose
        agent_px = to_map_pixels(spec, [[pose.x, pose.y]])
        heading = np.array([[np.cos(pose.yaw), -np.sin(pose.yaw)]]) * 8.0
        rec.log("map/agent", rr.Points2D(agent_px, radii=3.0, colors=(0, 90, 255),
                                         draw_order=10.0))
        rec.log("map/agent/heading", rr.Arrows2D(origins=agent_px, vectors=heading,
                                                 colors=(0, 90, 255), draw_order=10.0))
        if trace.frontiers is not None and len(trace.frontiers):
            rec.log("map/frontiers", rr.Points2D(to_map_pixels(spec, trace.frontiers), radii=1.5,
                                                 colors=(160, 32, 240), draw_order=5.0))
        else:
            rec.log("map/frontiers", rr.Clear(recursive=False))
        if trace.path is not None and len(trace.path) > 1:
            rec.log("map/path", rr.LineStrips2D([to_map_pixels(spec, trace.path)],
                                                colors=(255, 60, 60), draw_order=8.0))
        else:
            rec.log("map/path", rr.Clear(recursive=False))
        if trace.destination is not None:
            rec.log("map/destination", rr.Points2D(to_map_pixels(spec, [trace.destination]),
                                                   radii=3.0, colors=(255, 140, 0),
                                                   draw_order=9.0))
        if trace.goal_xy is not None:
            rec.log("map/goal", rr.Points2D(to_map_pixels(spec, [trace.goal_xy]), radii=4.0,
                                            colors=(0, 200, 0), draw_order=9.0))

    def log_outcome(self, outcome: dict) -> None:
        """The episode result, as a static document `effinav inspect` reads back."""
        self.rec.log("episode/outcome", rr.TextDocument(json.dumps(outcome, indent=2)),
                     static=True)
        level = "INFO" if outcome.get("success") else "WARN"
        self.rec.log("log", rr.TextLog(f"episode ended: {json.dumps(outcome)}", level=level))

    def close(self) -> None:
        self.rec.flush()


def exchange_record(ex) -> dict:
    """The JSON-ready fields of a VQA exchange (no images: those go to their own entity)."""
    fields = ("module", "raw_answer", "summary_prompt", "summary_answer", "parsed", "accepted",
              "reason", "retries", "latency_s", "error", "candidate")
    record = {}
    for name in fields:
        if hasattr(ex, name):
            value = getattr(ex, name)
            record[name] = value if isinstance(value, (str, int, float, bool, type(None))) \
                else str(value)
    return record
