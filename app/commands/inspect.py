"""``effinav inspect``: what a recording says happened, without opening the viewer.

Every VLM exchange (step, module, answer, parsed value, accepted, retries, latency), every
anomaly or notable event, every candidate region dropped before the VLM was asked (and why),
every exploration target chosen with the metres driven on it and the progress they made (the
costliest is where to look first), and the episode outcome, read back from the .rrd itself.
``--step N --dump DIR`` writes the exact images the VLM was sent at step N, and the camera
frame, as PNG files, with that step's exchanges as JSON: enough to re-ask the question outside
the agent. ``--answers FILE`` writes every reply as a replay file (app.answer_file), to run the
episode again with one answer changed (``--change N=ANSWER`` makes that change).
"""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import cv2
import numpy as np

from app.answer_file import hand_over_spec, parse_change, write_answer_file
from app.commands.common import add_parser, make_folder, rounded
from app.recording_reader import (
    Recording,
    by_excess,
    camera_rgb,
    choices,
    choices_logged,
    episode_info,
    events,
    exchanges,
    not_offered,
    outcome,
    vlm_images,
    vlm_text,
)
from app.rerun_command import asking_replay

SUMMARY_CONTENT = ["/vlm/**", "/events", "/episode/outcome", "/episode/info", "/camera/rgb",
                   "/agent/not_offered", "/agent/choice", "/agent/mode",
                   "/metrics/path_length", "/metrics/distance_to_goal"]
"""What a listing needs; depth, segmentation and map images stay on disk."""


def register(sub) -> None:
    parser = add_parser(
        sub, "inspect",
        "List a recording's VLM exchanges, anomalies, regions not offered, choices and outcome.",
        "effinav inspect recordings/frontier-generated_3-0.rrd --step 12 --dump /tmp/step12",
    )
    parser.add_argument("recording", metavar="FILE.rrd", help="recording to read")
    parser.add_argument("--json", action="store_true",
                        help='print {"exchanges": [...], "anomalies": [...], '
                             '"not_offered": [...], "choices": [...], "outcome": {...}}')
    parser.add_argument("--step", type=int, help="only this step")
    parser.add_argument("--costliest", type=int, metavar="N",
                        help="only the N exploration choices with the largest excess, costliest "
                             "first, with what was asked and answered at their steps")
    parser.add_argument("--dump", metavar="DIR",
                        help="with --step: write that step's VLM images and camera frame here")
    parser.add_argument("--answers", metavar="FILE.jsonl",
                        help="write every VLM reply, in the order asked, as a replay file: "
                             "--vlm replay:FILE asks the run again (edit a line to see what "
                             "another answer would have done)")
    parser.add_argument("--change", metavar="N=ANSWER",
                        help="with --answers: exchange N (as listed) answers ANSWER and the "
                             "file ends there, for --vlm replay:FILE --vlm-then SPEC (2=yes, "
                             "1=3)")
    parser.set_defaults(handler=main)


def main(args) -> int:
    if args.dump and args.step is None:
        raise ValueError("--dump needs --step N: which step's images to write")
    if args.costliest is not None and args.step is not None:
        raise ValueError("give --step N or --costliest N, not both")
    if args.costliest is not None and args.costliest < 1:
        raise ValueError(f"--costliest must be at least 1, got {args.costliest}")
    if args.answers and (args.step is not None or args.costliest is not None):
        raise ValueError("--answers writes every reply of the run (a replay starts at the "
                         "first question): leave out --step and --costliest")
    if args.change and not args.answers:
        raise ValueError("--change needs --answers FILE: the replay file to write it into")
    change = parse_change(args.change) if args.change else None
    content = None if args.dump else SUMMARY_CONTENT
    recording = Recording(args.recording, content=content)
    report = summarise(recording, args.step, args.costliest)
    if args.answers:
        report["answers"] = answer_file_report(report, recording.path, Path(args.answers),
                                               change)
    if args.dump:
        report["dumped"] = dump_step(recording, args.step, Path(args.dump))
    if args.json:
        print(json.dumps(report, default=str))
    else:
        print_report(report)
    return 0


