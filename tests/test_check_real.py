"""The offline pipeline on the real flights of ../shared/flights (OpenSky and Flightradar24).

The expected runways were checked by hand against the geometry: each is the runway whose
extended centreline the final 3 km of the track follow within a few tens of metres, while
the neighbouring parallel runways are 300 m or more to the side.
"""

from __future__ import annotations

import numpy as np
import pytest

from specmon.adapters import read_tracks
from specmon.aircraft import profile
from specmon.checker import CheckOptions, check_trace
from specmon.errors import InputError
from specmon.verdict import SATISFIED, UNKNOWN
from specmon.spec import load_spec

from datapaths import FR24, OPENSKY

EXPECTED_RUNWAY = {
    "AFR26TR": "LFPG/08R", "AFR33GX": "LFPG/08R", "AFR54JE": "LFPG/08R", "AFR71ZP": "LFPG/08R",
    "AFR91VN": "LFPG/26L", "AFR98HL": "LFPG/09R", "DAH1000": "LFPG/26L", "EJU186H": "LFPO/06",
    "EJU948D": "LFPG/26L", "FDX5093": "LFPG/09R", "FHMAC": "LFOX/06L", "JAL45": "LFPG/08R",
    "KBD216": "LFPB/27", "LMJ559R": "LFPB/07", "SVA127": "LFPG/08R", "TVF22LK": "LFPO/25",
    "VLG1986": "LFPO/06", "VLG8018": "LFPO/06", "VLG8030": "LFPO/25",
}


@pytest.fixture(scope="module")
def opts():
    return CheckOptions(spec=load_spec("paper"), aircraft=profile("A320"))


@pytest.mark.parametrize("name", sorted(EXPECTED_RUNWAY))
def test_runway_detected_and_track_follows_its_centreline(name, opts):
    (trace,) = read_tracks(OPENSKY / f"{name}_20211007.csv")
    result = check_trace(trace, opts)
    assert result.approaches, result.quality
    last = result.approaches[-1]
    assert last.runway.name == EXPECTED_RUNWAY[name]
    d = last.approach_trace.data
    final = (d.x > 0) & (d.x < 3000)
    assert np.median(np.abs(d.y[final])) < 40.0
    assert len(last.verdicts) == 6 and last.verdicts[0].id == "phi"


def test_track_ending_far_out_is_a_clear_error(opts):
    (trace,) = read_tracks(OPENSKY / "WZZ1305_20211007.csv")  # ends 4.5 km before LFOB/30 at 750 ft
    with pytest.raises(InputError, match=r"approach to LFOB/30 not judged: .*holds 1 sample"):
        check_trace(trace, opts)


@pytest.mark.parametrize("name", ["EJU186H", "KBD216", "LMJ559R", "TVF22LK", "VLG1986", "VLG8018", "VLG8030", "AFR26TR"])
def test_datum_from_the_ground_samples_brings_the_field_to_zero(name, opts):
    (trace,) = read_tracks(OPENSKY / f"{name}_20211007.csv")
    a = check_trace(trace, opts).approaches[-1]
    assert a.datum.method == "touchdown" and a.datum.uncertainty_m < 8.0
    # one QNH for Paris that afternoon: the offsets of all airports agree within a few metres
    assert 105.0 < a.datum.offset_m < 130.0
    d = a.approach_trace.data
    if a.outcome == "landed" and (d.x < -300).any():
        rollout = d[(d.x < -300)]
        assert np.abs(rollout.h).max() < 15.0  # on the runway within 50 ft after the correction


def test_truncated_track_leaves_phi_and_phi5_unknown(opts):
    (trace,) = read_tracks(OPENSKY / "JAL45_20211007.csv")
    a = check_trace(trace, opts).approaches[-1]
    assert a.datum.method == "unresolved"
    by_id = {v.id: v for v in a.verdicts}
    assert by_id["phi"].status == UNKNOWN and by_id["phi5"].status == UNKNOWN
    assert "height above the threshold unknown" in by_id["phi5"].reason


def test_v_so_missing_makes_phi1_unknown_not_failed():
    (trace,) = read_tracks(OPENSKY / "VLG8018_20211007.csv")
    a = check_trace(trace, CheckOptions(spec=load_spec("paper"))).approaches[-1]
    phi1 = a.verdicts[1]
    assert phi1.id == "phi1" and phi1.status == UNKNOWN and "V_so unknown" in phi1.reason
    assert a.verdicts[0].status == UNKNOWN  # Φ needs Φ1


def test_stabilised_landing_satisfies_everything(opts):
    (trace,) = read_tracks(OPENSKY / "VLG8018_20211007.csv")
    a = check_trace(trace, opts).approaches[-1]
    assert a.outcome == "landed" and a.window.end == "h ≤ h_f"
    assert [v.status for v in a.verdicts] == [SATISFIED] * 6
    assert all(v.robustness > 0 for v in a.verdicts)
    # Φ's robustness is bounded by each conjunct's worst margin
    assert a.verdicts[0].robustness <= min(v.robustness for v in a.verdicts[1:]) + 1e-9


def test_from_x_window_is_the_papers(opts):
    from dataclasses import replace

    (trace,) = read_tracks(OPENSKY / "VLG8018_20211007.csv")
    a = check_trace(trace, replace(opts, from_x=800.0)).approaches[-1]
    assert a.window.x_start <= 800.0 and a.window.x_start > 600.0
    assert "x ≤ 800 m" in a.window.gate


def test_fr24_flight_lands_on_haneda_34r(opts):
    (trace,) = read_tracks(FR24)
    a = check_trace(trace, opts).approaches[-1]
    assert a.runway.name == "RJTT/34R"
    assert a.datum.method == "touchdown"
    assert abs(a.datum.offset_m) < 40.0  # QNH near standard that evening: tens of feet at most
    phi5 = a.verdicts[5]
    assert phi5.id == "phi5"
    # 10-s data: the datum is uncertain to ±18 m, so Φ5 is decided only where the margin is wider
    assert phi5.status == UNKNOWN or abs(phi5.robustness) > a.datum.uncertainty_m


def test_wind_turns_ground_speed_into_airspeed(opts):
    from dataclasses import replace

    (trace,) = read_tracks(OPENSKY / "VLG8018_20211007.csv")
    base = check_trace(trace, opts).approaches[-1]
    windy = check_trace(trace, replace(opts, wind=(base.runway.heading_deg, 10.0))).approaches[-1]
    assert np.allclose(windy.trace["u"] - base.trace["u"], 10.0)
    assert any("headwind" in n for n in windy.notes)
    assert any("ground speed" in n for n in base.notes)
