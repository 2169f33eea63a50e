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

from app.choice_costs import choice_costs
from effinav.grid import GridSpec
from effinav.perception.candidate_views import DIRECTIONS
from effinav.trace import Event, StepTrace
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
NOT_OFFERED = 255
"""Class id of candidate regions dropped before asking: painted grey on ``camera/candidates``,
so the overlay shows only what the VLM was offered in colour."""
NOT_OFFERED_COLOUR = (160, 160, 160)
CAMERA_VIEW = DIRECTIONS[0]
"""The view whose regions ``camera/candidates`` shows; look-around views' regions left out
go to ``agent/not_offered`` only."""
JPEG_QUALITY = 80
MAP_CLASSES = [(0, "unknown", (128, 128, 128)), (1, "explored", (200, 200, 200)),
               (2, "free", (245, 245, 245)), (3, "obstacle", (30, 30, 30)),
               (4, "free, too close to an obstacle for the body", (190, 175, 225)),
               (5, "obstacle marked by a collision", (150, 85, 25)),
               (6, "wall: obstacle seen near the floor and above agent.map.wall_min_height",
                (25, 70, 95))]
"""map/occupancy is a segmentation image of these classes, not an RGB PNG: it costs about
0.2 ms a step instead of 5 (no colouring, no PNG encoding on the agent's thread), the
recording's LZ4 packs it smaller than the PNG was (1.9 against 2.5 KB a step), and hovering a
cell in the viewer names its class. Classes 4 and 5 say why the planner finds no way where the
camera saw one: a doorway narrowed below the body's width plus clearance, or closed by what a
bump marked. Class 6 is what ``agent.stop_in_sight`` will not stop behind."""


def encode_jpeg(rgb: np.ndarray) -> bytes:
    """JPEG of an RGB array. The BGR copy is made by cvtColor: handing OpenCV the reversed
    view ``rgb[:, :, ::-1]`` instead triples the cost (1.5 against 0.5 ms at 640 x 480)."""
    bgr = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR)
    ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    if not ok:
        raise ValueError("could not JPEG-encode an image")
    return buf.tobytes()


DEPTH_PNG_PARAMS = [cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_UP,
                    cv2.IMWRITE_PNG_COMPRESSION, 1]
"""The "up" row predictor and the fastest zlib level: on 640 x 480 sim depth 1.2 ms and 10 KB,
against 3.4 ms and 5 KB for OpenCV's default adaptive filtering and 1.8 ms and 5 KB for Paeth
with run-length coding. Time is the scarcer budget (app/bench_logging.py measures both). RVL was
rejected: it spends at least a nibble per pixel, 150 KB on a frame PNG stores in 10 KB. Depth
with 1 % Gaussian noise costs about 350 KB a frame in any of them: noise does not compress."""


