"""ObjectNav metrics: SPL per episode, and SR, SPL and EoS per scene and overall.

Success itself is the env's to say (SimEnv.is_success: the final position within
``success_distance``, 1.0 m, of any listed goal instance's footprint; HabitatEnv: 0.1 m of a
view point), and the episode runner applies the STOP rule (Env.success_needs_stop); this
module only turns outcomes into numbers.

SPL = success * L* / max(L, L*), with L the path driven and L* the episode's geodesic
distance (1 when both are 0). EoS = SPL / SR: the mean efficiency of the successes. EoS is
undefined (``None``) where SR = 0, and the across-scene statistics (median, mean, coefficient
of variation = population std / mean) leave such scenes out explicitly and list them.
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from dataclasses import dataclass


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
