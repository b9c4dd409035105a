"""The real F3A flight: the .tlog and the .bin agree, and the strip file is what the data say.

flights/f3a_strip.toml was derived with the functions below; these tests recompute it from
the log and fail if the file and the data part ways.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from specmon.adapters import dataflash, mavlink_log
from specmon.runways import haversine_m, runway_from_file
from specmon.spec import load_spec

REPO = Path(__file__).resolve().parents[1]
SHARED_MAVLINK = REPO.parent / "shared" / "flights" / "mavlink"
STRIP = REPO / "flights" / "f3a_strip.toml"
SPEC = REPO / "flights" / "f3a_spec.toml"


@pytest.fixture(scope="module")
def tlog():
    path = SHARED_MAVLINK / "f3a_landing.tlog"
    if not path.is_file():
        pytest.skip(f"real MAVLink data absent: {path} (the ../shared folder beside the repo)")
    return mavlink_log.read(path)[0]


@pytest.fixture(scope="module")
def binlog():
    path = SHARED_MAVLINK / "f3a_landing.bin"
    if not path.is_file():
        pytest.skip(f"real MAVLink data absent: {path} (the ../shared folder beside the repo)")
    return dataflash.read(path)[0]


def landing(trace) -> dict:
    """Touchdown, stop and landing direction of the last landing in a trace.

    Touchdown: the first sample of the final descent within 1 m of the roll-out altitude
    whose 1-s smoothed sink rate is below 0.5 m/s (the README's definition, plus the height
    condition so that a level-off in the air does not count).  Direction: circular mean of
    the ground track over the ground roll above 3 m/s.
    """
    d = trace.data
    t, alt, gs = d["time"].to_numpy(), d["alt"].to_numpy(), d["groundspeed"].to_numpy()
    rate = 1.0 / np.median(np.diff(t))
    sink = pd.Series(-d["vertical_rate"].to_numpy()).rolling(int(round(rate)), center=True, min_periods=1).mean()
    last_fast = np.flatnonzero(gs > 8.0)[-1]
    stop = last_fast + np.flatnonzero(gs[last_fast:] < 0.5)[0]
    near = np.arange(len(t))
    rest_alt = np.median(alt[stop:stop + int(2 * rate)])
    cand = np.flatnonzero((near > last_fast - 15 * rate) & (near <= stop) & (alt - rest_alt < 1.0)
                          & (sink.to_numpy() < 0.5))
    td = cand[0]
    roll = np.arange(td, stop)
    roll = roll[gs[roll] > 3.0]
    a = np.radians(d["track"].to_numpy()[roll])
    heading = float(np.degrees(np.arctan2(np.sin(a).mean(), np.cos(a).mean())) % 360.0)
    return {"td": td, "t_td": float(t[td] - t[0]), "stop": stop, "t_stop": float(t[stop] - t[0]),
            "lat": float(d["lat"].iloc[td]), "lon": float(d["lon"].iloc[td]), "heading": heading,
            "elevation": float(np.median(alt[td:stop + 1]))}


def test_tlog_and_bin_agree_at_the_same_times(tlog, binlog):
    """Both files carry the same POS rows on the same clock: the bin's GPS-anchored TimeUS, the
    tlog's time_boot_ms (ms) anchored on its first record's receive time (README: those are the
    same µs)."""
    a, b = tlog.data, binlog.data
    assert len(a) == len(b) == 17026
    np.testing.assert_allclose(a["time"], b["time"], rtol=0, atol=1e-3)  # time_boot_ms is whole ms
    np.testing.assert_allclose(a["lat"], b["lat"], atol=1e-7)
    np.testing.assert_allclose(a["lon"], b["lon"], atol=1e-7)
    np.testing.assert_allclose(a["alt"], b["alt"], atol=1e-3)  # tlog alt in mm
    # the ground velocity: tlog from vx/vy/vz (cm/s, interpolated by the converter),
    # bin from GPS Spd/GCrs/VZ interpolated by the reader: agree within cm/s where moving
    moving = a["groundspeed"].to_numpy() > 2
    np.testing.assert_allclose(a["groundspeed"][moving], b["groundspeed"][moving], atol=0.05)
    np.testing.assert_allclose(a["vertical_rate"], b["vertical_rate"], atol=0.05)
    # GPS altitude interpolated onto the positions' times: those are whole ms in the tlog
    np.testing.assert_allclose(a["alt_geometric"], b["alt_geometric"], atol=0.05)
    assert binlog.meta["time_basis"].startswith("POSIX")


def test_touchdown_near_613_s_heading_near_235(tlog):
    land = landing(tlog)
    assert 612.5 <= land["t_td"] <= 613.6  # README: touchdown ≈ 613.1 s, window 612.5-613.6
    assert land["t_stop"] == pytest.approx(616.0, abs=0.5)  # README: roll-out stop ≈ 616.0
    assert abs((land["heading"] - 235.0 + 180) % 360 - 180) < 6.0
    assert tlog.data["groundspeed"].iloc[land["td"]] == pytest.approx(9.7, abs=0.5)  # README: Spd ≈ 9.7


def test_same_landing_from_the_bin(tlog, binlog):
    a, b = landing(tlog), landing(binlog)
    assert abs(a["t_td"] - b["t_td"]) < 0.1
    assert abs(a["heading"] - b["heading"]) < 1.0


def test_strip_file_is_what_the_data_say(tlog):
    land = landing(tlog)
    strip = runway_from_file(STRIP)
    assert haversine_m(strip.lat, strip.lon, land["lat"], land["lon"]) < 1.0
    assert strip.heading_deg == pytest.approx(land["heading"], abs=0.1)
    assert strip.elevation_m == pytest.approx(land["elevation"], abs=0.05)
    # in the strip frame the roll-out stays on the centreline and at the threshold's height
    d = tlog.in_frame(strip).data.iloc[land["td"]:land["stop"] + 1]
    assert np.abs(d["y"]).max() < 2.0
    assert np.abs(d["h"]).max() < 0.5
    assert d["x"].iloc[-1] < -10.0  # it stopped past the threshold, on the strip


def test_final_approach_in_the_strip_frame_and_the_model_spec(tlog):
    """The spec's numbers fit the flown approach's scale: 10 m/s, 8° glide, ±9 m cone."""
    strip = runway_from_file(STRIP)
    d = tlog.in_frame(strip).data
    t = d["time"].to_numpy() - d["time"].iloc[0]
    final = d[(t > 607.0) & (t < 612.5)]  # straight in, after the turn onto final
    values = load_spec(SPEC).values()
    vref = values["u_c"] * values["V_so"]
    assert vref - values["u_l"] < final["u"].median() < vref + values["u_u"]
    slope = np.degrees(np.arctan2(final["h"].to_numpy(), final["x"].to_numpy()))
    far = final["x"].to_numpy() > 30
    assert values["alpha"] - values["alpha_h"] < np.median(slope[far]) < values["alpha"] + values["alpha_h"]
    cone = (final["x"] + values["d_r"]) * np.tan(np.radians(values["beta"]))
    assert (np.abs(final["y"]) <= cone).all()


def _check(path, tmp_path, *extra) -> tuple[int, dict]:
    import json

    from specmon.cli import main

    out = tmp_path / f"{Path(path).name}.json"
    rc = main(["check", str(path), "--spec", str(SPEC), "--runway-file", str(STRIP), "--json", str(out),
               "--quiet", *extra])
    return rc, json.loads(out.read_text())


def test_specmon_check_gives_the_same_report_from_tlog_and_bin(tlog, binlog, tmp_path):
    """The same flight through both readers: the same approaches, the same verdicts."""
    rc_t, rep_t = _check(SHARED_MAVLINK / "f3a_landing.tlog", tmp_path)
    rc_b, rep_b = _check(SHARED_MAVLINK / "f3a_landing.bin", tmp_path)
    assert rc_t == rc_b and rc_t in (0, 1)  # judged (0 satisfied / 1 violated), not a bad-input 2
    app_t, app_b = rep_t["flights"][0]["approaches"], rep_b["flights"][0]["approaches"]
    assert [a["outcome"] for a in app_t] == [a["outcome"] for a in app_b]
    last_t, last_b = app_t[-1], app_b[-1]
    assert last_t["outcome"] == "landed" and "f3a_strip.toml" in last_t["runway_source"]
    # the window ends at h ≤ h_f (1 m) just before the touchdown at ~613 s
    t_end = last_t["window"]["t_end"] - tlog.t[0]
    assert 609.0 < t_end < 613.6
    for vt, vb in zip(last_t["verdicts"], last_b["verdicts"]):
        assert vt["id"] == vb["id"] and vt["status"] == vb["status"]
        # u is each log's own airspeed record (tlog: VFR_HUD as a link delivers it; bin: ARSP
        # interpolated), which differ by a few tenths of a m/s on this pitot; the rest is
        # the same GNSS data
        tol = 1.0 if vt["id"] in ("phi", "phi1", "phi3") else 0.01
        assert vt["robustness"] == pytest.approx(vb["robustness"], abs=tol)


def test_specmon_check_on_the_ulog_fixture_uses_body_velocities(tmp_path):
    rc, rep = _check(REPO / "tests" / "fixtures" / "logs" / "f3a_final.ulg", tmp_path)
    assert rc in (0, 1)
    last = rep["flights"][0]["approaches"][-1]
    assert last["outcome"] == "landed" and last["velocity_basis"] == "body"
