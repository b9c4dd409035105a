"""`specmon check` as a user runs it: exit codes, one-line errors, reports, fleets."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

from datapaths import FR24, OPENSKY

VLG8018 = OPENSKY / "VLG8018_20211007.csv"


def specmon(*args, cwd=None):
    env = dict(os.environ, COLUMNS="200")  # a wide terminal, so that tables do not abbreviate names
    return subprocess.run([sys.executable, "-m", "specmon", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=120, env=env)


def test_satisfied_flight_exits_0_and_prints_the_table():
    r = specmon("check", VLG8018, "--aircraft", "A320")
    assert r.returncode == 0, r.stderr
    assert "LFPO/06" in r.stdout and "satisfied" in r.stdout


def test_violated_flight_exits_1():
    r = specmon("check", OPENSKY / "EJU186H_20211007.csv", "--aircraft", "A320", "--quiet")
    assert r.returncode == 1 and r.stdout == ""


@pytest.mark.parametrize("content, message", [
    ("", "empty"),
    ("timestamp,latitude\n2021-10-07T14:46:36Z,48.9\n", "column"),
    ("hello world\n", "format"),
])
def test_bad_files_get_one_line_and_exit_2(tmp_path, content, message):
    f = tmp_path / "bad.csv"
    f.write_text(content)
    r = specmon("check", f)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and str(f) in lines[0] and message in lines[0].lower()
    assert "Traceback" not in r.stderr


def test_missing_file_and_bad_options_exit_2(tmp_path):
    r = specmon("check", tmp_path / "nope.csv")
    assert r.returncode == 2 and "nope.csv" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = specmon("check", VLG8018, "--runway", "LFPO/99")
    assert r.returncode == 2 and "has no runway '99'" in r.stderr
    r = specmon("check", VLG8018, "--aircraft", "ZZZ9")
    assert r.returncode == 2 and "unknown aircraft" in r.stderr
    r = specmon("check", VLG8018, "--set", "nosuch=3")
    assert r.returncode == 2 and "no parameter nosuch" in r.stderr
    r = specmon("check", VLG8018, "--wind", "banana")
    assert r.returncode == 2 and "--wind" in r.stderr


def test_a_track_that_approaches_no_runway_exits_2(tmp_path):
    # the first 60 s of a real flight: still 20 km out at 4000 ft, heading for the field
    lines = VLG8018.read_text().splitlines()
    f = tmp_path / "cruise.csv"
    f.write_text("\n".join(lines[:60]) + "\n")
    r = specmon("check", f, "--aircraft", "A320")
    assert r.returncode == 2 and "approach" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_json_report_and_runway_override(tmp_path):
    out = tmp_path / "r.json"
    r = specmon("check", VLG8018, "--aircraft", "A320", "--runway", "LFPO/06", "--json", out, "--quiet")
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    assert doc["schema"].startswith("specmon-report/")
    (flight,) = doc["flights"]
    (a,) = flight["approaches"]
    assert a["runway"]["name"] == "LFPO/06"
    assert a["datum"]["method"] == "touchdown"


def test_fleet_directory_rows_and_bad_file_row(tmp_path):
    for name in ("VLG8018", "EJU186H", "JAL45", "AFR54JE"):
        shutil.copy(OPENSKY / f"{name}_20211007.csv", tmp_path)
    (tmp_path / "broken.csv").write_text("timestamp,icao24\n")
    out = tmp_path / "fleet.json"
    r = specmon("check", tmp_path, "--aircraft", "A320", "--json", out, "--jobs", "2")
    assert r.returncode == 1, r.stderr  # EJU186H violates Φ1
    doc = json.loads(out.read_text())
    by_label = {f["label"]: f for f in doc["flights"]}
    assert by_label["broken"]["error"]
    # JAL45's track stops before touchdown: its datum comes from the other Paris flights
    jal = by_label["JAL45"]["approaches"][-1]
    assert jal["datum"]["method"] == "fleet"
    assert "broken" in r.stdout and "VLG8018" in r.stdout


def test_help_explains_the_command():
    r = specmon("check", "--help")
    assert r.returncode == 0
    for word in ("--runway", "--qnh", "--wind", "--from-x", "--json", "--html", "--junit", "exit status"):
        assert word in r.stdout


def test_fr24_export_is_read_and_judged():
    r = specmon("check", FR24, "--aircraft", "A359", "--quiet")
    assert r.returncode in (0, 1), r.stderr
