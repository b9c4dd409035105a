"""Cross-checks on real flights: one value that its neighbours and the positions (or the
altitude, or the vertical rate) contradict is a finding, never the reason for a verdict.

The outliers are planted in the repository's real flights (../shared/flights): the flights
themselves are the realistic part, the planted value is the defect of the class."""

from __future__ import annotations

import math

import numpy as np
import pytest

from specmon import signals as S
from specmon.adapters import read_tracks
from specmon.aircraft import profile
from specmon.checker import CheckOptions, check_trace
from specmon.errors import InputError
from specmon.crosscheck import cross_check
from specmon.verdict import SATISFIED
from specmon.quality import clean
from specmon.spec import load_spec
from specmon.units import FPM, FT, KT

from datapaths import FR24, OPENSKY


@pytest.fixture(scope="module")
def opts():
    return CheckOptions(spec=load_spec("paper"), aircraft=profile("A320"))


def _statuses(result):
    return [[v.status for v in a.verdicts] for a in result.approaches]


def _planted(trace, line: int, signal: str, delta: float):
    """The trace with the value at ``line`` set ``delta`` away from the mean of its two
    neighbours (in the cleaned track, where stale rows are gone): a value that its
    neighbours contradict by ``delta`` whatever the original was (a held value, say)."""
    d = trace.data.copy()
    rows = clean(trace).data
    k = int(np.flatnonzero(rows[S.LINE].to_numpy() == line)[0])
    around = rows[signal].to_numpy(float)[[max(k - 1, 0), min(k + 1, len(rows) - 1)]]
    if signal == S.TRACK:
        base = (around[0] + ((around[1] - around[0] + 180.0) % 360.0 - 180.0) / 2) % 360.0
        value = (base + delta) % 360.0
    else:
        value = float(np.mean(around)) + delta
    d.loc[int(np.flatnonzero(d[S.LINE].to_numpy() == line)[0]), signal] = value
    return trace.with_data(d)


def _outliers(result) -> list[str]:
    return [f.message for f in result.quality if f.kind == "outlier"]


def _reported(result, line: int) -> bool:
    """An outlier finding names the line, or cleaning dropped the sample as a spike."""
    if any(_names_line(m, line) for m in _outliers(result)):
        return True
    spikes = [f.message for f in result.quality if f.kind == "spike"]
    return any(_names_line(m, line) for m in spikes)


def _names_line(message: str, line: int) -> bool:
    """The finding lists its lines first: "(line 12; …" or "(lines 12, 40, 41; …"."""
    listed = message.split("(line", 1)[1].lstrip("s ")
    listed = listed.split(";", 1)[0].split(":", 1)[0].split(")", 1)[0]
    return str(line) in [x.strip(" …") for x in listed.split(",")]


