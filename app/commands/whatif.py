"""``effinav whatif``: each VLM decision of a recording answered otherwise, the episode run
again for each, and what every alternative would have cost or won (app.what_if)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from app.answer_file import hand_over_spec
from app.commands.common import add_parser, cpu_cores, int_at_least, make_folder, rounded
from app.recording_reader import Recording, episode_info, exchanges, outcome
from app.what_if import alternatives, run_alternatives
from effinav.vlm.factory import available_backends, backend_name

CONTENT = ["/vlm/**", "/episode/outcome", "/episode/info"]
"""All it reads of a recording: the exchanges, the outcome and how the run was made."""


def register(sub) -> None:
    parser = add_parser(
        sub, "whatif",
        "Run a recorded episode again with each VLM decision answered otherwise; what each "
        "would have cost.",
        "effinav whatif recordings/effinav-generated_5-0.rrd --exchanges 2,4",
    )
    parser.add_argument("recording", metavar="FILE.rrd", help="recording to question")
    parser.add_argument("--exchanges", metavar="N,N...",
                        help="only these exchanges (as effinav inspect numbers them; default: "
                             "every decision)")
    parser.add_argument("--vlm-then", metavar="SPEC",
                        help="the backend that answers after each changed answer (default: "
                             "the one the recording says answered it)")
    parser.add_argument("--out", metavar="DIR",
                        help="where the replay files and recordings go (default: "
                             "<recording>-whatif/ beside it)")
    parser.add_argument("--workers", type=int_at_least(1), default=None,
                        help="runs at a time (default: the CPU cores)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    parser.set_defaults(handler=main)


def main(args) -> int:
    numbers = _numbers(args.exchanges)
    recording = Recording(args.recording, content=CONTENT)
    info = episode_info(recording) or {}
    command = info.get("command")
    if not command:
        raise ValueError(f"{recording.path} does not keep the command that runs it again (a "
                         "live robot's run, or one recorded before recordings kept it): "
                         "nothing to run")
    then = args.vlm_then or hand_over_spec(info.get("vlm"))
    if not then:
        raise ValueError(f"{recording.path} does not say which VLM answered it live, so "
                         "nothing would answer after a changed answer: give --vlm-then SPEC")
    if backend_name(then) not in available_backends():  # else every run fails the same way
        raise ValueError(f"--vlm-then {then}: unknown VLM backend; available: "
                         f"{', '.join(available_backends())}")
    asked = exchanges(recording)
    held = {e["number"] for e in asked}
    if numbers and not numbers <= held:
        held_text = f"exchanges 1 to {len(asked)}" if asked else "no VLM exchange"
        raise ValueError(f"--exchanges {args.exchanges}: {recording.path} holds {held_text}")
    chosen = alternatives(asked, numbers)
    if not chosen:
        raise ValueError(f"{recording.path} holds no VLM decision to answer otherwise "
                         "(module a picks and module b checks; a grounding answer has no "
                         "set of alternatives: change it with inspect --change)")
    folder = Path(args.out) if args.out else recording.path.with_name(
        f"{recording.path.stem}-whatif")
    make_folder(folder, "--out")
    recorded = outcome(recording) or {}
    workers = args.workers or cpu_cores()
    if not args.json:
        print(f"{recording.path}: {len(chosen)} alternative(s) of "
              f"{len({a.number for a in chosen})} decision(s), handing over to {then}; "
              f"recorded SPL {rounded(recorded.get('spl'), 3)}, {recorded.get('steps')} steps",
              file=sys.stderr)
    results = run_alternatives(asked, chosen, command, then, folder, str(recording.path),
                               workers, on_done=None if args.json else _progress)
    for result in results:
        if result.get("spl") is not None and recorded.get("spl") is not None:
            result["spl_change"] = round(result["spl"] - recorded["spl"], 4)
    report = {"recording": str(recording.path), "then": then, "recorded": recorded,
              "alternatives": results}
    if args.json:
        print(json.dumps(report, default=str))
    else:
        print_report(report)
    return 0 if all("error" not in r for r in results) else 1


def _numbers(text: str | None) -> set[int] | None:
    if text is None:
        return None
    try:
        numbers = {int(part) for part in text.split(",")}
    except ValueError:
        numbers = set()
    if not numbers or min(numbers) < 1:
        raise ValueError(f"--exchanges wants exchange numbers as effinav inspect lists them "
                         f"(2 or 2,4), got {text!r}")
    return numbers


def _progress(result: dict) -> None:
    print(f"  #{result['number']} {result['module']} -> {result['answer']}: "
          f"{'error' if 'error' in result else 'done'}", file=sys.stderr)


def print_report(report: dict) -> None:
    recorded = report["recorded"]
    print(f"{report['recording']}: recorded {_verdict(recorded)}; each alternative handed over "
          f"to {report['then']}")
    print("  exchange  step  module  recorded  instead  outcome                       SPL change")
    for r in report["alternatives"]:
        change = r.get("spl_change")
        shown = "" if change is None else f"{change:+.3f}"
        print(f"  #{r['number']:<7d} {r['step']:5d}  {r['module']:6s}  {_decided(r):8s}  "
              f"{r['answer']:7s}  {r.get('error') or _verdict(r):28s}  {shown}")
    ranked = [r for r in report["alternatives"] if r.get("spl_change") is not None]
    if ranked:
        worst = min(ranked, key=lambda r: r["spl_change"])
        best = max(ranked, key=lambda r: r["spl_change"])
        print(f"the recorded answer that mattered most: #{worst['number']} (step "
              f"{worst['step']}): answering {worst['answer']!r} would have cost "
              f"{-worst['spl_change']:.3f} SPL")
        if best["spl_change"] > 0:
            print(f"the alternative that would have won most: #{best['number']} (step "
                  f"{best['step']}) answering {best['answer']!r}, {best['spl_change']:+.3f} "
                  f"SPL: open {best['recording']} beside the recording with effinav compare")
        else:
            print("no alternative would have done better than the recorded answers")


def _decided(result: dict) -> str:
    recorded = result["recorded"]
    if result["module"] == "check":
        return {True: "yes", False: "no"}.get(recorded, "none")
    return "none" if recorded is None else str(recorded)


def _verdict(outcome: dict) -> str:
    verdict = {True: "success", False: "failure"}.get(outcome.get("success"), "unknown")
    return f"{verdict}, {outcome.get('steps')} steps, SPL {rounded(outcome.get('spl'), 3)}"
