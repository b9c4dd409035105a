"""`specmon live` on a MAVLink link: a real pymavlink sender on 127.0.0.1 (a thread started and
stopped by each test) replays a synthetic approach or the real F3A tlog, with faults; the live
monitor's verdicts are held against the offline checker run on the recording it wrote."""

import math
import os
import random
import time

import pytest

from specmon.adapters import mavlink_log
from specmon.adapters.live_mavlink import MavlinkLink, TlogRecorder, connection_device
from specmon.checker import CheckOptions, check_trace
from specmon.errors import InputError
from specmon.live import Completed, Established, LiveConfig, LiveSession, Stale, VerdictChange
from specmon.runways import RunwayDatabase, runway_from_file
from specmon.spec import load_spec

from live_senders import (MavlinkSender, _mav, _packed, free_port, interrupt_mid_approach, synthetic_approach, timed,
                          tlog_packets)

pytestmark = pytest.mark.timeout(60)

SPEC = load_spec("paper")
KARB = RunwayDatabase.bundled().get("KARB/06")
VSO = 24.7  # m/s, 48 kt (C172)
MAX_GAP = 1.0  # s: the accelerated replay compresses time, so both sides use a short gap
# The monitor's clock is the receive time (as the recording's).  Replayed 8 times faster than
# flown, positions still move at a possible speed (32 m/s -> 256 m/s, under the offline
# spike filter's 400 m/s), so the offline checker judges the recording as flown data.
PACE = 0.2 / 8 / 1.2  # s per packet: 5 Hz positions plus heartbeats, 8× real time
F3A_TLOG = "/work/shared/flights/mavlink/f3a_landing.tlog"
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def SINK(x):
    """A sink rate of 5 m/s between 500 m and 300 m (Φ3 allows 2·tan 3°·u ≈ 3.4 m/s)."""
    return 5.0 - 32.1 * math.tan(math.radians(3.0)) if 300 < x < 500 else 0.0


# The synthetic approach starts 600 m out, 39 m up: a gate lower than that, so that its window
# starts inside the data (a track that starts inside the window is incomplete: unknown)
SYNTH_GATE_M = 35.0


def gate_for(runway):
    return SYNTH_GATE_M if runway is KARB else None


def config(runway=KARB, vso=VSO, spec=SPEC):
    values = spec.values()
    values["V_so"] = vso
    gate = {"gate_height_m": gate_for(runway)} if gate_for(runway) else {}
    return LiveConfig(spec=spec, values=values, runway=runway, max_gap_s=MAX_GAP, stale_after_s=0.3, **gate,
                      vanish_after_s=30.0)


def drive(schedule, tmp_path, runway=KARB, vso=VSO, spec=SPEC, pace_s=PACE, limit_s=30.0, transport="udp"):
    """Run the live loop (as the CLI does) against a sender; returns (events, link, record)."""
    import socket

    port = free_port(socket.SOCK_STREAM if transport == "tcp" else socket.SOCK_DGRAM)
    record = tmp_path / "live.tlog"
    sender = MavlinkSender(port, schedule, pace_s=pace_s, transport=transport)
    link = MavlinkLink(f"{transport}:127.0.0.1:{port}", record=record)
    session = LiveSession(config(runway, vso, spec))
    sender.start()
    events = []
    deadline = time.monotonic() + limit_s
    idle_since = None
    try:
        for item in link.samples(timeout=0.05):
            if isinstance(item, tuple):
                sid, sample = item
                events += session.add(f"sysid {sid}", sample, {"sysid": sid})
                idle_since = None
            elif sender.done.is_set():
                idle_since = idle_since or time.monotonic()
                if time.monotonic() - idle_since > 0.3:
                    break
            events += session.tick(link.now())  # the stream's own clock (the vehicle's)
            assert time.monotonic() < deadline, "live loop did not finish in time"
        events += session.close()
    finally:
        sender.stop()
        link.close()
    return events, link, record, sender


