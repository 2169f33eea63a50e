"""The EffiNav agent: a VLM chooses where to explore, depth and the map keep it physical.

One exploration decision (DESIGN.md steps 3-7):

* **candidates**: connected regions of far depth (> 5 m, or no return), projected onto the map;
* **history-aware pruning**: regions whose projection lies deep inside the explored area are
  dropped before the VLM is asked;
* **module a**: the VLM picks one numbered region ("To find the bed, which area...");
* **module b**: the pick is painted on the top-down map and the VLM is asked whether it is a
  good option; "no" removes it and module a is asked again with the rest;
* **fallback**: no candidates, all rejected, or no decision (unparseable answers, a VLM
  error, an exhausted replay file) -> the nearest frontier;
* **module c**: the accepted region's projected cells are destination candidates; the
  nearest reachable one wins; if none is reachable the mask is dilated a cell at a time up to
  ``destination_dilations`` times.

Everything else (map, spin, detection, approach, stop, re-deciding) is the ExploringAgent's.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cv2
import numpy as np

from effinav.agents.exploring import AgentConfig, ExplorationTarget, ExploringAgent
from effinav.perception.candidates import (
    Candidate,
    CandidateRegions,
    draw_numbered,
    find_candidates,
    project_regions,
    prune_explored,
)
from effinav.perception.check_image import render_check_image
from effinav.planning.astar import distance_map
from effinav.planning.freespace import snap_to_free
from effinav.trace import MapLayers, StepTrace
from effinav.types import Observation
from effinav.vlm.vqa import ask_choice, ask_yes_no


@dataclass
class EffiNavConfig:
    depth_threshold: float = 5.0
    """Pixels farther than this (metres), or with no return, form candidate regions."""
    fallback_thresholds: tuple[float, ...] = (3.5, 2.5)
    """When no region lies beyond ``depth_threshold``, try these nearer thresholds in turn.
    The paper's 5 m suits Habitat's large scans; in rooms smaller than that, a doorway 3 m
    away is still the way on, and without it every decision would be a frontier fallback.
    Empty means the paper's fixed threshold."""
    min_region_fraction: float = 0.015
    """Smallest candidate region, as a fraction of the image."""
    prune_margin: float = 1.0
    """A candidate whose projection lies more than this many metres inside the explored
    area is dropped before asking (history-aware pruning)."""
    use_pruning: bool = True
    """Ablation switch for history-aware pruning."""
    use_global_check: bool = True
    """Ablation switch for module b (the top-down check)."""
    max_attempts: int = 3
    """Questions per VQA before an anomaly counts as "no decision"."""
    destination_dilations: int = 8
    """Module c: how many one-cell dilations of an unreachable destination mask to try."""
    check_image_size: int = 512
    """Longest side of the top-down check image, pixels."""


