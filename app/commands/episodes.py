"""``effinav episodes make|merge|info``: write ObjectNav episode files, pool several into one,
and summarise any of them."""

from __future__ import annotations

import json
from pathlib import Path

from app.commands.common import (
    add_parser,
    comma_names,
    float_at_least,
    int_at_least,
    require_writable_file,
)


def register(sub) -> None:
    parser = add_parser(
        sub, "episodes", "Make ObjectNav episode files, or summarise one.",
        "effinav episodes make --generated 10 --per-house 4 --seed 0 --out eps.json.gz",
    )
    inner = parser.add_subparsers(dest="episodes_command", metavar="ACTION")
    inner.required = True
    make = add_parser(
        inner, "make", "Write episodes (Habitat ObjectNav schema) for ProcTHOR or generated "
        "houses.",
        "effinav episodes make --houses ../shared/data/procthor/houses-train.jsonl.gz "
        "--assets ../shared/data/procthor/asset-database.json --per-house 2 --seed 0 "
        "--out procthor.json.gz",
    )
    source = make.add_mutually_exclusive_group(required=True)
    source.add_argument("--houses", metavar="FILE", help="ProcTHOR houses .jsonl.gz")
    source.add_argument("--generated", type=int_at_least(1), metavar="N",
                        help="use N procedurally generated houses (seeds 0..N-1)")
    make.add_argument("--assets", metavar="FILE", help="ProcTHOR asset-database.json")
    make.add_argument("--per-house", type=int_at_least(1), default=1,
                      help="episodes per house (default 1)")
    make.add_argument("--seed", type=int_at_least(0), default=0, help="episode seed (default 0)")
    make.add_argument("--categories", help="comma-separated goal categories (default: all)")
    make.add_argument("--min-distance", type=float_at_least(0), default=1.0,
                      help="smallest geodesic distance, metres (default 1)")
    make.add_argument("--max-distance", type=float_at_least(0), default=30.0,
                      help="largest geodesic distance, metres (default 30)")
    make.add_argument("--hidden-start", action="store_true",
                      help="keep only starts the goal cannot be seen from: the ground-truth "
                      "detector reports nothing during a 360-degree spin there (as the paper's "
                      "real-world comparison chose its starts), so every episode needs exploring")
    make.add_argument("--min-path-ratio", type=float_at_least(1), metavar="R",
                      help="reject most near-straight-line episodes as Habitat's generator "
                      "does (its ObjectNav value: 1.05): one whose drive "
                      "is under R times the straight-line distance to the goal is kept only "
                      "with probability 20 (ratio - 0.98)^2 (default: keep all)")
    make.add_argument("--out", required=True, metavar="FILE.json.gz", help="output file")
    make.set_defaults(handler=make_main)

    merge = add_parser(
        inner, "merge", "Pool several episode files into one, ids prefixed with the file's "
        "place (2-14: episode 14 of the second file).",
        "effinav episodes merge far0.json.gz far1.json.gz far2.json.gz --out far-all.json.gz",
    )
    merge.add_argument("paths", nargs="+", metavar="FILE", help="episode files, two or more")
    merge.add_argument("--out", required=True, metavar="FILE.json.gz", help="output file")
    merge.set_defaults(handler=merge_main)

    info = add_parser(inner, "info", "Count the episodes, scenes and categories of a file.",
                      "effinav episodes info eps.json.gz --json")
    info.add_argument("path", help="episode file (.json or .json.gz), or a Habitat split folder")
    info.add_argument("--json", action="store_true", help="print JSON")
    info.set_defaults(handler=info_main)


def make_main(args) -> int:
    from effinav.episodes import make_episodes_for_generated, write_episodes

    categories = comma_names(args.categories, "--categories") if args.categories else None
    if args.assets and not args.houses:
        raise ValueError("--assets goes with --houses (ProcTHOR houses); --generated houses "
                         "need none")
    band = (args.min_distance, args.max_distance)
    if args.min_distance > args.max_distance:
        raise ValueError(f"--min-distance {args.min_distance:g} is above --max-distance "
                         f"{args.max_distance:g}: no episode could be drawn")
    require_writable_file(Path(args.out))  # before a draw that may take minutes
    if args.houses:
        from effinav.episodes.maker import make_episodes_for_procthor

        if not args.assets:
            raise ValueError("--houses needs --assets (the ProcTHOR asset-database.json)")
        episodes = make_episodes_for_procthor(
            Path(args.houses), Path(args.assets), args.per_house, args.seed,
            categories=categories, geodesic_band=band, hidden_start=args.hidden_start,
            min_path_ratio=args.min_path_ratio,
        )
    else:
        episodes = make_episodes_for_generated(
            args.generated, args.per_house, args.seed, categories=categories,
            geodesic_band=band, hidden_start=args.hidden_start,
            min_path_ratio=args.min_path_ratio,
        )
    if not episodes:  # an empty file would only fail later, in eval
        extra = " and --hidden-start" if args.hidden_start else ""
        raise ValueError(f"no episode could be drawn with a goal {args.min_distance:g} to "
                         f"{args.max_distance:g} m away by path{extra}; nothing written "
                         f"to {args.out}")
    write_episodes(Path(args.out), episodes)
    print(f"wrote {len(episodes)} episodes to {args.out}")
    return 0


def merge_main(args) -> int:
    from effinav.episodes import merge_episodes, read_episodes, write_episodes

    out = Path(args.out)
    if len(args.paths) < 2:
        raise ValueError(f"episodes merge needs two or more files, got {len(args.paths)}")
    if any(Path(p).resolve() == out.resolve() for p in args.paths):
        raise ValueError(f"--out {out} is one of the files to merge; write to a new file")
    require_writable_file(out)
    episodes = merge_episodes([read_episodes(Path(p)) for p in args.paths])
    write_episodes(out, episodes)
    print(f"wrote {len(episodes)} episodes from {len(args.paths)} files to {out}")
    return 0


def info_main(args) -> int:
    from effinav.episodes import episodes_info

    info = episodes_info(Path(args.path))
    if args.json:
        print(json.dumps(info))
    else:
        print(f"{info['episodes']} episodes in {len(info['scenes'])} scenes")
        for name, count in sorted(info["categories"].items()):
            print(f"  {name}: {count}")
        for name, unit in (("geodesic_distance", " m"), ("geodesic_to_euclid_ratio", "")):
            spread = info[name]
            if spread is not None:
                print(f"{name}: median {spread['median']:.2f}{unit} "
                      f"(min {spread['min']:.2f}, max {spread['max']:.2f})")
    return 0