def offline(record, runway=KARB, vso=VSO, spec=SPEC):
    traces = mavlink_log.read(str(record))
    assert len(traces) == 1
    gate = {"gate_height_m": gate_for(runway)} if gate_for(runway) else {}
    res = check_trace(traces[0], CheckOptions(spec=spec, vso_mps=vso, runway=runway, max_gap_s=MAX_GAP, **gate))
    assert len(res.approaches) == 1
    return res.approaches[0].verdicts


def statuses(verdicts):
    return [(v.id, v.status) for v in verdicts[:6]]


def completed(events):
    done = [e for e in events if isinstance(e, Completed)]
    assert len(done) == 1, done
    return done[0]


def assert_same_as_offline(events, record, **kw):
    online = completed(events).verdicts
    off = offline(record, **kw)
    assert statuses(online) == statuses(off)
    assert [v.reason for v in online[:6]] == [v.reason for v in off[:6]]
    for a, b in zip(online[:6], off[:6]):
        if a.robustness is not None and b.robustness is not None:
            assert a.robustness == pytest.approx(b.robustness, abs=1e-9)
    return online


# --- pure parts -------------------------------------------------------------------------------
def test_connection_strings_bind_to_loopback():
    assert connection_device("udp:127.0.0.1:14550") == ("udpin:127.0.0.1:14550", {})
    assert connection_device("udp::14550")[0] == "udpin:127.0.0.1:14550"
    assert connection_device("udpin:0.0.0.0:14550")[0] == "udpin:0.0.0.0:14550"  # only when asked
    assert connection_device("tcp:127.0.0.1:5760") == ("tcp:127.0.0.1:5760", {"autoreconnect": True})
    assert connection_device("serial:/dev/ttyUSB0:57600") == ("/dev/ttyUSB0", {"baud": 57600})
    assert connection_device("/dev/ttyACM0") == ("/dev/ttyACM0", {"baud": 57600})
    with pytest.raises(InputError):
        connection_device("http://example")
    with pytest.raises(InputError):
        connection_device("udp:127.0.0.1:port")


def test_recorder_flushes_within_a_second(tmp_path):
    rec = TlogRecorder(tmp_path / "r.tlog", flush_every_s=1.0)
    pkt = synthetic_approach(KARB)[1]
    rec.write(1_700_000_000_000_000, pkt)
    time.sleep(1.05)
    rec.maybe_flush()  # what the link's idle loop calls
    # another process (a crash of this one) would see the packet now
    data = (tmp_path / "r.tlog").read_bytes()
    assert data == (1_700_000_000_000_000).to_bytes(8, "big") + pkt
    rec.close()


# --- a clean link, then each fault --------------------------------------------------------------
def test_clean_approach_satisfied_and_equal_to_offline(tmp_path):
    pkts = synthetic_approach(KARB)
    events, link, record, _ = drive(pkts, tmp_path)
    est = [e for e in events if isinstance(e, Established)]
    assert len(est) == 1 and est[0].runway.name == "KARB/06"
    online = assert_same_as_offline(events, record)
    assert [v.status for v in online[:6]] == ["satisfied"] * 6
    # decided online at h ≤ h_f: the satisfied verdicts were printed as they came
    changes = [e for e in events if isinstance(e, VerdictChange)]
    assert {e.spec_id for e in changes} == {"phi", "phi1", "phi2", "phi3", "phi4", "phi5"}
    assert all(e.new == "satisfied" and e.h <= 4.572 + 1e-9 for e in changes)
    assert link.stats.packets == len(pkts) and link.stats.lost == 0 and link.stats.bad_data == 0
    # the recording holds every packet, byte for byte, in tlog records
    assert record.stat().st_size == sum(8 + len(p) for p in pkts)


def test_attitude_gives_body_velocities_as_the_log_reader(tmp_path):
    pkts = synthetic_approach(KARB, attitude=True)
    events, link, record, _ = drive(pkts, tmp_path, pace_s=PACE / 2)
    assert link.stats.by_type["ATTITUDE"] > 100
    online = assert_same_as_offline(events, record)
    trace = mavlink_log.read(str(record))[0]
    assert trace.has("body_u")  # the offline reader judged body-frame u, v, w: so did the live one
    kept = completed(events).samples
    assert kept["body_u"].notna().mean() > 0.95 and kept["phi"].abs().max() > 3.0
    assert all(v.status == "satisfied" for v in online[:6])


