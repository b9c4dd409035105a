"""The live loop (specmon.live_run) over any source, and `specmon live` as a process: heights
without a QNH, one bad vehicle, SIGTERM and SIGHUP, the log, where recordings go."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from specmon import signals as S
from specmon.adapters import mavlink_log
from specmon.checker import CheckOptions
from specmon.errors import InputError
from specmon.live import LiveConfig, LiveSession
from specmon.live_run import Arrival, LiveRun
from specmon.runways import RunwayDatabase
from specmon.spec import load_spec
from specmon.trace import Datum, Trace

from live_senders import MavlinkSender, _mav, _packed, free_port, interrupt_mid_approach, synthetic_approach
from test_live_equivalence import approach

pytestmark = pytest.mark.timeout(90)

SPEC = load_spec("paper")
DB = RunwayDatabase.bundled()
KARB = DB.get("KARB/06")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACE = 0.2 / 8 / 1.2
# the synthetic approach starts 600 m out, 39 m up: a gate below that, so that its window starts
# inside the data (a track that starts inside the window is unknown: what came before is unseen)
GATE = ["--gate-height", "35m"]


class ListSource:
    """Samples from a list, 'recorded' as they pass (the protocol of specmon.live_run)."""

    alt_datum = "pressure"
    judge_recording_at_end = False
    recording = None

    def __init__(self, arrivals: list[Arrival]):
        self.name = "a list of samples"
        self._arrivals, self._seen, self._t = arrivals, {}, -math.inf

    def arrivals(self, timeout):
        for a in self._arrivals:
            self._seen.setdefault(a.key, []).append(a.sample)
            self._t = a.sample[S.TIME]
            yield a
        yield None  # then silence

    def now(self):
        return self._t

    def recorded_trace(self, key):
        return Trace(pd.DataFrame(self._seen[key]), source="list", format="generated", aircraft={"callsign": key},
                     alt_datum="pressure")

    def recorded_traces(self):
        return []

    def alert(self, text):
        pass

    def status(self):
        return ""

    def summary(self):
        return f"{sum(len(v) for v in self._seen.values())} samples"

    def close(self):
        pass


class Lines:
    """A display that keeps its lines."""

    def __init__(self):
        self.lines, self.reports = [], []

    def line(self, text):
        self.lines.append(text)

    def event(self, text, always=False):
        self.lines.append(text)

    def status(self, session, source_status=""):
        pass

    def report(self, result):
        self.reports.append(result)

    def stop(self):
        pass


def test_heights_without_a_qnh_come_from_aircraft_that_landed():
    """Pressure altitudes, no QNH: the first arrivals are judged with heights unknown (said on
    screen, Φ5 undecided, the window gated by distance); once two have landed and fixed their
    touchdown datum, the next borrows it (as a fleet run lends datums)."""
    rw = DB.get("LFPG/26L")
    offset = 120.0  # pressure altitude reads 120 m low on this day
    arrivals = []
    for k in range(3):
        trace = approach(rw, x_end=-900.0, alt_offset=offset, t0=1.7e9 + 900.0 * k)
        arrivals += [Arrival(f"AC{k}", row, {"callsign": f"AC{k}"}) for row in trace.data.to_dict("records")]
    values = SPEC.values()
    values["V_so"] = 58.0
    unresolved = Datum("unresolved", 0.0, math.inf, "no --qnh and no datum lent yet")
    session = LiveSession(LiveConfig(spec=SPEC, values=values, runways=DB.airport("LFPG"), datum=unresolved))
    display = Lines()
    results = LiveRun(ListSource(arrivals), session, CheckOptions(spec=SPEC, vso_mps=58.0), display).run()
    established = [ln for ln in display.lines if "established on LFPG/26L" in ln]
    assert len(established) == 3
    assert all("heights unknown" in ln and "Φ5 and Φ undecided" in ln and "gated by distance" in ln
               for ln in established[:2])
    assert "heights on the datum fleet" in established[2]
    # the reports: each aircraft's own touchdown datum, ~+120 m
    assert [r.approaches[0].datum.method for r in results] == ["touchdown"] * 3
    assert all(abs(r.approaches[0].datum.offset_m - offset) < 6.0 for r in results)


def _impossible_system(n: int, sysid: int = 2) -> list[bytes]:
    """A second vehicle whose every position is impossible (latitude beyond the pole)."""
    _, m = _mav(sysid)
    return [_packed(m, m.global_position_int_encode(100_000 + 200 * i, 950_000_000, 20_000_000 * (i % 2),
                                                    100_000, 0, 0, 0, 0, 0)) for i in range(n)]


def _live_process(port, tmp_path, *extra):
    return subprocess.Popen([sys.executable, "-c", "import sys; from specmon.cli import main; sys.exit(main(sys.argv[1:]))",
                             "live", f"udp:127.0.0.1:{port}", "--runway", "KARB/06", "--vso", "48kt", "--max-gap", "1",
                             "--plain", *extra], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_one_bad_vehicle_does_not_end_the_session(tmp_path):
    """System 2 sends only impossible positions: system 1's approach is reported, from the
    recording read back system by system, and the session ends normally."""
    from specmon.cli import main

    good = synthetic_approach(KARB)
    bad = _impossible_system(len(good))
    mixed = [p for pair in zip(good, bad) for p in pair]
    port = free_port()
    sender = MavlinkSender(port, mixed, pace_s=PACE / 2)
    sender.start()
    record, report = tmp_path / "rec.tlog", tmp_path / "r.json"
    try:
        rc = main(["live", f"udp:127.0.0.1:{port}", "--runway", "KARB/06", "--vso", "48kt", "--max-gap", "1", *GATE,
                   "--record", str(record), "--json", str(report), "--plain", "--quiet", "--once", "--duration", "60"])
    finally:
        sender.stop()
    assert rc == 0  # judged, nothing violated: not the exit 2 of an unreadable recording
    import json

    flights = json.loads(report.read_text())["flights"]
    assert [f["aircraft"]["sysid"] for f in flights] == [1]
    assert flights[0]["approaches"][0]["verdicts"][0]["status"] == "satisfied"
    # offline: the recording reads system 1 and says why system 2 was not read
    (trace,) = mavlink_log.read(str(record))
    assert trace.aircraft["sysid"] == 1
    assert any(f.kind == "system" and "system 2" in f.message for f in trace.quality)
    with pytest.raises(InputError, match="system 2"):
        mavlink_log.read(str(record), sysid=2)


@pytest.mark.parametrize("signame", ["SIGTERM", "SIGHUP"])
def test_sigterm_and_sighup_end_it_as_ctrl_c_does(tmp_path, signame):
    """What systemd, docker and `timeout` send: the recording flushed, the reports written."""
    pkts = synthetic_approach(KARB)
    k = int(len(pkts) * 0.7)
    port = free_port()
    sender = MavlinkSender(port, pkts[:k] + [("sleep", 30.0)], pace_s=PACE)
    record, junit, log = tmp_path / "rec.tlog", tmp_path / "r.xml", tmp_path / "live.log"
    proc = _live_process(port, tmp_path, *GATE, "--record", str(record), "--junit", str(junit), "--log", str(log))
    out = interrupt_mid_approach(proc, sender, k, getattr(signal, signame), timeout=30)
    assert proc.returncode == 0, out  # judged (an approach cut short: unknown, nothing violated)
    assert "approach 1: KARB/06" in out and "the data end before h ≤ h_f" in out
    assert "<testsuite" in junit.read_text()
    assert len(mavlink_log.read(str(record))[0]) > 50  # flushed: the positions are in it
    text = log.read_text()
    assert f"stopped by {signame}" in text and "established on KARB/06" in text and "session ended" in text


def test_recordings_go_to_a_folder_of_their_own(tmp_path, monkeypatch):
    from specmon.cli import main

    folder = tmp_path / "recordings"
    monkeypatch.setenv("SPECMON_RECORDINGS", str(folder))
    monkeypatch.chdir(tmp_path)
    rc = main(["live", f"udp:127.0.0.1:{free_port()}", "--runway", "KARB/06", "--plain", "--quiet",
               "--duration", "0.5"])
    assert rc == 0
    made = list(folder.glob("specmon-live-*.tlog"))
    assert len(made) == 1
    assert not list(tmp_path.glob("specmon-live-*"))  # not the current directory


def test_the_log_names_what_the_session_did(tmp_path):
    from specmon.cli import main

    port = free_port()
    sender = MavlinkSender(port, synthetic_approach(KARB), pace_s=PACE)
    sender.start()
    log = tmp_path / "live.log"
    try:
        main(["live", f"udp:127.0.0.1:{port}", "--runway", "KARB/06", "--vso", "48kt", "--max-gap", "1", *GATE,
              "--record", str(tmp_path / "r.tlog"), "--plain", "--quiet", "--duration", "6", "--log", str(log)])
    finally:
        sender.stop()
    lines = log.read_text().splitlines()
    assert all(ln[:4].isdigit() for ln in lines)  # each with its date and time
    text = "\n".join(lines)
    for what in ("session started: udpin:127.0.0.1", "established on KARB/06", "SATISFIED", "approach to KARB/06",
                 "Φ satisfied", "session ended: link:"):
        assert what in text, what
