"""What `specmon check` and `specmon runways` print and write, on the repository's real data:
JSON valid against the schema for every real flight (unknown heights as null), messages
that say a number, and plain untruncated tables when the output is not a terminal."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from specmon.adapters import read_tracks
from specmon.aircraft import profile
from specmon.checker import CheckOptions, check_trace
from specmon.errors import InputError
from specmon.spec import load_spec

from conftest import validate_reports_under
from datapaths import FR24, OPENSKY

READSB = Path(__file__).parent / "fixtures" / "trace_full_3950cd.json"


def specmon(*args):
    return subprocess.run([sys.executable, "-m", "specmon", *map(str, args)], capture_output=True, text=True,
                          timeout=300, env=dict(os.environ, COLUMNS="200"))


def test_the_json_of_every_real_flight_follows_the_schema(tmp_path):
    out = tmp_path / "real.json"
    r = specmon("check", OPENSKY, FR24, READSB, "--aircraft", "A320", "--json", out, "--quiet", "--jobs", "2")
    assert r.returncode == 1, r.stderr
    assert validate_reports_under(tmp_path) == 1
    doc = json.loads(out.read_text())
    assert doc["summary"]["flights"] == 22
    approaches = [a for f in doc["flights"] for a in f["approaches"]]
    assert all(isinstance(a["window"]["h_start"], float) for a in approaches if a["datum"]["resolved"])
    # alone, JAL45's track (it stops before touchdown) leaves the datum unresolved: its raw
    # pressure altitudes are no heights, and the window's heights are null, as the schema says
    alone = tmp_path / "jal45.json"
    r = specmon("check", OPENSKY / "JAL45_20211007.csv", "--aircraft", "A320", "--json", alone, "--quiet")
    assert r.returncode == 0, r.stderr
    (a,) = json.loads(alone.read_text())["flights"][0]["approaches"]
    assert not a["datum"]["resolved"]
    assert a["window"]["h_start"] is None and a["window"]["h_end"] is None
    assert validate_reports_under(tmp_path) == 2


def test_a_track_that_ends_before_the_gate_says_how_close_it_came(tmp_path):
    """VLG8018 cut 6 km out, before the gate (the datum is unresolved without the landing)."""
    table = pd.read_csv(OPENSKY / "VLG8018_20211007.csv", dtype={"icao24": str, "callsign": str})
    path = tmp_path / "cut.csv"
    table.iloc[:200].to_csv(path, index=False)
    (trace,) = read_tracks(path)
    with pytest.raises(InputError) as err:
        check_trace(trace, CheckOptions(spec=load_spec("paper"), aircraft=profile("A320")))
    message = str(err.value)
    assert "inf" not in message and "never passes the gate" in message and "no closer than x = " in message


def test_runways_through_a_pipe_is_plain_and_whole():
    r = specmon("runways", "LFPG")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("LFPG Charles de Gaulle")
    row = next(x for x in lines if x.split()[:1] == ["08R"])
    assert row.split()[2:4] == ["48.992900", "2.565660"]  # the threshold, every digit
    assert "…" not in r.stdout and "┃" not in r.stdout and "│" not in r.stdout


def _readme_fleet_rows() -> list[list[str]]:
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = text.split("$ specmon check flights/ --aircraft A320\n", 1)[1].split("```", 1)[0]
    return [line.split() for line in block.splitlines() if line.strip().endswith(tuple("12345"))
            and "_2021" in line]


def test_the_readme_fleet_example_gives_the_same_rows():
    rows = _readme_fleet_rows()
    assert len(rows) == 5
    r = subprocess.run([sys.executable, "-m", "specmon", "check", "flights/", "--aircraft", "A320"],
                       capture_output=True, text=True, timeout=300, cwd=Path(__file__).resolve().parents[1],
                       env=dict(os.environ, COLUMNS="80"))  # the width the README's example was taken at
    assert r.returncode == 1, r.stderr
    got = [line.split() for line in r.stdout.splitlines() if "_2021" in line and line.strip().endswith(tuple("12345"))]
    assert got == rows
