"""An installed wheel (``pip install .``, not the editable checkout of the quick start) runs on
its own: it carries the prompt templates, and it writes recordings where the user is, not into
site-packages. Before, its first VLM question failed with "no prompt template 'ego_select'"."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tests.conftest import PROJECT_ROOT

SOURCES = ("effinav", "app", "prompts", "pyproject.toml", "README.md")
"""What a wheel is built from (copied, so the build leaves nothing in the checkout)."""


def _pip(*args: str, cwd: Path) -> None:
    done = subprocess.run([sys.executable, "-m", "pip", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """site folder holding the project installed from its wheel, without dependencies (the
    test's own interpreter has them)."""
    root = tmp_path_factory.mktemp("wheel")
    source = root / "source"
    for name in SOURCES:
        origin = PROJECT_ROOT / name
        if origin.is_dir():
            shutil.copytree(origin, source / name, symlinks=True,
                            ignore=shutil.ignore_patterns("__pycache__"))
        else:
            source.mkdir(exist_ok=True)
            shutil.copy2(origin, source / name)
    _pip("wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(root / "dist"),
         str(source), cwd=root)
    (wheel,) = (root / "dist").glob("effinav-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
    templates = {f"effinav/prompts/{path.name}"
                 for path in (PROJECT_ROOT / "prompts").glob("*.txt")}
    assert templates and templates <= names, sorted(templates - names)
    site = root / "site"
    _pip("install", "--no-deps", "-q", "--target", str(site), str(wheel), cwd=root)
    return site


def _run(site: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess:
    env = {key: value for key, value in os.environ.items() if key != "EFFINAV_PROMPTS_DIR"}
    env["PYTHONPATH"] = str(site)
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


@pytest.mark.slow
def test_an_installed_wheel_finds_its_prompts_and_records_where_the_user_is(installed, tmp_path):
    probe = _run(installed, tmp_path, "-c", "import effinav, app.sinks; "
                 "from effinav.vlm.prompts import default_prompts_dir; "
                 "print(effinav.__file__); print(default_prompts_dir()); "
                 "print(app.sinks.default_recordings_dir())")
    assert probe.returncode == 0, probe.stderr
    package, prompts, recordings = probe.stdout.split()
    assert Path(package).is_relative_to(installed)  # the wheel, not the checkout
    assert Path(prompts).is_relative_to(installed) and Path(prompts, "ego_select.txt").is_file()
    assert Path(recordings) == tmp_path / "recordings"

    run = _run(installed, tmp_path, "-m", "app.cli", "run", "--env", "sim", "--agent",
               "effinav", "--goal", "bed", "--seed", "3", "--max-steps", "40")
    assert run.returncode == 0, run.stderr[-2000:]
    written = list((tmp_path / "recordings").glob("*.rrd"))
    assert len(written) == 1 and written[0].stat().st_size > 0
    assert not list(installed.rglob("*.rrd"))


def test_the_checkout_reads_the_repository_prompts_and_records_in_the_checkout():
    from app.sinks import default_recordings_dir
    from effinav.vlm.prompts import default_prompts_dir

    assert default_prompts_dir().resolve() == (PROJECT_ROOT / "prompts").resolve()
    assert default_recordings_dir() == PROJECT_ROOT / "recordings"
