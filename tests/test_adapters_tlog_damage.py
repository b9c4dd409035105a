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
