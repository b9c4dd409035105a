"""What is an approach, on the repository's real flights and on real flights transformed
into the classes they lack: a level pass at 2000 ft (and at 800 ft, inside the gate) along
a runway's axis, a departure climbing along an extended centreline.  A final approach
descends towards the runway on a glide path; the others are no approach, offline and live."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from specmon import frame
from specmon.adapters import read_tracks
from specmon.aircraft import profile
from specmon.checker import CheckOptions, check_trace
from specmon.errors import NoApproachError
from specmon.glidepath import vertical_profile
from specmon.live import Completed, LiveConfig, LiveSession
from specmon.runways import RunwayDatabase
from specmon.spec import load_spec

from datapaths import FR24, OPENSKY

DB = RunwayDatabase.bundled()


@pytest.fixture(scope="module")
def opts():
    return CheckOptions(spec=load_spec("paper"), aircraft=profile("A320"))


def _table(name: str) -> pd.DataFrame:
    return pd.read_csv(OPENSKY / f"{name}_20211007.csv", dtype={"icao24": str, "callsign": str, "squawk": str})


def _level(tmp_path, feet: float):
    """VLG8018's approach to Orly 06 flown level at ``feet`` (pressure altitude): the
    positions, speeds and tracks of the real flight, its airborne samples only."""
    d = _table("VLG8018")
    d = d[d.onground.astype(str).str.lower() == "false"].copy()
    d["altitude"], d["vertical_rate"] = feet, 0.0
    path = tmp_path / f"level_{feet:.0f}.csv"
    d.to_csv(path, index=False)
    return path


def _departure(tmp_path):
    """AFR26TR's positions towards Paris-CDG 08R from 9 km to 1.5 km out, climbing at
    2000 ft/min from 3500 ft (through 5000 ft): a departure from elsewhere along the centreline."""
    d = _table("AFR26TR")
    x, _, _ = frame.position(d.latitude, d.longitude, np.zeros(len(d)), DB.get("LFPG/08R"))
    d = d[(x < 9000) & (x > 1500)].copy()
    seconds = (pd.to_datetime(d.timestamp) - pd.to_datetime(d.timestamp).iloc[0]).dt.total_seconds()
    d["altitude"], d["vertical_rate"], d["onground"] = 3500.0 + seconds * 2000 / 60, 2000.0, False
    path = tmp_path / "departure.csv"
    d.to_csv(path, index=False)
    return path


@pytest.mark.parametrize("feet", [2000.0, 1100.0])
def test_a_level_pass_along_the_runway_is_no_approach(tmp_path, opts, feet):
    (trace,) = read_tracks(_level(tmp_path, feet))
    with pytest.raises(NoApproachError, match=r"along LFPO/06 it is in level flight along its axis"):
        check_trace(trace, opts)


def test_a_departure_climbing_along_a_centreline_is_no_go_around(tmp_path, opts):
    (trace,) = read_tracks(_departure(tmp_path))
    with pytest.raises(NoApproachError, match=r"along LFPG/08R it is in a climb along its axis"):
        check_trace(trace, opts)


def test_live_ends_a_level_pass_as_no_approach(tmp_path):
    """Live, without a datum the level pass at 1100 ft is inside the gate and established;
    at its end the same rule says it was no approach, and no verdict is reported."""
    (trace,) = read_tracks(_level(tmp_path, 1100.0))
    spec = load_spec("paper")
    values = spec.values()
    values["V_so"] = profile("A320").vso_mps
    session = LiveSession(LiveConfig(spec=spec, values=values, runways=DB.airport("LFPO")))
    events = []
    for row in trace.data.to_dict("records"):
        events += session.add("k", row, trace.aircraft)
        events += session.tick(session.clock)
    events += session.close()
    (done,) = [e for e in events if isinstance(e, Completed)]
    assert done.not_judged.startswith("not an approach: level flight") and done.verdicts == []


REAL = sorted(p for p in OPENSKY.glob("*.csv") if not p.name.startswith("WZZ1305")) + [FR24]


@pytest.mark.parametrize("path", REAL, ids=lambda p: p.stem[:7])
def test_every_approach_reported_on_the_real_flights_descends_to_the_runway(path, opts):
    """No approach is reported that does not descend to the runway: over its final stretch
    each judged approach descends on a path of 1° or more, and its lowest point before
    the threshold is within 3 km of it."""
    (trace,) = read_tracks(path)
    for a in check_trace(trace, opts).approaches:
        d = a.approach_trace.data
        airborne = ~d.onground.astype("boolean").fillna(False).to_numpy(bool) if "onground" in d else None
        p = vertical_profile(d.time.to_numpy(float), d.x.to_numpy(float), d.alt.to_numpy(float),
                             airborne if airborne is not None else np.ones(len(d), bool))
        assert p.is_approach and p.angle_deg >= 1.0, (a.runway.name, p)
        before = d.x.to_numpy(float) > 0
        assert np.nanmin(d.x.to_numpy(float)[before]) < 3000.0


def test_an_approach_whose_descent_cannot_be_told_is_not_judged_with_the_reason(opts):
    """FHMAC's second circuit at Étampes is aligned with 06L for three airborne samples
    before the threshold: too few to tell a descent from a level pass."""
    (trace,) = read_tracks(OPENSKY / "FHMAC_20211007.csv")
    result = check_trace(trace, opts)
    assert len(result.approaches) == 2
    (finding,) = [f for f in result.quality if f.kind == "approach"]
    assert "LFOX/06L not judged: it may be no approach: its vertical profile cannot be told" in finding.message


def _rollout_after_silence(tmp_path):
    """EJU186H's approach to Orly 06, then its roll-out seen again 35 s later (a receiver
    that loses the aircraft low and finds it on the runway): 40 samples along the centreline
    from 125 kt down to 25 kt, with a transponder that sends no on-ground flag, no altitude,
    and its heading 90° off (the track column on the ground is often the heading)."""
    from specmon.runways import destination

    rw = DB.get("LFPO/06")
    d = _table("EJU186H")
    air = d[d.onground.astype(str).str.lower() == "false"].copy()
    t0 = pd.to_datetime(air.timestamp.iloc[-1])
    rows, dist, speed = [], 300.0, 125.0
    for k in range(1, 41):
        speed = max(25.0, speed - 2.5)
        dist += speed * 0.514444
        lat, lon = destination(rw.lat, rw.lon, rw.heading_deg, dist)
        r = air.iloc[-1].copy()
        r["timestamp"] = (t0 + pd.Timedelta(seconds=35 + k)).strftime("%Y-%m-%dT%H:%M:%SZ")
        r["latitude"], r["longitude"], r["groundspeed"] = lat, lon, speed
        r["track"], r["vertical_rate"], r["onground"], r["altitude"] = (rw.heading_deg + 90) % 360, 0.0, False, np.nan
        rows.append(r)
    path = tmp_path / "rollout.csv"
    pd.concat([air, pd.DataFrame(rows)]).to_csv(path, index=False)
    return path


def test_a_roll_out_seen_after_the_approach_makes_it_landed(tmp_path, opts):
    (trace,) = read_tracks(_rollout_after_silence(tmp_path))
    a = check_trace(trace, opts).approaches[-1]
    assert a.runway.name == "LFPO/06" and a.outcome == "landed"
    # the datum's account does not contradict it: it found no altitude to fix, not "no touchdown"
    assert not a.datum.resolved and "no touchdown" not in a.datum.detail


def _real_profiles() -> list[tuple[np.ndarray, np.ndarray]]:
    """Every real approach's (altitude, distance) before the threshold, as the glide-path fit
    sees them."""
    runs = []
    for path in REAL:
        (trace,) = read_tracks(path)
        for a in check_trace(trace, CheckOptions(spec=load_spec("paper"), aircraft=profile("A320"))).approaches:
            d = a.approach_trace.data
            keep = (d.x.to_numpy(float) > 0) & np.isfinite(d.alt.to_numpy(float))
            runs.append((d.alt.to_numpy(float)[keep], d.x.to_numpy(float)[keep]))
    return runs


def test_theil_sen_slope_is_scipys_on_real_approaches_and_on_ties():
    """The glide-path slope (written out for speed) is scipy's Theil-Sen estimate to the bit: on
    every real approach's altitude against distance (25-ft steps: many equal slopes) and on
    samples with repeated distances."""
    from scipy.stats import theilslopes

    from specmon.glidepath import theil_sen_slope

    runs = _real_profiles()
    rng = np.random.default_rng(5)
    x = np.repeat(rng.uniform(0, 8000, 40), 3)  # each distance three times
    runs.append((np.round(x * 0.05 + rng.normal(0, 10, len(x)), 0), x))
    assert len(runs) >= 20
    for y, x in runs:
        with np.errstate(invalid="ignore", divide="ignore"):
            expected = theilslopes(y, x)[0]
        assert theil_sen_slope(y, x) == expected


def test_theil_sen_climb_test_without_the_median_decides_as_the_median():
    """The climb test's slope, told without the median where most slopes are above the climb
    limit, is the full median's wherever that is at most the limit and None only where it is
    above: on real approaches (descents: no median needed) and on runs whose slope lies at
    the limit, just above and just below it, with odd and even numbers of slopes and ties."""
    from specmon.glidepath import CLIMB_SLOPE, theil_sen_slope

    runs = _real_profiles()
    rng = np.random.default_rng(11)
    for n in (5, 6, 7, 40, 41):
        for slope in (CLIMB_SLOPE * 1.5, CLIMB_SLOPE, CLIMB_SLOPE * (1 + 1e-12), CLIMB_SLOPE * 0.5, 0.05):
            x = np.sort(rng.uniform(0, 8000, n))
            runs.append((slope * x + rng.normal(0, 2, n), x))
            runs.append((np.round(slope * x / 7.62) * 7.62, np.repeat(x[: (n + 1) // 2], 2)[:n]))  # ties
    skipped = 0
    for y, x in runs:
        full = theil_sen_slope(y, x)
        told = theil_sen_slope(y, x, at_most=CLIMB_SLOPE)
        assert told == (full if full <= CLIMB_SLOPE else None)
        dx = x[:, np.newaxis] - x
        slopes = ((y[:, np.newaxis] - y)[dx > 0]) / dx[dx > 0]
        skipped += np.count_nonzero(slopes <= CLIMB_SLOPE) <= (slopes.size - 1) // 2
    assert skipped >= 20  # the median was left out on most runs: the shortcut itself is tested
