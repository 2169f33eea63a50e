"""``effinav replay --serve`` in a real browser: headless Chromium loads the served recording in
Rerun's web viewer, and the screenshot must show the viewer, not a blank page.

Skipped, with the reason, where Chromium or playwright is missing (pip install -e .[browser];
apt-get install chromium). The serving test alone needs neither.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import cv2
import numpy as np
import pytest

from app.cli import main
from tests.signals import default_sigint
from tests.test_cli import SERVER_FLAG_ERRORS

PROJECT_ROOT = Path(__file__).resolve().parents[1]
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run"]
LOAD_S = 90.0
"""The software-rasterised viewer needs a while to start and decode the frames."""


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("viewer") / "frontier.rrd"
    assert main(["run", "--env", "sim", "--agent", "frontier", "--goal", "bed", "--seed", "2",
                 "--max-steps", "30", "--out", str(out)]) == 0
    return out


@pytest.fixture
def served(recording):
    """(url, process) of ``effinav replay --serve`` on free ports; stopped with Ctrl-C."""
    grpc_port, web_port = free_port(), free_port()
    process = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "replay", str(recording), "--serve",
         "--grpc-port", str(grpc_port), "--web-port", str(web_port)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=PROJECT_ROOT,
        preexec_fn=default_sigint, start_new_session=True)
    url = process.stdout.readline().split(" at ")[-1].split()[0]
    deadline = time.monotonic() + 30
    while True:
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{web_port}/", timeout=1)
            break
        except OSError:
            if time.monotonic() > deadline or process.poll() is not None:
                os.killpg(process.pid, signal.SIGKILL)
                pytest.fail(f"the viewer did not start: {process.communicate()}")
            time.sleep(0.2)
    yield url, process, (grpc_port, web_port)
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            pass
    with contextlib.suppress(ProcessLookupError):  # never leave a viewer binary serving
        os.killpg(process.pid, signal.SIGKILL)


@pytest.mark.parametrize("flags, words", SERVER_FLAG_ERRORS)
def test_replay_serve_flags_that_cannot_work_are_named(recording, flags, words):
    result = subprocess.run([sys.executable, "-m", "app.cli", "replay", str(recording),
                             "--serve", *flags], capture_output=True, text=True,
                            cwd=PROJECT_ROOT, timeout=60)
    assert result.returncode == 2, result.stderr
    assert words in result.stderr and "Traceback" not in result.stderr


@pytest.mark.slow
def test_serve_binds_localhost_and_stops_on_ctrl_c(served):
    url, process, ports = served
    assert url.startswith("http://127.0.0.1:")
    listening = subprocess.run(["ss", "-ltn"], capture_output=True, text=True).stdout
    for port in ports:
        lines = [line for line in listening.splitlines() if f":{port} " in line]
        assert lines and all("127.0.0.1:" in line for line in lines), listening
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=30)
    assert process.returncode == 0, stderr
    assert "stopped" in stderr


@pytest.mark.slow
def test_web_viewer_screenshot(served, tmp_path):
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("Chromium is not installed (apt-get install chromium)")
    sync_api = pytest.importorskip("playwright.sync_api",
                                   reason="playwright is missing (pip install -e .[browser])")
    url = served[0]
    shot = tmp_path / "viewer.png"
    with sync_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=chromium, args=CHROMIUM_FLAGS)
        try:
            page = browser.new_page(viewport={"width": 1600, "height": 900})
            page.goto(url)
            page.wait_for_selector("canvas", timeout=LOAD_S * 1000)
            image = wait_for_content(page, shot)
        finally:
            browser.close()
    assert image.shape[:2] == (900, 1600)
    assert colour_count(image) > 200, f"the viewer drew almost nothing; see {shot}"


def wait_for_content(page, shot: Path) -> np.ndarray:
    """Screenshot until the viewer has drawn a busy frame that stopped changing much."""
    deadline, previous = time.monotonic() + LOAD_S, None
    while True:
        # Playwright's own 30 s limit per screenshot (it waits for the fonts) was once
        # exceeded on a loaded 2-core machine; the viewer's load allowance applies instead.
        page.screenshot(path=str(shot), timeout=LOAD_S * 1000)
        image = cv2.imread(str(shot))
        settled = previous is not None and np.abs(image.astype(int) - previous).mean() < 1.0
        if (settled and colour_count(image) > 200) or time.monotonic() > deadline:
            return image
        previous = image
        time.sleep(3.0)


def colour_count(image: np.ndarray) -> int:
    return len(np.unique(image.reshape(-1, 3), axis=0))
