"""What an episode leaves behind for failure analysis, gathered step by step.

Failure causes (effinav.eval.failures) are judged from what the agent did (its modes, stop
reason, detections, VLM picks) and, where the simulator gives it, from the ground truth
(which pixels show the goal). ``EvidenceCollector`` is an ``on_step`` hook for the episode
runner: it reads each StepTrace and observation as they go by, keeps a few counters, and never
stores frames, so gathering evidence costs next to nothing and needs no recording.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from effinav.perception.gt_detector import GroundTruthDetectorConfig
from effinav.sim.categories import canonical_category, category_index
from effinav.trace import StepTrace
from effinav.types import Observation, Pose


@dataclass
class EpisodeEvidence:
    """The facts a failure cause is decided from; plain JSON-ready values."""

    goal: str
    success: bool | None
    stop_reason: str
    """The runner's: agent_stop, max_steps, env_end, interrupted; ``error`` when it raised."""
    error: str | None = None
    """The exception that ended the episode, as ``Type: message``."""
    final_mode: str = ""
    """The agent's mode at its last step (spin / explore / approach / stop)."""
    final_reason: str = ""
    """Why the agent was in that mode, in its own words."""
    goal_in_view_steps: int | None = None
    """Steps whose semantic image showed any goal pixel; None without ground truth."""
    goal_recognisable_steps: int | None = None
    """Steps where some goal instance was big and near enough for the detector to report it
    (its min_pixels and max_depth); None without ground truth."""
    goal_detected_steps: int = 0
    """Steps whose detections included the real goal category (or an unlabelled hit)."""
    fed_categories: list[str] = field(default_factory=list)
    """True categories of the detections the agent turned into its goal region
    (detector_fired / goal_updated steps), sorted; ``?`` where the detector cannot tell."""
    committed: bool = False
    """The agent had a goal region at the end (it was approaching or stopped on arrival)."""
    goal_offered_decisions: int = 0
    """VLM decisions at which the goal clearly showed inside one of the offered regions."""
    goal_chosen_decisions: int = 0
    """Of those, decisions whose accepted region was one showing the goal."""
    min_distance_to_goal: float | None = None
    """Closest the agent came to the success region (geodesic metres), when the env knows."""
    distance_to_goal_at_end: float | None = None
    """Where it ended (geodesic metres to the success region), when the env knows and the
    region is reachable: a stop just outside the success distance leaves centimetres, a stop
    beside an instance the episode does not count leaves metres."""
    stuck_recoveries: int = 0
    collision_events: int = 0
    bumps_forgotten: int = 0
    """Times the agent forgot its collision marks with nothing left reachable: a Constraint
    Map failure with these is often an obstacle the camera cannot see, bumped again."""
    search_path_length: float = 0.0
    """Metres driven while searching: every move made in a step whose mode was not
    ``approach`` (spinning, exploring, also while a goal region was held with no way to it
    yet)."""
    approach_path_length: float = 0.0
    """Metres driven in ``approach`` steps: on a planned path to the goal region."""
    search_progress: float | None = 0.0
    """Geodesic metres toward the success region that the searching moves made (negative
    where they led away); None where the env did not know the distance at every step. With
    ``approach_progress`` a path splits into what each phase wasted (effinav.eval.path_split):
    exploration decisions, or the approach both agents share."""
    approach_progress: float | None = 0.0
    """The same for the approaching moves."""
    fallback_path_length: float = 0.0
    """Of ``search_path_length``, the metres driven to a nearest frontier that EffiNav fell
    back to because its decision loop accepted no region (``StepTrace.fallback``): search
    no VLM chose. Always 0 for an agent without a decision loop."""
    fallback_progress: float | None = 0.0
    """The progress those moves made, as ``search_progress``."""
    fallbacks: int = 0
    """Decisions that ended in that fallback (``frontier_fallback`` events)."""
    decisions: list[dict] = field(default_factory=list)
    """Every exploration target the agent chose (``StepTrace.chose_target``), in order:
    ``step``, ``choice`` (the agent's reason: "VLM chose region 3 of [1, 2, 3]", "fallback:
    nearest frontier, ...", "nearest frontier, ..."), ``fallback``, and what the search moves
    up to the next choice did: ``driven_m``, and ``progress_m`` toward the success region by
    geodesic distance (negative where they led away; None where the env did not know the
    distance). Approach moves belong to no choice. effinav.eval.decisions ranks them."""
    vlm_errors: int = 0
    """VLM questions that got no answer at all (server down, timeouts after retries): the
    agent fell back to the nearest frontier, so many of them mean the run did not measure
    the VLM."""
    grounding_errors: int = 0
    """The VLM detector's questions that got no answer at all: the detector saw nothing at
    those steps, so many of them mean the run did not measure the VLM's grounding."""

    @property
    def mismatched(self) -> list[str]:
        """Categories other than the goal among those that fed the goal region."""
        return [c for c in self.fed_categories if c not in (self.goal, "?")]

    def as_json(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, data: dict) -> EpisodeEvidence:
        return cls(**data)


