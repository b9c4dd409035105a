"""One aircraft must not sink a file: an airport's traffic in one CSV (several icao24), built
from the repository's real OpenSky flights — three landings, a departure (a real landing
played backwards: a take-off roll and a climb-out), a taxiing aircraft (the on-ground
rows of a real roll-out) and an aircraft whose speeds are in km/h under a knots header."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from specmon.adapters import read_tracks
from specmon.aircraft import profile
from specmon.checker import CheckOptions, check_trace, check_traces
from specmon.errors import NoApproachError
from specmon.spec import load_spec

from datapaths import OPENSKY

LANDINGS = ("VLG8018", "EJU186H", "VLG8030")


def _flight(name: str) -> pd.DataFrame:
    return pd.read_csv(OPENSKY / f"{name}_20211007.csv", dtype={"icao24": str, "callsign": str, "squawk": str})


def _departure() -> pd.DataFrame:
    """TVF22LK's landing at Orly backwards in time: the roll-out becomes a take-off roll, the
    descent a climb, the track turned round."""
    d = _flight("TVF22LK")
    t = pd.to_datetime(d.timestamp)
    back = d.iloc[::-1].reset_index(drop=True)
    back["timestamp"] = (t.iloc[0] + (t.iloc[-1] - t.iloc[::-1].reset_index(drop=True))).dt.strftime(
        "%Y-%m-%dT%H:%M:%SZ")
    back["track"] = (back.track + 180.0) % 360.0
    back["vertical_rate"] = -back.vertical_rate
    back["icao24"], back["callsign"] = "4b1805", "DEP123"
    return back


def _taxiing() -> pd.DataFrame:
    d = _flight("EJU186H")
    ground = d[d.onground.astype(str).str.lower() == "true"].copy()
    ground["icao24"], ground["callsign"] = "440abc", "TAXI1"
    return ground


def _km_per_hour() -> pd.DataFrame:
    d = _flight("VLG1986")
    d["groundspeed"] = d.groundspeed * 1.852  # km/h written under the knots header
    d["icao24"], d["callsign"] = "3c6444", "KMH1"
    return d


@pytest.fixture(scope="module")
def capture(tmp_path_factory):
    parts = [_flight(n) for n in LANDINGS] + [_departure(), _taxiing(), _km_per_hour()]
    table = pd.concat(parts).sort_values("timestamp", kind="stable")
    path = tmp_path_factory.mktemp("capture") / "airport_capture.csv"
    table.to_csv(path, index=False)
    return path


@pytest.fixture(scope="module")
def opts():
    return CheckOptions(spec=load_spec("paper"), aircraft=profile("A320"))


def test_each_aircraft_is_judged_on_its_own(capture, opts):
    results = {r.label: r for r in check_traces(read_tracks(capture), opts)}
    assert set(results) == {*LANDINGS, "DEP123", "TAXI1", "KMH1"}
    for name in LANDINGS:  # the same verdicts as each landing's own file
        (alone,) = read_tracks(OPENSKY / f"{name}_20211007.csv")
        expected = [v.status for v in check_trace(alone, opts).approaches[-1].verdicts]
        assert results[name].judged and [v.status for v in results[name].approaches[-1].verdicts] == expected
    assert "no runway" in results["DEP123"].error or "approaches no runway" in results["DEP123"].error
    assert "ground-only track" in results["TAXI1"].error
    kmh = results["KMH1"].error
    assert "aircraft 3c6444 (KMH1)" in kmh and "wrong unit" in kmh and "km/h" in kmh


def test_the_command_line_prints_a_row_per_aircraft_and_judges_the_rest(capture, tmp_path):
    out = tmp_path / "capture.json"
    r = subprocess.run([sys.executable, "-m", "specmon", "check", str(capture), "--aircraft", "A320",
                        "--json", str(out)], capture_output=True, text=True, timeout=120,
                       env=dict(os.environ, COLUMNS="200"))
    assert r.returncode == 1, r.stderr  # EJU186H violates Φ1; the bad aircraft do not make it 2
    assert "ground-only track" in r.stdout and "KMH1" in r.stdout
    doc = json.loads(out.read_text())
    assert doc["summary"]["flights"] == 6 and doc["summary"]["errors"] == 3
    assert doc["summary"]["judged"] == 3


def test_ground_only_track_in_its_own_file_is_no_approach_not_a_unit_problem(tmp_path, opts):
    path = tmp_path / "taxi.csv"
    _taxiing().to_csv(path, index=False)
    (trace,) = read_tracks(path)  # no unit error: units are decided on airborne samples
    with pytest.raises(NoApproachError, match="ground-only track"):
        check_trace(trace, opts)


def test_units_are_decided_on_the_airborne_samples(tmp_path, opts):
    """A receiver that picks a landing up late: the last 20 s in the air, then the real
    roll-out and taxi.  On the ground OpenSky's positions stall and jump while the speed
    keeps coming, so over the whole track the speeds look 1.4 times the positions' (the old
    check said "wrong unit"); on the airborne samples the knots are right."""
    d = _flight("EJU186H")
    ground = (d.onground.astype(str).str.lower() == "true").to_numpy()
    d = d.iloc[int(np.flatnonzero(ground)[0]) - 20:]
    path = tmp_path / "late.csv"
    d.to_csv(path, index=False)
    (trace,) = read_tracks(path)  # read: no "wrong unit"
    assert np.nanmedian(trace.data.groundspeed[~ground[-len(trace):]]) > 60.0  # m/s: knots were right
