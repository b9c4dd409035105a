"""The cases of "nothing silently wrong" one by one, as a user meets them: each gives the
right answer, or exit 2 with one line naming the file and the place (the fuzz suite,
tests/test_fuzz.py, holds the same rules over mutated files)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from datapaths import FR24, MAVLINK, OPENSKY, REPO
from specmon import signals as S
from specmon.adapters import read_tracks
from specmon.checker import CheckOptions, check_trace
from specmon.cli import main
from specmon.errors import InputError
from specmon.runways import runway_from_file
from specmon.spec import load_spec

VLG8018 = OPENSKY / "VLG8018_20211007.csv"
F3A_SPEC = REPO / "flights" / "f3a_spec.toml"
F3A_STRIP = REPO / "flights" / "f3a_strip.toml"


def run(capfd, *args) -> tuple[int, str, str]:
    rc = main([str(a) for a in args])
    out, err = capfd.readouterr()
    return rc, out, err


def one_line_error(capfd, *args) -> str:
    rc, out, err = run(capfd, *args)
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and "Traceback" not in err, (rc, err)
    return lines[0]


# --- silent wrong answers ------------------------------------------------------------------------
def test_the_gap_rule_scales_with_the_rate_deleting_4_s_of_a_7_s_uav_window():
    """25-Hz log: a 4 s hole is 100 samples; the old 5-s floor let Φ1, Φ4 and Φ5 pass it."""
    [trace] = read_tracks(MAVLINK / "f3a_landing.bin")
    opts = CheckOptions(spec=load_spec(F3A_SPEC), runway=runway_from_file(F3A_STRIP), gate_height_m=30.0)
    [a] = check_trace(trace, opts).approaches
    assert {v.id: v.status for v in a.verdicts}["phi1"] == "satisfied"
    t = trace.t
    middle = (t > a.window.t_start + 1.5) & (t < a.window.t_start + 5.5)
    [b] = check_trace(trace.with_data(trace.data[~middle]), opts).approaches
    assert all(v.status != "satisfied" for v in b.verdicts)
    assert "gap of 4 s in the data" in b.verdicts[1].reason


def test_set_v_so_wins_over_aircraft(capfd):
    rc, out, _ = run(capfd, "check", VLG8018, "--aircraft", "A320", "--set", "V_so=10", "--json", "/dev/stdout",
                     "--quiet")
    approach = json.loads(out)["flights"][0]["approaches"][0]
    assert approach["parameters"]["V_so"] == 10.0 and rc == 1  # 13 m/s is far below an A320's approach


@pytest.mark.parametrize("options, where", [
    (["--from-x", "0"], "--from-x"), (["--from-x", "-1"], "--from-x"), (["--runway", ""], "--runway"),
    (["--max-gap", "0"], "--max-gap"), (["--max-gap", "nan"], "--max-gap"),
    (["--vso", "48kt", "--set", "V_so=25"], "--set")])
def test_options_that_were_ignored_are_refused(capfd, options, where):
    assert where in one_line_error(capfd, "check", VLG8018, "--aircraft", "A320", *options)


# --- flight files ------------------------------------------------------------------------------
@pytest.mark.parametrize("source", [VLG8018, FR24])
def test_classic_mac_line_ends_are_read(tmp_path, source):
    path = tmp_path / "cr.csv"
    path.write_bytes(source.read_bytes().replace(b"\n", b"\r"))
    [trace] = read_tracks(path)  # detected by content as the LF file is
    [original] = read_tracks(source)
    assert trace.format == original.format
    assert trace.data[S.LINE].tolist() == original.data[S.LINE].tolist()


def test_fr24_without_timestamps_uses_utc_and_without_any_time_names_the_line(tmp_path, capfd):
    frame = pd.read_csv(FR24, dtype=str, keep_default_na=False)
    frame["Timestamp"] = ""
    frame.to_csv(tmp_path / "utc.csv", index=False)
    [trace] = read_tracks(tmp_path / "utc.csv")
    assert np.array_equal(trace.t, read_tracks(FR24)[0].t)
    frame["UTC"] = ""
    frame.to_csv(tmp_path / "none.csv", index=False)
    line = one_line_error(capfd, "check", tmp_path / "none.csv")
    assert "none.csv:line 2: a sample without a time" in line
    assert "DLASCL" not in capfd.readouterr().out  # LAPACK's complaint about NaN never reaches stdout


def test_json_nested_100k_deep(tmp_path, capfd):
    path = tmp_path / "deep.json"
    path.write_text('{"icao": "3950cd", "timestamp": 1, "trace": ' + "[" * 100_000 + "]" * 100_000 + "}")
    assert "nested too deeply" in one_line_error(capfd, "check", path)


def test_a_runway_file_that_is_not_numbers_or_not_utf8(tmp_path, capfd):
    strip = F3A_STRIP.read_text()
    bad = tmp_path / "strip.toml"
    bad.write_text(strip.replace("lat = 51.6417701", 'lat = "north"'))
    assert "lat must be a number" in one_line_error(capfd, "check", VLG8018, "--runway-file", bad)
    bad.write_text(strip.replace("heading_deg = 230.7", "heading_deg = nan"))
    assert "heading_deg = nan is outside" in one_line_error(capfd, "check", VLG8018, "--runway-file", bad)
    bad.write_bytes(strip.encode().replace(b"grass strip", b"grass \xff strip"))
    assert "not UTF-8" in one_line_error(capfd, "check", VLG8018, "--runway-file", bad)


def test_reports_that_cannot_be_written(tmp_path, capfd):
    assert "no such directory" in one_line_error(capfd, "check", VLG8018, "--json", tmp_path / "no" / "r.json")
    assert "is a directory" in one_line_error(capfd, "check", VLG8018, "--html", tmp_path)
    assert "/dev/full:--junit: cannot write the report: No space left on device" in one_line_error(
        capfd, "check", VLG8018, "--aircraft", "A320", "--junit", "/dev/full")


def test_a_csv_padded_with_nul_bytes_is_read_without_them(tmp_path):
    path = tmp_path / "padded.csv"
    data = VLG8018.read_bytes()
    path.write_bytes(data + bytes(3_000_000))
    [trace] = read_tracks(path)
    assert len(trace) == len(read_tracks(VLG8018)[0])
    [finding] = trace.quality
    assert finding.kind == "padding" and f"bytes {len(data)}-{len(data) + 3_000_000 - 1}" in finding.message
    path.write_bytes(bytes(1000))
    with pytest.raises(InputError, match="holds only padding"):
        read_tracks(path, format="opensky")


def test_a_flight_file_padded_past_the_streaming_size_gets_its_own_report(tmp_path):
    """The streamed path is chosen by the size of the data: 70 MB of NUL after one flight leave
    its report (and verdicts) as without them, with the padding named."""
    from specmon import api

    path = tmp_path / "padded.csv"
    path.write_bytes(VLG8018.read_bytes() + bytes(70 << 20))
    padded, plain = api.check(str(path), aircraft="A320"), api.check(str(VLG8018), aircraft="A320")
    cols = ["approach", "runway", "status", "phi_robustness"]
    pd.testing.assert_frame_equal(padded.approaches[cols], plain.approaches[cols])
    assert any(f.kind == "padding" for f in padded.flights[0].quality)


def test_a_nul_byte_inside_text_names_its_line(tmp_path):
    text = VLG8018.read_bytes()
    at = text.index(b"\n", 70_000) + 5  # past the 64 KiB that detection reads
    path = tmp_path / "nul.csv"
    path.write_bytes(text[:at] + b"\x00" + text[at:])
    with pytest.raises(InputError) as err:
        read_tracks(path)
    line = text[:at].count(b"\n") + 1
    assert "NUL" in err.value.problem and err.value.where == f"line {line}"


@pytest.mark.parametrize("tail", [b"\x00", b"\xff", None])
def test_a_dataflash_log_followed_by_padding_or_garbage(tmp_path, tail):
    data = (MAVLINK / "f3a_landing.bin").read_bytes()
    extra = os.urandom(3 << 20) if tail is None else tail * (3 << 20)
    path = tmp_path / "padded.bin"
    path.write_bytes(data + extra)
    [trace] = read_tracks(path)
    [original] = read_tracks(MAVLINK / "f3a_landing.bin")
    assert np.array_equal(trace.t, original.t)
    [finding] = [f for f in trace.quality if f.kind in ("padding", "corrupt")]
    assert f"bytes {len(data)}-{len(data) + len(extra) - 1} at the end" in finding.message
    assert finding.kind == ("corrupt" if tail is None else "padding")


def test_a_dataflash_file_of_mostly_garbage_is_refused_early(tmp_path):
    data = (MAVLINK / "f3a_landing.bin").read_bytes()
    path = tmp_path / "garbage.bin"
    path.write_bytes(data[:4096] + os.urandom(80 << 20) + data[4096:])
    with pytest.raises(InputError, match="mostly not a DataFlash log"):
        read_tracks(path)


def test_a_ulog_followed_by_padding(tmp_path):
    source = REPO / "tests" / "fixtures" / "logs" / "f3a_final.ulg"
    path = tmp_path / "padded.ulg"
    path.write_bytes(source.read_bytes() + bytes(2 << 20))
    [trace] = read_tracks(path)
    assert np.array_equal(trace.t, read_tracks(source)[0].t)
    assert any(f.kind == "padding" for f in trace.quality)


# --- specification files: what is only known with the data -----------------------------------
def test_an_stl_horizon_too_long_for_the_data_rate_is_refused(tmp_path):
    """30 min is under the load-time hour, but at the F3A log's 25 Hz it is 45,000 samples."""
    path = tmp_path / "long.toml"
    path.write_text(F3A_SPEC.read_text() + '\n[[stl]]\nid = "long"\nformula = "always[0:1800](w <= 10.0)"\n')
    [trace] = read_tracks(MAVLINK / "f3a_landing.bin")
    opts = CheckOptions(spec=load_spec(path), runway=runway_from_file(F3A_STRIP), gate_height_m=30.0)
    with pytest.raises(InputError, match="1800 s is .* samples"):
        check_trace(trace, opts)


