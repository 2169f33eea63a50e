"""Where a run's metres went: searching for the goal, or approaching it once found.

SPL is lost to the metres a path drives beyond the shortest one. Each successful episode's path
splits at the first step the agent held a goal region (effinav.eval.evidence): before it the
agent was searching, the part of the run a VLM's exploration decisions steer; after it, it was
approaching, which depth, A* and the stop rule do alone. Each part is set against the progress
it made toward the goal by geodesic distance (the start's distance less the distance when the
goal was first held; then that distance less the one at the end), so the two excesses add up
to the path's whole excess over the shortest path. A search that led away from the goal made
negative progress. Episodes whose env does not know the distance (a real robot) are left out,
and so are failures, whose SPL is 0 however they drove.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PathSplit:
    """Summed metres over episodes: driven, and progress toward the goal, for each phase."""

    episodes: int
    search_driven: float
    search_progress: float
    approach_driven: float
    approach_progress: float

    @property
    def search_excess(self) -> float:
        return self.search_driven - self.search_progress

    @property
    def approach_excess(self) -> float:
        return self.approach_driven - self.approach_progress

    def as_json(self) -> dict:
        return {"episodes": self.episodes,
                "search_driven_m": self.search_driven, "search_progress_m": self.search_progress,
                "approach_driven_m": self.approach_driven,
                "approach_progress_m": self.approach_progress}

    @classmethod
    def from_json(cls, data: dict) -> PathSplit:
        return cls(data["episodes"], data["search_driven_m"], data["search_progress_m"],
                   data["approach_driven_m"], data["approach_progress_m"])


def episode_split(line: dict) -> tuple[float, float, float, float] | None:
    """(search driven, search progress, approach driven, approach progress) of one result
    line, in metres; None for a failure, or where the line lacks what the split needs (an
    env without distances, a results file written before the split existed)."""
    evidence = line.get("evidence") or {}
    held = evidence.get("distance_when_goal_held")
    if not line.get("success") or held is None or evidence.get("search_steps") is None:
        return None
    path, start = float(line.get("path_length") or 0.0), line.get("geodesic_distance")
    if start is None:
        return None
    end = evidence.get("distance_to_goal_at_end") or 0.0
    searched = min(float(evidence["search_path_length"]), path)
    return searched, float(start) - held, path - searched, held - end


def path_split(lines: list[dict]) -> PathSplit | None:
    """The split summed over the lines it applies to; None when it applies to none."""
    parts = [p for p in map(episode_split, lines) if p is not None]
    if not parts:
        return None
    sums = [sum(p[i] for p in parts) for i in range(4)]
    return PathSplit(len(parts), *sums)