def test_violation_found_live_and_offline(tmp_path):
    pkts = synthetic_approach(KARB, dw=SINK)
    events, link, record, _ = drive(pkts, tmp_path)
    online = assert_same_as_offline(events, record)
    assert online[0].status == "violated"
    first = [e for e in events if isinstance(e, VerdictChange) and e.new == "violated"]
    assert first and 280 < first[0].x < 520  # decided during the excursion, not at the end


def test_packets_lost(tmp_path):
    pkts = synthetic_approach(KARB)
    kept = [p for i, p in enumerate(pkts) if i % 7 != 3]
    events, link, record, _ = drive(kept, tmp_path)
    assert link.stats.lost == len(pkts) - len(kept)
    online = assert_same_as_offline(events, record)
    assert online[0].status == "satisfied"  # 1 in 7 lost at 5 Hz is no gap


def test_packets_duplicated(tmp_path):
    pkts = synthetic_approach(KARB)
    doubled = [q for i, p in enumerate(pkts) for q in ([p, p] if i % 5 == 0 else [p])]
    events, link, record, _ = drive(doubled, tmp_path)
    assert link.stats.duplicates == len(doubled) - len(pkts)
    assert_same_as_offline(events, record)


def test_packets_reordered(tmp_path):
    pkts = synthetic_approach(KARB)
    swapped = list(pkts)
    for i in range(10, len(swapped) - 1, 9):
        swapped[i], swapped[i + 1] = swapped[i + 1], swapped[i]
    events, link, record, _ = drive(swapped, tmp_path)
    assert link.stats.reordered >= 10 and link.stats.lost == 0
    assert_same_as_offline(events, record)


def test_burst_after_a_stall(tmp_path):
    """The radio stalls 1.5 s, then delivers what it buffered at once: on the vehicle's own
    clock the samples are where they were flown, so the burst is neither spikes nor a gap."""
    pkts = synthetic_approach(KARB)
    k = len(pkts) // 2
    # a 1.5 s stall, then what the radio buffered (1.5 s at 8×: 60 positions) arrives at once
    schedule = pkts[:k] + [("sleep", 1.5), ("pace", 0.0)] + pkts[k:k + 70] + [("pace", PACE)] + pkts[k + 70:]
    events, link, record, _ = drive(schedule, tmp_path)
    stale = [e for e in events if isinstance(e, Stale)]
    assert stale and any(e.gap_marked for e in stale)  # the silence is shown as it happens
    online = assert_same_as_offline(events, record)
    assert online[0].status == "satisfied"  # nothing was missing from the data
    assert completed(events).counters["spike"] == 0


def test_link_silent_for_seconds_goes_unknown_not_satisfied(tmp_path):
    """The vehicle's data stop for seconds of its own time (and the link with them): a gap,
    unknown on both sides with the offline checker's reason."""
    pkts = synthetic_approach(KARB)
    k = len(pkts) // 3
    events, link, record, _ = drive(pkts[:k] + [("sleep", 2.0)] + pkts[k + 40:], tmp_path)
    stale = [e for e in events if isinstance(e, Stale)]
    assert [e.gap_marked for e in stale][:2] == [False, True]  # stale first, then past the maximum gap
    online = assert_same_as_offline(events, record)
    assert [v.status for v in online[:6]] == ["unknown"] * 6
    assert "phi1: gap of 7 s in the data at x = " in online[0].reason  # as the offline checker words it


