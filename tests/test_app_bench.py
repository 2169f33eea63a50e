"""The logging and agent benches run on real frames and report every figure they promise.

Targets (log_ms_per_step <= 10, rrd_bytes_per_step <= 150 KB) are measured by
``effinav bench``, not asserted here: these machines are too noisy for timing asserts.
"""

from __future__ import annotations

import pytest

from app.bench_agent import bench_agent_step
from app.bench_logging import bench_logging


@pytest.mark.slow
def test_bench_logging_reports_time_and_size():
    result = bench_logging(steps=6, repeats=1)
    assert result["log_steps"] == 6
    assert result["log_ms_per_step"] > 0
    assert 1_000 < result["rrd_bytes_per_step"] < 1_000_000


@pytest.mark.slow
def test_bench_agent_times_act_alone():
    result = bench_agent_step(steps=6)
    assert result["agent_steps"] == 6
    assert 0 < result["agent_step_ms"] <= result["agent_step_max_ms"]
