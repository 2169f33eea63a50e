"""A batch evaluation run: its output folder, resuming, progress, and the final outputs.

The folder holds ``run.json`` (what is being run), ``results.jsonl`` (one line per finished
episode, written only here, in this process), and once the episodes are done
``summary.json``, ``report.md`` and the PNG plots, all rebuilt from results.jsonl; recordings
go to ``recordings/``. A resumed run must be the same run (agent, VLM, seed, detector,
episode file, config: effinav.eval.run_setup), else its lines would mix two experiments.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from app.commands.common import make_folder
from app.eval_worker import EvalOptions
from effinav.config import to_dict
from effinav.episodes.model import ObjectNavEpisode
from effinav.eval.plots import write_plots
from effinav.eval.report import render_report
from effinav.eval.results import RESULTS_FILE, ResultsWriter, load_results, result_key
from effinav.eval.run_setup import setup_differences
from effinav.eval.summary import summarize_run
from effinav.vlm.factory import backend_name

RUN_FILE = "run.json"
STAND_IN_VLMS = {"oracle": "offline ground-truth stand-in (reads the simulator), not a real VLM"}
"""VLM backends that are stand-ins, and how the summary labels them."""


@dataclass
class EvalRun:
    """One ``effinav eval`` invocation: which episodes, how, where to, with what."""

    episodes: list[ObjectNavEpisode]
    options: EvalOptions
    out: Path
    episodes_file: str
    workers: int
    resume: bool = False
    ray_address: str | None = None


def describe_run(run: EvalRun) -> dict:
    """run.json: what was run, including the resolved config; the oracle is labelled."""
    o = run.options
    vlm = o.vlm if o.agent == "effinav" else None
    # A replay handing over to the stand-in is labelled by the stand-in, which answers there.
    answering = (o.vlm_then or vlm) if vlm else None
    backend = backend_name(answering) if answering else None
    return {
        "agent": o.agent, "vlm": vlm, "vlm_stand_in": backend in STAND_IN_VLMS,
        "vlm_note": STAND_IN_VLMS.get(backend), "vlm_url": o.vlm_url if vlm else None,
        "vlm_model": o.vlm_model if vlm else None, "seed": o.seed,
        "vlm_then": o.vlm_then if vlm else None, "detector": o.detector,
        "segmenter": o.segmenter,
        "episodes_file": run.episodes_file, "max_steps": o.config.episode.max_steps,
        "config": json.loads(json.dumps(to_dict(o.config))),
    }


def _check_unique(episodes: list[ObjectNavEpisode], source: str) -> None:
    seen: set[tuple[str, str]] = set()
    for e in episodes:
        key = (e.scene_id, e.episode_id)
        if key in seen:
            raise ValueError(f"{source}: episode {e.episode_id!r} of scene {e.scene_id!r} "
                             "appears twice; results are keyed by (scene_id, episode_id)")
        seen.add(key)


def evaluate(run: EvalRun) -> dict:
    """Run every episode not yet in results.jsonl, then write the summary, report, plots."""
    _check_unique(run.episodes, run.episodes_file)
    make_folder(run.out, "--out")  # not the episode file, say
    info = describe_run(run)
    done = _prepare(run, info)
    keys = {result_key(line) for line in done}
    todo = [e for e in run.episodes if (e.scene_id, e.episode_id) not in keys]
    lines = list(done)
    progress = tqdm(total=len(done) + len(todo), initial=len(done), unit="ep", desc="eval",
                    file=sys.stderr, dynamic_ncols=True)
    try:
        with ResultsWriter(run.out / RESULTS_FILE) as writer:
            for line in _lines(run, todo):
                writer.write(line)
                lines.append(line)
                progress.set_postfix_str(_so_far(lines), refresh=False)
                progress.update()
    finally:
        progress.close()
    return write_outputs(run.out, lines, info)


def write_outputs(out: Path, lines: list[dict], info: dict) -> dict:
    summary = summarize_run(lines, info)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    (out / "report.md").write_text(render_report(summary))
    write_plots(summary, out)
    return summary


def _prepare(run: EvalRun, info: dict) -> list[dict]:
    """The lines already done (resume), after checking the folder holds this same run."""
    results, run_file = run.out / RESULTS_FILE, run.out / RUN_FILE
    if not run.resume:
        if results.exists() and results.stat().st_size > 0:
            raise ValueError(f"{run.out} already holds results: pass --resume to continue "
                             "that run, or choose another --out")
        run_file.write_text(json.dumps(info, indent=2) + "\n")
        return []
    before = read_run_file(run_file)
    if before is not None:
        changed = [name for name, _, _ in setup_differences(before, info)]
        if changed:
            raise ValueError(f"--resume: {run.out} holds a different run (changed: "
                             f"{', '.join(changed)}); choose another --out")
    else:
        run_file.write_text(json.dumps(info, indent=2) + "\n")
    return load_results(results, repair=True)


def read_run_file(path: Path) -> dict | None:
    """A run folder's run.json (None when there is none). One that is not a JSON object is
    a ValueError naming it: a resume or a comparison cannot tell what was run without it."""
    if not path.exists():
        return None
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path} is not valid JSON ({exc}); it says what the run was, so "
                         "restore it, or delete it to take this run as it is") from None
    if not isinstance(info, dict):
        raise ValueError(f"{path} is not a run description: expected a JSON object")
    return info


def _lines(run: EvalRun, todo: list[ObjectNavEpisode]) -> Iterator[dict]:
    if not todo:
        return iter(())
    if run.ray_address:
        from app.eval_ray import run_ray

        return run_ray(todo, run.options, run.ray_address, run.workers)
    from app.eval_pool import run_local

    return run_local(todo, run.options, run.workers)


def _so_far(lines: list[dict]) -> str:
    n = len(lines)
    sr = sum(bool(line.get("success")) for line in lines) / n
    spl = sum(float(line.get("spl") or 0.0) for line in lines) / n
    return f"SR {sr:.2f} SPL {spl:.2f}"
