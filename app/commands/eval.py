"""``effinav eval``: run an agent on every episode of a file, in parallel, and report.

``effinav eval --episodes FILE --agent A --workers N --out DIR`` writes DIR/results.jsonl
(one line per episode, as each finishes), then DIR/summary.json, DIR/report.md and PNG plots
(see app.evaluation). ``--resume`` continues an interrupted run; ``--compare DIR_A DIR_B``
prints two finished runs side by side and writes nothing.
"""

from __future__ import annotations

from pathlib import Path

from app.agent_setup import add_agent_args, check_agent_args, vlm_spec
from app.commands.common import (
    add_config_args,
    add_parser,
    cpu_cores,
    given_seed,
    int_at_least,
    resolve_run_config,
)
from app.eval_worker import RECORD_MODES, EvalOptions


def register(sub) -> None:
    parser = add_parser(
        sub, "eval", "Evaluate an agent on an episode file in parallel; SR, SPL, EoS, failures.",
        "effinav eval --episodes eps.json.gz --agent effinav --workers 4 --out runs/effinav",
    )
    parser.add_argument("--episodes", metavar="FILE", help="episode file (Habitat schema)")
    add_agent_args(parser)
    parser.add_argument("--out", metavar="DIR", help="output folder of the run")
    parser.add_argument("--workers", type=int_at_least(1), default=None,
                        help="parallel episodes (default: CPU cores; with --ray: cluster CPUs)")
    parser.add_argument("--resume", action="store_true",
                        help="continue the run in --out, skipping episodes already done")
    parser.add_argument("--record", default="none", choices=RECORD_MODES,
                        help="keep Rerun recordings of no, failed or all episodes "
                             "(in DIR/recordings, default none)")
    parser.add_argument("--houses", metavar="FILE", help="ProcTHOR houses .jsonl.gz (or folder)")
    parser.add_argument("--assets", metavar="FILE", help="ProcTHOR asset-database.json")
    parser.add_argument("--limit", type=int_at_least(1), default=None,
                        help="only the first N episodes")
    parser.add_argument("--max-steps", type=int, default=None,
                        help="step limit (default episode.max_steps = 500)")
    parser.add_argument("--seed", type=int_at_least(0), default=None,
                        help="seed of the random agent (default 0)")
    parser.add_argument("--ray", metavar="ADDRESS",
                        help="run on this Ray cluster (e.g. auto, or 10.0.0.5:6379; needs the "
                             "'ray' extra)")
    parser.add_argument("--compare", nargs=2, metavar=("DIR_A", "DIR_B"),
                        help="print two runs side by side on their common episodes")
    add_config_args(parser)
    parser.set_defaults(handler=main)


RUN_FLAGS = ("episodes", "out", "workers", "resume", "houses", "assets", "limit", "max_steps",
             "seed", "ray", "vlm", "vlm_url", "vlm_model", "vlm_timeout", "vlm_then", "segmenter",
             "config")
"""The flags of a run to make, which ``--compare`` (of two finished runs) never reads."""


def main(args) -> int:
    if args.compare:
        given = [f"--{name.replace('_', '-')}" for name in RUN_FLAGS
                 if getattr(args, name, None) not in (None, False)]
        given += ["--record"] if args.record != "none" else []
        given += ["--agent"] if args.agent != "frontier" else []  # a default given is harmless
        given += ["--detector"] if args.detector != "auto" else []
        given += ["--set"] if args.overrides else []
        if given:
            raise ValueError(f"--compare prints two finished runs and runs nothing, so "
                             f"{', '.join(given)} would be ignored: leave "
                             f"{'it' if len(given) == 1 else 'them'} out")
        print(compare(*args.compare), end="")
        return 0
    if not args.episodes or not args.out:
        raise ValueError("effinav eval needs --episodes FILE and --out DIR "
                         "(or --compare DIR_A DIR_B)")
    if args.seed is not None and args.agent != "random":
        raise ValueError(f"--seed seeds the random agent; the {args.agent} agent draws "
                         "nothing (each episode file fixes its own starts)")
    from app.evaluation import EvalRun, evaluate
    from effinav.episodes.habitat_files import read_episodes

    config = resolve_run_config(args)
    episodes = read_episodes(Path(args.episodes))
    if args.limit is not None:
        episodes = episodes[: args.limit]
    if not episodes:
        raise ValueError(f"{args.episodes} holds no episodes")
    from effinav.episodes.scenes import require_procthor_files

    require_procthor_files(episodes, args.houses, args.assets)  # not an error line each
    check_agent_args(args)  # simulators: ground truth
    out = Path(args.out)
    options = EvalOptions(
        agent=args.agent, vlm=vlm_spec(args), vlm_url=args.vlm_url, vlm_model=args.vlm_model,
        vlm_timeout=args.vlm_timeout, seed=given_seed(args), config=config,
        detector=args.detector, segmenter=args.segmenter, vlm_then=args.vlm_then,
        houses=args.houses, assets=args.assets,
        episodes_file=str(Path(args.episodes).resolve()), record=args.record,
        recordings_dir=str(out / "recordings"),
        run_name=args.agent,
    )
    workers = args.workers or (None if args.ray else cpu_cores())
    summary = evaluate(EvalRun(episodes, options, out, str(Path(args.episodes).resolve()),
                               workers, resume=args.resume, ray_address=args.ray))
    eos = "-" if summary["EoS"] is None else f"{summary['EoS']:.3f}"
    print(f"{summary['episodes']} episodes ({summary['errors']} errors): SR {summary['SR']:.3f}"
          f" SPL {summary['SPL']:.3f} EoS {eos}; report: {out / 'report.md'}")
    return 0


def compare(dir_a: str, dir_b: str) -> str:
    """The comparison text of two run folders (their results.jsonl and run.json)."""
    from app.evaluation import RUN_FILE, read_run_file
    from effinav.eval.compare import compare_runs
    from effinav.eval.results import RESULTS_FILE, load_results

    def run_of(folder: str) -> tuple[list[dict], dict | None]:
        results = Path(folder) / RESULTS_FILE
        if not results.exists():
            raise FileNotFoundError(f"{folder} holds no {RESULTS_FILE}")
        return load_results(results), read_run_file(Path(folder) / RUN_FILE)

    lines_a, run_a = run_of(dir_a)
    lines_b, run_b = run_of(dir_b)
    return compare_runs(dir_a, lines_a, dir_b, lines_b, run_a, run_b)
