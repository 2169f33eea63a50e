"""How many episodes an hour batch evaluation gets through, for the baseline and for EffiNav.

Measured through the real pool (worker start-up included, recordings off) on generated
episodes with a modest step limit, so the figure is what ``effinav eval`` delivers on this
machine, not an extrapolation from one step's time. EffiNav runs with the offline oracle
stand-in: a real VLM's latency would dominate and is measured by its server, not here.
"""

from __future__ import annotations

import time

from app.eval_pool import run_local
from app.eval_worker import EvalOptions
from effinav.episodes import make_episodes_for_generated
from effinav.settings import RunConfig

AGENTS = {"frontier": "frontier", "effinav": "effinav_oracle"}
"""Agent -> the suffix of its figures."""


def bench_episodes_per_hour(workers: int = 2, episodes: int = 8, max_steps: int = 100) -> dict:
    """``{"episodes_per_hour_frontier", "episodes_per_hour_effinav_oracle", ...}``."""
    todo = make_episodes_for_generated(episodes, per_house=1, seed=0)[:episodes]
    config = RunConfig()
    config.episode.max_steps = max_steps
    result: dict = {"eval_workers": workers, "eval_episodes": len(todo),
                    "eval_max_steps": max_steps}
    for agent, suffix in AGENTS.items():
        options = EvalOptions(agent=agent, vlm="oracle", vlm_url=None, vlm_model=None,
                              vlm_timeout=None, seed=0, config=config)
        t0 = time.perf_counter()
        lines = list(run_local(todo, options, workers))
        elapsed = time.perf_counter() - t0
        errors = [line["error"] for line in lines if line["error"]]
        if errors:
            raise RuntimeError(f"bench episode failed: {errors[0]}")
        result[f"episodes_per_hour_{suffix}"] = len(lines) / elapsed * 3600.0
        result[f"eval_mean_steps_{suffix}"] = sum(line["steps"] for line in lines) / len(lines)
    return result
