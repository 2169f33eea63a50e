"""The paper's failure taxonomy, decided per episode from its evidence (effinav.eval.evidence).

Every episode gets exactly one cause; a success gets ``None``. Rules, first match wins:

1. **Others (error)**: the episode raised (a scene that cannot be built, a VLM server that
   went away, a bug); the error message is the detail.
2. **Category Mismatch**: the agent turned a detection whose true category is not the goal
   into its goal region and still held that region at the end (it stopped there, or was
   driving to it when the steps ran out). The detector fired on the wrong object.
3. **Semantic Understanding**: the goal was in front of the agent and it did not understand
   so: (a) in some frame a goal instance was big and near enough for the detector to report
   it (the ground-truth detector's own size and depth thresholds), yet no detection of the
   real goal ever came; or (b) at one or more VLM decisions the goal clearly showed inside an
   offered region and the VLM never settled on such a region.
4. **Constraint Map**: the agent stopped because no reachable frontier or region was left
   (it explored all the space its map let it reach) without finding the goal.
5. **Timeout**: the step limit was hit while the agent was still exploring (it had no goal
   region).
6. **Others**: anything else: stopped at the detected goal but outside the success distance
   (map or projection error; or, metres from any goal the episode counts, at another instance
   of the category or with goal points far off), detected the goal but did not reach it
   before the step limit (approach or planning), an episode cut short (recording ran out,
   interrupted).

Mismatch outranks Semantic Understanding because committing to the wrong object is what ended
the episode; both outrank Constraint Map and Timeout because those describe how the episode
ended, not why the goal was missed. Rules 3a and 3b need simulator ground truth (the semantic
image); on real data they never fire.
"""

from __future__ import annotations

from effinav.agents.exploring import EXPLORED_ALL
from effinav.eval.evidence import EpisodeEvidence

CONSTRAINT_MAP = "Constraint Map"
SEMANTIC = "Semantic Understanding"
MISMATCH = "Category Mismatch"
TIMEOUT = "Timeout"
OTHERS = "Others"
FAILURE_CAUSES = (CONSTRAINT_MAP, SEMANTIC, MISMATCH, TIMEOUT, OTHERS)
"""In the order of the paper's failure figure."""

def classify_failure(ev: EpisodeEvidence) -> tuple[str | None, str]:
    """``(cause, detail)``: the cause (None for a success) and one line saying why."""
    if ev.success:
        return None, ""
    if ev.error:
        return OTHERS, f"error: {ev.error}"
    if ev.committed and ev.mismatched and ev.stop_reason in ("agent_stop", "max_steps"):
        ending = "stopped there" if ev.stop_reason == "agent_stop" else "ran out of steps"
        return MISMATCH, (f"took a {' / '.join(ev.mismatched)} for the {ev.goal}, drove to it "
                          f"and {ending}")
    if ev.goal_recognisable_steps and not ev.goal_detected_steps:
        return SEMANTIC, (f"the {ev.goal} was recognisably in view at {ev.goal_recognisable_steps}"
                          " step(s) but never detected")
    if ev.goal_offered_decisions and not ev.goal_chosen_decisions:
        return SEMANTIC, (f"the {ev.goal} showed in an offered region at "
                          f"{ev.goal_offered_decisions} VLM decision(s); none chose it")
    if ev.stop_reason == "agent_stop" and ev.final_reason.startswith(EXPLORED_ALL):
        times = {1: "once", 2: "twice"}.get(ev.bumps_forgotten, f"{ev.bumps_forgotten} times")
        bumps = (f" ({ev.collision_events} collisions, their marks forgotten {times})"
                 if ev.bumps_forgotten else "")
        return CONSTRAINT_MAP, (f"explored all reachable space without finding the "
                                f"{ev.goal}{bumps}")
    if ev.stop_reason == "max_steps" and not ev.committed:
        return TIMEOUT, f"step limit hit while exploring ({ev.final_mode}: {ev.final_reason})"
    return OTHERS, _other_detail(ev)


FAR_FROM_GOAL = 1.0
"""Metres by path to the success region beyond which a stop at a detected goal is not "just
outside" it (those leave 0.15 m at most in the evaluations of the README)."""


def _other_detail(ev: EpisodeEvidence) -> str:
    if ev.committed and ev.stop_reason == "agent_stop":
        left = ev.distance_to_goal_at_end
        if left is not None and left > FAR_FROM_GOAL:
            return (f"stopped at a detected {ev.goal} {left:.1f} m by path from every "
                    f"{ev.goal} the episode counts (another instance, or goal points far off)")
        return f"stopped at the detected {ev.goal} but outside the success distance"
    if ev.committed and ev.stop_reason == "max_steps":
        return f"detected the {ev.goal} but did not reach it before the step limit"
    if ev.stop_reason in ("env_end", "interrupted"):
        return f"episode cut short ({ev.stop_reason})"
    stuck = f", {ev.stuck_recoveries} stuck recoveries" if ev.stuck_recoveries else ""
    return f"{ev.stop_reason}: {ev.final_reason or 'no reason given'}{stuck}"
