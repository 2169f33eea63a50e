"""``report.md``: a run's summary as the paper's tables, in percent as the paper prints them.

Tables: the baseline comparison (method | episodes | SR | SPL | EoS), the per-scene table
(scene | episodes | SR | SPL | EoS, with an Avg row), EoS across scenes, per category, where
the path went (searching or approaching), the costliest exploration choices, the failure
causes overall and by category, and each failed episode with the command that runs it alone.
The PNG plots sit beside it and are linked.
"""

from __future__ import annotations

import shlex
from pathlib import PurePath

from effinav.eval.decisions import ChoiceTotals
from effinav.eval.failures import FAILURE_CAUSES
from effinav.eval.path_split import PathSplit

PLOTS = {"per_scene.png": "SR and SPL per scene", "eos.png": "EoS across scenes",
         "failures.png": "failure causes by goal category"}


def pct(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:.1f}"


def table(header: list[str], rows: list[list]) -> list[str]:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return lines


def method_name(summary: dict) -> str:
    vlm = summary.get("vlm")
    if not vlm:
        return str(summary.get("agent"))
    note = " (stand-in)" if summary.get("vlm_stand_in") else ""
    return f"{summary.get('agent')} + {vlm}{note}"


def render_report(summary: dict) -> str:
    s = summary
    out = [f"# Evaluation: {method_name(s)}", ""]
    out += [f"* episodes: {s['episodes']} ({s['errors']} raised an error)",
            f"* episode file: `{s.get('episodes_file')}`, step limit {s.get('max_steps')}"]
    if s.get("vlm_note"):
        out.append(f"* VLM: {s['vlm']}: {s['vlm_note']}")
    if s.get("detector") not in (None, "auto"):
        segmenter = f", masks from {s['segmenter']}" if s.get("segmenter") else ""
        out.append(f"* goal detector: {s['detector']}{segmenter} (--detector)")
    if s.get("vlm_calls_per_episode") is not None:
        out.append(f"* VLM calls per episode (median): {s['vlm_calls_per_episode']:g}")
    if s.get("episodes_with_vlm_errors"):
        out.append(f"* **{s['episodes_with_vlm_errors']} episode(s) had VLM questions with no "
                   "answer** (the agent fell back to the nearest frontier there)")
    if s.get("episodes_with_grounding_errors"):
        out.append(f"* **{s['episodes_with_grounding_errors']} episode(s) had grounding "
                   "questions with no answer** (the VLM detector saw nothing there)")
    out += ["", "## Overall", "", "SR, SPL and EoS in percent (EoS = SPL / SR).", ""]
    out += table(["Method", "episodes", "SR↑", "SPL↑", "EoS↑"],
                 [[method_name(s), s["episodes"], pct(s["SR"]), pct(s["SPL"]), pct(s["EoS"])]])
    out += ["", "## Per scene", ""]
    rows = [[f"`{scene}`", r["episodes"], pct(r["SR"]), pct(r["SPL"]), pct(r["EoS"])]
            for scene, r in s["per_scene"].items()]
    rows.append(["**Avg**", s["episodes"], pct(s["SR"]), pct(s["SPL"]), pct(s["EoS"])])
    out += table(["scene", "episodes", "SR↑", "SPL↑", "EoS↑"], rows)
    eos = s["eos_across_scenes"]
    cv = "-" if eos["cv"] is None else f"{eos['cv']:.3f}"
    out += ["", f"EoS across scenes: median {pct(eos['median'])}, mean {pct(eos['mean'])}, "
                f"coefficient of variation {cv}."]
    if eos["scenes_without_eos"]:
        out.append(f"Left out (SR = 0, EoS undefined): {len(eos['scenes_without_eos'])} "
                   f"scene(s): " + ", ".join(f"`{x}`" for x in eos["scenes_without_eos"]))
    out += ["", "## Per goal category", ""]
    out += table(["category", "episodes", "SR↑", "SPL↑", "EoS↑"],
                 [[goal, r["episodes"], pct(r["SR"]), pct(r["SPL"]), pct(r["EoS"])]
                  for goal, r in s["per_category"].items()])
    if s.get("path_split"):
        out += ["", "## Where the path went", "", SPLIT_NOTE, ""]
        out += split_table([(method_name(s), PathSplit.from_json(s["path_split"]))])
    if s.get("costliest_decisions"):
        out += ["", "## Costliest decisions", "", DECISIONS_NOTE, ""]
        if s.get("choice_totals"):
            out += [ChoiceTotals.from_json(s["choice_totals"]).text(), ""]
        out += decisions_table(s["costliest_decisions"])
    out += _failure_tables(s)
    out += ["", "## Plots", ""]
    out += [f"![{title}]({name})" for name, title in PLOTS.items()]
    return "\n".join(out) + "\n"


