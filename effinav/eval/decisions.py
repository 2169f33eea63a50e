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


def costliest_decisions(lines: list[dict], count: int = SHOWN) -> list[CostlyDecision]:
    """The ``count`` choices with the largest excess over all result lines, largest first
    (ties in episode and step order). Failures count too: a choice that led away is as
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
