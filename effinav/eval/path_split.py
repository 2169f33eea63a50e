"""Where a run's metres went: searching for the goal, or approaching it.

SPL is lost to the metres a path drives beyond the shortest one. Each move of an episode
belongs to the mode of the step that made it (effinav.eval.evidence): ``approach`` moves drive
a planned path to the goal region, which depth, A* and the stop rule do alone and both agents
share. Every other move is searching (exploring, also exploring on while a goal region is
known but the map holds no way to it yet), which the exploration decisions steer: the VLM's,
or the nearest frontier's. Each phase is set against the progress its moves made toward the goal by
geodesic distance, so the two excesses add up to the path's whole excess over the distance
it covered; a search that led away from the goal made negative progress. Episodes whose env
does not know the distance (a real robot) are left out, and so are failures, whose SPL is 0
however they drove.

Part of EffiNav's search is no VLM's choice: where its decision loop accepts no region it falls
back to the nearest frontier, as the frontier agent always does. Those metres are counted
apart too (``fallback``, a share of the search), so a run tells how much of its search the
VLM steered.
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
    fallback_driven: float | None = None
    """Of the search, metres driven to a fallback frontier; None when some episode summed
    predates the fallback fields (a results file written before they existed)."""
    fallback_progress: float | None = None

    @property
    def search_excess(self) -> float:
        return self.search_driven - self.search_progress

    @property
    def approach_excess(self) -> float:
        return self.approach_driven - self.approach_progress

    @property
    def fallback_excess(self) -> float | None:
        if self.fallback_driven is None or self.fallback_progress is None:
            return None
        return self.fallback_driven - self.fallback_progress

    def as_json(self) -> dict:
        return {"episodes": self.episodes,
                "search_driven_m": self.search_driven, "search_progress_m": self.search_progress,
                "approach_driven_m": self.approach_driven,
                "approach_progress_m": self.approach_progress,
                "fallback_driven_m": self.fallback_driven,
                "fallback_progress_m": self.fallback_progress}

    @classmethod
    def from_json(cls, data: dict) -> PathSplit:
        return cls(data["episodes"], data["search_driven_m"], data["search_progress_m"],
                   data["approach_driven_m"], data["approach_progress_m"],
                   data.get("fallback_driven_m"), data.get("fallback_progress_m"))


SPLIT_KEYS = ("search_path_length", "search_progress", "approach_path_length",
              "approach_progress")
FALLBACK_KEYS = ("fallback_path_length", "fallback_progress")


def episode_split(line: dict) -> tuple[float, ...] | None:
    """(search driven, search progress, approach driven, approach progress, fallback driven,
    fallback progress) of one result line, in metres, the last two None where the line
    predates them; None for a failure, or where the line lacks what the split needs (an env
    without distances, a results file written before the split existed)."""
    evidence = line.get("evidence") or {}
    if not line.get("success") or any(evidence.get(k) is None for k in SPLIT_KEYS):
        return None
    fallback = [evidence.get(k) for k in FALLBACK_KEYS]
    if None in fallback:
        fallback = [None, None]
    return (*(float(evidence[k]) for k in SPLIT_KEYS),
            *(None if v is None else float(v) for v in fallback))


def path_split(lines: list[dict]) -> PathSplit | None:
    """The split summed over the lines it applies to; None when it applies to none."""
    parts = [p for p in map(episode_split, lines) if p is not None]
    if not parts:
        return None
    sums = [sum(p[i] for p in parts) for i in range(4)]
    fallback = [None if any(p[i] is None for p in parts) else sum(p[i] for p in parts)
                for i in (4, 5)]
    return PathSplit(len(parts), *sums, *fallback)
