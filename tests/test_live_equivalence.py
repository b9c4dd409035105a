"""Live equals offline: the same trace fed to the live session sample by sample and to the
offline checker gives the same approaches -- runway, window (first and last sample, how many),
verdicts (status, robustness interval, reason) -- on every real flight of the repository and on
generated ones (a 100-m strip, go-arounds, gaps, spikes, unknown heights, no climb rate).

The live session is configured as a user would run `specmon live` for the flight: the runways
of the airport it flies to (--airport), the same specification, V_so, datum, wind and gate.
"""

from __future__ import annotations

import glob
import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from specmon import signals as S
from specmon.adapters import read_tracks
from specmon.approach import qnh_datum
from specmon.checker import CheckOptions, check_trace
from specmon.errors import InputError
from specmon.live import (MSL, NOT_AN_APPROACH, Completed, DescentSeen, Established, LiveConfig, LiveSession,
                          VerdictChange, WindowRestarted)
from specmon.runways import Runway, RunwayDatabase, destination, runway_from_file
from specmon.spec import load_spec
from specmon.trace import Datum, Trace

from datapaths import FR24, MAVLINK, OPENSKY, REPO, SHARED

DB = RunwayDatabase.bundled()
PAPER = load_spec("paper")
F3A_SPEC = load_spec(str(REPO / "flights" / "f3a_spec.toml"))
STRIP = runway_from_file(REPO / "flights" / "f3a_strip.toml")
QNH = 1028.0  # hPa, Paris on 2021-10-07 (the touchdown datum of the landed flights)
VSO = 60.0


# --- the two sides ----------------------------------------------------------------------------
def offline(trace: Trace, opts: CheckOptions):
    """(judged approaches, windows too short to judge) of the offline checker, in time order.
    (An approach that never passes the gate has no window: live, it never establishes.)"""
    try:
        result = check_trace(trace, opts)
    except InputError as exc:  # nothing judged: the reason of the first approach, if any
        return [], [exc.problem] if _windowed(exc.problem) else []
    return result.approaches, [f.message for f in result.quality if f.kind == "approach" and _windowed(f.message)]


def _windowed(problem: str) -> bool:
    """A 'not judged' of an approach that had a window (live, one that was established)."""
    return "sample(s); at least" in problem or "it may be no approach" in problem


def live(trace: Trace, cfg: LiveConfig) -> list[Completed]:
    session = LiveSession(cfg)
    events = []
    for row in trace.data.to_dict("records"):
        events += session.add("k", row, trace.aircraft)
        events += session.tick(session.clock)
    events += session.close()
    assert not session.in_progress()
    assert_shown_verdicts_hold(events)
    return sorted((e for e in events if isinstance(e, Completed)), key=lambda e: e.window.t_start)


def assert_shown_verdicts_hold(events: list) -> None:
    """What the screen says is what the end says: a verdict line is shown only after the
    glide-path rule saw a descent, and each one shown for the approach's final runway and
    window is that approach's final status; an approach that ends not judged shows none,
    unless its end says they are withdrawn (a descent so far that the whole run does not
    confirm)."""
    shown: list[VerdictChange] = []
    descending = False
    for e in events:
        if isinstance(e, (Established, WindowRestarted)):  # another runway leads, or the window restarts
            shown = []
        if isinstance(e, DescentSeen):
            descending = True
        if isinstance(e, VerdictChange):
            assert descending, e
            shown.append(e)
        if isinstance(e, Completed):
            final = {v.id: v.status for v in e.verdicts}
            if e.not_judged:
                assert not shown or e.withdrawn, (e.not_judged, shown)
            else:
                for v in shown:
                    assert final[v.spec_id] == v.new, (v.spec_id, v.new, final)
            shown, descending = [], False


