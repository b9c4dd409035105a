"""Data-quality findings on real ADS-B: nothing removed silently, every removal named by line."""

from __future__ import annotations

import numpy as np
import pytest

from specmon.adapters import read_tracks
from specmon import signals as S
from specmon.quality import clean, default_max_gap, gaps

from datapaths import OPENSKY


@pytest.fixture(scope="module")
def trace():
    (tr,) = read_tracks(OPENSKY / "VLG8018_20211007.csv")
    return tr


def test_real_stale_positions_are_set_aside_with_their_lines(trace):
    out = clean(trace)
    stale = [f for f in out.quality if f.kind == "stale"]
    assert stale and "line" in stale[0].message
    n = int(stale[0].message.split()[0])
    assert len(out) + n == len(trace)
    assert len(out.meta["stale_rows"]) == n  # kept for the datum estimate, not lost


def test_backwards_duplicate_and_spike(trace):
    d = trace.data.copy()
    d.loc[10, S.TIME] = d.loc[9, S.TIME]  # duplicate timestamp
    d.loc[20, S.TIME] = d.loc[15, S.TIME] - 3.0  # time goes backwards
    d.loc[30, S.LAT] += 0.05  # a 5.5 km jump and back: a spike
    out = clean(trace.with_data(d))
    kinds = {f.kind: f for f in out.quality}
    assert {"duplicate", "backwards", "spike"} <= set(kinds)
    line = int(trace.data[S.LINE][20])
    assert f"line {line}" in kinds["backwards"].message or f"lines {line}" in kinds["backwards"].message
    assert np.all(np.diff(out.t) > 0)
    assert not (out.data[S.LINE] == trace.data[S.LINE][30]).any()


def test_gaps_follow_the_sampling_period():
    """The one gap rule: longer than three median sampling periods, whatever the rate (no
    floor of seconds that would let a fast log hide dozens of samples)."""
    t = np.array([0.0, 1.0, 2.0, 3.0, 10.0, 11.0])
    assert default_max_gap(t) == 3.0
    assert gaps(t, 3.0).tolist() == [False, False, False, True, False, False]
    assert default_max_gap(np.arange(0.0, 100.0, 10.0)) == 30.0  # Flightradar24's ~10 s
    assert default_max_gap(np.arange(0.0, 10.0, 0.04)) == pytest.approx(0.12)  # a 25-Hz log
    assert default_max_gap(np.array([5.0])) == np.inf  # no interval: nothing to call a gap