class EffiNavAgent(ExploringAgent):
    """ExploringAgent whose exploration target comes from the VLM decision loop."""

    name = "effinav"

    def __init__(self, vlm, detector, config: AgentConfig | None = None,
                 effinav: EffiNavConfig | None = None) -> None:
        super().__init__(detector, config)
        self.vlm = vlm
        self.effinav = effinav or EffiNavConfig()
        self.vlm_calls = 0

    def choose_exploration(self, observation: Observation, free: np.ndarray,
                           trace: StepTrace) -> ExplorationTarget | None:
        t0 = time.perf_counter()
        try:
            target = self._decide_region(observation, free, trace)
        finally:
            trace.timings_ms["decision"] = (time.perf_counter() - t0) * 1000.0
        if target is not None:
            return target
        fallback = self.nearest_frontier_target(observation, free, trace)
        if fallback is not None:
            trace.event("frontier_fallback", f"going to the nearest frontier: {fallback.reason}")
            fallback.reason = f"fallback: {fallback.reason}"
        return fallback

    def _decide_region(self, observation: Observation, free: np.ndarray,
                       trace: StepTrace) -> ExplorationTarget | None:
        cfg = self.effinav
        for threshold in (cfg.depth_threshold, *cfg.fallback_thresholds):
            regions = find_candidates(observation.depth, threshold,
                                      min_area_fraction=cfg.min_region_fraction)
            if len(regions):
                break
        trace.candidates = regions.labels
        if not len(regions):
            trace.reason = "no far region in view"
            return None
        spec = self.map.spec
        projected = project_regions(regions, observation, spec, threshold)
        offered = [i for i in regions.ids if len(projected[i])]
        if cfg.use_pruning:
            kept, dropped = prune_explored(projected, self.map.explored, spec, cfg.prune_margin)
            trace.pruned_ids = sorted(dropped)
            offered = [i for i in offered if i in kept]
        trace.candidate_ids = list(offered)
        trace.candidate_centres = [regions.regions[i - 1].centre for i in offered]
        if not offered:
            trace.reason = "every candidate region lies inside the explored area"
            return None
        layers = MapLayers(spec, self.map.obstacle, self.map.free, self.map.explored)
        remaining = list(offered)
        while remaining:
            shown = subset(regions, remaining)
            self._show_oracle(observation, regions, projected, layers, remaining)
            ego = ask_choice(self.vlm, [draw_numbered(observation.rgb, shown)], self.goal,
                             len(remaining), max_attempts=cfg.max_attempts)
            self._record(trace, ego)
            if ego.parsed is None:
                trace.event("vlm_error" if ego.error else "unparseable_answer",
                            f"module a gave no decision ({ego.error or ego.reason}); "
                            "falling back")
                return None
            chosen = remaining[int(ego.parsed) - 1]
            ego.candidate = chosen
            if cfg.use_global_check:
                self._show_oracle(observation, regions, projected, layers, remaining, chosen)
                check_image = render_check_image(
                    layers, observation.pose, projected[chosen], self.frontier_points(),
                    size=cfg.check_image_size)
                check = ask_yes_no(self.vlm, [check_image], self.goal,
                                   max_attempts=cfg.max_attempts)
                check.candidate = chosen
                self._record(trace, check)
                if check.parsed is None:
                    trace.event("vlm_error" if check.error else "unparseable_answer",
                                f"module b gave no verdict on region {chosen}; rejecting it")
                if check.parsed is not True:
                    remaining.remove(chosen)
                    continue
            destination = self.destination(projected[chosen], free, observation)
            if destination is None:
                trace.event("no_path", f"region {chosen} has no reachable cell; dropping it")
                remaining.remove(chosen)
                continue
            return ExplorationTarget(destination[None, :], self.config.frontier_reach,
                                     f"region {chosen}",
                                     f"VLM chose region {chosen} of {offered}")
        trace.event("all_rejected", f"every candidate ({offered}) was rejected")
        return None

    def destination(self, points_xy: np.ndarray, free: np.ndarray,
                    observation: Observation) -> np.ndarray | None:
        """Module c: the nearest reachable cell of the region's projection, dilating the
        destination mask one cell at a time when none is reachable."""
        spec = self.map.spec
        rows, cols = spec.to_cell(points_xy[:, 0], points_xy[:, 1])
        inside = spec.contains(rows, cols)
        mask = np.zeros(spec.shape, np.uint8)
        mask[rows[inside], cols[inside]] = 1
        start = spec.to_cell(observation.pose.x, observation.pose.y)
        start = snap_to_free(free, (int(start[0]), int(start[1])), 1.0 / spec.resolution)
        if start is None:
            return None
        dist = distance_map(free, start)
        kernel = np.ones((3, 3), np.uint8)
        for _ in range(self.effinav.destination_dilations + 1):
            reachable = mask.astype(bool) & np.isfinite(dist)
            if reachable.any():
                flat = np.where(reachable, dist, np.inf)
                r, c = np.unravel_index(int(np.argmin(flat)), flat.shape)
                x, y = spec.to_world(r, c)
                return np.array([float(x), float(y)])
            mask = cv2.dilate(mask, kernel)
        return None

    def _record(self, trace: StepTrace, exchange) -> None:
        trace.exchanges.append(exchange)
        self.vlm_calls += 1 + (1 if getattr(exchange, "summary_prompt", None) else 0)

    def _show_oracle(self, observation, regions, projected, layers, offered,
                     checking=None) -> None:
        """The offline stand-in VLM reads ground truth through a side channel (never the
        goal's position) before each question; real VLMs have no ``observe`` and see only
        the images."""
        observe = getattr(self.vlm, "observe", None)
        if observe is None:
            return
        from effinav.vlm.oracle import OracleContext

        observe(OracleContext(self.goal, observation, regions, projected, map=layers,
                              offered=list(offered), checking=checking))


def subset(regions: CandidateRegions, ids: list[int]) -> CandidateRegions:
    """The regions ``ids``, renumbered 1..len(ids) in that order: what the VLM is shown after
    a rejection, so its options are always 1..K."""
    labels = np.zeros_like(regions.labels)
    kept = []
    for number, region_id in enumerate(ids, start=1):
        labels[regions.labels == region_id] = number
        old = regions.regions[region_id - 1]
        kept.append(Candidate(number, old.area, old.centre, old.box))
    return CandidateRegions(labels, kept)
