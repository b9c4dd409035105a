"""The live session engine in-process (no sockets): runway detection, staleness and the memory
bound (live against offline on every real flight: tests/test_live_equivalence.py)."""

import math

import pandas as pd

from specmon import signals as S
from specmon.checker import CheckOptions, check_trace
from specmon.live import Completed, Established, LiveConfig, LiveSession, Stale
from specmon.runways import RunwayDatabase, destination
from specmon.spec import load_spec
from specmon.trace import Trace

SPEC = load_spec("paper")
DB = RunwayDatabase.bundled()
VSO = 60.0


def values(vso=VSO):
    v = SPEC.values()
    v["V_so"] = vso
    return v


def synthetic(runway, n=300, dt=1.0, u=70.0, x0=8000.0, t0=1.7e9, silent=None):
    """A steady 3° approach as geodetic samples; ``silent=(t_from, t_to)`` leaves samples out."""
    out = []
    for i in range(n):
        t = t0 + i * dt
        x = x0 - u * i * dt
        if x < -600:
            break
        if silent and silent[0] <= i * dt < silent[1]:
            continue
        lat, lon = destination(runway.lat, runway.lon, (runway.heading_deg + 180.0) % 360.0, x)
        h = max((x + 150.0) * math.tan(math.radians(3.0)), 0.0)
        out.append({S.TIME: t, S.LAT: lat, S.LON: lon, S.ALT: runway.elevation_m + h, S.GROUNDSPEED: u,
                    S.TRACK: runway.heading_deg, S.VERTICAL_RATE: -u * math.tan(math.radians(3.0)) if h > 0 else 0.0,
                    S.ONGROUND: h == 0.0})
    return out


def test_runway_detected_among_the_near_ones():
    rw = DB.get("KARB/06")
    samples = synthetic(rw, u=32.1)
    cfg = LiveConfig(spec=SPEC, values=values(24.7))
    session = LiveSession(cfg)
    session.set_runways([r for r in DB.near(samples[0][S.LAT], samples[0][S.LON], 30_000.0) if not r.closed])
    assert len(session._runways) > 2  # several airports' runways are candidates
    events = []
    for smp in samples:
        events += session.add("sysid 1", smp)
    events += session.close()
    est = [e for e in events if isinstance(e, Established)]
    assert est and est[0].runway.name == "KARB/06"
    done = [e for e in events if isinstance(e, Completed)]
    assert done[0].verdicts[0].status == "satisfied"


def test_silence_makes_it_unknown_never_satisfied():
    rw = DB.get("KARB/06")
    cfg = LiveConfig(spec=SPEC, values=values(24.7), runway=rw)
    clean = synthetic(rw, u=32.1)
    events, _ = replay_samples(clean, cfg)
    assert [e for e in events if isinstance(e, Completed)][0].verdicts[0].status == "satisfied"
    gappy = synthetic(rw, u=32.1, silent=(100.0, 108.0))
    session = LiveSession(cfg)
    events = []
    for smp in gappy:
        # time goes on through the silence: the session is told each second
        while session.clock + 1.0 < smp[S.TIME] and math.isfinite(session.clock):
            events += session.tick(session.clock + 1.0)
            session.clock += 1.0
        events += session.add("k", smp)
    events += session.close()
    stale = [e for e in events if isinstance(e, Stale)]
    assert stale and stale[-1].gap_marked
    phi = [e for e in events if isinstance(e, Completed)][0].verdicts[0]
    assert phi.status == "unknown" and phi.reason.startswith("phi1: gap of 9 s in the data at x = ")
    # marked when the link fell silent, worded as the offline checker words the same gap
    offline = check_trace(Trace(pd.DataFrame(gappy)), CheckOptions(spec=SPEC, vso_mps=24.7, runway=rw))
    assert phi.reason == offline.approaches[0].verdicts[0].reason


def replay_samples(samples, cfg):
    session = LiveSession(cfg)
    events = []
    for smp in samples:
        events += session.add("k", smp)
    events += session.close()
    return events, session


def test_memory_stays_bounded_with_many_aircraft():
    rw = DB.get("LFPG/26R")
    cfg = LiveConfig(spec=SPEC, values=values(), runways=DB.airport("LFPG"), vanish_after_s=30.0, history_s=60.0)
    session = LiveSession(cfg)
    base = synthetic(rw, n=130)
    peak_tracks = peak_samples = 0
    completed = 0
    for wave in range(4):  # 4 waves of 15 aircraft, each wave after the previous one has landed
        t_shift = wave * 300.0
        for i in range(len(base)):
            for k in range(15):
                smp = dict(base[i], time=base[i][S.TIME] + t_shift + k * 0.01)
                for e in session.add(f"{wave}-{k}", smp):
                    completed += isinstance(e, Completed)
            for e in session.tick(session.clock):
                completed += isinstance(e, Completed)
            peak_tracks = max(peak_tracks, len(session.tracks))
            peak_samples = max(peak_samples, sum(len(t.history) + len(t.approach) for t in session.tracks.values()))
    completed += sum(isinstance(e, Completed) for e in session.close())
    assert completed == 4 * 15
    assert peak_tracks <= 30  # one wave, and the previous one until it vanished
    assert peak_samples <= 30 * 130
