"""Shared test fixtures. Real data lives in ../shared/data beside the project root; tests that
need it skip with a clear reason when it is absent (a user's fresh clone has no ../shared)."""

from __future__ import annotations

from pathlib import Path

import pytest

PROJECT_ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = PROJECT_ROOT.parent / "shared" / "data"


def shared_path(*parts: str) -> Path:
    """Path of a file under ../shared/data, or skip the test if it is not there."""
    path = SHARED_DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"real data {path} is absent (it comes with ../shared, which CI has)")
    return path


@pytest.fixture
def shared_data():
    return shared_path


@pytest.fixture(scope="session")
def procthor_train():
    """(houses, asset database) paths of the real ProcTHOR training houses."""
    return (shared_path("procthor", "houses-train.jsonl.gz"),
            shared_path("procthor", "asset-database.json"))
