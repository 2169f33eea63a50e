"""The exploration choices that cost a run the most metres: where to look in the debugger.

SPL is lost to the metres a path drives beyond the shortest one, and most of them are lost
searching (effinav.eval.path_split). Every search move drives on the exploration target chosen
last, so each choice owns the moves up to the next one (``EpisodeEvidence.decisions``). A
choice's *excess* is what it drove less the progress it made toward the goal by geodesic
distance: a pick that led 3 m away from the goal costs 6 m, the 3 driven and the 3 to win
back. Not every such choice is a mistake (a house must be searched, and a room without the
goal looks the same as one with it until it is seen), but the largest ones, listed with
episode and step, are the frames to replay first when asking where a run's decisions went
wrong. Only an env that knows the distance (a simulator) can rank them; on a robot no choice
is listed.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from effinav.eval.results import result_key

SHOWN = 10
"""How many choices a run's summary lists."""


@dataclass(frozen=True)
class CostlyDecision:
    """One exploration choice of one episode, and what the search moves after it did."""

    scene_id: str
    episode_id: str
    goal: str
    success: bool
    step: int
    choice: str
    """The agent's words for it: "VLM chose region 2 of [1, 2]", "fallback: nearest ..."."""
    fallback: bool
    """A nearest frontier the decision loop fell back to: no VLM chose it."""
    driven_m: float
    progress_m: float
    recording: str | None = None
    """The episode's recording when the run kept it (``--record``), where ``effinav inspect``
    lists the same choices."""

    @property
    def excess_m(self) -> float:
        return self.driven_m - self.progress_m

    def as_json(self) -> dict:
        return {**asdict(self), "excess_m": round(self.excess_m, 3)}


@dataclass(frozen=True)
class ChoiceTotals:
    """All the choices of a run, and how much of their excess the costliest tenth holds: the
    more it holds, the more a few frames explain the run's waste."""

    episodes: int
    """Episodes whose lines list their choices (an older file's lines list none)."""
    choices: int
    fallbacks: int
    driven_m: float
    excess_m: float
    """Over the choices whose progress is known."""
    costliest_tenth_m: float
    """The excess of the costliest tenth of those choices (at least one)."""

    @property
    def costliest_tenth_share(self) -> float | None:
        return self.costliest_tenth_m / self.excess_m if self.excess_m > 0 else None

    def as_json(self) -> dict:
        share = self.costliest_tenth_share
        return {**{k: round(v, 3) if isinstance(v, float) else v
                   for k, v in asdict(self).items()},
                "costliest_tenth_share": None if share is None else round(share, 3)}

    @classmethod
    def from_json(cls, data: dict) -> ChoiceTotals:
        return cls(**{k: v for k, v in data.items() if k != "costliest_tenth_share"})

    def text(self) -> str:
        share = self.costliest_tenth_share
        held = "" if share is None else (
            f"; the costliest tenth of the choices holds {100 * share:.0f} % of it")
        fallbacks = f" ({self.fallbacks} of them fallbacks no VLM chose)" if self.fallbacks else ""
        return (f"{self.choices} choices in {self.episodes} episodes{fallbacks}, "
                f"{self.driven_m:.1f} m driven on them, {self.excess_m:.1f} m of excess{held}.")


def choice_totals(lines: list[dict]) -> ChoiceTotals | None:
    """Every choice of ``lines`` added up; None when no line lists its choices."""
    listed = [(line.get("evidence") or {}).get("decisions") for line in lines]
    listed = [decisions for decisions in listed if decisions is not None]
    every = [d for decisions in listed for d in decisions]
    if not listed:
        return None
    excesses = [d.excess_m for d in costliest_decisions(lines, count=None)]
    tenth = excesses[:math.ceil(len(excesses) / 10)]
    return ChoiceTotals(len(listed), len(every), sum(bool(d["fallback"]) for d in every),
                        sum(float(d["driven_m"]) for d in every), sum(excesses), sum(tenth))


def costliest_decisions(lines: list[dict], count: int | None = SHOWN) -> list[CostlyDecision]:
    """The ``count`` choices (None: all) with the largest excess over all result lines,
    largest first (ties in episode and step order). Failures count too: a choice that led away is as
    wrong there. Lines without decisions (older files, error lines) and choices whose
    progress is unknown give none."""
    found = []
    for line in lines:
        scene, episode = result_key(line)
        for decision in (line.get("evidence") or {}).get("decisions") or []:
            if decision.get("progress_m") is None:
                continue
            found.append(CostlyDecision(
                scene, episode, str(line.get("goal")), bool(line.get("success")),
                int(decision["step"]), str(decision["choice"]), bool(decision["fallback"]),
                float(decision["driven_m"]), float(decision["progress_m"]),
                line.get("recording")))
    found.sort(key=lambda d: (-d.excess_m, d.scene_id, d.episode_id, d.step))
    return found[:count]
