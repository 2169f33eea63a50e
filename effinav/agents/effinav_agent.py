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
  ``destination_dilations`` times. Module c's rule is applied to every candidate *before*
  module a is asked (``prune_unreachable``): a region the robot cannot reach is not offered,
  so no question is spent on it.

Everything else (map, spin, detection, approach, stop, re-deciding) is the ExploringAgent's.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import ClassVar

import cv2
import numpy as np

from effinav.agents.exploring import AgentConfig, ExplorationTarget, ExploringAgent
from effinav.config import AT_LEAST_ONE, NON_NEGATIVE, POSITIVE, Bound
from effinav.perception.candidate_views import (
    DIRECTIONS,
    CandidateView,
    numbered_images,
    view_candidates,
)
from effinav.perception.candidates import prune_explored
from effinav.perception.check_image import render_check_image
from effinav.planning.astar import distance_map
from effinav.trace import NotOffered, StepTrace
from effinav.types import Action, Observation
from effinav.vlm.true_frame_map import TrueFrameMap
from effinav.vlm.vqa import TemplateProbe, ask_choice, ask_yes_no


@dataclass
class EffiNavConfig:
    depth_threshold: float = 5.0
    """Pixels farther than this (metres), or with no return, form candidate regions."""
    fallback_thresholds: tuple[float, ...] = (3.5, 2.5)
    """When a view has no region to offer beyond ``depth_threshold``, try these nearer
    thresholds in turn.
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
    prune_unreachable: bool = True
    """Drop candidates with no reachable destination (module c's rule) before asking.
    Without it (the paper's order) such a region costs both questions and is dropped only
    once accepted; while the robot turns in place with nothing reachable, that repeats
    every step."""
    max_attempts: int = 3
    """Questions per VQA before an anomaly counts as "no decision"."""
    destination_dilations: int = 8
    """Module c: how many one-cell dilations of an unreachable destination mask to try."""
    check_image_size: int = 512
    """Longest side of the top-down check image, pixels."""
    look_around_spacing: float = 2.0
    """Spin 360 degrees before an exploration decision made at least this many metres from
    every earlier spin (0: spin only at the start, as the paper does)."""
    use_look_around_views: bool = True
    """Right after a spin, offer module a the regions of four views (ahead, left, behind,
    right) instead of the current image only."""

    BOUNDS: ClassVar[dict[str, Bound]] = {
        "depth_threshold": POSITIVE, "fallback_thresholds": POSITIVE,
        "min_region_fraction": Bound(0.0, 1.0, low_open=True), "prune_margin": NON_NEGATIVE,
        "max_attempts": AT_LEAST_ONE, "destination_dilations": NON_NEGATIVE,
        "check_image_size": Bound(64.0), "look_around_spacing": NON_NEGATIVE,
    }


def ask_ego(vlm, images: list[np.ndarray], goal: str, count: int, view_count: int,
            max_attempts: int):
    """Module a's question: which of the ``count`` numbered regions, over ``view_count``
    views (one image each)?"""
    return ask_choice(vlm, images, goal, count, max_attempts=max_attempts,
                      prompt_name="ego_select" if view_count == 1 else "ego_select_views",
                      num_views=len(images))


def ask_check(vlm, check_image: np.ndarray, goal: str, max_attempts: int):
    """Module b's question: is the coloured region on the top-down image a good way on?"""
    return ask_yes_no(vlm, [check_image], goal, max_attempts=max_attempts)


def check_prompts() -> None:
    """Ask modules a (over one view and over four) and b of a probe that answers at once:
    a PromptError, naming the template, if one they render is missing or needs a field they
    do not give. Cheap (a few small files read), so it runs before every run."""
    probe, image = TemplateProbe(), np.zeros((8, 8, 3), np.uint8)
    for views in (1, 4):
        ask_ego(probe, [image] * views, "object", 2, views, max_attempts=1)
    ask_check(probe, image, "object", max_attempts=1)


class EffiNavAgent(ExploringAgent):
    """ExploringAgent whose exploration target comes from the VLM decision loop."""

    name = "effinav"

    def __init__(self, vlm, detector, config: AgentConfig | None = None,
                 effinav: EffiNavConfig | None = None) -> None:
        super().__init__(detector, config)
        check_prompts()
        self.vlm = vlm
        self.effinav = effinav or EffiNavConfig()
        self.vlm_calls = 0

    def start_episode(self, goals: list[str]) -> None:
        super().start_episode(goals)
        self._true_frame_map = TrueFrameMap()
        """Ground truth for a stand-in VLM only (see ``_show_oracle``); the agent never reads it."""

    def act(self, observation: Observation) -> tuple[Action, StepTrace]:
        if hasattr(self.vlm, "observe"):
            self._true_frame_map.see(observation, self.map, self.config.map)
        return super().act(observation)

    def choose_exploration(self, observation: Observation, free: np.ndarray,
                           trace: StepTrace) -> ExplorationTarget | None:
        t0 = time.perf_counter()
        try:
            target = self._decide_region(observation, free, trace)
        finally:
            trace.timings_ms["decision"] = (time.perf_counter() - t0) * 1000.0
        if target is not None:
            return target
        frontier = self.nearest_frontier_target(observation, free, trace)
        if frontier is not None:
            trace.event("frontier_fallback", f"going to the nearest frontier: {frontier.reason}")
            frontier.fallback = True
        return frontier

    def look_around_first(self, observation: Observation) -> bool:
        """Spin before deciding where no spin has been made within ``look_around_spacing``:
        the decision then sees every direction (module a over four views), and the detector
        gets a full look at the new place."""
        return self.far_from_spins(observation, self.effinav.look_around_spacing)

    def _decide_region(self, observation: Observation, free: np.ndarray,
                       trace: StepTrace) -> ExplorationTarget | None:
        cfg = self.effinav
        frames = self.panorama(observation) if cfg.use_look_around_views else [observation]
        views, projected, offered = [], {}, []
        for frame, direction in zip(frames, DIRECTIONS[: len(frames)], strict=True):
            view, view_projected, view_offered = self._view_candidates(
                frame, direction, len(projected) + 1)
            views.append(view)
            projected.update(view_projected)
            offered += view_offered
        ahead = views[0].regions
        trace.candidates = ahead.labels
        if not projected:
            trace.reason = "no far region in view"
            return None
        destinations, unreachable = {}, []
        if offered:
            destinations = self.destinations(projected, offered, free, observation)
            if cfg.prune_unreachable:
                unreachable = self._unreachable(offered, destinations, trace)
                offered = [i for i in offered if i not in unreachable]
        trace.candidate_ids = [i for i in offered if i in ahead.ids]
        trace.candidate_centres = [c.centre for c in ahead.regions if c.id in offered]
        trace.not_offered = not_offered(views, projected, offered, unreachable)
        if not offered:
            trace.reason = ("no candidate region has a reachable cell" if unreachable
                            else "every candidate region lies inside the explored area")
            return None
        layers = self.map.layers()
        remaining = list(offered)
        where = f" over {len(views)} views" if len(views) > 1 else ""
        while remaining:
            images = numbered_images(views, remaining)
            self._show_oracle(views, projected, layers, remaining)
            ego = ask_ego(self.vlm, images, self.goal, len(remaining), len(views),
                          cfg.max_attempts)
            self._record(trace, ego)
            if ego.parsed is None:
                trace.event("vlm_error" if ego.error else "unparseable_answer",
                            f"module a gave no decision ({ego.error or ego.reason}); "
                            "falling back")
                return None
            chosen = remaining[int(ego.parsed) - 1]
            ego.candidate = chosen
            if cfg.use_global_check:
                self._show_oracle(views, projected, layers, remaining, chosen)
                check_image = render_check_image(
                    layers, observation.pose, projected[chosen], self.frontier_points(),
                    size=cfg.check_image_size)
                check = ask_check(self.vlm, check_image, self.goal, cfg.max_attempts)
                check.candidate = chosen
                self._record(trace, check)
                if check.parsed is None:
                    trace.event("vlm_error" if check.error else "unparseable_answer",
                                f"module b gave no verdict on region {chosen}; rejecting it")
                if check.parsed is not True:
                    remaining.remove(chosen)
                    continue
            destination = destinations[chosen]
            if destination is None:  # only offered with prune_unreachable off
                trace.event("no_path", f"region {chosen} has no reachable cell; dropping it")
                remaining.remove(chosen)
                continue
            trace.destination_cells = projected[chosen]
            return ExplorationTarget(destination[None, :], self.config.frontier_reach,
                                     f"region {chosen}",
                                     f"VLM chose region {chosen} of {offered}{where}")
        trace.event("all_rejected", f"every candidate ({offered}) was rejected")
        return None

    def _view_candidates(self, frame: Observation, direction: str, first: int):
        """One view's regions numbered from ``first``, their projections and the ids offered
        (those not pruned). Each view tries ``depth_threshold`` then the nearer
        ``fallback_thresholds`` until it has a region to offer: beside a view down a long
        hall, a doorway 3 m away in another direction is still a way on."""
        cfg = self.effinav
        for threshold in (cfg.depth_threshold, *cfg.fallback_thresholds):
            view, projected = view_candidates(frame, direction, threshold, self.map.spec,
                                              cfg.min_region_fraction, first)
            offered = [i for i in view.regions.ids if len(projected[i])]
            if cfg.use_pruning:
                kept, _ = prune_explored(projected, self.map.explored, self.map.spec,
                                         cfg.prune_margin)
                offered = [i for i in offered if i in kept]
            if offered:
                break
        return view, projected, offered

    @staticmethod
    def _unreachable(offered: list[int], destinations: dict, trace: StepTrace) -> list[int]:
        """The offered ids module c cannot reach, with an event naming them."""
        unreachable = [i for i in offered if destinations[i] is None]
        if unreachable:
            trace.event("no_path", f"regions {unreachable} have no reachable cell; not "
                        "offering them")
        return unreachable

    def destinations(self, projected: dict[int, np.ndarray], ids: list[int],
                     free: np.ndarray, observation: Observation) -> dict[int, np.ndarray | None]:
        """Module c for each region of ``ids``: the nearest reachable cell of its projection,
        dilating the destination mask one cell at a time when none is reachable; None where
        even the last dilation reaches nothing. One distance map from the robot serves all."""
        dist = self._path_distances(free, observation)
        return {i: None if dist is None else self._nearest_reachable(projected[i], dist)
                for i in ids}

    def _path_distances(self, free: np.ndarray, observation: Observation) -> np.ndarray | None:
        """Path length (cells) from the robot to every free cell; None if the robot cannot
        be snapped onto free space."""
        start = self.robot_cell(free, observation)
        return None if start is None else distance_map(free, start)

    def _nearest_reachable(self, points_xy: np.ndarray, dist: np.ndarray) -> np.ndarray | None:
        spec = self.map.spec
        mask = spec.mask_of(points_xy).astype(np.uint8)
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
        """Keep the exchange, and count its questions (a summary is a question of its own)."""
        super()._record(trace, exchange)
        self.vlm_calls += 1 + (1 if getattr(exchange, "summary_prompt", None) else 0)

    def _show_oracle(self, views, projected, layers, offered, checking=None) -> None:
        """The offline stand-in VLM reads ground truth through a side channel (never the
        goal's position) before each question; real VLMs have no ``observe`` and see only
        the images."""
        observe = getattr(self.vlm, "observe", None)
        if observe is None:
            return
        from effinav.vlm.oracle import OracleContext

        first, *more = views
        observe(OracleContext(self.goal, first.observation, first.regions, projected,
                              map=layers, offered=list(offered), checking=checking,
                              more_views=[(v.observation, v.regions) for v in more],
                              true_map=self._true_frame_map.layers()))


def not_offered(views: list[CandidateView], projected: dict[int, np.ndarray],
                offered: list[int], unreachable: list[int]) -> list[NotOffered]:
    """Why each region of ``views`` outside ``offered`` was left out: no projection, no
    reachable cell (``unreachable``), or else history-aware pruning, the only other rule that
    drops one."""
    left_out = []
    for view in views:
        for region in view.regions.regions:
            if region.id in offered:
                continue
            why = ("no map cell" if not len(projected[region.id])
                   else "unreachable" if region.id in unreachable else "explored")
            u, v = region.centre
            left_out.append(NotOffered(region.id, why, (float(u), float(v)), view.direction))
    return left_out