def assert_equal(trace: Trace, opts: CheckOptions, cfg: LiveConfig) -> list:
    judged, skipped = offline(trace, opts)
    done = live(trace, cfg)
    live_judged = [d for d in done if not d.not_judged]
    live_skipped = [d for d in done if d.not_judged]
    assert [a.runway.name for a in judged] == [d.runway.name for d in live_judged]
    # the approaches not judged: each offline one is not judged live either, for the same reason
    # where it is the window's length.  Whether an aligned run descends at all
    # (specmon.glidepath) the live session tells from the samples it keeps, the offline checker
    # from the whole aligned run: live may also leave unjudged a run that offline drops as no
    # approach at all, and call "too short" one that offline calls "it may be no approach".
    profile_words = ("it may be no approach", NOT_AN_APPROACH)
    assert len(skipped) <= len(live_skipped)
    extra = len(live_skipped) - len(skipped)
    assert sum(d.not_judged.startswith(profile_words) for d in live_skipped) >= extra
    for s in skipped:  # the same words where both say the window is too short
        if "sample(s)" in s and all("sample(s)" in d.not_judged for d in live_skipped):
            assert s.split("not judged: ")[-1] in [d.not_judged for d in live_skipped]
    for a, d in zip(judged, live_judged):
        w = a.window
        assert (w.t_start, w.t_end, w.samples) == (d.window.t_start, d.window.t_end, d.window.samples), a.runway.name
        assert len(d.verdicts) == len(a.verdicts) - len(opts.spec.stl)  # the user's STL: offline only
        for off, on in zip(a.verdicts, d.verdicts):
            assert (on.id, on.status, on.reason) == (off.id, off.status, off.reason)
            for k in ("robustness", "lower", "upper"):
                x, y = getattr(off, k), getattr(on, k)
                assert (x is None) == (y is None), (off.id, k, x, y)
                if x is not None:
                    assert y == pytest.approx(x, abs=1e-9, rel=1e-12) or (math.isinf(x) and x == y), (off.id, k)
            if off.first_violation is not None:
                assert on.first_violation["t"] == off.first_violation["t"]
    return judged


def adsb_config(airports, datum=None, **kw) -> LiveConfig:
    values = PAPER.values()
    values["V_so"] = VSO
    runways = [r for a in airports for r in DB.airport(a) if not r.closed and not math.isnan(r.heading_deg)]
    return LiveConfig(spec=PAPER, values=values, runways=runways, datum=datum or qnh_datum(QNH), **kw)


def destination_airports(trace: Trace, opts: CheckOptions) -> list[str]:
    """The airports the offline checker judged the flight at, else the one its track ends near."""
    judged, skipped = offline(trace, opts)
    if judged:
        return sorted({a.runway.airport for a in judged})
    d = trace.data.dropna(subset=[S.LAT, S.LON])
    return sorted({r.airport for r in DB.near(d[S.LAT].iloc[-1], d[S.LON].iloc[-1], 10_000.0)})


# --- every real flight ------------------------------------------------------------------------
ADSB = sorted(glob.glob(str(OPENSKY / "*.csv"))) + [str(FR24), str(REPO / "tests" / "fixtures" / "trace_full_3950cd.json")]


def test_the_bundled_flights_are_the_shared_ones():
    """flights/ holds byte-identical copies of five of the shared OpenSky flights (judged below)."""
    for f in sorted((REPO / "flights").glob("*.csv")):
        assert f.read_bytes() == (OPENSKY / f.name).read_bytes()


@pytest.mark.parametrize("path", ADSB, ids=lambda p: p.rsplit("/", 1)[-1][:12])
def test_every_real_adsb_flight(path):
    (trace,) = read_tracks(path)
    qnh = 1020.0 if "JL516" in path else QNH
    opts = CheckOptions(spec=PAPER, vso_mps=VSO, qnh_hpa=qnh)
    assert trace.meta.get("adsb")  # cross-checked offline, and live (LiveConfig.cross_check)
    judged = assert_equal(trace, opts, adsb_config(destination_airports(trace, opts), datum=qnh_datum(qnh),
                                                   cross_check=True))
    if "WZZ1305" not in path:  # its track ends 4.5 km out: a window of one sample, on both sides
        assert judged
    else:  # in the same words (live waited for positions that never came: OpenSky repeats the last)
        (skipped,) = offline(trace, opts)[1]
        (done,) = live(trace, adsb_config(destination_airports(trace, opts), datum=qnh_datum(qnh),
                                          cross_check=True))
        assert done.not_judged and skipped.endswith(done.not_judged)


