"""Holes in the data: empty or NaN values are gaps wherever they occur.  They never move a
window's start, never split an approach, and a window whose start or middle the data do not
show is never satisfied (the issue's cases on the bundled VLG8018 landing and a sim trace)."""

from __future__ import annotations

import io

import numpy as np
import pandas as pd
import pytest

from datapaths import OPENSKY
from specmon import signals as S
from specmon.adapters import read_tracks
from specmon.aircraft import profile
from specmon.approach import _runs
from specmon.checker import CheckOptions, check_trace
from specmon.spec import load_spec

VLG8018 = OPENSKY / "VLG8018_20211007.csv"
OPTS = CheckOptions(spec=load_spec("paper"), aircraft=profile("A320"))
NUMERIC = ["latitude", "longitude", "altitude", "groundspeed", "track", "vertical_rate"]
# the original window: 13:44:27Z (x 5573 m) to 13:45:45Z (x -170 m), every spec satisfied
WINDOW_START = pd.Timestamp("2021-10-07T13:44:27Z")


def judge(frame: pd.DataFrame, tmp_path, name="mutated.csv"):
    path = tmp_path / name
    frame.to_csv(path, index=False)
    [trace] = read_tracks(path)
    return check_trace(trace, OPTS)


def original() -> pd.DataFrame:
    return pd.read_csv(VLG8018, dtype=str, keep_default_na=False)


def between(frame, start: str, stop: str) -> np.ndarray:
    t = pd.to_datetime(frame["timestamp"])
    return ((t >= pd.Timestamp(start)) & (t < pd.Timestamp(stop))).to_numpy()


def statuses(approach) -> dict[str, str]:
    return {v.id: v.status for v in approach.verdicts}


def test_the_original_is_satisfied_from_5573_m(tmp_path):
    [a] = judge(original(), tmp_path).approaches
    assert round(a.window.x_start) == 5573 and set(statuses(a).values()) == {"satisfied"}


@pytest.mark.parametrize("how", ["blank altitude", "NaN everywhere", "rows deleted"])
def test_a_30_s_hole_mid_window_is_a_gap_not_a_new_window(tmp_path, how):
    d = original()
    hole = between(d, "2021-10-07T13:44:50Z", "2021-10-07T13:45:20Z")
    if how == "blank altitude":
        d.loc[hole, "altitude"] = ""
    elif how == "NaN everywhere":
        d.loc[hole, NUMERIC] = "NaN"
    else:
        d = d[~hole]
    result = judge(d, tmp_path)
    [a] = result.approaches  # one approach, not two judged on the same samples
    assert round(a.window.x_start) == 5573 and round(a.window.x_end) == -170
    assert set(statuses(a).values()) == {"unknown"}
    assert all("gap of 31 s in the data" in v.reason for v in a.verdicts)


@pytest.mark.parametrize("how", ["blank altitude", "rows deleted"])
def test_a_hole_where_the_gate_is_passed_leaves_the_start_unknown(tmp_path, how):
    d = original()
    hole = between(d, "2021-10-07T13:44:10Z", "2021-10-07T13:44:40Z")  # the gate at 13:44:27
    if how == "blank altitude":
        d.loc[hole, "altitude"] = ""
    else:
        d = d[~hole]
    [a] = judge(d, tmp_path).approaches
    assert set(statuses(a).values()) == {"unknown"}
    assert all("before the window's first sample, where the gate was passed" in v.reason for v in a.verdicts)


def test_data_that_begin_inside_the_window_leave_its_start_unknown(tmp_path):
    d = original()
    t = pd.to_datetime(d["timestamp"])
    [a] = judge(d[(t >= WINDOW_START + pd.Timedelta(seconds=20)).to_numpy()], tmp_path).approaches
    assert set(statuses(a).values()) == {"unknown"}
    assert "the track starts inside the window" in a.verdicts[1].reason


def test_a_violation_stays_decided_when_the_start_is_unknown(tmp_path):
    """Unknown samples before the window can hide a violation, never undo one."""
    d = original()
    t = pd.to_datetime(d["timestamp"])
    late = d[(t >= WINDOW_START + pd.Timedelta(seconds=20)).to_numpy()]
    opts = CheckOptions(spec=load_spec("paper"), aircraft=profile("A320"), overrides={"delta_v": 0.2})
    late.to_csv(tmp_path / "late.csv", index=False)
    [trace] = read_tracks(tmp_path / "late.csv")
    [a] = check_trace(trace, opts).approaches
    assert statuses(a)["phi2"] == "violated" and statuses(a)["phi"] == "violated"


def test_a_native_sim_trace_with_a_6_s_hole_keeps_its_798_m_window(tmp_path):
    from specmon.sim.runner import Scenario, run_approach

    trace = run_approach(Scenario(), keep_samples=False).trace
    path = tmp_path / "run.csv"
    trace.to_csv(path)
    first, body = path.read_text().split("\n", 1)
    d = pd.read_csv(io.StringIO(body))
    t_in = d.loc[d[S.X] < 800, S.TIME].iloc[0]
    hole = (d[S.TIME] > t_in + 3) & (d[S.TIME] < t_in + 9)
    d.loc[hole, list(S.FRAME)] = np.nan
    with path.open("w") as fh:
        fh.write(first + "\n")
        d.to_csv(fh, index=False, float_format="%.17g")
    [whole] = check_trace(trace, CheckOptions(spec=load_spec("paper"), vso_mps=35.0)).approaches
    [a] = check_trace(read_tracks(path)[0], CheckOptions(spec=load_spec("paper"), vso_mps=35.0)).approaches
    assert round(a.window.x_start) == round(whole.window.x_start) == 798
    assert statuses(whole)["phi"] == "satisfied" and set(statuses(a).values()) == {"unknown"}


def test_runs_are_split_by_what_was_seen_not_by_holes():
    """Aligned samples 60 s apart: one approach across a hole while closing in, two across a
    hole after which the aircraft is farther out (a second approach), or when non-aligned
    samples were seen in between (a circuit)."""
    t = np.arange(10.0)
    t[5:] += 60.0
    mask = np.ones(10, bool)
    closing = np.linspace(5000.0, 500.0, 10)
    assert _runs(mask, t, 30.0, closing) == [(0, 9)]
    farther = np.concatenate([closing[:5], closing[:5] + 3000.0])
    assert _runs(mask, t, 30.0, farther) == [(0, 4), (5, 9)]
    seen = np.arange(12.0)
    seen[6:] += 60.0
    circuit = np.ones(12, bool)
    circuit[5:7] = False
    assert _runs(circuit, seen, 30.0, np.linspace(5000.0, 500.0, 12)) == [(0, 4), (7, 11)]
    unseen = np.linspace(5000.0, 500.0, 12)
    unseen[5:7] = np.nan  # rows whose position is missing: a hole, not a circuit
    assert _runs(circuit, seen, 30.0, unseen) == [(0, 11)]
