"""A tlog with garbage after its valid records: pymavlink's indexer gives up on it ('NoneType'
object has no attribute '_instance_field', pymavlink 2.4.50); the reader reads every valid record
and names the damaged byte range; only a file with no valid record is an error (exit 2).
(Garbage between records pymavlink indexes itself: tests/test_adapters_mavlink.py.)"""

import random
import subprocess
import sys

import pytest

from specmon.adapters import mavlink_log
from specmon.checker import CheckOptions, check_trace
from specmon.errors import InputError
from specmon.runways import runway_from_file
from specmon.spec import load_spec

from datapaths import MAVLINK, REPO

TLOG = MAVLINK / "f3a_landing.tlog"
STRIP = runway_from_file(REPO / "flights" / "f3a_strip.toml")
SPEC = load_spec(str(REPO / "flights" / "f3a_spec.toml"))


def garbage(n: int, seed: int = 0) -> bytes:
    rnd = random.Random(seed)
    return bytes(rnd.randrange(256) for _ in range(n))


def verdicts(path):
    (trace,) = mavlink_log.read(str(path))
    res = check_trace(trace, CheckOptions(spec=SPEC, runway=STRIP, gate_height_m=SPEC.window["gate_height"]))
    return trace, [(v.id, v.status, v.robustness) for a in res.approaches for v in a.verdicts]


@pytest.fixture(scope="module")
def clean():
    return verdicts(TLOG)


@pytest.mark.parametrize("n", [2048, 8192])
def test_garbage_after_a_valid_tlog(tmp_path, clean, n):
    from pymavlink import mavutil

    data = TLOG.read_bytes()
    bad = tmp_path / "tail.tlog"
    bad.write_bytes(data + garbage(n))
    with pytest.raises(AttributeError, match="_instance_field"):  # what pymavlink does with it alone
        mavutil.mavlink_connection(str(bad))
    trace, got = verdicts(bad)
    assert got == clean[1]  # every valid record read: the same verdicts as the clean file
    assert len(trace) == len(clean[0])
    damage = [f for f in trace.quality if f.kind == "corrupt" and "not valid tlog records" in f.message]
    assert len(damage) == 1
    assert damage[0].message.startswith(f"bytes {len(data)}-{len(data) + n - 1} ({n} bytes, at the end of the file)")


