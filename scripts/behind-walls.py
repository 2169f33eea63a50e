"""How many episodes of a file have an L* that ends behind a wall, and what SPL reads without.

    .venv/bin/python scripts/behind-walls.py far-all5.json.gz \\
        --houses ../shared/data/procthor/houses-train.jsonl.gz \\
        --assets ../shared/data/procthor/asset-database.json \\
        --results runs/far-frontier runs/far-effinav

For each episode it measures L* as the simulator does and L* into the goals' own rooms
(effinav.episodes.behind_walls), then, for each evaluation folder given, SPL as run and SPL
with the in-room L* (success as run). It reads files only; nothing is rerun.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from effinav.episodes import read_episodes, resolve_scene
from effinav.episodes.behind_walls import shortest_paths
from effinav.sim.navgrid import navigable_grid

SHORTER_M = 0.05
"""L* counts as cut short when the in-room one is longer by more than this (a cell is 0.05)."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("episodes")
    parser.add_argument("--houses", required=True)
    parser.add_argument("--assets", required=True)
    parser.add_argument("--results", nargs="*", default=[], metavar="DIR",
                        help="evaluation folders (results.jsonl) of this episode file")
    args = parser.parse_args()
    paths, houses = {}, {}
    for episode in read_episodes(args.episodes):
        if episode.scene_id not in houses:
            house = resolve_scene(episode, args.houses, args.assets)
            houses[episode.scene_id] = (house, navigable_grid(house))
        paths[episode.episode_id] = shortest_paths(*houses[episode.scene_id], episode)
    cut = {e: in_room - measured for e, (measured, in_room) in paths.items()
           if in_room - measured > SHORTER_M}
    print(f"{len(paths)} episodes; L* ends behind a wall in {len(cut)}"
          + (f" (in-room L* longer by median {statistics.median(cut.values()):.2f} m, "
             f"at most {max(cut.values()):.2f} m)" if cut else ""))
    for folder in args.results:
        rows = [json.loads(line) for line in (Path(folder) / "results.jsonl").open()]
        strangers = sorted({r["episode_id"] for r in rows} - set(paths))
        if strangers:
            raise SystemExit(f"{folder}: episodes {strangers[:5]} are not in {args.episodes}")
        as_run = sum(r["spl"] or 0.0 for r in rows) / len(rows)
        in_room = sum(_in_room_spl(r, paths[r["episode_id"]][1]) for r in rows) / len(rows)
        print(f"{folder}: {len(rows)} episodes, SPL {as_run:.3f} as run, {in_room:.3f} with "
              "the in-room L*")


def _in_room_spl(row: dict, shortest: float) -> float:
    return shortest / max(row["path_length"], shortest) if row["success"] else 0.0


if __name__ == "__main__":
    main()
