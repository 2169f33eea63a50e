"""``effinav bench``: the speed and size figures the issues set targets for.

Targets are never asserted in unit tests (these machines are noisy); they are measured here,
with ratios taken in the same run where a ratio is the honest figure.
"""

from __future__ import annotations

import json

from app.commands.common import add_parser

SECTIONS = ("render", "map", "astar", "agent", "log", "eval")


def register(sub) -> None:
    parser = add_parser(
        sub, "bench", "Measure renderer, map, planner, agent, logging and batch-eval speed.",
        "effinav bench --json --only render,astar",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--only", help=f"comma-separated sections of: {', '.join(SECTIONS)}")
    parser.add_argument("--frames", type=int, default=40, help="frames per render measurement")
    parser.set_defaults(handler=main)


def main(args) -> int:
    wanted = SECTIONS if not args.only else tuple(s.strip() for s in args.only.split(","))
    unknown = set(wanted) - set(SECTIONS)
    if unknown:
        raise ValueError(f"unknown bench section(s) {sorted(unknown)}; choose from {SECTIONS}")
    results: dict = {}
    for section in wanted:
        results.update(BENCHES[section](args))
    if args.json:
        print(json.dumps(results))
    else:
        for key, value in results.items():
            print(f"{key:32s} {value:.4g}" if isinstance(value, float) else f"{key:32s} {value}")
    return 0


def _bench_house():
    from effinav.sim.procedural import generate_house

    return generate_house(7, num_rooms=6)


def bench_render(args) -> dict:
    from effinav.sim.bench import bench_render as measure

    house = _bench_house()
    big = measure(house, 640, 480, args.frames)
    small = measure(house, 320, 240, args.frames)
    return {
        "render_fps_640x480": big["render_fps"],
        "raycast_only_fps_640x480": big["raycast_only_fps"],
        "render_to_raycast_ratio_640x480": big["ratio"],
        "render_fps_320x240": small["render_fps"],
        "raycast_only_fps_320x240": small["raycast_only_fps"],
    }


def bench_map(args) -> dict:
    from effinav.mapping.bench import bench_map_update

    return {"map_update_ms": bench_map_update()["map_update_ms"]}


def bench_astar(args) -> dict:
    from effinav.planning.bench import bench_astar as measure

    return {"astar_ms": measure()["astar_ms"]}


def bench_agent(args) -> dict:
    from app.bench_agent import bench_agent_step

    return bench_agent_step()


def bench_log(args) -> dict:
    from app.bench_logging import bench_logging

    return bench_logging()


def bench_eval(args) -> dict:
    from app.bench_eval import bench_episodes_per_hour

    return bench_episodes_per_hour(workers=2)


BENCHES = {"render": bench_render, "map": bench_map, "astar": bench_astar,
           "agent": bench_agent, "log": bench_log, "eval": bench_eval}
