"""Shared test paths: real data lives in ../shared beside the repository."""

from __future__ import annotations

from pathlib import Path

import pytest

from datapaths import OPENSKY, SHARED


def pytest_collection_modifyitems(config, items):
    if not SHARED.is_dir():
        raise pytest.UsageError(f"the real test data are missing: {SHARED} (the shared/ folder beside the repo)")


@pytest.fixture(scope="session")
def opensky_files() -> list[Path]:
    files = sorted(OPENSKY.glob("*.csv"))
    assert len(files) == 20, f"expected the 20 OpenSky landings in {OPENSKY}"
    return files