def test_no_valid_record_is_a_one_line_error(tmp_path):
    junk = tmp_path / "junk.tlog"
    head = TLOG.read_bytes()[:8]  # a receive timestamp, then nothing that decodes
    junk.write_bytes(head + b"\xfd\x20" + garbage(9000, seed=5))
    with pytest.raises(InputError):
        mavlink_log.read(str(junk))
    run = subprocess.run([sys.executable, "-m", "specmon", "check", str(junk), "--format", "tlog"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1 and str(junk) in run.stderr


# --- gigabytes of garbage: kept from pymavlink by the pre-scan (64 MB here, 2 GB in bench/) ----

MB64 = 64 << 20


def _line_and_time(trace):
    data = getattr(trace, "data", trace)  # a Trace or its frame
    return list(zip(data["line"], data["time"]))


def _not_read(trace):
    return [f for f in trace.quality if f.kind in ("padding", "corrupt", "truncated")]


@pytest.mark.parametrize("tail", ["nul", "random"])
def test_a_tlog_followed_by_64_mb_of_garbage(tmp_path, clean, tail):
    import numpy as np

    data = TLOG.read_bytes()
    bad = tmp_path / f"{tail}.tlog"
    with bad.open("wb") as out:
        out.write(data)
        out.write(bytes(MB64) if tail == "nul" else np.random.default_rng(3).bytes(MB64))
    size = len(data) + MB64
    trace, got = verdicts(bad)
    assert got == clean[1]
    assert _line_and_time(trace) == _line_and_time(clean[0])  # record numbers as in the file alone
    what = "padding (0x00 or 0xFF)" if tail == "nul" else "no tlog records (random data or padding)"
    assert [f.message for f in _not_read(trace)] == [
        f"bytes {len(data)}-{size - 1} at the end ({MB64} bytes) hold {what}: not read"]


def test_garbage_inside_a_tlog_is_named_in_the_file_s_offsets(tmp_path, clean, monkeypatch):
    """1 MiB of NUL bytes inside: pymavlink reads a copy in two pieces, and the record numbers
    and the findings are those it gives reading the whole file (only slower: byte by byte)."""
    from specmon.adapters import _logs

    data = TLOG.read_bytes()
    at, n = 500_000, 1 << 20
    bad = tmp_path / "inside.tlog"
    bad.write_bytes(data[:at] + bytes(n) + data[at:])
    (trace,) = mavlink_log.read(str(bad))
    (stretch,) = [f for f in trace.quality if f.message.startswith("corrupted bytes")]
    first, last = (int(x) for x in stretch.message.split()[2].rstrip(":").split("-"))
    # the NUL run (less the record it cut, whose length covers its first bytes), and what it cut
    assert at <= first < at + mavlink_log.MAX_RECORD and at + n <= last + 1 < at + n + 1024
    assert len(clean[0]) - 20 < len(trace) <= len(clean[0])
    monkeypatch.setattr(mavlink_log, "_tlog_extent", lambda source, size: _logs.Extent(((0, size),), size))
    (whole,) = mavlink_log.read(str(bad))  # no pre-scan: pymavlink given every byte
    assert _line_and_time(trace) == _line_and_time(whole)
    assert [f.message for f in trace.quality] == [f.message for f in whole.quality]


def test_garbage_before_the_first_record_is_not_given_to_pymavlink(tmp_path, clean, monkeypatch):
    """1 MiB of random bytes before the tlog: given them, pymavlink's indexer decodes phantom
    first records of message types there and then reads no position at all (with this seed;
    1 of 4 seeds tried); the reader starts at the first two consecutive records."""
    from specmon.adapters import _logs

    n = 1 << 20
    bad = tmp_path / "start.tlog"
    bad.write_bytes(random.Random(1).randbytes(n) + TLOG.read_bytes())
    trace, got = verdicts(bad)
    assert got == clean[1]
    assert _line_and_time(trace) == _line_and_time(clean[0])
    assert [f.message for f in _not_read(trace)] == [
        f"corrupted bytes 0-{n - 1}: {n} bytes that are not tlog records skipped"]
    monkeypatch.setattr(mavlink_log, "_tlog_extent", lambda source, size: _logs.Extent(((0, size),), size))
    with pytest.raises(InputError, match="no position messages"):  # pymavlink given every byte
        mavlink_log.read(str(bad))


def test_a_file_mostly_garbage_is_refused_early(tmp_path):
    import numpy as np

    data = TLOG.read_bytes()
    bad = tmp_path / "mostly.tlog"
    bad.write_bytes(data[:200_000] + np.random.default_rng(4).bytes(70 << 20) + data[200_000:])
    with pytest.raises(InputError, match=r"mostly not a MAVLink tlog: 69 of the first 71 MiB hold no tlog "
                                         r"records \(random data or padding\); not read"):
        mavlink_log.read(str(bad))


def test_random_bytes_forced_as_tlog_are_one_line_exit_2(tmp_path):
    import numpy as np

    junk = tmp_path / "random.dat"
    junk.write_bytes(np.random.default_rng(5).bytes(1 << 20))
    with pytest.raises(InputError, match="not a MAVLink tlog: no two consecutive tlog records"):
        mavlink_log.read(str(junk))
    nul = tmp_path / "zeros.dat"
    nul.write_bytes(bytes(1 << 20))
    with pytest.raises(InputError, match=r"holds only padding \(1048576 bytes of 0x00\)"):
        mavlink_log.read(str(nul))
    run = subprocess.run([sys.executable, "-m", "specmon", "check", str(junk), "--format", "tlog"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr.strip().splitlines() == [run.stderr.strip()] and str(junk) in run.stderr


# --- a tlog is read as a tlog whatever its name -----------------------------------------------

def test_a_tlog_named_bin_forced_as_tlog_is_read_as_a_tlog(tmp_path, clean):
    """pymavlink's mavlink_connection would open a '.bin' with its DataFlash reader."""
    named = tmp_path / "flight.bin"
    named.write_bytes(TLOG.read_bytes())
    trace, got = verdicts(named)
    assert got == clean[1] and _line_and_time(trace) == _line_and_time(clean[0])
    assert not _not_read(trace)


def test_a_tlog_in_a_folder_named_bin_is_not_executed(tmp_path, clean, monkeypatch):
    """mavlink_connection runs a file whose path holds '/bin/' as a child process (mavchildexec):
    an executable tlog on a FAT-formatted card would be run.  It is read, never executed."""
    import subprocess as sp

    folder = tmp_path / "bin"
    folder.mkdir()
    named = folder / "flight.tlog"
    named.write_bytes(TLOG.read_bytes())
    named.chmod(0o755)
    started = []
    monkeypatch.setattr(sp, "Popen", lambda *a, **k: started.append(a) or (_ for _ in ()).throw(OSError("no")))
    trace, got = verdicts(named)
    assert started == [] and got == clean[1]
    assert not _not_read(trace)
