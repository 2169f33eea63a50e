"""``effinav compare``: two runs side by side in one recording, and where they part ways.

Both recordings are re-logged chunk by chunk under ``a/`` and ``b/`` (Rerun's
``Chunk.with_entity_path``: rows, timelines and data untouched), so their ``step`` timelines
line up and one scrub moves both; the split blueprint shows them next to each other with their
curves overlaid. The summary says how each ended (outcome, steps, path length), how many
exploration targets each chose and what they cost (``effinav inspect`` lists them), and the
first step where the decisions diverge: a different set of regions left out before the VLM was
asked, a VLM exchange that chose otherwise, or a different action. It is also logged, as
markdown, at ``compare/summary``.
"""

from __future__ import annotations

import json
from pathlib import Path

import rerun as rr

from app.blueprint import COMPARED_METRICS, compare_blueprint
from app.commands.common import add_parser
from app.recording_reader import (
    Recording,
    actions,
    by_excess,
    choices,
    choices_logged,
    episode_info,
    exchanges,
    last_scalar,
    not_offered,
    outcome,
    vlm_text,
)
from app.sinks import APPLICATION_ID, file_sink, safe_name
from effinav.eval.run_setup import differences_text, setup_differences

SIDES = ("a", "b")
SUMMARY_CONTENT = ["/agent/action", "/agent/not_offered", "/vlm/**", "/episode/outcome",
                   "/episode/info", "/metrics/path_length", "/agent/choice", "/agent/mode",
                   "/metrics/distance_to_goal"]
"""All a summary reads; only a side-by-side file needs every image of both runs."""
SIDE_COLOURS = {"a": (31, 119, 180), "b": (255, 127, 14)}
EPISODE_KEYS = ("scene_id", "episode_id", "goal")
"""What makes two runs the same episode, so that their steps can be compared."""


