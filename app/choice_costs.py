"""What each exploration choice cost, from per-step curves: one rule for the logger (which
writes the costs into the recording when the episode ends, for the viewer's choices table)
and the recording reader (which recomputes them for ``effinav inspect``, older recordings
included), so the two always agree.

The rule is effinav.eval.evidence's: the search moves after a choice, up to the next one,
belong to it; moves made in the approach belong to no choice. ``driven_m`` is what the path
length grew by, ``progress_m`` what the distance to the goal shrank by (None once a step
lacks it, as on a robot), ``excess_m`` the one less the other.
"""

from __future__ import annotations


def choice_costs(choice_steps: list[int], path: dict[int, float], distance: dict[int, float],
                 mode_changes: dict[int, str]) -> list[dict]:
    """One ``{"step", "driven_m", "progress_m", "excess_m"}`` per step of ``choice_steps``
    (sorted), metres rounded to the millimetre. ``path`` and ``distance`` map a step to the
    path length and distance to the goal logged there; ``mode_changes`` maps a step to the
    mode the agent switched to there."""
    found = [{"step": step, "driven_m": 0.0, "progress_m": 0.0} for step in choice_steps]
    steps = sorted(path)  # every logged step has a path length
    made, mode = 0, None  # how many choices were made by the step at hand; its mode
    for here, there in zip(steps, steps[1:], strict=False):  # the move from here to there
        mode = mode_changes.get(here, mode)
        while made < len(found) and found[made]["step"] <= here:
            made += 1
        if made == 0 or mode == "approach":
            continue
        choice = found[made - 1]
        choice["driven_m"] += path[there] - path[here]
        known = here in distance and there in distance
        if known and choice["progress_m"] is not None:
            choice["progress_m"] += distance[here] - distance[there]
        else:
            choice["progress_m"] = None
    for choice in found:
        progress = choice["progress_m"]
        choice["excess_m"] = None if progress is None else round(choice["driven_m"] - progress, 3)
        choice["driven_m"] = round(choice["driven_m"], 3)
        choice["progress_m"] = None if progress is None else round(progress, 3)
    return found
