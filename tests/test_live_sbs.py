"""`specmon live sbs://…`: real OpenSky flights served as an SBS-1 feed on 127.0.0.1 (a TCP server
thread started and stopped by each test) at accelerated time, several aircraft interleaved; one
monitor per aircraft, each held against the offline checker on the same flight."""

import glob
import json
import time

import pytest

from specmon.adapters import opensky
from specmon.adapters.sbs import SampleAssembler, SbsError, SbsFeed, parse_line
from specmon.checker import CheckOptions, check_trace
from specmon.live import Completed, Established, LiveConfig, LiveSession
from specmon.runways import RunwayDatabase
from specmon.spec import load_spec
from specmon.approach import qnh_datum

from live_senders import SbsServer, interleave, opensky_messages

pytestmark = pytest.mark.timeout(60)

SPEC = load_spec("paper")
FLIGHTS = "/work/shared/flights/opensky/"
QNH = 1028.0  # hPa: the touchdown datum of the landed LFPG flights that day (~+122 m)
VSO = 60.0  # m/s: an airliner's order of magnitude; the same on both sides
LFPG_FLIGHTS = ["AFR26TR", "AFR33GX", "AFR91VN", "DAH1000"]  # landing at LFPG
OTHER = "EJU186H"  # lands at Orly (LFPO): heard, never monitored for LFPG


def _path(name):
    return glob.glob(f"{FLIGHTS}{name}_*.csv")[0]


def feed_of(names, stagger_s=20.0):
    """The flights shifted to start ``stagger_s`` apart (real tracks, new times)."""
    flights = []
    t_first = None
    for i, name in enumerate(names):
        msgs = opensky_messages(_path(name))
        t_first = msgs[0][0] if t_first is None else t_first
        shift = t_first + i * stagger_s - msgs[0][0]
        flights.append([(t + shift, _shifted(m, shift)) for t, m in msgs])
    return interleave(*flights)


def _shifted(m, dt):
    from dataclasses import replace

    return replace(m, time=m.time + dt)


def config():
    values = SPEC.values()
    values["V_so"] = VSO
    runways = RunwayDatabase.bundled().airport("LFPG")
    return LiveConfig(spec=SPEC, values=values, runways=runways, datum=qnh_datum(QNH),
                      vanish_after_s=30.0)


def run_feed(messages, speed=400.0, garbage_every=0, limit_s=40.0):
    server = SbsServer(messages, speed=speed, garbage_every=garbage_every)
    server.start()
    feed = SbsFeed(f"sbs://127.0.0.1:{server.port}", reconnect_delay=0.05)
    asm, session = SampleAssembler(), LiveSession(config())
    events, malformed, parsed = [], 0, 0
    deadline = time.monotonic() + limit_s
    try:
        for item in feed.lines(timeout=0.3):
            assert time.monotonic() < deadline
            if item is None:
                if not server.is_alive():
                    break
                continue
            try:
                msg = parse_line(item[1])
            except SbsError:
                malformed += 1
                continue
            if msg is None:
                continue
            parsed += 1
            got = asm.add(msg)
            if got:
                events += session.add(*got)
            events += session.tick(session.clock)
        events += session.close()
    finally:
        feed.close()
        server.stop()
    return events, session, malformed, parsed, server


def offline_statuses(trace):
    res = check_trace(trace, CheckOptions(spec=SPEC, vso_mps=VSO, qnh_hpa=QNH))
    return [[(v.id, v.status) for v in a.verdicts[:6]] for a in res.approaches], res


def test_several_aircraft_interleaved_each_equal_to_offline():
    names = LFPG_FLIGHTS + [OTHER]
    messages = feed_of(names)
    events, session, malformed, parsed, server = run_feed(messages)
    assert malformed == 0 and parsed == len(messages)  # nothing dropped by the monitor itself
    done = {e.label: e for e in events if isinstance(e, Completed)}
    est = {e.key for e in events if isinstance(e, Established)}
    callsign_of = {}
    for name in names:
        tr = opensky.read(_path(name))[0]
        callsign_of[name] = tr.aircraft["callsign"]
    assert set(done) == {callsign_of[n] for n in LFPG_FLIGHTS}  # Orly's arrival is not monitored
    assert len(est) == len(LFPG_FLIGHTS)
    for name in LFPG_FLIGHTS:
        live = done[callsign_of[name]]
        online = [(v.id, v.status) for v in live.verdicts[:6]]
        # the offline checker on the original file (times shifted: irrelevant to verdicts)
        from_file, res = offline_statuses(opensky.read(_path(name))[0])
        assert online == from_file[-1], name
        assert live.runway.name == res.approaches[-1].runway.name
        # and on the samples the live session recorded (what the live report judges)
        from_live, _ = offline_statuses(live.trace("feed", "sbs", "pressure"))
        assert from_live[-1] == online
    # memory: every monitor closed, nothing left in progress
    assert not session.in_progress()


