"""The viewer layouts saved into every recording, so a file opens on the views that matter.

``episode_blueprint`` is the default of every ``effinav run``: what the camera saw with the
candidates and detections over it, exactly what the VLM saw and said, the map with the path,
the agent and the frontiers, the text log, the metrics, the mode timeline and the episode
description. ``compare_blueprint`` puts two runs, re-logged under ``a/`` and ``b/`` by
``effinav compare``, side by side on one step timeline, with their curves overlaid.

The views name the entity paths of DESIGN.md's "Rerun conventions"; app/logger.py writes them.
"""

from __future__ import annotations

import rerun.blueprint as rrb

CAMERA_OVERLAYS = ("rgb", "candidates/**", "detections", "goal_mask")
"""Drawn in that order over one another in the camera view."""
MAP_LAYERS = ("occupancy", "frontiers", "path", "destination", "goal", "agent/**")
"""The map view: the class image of the map with the agent, its plan and its targets, all in
map pixels."""
VLM_MODULES = ("ego", "check", "detect")
"""Module a (numbered RGB regions), module b (the coloured top-down map) and the VLM
detector's grounding question (empty where the simulator's ground truth detects)."""
PROGRESS_METRICS = ("distance_to_goal", "path_length")
"""The metrics in metres; every other metrics/* entity is a time in milliseconds."""
COMPARED_METRICS = ("distance_to_goal", "path_length", "agent_step_ms")
"""Curves ``effinav compare`` overlays for runs a and b."""


def episode_blueprint() -> rrb.Blueprint:
    """Three columns: camera and map | the VLM and the log | what happened, in numbers."""
    left = rrb.Vertical(camera_tabs(), map_view(), row_shares=[3, 2])
    middle = rrb.Vertical(rrb.Tabs(*vlm_views()), log_view(), row_shares=[3, 2])
    right = rrb.Vertical(documents_tabs(), metrics_tabs(), mode_view(), row_shares=[2, 2, 1])
    return rrb.Blueprint(rrb.Horizontal(left, middle, right, column_shares=[2, 2, 1.5]),
                         *panels())


def compare_blueprint(left: str = "a", right: str = "b") -> rrb.Blueprint:
    """Run ``left`` and run ``right`` side by side, the comparison summary and shared curves."""
    columns = [run_column(left), run_column(right)]
    overlaid = [
        rrb.TimeSeriesView(name=name, origin="/",
                           contents=[f"/{left}/metrics/{name}", f"/{right}/metrics/{name}"])
        for name in COMPARED_METRICS
    ]
    summary = rrb.Vertical(
        rrb.TextDocumentView(name="comparison", origin="/compare/summary"),
        rrb.Tabs(*overlaid), row_shares=[1, 1],
    )
    return rrb.Blueprint(rrb.Horizontal(*columns, summary, column_shares=[2, 2, 1]), *panels())


def panels() -> tuple:
    """The views need the room more than the side panels do; the time panel keeps its
    scrubber on the step timeline (collapsed hides only the per-entity streams)."""
    return (rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
            rrb.TimePanel(timeline="step", state="collapsed"))


def run_column(prefix: str) -> rrb.Vertical:
    """One run of a comparison, compact: camera and map, then VLM / log tabs, then modes."""
    return rrb.Vertical(
        rrb.Horizontal(camera_view(prefix), map_view(prefix)),
        rrb.Tabs(*vlm_views(prefix), log_view(prefix), outcome_view(prefix)),
        mode_view(prefix),
        name=f"run {prefix}", row_shares=[3, 3, 1],
    )


def entity(prefix: str, path: str) -> str:
    """The absolute entity path of ``path`` in a run re-logged under ``prefix`` ('' = none)."""
    return f"/{prefix}/{path}" if prefix else f"/{path}"


def camera_view(prefix: str = "") -> rrb.Spatial2DView:
    return rrb.Spatial2DView(
        name="camera", origin=entity(prefix, "camera"),
        contents=[f"$origin/{path}" for path in CAMERA_OVERLAYS],
    )


def camera_tabs() -> rrb.Tabs:
    """The RGB with overlays first; depth and ground-truth semantics one click away."""
    return rrb.Tabs(
        camera_view(),
        rrb.Spatial2DView(name="depth", origin="/camera", contents="$origin/depth"),
        rrb.Spatial2DView(name="semantic", origin="/camera", contents="$origin/semantic"),
    )


def map_view(prefix: str = "") -> rrb.Spatial2DView:
    return rrb.Spatial2DView(
        name="map", origin=entity(prefix, "map"),
        contents=[f"$origin/{path}" for path in MAP_LAYERS],
    )


def vlm_views(prefix: str = "") -> list[rrb.Horizontal]:
    """Per module: the image exactly as sent, beside the prompt and the parsed answer."""
    views = []
    for module in VLM_MODULES:
        base = entity(prefix, f"vlm/{module}")
        views.append(rrb.Horizontal(
            rrb.Spatial2DView(name=f"{module} image", origin=f"{base}/image"),
            rrb.Vertical(
                rrb.TextDocumentView(name=f"{module} prompt", origin=f"{base}/prompt"),
                rrb.TextDocumentView(name=f"{module} answer", origin=f"{base}/answer"),
            ),
            name=f"vlm {module}", column_shares=[3, 2],
        ))
    return views


def log_view(prefix: str = "") -> rrb.TextLogView:
    return rrb.TextLogView(name="log", origin=entity(prefix, "log"))


def outcome_view(prefix: str = "") -> rrb.TextDocumentView:
    return rrb.TextDocumentView(name="outcome", origin=entity(prefix, "episode/outcome"))


def documents_tabs() -> rrb.Tabs:
    """The episode in words: what was asked, how it ended, why the agent acts as it does, and
    the table of its exploration choices. The table's origin takes in ``agent/choice/cost``
    too, which the viewer joins on the step: each choice's row shows what it cost once the
    episode has ended."""
    return rrb.Tabs(
        rrb.TextDocumentView(name="description", origin="/description"),
        outcome_view(),
        rrb.TextDocumentView(name="reason", origin="/agent/reason"),
        rrb.DataframeView(name="choices", origin="/agent/choice",  # a row per choice
                          query=rrb.archetypes.DataframeQuery(timeline="step")),
        rrb.TextDocumentView(name="episode info", origin="/episode/info"),
    )


def metrics_tabs() -> rrb.Tabs:
    """Metres and milliseconds on separate axes: one scale would flatten the distances."""
    progress = [f"/metrics/{name}" for name in PROGRESS_METRICS]
    return rrb.Tabs(
        rrb.TimeSeriesView(name="progress (m)", origin="/", contents=progress),
        rrb.TimeSeriesView(name="timing (ms)", origin="/metrics",
                           contents=["+ $origin/**"] + [f"- {path}" for path in progress]),
        rrb.TimeSeriesView(name="explored area (m²)", origin="/map/explored"),
    )


def mode_view(prefix: str = "") -> rrb.StateTimelineView:
    return rrb.StateTimelineView(name="mode", origin=entity(prefix, "agent/mode"))
