"""Φ and its conjuncts never disagree, and the window's unseen edges make verdicts unknown:
on every real flight of the repository (with the datum from the track, from --qnh, and lent
by the fleet), and on real flights cut to the classes they lack — a track that ends at the
threshold with a datum uncertain by more than h_f, and one that starts inside the window."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from specmon import signals as S
from specmon.adapters import read_tracks
from specmon.aircraft import profile
from specmon.checker import CheckOptions, check_trace
from specmon.spec import load_spec
from specmon.trace import Datum
from specmon.verdict import SATISFIED, UNKNOWN, VIOLATED

from datapaths import FR24, OPENSKY

REAL = sorted(p for p in OPENSKY.glob("*.csv") if not p.name.startswith("WZZ1305")) + [FR24]


@pytest.fixture(scope="module")
def opts():
    return CheckOptions(spec=load_spec("paper"), aircraft=profile("A320"))


def agree(approach) -> None:
    phi, conjuncts = approach.verdicts[0], approach.verdicts[1:6]
    statuses = [v.status for v in conjuncts]
    if VIOLATED in statuses:  # a conjunct violated in the window: the until fails before its end
        assert phi.status == VIOLATED, (approach.runway.name, statuses, phi.lower, phi.upper)
    if phi.status == SATISFIED:
        assert statuses == [SATISFIED] * 5
    if phi.status == VIOLATED and VIOLATED not in statuses:  # only when the end never came
        assert approach.window.end != "h ≤ h_f"


@pytest.mark.parametrize("path", REAL, ids=lambda p: p.stem[:7])
@pytest.mark.parametrize("datum", ["track", "qnh", "fleet"])
def test_phi_and_its_conjuncts_never_disagree_on_the_real_flights(path, datum, opts):
    (trace,) = read_tracks(path)
    o = {"track": opts, "qnh": replace(opts, qnh_hpa=1028.0),
         "fleet": replace(opts, datum_hint=Datum("fleet", 117.0, 5.7, "a test's lent datum"))}[datum]
    for a in check_trace(trace, o).approaches:
        agree(a)


def test_a_gap_does_not_hide_the_end_of_the_window(opts):
    """KBD216 at Le Bourget: Φ1 violated after 7-s and 16-s gaps in the data; Φ was unknown
    with an upper bound above zero (the end of the window was allowed to come in a gap)."""
    (trace,) = read_tracks(OPENSKY / "KBD216_20211007.csv")
    a = check_trace(trace, opts).approaches[-1]
    assert a.verdicts[1].status == VIOLATED and a.verdicts[0].status == VIOLATED
    assert a.verdicts[0].upper < 0


def _cut_at_the_window_end(opts):
    (trace,) = read_tracks(OPENSKY / "VLG8018_20211007.csv")
    a = check_trace(trace, opts).approaches[-1]
    last = int(a.trace.data[S.LINE].iloc[-1])
    return trace.with_data(trace.data[trace.data[S.LINE] <= last]), a


def test_a_track_ending_at_h_f_within_the_datum_uncertainty_is_unknown(opts):
    """VLG8018 cut at its window's last sample (h ≈ 0.1 m), its datum lent with ±5.7 m (more
    than h_f = 4.6 m): whether h ≤ h_f was reached is not certain, so nothing is satisfied."""
    cut, whole = _cut_at_the_window_end(opts)
    assert [v.status for v in whole.verdicts] == [SATISFIED] * 6  # with its touchdown after
    lent = Datum("fleet", whole.datum.offset_m, 5.7, "a test's lent datum")
    a = check_trace(cut, replace(opts, datum_hint=lent)).approaches[-1]
    assert a.datum.method == "fleet"
    assert [v.status for v in a.verdicts] == [UNKNOWN] * 6
    assert "h ≤ h_f is not certain" in a.verdicts[1].reason and "not certain" in a.window.end
    agree(a)


def test_a_track_ending_below_h_f_by_more_than_the_uncertainty_keeps_its_verdicts(opts):
    cut, whole = _cut_at_the_window_end(opts)
    lent = Datum("fleet", whole.datum.offset_m, 1.0, "a test's lent datum")
    a = check_trace(cut, replace(opts, datum_hint=lent)).approaches[-1]
    assert [v.status for v in a.verdicts] == [SATISFIED] * 6


def test_a_track_starting_inside_the_window_is_unknown_and_says_so(opts):
    """VLG8018 from its first sample within 535 m of the threshold (below the 1000-ft gate):
    what came before is unseen, so no verdict is satisfied, and the reason says why."""
    (trace,) = read_tracks(OPENSKY / "VLG8018_20211007.csv")
    whole = check_trace(trace, opts).approaches[-1]
    d = whole.approach_trace.data
    line = int(d[S.LINE].iloc[int(np.argmin(np.abs(d[S.X].to_numpy() - 535.0)))])
    late = trace.with_data(trace.data[trace.data[S.LINE] >= line])
    result = check_trace(late, opts)
    a = result.approaches[-1]
    assert a.window.x_start < 600.0
    assert all(v.status == UNKNOWN for v in a.verdicts)
    assert all("the track starts inside the window" in v.reason for v in a.verdicts[1:6])
    assert any(f.kind == "start" for f in a.quality)