@pytest.mark.parametrize("path", [MAVLINK / "f3a_landing.tlog", MAVLINK / "f3a_landing.bin",
                                  REPO / "tests" / "fixtures" / "logs" / "f3a_final.ulg"],
                         ids=lambda p: p.name)
def test_the_real_model_flight_on_its_strip(path):
    (trace,) = read_tracks(str(path))
    opts = CheckOptions(spec=F3A_SPEC, runway=STRIP, gate_height_m=F3A_SPEC.window["gate_height"])
    cfg = LiveConfig(spec=F3A_SPEC, values=F3A_SPEC.values(), runway=STRIP, datum=MSL,
                     gate_height_m=F3A_SPEC.window["gate_height"])
    assert assert_equal(trace, opts, cfg)


@pytest.mark.parametrize("path", sorted(glob.glob(str(SHARED / "flights" / "ulog" / "*.ulg"))),
                         ids=lambda p: p.rsplit("/", 1)[-1])
def test_the_real_px4_logs_hold_no_approach_on_either_side(path):
    """A SITL hover and a VTOL on the ground: no runway is approached, offline or live."""
    (trace,) = read_tracks(path)
    d = trace.data
    near = DB.near(float(d[S.LAT].iloc[0]), float(d[S.LON].iloc[0]), 30_000.0)
    opts = CheckOptions(spec=PAPER, vso_mps=VSO)
    with pytest.raises(InputError, match="approaches no runway|ground-only track"):
        check_trace(trace, opts)
    cfg = replace(adsb_config([], datum=MSL), runways=[r for r in near if not r.closed])
    assert cfg.runways and not live(trace, cfg)


# --- generated flights -----------------------------------------------------------------------
def approach(runway: Runway, *, u=1.3 * VSO - 2.0, x0=9000.0, x_end=-800.0, dt=1.0, t0=1.7e9, dy=0.0, glide=3.0, aim=300.0,
             rng=None, noise=0.0, alt_offset=0.0, go_around_at=None, gaps=(), spikes=(), stale=(),
             vertical_rate=True, onground=True):
    """A straight-in approach (geodetic samples) with the defects asked for."""
    rows = []
    n = int((x0 - x_end) / (u * dt)) + 1
    climbing = False
    h_ga = None
    for i in range(n):
        t = t0 + i * dt
        x = x0 - u * i * dt
        h = max((x + aim) * math.tan(math.radians(glide)), 0.0)
        if go_around_at is not None and x < go_around_at:
            climbing = True
        if climbing:
            h_ga = (h_ga if h_ga is not None else h) + 8.0 * dt
            h = h_ga
        y = dy + (rng.normal(0, noise) if rng is not None else 0.0)
        lat, lon = destination(runway.lat, runway.lon, (runway.heading_deg + 180.0) % 360.0, x)
        lat, lon = destination(lat, lon, (runway.heading_deg - 90.0) % 360.0, y)
        alt = runway.elevation_m + h + (rng.normal(0, noise) if rng is not None else 0.0) - alt_offset
        row = {S.TIME: t, S.LAT: lat, S.LON: lon, S.ALT: alt, S.GROUNDSPEED: u if h > 0 or climbing else u * 0.5,
               S.TRACK: runway.heading_deg,
               S.VERTICAL_RATE: (8.0 if climbing else -u * math.tan(math.radians(glide)) if h > 0 else 0.0)
               if vertical_rate else math.nan,
               S.ONGROUND: bool(onground and h == 0.0 and not climbing)}
        if any(a <= x0 - u * i * dt < b for a, b in gaps):
            continue
        rows.append(row)
        if i in stale:
            rows.append(dict(row, **{S.TIME: t + dt / 2}))  # the position repeated while moving
        if i in spikes:
            rows.append(dict(row, **{S.TIME: t + dt / 3, S.LAT: lat + 0.05}))  # 5 km away in 0.3 s
    return Trace(pd.DataFrame(rows), source="generated", format="generated", aircraft={"callsign": "GEN"},
                 alt_datum="msl")