def test_sender_restarting(tmp_path):
    first = synthetic_approach(KARB)
    # the router restarts: a new UDP port and sequence numbers from 0 again
    k = len(first) // 2
    second = synthetic_approach(KARB, seq_start=-k)  # packet k is number 0 of the new sender
    events, link, record, _ = drive(first[:k] + [("restart",)] + second[k:], tmp_path)
    assert link.stats.restarts == 1
    assert link.stats.lost == 0  # the jump in sequence numbers is not counted as loss
    online = assert_same_as_offline(events, record)
    assert online[0].status == "satisfied"


def test_tcp_link_with_the_server_restarting(tmp_path):
    first = synthetic_approach(KARB)
    k = len(first) // 2
    second = synthetic_approach(KARB, seq_start=-k)
    events, link, record, _ = drive(first[:k] + [("restart",)] + second[k:], tmp_path, transport="tcp")
    assert link.stats.restarts == 1 and link.stats.lost == 0
    assert link.stats.packets > 0.8 * len(first)  # what was sent while reconnecting is lost, no more
    # unknown if the data have a gap longer than the maximum gap on the vehicle's own clock, as the
    # offline checker of the recording decides: a silence of the link while it reconnects is no
    # gap when the packets sent meanwhile arrive after it with their own times (a Stale event on
    # the receive clock does not decide it, so it is not asserted on)
    online = assert_same_as_offline(events, record)
    assert online[0].status in ("satisfied", "unknown")


def test_serial_link_through_a_pseudo_terminal(tmp_path):
    """serial:DEVICE:BAUD — pymavlink's serial port (it needs pyserial) on a pty, garbage included."""
    import threading

    master, slave = os.openpty()
    device = os.ttyname(slave)
    pkts = synthetic_approach(KARB)
    record = tmp_path / "serial.tlog"
    link = MavlinkLink(f"serial:{device}:57600", record=record)
    session = LiveSession(config())
    done = threading.Event()

    def send():
        try:
            for i, p in enumerate(pkts):
                os.write(master, p + (b"\x00\xfe\x13garbage" if i % 30 == 5 else b""))
                time.sleep(PACE)
        finally:
            done.set()

    th = threading.Thread(target=send, daemon=True)
    th.start()
    events, idle, deadline = [], None, time.monotonic() + 30
    try:
        for item in link.samples(timeout=0.05):
            if isinstance(item, tuple):
                events += session.add("sysid 1", item[1], {"sysid": 1})
                idle = None
            elif done.is_set():
                idle = idle or time.monotonic()
                if time.monotonic() - idle > 0.3:
                    break
            events += session.tick(link.now())
            assert time.monotonic() < deadline
        events += session.close()
    finally:
        th.join(5)
        link.close()
        os.close(master)
        os.close(slave)
    assert link.stats.packets == len(pkts) and link.stats.bad_data > 0
    online = assert_same_as_offline(events, record)
    assert online[0].status == "satisfied"


def test_garbage_bytes_counted_and_skipped(tmp_path):
    rnd = random.Random(3)
    pkts = synthetic_approach(KARB)
    schedule = []
    for i, p in enumerate(pkts):
        schedule.append(p)
        if i % 25 == 7:
            schedule.append(("raw", bytes(rnd.randrange(256) for _ in range(rnd.randrange(5, 60)))))
        if i % 40 == 11:  # a packet with a corrupted payload byte (bad CRC)
            bad = bytearray(p)
            bad[12] ^= 0x55
            schedule.append(("raw", bytes(bad)))
    events, link, record, _ = drive(schedule, tmp_path)
    assert link.stats.bad_data > 0
    online = assert_same_as_offline(events, record)
    assert online[0].status == "satisfied"