def register(sub) -> None:
    parser = add_parser(
        sub, "compare", "Put two recordings side by side and find where they diverge.",
        "effinav compare recordings/frontier-a.rrd recordings/effinav-a.rrd --out /tmp/ab.rrd",
    )
    parser.add_argument("a", metavar="A.rrd", help="first recording (shown under a/)")
    parser.add_argument("b", metavar="B.rrd", help="second recording (shown under b/)")
    parser.add_argument("--out", metavar="C.rrd",
                        help="side-by-side recording to write (default: none, summary only)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.set_defaults(handler=main)


def main(args) -> int:
    if args.out and Path(args.out).resolve() in (Path(args.a).resolve(), Path(args.b).resolve()):
        raise ValueError(f"--out {args.out} is one of the recordings compared; writing it would "
                         "replace that run's recording: give another file")
    content = None if args.out else SUMMARY_CONTENT
    runs = (Recording(args.a, content), Recording(args.b, content))
    summary = compare(*runs)
    if args.out:
        write_side_by_side(runs, summary, Path(args.out))
        summary["recording"] = args.out
    print(json.dumps(summary, default=str) if args.json else summary_markdown(summary))
    return 0


def compare(a: Recording, b: Recording) -> dict:
    """Outcome, steps and path length of each run, and their first divergent step."""
    facts = {"a": run_facts(a), "b": run_facts(b)}
    return {
        **facts, "same_episode": facts["a"]["episode"] == facts["b"]["episode"],
        "set_up": set_up_differences(a, b), "first_divergence": first_divergence(a, b),
    }


def set_up_differences(a: Recording, b: Recording) -> list[list] | None:
    """``[name, a's value, b's value]`` for the VLM and each setting the two runs differ in
    (the rule of eval --compare, effinav.eval.run_setup); None when a recording keeps no
    config. Two runs of one episode that part at a step part for what was changed: this says
    what that was, a change nobody meant (another step limit) included. The VLM is compared
    only where both recordings say which answered (older ones do not)."""
    infos = [episode_info(recording) or {} for recording in (a, b)]
    if any("config" not in info for info in infos):
        return None
    vlm_known = all("vlm" in info for info in infos)
    setups = [{**((info["vlm"] or {"vlm": None}) if vlm_known else {}),
               "config": info["config"]} for info in infos]
    return [list(change) for change in setup_differences(*setups)]


def run_facts(recording: Recording) -> dict:
    result = outcome(recording) or {}
    path_length = result.get("path_length")
    if path_length is None:
        path_length = last_scalar(recording, "metrics/path_length")
    info = episode_info(recording) or result
    chosen = choices(recording)
    known = by_excess(chosen)
    return {
        "file": str(recording.path), "recording_id": recording.recording_id,
        "episode": {key: info.get(key) for key in EPISODE_KEYS},
        "vlm": vlm_text(info.get("vlm")),
        "success": result.get("success"), "stop_reason": result.get("stop_reason"),
        "spl": result.get("spl"), "steps": result.get("steps", len(actions(recording))),
        "path_length": path_length,
        "choices": len(chosen) if choices_logged(recording) else None,
        "choice_excess_m": round(sum(c["excess_m"] for c in known), 3) if known else None,
        "costliest_choice_step": known[0]["step"] if known else None,
    }


DECIDED = ("not offered", "vlm", "action")
"""What a step decided, compared in this order: the regions dropped before the VLM was asked
come first, since two runs that offer different regions can still ask and choose alike."""


def decisions(recording: Recording) -> dict[int, dict]:
    """step -> what was decided there: the regions not offered to the VLM (region, why, view),
    each VLM exchange's verdict (a grounding question's: its answer, the boxes) and the
    action."""
    found: dict[int, dict] = {step: {"action": action}
                              for step, action in actions(recording).items()}
    for left_out in not_offered(recording):
        found.setdefault(left_out["step"], {}).setdefault("not offered", []).append(
            [left_out["region"], left_out["why"], left_out["view"]])
    for exchange in exchanges(recording):
        verdict = {"module": exchange["module"], "parsed": exchange.get("parsed"),
                   "accepted": exchange.get("accepted")}
        if exchange["module"] == "detect":  # parsed nothing: what it decided is its boxes
            verdict = {"module": "detect", "answer": exchange.get("raw_answer")}
        found.setdefault(exchange["step"], {}).setdefault("vlm", []).append(verdict)
    return found


def first_divergence(a: Recording, b: Recording) -> dict | None:
    """The first step whose decisions differ (or that only one run reached), else None."""
    left, right = decisions(a), decisions(b)
    for step in sorted(set(left) | set(right)):
        mine, theirs = left.get(step), right.get(step)
        if mine is None or theirs is None:
            return {"step": step, "what": "only one run got here", "a": mine, "b": theirs}
        for what in DECIDED:
            if mine.get(what) != theirs.get(what):
                return {"step": step, "what": what, "a": mine.get(what), "b": theirs.get(what)}
    return None


def write_side_by_side(runs: tuple[Recording, Recording], summary: dict, out: Path) -> None:
    """Both runs under a/ and b/ in one .rrd, with the split blueprint and the summary."""
    sink = file_sink(out)  # a folder or an unwritable path: one line, before any work
    ids = "-".join(safe_name(run.recording_id) for run in runs)
    stream = rr.RecordingStream(APPLICATION_ID, recording_id=f"compare/{ids}")
    stream.set_sinks(sink, default_blueprint=compare_blueprint(*SIDES))
    for side, run in zip(SIDES, runs, strict=True):
        rr.send_chunks(
            [chunk.with_entity_path(f"/{side}{chunk.entity_path}") for chunk in run.chunks()
             if not chunk.entity_path.startswith("/__properties")],
            recording=stream,
        )
        for name in COMPARED_METRICS:  # overlaid curves: one colour per run, named by run
            stream.log(f"{side}/metrics/{name}", rr.SeriesLines(
                colors=[SIDE_COLOURS[side]], names=[f"{side}: {name}"]), static=True)
    stream.log("compare/summary", rr.TextDocument(summary_markdown(summary),
                                                  media_type="text/markdown"), static=True)
    stream.flush()
    stream.disconnect()  # closes the file with its footer: readers need not scan it


def summary_markdown(summary: dict) -> str:
    lines = ["# Comparison", "", "| | a | b |", "| --- | --- | --- |"]
    for key in ("recording_id", "vlm", "success", "stop_reason", "spl", "steps", "path_length",
                "choices", "choice_excess_m", "costliest_choice_step"):
        cells = [_cell(summary[side].get(key)) for side in SIDES]
        lines.append(f"| {key} | {cells[0]} | {cells[1]} |")
    divergence = summary["first_divergence"]
    lines.append("")
    changed = summary["set_up"]
    if changed is not None:
        lines += [f"Set up differently (a -> b): {differences_text(changed)}." if changed
                  else "Set up alike: the same settings, and the same VLM where both "
                  "recordings say which answered.", ""]
    if not summary["same_episode"]:
        episodes = [", ".join(f"{k} {summary[side]['episode'][k]}" for k in EPISODE_KEYS)
                    for side in SIDES]
        lines += [f"**Not the same episode** (a: {episodes[0]}; b: {episodes[1]}): the steps "
                  "line up by number only, so where they diverge says little.", ""]
    if divergence is None:
        lines.append("The runs took the same decisions at every step.")
    else:
        lines += [f"**First divergence at step {divergence['step']}** ({divergence['what']}):",
                  f"* a: `{json.dumps(divergence['a'])}`", f"* b: `{json.dumps(divergence['b'])}`"]
    return "\n".join(lines) + "\n"


def _cell(value) -> str:
    return f"{value:.3f}" if isinstance(value, float) else str(value)
