"""StepTrace: everything worth seeing about one decision, as plain data.

Agents never log. They return a StepTrace with each action, and the app (app/logger.py) turns
it into Rerun entities. Keeping it a plain dataclass means a trace can be tested, compared and
serialised without a viewer, the same way VLFM's ``policy_info`` feeds its visualiser.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from effinav.grid import GridSpec

EVENT_KINDS = (
    "unparseable_answer",
    "vlm_error",
    "grounding_error",
    "all_rejected",
    "frontier_fallback",
    "detector_fired",
    "goal_updated",
    "replan",
    "no_path",
    "squeeze",
    "collision",
    "stuck_recovery",
    "bumps_forgotten",
    "memory_hit",
    "stop_relaxed",
    "stop_short",
    "wall_between",
    "stop_out_of_sight",
    "interrupted",
)
"""The anomaly and state-change kinds an agent may report; `effinav inspect` lists them."""

FALLBACK_PREFIX = "fallback: "
"""How an ``explore`` step's reason starts while the agent drives to the nearest frontier
because its decision loop accepted nothing (``frontier_fallback``), for the person reading
the log; programs read :attr:`StepTrace.fallback`."""


@dataclass
class Event:
    """A notable thing that happened during a step (shown as WARN or INFO in the text log)."""

    kind: str
    message: str
    level: str = "WARN"

    def __post_init__(self) -> None:
        if self.kind not in EVENT_KINDS:
            raise ValueError(f"unknown event kind {self.kind!r}; expected one of {EVENT_KINDS}")


@dataclass
class MapLayers:
    """The agent's top-down map at this step (arrays indexed [row, col], see effinav.grid)."""

    spec: GridSpec
    obstacle: np.ndarray
    """bool, obstacle cells."""
    free: np.ndarray
    """bool, cells seen free."""
    explored: np.ndarray
    """bool, cells the camera has swept within range."""
    marked: np.ndarray | None = None
    """bool, cells holding obstacle hits a collision marked: the weakest evidence in the map,
    and often why a doorway the camera saw open is closed (None: not kept)."""
    plannable: np.ndarray | None = None
    """bool, cells the planner may route the robot's centre through this step, i.e. off the
    obstacles inflated by the body radius and clearance (None: not kept)."""
    walls: np.ndarray | None = None
    """bool, the map's walls (:attr:`effinav.mapping.TopDownMap.walls`: obstacles seen near
    the floor and above ``map.wall_min_height``), which ``agent.stop_in_sight`` keeps the
    goal approach from stopping behind (None: not kept)."""


@dataclass
class Detection:
    """A detector hit in image pixels: box (x0, y0, x1, y1), its label and score."""

    box: tuple[float, float, float, float]
    label: str
    score: float = 1.0
    mask: np.ndarray | None = None
    """bool H x W of the object's pixels, when the detector or a segmenter gives one."""
    true_category: str | None = None
    """What the detected object really is (simulators only; None on real data). A detection
    whose true category differs from its label is a Category Mismatch."""


@dataclass
class NotOffered:
    """A candidate region dropped before the VLM was asked."""

    id: int
    why: str
    """"explored" (history-aware pruning), "unreachable" (module c reaches none of its cells)
    or "no map cell" (it projects onto nothing the map holds)."""
    centre: tuple[float, float]
    """(u, v) pixel of the region's visual centre in its view's image, where its number
    would have been drawn."""
    view: str
    """The view the region lies in: "ahead" (the step's camera frame) or a look-around view's
    direction ("to the left", ...); region numbers run on across a decision's views."""


@dataclass
class StepTrace:
    """One step of an agent, for the debugger. Fields an agent does not use stay empty."""

    mode: str = "explore"
    """spin / explore / approach / stop."""
    reason: str = ""
    """Why the agent is in this mode or took this action, in words."""
    fallback: bool = False
    """An ``explore`` step toward the nearest frontier, taken because the decision loop
    accepted no region (event ``frontier_fallback``): the evaluation counts the metres of
    those steps apart (:mod:`effinav.eval.path_split`), since no VLM chose them."""
    chose_target: bool = False
    """This step chose a new exploration target: a region the VLM accepted, a fallback
    frontier or the frontier agent's nearest frontier. The search's moves up to the next such
    step are that choice's, which the evaluation counts per decision
    (``EpisodeEvidence.decisions``) to find the choices that cost the most."""
    candidates: np.ndarray | None = None
    """int32 H x W: 0 where no candidate, k for candidate region k (numbered 1..K)."""
    candidate_ids: list[int] = field(default_factory=list)
    """The candidate numbers offered to the VLM (after pruning)."""
    not_offered: list[NotOffered] = field(default_factory=list)
    """The regions left out before asking, of every view of the decision, and why: the
    viewer marks those ahead on the camera image, so a region the VLM never saw is not
    mistaken for one it turned down, and ``effinav inspect`` lists them all."""
    candidate_centres: list[tuple[float, float]] = field(default_factory=list)
    """(u, v) pixel where each offered candidate's number was drawn."""
    exchanges: list[Any] = field(default_factory=list)
    """effinav.vlm.base.VQAExchange records, in the order they were asked."""
    map: MapLayers | None = None
    frontiers: np.ndarray | None = None
    """(N, 2) world (x, y) of frontier cluster representatives."""
    destination: tuple[float, float] | None = None
    """World (x, y) the agent is heading to."""
    destination_cells: np.ndarray | None = None
    """(N, 2) world (x, y) of the accepted region's projected cells."""
    path: np.ndarray | None = None
    """(N, 2) world (x, y) of the planned path."""
    detections: list[Detection] = field(default_factory=list)
    goal_mask: np.ndarray | None = None
    """bool H x W: the segmented goal object in the image."""
    goal_xy: tuple[float, float] | None = None
    """World (x, y) of the goal region's centre once the goal is found."""
    events: list[Event] = field(default_factory=list)
    timings_ms: dict[str, float] = field(default_factory=dict)
    """Wall time of the step's parts (map, plan, vlm, ...)."""

    def event(self, kind: str, message: str, level: str = "WARN") -> None:
        self.events.append(Event(kind, message, level))