@pytest.mark.parametrize("junk", ["truncated packet", "junk starting 0xFD", "bad CRC"])
def test_a_junk_datagram_costs_only_itself(tmp_path, junk):
    """600 positions, each its own UDP datagram, and after every tenth a bad datagram: every
    position is recorded, nothing else is.  (One pymavlink parser fed the same datagrams, as its
    UDP connection does, carries the bad bytes into the next ones: it keeps 533 of the 600 after
    truncated packets, 375 after junk starting 0xFD, all 600 after bad CRCs.)"""
    import socket

    from pymavlink import mavutil

    _, m = _mav()
    rnd = random.Random(11)
    good = []
    for i in range(600):
        good.append(_packed(m, m.global_position_int_encode(100_000 + 200 * i, 422_000_000 + 50 * i, -837_000_000,
                                                            250_000, 10_000, 1000, 0, 0, 0)))
    schedule = []
    for i, p in enumerate(good):
        schedule.append(p)
        if i % 10 == 9:
            if junk == "truncated packet":
                bad = good[(i + 5) % 600][:17]
            elif junk == "junk starting 0xFD":
                bad = b"\xfd" + bytes(rnd.randrange(256) for _ in range(rnd.randrange(10, 60)))
            else:
                bad = bytearray(good[(i + 5) % 600])
                bad[14] ^= 0x40
                bad = bytes(bad)
            schedule.append(("raw", bad))
    port = free_port(socket.SOCK_DGRAM)
    record = tmp_path / "junk.tlog"
    sender = MavlinkSender(port, schedule, pace_s=0.002)
    link = MavlinkLink(f"udp:127.0.0.1:{port}", record=record)
    sender.start()
    idle = None
    try:
        for item in link.messages(timeout=0.05):
            if item is None and sender.done.is_set():
                idle = idle or time.monotonic()
                if time.monotonic() - idle > 0.3:
                    break
    finally:
        sender.stop()
        link.close()
    assert link.stats.datagrams == 660
    assert link.stats.by_type == {"GLOBAL_POSITION_INT": 600} and link.stats.lost == 0
    # the 60 bad ones counted: as junk, or (random bytes that happen to form a whole packet of an
    # id the dialect lacks, whose CRC cannot be checked) as unknown -- never recorded
    assert link.stats.junk_datagrams + link.stats.unknown == 60
    conn = mavutil.mavlink_connection(str(record))
    kinds = []
    while (msg := conn.recv_match()) is not None:
        kinds.append(msg.get_type())
    conn.close()
    assert kinds == ["GLOBAL_POSITION_INT"] * 600  # every valid packet recorded, nothing else
    assert len(mavlink_log.read(str(record))[0]) == 600


def test_real_f3a_flight_replayed(tmp_path):
    strip = runway_from_file(os.path.join(ROOT, "flights", "f3a_strip.toml"))
    recs = tlog_packets(F3A_TLOG, 597.0, 620.0)  # the last 16 s of the approach and the roll-out
    events, link, record, _ = drive([p for _, p in recs], tmp_path, runway=strip, vso=8.0,
                                    pace_s=(recs[-1][0] - recs[0][0]) / len(recs) / 8)
    assert link.stats.packets == len(recs) and link.stats.lost == 0
    assert any(isinstance(e, Established) for e in events)
    assert_same_as_offline(events, record, runway=strip, vso=8.0)


def test_a_real_tlog_played_at_1x_and_30x_gives_the_same_verdicts(tmp_path):
    """The last 20 s of the real F3A approach, played at its own pace and 30 times faster: on
    the vehicle's clock both are the flight as flown (at 30x the receive times would make every
    position a 450-m/s spike), and each equals `specmon check` of its recording."""
    strip = runway_from_file(os.path.join(ROOT, "flights", "f3a_strip.toml"))
    recs = tlog_packets(F3A_TLOG, 597.0, 617.0)  # from 60 m up (a slice less than 30 m deep looks parked)
    got = {}
    for speed in (1, 30):
        folder = tmp_path / f"{speed}x"
        folder.mkdir()
        events, link, record, _ = drive(timed(recs, speed), folder, runway=strip, vso=8.0, pace_s=0.0)
        assert link.stats.packets == len(recs) and link.stats.lost == 0
        got[speed] = assert_same_as_offline(events, record, runway=strip, vso=8.0)
        trace = mavlink_log.read(str(record))[0]
        span = trace.t[-1] - trace.t[0]
        assert span == pytest.approx(recs[-1][0] - recs[0][0], abs=0.5)  # the flight's own 20 s
        assert completed(events).counters["spike"] == 0
    assert [(v.id, v.status, v.robustness) for v in got[1][:6]] == \
        [(v.id, v.status, v.robustness) for v in got[30][:6]]


