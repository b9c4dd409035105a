"""The report writers on real flights, through `specmon check` (the whole pipeline)."""

import base64
import io
import json
import xml.etree.ElementTree as ET
from contextlib import redirect_stderr, redirect_stdout

import jsonschema
import pytest

from datapaths import OPENSKY
from specmon.cli import main
from specmon.report.schema import REPORT_SCHEMA
from test_report_html import PNG_MAGIC, parse

LANDED = OPENSKY / "EJU186H_20211007.csv"  # an easyJet A320 landing on LFPO/06


def run_cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        rc = main(list(argv))
    return rc, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def one_flight(tmp_path_factory):
    d = tmp_path_factory.mktemp("reports")
    paths = {k: d / f"r.{k}" for k in ("json", "html", "xml")}
    rc, out, err = run_cli("check", str(LANDED), "--aircraft", "A320", "--quiet", "--json", str(paths["json"]),
                           "--html", str(paths["html"]), "--junit", str(paths["xml"]))
    return rc, out, err, paths


def test_quiet_prints_nothing_and_writes_every_report(one_flight):
    rc, out, err, paths = one_flight
    assert rc in (0, 1) and out == "" and err == ""
    assert all(p.stat().st_size > 0 for p in paths.values())


def test_json_of_a_real_flight_is_valid_and_names_its_runway(one_flight):
    rc, _, _, paths = one_flight
    doc = json.loads(paths["json"].read_text(encoding="utf-8"))
    jsonschema.Draft202012Validator(REPORT_SCHEMA).validate(doc)
    (flight,) = doc["flights"]
    assert flight["label"] == "EJU186H" and flight["error"] is None
    a = flight["approaches"][0]
    assert a["runway"]["name"] == "LFPO/06" and a["outcome"] == "landed"
    assert a["datum"]["resolved"] and a["datum"]["method"] == "touchdown"
    assert [v["id"] for v in a["verdicts"]][:6] == ["phi", "phi1", "phi2", "phi3", "phi4", "phi5"]
    assert rc == (1 if flight["status"] == "violated" else 0)
    assert doc["spec"]["name"] == "paper" and doc["spec"]["parameters"]["h_f"]["value"] == pytest.approx(4.572)


def test_html_of_a_real_flight_has_the_plots_and_the_verdicts(one_flight):
    _, _, _, paths = one_flight
    doc = json.loads(paths["json"].read_text(encoding="utf-8"))
    page = parse(paths["html"])
    assert len(page.images) >= 2
    for src in page.images:
        assert base64.b64decode(src.split(",", 1)[1])[:8] == PNG_MAGIC
    verdicts = doc["flights"][0]["approaches"][0]["verdicts"]
    statuses = [c for c in page.cells if c in ("satisfied", "violated", "unknown")]
    assert statuses == [v["status"] for v in verdicts]
    text = " ".join(page.text)
    assert "EJU186H" in text and "LFPO/06" in text and "touchdown" in text
    assert paths["html"].stat().st_size < 400_000


def test_junit_of_a_real_flight_parses(one_flight):
    _, _, _, paths = one_flight
    doc = json.loads(paths["json"].read_text(encoding="utf-8"))
    root = ET.parse(paths["xml"]).getroot()
    verdicts = doc["flights"][0]["approaches"][0]["verdicts"]
    assert int(root.get("tests")) == len(verdicts)
    assert int(root.get("failures")) == sum(v["status"] == "violated" for v in verdicts)
    assert int(root.get("skipped")) == sum(v["status"] == "unknown" for v in verdicts)


def test_fleet_with_a_bad_file(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("timestamp,icao24,callsign,latitude,longitude,altitude,groundspeed,track,vertical_rate,onground\n"
                   "2021-10-07T14:46:36Z,3950cd,<b>X</b>,48.97,2.24,abc,191,81,-640,False\n")
    files = [str(LANDED), str(OPENSKY / "VLG8018_20211007.csv"), str(bad)]
    rc, out, _ = run_cli("check", *files, "--aircraft", "A320", "--json", str(tmp_path / "f.json"),
                         "--html", str(tmp_path / "f.html"), "--junit", str(tmp_path / "f.xml"), "--jobs", "1")
    doc = json.loads((tmp_path / "f.json").read_text(encoding="utf-8"))
    jsonschema.Draft202012Validator(REPORT_SCHEMA).validate(doc)
    assert doc["summary"]["flights"] == 3 and doc["summary"]["errors"] == 1
    lines = out.splitlines()
    assert "error" in next(line for line in lines if line.lstrip().startswith("bad.csv "))  # its row
    failed = next(f for f in doc["flights"] if f["status"] == "error")
    assert f"bad.csv: {failed['error']}" in lines  # the one-line error, after the table, unwrapped
    assert ":line 2:" in failed["error"]
    for label in ("EJU186H", "VLG8018"):
        # file name (shortened to fit 80 columns), then the callsign
        assert any(line.lstrip().startswith(f"{label}_2021") and f" {label} " in line for line in lines)
    raw = (tmp_path / "f.html").read_text(encoding="utf-8")
    assert "<b>X</b>" not in raw
    root = ET.parse(tmp_path / "f.xml").getroot()
    assert len(root.findall("testsuite")) == 3 and root.get("errors") == "1"


def test_hostile_callsign_in_a_real_file_is_escaped_everywhere(tmp_path):
    evil = "<script>alert(1)</script>"
    src = tmp_path / f"{evil}.csv".replace("/", "_")
    src.write_text(LANDED.read_text().replace("EJU186H", evil))
    html_path, xml_path = tmp_path / "r.html", tmp_path / "r.xml"
    rc, out, err = run_cli("check", str(src), "--aircraft", "A320", "--html", str(html_path),
                           "--junit", str(xml_path))
    assert rc in (0, 1), err
    assert evil in out  # the terminal prints it as text
    raw = html_path.read_text(encoding="utf-8")
    assert "<script>" not in raw and "&lt;script&gt;alert(1)&lt;/script&gt;" in raw
    page = parse(html_path)
    assert evil in " ".join(page.text) and len(page.images) >= 2
    suite = ET.parse(xml_path).getroot().find("testsuite")
    assert suite.get("name").startswith(evil)
