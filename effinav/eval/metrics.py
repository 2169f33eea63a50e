"""ObjectNav metrics: success, SPL and EoS per episode, per scene and overall.

Success rule: an episode ends when the agent calls STOP or hits the step limit; either way it
succeeds when its final position is within ``success_distance`` (1.0 m) of *any* goal
instance's footprint polygon, measured as the straight-line distance in the floor plane (0
inside the footprint). It is the same test as the goal cells of effinav.sim.navgrid. Being
Euclidean, it counts a stop just behind a thin wall from the object; Habitat instead measures
geodesic distance to view points.

SPL = success * L* / max(L, L*), with L the path driven and L* the episode's geodesic
distance (1 when both are 0). EoS = SPL / SR: the mean efficiency of the successes. EoS is
undefined (``None``) where SR = 0, and the across-scene statistics (median, mean, coefficient
of variation = population std / mean) leave such scenes out explicitly and list them.
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from effinav.polygon import distance_to_polygon


@dataclass(frozen=True)
class EpisodeMetrics:
    """The measures of one finished episode."""

    episode_id: str
    scene_id: str
    success: bool
    path_length: float
    """L: metres driven, the sum of the distances between consecutive positions."""
    shortest_path: float
    """L*: the episode's geodesic distance from the start to the nearest success region."""
    spl: float
    distance_to_goal: float
    """How far the final position is from the success region: the geodesic distance when the
    caller gave one, else the straight-line distance (max(0, footprint distance - success
    distance)). 0 for a success."""
    distance_is_geodesic: bool

    @property
    def eos(self) -> float | None:
        """SPL / SR of this one episode: its SPL if it succeeded, undefined otherwise."""
        return self.spl if self.success else None


@dataclass(frozen=True)
class Summary:
    """SR, SPL and EoS over a set of episodes."""

    episodes: int
    sr: float
    spl: float
    eos: float | None
    """SPL / SR; None when SR = 0."""


@dataclass(frozen=True)
class Report:
    """Overall and per-scene summaries, plus how EoS spreads across scenes."""

    overall: Summary
    per_scene: dict[str, Summary]
    eos_median: float | None
    eos_mean: float | None
    eos_cv: float | None
    """Population standard deviation / mean of the per-scene EoS values."""
    scenes_without_eos: list[str]
    """Scenes with SR = 0, left out of the three statistics above."""


def episode_metrics(
    episode_id: str,
    scene_id: str,
    trajectory,
    goal_footprints: Sequence,
    shortest_path: float,
    success_distance: float = 1.0,
    geodesic_to_goal: float | None = None,
) -> EpisodeMetrics:
    """Measure one episode from the agent's positions (N x 2, start first, final last) and the
    footprint polygons (M x 2 each) of every goal instance."""
    positions = np.asarray(trajectory, dtype=np.float64).reshape(-1, 2)
    if len(positions) == 0:
        raise ValueError(f"episode {episode_id!r}: trajectory is empty")
    if not goal_footprints:
        raise ValueError(f"episode {episode_id!r}: goal_footprints is empty")
    path_length = float(np.linalg.norm(np.diff(positions, axis=0), axis=1).sum())
    to_footprint = min(float(distance_to_polygon(positions[-1], fp)) for fp in goal_footprints)
    success = to_footprint <= success_distance
    spl = spl_of(success, path_length, shortest_path)
    if geodesic_to_goal is None:
        distance, geodesic = max(0.0, to_footprint - success_distance), False
    else:
        distance, geodesic = float(geodesic_to_goal), True
    return EpisodeMetrics(
        episode_id, scene_id, success, path_length, float(shortest_path), spl, distance, geodesic
    )


def spl_of(success: bool, path_length: float, shortest_path: float) -> float:
    """SPL of one episode: success * L* / max(L, L*), and 1 for a success when both are 0."""
    if not success:
        return 0.0
    longest = max(path_length, shortest_path)
    return shortest_path / longest if longest > 0 else 1.0


def summarize(results: Sequence[EpisodeMetrics]) -> Summary:
    if not results:
        raise ValueError("cannot summarize zero episodes")
    sr = sum(r.success for r in results) / len(results)
    spl = sum(r.spl for r in results) / len(results)
    return Summary(len(results), sr, spl, spl / sr if sr > 0 else None)


def aggregate(results: Sequence[EpisodeMetrics]) -> Report:
    """Summaries overall and per scene (scenes in order of first appearance)."""
    by_scene: dict[str, list[EpisodeMetrics]] = {}
    for r in results:
        by_scene.setdefault(r.scene_id, []).append(r)
    per_scene = {scene: summarize(rs) for scene, rs in by_scene.items()}
    defined = [s.eos for s in per_scene.values() if s.eos is not None]
    skipped = [scene for scene, s in per_scene.items() if s.eos is None]
    if defined:
        mean = statistics.fmean(defined)
        median = statistics.median(defined)
        cv = statistics.pstdev(defined) / mean if mean > 0 else None
    else:
        mean = median = cv = None
    return Report(summarize(results), per_scene, median, mean, cv, skipped)