# --- output hygiene ----------------------------------------------------------------------------
def test_control_characters_are_escaped_on_the_terminal(tmp_path):
    frame = pd.read_csv(VLG8018, dtype=str, keep_default_na=False)
    frame["callsign"] = "VLG\x1b]0;pwned\x07\x1b[2J"
    path = tmp_path / "evil\x1b[31m.csv"
    frame.to_csv(path, index=False)
    r = subprocess.run([sys.executable, "-m", "specmon", "check", str(path), "--aircraft", "A320"],
                       capture_output=True, text=True, timeout=120, env=dict(os.environ, COLUMNS="200"))
    assert r.returncode == 0 and "\x1b" not in r.stdout + r.stderr
    assert "VLG\\x1b]0;pwned\\x07\\x1b[2J" in r.stdout and "evil\\x1b[31m.csv" in r.stdout


def test_errors_escape_control_characters_and_never_show_numpy_reprs():
    err = InputError(f"out of range: {np.float64(148.97)!r} \x1b[2J", "f\x1b.csv", "line 6")
    assert str(err) == "f\\x1b.csv:line 6: out of range: 148.97 \\x1b[2J"


def test_numpy_warnings_never_reach_stderr(tmp_path):
    """A bound that overflows on the data (x ** 200 is inf beyond x ≈ 35 km) makes numpy warn
    in the margins' code; the one-line rule holds (the inf bound is a bound, judged as such)."""
    paper = (REPO / "specmon" / "specs" / "paper.toml").read_text()
    path = tmp_path / "pow.toml"
    path.write_text(paper.replace('upper = "(x + d_r)*tand(beta)"', 'upper = "(x + d_r) ** 200.0"'))
    r = subprocess.run([sys.executable, "-m", "specmon", "check", str(VLG8018), "--aircraft", "A320", "--spec",
                        str(path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_repeated_findings_are_one_line_with_a_count():
    """A damaged log has hundreds of corrupt stretches: on the terminal they are one line."""
    import io

    from rich.console import Console

    from specmon.report.terminal import render_flight
    from specmon.trace import Finding

    [trace] = read_tracks(VLG8018)
    damaged = [Finding("corrupt", f"corrupted bytes {1000 * i}-{1000 * i + 99}: 100 bytes skipped")
               for i in range(1, 501)]
    result = check_trace(trace.with_(quality=damaged), CheckOptions(spec=load_spec("paper")))
    console = Console(file=io.StringIO(), width=200)
    render_flight(result, console)
    lines = [ln for ln in console.file.getvalue().splitlines() if "corrupt" in ln]
    assert len(lines) == 1 and "corrupt ×500: first corrupted bytes 1000-1099" in lines[0]
    assert "last corrupted bytes 500000-500099" in lines[0]


def test_check_dir_does_not_read_its_own_reports(tmp_path, capfd):
    folder = tmp_path / "flights"
    folder.mkdir()
    for f in ("VLG8018_20211007.csv", "EJU186H_20211007.csv"):
        (folder / f).write_bytes((OPENSKY / f).read_bytes())
    rc, out, err = run(capfd, "check", folder, "--aircraft", "A320", "--json", folder / "fleet.json",
                       "--html", folder / "fleet.html", "--junit", folder / "fleet.xml")
    assert rc == 1 and "2 flights" in out and (folder / "fleet.json").is_file()
    # again, the report of the first run now in the folder, written elsewhere this time
    rc, out, err = run(capfd, "check", folder, "--aircraft", "A320", "--json", tmp_path / "again.json")
    assert rc == 1 and "2 flights" in out and "0 not judged" in out
