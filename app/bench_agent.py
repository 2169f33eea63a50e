"""How long the frontier agent's ``act`` takes per step, rendering excluded.

A run is rendered first; then a fresh agent is timed over those same observations. The agent
is deterministic, so replaying the frames makes it take the same decisions it took live, and
the time is the agent's alone (map update, frontier search, A*, path following).
"""

from __future__ import annotations

import time

from app.agent_setup import build_agent
from app.bench_frames import bench_args, capture_run
from effinav.settings import RunConfig


def bench_agent_step(steps: int = 60) -> dict:
    """``{"agent_step_ms", "agent_step_max_ms", "agent_steps"}``: mean and worst ``act`` time."""
    config = RunConfig()
    frames = capture_run(steps, config=config)
    agent = build_agent(bench_args(), config)
    agent.reset("bed")
    times = []
    for frame in frames:
        t0 = time.perf_counter()
        agent.act(frame.observation)
        times.append((time.perf_counter() - t0) * 1000.0)
    return {"agent_step_ms": sum(times) / len(times), "agent_step_max_ms": max(times),
            "agent_steps": len(times)}
