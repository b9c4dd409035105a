"""Users' STL specifications through rtamt: the FSF criteria on a real flight, unknowns, errors."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from specmon.adapters import read_tracks
from specmon.aircraft import profile
from specmon.checker import CheckOptions, check_trace
from specmon.errors import InputError
from specmon.spec import StlSpec, load_spec
from specmon.stl import evaluate_stl
from specmon.trace import Trace

from datapaths import OPENSKY


def test_fsf_criteria_on_a_real_landing():
    (trace,) = read_tracks(OPENSKY / "VLG8018_20211007.csv")
    a = check_trace(trace, CheckOptions(spec=load_spec("fsf"), aircraft=profile("A320"))).approaches[-1]
    by_id = {v.id: v for v in a.verdicts}
    assert list(by_id) == ["fsf_speed_1000", "fsf_sink_1000", "fsf_localizer_1000", "fsf_glideslope_1000",
                           "fsf_stabilized_500"]
    # the sink-rate criterion, checked independently on the samples below 1000 ft
    d = a.approach_trace.data
    gated = (d.h <= 304.8) & (d.h > 4.572)
    sink_violated = bool((d.w[gated] > 5.08).any())
    assert (by_id["fsf_sink_1000"].status == "violated") == sink_violated
    assert by_id["fsf_localizer_1000"].status == "satisfied"  # |y| under 25 m all the way
    assert all(v.robustness is not None for v in a.verdicts)


def _trace(h, t=None):
    t = np.arange(len(h), dtype=float) if t is None else np.asarray(t, float)
    return Trace(pd.DataFrame({"time": t, "h": np.asarray(h, float)}))


SPEC = StlSpec("low", "stays above {lim}", "always(h >= {lim})")


def test_datum_uncertainty_and_gaps_leave_it_unknown():
    tr = _trace([12.0, 11.0, 12.0, 13.0])  # 2 m above the limit of 9 m
    assert evaluate_stl(SPEC, tr, {"lim": 9.0}, "x.toml").status == "satisfied"
    v = evaluate_stl(SPEC, tr, {"lim": 9.0}, "x.toml", h_uncertainty=5.0)
    assert v.status == "unknown" and "uncertainty" in v.reason
    assert (v.lower, v.upper) == pytest.approx((-3.0, 7.0))
    gap = np.array([False, True, False, False])
    v = evaluate_stl(SPEC, tr, {"lim": 9.0}, "x.toml", gap_after=gap)
    assert v.status == "unknown" and "gaps" in v.reason
    # a violation seen in the data is decided whatever the gaps
    assert evaluate_stl(SPEC, _trace([12.0, 8.0, 12.0]), {"lim": 9.0}, "x.toml",
                        gap_after=np.array([True, False, False])).status == "violated"


def test_bad_formula_and_missing_parameter_are_one_line_errors():
    with pytest.raises(InputError, match=r"my\.toml.*STL specification bad"):
        evaluate_stl(StlSpec("bad", "bad", "always(h >= )"), _trace([1.0, 2.0]), {}, "my.toml")
    v = evaluate_stl(SPEC, _trace([1.0, 2.0]), {}, "my.toml")
    assert v.status == "unknown" and "lim" in v.reason


def test_each_formula_is_parsed_once_and_the_reused_monitor_equals_a_fresh_one():
    """rtamt parses a formula once per process; the monitor reused on approaches at other
    sampling periods gives what a freshly parsed one gives (the reuse is only safe if so)."""
    from specmon import stl

    spec = load_spec("fsf")
    opts = CheckOptions(spec=spec, aircraft=profile("A320"))
    traces = [read_tracks(OPENSKY / name)[0] for name in ("VLG8018_20211007.csv", "EJU186H_20211007.csv")]
    approaches = [check_trace(tr, opts).approaches[-1] for tr in traces]
    # one of them resampled at another period, so that the shared monitor sees two periods
    slow = approaches[0].approach_trace
    slow = slow.with_(data=slow.data.iloc[::2].reset_index(drop=True))
    windows = [a.approach_trace for a in approaches] + [slow]
    values = approaches[0].parameters
    stl._parsed.cache_clear()
    reused = [[evaluate_stl(s, w, values, "fsf") for s in spec.stl] for w in windows]
    assert stl._parsed.cache_info().misses == len(spec.stl)  # each formula parsed once for all windows
    fresh = []
    for w in windows:
        row = []
        for s in spec.stl:
            stl._parsed.cache_clear()
            row.append(evaluate_stl(s, w, values, "fsf"))
        fresh.append(row)
    assert [[(v.status, v.robustness, v.lower, v.upper) for v in row] for row in reused] == \
        [[(v.status, v.robustness, v.lower, v.upper) for v in row] for row in fresh]
    assert {v.status for row in reused for v in row} >= {"satisfied"}