def _small_strip() -> Runway:
    return replace(STRIP, airport="GEN", ident="23", length_m=100.0, width_m=20.0)


def _judge_generated(trace, runways, spec=PAPER, datum=MSL, **opts_kw):
    values = spec.values()
    values["V_so"] = opts_kw.pop("vso", VSO)
    fixed = runways[0] if len(runways) == 1 else None
    opts = CheckOptions(spec=spec, vso_mps=values["V_so"], runway=fixed, **opts_kw)
    if len(runways) > 1:
        opts = replace(opts, db=None)
    cfg = LiveConfig(spec=spec, values=values, runway=fixed, runways=[] if fixed else runways, datum=datum,
                     gate_height_m=opts.gate_height_m, from_x_m=opts.from_x, wind=opts.wind, max_gap_s=opts.max_gap_s)
    return assert_equal(trace, opts, cfg)


def test_a_small_strip_gets_its_own_narrow_cone_live_too():
    """A 100-m strip: the cone's apex a runway length past the threshold (~10 m wide at 100 m out).
    60 m to the side of its centreline is outside that cone -- the old live cone, from a fixed
    3048-m base, took it for an approach (~160 m wide at the threshold)."""
    strip = _small_strip()
    slow = dict(u=12.0, x0=600.0, x_end=-60.0, dt=0.2, glide=8.0, aim=0.0)
    on_line = approach(strip, **slow)
    judged = _judge_generated(on_line, [strip], spec=F3A_SPEC, vso=8.0, gate_height_m=30.0)
    assert judged and judged[0].verdicts[0].status == "satisfied"
    beside = approach(strip, dy=60.0, **slow)
    values = F3A_SPEC.values()
    with pytest.raises(InputError, match="never aligned"):
        check_trace(beside, CheckOptions(spec=F3A_SPEC, runway=strip, gate_height_m=30.0))
    assert not live(beside, LiveConfig(spec=F3A_SPEC, values=values, runway=strip, gate_height_m=30.0))


@pytest.mark.parametrize("case", ["clean", "noisy", "go-around", "gaps", "spikes and stale", "no climb rate",
                                  "from-x and wind", "parallel runways"])
def test_generated_approaches(case):
    rng = np.random.default_rng(7)
    lfpg = {r.name: r for r in DB.airport("LFPG")}
    rw = lfpg["LFPG/26L"]
    kw = {}
    if case == "clean":
        trace = approach(rw)
    elif case == "noisy":
        trace = approach(rw, rng=rng, noise=25.0)
    elif case == "go-around":
        trace = approach(rw, go_around_at=600.0, x_end=-4000.0)
    elif case == "gaps":
        trace = approach(rw, gaps=[(3000.0, 3500.0), (1200.0, 1300.0)])
    elif case == "spikes and stale":
        trace = approach(rw, spikes={20, 60, 100}, stale={30, 90})
    elif case == "no climb rate":
        trace = approach(rw, rng=rng, noise=3.0, vertical_rate=False)
    elif case == "from-x and wind":
        trace = approach(rw, rng=rng, noise=5.0)
        kw = {"from_x": 800.0, "wind": (250.0, 6.0)}
    else:  # 26L and 26R, 400 m apart: the closest fit wins on both sides
        trace = approach(lfpg["LFPG/26R"], dy=-30.0, rng=rng, noise=10.0)
        judged = _judge_generated(trace, [lfpg["LFPG/26L"], lfpg["LFPG/26R"]], **kw)
        assert [a.runway.name for a in judged] == ["LFPG/26R"]
        return
    judged = _judge_generated(trace, [rw], **kw)
    statuses = {v.id: v.status for v in judged[0].verdicts}
    if case == "clean":
        assert set(statuses.values()) == {"satisfied"}
    if case == "go-around":
        assert judged[0].outcome == "go-around"
    if case == "gaps":
        assert statuses["phi"] == "unknown" and "gap of 7 s in the data" in judged[0].verdicts[0].reason
    if case == "spikes and stale":
        assert {f.kind for f in judged and check_trace(trace, CheckOptions(spec=PAPER, runway=rw)).quality} >= {
            "spike", "stale"}


