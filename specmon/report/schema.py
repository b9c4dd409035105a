"""The JSON report's schema (``specmon-report/1``) as a JSON-Schema (draft 2020-12) dict.

``docs/json-schema.md`` documents every field; ``tests/test_report_json.py`` validates
reports against this dict and checks that each field named here is documented there.
Changing a field's meaning or removing one needs a new schema id; adding optional fields
does not.
"""

from __future__ import annotations

SCHEMA_ID = "specmon-report/1"

_num = {"type": ["number", "null"]}
_str = {"type": "string"}
_opt_str = {"type": ["string", "null"]}
_int = {"type": "integer", "minimum": 0}
_status = {"enum": ["satisfied", "violated", "unknown"]}


def _obj(props: dict, required: list[str] | None = None, extra: bool = False) -> dict:
    return {"type": "object", "properties": props, "required": list(props) if required is None else required,
            "additionalProperties": extra}


FINDING = _obj({"kind": _str, "message": _str, "t_start": _num, "t_end": _num,
                "severity": {"enum": ["info", "warning", "error"]}})

INTERVAL = _obj({"t_start": _num, "t_end": _num, "x_start": _num, "x_end": _num, "worst": _num})

FIRST_VIOLATION = {"oneOf": [{"type": "null"},
                             _obj({"t": _num, "x": _num, "h": _num, "margin": _num})]}

VERDICT = _obj({
    "id": _str, "name": _str, "formula": _str, "status": _status,
    "robustness": _num, "lower": _num, "upper": _num, "normalised": _num,
    "unit": {"enum": ["m", "m/s", ""]}, "signal": _str,
    "first_violation": FIRST_VIOLATION,
    "intervals": {"type": "array", "items": INTERVAL},
    "reason": _str,
})

RUNWAY = _obj({
    "name": _str, "airport": _str, "ident": _str, "lat": _num, "lon": _num, "elevation_m": _num,
    "heading_deg": _num, "length_m": _num, "width_m": _num, "displaced_m": _num, "tch_m": _num,
    "glidepath_deg": _num, "source": _str,
})

WINDOW = _obj({"gate": _str, "end": _str, "t_start": _num, "t_end": _num, "x_start": _num, "x_end": _num,
               "h_start": _num, "h_end": _num, "samples": _int})

DATUM = _obj({"method": _str,
              "offset_m": _num, "uncertainty_m": _num, "detail": _str, "resolved": {"type": "boolean"}})

APPROACH = _obj({
    "index": {"type": "integer", "minimum": 1},
    "runway": RUNWAY, "runway_source": _str,
    "outcome": {"enum": ["landed", "go-around", "truncated", "unknown"]},
    "status": _status,
    "window": WINDOW, "datum": DATUM,
    "velocity_basis": _str, "airspeed_basis": _str,
    "parameters": {"type": "object", "additionalProperties": _num},
    "verdicts": {"type": "array", "items": VERDICT, "minItems": 1},
    "notes": {"type": "array", "items": _str},
    "quality": {"type": "array", "items": FINDING},
})

FLIGHT = _obj({
    "source": _str, "label": _str, "format": _str,
    "aircraft": {"type": "object"},
    "status": {"enum": ["satisfied", "violated", "unknown", "error"]},
    "error": _opt_str,
    "quality": {"type": "array", "items": FINDING},
    "approaches": {"type": "array", "items": APPROACH},
})

PARAMETER = _obj({"value": _num, "unit": _str, "aviation": _str, "description": _str, "source": _str},
                 required=["value"])

SPEC = _obj({
    "name": _str, "title": _opt_str, "version": _opt_str, "path": _opt_str,
    "parameters": {"type": "object", "additionalProperties": PARAMETER},
}, required=["name", "title", "version", "path", "parameters"])

SUMMARY = _obj({"flights": _int, "judged": _int, "errors": _int, "approaches": _int,
                "satisfied": _int, "violated": _int, "unknown": _int})

REPORT_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "$id": "https://specmon.invalid/schema/specmon-report-1.json",
    "title": SCHEMA_ID,
    **_obj({
        "schema": {"const": SCHEMA_ID},
        "tool": _obj({"name": {"const": "specmon"}, "version": _str}),
        "spec": SPEC,
        "summary": SUMMARY,
        "flights": {"type": "array", "items": FLIGHT},
    }),
}


def field_paths(schema: dict = REPORT_SCHEMA, prefix: str = "") -> list[str]:
    """Every documented field as a dotted path (``flights[].approaches[].verdicts[].status``)."""
    out: list[str] = []
    if "oneOf" in schema:
        for alt in schema["oneOf"]:
            out += field_paths(alt, prefix)
        return out
    for name, sub in (schema.get("properties") or {}).items():
        path = f"{prefix}.{name}" if prefix else name
        if sub.get("type") == "array" and "items" in sub:
            out.append(path + "[]")
            out += field_paths(sub["items"], path + "[]")
        else:
            out.append(path)
            out += field_paths(sub, path)
    return out