SPLIT_NOTE = ("Each success's moves, split by the mode of the step that made them: "
              "approaching (driving a planned path to the goal region) or searching (all "
              "else), each set against the progress it made toward the goal by geodesic "
              "distance. The excesses are the metres SPL lost; searching is where the exploration "
              "decisions spend them. The fallback columns are the part of the search driven to "
              "a nearest frontier because the decision loop accepted no region: search no VLM "
              "chose.")


DECISIONS_NOTE = ("The exploration choices whose search moves drove furthest beyond the progress "
                  "they made toward the goal (geodesic metres), over every episode. Each owns "
                  "the search moves up to the next choice. To look at one, take its recording "
                  "(where the run kept it) or record its episode (`effinav run --episodes FILE "
                  "--scene-id SCENE --episode-id ID ...`, or the evaluation again with "
                  "`--record all`; a kept recording's `effinav inspect` prints the exact "
                  "command): "
                  "`effinav inspect REC.rrd` lists its choices with these metres, and "
                  "`effinav inspect REC.rrd --step N` (or the viewer at that step) shows what "
                  "the VLM was shown and answered.")


def decisions_table(decisions: list[dict]) -> list[str]:
    """The summary's ``costliest_decisions`` (effinav.eval.decisions) as a table."""
    return table(
        ["episode", "scene", "goal", "success", "step", "choice", "driven m",
         "toward the goal m", "excess m", "recording"],
        [[d["episode_id"], f"`{d['scene_id']}`", d["goal"], "yes" if d["success"] else "no",
          d["step"], d["choice"], *map(_metres, (d["driven_m"], d["progress_m"], d["excess_m"])),
          _recording(d.get("recording"))]
         for d in decisions])


def _recording(path: str | None) -> str:
    """A kept recording by file name (they all lie in the run's recordings/), else "-"."""
    return "-" if not path else f"`recordings/{PurePath(path).name}`"


def split_table(rows: list[tuple[str, PathSplit]]) -> list[str]:
    """Searching against approaching, one row per named run (effinav.eval.path_split)."""
    return table(
        ["run", "successes", "searching: driven m", "toward the goal m", "excess m",
         "of which on fallbacks: driven m", "excess m",
         "approaching: driven m", "toward the goal m", "excess m"],
        [[name, s.episodes, *map(_metres, (
            s.search_driven, s.search_progress, s.search_excess, s.fallback_driven,
            s.fallback_excess, s.approach_driven, s.approach_progress, s.approach_excess))]
         for name, s in rows])


def _metres(value: float | None) -> str:
    """One decimal, or "-" for a sum some episode could not give (an older results file)."""
    return "-" if value is None else f"{value:.1f}"


def _failure_tables(s: dict) -> list[str]:
    failed = sum(s["failures"].values())
    out = ["", "## Failures", "", f"{failed} failure(s) of {s['episodes']} episodes.", ""]
    out += table(["cause", "episodes", "% of failures"],
                 [[cause, n, pct(n / failed) if failed else "-"]
                  for cause, n in s["failures"].items()])
    if s["failures_by_category"]:
        out += ["", "By goal category:", ""]
        out += table(["category", *FAILURE_CAUSES],
                     [[goal, *(counts[c] for c in FAILURE_CAUSES)]
                      for goal, counts in s["failures_by_category"].items()])
    failed = s.get("failed_episodes") or []
    if failed:
        out += ["", "The failed episodes:", ""]
        out += table(["episode", "scene", "goal", "cause", "why", "steps", "recording"],
                     [[f["episode_id"], f"`{f['scene_id']}`", f["goal"], f["failure"],
                       f["failure_detail"] or "", f["steps"], _recording(f["recording"])]
                      for f in failed])
        commands = [shlex.join(f["command"]) for f in failed if f["command"]]
        if commands:
            out += ["", "Each command runs one of them alone, with the same agent, VLM and "
                    "settings, and records it (add `--out FILE.rrd` to say where), in the "
                    "order of the table:", "", "```", *commands, "```"]
    return out