def answer_file_report(report: dict, recording: Path, path: Path,
                       change: tuple[int, str] | None) -> dict:
    """Write the replay file of ``report``'s exchanges (``change`` = (number, answer) made);
    what was written, the backend to hand over to, and the command that asks the run again
    with it (``run``), when the recording keeps its command and its run asked a VLM (a
    run that asked none refuses a ``--vlm``)."""
    answers = write_answer_file(report["exchanges"], path, str(recording), change)
    answers["then"] = hand_over_spec(report["vlm"])
    answers["recording"] = str(recording)
    if report["command"] and report["vlm"]:
        suffix = f"-change{change[0]}" if change else "-replayed"
        out = recording.with_name(f"{recording.stem}{suffix}.rrd")
        then = answers["then"] if change else None  # unchanged, the file covers the run
        answers["run"] = asking_replay(report["command"], str(path), then, str(out))
    return answers


def summarise(recording: Recording, step: int | None = None,
              costliest: int | None = None) -> dict:
    """The JSON report: exchanges, anomalies, regions not offered, exploration choices and
    outcome. Filtered to ``step`` if given (a choice made at that step, with its metres), or
    to the steps of the ``costliest`` choices, listed costliest first."""
    found = exchanges(recording)
    info = episode_info(recording) or {}
    anomalies = events(recording)
    left_out = not_offered(recording)
    chosen = choices(recording)
    if step is not None:
        _require_step(recording, step)
    if costliest is not None:
        ranked = by_excess(chosen)
        if chosen and not ranked:
            raise ValueError(f"--costliest ranks choices by the progress they made toward the "
                             f"goal, and {recording.path} holds no distance to it (a robot's "
                             "run): list the choices without --costliest")
        chosen = ranked[:costliest]
    if step is not None or costliest is not None:
        steps = {step} if step is not None else {c["step"] for c in chosen}
        found = [e for e in found if e["step"] in steps]
        anomalies = [a for a in anomalies if a["step"] in steps]
        left_out = [r for r in left_out if r["step"] in steps]
        chosen = [c for c in chosen if c["step"] in steps]
    return {
        "recording_id": recording.recording_id, "logged_steps": len(recording.steps()),
        "truncated": recording.truncated, "exchanges": found, "anomalies": anomalies,
        "not_offered": left_out, "choices": chosen, "outcome": outcome(recording),
        "choices_logged": choices_logged(recording), "costliest": costliest,
        "vlm": info.get("vlm"), "command": info.get("command"),
    }


def _require_step(recording: Recording, step: int) -> None:
    """A step the recording does not hold is an error, not an empty report."""
    steps = recording.steps()
    if step not in steps:
        held = f"it has steps {_span(steps)}" if steps else "it holds no steps: not an episode"
        raise ValueError(f"step {step} is not in {recording.path} ({held})")


def dump_step(recording: Recording, step: int, folder: Path) -> list[str]:
    """Write step ``step``'s VLM images and camera frame as PNG, and its exchanges as JSON."""
    _require_step(recording, step)
    make_folder(folder, "--dump")
    images = [(f"vlm_{name}", blob) for name, blob in vlm_images(recording, step)]
    rgb = camera_rgb(recording, step)
    if rgb is not None:
        images.append(("camera_rgb", rgb))
    written = []
    for name, blob in images:
        path = folder / f"step{step:04d}_{name}.png"
        image = cv2.imdecode(np.frombuffer(blob, np.uint8), cv2.IMREAD_COLOR)
        if image is None or not cv2.imwrite(str(path), image):
            raise ValueError(f"could not decode or write {name} of step {step}")
        written.append(str(path))
    path = folder / f"step{step:04d}_exchanges.json"
    step_exchanges = [e for e in exchanges(recording) if e["step"] == step]
    path.write_text(json.dumps(step_exchanges, indent=2, default=str))
    written.append(str(path))
    return written


