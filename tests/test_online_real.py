"""The online monitor on the real flights: every OpenSky landing's judged window, fed sample by
sample, gives the offline checker's verdicts exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest

import specmon.checker as check
from specmon.adapters import read_tracks
from specmon.aircraft import profile
from specmon.checker import CheckOptions, check_trace
from specmon.errors import InputError
from specmon.monitor import evaluate
from specmon.online import OnlineMonitor
from specmon.spec import load_spec

from datapaths import FR24
from test_online import assert_same_verdicts


def judged_windows(path, opts, monkeypatch):
    """(window, spec, values, unavailable, offline verdicts) of each approach check_trace judges."""
    seen = []

    def recording(window, spec, values, unavailable=None):
        verdicts = evaluate(window, spec, values, unavailable)
        seen.append((window, spec, dict(values), dict(unavailable or {}), verdicts))
        return verdicts

    monkeypatch.setattr(check, "evaluate", recording)
    (trace,) = read_tracks(path)
    try:
        check_trace(trace, opts)
    except InputError:
        pass  # a flight the checker cannot judge (WZZ1305 ends far out): nothing to compare
    return seen


def feed(window, spec, values, unavailable):
    psi_key = "__psi" if window.psi is not None else None
    mon = OnlineMonitor(spec, values, unavailable, h_uncertainty=window.h_uncertainty, psi_key=psi_key)
    data = window.trace.data
    numeric = [c for c in data.columns if np.issubdtype(data[c].dtype, np.number)]
    rows = data[numeric].to_dict("records")
    reasons = iter(window.gap_reasons)
    for i, row in enumerate(rows):
        if psi_key:
            row[psi_key] = float(window.psi[i])
        mon.update(row)
        if window.unknown_after[i]:
            mon.mark_gap(next(reasons))
    return mon.finish(window.open_end)


@pytest.mark.parametrize("vso", [True, False], ids=["A320", "no V_so"])
def test_every_opensky_landing_online_equals_offline(opensky_files, monkeypatch, vso):
    opts = CheckOptions(spec=load_spec("paper"), aircraft=profile("A320") if vso else None)
    judged = 0
    statuses = set()
    for path in opensky_files:
        for window, spec, values, unavailable, offline in judged_windows(path, opts, monkeypatch):
            online = feed(window, spec, values, unavailable)
            assert_same_verdicts(offline, online)
            judged += 1
            statuses.update(v.status for v in online)
    assert judged >= 19  # all but the track that ends 4.5 km out
    assert len(statuses) >= 2  # real verdicts, not one answer for all


def test_flightradar24_flight_online_equals_offline(monkeypatch):
    opts = CheckOptions(spec=load_spec("paper"), aircraft=profile("A359"))
    judged = judged_windows(FR24, opts, monkeypatch)
    assert judged
    for window, spec, values, unavailable, offline in judged:
        assert_same_verdicts(offline, feed(window, spec, values, unavailable))


def test_a_real_violation_is_announced_where_the_offline_report_puts_it(opensky_files, monkeypatch):
    """The live printer's line: the first violation's time, x and h, as the offline report."""
    opts = CheckOptions(spec=load_spec("paper"), aircraft=profile("A320"))
    found = 0
    for path in opensky_files[:8]:
        for window, spec, values, unavailable, offline in judged_windows(path, opts, monkeypatch):
            mon = OnlineMonitor(spec, values, unavailable, h_uncertainty=window.h_uncertainty,
                                psi_key=None if window.psi is None else "__psi")
            data = window.trace.data
            changes = {}
            for i, row in enumerate(data.to_dict("records")):
                if window.psi is not None:
                    row["__psi"] = float(window.psi[i])
                for c in mon.update(row).changes:
                    changes[c.id] = c
                if window.unknown_after[i]:
                    mon.mark_gap()
            for v in offline[1:]:
                if v.status == "violated" and v.first_violation and v.first_violation["margin"] < 0:
                    c = changes[v.id]
                    if math.isfinite(window.h_uncertainty) and window.h_uncertainty == 0:
                        assert (c.t, c.x, c.h) == (v.first_violation["t"], v.first_violation["x"],
                                                   v.first_violation["h"])
                        assert c.margin == v.first_violation["margin"]
                    found += 1
    assert found >= 1