def test_cli_live_session_with_alert(tmp_path, capsys):
    from specmon.cli import main

    port = free_port()
    pkts = synthetic_approach(KARB, dw=SINK)
    sender = MavlinkSender(port, pkts, pace_s=PACE)
    sender.start()
    record, report = tmp_path / "rec.tlog", tmp_path / "r.json"
    try:
        rc = main(["live", f"udp:127.0.0.1:{port}", "--runway", "KARB/06", "--vso", "48kt", "--max-gap", "1",
                   "--gate-height", f"{SYNTH_GATE_M}m",
                   "--record", str(record), "--json", str(report), "--alert", "--plain", "--once", "--duration", "60",
                   "--stale-after", "0.5", "--vanish-after", "2"])
    finally:
        sender.stop()
    cap = capsys.readouterr()
    out = cap.out
    assert rc == 1, cap.out + cap.err
    assert "established on KARB/06" in out and "VIOLATED at x=" in out
    texts = [m.text for m in sender.received if m.get_type() == "STATUSTEXT"]
    assert texts and all(t.startswith("specmon:") for t in texts)
    assert any(t.startswith("specmon: phi3 vertical speed violated x=") for t in texts)
    import json

    doc = json.loads(report.read_text())
    flights = doc["flights"]
    assert flights and flights[0]["approaches"][0]["verdicts"][0]["status"] == "violated"
    # the recording is the stream: `specmon check` of it gives the same verdicts
    checked = tmp_path / "check.json"
    rc_check = main(["check", str(record), "--runway", "KARB/06", "--vso", "48kt", "--max-gap", "1",
                     "--gate-height", f"{SYNTH_GATE_M}m", "--json", str(checked), "--quiet"])
    assert rc_check == 1
    again = json.loads(checked.read_text())["flights"][0]["approaches"][0]["verdicts"]
    live = flights[0]["approaches"][0]["verdicts"]
    assert [(v["id"], v["status"], v["robustness"]) for v in again] == \
        [(v["id"], v["status"], v["robustness"]) for v in live]


@pytest.mark.parametrize("inherited", ["default", "ignored"])
def test_ctrl_c_ends_with_the_full_report(tmp_path, inherited):
    """SIGINT to a real `specmon live` process mid-approach: the report of what was recorded;
    also when the process inherited SIGINT ignored (started with `&` by a non-interactive shell)."""
    import signal
    import subprocess
    import sys

    def start():
        if inherited == "ignored":
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        elif inherited == "default":
            signal.signal(signal.SIGINT, signal.SIG_DFL)

    port = free_port()
    pkts = synthetic_approach(KARB, dw=SINK)
    k = int(len(pkts) * 0.7)  # stopped before the end of the approach
    sender = MavlinkSender(port, pkts[:k] + [("sleep", 30.0)], pace_s=PACE)
    record, junit = tmp_path / "rec.tlog", tmp_path / "r.xml"
    proc = subprocess.Popen([sys.executable, "-c",
                             "import sys; from specmon.cli import main; sys.exit(main(sys.argv[1:]))",
                             "live", f"udp:127.0.0.1:{port}", "--runway", "KARB/06", "--vso", "48kt",
                             "--gate-height", f"{SYNTH_GATE_M}m", "--max-gap", "1", "--record", str(record), "--junit", str(junit), "--plain"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, preexec_fn=start)
    out = interrupt_mid_approach(proc, sender, k, signal.SIGINT, timeout=20)
    assert proc.returncode == 1, out  # Φ3 violated before the interrupt
    assert "established on KARB/06" in out and "Φ3 vertical speed VIOLATED" in out
    assert "approach 1: KARB/06" in out  # the offline checker's table of the recording
    assert "the data end before h ≤ h_f" in out  # judged as an approach that did not finish
    assert "<testsuite" in junit.read_text()
    assert record.stat().st_size > 0