def test_unknown_heights_gate_and_end_by_distance_on_both_sides():
    """Pressure altitude, no QNH, a track that stops before touchdown: no datum. Both gate and end
    the window by distance, and leave Φ5 and Φ unknown with the same reason."""
    rw = DB.get("LFPG/26L")
    trace = replace(approach(rw, x_end=250.0, alt_offset=-120.0), alt_datum="pressure")
    offline_datum = check_trace(trace, CheckOptions(spec=PAPER, vso_mps=VSO, runway=rw)).approaches[0].datum
    assert offline_datum.method == "unresolved"
    unresolved = Datum("unresolved", 0.0, math.inf, offline_datum.detail)  # live: the same words
    judged = _judge_generated(trace, [rw], datum=unresolved)
    assert judged[0].datum.method == "unresolved"
    assert judged[0].window.gate.startswith("x ≤ ")
    phi5 = next(v for v in judged[0].verdicts if v.id == "phi5")
    assert phi5.status == "unknown" and "height above the threshold unknown" in phi5.reason


# --- what live shows before the end: a level pass, planted outliers, a gate in a gap ------------
def _events(trace: Trace, cfg: LiveConfig, watch=None) -> list:
    session = LiveSession(cfg)
    events = []
    for row in trace.data.to_dict("records"):
        events += session.add("k", row, trace.aircraft)
        events += session.tick(session.clock)
        if watch is not None:
            watch(session)
    return events + session.close()


def test_a_level_pass_shows_no_verdict_line_and_a_real_approach_does_after_its_descent(tmp_path):
    """VLG8018's approach to Orly 06 flown level at 1100 ft (inside the gate, no datum) is
    established live, but no verdict line is shown while it lasts (the status says they are
    held) and its end says "not an approach", as offline.  The real VLG8018 shows the descent
    once the glide-path rule sees it, then its verdict lines, each its final status."""
    from test_detection_real import _level

    from specmon.aircraft import profile
    from specmon.report.live_terminal import HELD, describe_event, status_text

    values = PAPER.values()
    values["V_so"] = profile("A320").vso_mps
    cfg = LiveConfig(spec=PAPER, values=values, runways=DB.airport("LFPO"), cross_check=True)
    (level,) = read_tracks(_level(tmp_path, 1100.0))
    statuses = []
    events = _events(level, cfg, watch=lambda s: statuses.append(status_text(s)) if s.in_progress() else None)
    assert any(isinstance(e, Established) for e in events)
    assert not [e for e in events if isinstance(e, (VerdictChange, DescentSeen))]
    assert statuses and all(HELD in s for s in statuses)
    (done,) = [e for e in events if isinstance(e, Completed)]
    assert done.not_judged.startswith(NOT_AN_APPROACH) and not done.withdrawn
    assert "not judged: not an approach" in describe_event(done, "VLG8018")

    (real,) = read_tracks(OPENSKY / "VLG8018_20211007.csv")
    events = _events(real, replace(cfg, datum=qnh_datum(QNH)))
    kinds = [type(e).__name__ for e in events]
    assert "DescentSeen" in kinds and "VerdictChange" in kinds
    assert kinds.index("Established") < kinds.index("DescentSeen") < kinds.index("VerdictChange")
    seen = next(e for e in events if isinstance(e, DescentSeen))
    assert seen.profile.is_approach and "descent" in describe_event(seen, "VLG8018")
    assert_shown_verdicts_hold(events)


