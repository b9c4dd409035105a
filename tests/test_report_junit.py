"""JUnit XML: one testsuite per flight, one testcase per approach × specification."""

import xml.etree.ElementTree as ET

import report_fixtures as F

from specmon.report import write_junit


def test_structure_counts_and_messages(tmp_path):
    bad = F.make_flight("BAD1", approaches=2, bump_h=40)
    novso = F.make_flight("NOVSO", vso=None)
    failed = F.failed_flight()
    path = tmp_path / "r.xml"
    write_junit([bad, novso, failed], path)
    root = ET.parse(path).getroot()
    assert root.tag == "testsuites"
    suites = root.findall("testsuite")
    assert len(suites) == 3
    s_bad, s_novso, s_failed = suites
    n_bad = sum(len(a.verdicts) for a in bad.approaches)
    assert len(s_bad.findall("testcase")) == int(s_bad.get("tests")) == n_bad
    violated = [(a, v) for a in bad.approaches for v in a.verdicts if v.status == "violated"]
    failures = s_bad.findall("testcase/failure")
    assert len(failures) == int(s_bad.get("failures")) == len(violated) > 0
    a, v5 = next((a, v) for a, v in violated if v.id == "phi5")
    case = next(c for c in s_bad.findall("testcase") if c.get("name").startswith("Φ5")
                and c.get("classname").endswith("approach1"))
    msg = case.find("failure").get("message")
    assert f"x {v5.first_violation['x']:.0f} m" in msg and f"{v5.robustness:+.2f} m" in msg
    assert f"{v5.first_violation['margin']:+.2f} m" in case.find("failure").text
    skipped = s_novso.findall("testcase/skipped")
    assert len(skipped) == int(s_novso.get("skipped")) == sum(v.status == "unknown" for v in novso.approaches[0].verdicts)
    assert any("V_so unknown" in s.get("message") for s in skipped)
    errors = s_failed.findall("testcase/error")
    assert len(errors) == 1 and "not a number" in errors[0].get("message") and s_failed.get("errors") == "1"
    total = sum(int(s.get("tests")) for s in suites)
    assert root.get("tests") == str(total) and root.get("failures") == str(len(violated))


def test_hostile_text_stays_valid_xml(tmp_path):
    evil = "<script>&\"'\x01\x1b]0;x\x07"
    flight = F.make_flight(label=evil, source=f"flights/{evil}.csv", vso=None)
    flight.approaches[0].verdicts[1].reason = "reason with </skipped> and \x00 NUL"
    path = tmp_path / "r.xml"
    write_junit([flight, F.failed_flight(error="x.csv:line 2: bad \x02 byte <here>")], path)
    root = ET.parse(path).getroot()  # parses: markup escaped, control characters replaced
    suite = root.find("testsuite")
    assert suite.get("name").startswith("<script>&\"'")
    reasons = [s.get("message") for s in root.iter("skipped")]
    assert any("</skipped>" in r for r in reasons)
    assert any("<here>" in e.get("message") for e in root.iter("error"))
