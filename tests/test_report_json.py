"""JSON report: schema-valid (specmon-report/1), no NaN/inf, faithful to the verdicts, and
every field of the schema documented in docs/json-schema.md."""

import copy
import json
import math
from pathlib import Path

import jsonschema
import pytest

import report_fixtures as F

from specmon.report import SCHEMA_ID, to_json, write_json
from specmon.report.schema import REPORT_SCHEMA, field_paths
from specmon.spec import load_spec

DOC = Path(__file__).resolve().parents[1] / "docs" / "json-schema.md"
VALIDATOR = jsonschema.Draft202012Validator(REPORT_SCHEMA)


def mixed_run():
    return [F.make_flight("BAD", bump_h=40), F.make_flight("GAP", gap=True),
            F.make_flight("NODATUM", vso=None, datum_resolved=False), F.failed_flight()]


def test_schema_is_a_valid_json_schema():
    jsonschema.Draft202012Validator.check_schema(REPORT_SCHEMA)


def test_report_validates_and_has_no_nan(tmp_path):
    doc = to_json(mixed_run(), spec=load_spec("paper"))
    VALIDATOR.validate(doc)
    assert doc["schema"] == SCHEMA_ID
    json.dumps(doc, allow_nan=False)  # raises on NaN or inf anywhere
    path = tmp_path / "r.json"
    write_json(mixed_run(), path)
    back = json.loads(path.read_text(encoding="utf-8"))
    VALIDATOR.validate(back)
    assert "NaN" not in path.read_text() and "Infinity" not in path.read_text()


def test_unbounded_robustness_is_null_not_infinite():
    flight = F.make_flight(gap=True)
    v = flight.approaches[0].verdicts[1]
    assert v.status == "unknown" and math.isinf(v.lower)  # what the monitor says across a gap
    doc = to_json(flight)
    jv = doc["flights"][0]["approaches"][0]["verdicts"][1]
    assert jv["lower"] is None and jv["upper"] == pytest.approx(v.upper) and jv["status"] == "unknown"
    nodatum = to_json(F.make_flight(datum_resolved=False))["flights"][0]["approaches"][0]
    assert nodatum["datum"]["resolved"] is False and nodatum["datum"]["uncertainty_m"] is None


def test_values_follow_the_verdicts():
    flight = F.make_flight(bump_h=40)
    a = flight.approaches[0]
    doc = to_json(flight, spec=load_spec("paper"))
    ja = doc["flights"][0]["approaches"][0]
    assert [v["id"] for v in ja["verdicts"]] == [v.id for v in a.verdicts]
    for jv, v in zip(ja["verdicts"], a.verdicts):
        assert jv["status"] == v.status
        assert jv["robustness"] == pytest.approx(v.robustness)
        assert len(jv["intervals"]) == len(v.intervals)
        if v.first_violation:
            assert jv["first_violation"]["x"] == pytest.approx(v.first_violation["x"])
    phi5 = next(v for v in ja["verdicts"] if v["id"] == "phi5")
    assert phi5["unit"] == "m" and phi5["signal"] == "h" and phi5["status"] == "violated"
    assert next(v for v in ja["verdicts"] if v["id"] == "phi1")["unit"] == "m/s"
    assert ja["window"]["samples"] == a.window.samples and ja["window"]["gate"] == "x < 800 m"
    assert ja["datum"]["offset_m"] == -12.0 and ja["datum"]["uncertainty_m"] == 6.0
    assert ja["parameters"]["V_so"] == F.VSO and ja["notes"] == ["Φ1 judged on ground speed"]
    assert doc["spec"]["parameters"]["h_f"]["unit"] == "m"
    assert doc["spec"]["parameters"]["V_so"]["value"] is None  # per aircraft, see the approach


def test_summary_and_errors():
    run = mixed_run()
    doc = to_json(run)
    s = doc["summary"]
    judged = [r for r in run if r.judged]
    violated = sum(r.violated for r in judged)
    assert violated >= 1 and len(judged) - violated >= 1  # the run holds both kinds
    assert (s["flights"], s["judged"], s["errors"]) == (4, 3, 1)
    assert (s["violated"], s["unknown"] + s["satisfied"]) == (violated, len(judged) - violated)
    assert [f["status"] for f in doc["flights"]][:2] == ["violated", "unknown"]
    failed = doc["flights"][3]
    assert failed["status"] == "error" and "not a number" in failed["error"] and failed["approaches"] == []


@pytest.mark.parametrize("break_it", [
    lambda d: d["flights"][0]["approaches"][0]["verdicts"][0].__setitem__("status", "maybe"),
    lambda d: d["flights"][0]["approaches"][0]["verdicts"][0].pop("robustness"),
    lambda d: d["flights"][0]["approaches"][0]["window"].__setitem__("samples", 2.5),
    lambda d: d.__setitem__("schema", "specmon-report/0"),
])
def test_schema_rejects_broken_reports(break_it):
    doc = copy.deepcopy(to_json(F.make_flight(bump_h=40)))
    break_it(doc)
    with pytest.raises(jsonschema.ValidationError):
        VALIDATOR.validate(doc)


def test_every_schema_field_is_documented():
    text = DOC.read_text(encoding="utf-8")
    missing = [p for p in field_paths() if f"`{p}`" not in text]
    assert not missing, f"fields missing from {DOC.name}: {missing}"
    assert SCHEMA_ID in text


def test_the_documented_example_is_a_valid_report():
    text = DOC.read_text(encoding="utf-8")
    example = text.split("```json", 1)[1].split("```", 1)[0]
    VALIDATOR.validate(json.loads(example))
