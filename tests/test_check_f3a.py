"""The real model-aircraft flight, judged with the user's own runway and specification files."""

from __future__ import annotations

import pytest

from specmon.adapters import read_tracks
from specmon.checker import CheckOptions, check_trace
from specmon.runways import runway_from_file
from specmon.spec import load_spec

from datapaths import MAVLINK, REPO


@pytest.fixture(scope="module")
def result():
    spec = load_spec(REPO / "flights" / "f3a_spec.toml")
    opts = CheckOptions(spec=spec, runway=runway_from_file(REPO / "flights" / "f3a_strip.toml"),
                        gate_height_m=spec.window["gate_height"])
    (trace,) = read_tracks(MAVLINK / "f3a_landing.tlog")
    return trace, check_trace(trace, opts)


def test_only_the_landing_is_an_approach(result):
    trace, r = result
    landed = [a for a in r.approaches if a.outcome == "landed"]
    assert len(landed) == 1
    a = landed[0]
    t0 = trace.t[0]
    # touchdown about 613 s into the log (the data's README); the window ends just before it
    assert 600.0 < a.window.t_end - t0 < 614.0
    assert a.window.h_start <= 30.0 and a.window.x_start < 150.0
    assert a.runway_source == "given" or "runway" in a.runway_source


def test_verdicts_are_decided_on_the_model_flight(result):
    _, r = result
    a = [a for a in r.approaches if a.outcome == "landed"][0]
    assert all(v.status in ("satisfied", "violated") for v in a.verdicts)
    by_id = {v.id: v for v in a.verdicts}
    # flown inside the speed, lateral-cone and glide-path bounds of the model's file
    assert by_id["phi1"].status == by_id["phi4"].status == by_id["phi5"].status == "satisfied"