def depth_png(depth: np.ndarray) -> bytes:
    """Lossless to the millimetre: uint16 mm in a PNG (0 stays 'no return')."""
    mm = depth * 1000.0  # one temporary, converted in place (a third faster than chaining)
    np.nan_to_num(mm, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
    np.clip(mm, 0.0, 65535.0, out=mm)
    np.rint(mm, out=mm)
    ok, buf = cv2.imencode(".png", mm.astype(np.uint16), DEPTH_PNG_PARAMS)
    if not ok:
        raise ValueError("could not PNG-encode a depth image")
    return buf.tobytes()


def semantic_ids(semantic: np.ndarray, categories: int) -> np.ndarray:
    """Class ids for camera/semantic: category k is k + 1 and 0 is "none" (-1 in the sim's
    image), in the narrowest type that holds them: a byte per pixel halves what the
    recording's LZ4 has to pack, and these 640 x 480 images are its biggest load."""
    dtype = np.uint8 if categories < 255 else np.uint16
    return (semantic + 1).astype(dtype)


def map_classes(layers) -> np.ndarray:
    """North-up uint8 class image of the agent map (MAP_CLASSES): later layers win."""
    classes = layers.explored.astype(np.uint8)
    classes[layers.free] = 2
    if layers.plannable is not None:
        classes[layers.free & ~layers.plannable] = 4
    classes[layers.obstacle] = 3
    if layers.walls is not None:
        classes[layers.walls] = 6
    if layers.marked is not None:
        classes[layers.obstacle & layers.marked] = 5
    return classes[::-1]


def to_map_pixels(spec: GridSpec, xy: np.ndarray) -> np.ndarray:
    """World (x, y) -> map-image pixel (u, v) for the north-up image of ``spec``."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    u = (xy[:, 0] - spec.origin_x) / spec.resolution
    v = spec.rows - (xy[:, 1] - spec.origin_y) / spec.resolution
    return np.stack([u, v], axis=1)


FLUSH_TIMEOUT_S = 60.0
"""Longest wait for the sinks to take the last of a recording: a file takes well under a
second, a viewer streamed to over a slow link a few."""


class EpisodeLogger:
    """Logs one episode into a RecordingStream. ``close`` flushes it."""

    def __init__(self, stream: rr.RecordingStream, category_names: list[str] | None = None,
                 static: tuple[str, dict] | None = None):
        """``static`` = (description, info) is logged with the first step's observation, so
        the caller need not reset the env just to learn the camera intrinsics."""
        self.rec = stream
        self.category_names = category_names
        self._pending_static = static
        self._last_mode: str | None = None
        self._last_reason: str | None = None
        self._path_length = 0.0
        self._last_pose = None
        self._shown: set[str] = set()
        self._step = 0
        self._curves: dict[str, dict[int, float]] = {"path_length": {}, "distance_to_goal": {}}
        self._choice_steps: list[int] = []
        self._mode_changes: dict[int, str] = {}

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
               for i in range(1, 64)]
            + [(NOT_OFFERED, "not offered", NOT_OFFERED_COLOUR)]), static=True)
        if self.category_names:
            from effinav.sim.categories import category_color

            rec.log("camera/semantic", rr.AnnotationContext(
                [(0, "none", (0, 0, 0, 0))]
                + [(i + 1, name, category_color(name))
                   for i, name in enumerate(self.category_names)]), static=True)
        rec.log("map/occupancy", rr.AnnotationContext(MAP_CLASSES), static=True)
        rec.log("agent/mode", rr.StateConfiguration(
            values=list(MODE_COLOURS), labels=list(MODE_COLOURS),
            colors=[c + (255,) for c in MODE_COLOURS.values()]), static=True)

    # -- per step -------------------------------------------------------------------------
    def log_step(
        self, step: int, observation: Observation, action: Action | None,
        trace: StepTrace | None, metrics: dict[str, float] | None = None,
    ) -> float:
        """Log one step; returns the milliseconds it took (for the step-time metric).
        ``metrics`` are logged under ``metrics/``; a ``path_length`` there (the runner's,
        along the true path where the env knows it) replaces the one summed here from the
        observed poses, which drift with odometry."""
        t0 = time.perf_counter()
        if self._pending_static is not None:
            description, info = self._pending_static
            self._pending_static = None
            self.log_static(description, observation, info)
        rec = self.rec
        self._step = step
        rec.set_time("step", sequence=step)
        rec.set_time("sim_time", duration=float(observation.timestamp))
        rec.log("camera/rgb", rr.EncodedImage(contents=encode_jpeg(observation.rgb),
                                              media_type="image/jpeg"))
        rec.log("camera/depth", rr.EncodedDepthImage(depth_png(observation.depth),
                                                     media_type="image/png", meter=1000.0))
        if observation.semantic is not None and self.category_names:
            rec.log("camera/semantic", rr.SegmentationImage(semantic_ids(
                observation.semantic, len(self.category_names))))
        pose = observation.pose
        if self._last_pose is not None:
            self._path_length += float(np.hypot(pose.x - self._last_pose.x,
                                                pose.y - self._last_pose.y))
        self._last_pose = pose
        if trace is not None:
            self._log_trace(trace, observation)
        if action is not None:
            rec.log("agent/action", rr.TextLog(action.name.lower(), level="INFO"))
        self._log_events(step_events(trace, observation))
        values = {"path_length": self._path_length}
        values.update(metrics or {})
        if trace is not None:
            for ex in trace.exchanges:
                values["vlm_latency_ms"] = 1000.0 * float(getattr(ex, "latency_s", 0.0) or 0.0)
        for name, value in values.items():
            if value is not None and np.isfinite(value):
                rec.log(f"metrics/{name}", rr.Scalars(float(value)))
                if name in self._curves:
                    self._curves[name][step] = float(value)
        elapsed = (time.perf_counter() - t0) * 1000.0
        return elapsed

    def _log_trace(self, trace: StepTrace, observation: Observation) -> None:
        rec = self.rec
        if trace.mode != self._last_mode:
            rec.log("agent/mode", rr.StateChange(state=trace.mode))
            rec.log("log", rr.TextLog(f"mode -> {trace.mode}: {trace.reason}", level="INFO"))
            self._last_mode = trace.mode
            self._mode_changes[self._step] = trace.mode
        if trace.reason != self._last_reason:  # the viewer shows the latest either way
            rec.log("agent/reason", rr.TextDocument(trace.reason or ""))
            self._last_reason = trace.reason
        if trace.chose_target:
            rec.log("agent/choice", rr.DynamicArchetype("Choice", components={
                "choice": [trace.reason or ""], "fallback": [bool(trace.fallback)]}))
            rec.log("log", rr.TextLog(f"chose: {trace.reason}", level="INFO"))
            self._choice_steps.append(self._step)
        candidates = trace.candidates
        self._log_or_clear("camera/candidates", None if candidates is None else
                           rr.SegmentationImage(candidate_classes(candidates, trace)))
        shown = candidates is not None
        self._log_or_clear("camera/candidates/labels", rr.Points2D(
            np.asarray(trace.candidate_centres, dtype=np.float32),
            labels=[str(i) for i in trace.candidate_ids],
            class_ids=trace.candidate_ids, radii=4.0,
        ) if shown and trace.candidate_centres else None)
        left_out = trace.not_offered
        on_camera = [r for r in left_out if r.view == CAMERA_VIEW]
        self._log_or_clear("camera/candidates/not_offered", rr.Points2D(
            np.asarray([r.centre for r in on_camera], dtype=np.float32),
            labels=[f"{r.id} not offered: {r.why}" for r in on_camera],
            class_ids=[r.id for r in on_camera],
            colors=[NOT_OFFERED_COLOUR] * len(on_camera), radii=3.0,
        ) if shown and on_camera else None)
        self._log_or_clear("agent/not_offered", rr.DynamicArchetype("NotOffered", components={
            "region": [r.id for r in left_out], "why": [r.why for r in left_out],
            "view": [r.view for r in left_out]}) if left_out else None)
        self._log_or_clear("camera/detections", rr.Boxes2D(
            array=np.asarray([d.box for d in trace.detections], dtype=np.float32),
            array_format=rr.Box2DFormat.XYXY,
            labels=[f"{d.label} {d.score:.2f}" for d in trace.detections],
        ) if trace.detections else None)
        self._log_or_clear("camera/goal_mask", None if trace.goal_mask is None
                           else rr.SegmentationImage(trace.goal_mask.astype(np.uint8)))
        for ex in trace.exchanges:
            self._log_exchange(ex)
        if trace.map is not None:
            self._log_map(trace, observation)

    def _log_or_clear(self, path: str, archetype) -> None:
        """Log ``archetype``, or clear ``path`` once when a step has none: a detection, a
        candidate set or a path from an earlier step must not linger over a later one."""
        if archetype is not None:
            self.rec.log(path, archetype)
            self._shown.add(path)
        elif path in self._shown:
            self.rec.log(path, rr.Clear(recursive=True))
            self._shown = {p for p in self._shown if p != path and not p.startswith(path + "/")}

    def _log_events(self, events: list[Event]) -> None:
        """Each event as a "[kind] message" line for people, and all of the step's events as
        one structured ``events`` row (kind / level / message) for `effinav inspect`."""
        if not events:
            return
        for event in events:
            self.rec.log("log", rr.TextLog(f"[{event.kind}] {event.message}", level=event.level))
        self.rec.log("events", rr.DynamicArchetype("Event", components={
            "kind": [e.kind for e in events], "level": [e.level for e in events],
            "message": [e.message for e in events]}))

    def _log_exchange(self, ex) -> None:
        module = getattr(ex, "module", "vlm")
        base = f"vlm/{module}"
        images = getattr(ex, "images", None) or []
        for index, image in enumerate(images):
            path = f"{base}/image" if index == 0 else f"{base}/image_{index + 1}"
            self.rec.log(path, rr.EncodedImage(contents=encode_jpeg(image),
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
        rec.log("map/occupancy", rr.SegmentationImage(map_classes(trace.map), opacity=1.0,
                                                      draw_order=0.0))
        rec.log("map/explored", rr.Scalars(float(trace.map.explored.sum()) * spec.resolution**2))
        pose = observation.pose
        agent_px = to_map_pixels(spec, [[pose.x, pose.y]])
        heading = np.array([[np.cos(pose.yaw), -np.sin(pose.yaw)]]) * 8.0
        rec.log("map/agent", rr.Points2D(agent_px, radii=3.0, colors=(0, 90, 255),
                                         draw_order=10.0))
        rec.log("map/agent/heading", rr.Arrows2D(origins=agent_px, vectors=heading,
                                                 colors=(0, 90, 255), draw_order=10.0))
        has_frontiers = trace.frontiers is not None and len(trace.frontiers)
        self._log_or_clear("map/frontiers", rr.Points2D(
            to_map_pixels(spec, trace.frontiers), radii=1.5, colors=(160, 32, 240),
            draw_order=5.0) if has_frontiers else None)
        has_path = trace.path is not None and len(trace.path) > 1
        self._log_or_clear("map/path", rr.LineStrips2D(
            [to_map_pixels(spec, trace.path)], colors=(255, 60, 60), draw_order=8.0,
        ) if has_path else None)
        if trace.destination is not None:
            rec.log("map/destination", rr.Points2D(to_map_pixels(spec, [trace.destination]),
                                                   radii=3.0, colors=(255, 140, 0),
                                                   draw_order=9.0))
        if trace.goal_xy is not None:
            rec.log("map/goal", rr.Points2D(to_map_pixels(spec, [trace.goal_xy]), radii=4.0,
                                            colors=(0, 200, 0), draw_order=9.0))

    def log_outcome(self, outcome: dict) -> None:
        """The episode result, as a static document `effinav inspect` reads back (without
        the recording path, which the recording itself cannot know yet)."""
        outcome = {k: v for k, v in outcome.items() if k != "recording"}
        self.rec.log("episode/outcome", rr.TextDocument(json.dumps(outcome, indent=2)),
                     static=True)
        if outcome.get("stop_reason") == "interrupted":
            self.rec.log("agent/mode", rr.StateChange(state="interrupted"))
            self._log_events([Event("interrupted", "the episode was stopped (Ctrl-C)", "WARN")])
        level = "INFO" if outcome.get("success") else "WARN"
        self.rec.log("log", rr.TextLog(f"episode ended: {json.dumps(outcome)}", level=level))
        self._log_choice_costs()

    def _log_choice_costs(self) -> None:
        """What each choice cost, at its own step on ``agent/choice/cost``, so the viewer's
        choices table shows it beside the choice. Only now is it known: a choice's cost is
        the moves made after it. Progress and excess are left out where no distance to the
        goal was logged (a robot knows none, and its driven metres are odometry's)."""
        if not self._choice_steps:
            return
        costs = choice_costs(self._choice_steps, self._curves["path_length"],
                             self._curves["distance_to_goal"], self._mode_changes)
        components = {"driven_m": [c["driven_m"] for c in costs]}
        if all(c["excess_m"] is not None for c in costs):
            components["progress_m"] = [c["progress_m"] for c in costs]
            components["excess_m"] = [c["excess_m"] for c in costs]
        self.rec.send_columns(
            "agent/choice/cost",
            indexes=[rr.TimeColumn("step", sequence=[c["step"] for c in costs])],
            columns=rr.DynamicArchetype.columns("ChoiceCost", components=components))

    def close(self) -> None:
        """Flush every sink; a RuntimeError when that fails or takes over ``FLUSH_TIMEOUT_S``.
        Rerun writes on a thread: a write that failed (a full disk) shows only here, and once
        its file writer has died a flush may otherwise wait forever."""
        try:
            self.rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
        except RuntimeError:
            _CUT_SHORT.append(self.rec)
            raise


_CUT_SHORT: list[rr.RecordingStream] = []
"""Streams whose flush failed, kept referenced so that they are never dropped: with its file
writer dead, dropping one can wait forever (Rerun 0.41, 4 of 26 tries here when a write
failed). The console script exits without Python's teardown when any is held
(``app.cli.console``)."""


def holds_cut_short_recordings() -> bool:
    """Whether this process holds a stream that must not be dropped (see ``_CUT_SHORT``)."""
    return bool(_CUT_SHORT)


def exchange_record(ex) -> dict:
    """The JSON-ready fields of a VQA exchange. Images go to their own entities; ``images``
    counts them, so a reader can pair each exchange with its image rows."""
    fields = ("module", "raw_answer", "summary_prompt", "summary_answer", "parsed", "accepted",
              "reason", "retries", "latency_s", "error", "candidate", "options", "anomalies",
              "replies")
    record = {}
    for name in fields:
        if hasattr(ex, name):
            value = getattr(ex, name)
            if isinstance(value, (list, tuple)):  # replies are JSON objects, anomalies text
                record[name] = [item if isinstance(item, dict) else str(item) for item in value]
            elif isinstance(value, (str, int, float, bool, type(None))):
                record[name] = value
            else:
                record[name] = str(value)
    record["images"] = len(getattr(ex, "images", None) or [])
    return record


def step_events(trace: StepTrace | None, observation: Observation) -> list[Event]:
    """The agent's events plus the anomalies the logger can see for itself: every rejected
    VLM answer (unparseable_answer), a VLM failure (vlm_error; grounding_error for the
    detector's question) and a blocked move (collision), each only when the agent did not
    already report that kind this step."""
    events = list(trace.events) if trace is not None else []
    reported = {event.kind for event in events}
    for ex in trace.exchanges if trace is not None else []:
        module = getattr(ex, "module", "vlm")
        if "unparseable_answer" not in reported:
            events += [Event("unparseable_answer", f"vlm {module}: {line}")
                       for line in getattr(ex, "anomalies", None) or []]
        error_kind = "grounding_error" if module == "detect" else "vlm_error"
        if getattr(ex, "error", None) and error_kind not in reported:
            events.append(Event(error_kind, f"vlm {module}: {ex.error}"))
    if observation.collided and "collision" not in reported:
        events.append(Event("collision", "the last move was blocked"))
    return events


def candidate_classes(candidates: np.ndarray, trace: StepTrace) -> np.ndarray:
    """The candidate label image as uint8 classes: each region its number (capped below the
    ``NOT_OFFERED`` class), and the regions dropped before asking ``NOT_OFFERED``."""
    classes = np.minimum(candidates, NOT_OFFERED - 1).astype(np.uint8)
    if trace.not_offered:
        classes[np.isin(candidates, [r.id for r in trace.not_offered])] = NOT_OFFERED
    return classes