def print_report(report: dict) -> None:
    result = report["outcome"]
    print(f"recording {report['recording_id']}: {report['logged_steps']} logged steps")
    if report["truncated"]:
        print(f"  the file ends in a torn message ({report['truncated']}); read up to it")
    if result is None:
        print("outcome: none logged (the run was killed before it ended)")
    else:
        verdict = {True: "success", False: "failure", None: "unknown"}[result.get("success")]
        print(f"outcome: {verdict}, {result.get('stop_reason')}, {result.get('steps')} steps, "
              f"path {rounded(result.get('path_length'), 2)} m, "
              f"SPL {rounded(result.get('spl'), 3)}")
    if report["vlm"]:
        print(f"VLM: {vlm_text(report['vlm'])}")
    if report["command"]:
        print(f"run again: {shlex.join(report['command'])}")
    print(f"VLM exchanges: {len(report['exchanges'])}")
    for e in report["exchanges"]:
        answer = " ".join(str(e.get("raw_answer") or e.get("error") or "").split())
        # A grounding answer is not judged here (accepted None): what it gave is its boxes.
        verdict = (f"{e.get('reason') or 'no answer':26s}" if e["module"] == "detect" else
                   f"parsed={e.get('parsed')!r:6s} accepted={e.get('accepted')!s:5s}")
        print(f"  #{e['number']:<3d} step {e['step']:4d} {e['module']:6s} {verdict} "
              f"retries={e.get('retries', 0)} "
              f"{float(e.get('latency_s') or 0.0):6.2f}s  {answer[:60]}")
    print(f"anomalies and events: {len(report['anomalies'])}")
    for a in report["anomalies"]:
        print(f"  step {a['step']:4d} {a['level']:5s} {a['kind']:18s} {a['message']}")
    print(f"regions not offered to the VLM: {len(report['not_offered'])}")
    for r in report["not_offered"]:
        print(f"  step {r['step']:4d} region {r['region']:3d} {r['why']:11s} (view {r['view']})")
    print_choices(report["choices"], report["choices_logged"], report.get("costliest"))
    for path in report.get("dumped", []):
        print(f"wrote {path}")
    if "answers" in report:
        print_answers(report["answers"])


def print_answers(answers: dict) -> None:
    """What --answers wrote, and the command line that asks the run again with it."""
    replay = f"--vlm replay:{answers['file']}"
    changed = answers.get("changed")
    if not answers["lines"]:
        print(f"wrote no VLM replies to {answers['file']}: the run asked the VLM nothing, so "
              "there is nothing to replay")
        return
    if changed is None:
        print(f"wrote {answers['lines']} VLM replies to {answers['file']}")
        how = replay
    else:
        then = answers["then"]
        how = f"{replay} " + (f"--vlm-then {then}" if then else "--vlm-then SPEC (the backend "
                              "that made the recording; it does not say which)")
        recorded = changed["recorded"]
        was = ("where it got no answer" if recorded is None else
               f"instead of {' '.join(recorded.split())[:60]!r}")
        print(f"wrote {answers['lines']} VLM replies to {answers['file']}, exchange "
              f"#{changed['number']} ({changed['module']} at step {changed['step']}) answering "
              f"{changed['answer']!r} {was}, and nothing after it")
    if "run" in answers:
        print(f"run it: {shlex.join(answers['run'])}")
        if changed is not None and not answers["then"]:
            print("(the recording does not say which VLM answered it live, so nothing takes "
                  "over after the change: add --vlm-then SPEC for one that does)")
        print(f"then: effinav compare {shlex.quote(answers['recording'])} "
              f"{shlex.quote(answers['run'][-1])}")
    else:  # a recording made before recordings kept their command
        print(f"run the episode again with the same flags and {how}, then effinav compare "
              "the two recordings")


def print_choices(chosen: list[dict], logged: bool = True, costliest: int | None = None) -> None:
    """The exploration choices in step order, the costliest (largest excess) marked; or, with
    ``costliest``, the ones ``summarise`` kept, costliest first."""
    if not logged:
        print("exploration choices: none logged (the agent explored, but this recording was "
              "made before effinav logged agent/choice)")
        return
    fallbacks = sum(c["fallback"] for c in chosen)
    among = f" ({fallbacks} of them fallbacks no VLM chose)" if fallbacks else ""
    which = f": {len(chosen)}" if costliest is None else f", the {len(chosen)} costliest"
    print(f"exploration choices{which}{among}, "
          f"{sum(c['driven_m'] for c in chosen):.1f} m driven on them")
    ranked = by_excess(chosen)
    worst = ranked[0] if ranked else None
    for c in chosen:
        progress = "progress ?" if c["progress_m"] is None else (
            f"progress {c['progress_m']:6.2f} m excess {c['excess_m']:6.2f} m")
        mark = "  <- costliest" if c is worst and c["excess_m"] > 0 else ""
        print(f"  step {c['step']:4d} {'fallback' if c['fallback'] else 'chosen':8s} "
              f"driven {c['driven_m']:6.2f} m {progress}  {c['choice'][:60]}{mark}")


def _span(steps: list[int]) -> str:
    return f"{steps[0]}..{steps[-1]}" if steps else "none"