def test_one_track_value_30_degrees_off_does_not_decide_phi2(opts):
    """The issue's case: VLG8018 stays on the centreline; one track value 30° off the
    positions' direction gave Φ2 = −37 m/s before the cross-check."""
    (trace,) = read_tracks(OPENSKY / "VLG8018_20211007.csv")
    base = check_trace(trace, opts).approaches[-1]
    line = int(base.trace.data[S.LINE].iloc[len(base.trace) // 2])
    result = check_trace(_planted(trace, line, S.TRACK, 30.0), opts)
    a = result.approaches[-1]
    assert [v.status for v in a.verdicts] == [SATISFIED] * 6
    assert a.verdicts[2].robustness == pytest.approx(base.verdicts[2].robustness, abs=0.2)
    (msg,) = [m for m in _outliers(result) if "track" in m]
    assert _names_line(msg, line) and "positions' direction" in msg


def test_a_ground_speed_spike_is_replaced_from_its_neighbours(opts):
    """The issue's case: 151 kt between readings of 136 kt, the positions saying ~139."""
    (trace,) = read_tracks(OPENSKY / "VLG8018_20211007.csv")
    base = check_trace(trace, opts).approaches[-1]
    w = base.trace.data
    k = int(np.argmin(np.abs(w[S.GROUNDSPEED].to_numpy() - 136 * KT)))
    line = int(w[S.LINE].iloc[k])
    spiked = _planted(trace, line, S.GROUNDSPEED, 15 * KT)
    result = check_trace(spiked, opts)
    a = result.approaches[-1]
    assert a.verdicts[1].status == SATISFIED  # Φ1: the spike alone would break u_c·V_so + u_u
    assert a.verdicts[1].robustness == pytest.approx(base.verdicts[1].robustness, abs=0.3)
    (msg,) = [m for m in _outliers(result) if "ground speed" in m and _names_line(m, line)]
    assert "positions' speed" in msg
    fixed = a.trace.data.set_index(S.LINE)[S.GROUNDSPEED]
    assert abs(fixed[line] - w.set_index(S.LINE)[S.GROUNDSPEED][line]) <= 1 * KT + 1e-9


def test_a_stretch_of_track_100_degrees_off_becomes_unknown_with_a_finding(opts):
    """A track column ~100° off the positions over a stretch (seen on a flight-inspection
    aircraft) is not a set of outliers: the neighbours agree with it.  The track is unknown
    there, so Φ2 is unknown, not violated and not silently judged."""
    (trace,) = read_tracks(OPENSKY / "VLG8018_20211007.csv")
    base = check_trace(trace, opts).approaches[-1]
    lines = base.trace.data[S.LINE].to_numpy()
    d = trace.data.copy()
    stretch = d[S.LINE].isin(lines[20:35]).to_numpy()
    d.loc[stretch, S.TRACK] = (d.loc[stretch, S.TRACK] + 100.0) % 360.0
    result = check_trace(trace.with_data(d), opts)
    found = [f for f in result.quality if f.kind == "disagreement" and "track" in f.message]
    assert found and "positions' direction" in found[0].message and "unknown there" in found[0].message
    a = result.approaches[-1]
    phi2 = a.verdicts[2]
    assert phi2.id == "phi2" and phi2.status == "unknown" and "lack a value" in phi2.reason


def test_the_real_flights_in_the_readme_keep_their_values_in_the_window(opts):
    """On the bundled flights nothing inside the judged window is replaced: the corrections
    the real data need (a 105000-ft first altitude, held speeds after stale positions near
    touchdown) lie outside it, so the README's verdicts stand."""
    for name in ("AFR26TR", "DAH1000", "EJU186H", "VLG8018", "VLG8030"):
        (trace,) = read_tracks(OPENSKY / f"{name}_20211007.csv")
        a = check_trace(trace, opts).approaches[-1]
        window = a.trace.data
        original = trace.data.set_index(S.LINE).loc[window[S.LINE]]
        for signal in (S.GROUNDSPEED, S.TRACK, S.VERTICAL_RATE, S.ALT):
            assert np.allclose(window[signal].to_numpy(), original[signal].to_numpy(), equal_nan=True), (name, signal)


def test_the_real_105000_ft_first_altitude_is_an_outlier():
    (trace,) = read_tracks(OPENSKY / "VLG8030_20211007.csv")
    out = cross_check(clean(trace))
    (msg,) = [f.message for f in out.quality if f.kind == "outlier" and "altitude" in f.message]
    assert "line 2: 105000 ft" in msg and "vertical rate" in msg
    assert out.data[S.ALT].iloc[0] < 1000.0


# --- the property: one planted outlier never flips a verdict ---------------------------------
# sizes beyond every floor of specmon.crosscheck (10°, 5 kt, 500 ft/min, 100 ft), up to values
# the spike test of specmon.quality would not catch on its own
PLANTS = {S.TRACK: (15.0, 60.0), S.GROUNDSPEED: (10 * KT, 30 * KT),
          S.VERTICAL_RATE: (800 * FPM, 3000 * FPM), S.ALT: (130 * FT, 190 * FT)}
# what one step of the source's grid moves a margin by (1 kt, 64 ft/min, 25 ft): a verdict
# decided at the planted sample by less than that is a tie the data cannot break
RESOLUTION = {S.TRACK: 0.0, S.GROUNDSPEED: 1 * KT, S.VERTICAL_RATE: 64 * FPM, S.ALT: 25 * FT}
NEIGHBOURS_WITHIN_S = 15.0  # specmon.crosscheck.NEIGHBOUR_MAX_S at 1 Hz; 3 periods for FR24


def _contradictable(trace, window, signal: str) -> np.ndarray:
    """Lines of the window where a planted value has witnesses: good neighbours close on
    both sides, airborne, and (for track and ground speed) flying, not taxiing; for the
    altitude of a source without vertical rate, two samples on each side."""
    d = clean(trace).data
    t = d[S.TIME].to_numpy(float)
    period = float(np.median(np.diff(t)))
    limit = max(NEIGHBOURS_WITHIN_S, 3 * period)
    gap_before = np.concatenate([[np.inf], np.diff(t)])
    gap_after = np.concatenate([np.diff(t), [np.inf]])
    ok = (gap_before <= limit) & (gap_after <= limit)
    if signal == S.ALT and S.VERTICAL_RATE not in d:
        finite = np.isfinite(d[S.ALT].to_numpy(float))
        two_each_side = np.zeros(len(d), bool)
        two_each_side[2:-2] = finite[:-4] & finite[1:-3] & finite[3:-1] & finite[4:]
        ok &= two_each_side
    if S.ONGROUND in d:
        ok &= ~d[S.ONGROUND].astype("float64").fillna(0.0).to_numpy(float).astype(bool)
    if signal in (S.TRACK, S.GROUNDSPEED):
        ok &= d[S.GROUNDSPEED].to_numpy(float) > 25.0
    lines = set(d[S.LINE].to_numpy()[ok].tolist())
    return np.array([x for x in window[S.LINE].to_numpy() if x in lines])


def _tie(approach, line: int, signal: str) -> bool:
    """True when a verdict is decided at this sample (its margin there is within the
    signal's resolution of the verdict's smallest) by less than that resolution."""
    k = np.flatnonzero(approach.trace.data[S.LINE].to_numpy() == line)
    res = RESOLUTION[signal]
    if not len(k) or not res:
        return False
    for v in approach.verdicts:
        m = v.margin
        if m is None or k[0] >= len(m) or not np.isfinite(m[k[0]]):
            continue
        here, lowest = float(m[k[0]]), float(np.nanmin(m))
        if abs(here) < res and here - lowest < res:
            return True
    return False


# every real flight with a judged approach (WZZ1305's track ends 4.5 km out: test_check_real)
REAL = sorted(p.stem.split("_")[0] for p in OPENSKY.glob("*.csv") if not p.name.startswith("WZZ1305")) + ["JL516"]


@pytest.mark.parametrize("name", REAL)
def test_one_planted_outlier_never_flips_a_verdict(name, opts):
    """In each real flight, in each judged window: one outlier in each signal, at seeded
    random samples that the neighbours and the positions can contradict.  Each is reported
    (a finding naming its line) and leaves every verdict's status as it was; the one
    exception allowed is a verdict decided at that very sample by less than one step of the
    source's grid (half a knot), where the replacement and the lost value cannot be told
    apart (seen once in the sweeps of seeds 0-300: AFR33GX, Φ2 at −0.011 m/s)."""
    path = FR24 if name == "JL516" else OPENSKY / f"{name}_20211007.csv"
    (trace,) = read_tracks(path)
    base = check_trace(trace, opts)
    rng = np.random.default_rng(sum(map(ord, name)))
    planted = ties = 0
    for a in base.approaches:
        for signal, (lo, hi) in PLANTS.items():
            if signal not in trace.data:
                continue
            lines = _contradictable(trace, a.trace.data, signal)
            if not len(lines):
                continue
            for line in rng.choice(lines, size=min(2, len(lines)), replace=False):
                line = int(line)
                delta = float(rng.uniform(lo, hi) * rng.choice([-1.0, 1.0]))
                result = check_trace(_planted(trace, line, signal, delta), opts)
                assert _reported(result, line), (name, signal, line, delta)
                planted += 1
                if _statuses(result) != _statuses(base):
                    # only a verdict decided at this very sample within the source's resolution
                    assert _tie(a, line, signal), (name, signal, line, delta)
                    ties += 1
    assert planted >= 4 and ties <= 1, (planted, ties)


def test_a_track_column_100_degrees_off_is_never_missed_silently(tmp_path, opts):
    """The flight-inspection case: the whole track column ~100° off the positions.  Whether
    or not the approach is found, the report says that the track disagrees with them."""
    import pandas as pd

    table = pd.read_csv(OPENSKY / "VLG8018_20211007.csv", dtype={"icao24": str, "callsign": str})
    table["track"] = (table.track + 100.0) % 360.0
    path = tmp_path / "bad_track.csv"
    table.to_csv(path, index=False)
    (trace,) = read_tracks(path)
    try:
        result = check_trace(trace, opts)
    except InputError as exc:
        message = str(exc)
    else:
        message = " ".join(f.message for f in result.quality)
    assert "track disagrees with the positions' direction by 100°" in message


def test_the_short_median_is_numpys_to_the_bit():
    """specmon.median (np.median without its wrapper, used on the cross-check's residuals, the
    unit checks and the vertical profile) gives np.median's value exactly: odd and even sizes,
    ties, one value, values of very different sizes."""
    from specmon.median import median, nan_median

    rng = np.random.default_rng(3)
    arrays = [np.array([2.5]), np.array([1.0, 3.0]), np.array([7.62, 7.62, 0.0, 15.24])]
    for n in (2, 3, 4, 5, 30, 31, 600, 601):
        arrays += [rng.normal(0, 1, n), rng.normal(0, 1, n) * 10.0 ** rng.integers(-8, 9, n),
                   np.round(rng.uniform(0, 100, n) / 7.62) * 7.62]
    for a in arrays:
        assert median(a) == float(np.median(a))
        assert median(a) == float(np.median(a[::-1]))
    for n in (3, 4, 599, 600, 601, 1200):  # np.nanmedian takes another way from 600 values on
        for a in (rng.normal(48.9, 0.1, n), rng.normal(2.5, 0.1, n)):
            a[rng.random(n) < 0.1] = np.nan
            assert nan_median(a) == float(np.nanmedian(a))
    assert math.isnan(nan_median(np.full(4, np.nan)))
