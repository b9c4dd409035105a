"""readsb trace files hold an aircraft's day: several flights, cut by ground time, each
labelled by its own callsign.  Built from the repository's real OpenSky landings with the
fixture writer's layout (tests/fixtures/make_readsb_fixture.py): two full-stop landings at
Orly three hours apart under one address, the same two with a minute on the runway and a minute and
a half unseen (shorter than a ground time: one flight), and FHMAC's circuits at Toussus (a taxi-out on the
ground, then low approaches) as one flight."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd
import pytest

from specmon.adapters import read_tracks
from specmon.aircraft import profile
from specmon.checker import CheckOptions, check_traces
from specmon.spec import load_spec

from datapaths import OPENSKY

sys.path.insert(0, str(Path(__file__).parent / "fixtures"))
from make_readsb_fixture import entries  # noqa: E402  (the layout the fixture is written in)


def _table(name: str, shift_s: float = 0.0) -> pd.DataFrame:
    t = pd.read_csv(OPENSKY / f"{name}_20211007.csv", dtype={"icao24": str, "callsign": str})
    t["timestamp"] = (pd.to_datetime(t.timestamp) + pd.Timedelta(seconds=shift_s)).dt.strftime("%Y-%m-%dT%H:%M:%SZ")
    return t


def _document(tables: list[pd.DataFrame], path: Path) -> Path:
    base = pd.Timestamp(tables[0].timestamp.iloc[0]).timestamp() - 0.5
    trace = []
    for table in tables:
        rows = entries(table, base)
        rows[0][6] = 2  # readsb marks the start of a new leg
        trace += rows
    doc = {"icao": "345043", "r": "EC-MKL", "t": "A320", "timestamp": base, "trace": trace}
    path.write_text(json.dumps(doc))
    return path


@pytest.fixture(scope="module")
def opts():
    return CheckOptions(spec=load_spec("paper"), aircraft=profile("A320"))


def test_two_landings_hours_apart_are_two_flights_with_their_own_callsigns(tmp_path, opts):
    first = _table("VLG8018")
    second = _table("VLG8030")
    gap = (pd.Timestamp(first.timestamp.iloc[-1]) - pd.Timestamp(second.timestamp.iloc[0])).total_seconds()
    second = _table("VLG8030", shift_s=gap + 3 * 3600)  # three hours at the gate after the first
    path = _document([first, second], tmp_path / "trace_full_345043.json")
    traces = read_tracks(path)
    assert [t.label for t in traces] == ["VLG8018", "VLG8030"]
    assert [t.aircraft["flight"] for t in traces] == [1, 2]
    assert all(t.aircraft["icao24"] == "345043" for t in traces)
    results = check_traces(traces, opts)
    for r, runway in zip(results, ("LFPO/06", "LFPO/25")):
        assert r.judged and [a.outcome for a in r.approaches] == ["landed"]
        assert r.approaches[0].runway.name == runway


def test_a_stop_shorter_than_the_ground_time_is_not_a_new_flight(tmp_path):
    first = _table("VLG8018")
    ground = first.onground.astype(str).str.lower().eq("true").to_numpy()
    first = first.iloc[: int(ground.argmax()) + 60]  # a minute on the runway
    second = _table("VLG8030")
    gap = (pd.Timestamp(first.timestamp.iloc[-1]) - pd.Timestamp(second.timestamp.iloc[0])).total_seconds()
    path = _document([first, _table("VLG8030", shift_s=gap + 90)], tmp_path / "trace_full_345043.json")
    (trace,) = read_tracks(path)
    assert trace.label == "VLG8018" and "flight" not in trace.aircraft


def test_a_taxi_out_and_circuits_stay_one_flight(tmp_path):
    circuits = _table("FHMAC").dropna(subset=["altitude", "groundspeed", "track", "vertical_rate", "squawk"])
    path = _document([circuits], tmp_path / "trace_full_39b002.json")
    (trace,) = read_tracks(path)
    assert trace.label == "FHMAC" and "flight" not in trace.aircraft