def test_garbage_lines_counted_and_skipped():
    messages = feed_of(["AFR26TR"])
    events, session, malformed, parsed, server = run_feed(messages, garbage_every=50)
    assert malformed >= 2 * (len(messages) // 50)  # the bad MSG and the binary line
    assert parsed == len(messages)
    done = [e for e in events if isinstance(e, Completed)]
    assert len(done) == 1 and done[0].verdicts[0].status == "violated"


def test_vanished_aircraft_closed_and_forgotten():
    # two aircraft; the first one's track ends (OpenSky cut it at touchdown), the second goes on
    messages = feed_of(["AFR33GX", "DAH1000"], stagger_s=0.0)
    events, session, *_ = run_feed(messages)
    vanished = [e for e in events if isinstance(e, Completed) and e.reason == "vanished"]
    assert vanished, [(e.label, e.reason) for e in events if isinstance(e, Completed)]
    assert all(not tr.candidates for tr in session.tracks.values())


def test_cli_sbs_live_reports_per_approach(tmp_path, capsys):
    from specmon.cli import main

    messages = feed_of(["AFR26TR", "DAH1000"])
    server = SbsServer(messages, speed=400.0)
    server.start()
    try:
        rc = main(["live", f"sbs://127.0.0.1:{server.port}", "--airport", "LFPG", "--qnh", str(QNH),
                   "--vso", f"{VSO}m/s", "--out-dir", str(tmp_path / "reports"), "--html", "x", "--record", str(tmp_path / "feed.sbs"),
                   "--plain", "--duration", "6", "--vanish-after", "30"])
    finally:
        server.stop()
    out = capsys.readouterr().out
    assert rc == 1  # AFR26TR violates Φ1 on ground speed at V_so 60 m/s
    assert "established on LFPG/" in out and "VIOLATED" in out
    reports = sorted((tmp_path / "reports").glob("*.json"))
    assert len(reports) == 2
    pages = sorted((tmp_path / "reports").glob("*.html"))
    assert len(pages) == 2 and all("<svg" in p.read_text() or "<img" in p.read_text() for p in pages)
    for r in reports:
        doc = json.loads(r.read_text())
        assert doc["flights"][0]["approaches"][0]["runway"]["name"].startswith("LFPG/")
    recorded = (tmp_path / "feed.sbs").read_text().splitlines()
    assert len(recorded) == len(messages)


def _approaches(doc):
    """Per aircraft (its label), the judged approaches of a JSON report: runway, window, verdicts."""
    out = {}
    for f in doc["flights"]:
        for a in f.get("approaches", []):
            w = a["window"]
            out.setdefault(f["label"], []).append(
                (a["runway"]["name"], w["t_start"], w["t_end"], w["samples"],
                 [(v["id"], v["status"], v["robustness"], v["lower"], v["upper"]) for v in a["verdicts"]]))
    return out


@pytest.mark.parametrize("qnh", [True, False], ids=["--qnh", "touchdown datum"])
def test_a_recording_checks_offline_to_the_live_reports(tmp_path, capsys, qnh):
    """`specmon live sbs://…` records the feed; `specmon check` of the recording gives the live
    reports, aircraft by aircraft (with --qnh; and without, the datum from each touchdown)."""
    from specmon.cli import main

    messages = feed_of(LFPG_FLIGHTS + [OTHER])
    server = SbsServer(messages, speed=400.0)
    server.start()
    record, live_json, check_json = tmp_path / "feed.sbs", tmp_path / "live.json", tmp_path / "check.json"
    datum = ["--qnh", str(QNH)] if qnh else []
    try:
        main(["live", f"sbs://127.0.0.1:{server.port}", "--airport", "LFPG", *datum, "--vso", f"{VSO}m/s",
              "--record", str(record), "--json", str(live_json), "--plain", "--quiet", "--duration", "6",
              "--vanish-after", "30"])
    finally:
        server.stop()
    capsys.readouterr()
    assert len(record.read_text().splitlines()) == len(messages)
    rc = main(["check", str(record), *datum, "--vso", f"{VSO}m/s", "--json", str(check_json), "--quiet"])
    assert rc in (0, 1)
    live, offline = _approaches(json.loads(live_json.read_text())), _approaches(json.loads(check_json.read_text()))
    callsigns = {opensky.read(_path(n))[0].aircraft["callsign"] for n in LFPG_FLIGHTS}
    assert set(live) == callsigns  # each LFPG arrival reported live
    for label, approaches in live.items():
        assert offline[label] == approaches, label  # the same runway, window and verdicts