class EvidenceCollector:
    """``on_step(step, observation, action, trace)`` hook that fills an EpisodeEvidence.

    ``distance_fn()`` (the env's distance to the goal) is sampled once per step. The goal
    visibility test mirrors the ground-truth detector's thresholds, so "recognisable but never
    detected" means the detector, not the test, missed it.
    """

    def __init__(self, goal: str, detector: GroundTruthDetectorConfig | None = None,
                 distance_fn: Callable[[], float | None] | None = None) -> None:
        name = _vocabulary_name(goal)
        self.detector = detector or GroundTruthDetectorConfig()
        self.distance_fn = distance_fn
        self._goal_index = category_index(name) if name is not None else None
        self._last: StepTrace | None = None
        self._fed: set[str] = set()
        self._before: tuple[Pose, float | None, str] | None = None
        """Pose, distance and phase (``_phase``) of the last step: its action made the move
        seen next."""
        self.evidence = EpisodeEvidence(goal=name or goal, success=None, stop_reason="")

    def __call__(self, step: int, observation: Observation, action, trace) -> None:
        ev = self.evidence
        distance = self.distance_fn() if self.distance_fn is not None else None
        if distance is not None:
            finite = math.isfinite(distance)
            ev.distance_to_goal_at_end = distance if finite else None
            best = ev.min_distance_to_goal
            if finite:
                ev.min_distance_to_goal = distance if best is None else min(best, distance)
        self._split_move(observation, trace, distance)
        if trace is None:
            return
        if trace.chose_target:
            ev.decisions.append({"step": step, "choice": trace.reason,
                                 "fallback": trace.fallback, "driven_m": 0.0, "progress_m": 0.0})
        self._last = trace
        kinds = [e.kind for e in trace.events]
        ev.stuck_recoveries += kinds.count("stuck_recovery")
        ev.collision_events += kinds.count("collision")
        ev.bumps_forgotten += kinds.count("bumps_forgotten")
        ev.vlm_errors += kinds.count("vlm_error")
        ev.grounding_errors += sum(1 for x in trace.exchanges
                                   if getattr(x, "module", None) == "detect" and x.error)
        ev.fallbacks += kinds.count("frontier_fallback")
        if any(d.true_category in (None, d.label) for d in trace.detections):
            ev.goal_detected_steps += 1
        if "detector_fired" in kinds or "goal_updated" in kinds:
            self._fed.update(d.true_category or "?" for d in trace.detections)
        goal_pixels = self._goal_pixels(observation)
        if goal_pixels is not None:
            ev.goal_in_view_steps = (ev.goal_in_view_steps or 0) + int(goal_pixels.any())
            ev.goal_recognisable_steps = (ev.goal_recognisable_steps or 0) + int(
                self._recognisable(observation, goal_pixels))
            self._judge_decision(trace, goal_pixels, observation)

    def finish(self, success: bool | None, stop_reason: str) -> EpisodeEvidence:
        """The evidence once the episode is over (its success and the runner's stop reason)."""
        ev = self.evidence
        ev.success, ev.stop_reason = success, stop_reason
        ev.fed_categories = sorted(self._fed)
        for decision in ev.decisions:
            for key in ("driven_m", "progress_m"):
                if decision[key] is not None:
                    decision[key] = round(decision[key], 3)
        if self._last is not None:
            ev.final_mode, ev.final_reason = self._last.mode, self._last.reason
            ev.committed = self._last.goal_xy is not None
        return ev

    def _split_move(self, observation: Observation, trace: StepTrace | None,
                    distance: float | None) -> None:
        """Add the move since the last step, and the progress it made toward the goal, to
        the phase of the step that made it. Positions are the true ones where the env knows
        them (the path SPL is scored on), else odometry."""
        ev = self.evidence
        pose = observation.true_pose or observation.pose
        known = distance if distance is not None and math.isfinite(distance) else None
        if known is None:
            ev.search_progress = ev.approach_progress = ev.fallback_progress = None
        if self._before is not None:
            last_pose, last_distance, last_phase = self._before
            moved = pose.distance_to(last_pose)
            progress = None if known is None or last_distance is None else last_distance - known
            if last_phase == "approach":
                ev.approach_path_length += moved
                if ev.approach_progress is not None and progress is not None:
                    ev.approach_progress += progress
            else:
                ev.search_path_length += moved
                if ev.search_progress is not None and progress is not None:
                    ev.search_progress += progress
                self._add_to_decision(moved, progress)
            if last_phase == "fallback":
                ev.fallback_path_length += moved
                if ev.fallback_progress is not None and progress is not None:
                    ev.fallback_progress += progress
        self._before = (pose, known, _phase(trace))

    def _add_to_decision(self, moved: float, progress: float | None) -> None:
        """Count a search move to the choice it drove on, the last one made; once a move's
        progress is unknown, so is the choice's."""
        if not self.evidence.decisions:
            return
        decision = self.evidence.decisions[-1]
        decision["driven_m"] += moved
        if progress is None or decision["progress_m"] is None:
            decision["progress_m"] = None
        else:
            decision["progress_m"] += progress

    # -- ground truth ---------------------------------------------------------------------
    def _goal_pixels(self, observation: Observation) -> np.ndarray | None:
        if observation.semantic is None or self._goal_index is None:
            return None
        return observation.semantic == self._goal_index

    def _min_pixels(self, observation: Observation) -> int:
        return max(1, int(self.detector.min_pixels * observation.depth.size / (640 * 480)))

    def _recognisable(self, observation: Observation, goal_pixels: np.ndarray) -> bool:
        """Some goal instance passes the detector's size and depth tests in this frame."""
        if not goal_pixels.any():
            return False
        instance = observation.instance
        ids = np.unique(instance[goal_pixels]) if instance is not None else [None]
        for instance_id in ids:
            mask = goal_pixels if instance_id is None else goal_pixels & (instance == instance_id)
            if int(mask.sum()) < self._min_pixels(observation):
                continue
            depth = observation.depth[mask]
            valid = depth[depth > 0]
            if valid.size and float(np.median(valid)) <= self.detector.max_depth:
                return True
        return False

    def _judge_decision(self, trace: StepTrace, goal_pixels: np.ndarray,
                        observation: Observation) -> None:
        """Was the goal visible in an offered region, and did the VLM pick such a region?"""
        if trace.candidates is None or not any(x.module == "ego" for x in trace.exchanges):
            return
        min_pixels = self._min_pixels(observation)
        showing = {k for k in trace.candidate_ids
                   if int((goal_pixels & (trace.candidates == k)).sum()) >= min_pixels}
        if not showing:
            return
        self.evidence.goal_offered_decisions += 1
        if _accepted_regions(trace) & showing:
            self.evidence.goal_chosen_decisions += 1


def _phase(trace: StepTrace | None) -> str:
    """Where the move a step makes is counted: ``approach``, ``fallback`` (searching toward a
    frontier no VLM chose) or ``search``. A step without a trace searches."""
    if trace is None:
        return "search"
    if trace.mode == "approach":
        return "approach"
    if trace.mode == "explore" and trace.fallback:
        return "fallback"
    return "search"


def _accepted_regions(trace: StepTrace) -> set[int]:
    """Regions the VLM settled on at this step: module b said yes, or module a picked one
    that module b never judged (the global check switched off)."""
    checked = {x.candidate for x in trace.exchanges if x.module == "check"}
    yes = {x.candidate for x in trace.exchanges if x.module == "check" and x.parsed is True}
    picked = {x.candidate for x in trace.exchanges
              if x.module == "ego" and x.candidate is not None and x.candidate not in checked}
    return yes | picked


def _vocabulary_name(goal: str) -> str | None:
    """The simulator's name of the goal, or None for a category it does not know."""
    try:
        return canonical_category(goal)
    except ValueError:
        return None
