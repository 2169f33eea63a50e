"""From result lines to ``summary.json``: SR, SPL, EoS overall, per scene and per category,
EoS spread across scenes, failure counts, VLM calls, where the path went (searching or
approaching, effinav.eval.path_split), the exploration choices that cost the most
(effinav.eval.decisions), and what was run.

An episode that raised counts as a failure (cause Others): it was asked for and not
achieved, so leaving it out would flatter the run. Fractions are 0..1 here; the report
prints percentages as the paper does.
"""

from __future__ import annotations

import re
import statistics
from collections import Counter

from effinav.eval.decisions import choice_totals, costliest_decisions
from effinav.eval.failures import FAILURE_CAUSES
from effinav.eval.metrics import EpisodeMetrics, Summary, aggregate, summarize
from effinav.eval.path_split import path_split
from effinav.eval.results import result_key


def _natural(text: str) -> list:
    """Sort key that puts generated/2 before generated/10: the lines arrive in the order
    their episodes finished, the summary lists scenes in a stable order."""
    return [(0, int(t), "") if t.isdigit() else (1, 0, t) for t in re.split(r"(\d+)", text)]


def line_metrics(line: dict) -> EpisodeMetrics:
    """The metrics record of one result line (an error line is a failure with SPL 0)."""
    return EpisodeMetrics(
        episode_id=str(line["episode_id"]), scene_id=str(line["scene_id"]),
        success=bool(line.get("success")), path_length=float(line.get("path_length") or 0.0),
        shortest_path=float(line.get("geodesic_distance") or 0.0),
        spl=float(line.get("spl") or 0.0),
    )


def summary_row(s: Summary) -> dict:
    return {"episodes": s.episodes, "SR": s.sr, "SPL": s.spl, "EoS": s.eos}


def summarize_run(lines: list[dict], run: dict) -> dict:
    """The summary.json document; ``run`` is what was run (agent, VLM, config, ...)."""
    if not lines:
        raise ValueError("no results to summarize")
    lines = sorted(lines, key=lambda line: [_natural(part) for part in result_key(line)])
    metrics = [line_metrics(line) for line in lines]
    report = aggregate(metrics)
    by_goal: dict[str, list[EpisodeMetrics]] = {}
    for line, m in zip(lines, metrics, strict=True):
        by_goal.setdefault(str(line.get("goal")), []).append(m)
    failures = Counter(line["failure"] for line in lines if line.get("failure"))
    by_category: dict[str, Counter] = {}
    for line in lines:
        if line.get("failure"):
            by_category.setdefault(str(line.get("goal")), Counter())[line["failure"]] += 1
    calls = [line["vlm_calls"] for line in lines if line.get("vlm_calls") is not None]
    return {
        **summary_row(report.overall),
        "errors": sum(1 for line in lines if line.get("error")),
        "per_scene": {scene: summary_row(s) for scene, s in report.per_scene.items()},
        "eos_across_scenes": {
            "median": report.eos_median, "mean": report.eos_mean, "cv": report.eos_cv,
            "scenes_without_eos": report.scenes_without_eos,
        },
        "per_category": {goal: summary_row(summarize(ms)) for goal, ms in sorted(by_goal.items())},
        "failures": {cause: failures.get(cause, 0) for cause in FAILURE_CAUSES},
        "failures_by_category": {
            goal: {cause: c.get(cause, 0) for cause in FAILURE_CAUSES}
            for goal, c in sorted(by_category.items())
        },
        "vlm_calls_per_episode": statistics.median(calls) if calls else None,
        "episodes_with_vlm_errors": sum(
            1 for line in lines if (line.get("evidence") or {}).get("vlm_errors")),
        "episodes_with_grounding_errors": sum(
            1 for line in lines if (line.get("evidence") or {}).get("grounding_errors")),
        "path_split": split.as_json() if (split := path_split(lines)) else None,
        "choice_totals": totals.as_json() if (totals := choice_totals(lines)) else None,
        "costliest_decisions": [d.as_json() for d in costliest_decisions(lines)],
        "failed_episodes": [failed_episode(line) for line in lines if line.get("failure")],
        **run,
    }


def failed_episode(line: dict) -> dict:
    """What the report lists of one failure: which episode, why, its recording if kept, and
    the command that runs it alone (null in a line written before lines kept one)."""
    return {key: line.get(key) for key in ("episode_id", "scene_id", "goal", "failure",
                                            "failure_detail", "steps", "recording", "command")}
