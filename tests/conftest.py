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


@pytest.fixture(autouse=True)
def _reports_written_by_the_test_follow_the_schema(request):
    """Every JSON report a test writes under its tmp_path (in process or by the command line)
    is validated against the schema after the test: the schema holds on real flights too,
    not only on the reports its own tests build."""
    yield
    tmp = request.node.funcargs.get("tmp_path") if hasattr(request.node, "funcargs") else None
    if tmp is not None:
        validate_reports_under(Path(tmp))


@pytest.fixture(scope="session", autouse=True)
def _reports_written_by_module_fixtures_follow_the_schema(tmp_path_factory):
    yield
    validate_reports_under(tmp_path_factory.getbasetemp())


def validate_reports_under(folder: Path) -> int:
    """Validate each ``specmon-report/1`` JSON file below ``folder``; the number checked."""
    import json

    import jsonschema

    from specmon.report.schema import REPORT_SCHEMA, SCHEMA_ID

    validator = jsonschema.Draft202012Validator(REPORT_SCHEMA)
    checked = 0
    for path in sorted(folder.rglob("*.json")):
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError):
            continue  # not a report (a readsb trace written by a test, say, or one nested 100k deep)
        if isinstance(doc, dict) and doc.get("schema") == SCHEMA_ID:
            validator.validate(doc)
            checked += 1
    return checked