# planted outliers: issue 13's property test (tests/test_crosscheck.py), fed live as well
PLANTED_FLIGHTS = ["AFR33GX", "EJU186H", "KBD216", "VLG8018"]


@pytest.mark.parametrize("name", PLANTED_FLIGHTS)
def test_a_planted_outlier_flips_no_live_verdict(name):
    """One value that its neighbours and the positions contradict (track 15–60°, ground speed
    10–30 kt, vertical rate, altitude), planted in a real flight's window: live cross-checks it
    as offline, so the verdicts shown and the final ones are those of the flight without it
    (status), and equal to offline's (status, reason; robustness within 0.1)."""
    from test_crosscheck import PLANTS, _contradictable, _planted

    (trace,) = read_tracks(OPENSKY / f"{name}_20211007.csv")
    opts = CheckOptions(spec=PAPER, vso_mps=VSO, qnh_hpa=QNH)
    cfg = adsb_config(destination_airports(trace, opts), cross_check=True)
    base = check_trace(trace, opts)
    rng = np.random.default_rng(sum(map(ord, name)))
    planted = 0
    for a in base.approaches:
        want = [v.status for v in a.verdicts]
        for signal, (lo, hi) in PLANTS.items():
            lines = _contradictable(trace, a.trace.data, signal)
            line = int(rng.choice(lines))
            delta = float(rng.uniform(lo, hi) * rng.choice([-1.0, 1.0]))
            bad = _planted(trace, line, signal, delta)
            off = next(x for x in check_trace(bad, opts).approaches if x.window.t_start == a.window.t_start)
            events = _events(bad, cfg)
            assert_shown_verdicts_hold(events)
            done = next(e for e in events if isinstance(e, Completed) and e.window.t_start == a.window.t_start)
            assert [v.status for v in done.verdicts] == [v.status for v in off.verdicts] == want, (signal, line)
            for v_on, v_off in zip(done.verdicts, off.verdicts):
                assert v_on.reason == v_off.reason
                if v_off.robustness is not None and math.isfinite(v_off.robustness):
                    assert v_on.robustness == pytest.approx(v_off.robustness, abs=0.1), (signal, v_on.id)
            assert done.counters["outlier"] >= 1, (signal, line)
            planted += 1
    assert planted >= 4


