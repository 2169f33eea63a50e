"""A run that is killed, interrupted or runs out of disk still leaves a recording that reads
back.

These start ``effinav run`` as a real subprocess (the random agent never stops by itself, and
the step limit is far beyond what a loaded machine runs before the signal comes, so the episode
is still running then) and read the file with the app's reader.
"""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from app.recording_reader import Recording, events, outcome
from tests.signals import default_sigint

MIN_STEPS = 5
"""Steps that must be on disk before the signal is sent."""
WAIT_S = 120.0


def start_run(out: Path) -> subprocess.Popen:
    command = [sys.executable, "-m", "app.cli", "run", "--env", "sim", "--agent", "random",
               "--goal", "bed", "--seed", "3", "--max-steps", "5000", "--out", str(out)]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=Path(__file__).resolve().parents[1], preexec_fn=default_sigint)


def wait_for_steps(run: subprocess.Popen, out: Path) -> int:
    """Poll the growing file with the reader until MIN_STEPS steps are in it."""
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        assert run.poll() is None, f"the run ended early: {run.communicate()}"
        if out.exists() and out.stat().st_size > 0:
            try:
                steps = len(Recording(out, content=["/camera/rgb"]).steps())
            except ValueError:  # caught between the file's creation and its first chunk
                steps = 0
            if steps >= MIN_STEPS:
                return steps
        time.sleep(0.2)
    run.kill()
    pytest.fail(f"the run wrote fewer than {MIN_STEPS} steps in {WAIT_S} s")


@pytest.mark.slow
def test_sigkill_leaves_the_steps_so_far(tmp_path):
    out = tmp_path / "killed.rrd"
    run = start_run(out)
    seen = wait_for_steps(run, out)
    os.kill(run.pid, signal.SIGKILL)
    run.wait(timeout=30)
    recording = Recording(out)
    assert len(recording.steps()) >= seen > 0
    assert outcome(recording) is None  # it never got to log one


@pytest.mark.slow
def test_ctrl_c_ends_the_episode_marked_interrupted(tmp_path):
    out = tmp_path / "interrupted.rrd"
    run = start_run(out)
    wait_for_steps(run, out)
    run.send_signal(signal.SIGINT)
    _, stderr = run.communicate(timeout=60)
    assert run.returncode == 130, stderr
    recording = Recording(out)
    result = outcome(recording)
    assert result["stop_reason"] == "interrupted" and result["success"] is False
    assert result["steps"] >= MIN_STEPS - 1
    assert "interrupted" in {event["kind"] for event in events(recording)}
    modes = [row.first("StateChange:state") for row in recording.rows("agent/mode")]
    assert modes[-1] == "interrupted"


FILE_LIMIT_BYTES = 500_000
"""A file-size limit the recording outgrows after about 12 of its 61 steps: the writes past
it fail as on a full disk (EFBIG rather than ENOSPC), without a small disk to mount."""

FLUSH_TICK_S = "0.02"
"""Rerun's batcher hands the file everything logged in one tick (200 ms by default) as one
batch, and the batch being written when the space runs out is lost. This fast 60-step run
logs 40 steps in some ticks, so with the default the first batch of camera frames was
sometimes the one cut (0 steps read back, 2 runs in 9 here). A 20 ms tick makes the batches a
few steps each, so the test checks what it is about: the batches that fitted read back."""


def _file_size_limit() -> None:
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a failed write, not a killed process
    resource.setrlimit(resource.RLIMIT_FSIZE, (FILE_LIMIT_BYTES, FILE_LIMIT_BYTES))


@pytest.mark.slow
def test_a_recording_cut_short_by_the_disk_keeps_the_result_and_the_steps(tmp_path):
    out = tmp_path / "full.rrd"
    command = [sys.executable, "-m", "app.cli", "run", "--env", "sim", "--agent", "frontier",
               "--goal", "bed", "--seed", "3", "--max-steps", "60", "--out", str(out), "--json"]
    run = subprocess.run(command, capture_output=True, text=True, timeout=300,
                         cwd=Path(__file__).resolve().parents[1], preexec_fn=_file_size_limit,
                         env={**os.environ, "RERUN_FLUSH_TICK_SECS": FLUSH_TICK_S})
    assert run.returncode == 1, run.stderr
    summary = json.loads(run.stdout)  # the episode's result is printed all the same
    assert summary["steps"] == 60 and summary["recording"] == str(out)
    assert summary["recording_error"].startswith(f"the recording {out} was cut short (")
    assert f"effinav: {summary['recording_error']}" in run.stderr
    assert "Traceback" not in run.stderr
    assert out.stat().st_size == FILE_LIMIT_BYTES
    steps = Recording(out).steps()  # the steps written before the failure read back
    assert 0 < len(steps) < 60
