"""What recording an episode costs: milliseconds of logging and bytes of .rrd per step.

Measured on a real frontier-agent run (640 x 480 renders, a growing map). The frontier agent
asks no VLM, so each step's trace also gets what an EffiNav decision step carries (see
``with_decision_content``). Every step carrying both exchanges is EffiNav's worst case (it
asks only at decision points), so the figures are upper bounds. The time includes the final
flush: the batcher and the file writer run on background threads that compete for the same
cores. The size includes the footer (the chunk manifest) written when the file is closed.
"""

from __future__ import annotations

import copy
import tempfile
import time
from pathlib import Path

import numpy as np

from app.bench_frames import BenchStep, capture_run
from app.logger import EpisodeLogger
from app.sinks import SinkOptions, open_recording
from effinav.perception.candidates import draw_numbered, find_candidates
from effinav.perception.check_image import render_check_image
from effinav.sim.categories import CATEGORIES
from effinav.trace import StepTrace
from effinav.vlm.base import VQAExchange

CANDIDATE_DEPTH_M = 2.5
"""Candidate depth threshold for the bench: the generated houses are small, and at the paper's
5 m most frames would have no candidate, which would flatter the figures."""


def bench_logging(steps: int = 40, repeats: int = 3) -> dict:
    """``log_ms_per_step`` (wall), ``log_cpu_ms_per_step`` (CPU of every thread of this
    process, the figure that other load on a shared machine does not inflate),
    ``rrd_bytes_per_step`` and ``log_steps``. Times are the best of ``repeats`` passes."""
    frames = capture_run(steps)
    traced = [with_decision_content(frame) for frame in frames]
    passes = [_log_once(frames, traced) for _ in range(repeats)]
    return {"log_ms_per_step": min(p[0] for p in passes) / len(frames),
            "log_cpu_ms_per_step": min(p[1] for p in passes) / len(frames),
            "rrd_bytes_per_step": passes[-1][2] / len(frames), "log_steps": len(frames)}


def _log_once(frames: list[BenchStep], traced: list[StepTrace]) -> tuple[float, float, int]:
    """(wall ms, CPU ms, file bytes) of logging ``frames`` with ``traced`` to a fresh file."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.rrd"
        logger = EpisodeLogger(open_recording("bench/log", SinkOptions(out=out)),
                               category_names=list(CATEGORIES))
        logger.log_static("# logging bench", frames[0].observation, {"bench": "log"})
        wall, cpu = time.perf_counter(), time.process_time()
        for index, (frame, trace) in enumerate(zip(frames, traced, strict=True)):
            logger.log_step(index, frame.observation, frame.action, trace,
                            metrics={"distance_to_goal": 1.0})
        logger.close()
        wall_ms = (time.perf_counter() - wall) * 1000.0
        cpu_ms = (time.process_time() - cpu) * 1000.0
        logger.rec.disconnect()  # writes the footer (chunk manifest): part of the file's size
        return wall_ms, cpu_ms, out.stat().st_size


def with_decision_content(frame: BenchStep) -> StepTrace:
    """A copy of the frame's trace with what an EffiNav decision step adds: the numbered
    candidate regions, module a's exchange with the numbered RGB and module b's with the
    coloured top-down image, both rendered by the same code the agent uses."""
    trace = copy.copy(frame.trace)
    observation = frame.observation
    regions = find_candidates(observation.depth, CANDIDATE_DEPTH_M)
    trace.candidates = regions.labels
    trace.candidate_ids = regions.ids
    trace.candidate_centres = [(float(c.centre[0]), float(c.centre[1])) for c in regions.regions]
    trace.exchanges = [VQAExchange(
        "ego", "To find the bed, which of the given areas is the best to reach?",
        [draw_numbered(observation.rgb, regions)], raw_answer="Area 1 looks like a bedroom.",
        parsed=1, accepted=True, latency_s=0.8)]
    if trace.map is not None:
        ahead = observation.pose.moved(1.0)
        trace.exchanges.append(VQAExchange(
            "check", "Is the coloured area a good option to find the bed?",
            [render_check_image(trace.map, observation.pose, np.array([[ahead.x, ahead.y]]),
                                trace.frontiers)],
            raw_answer="Yes.", parsed=True, accepted=True, latency_s=0.6, candidate=1))
    return trace