def test_without_the_cross_check_one_bad_track_value_flips_phi2_live():
    """The control (issue 13's case, live): VLG8018 with one track value 30° off the positions'
    direction.  The live session without the cross-check is decided by it (Φ2 violated); with
    it, Φ2 stays satisfied, as offline."""
    from test_crosscheck import _planted

    from specmon.aircraft import profile

    (trace,) = read_tracks(OPENSKY / "VLG8018_20211007.csv")
    vso = profile("A320").vso_mps
    opts = CheckOptions(spec=PAPER, vso_mps=vso, qnh_hpa=QNH)
    a = check_trace(trace, opts).approaches[0]
    assert {v.status for v in a.verdicts} == {"satisfied"}
    mid = int(a.trace.data[S.LINE].iloc[len(a.trace.data) // 2])
    bad = _planted(trace, mid, S.TRACK, 30.0)
    cfg = adsb_config(destination_airports(trace, opts))
    cfg.values["V_so"] = vso
    phi2 = {}
    for check in (False, True):
        done = next(e for e in _events(bad, replace(cfg, cross_check=check)) if isinstance(e, Completed))
        phi2[check] = next(v.status for v in done.verdicts if v.id == "phi2")
    assert phi2 == {False: "violated", True: "satisfied"}
    assert next(v.status for v in check_trace(bad, opts).approaches[0].verdicts if v.id == "phi2") == "satisfied"


def test_a_gate_passed_in_a_gap_is_an_unseen_start_live_as_offline():
    """The data stop before the gate and resume inside the window: offline the window's start
    is unseen ("gap of … before the window's first sample, where the gate was passed"), live
    the same (before, live judged it)."""
    rw = DB.get("LFPG/26L")
    trace = approach(rw, gaps=[(5200.0, 6200.0)])
    judged = _judge_generated(trace, [rw])
    phi = judged[0].verdicts[0]
    assert phi.status == "unknown" and "where the gate was passed" in phi.reason


def test_the_maximum_gap_comes_from_the_cleaned_samples_live_as_offline():
    """OpenSky repeats a position until a new one comes: a stale row between every two samples.
    Offline the maximum gap is three periods of the cleaned samples (1 s: 3 s), so two lost
    samples (a 3-s interval) are no gap; live took the periods of the raw rows (0.5 s: 1.5 s) and
    marked it one.  Both now take the cleaned samples' periods; equal verdicts, no gap."""
    rw = DB.get("LFPG/26L")
    n = int((9000.0 + 800.0) / (1.3 * VSO - 2.0)) + 1
    trace = approach(rw, stale=set(range(n)), gaps=[(3000.0, 3150.0)])  # two samples lost: 3 s
    judged = _judge_generated(trace, [rw])
    assert all("gap" not in (v.reason or "") for v in judged[0].verdicts)
    assert {v.status for v in judged[0].verdicts} == {"satisfied"}


def test_a_descent_that_levels_off_along_the_axis_has_its_shown_verdicts_withdrawn():
    """Down a 3° path through the gate for 20 s, then level at 740 ft along the axis past the
    threshold: offline no approach (over its final 30 s before the lowest point it is level).
    Live the descent is seen at first, so a verdict (Φ1, too fast) is shown; the end applies
    the rule to the whole run, finds no approach, and says the verdicts shown are withdrawn."""
    from specmon.errors import NoApproachError
    from specmon.live import WITHDRAWN
    from specmon.report.live_terminal import describe_event

    rw = DB.get("LFPG/26L")
    u, rows = 100.0, []
    for i in range(int(9800 / u)):
        x = 9000.0 - u * i
        h = (max(x, 4000.0) + 300.0) * math.tan(math.radians(3.0))
        lat, lon = destination(rw.lat, rw.lon, (rw.heading_deg + 180.0) % 360.0, x)
        rows.append({S.TIME: 1.7e9 + i, S.LAT: lat, S.LON: lon, S.ALT: rw.elevation_m + h, S.GROUNDSPEED: u,
                     S.TRACK: rw.heading_deg, S.VERTICAL_RATE: -u * math.tan(math.radians(3.0)) if x > 4000 else 0.0,
                     S.ONGROUND: False})
    trace = Trace(pd.DataFrame(rows), source="generated", format="generated", aircraft={"callsign": "GEN"},
                  alt_datum="msl")
    with pytest.raises(NoApproachError, match="level flight"):
        check_trace(trace, CheckOptions(spec=PAPER, vso_mps=VSO, runway=rw))
    values = PAPER.values()
    values["V_so"] = VSO
    events = _events(trace, LiveConfig(spec=PAPER, values=values, runway=rw, datum=MSL))
    kinds = [type(e).__name__ for e in events]
    assert kinds.index("DescentSeen") < kinds.index("VerdictChange")
    (done,) = [e for e in events if isinstance(e, Completed)]
    assert done.not_judged.startswith(NOT_AN_APPROACH) and done.withdrawn and not done.verdicts
    assert describe_event(done, "GEN").endswith(WITHDRAWN)
    assert_shown_verdicts_hold(events)
