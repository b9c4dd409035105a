"""JSON report, schema ``specmon-report/1`` (documented in ``docs/json-schema.md``, the
JSON-Schema dict is :data:`specmon.report.schema.REPORT_SCHEMA`).

NaN and ±inf never appear: every number goes through :func:`clean`, which writes them as
null (a robustness bound at −∞ means "unbounded", and JSON has no way to say so).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..verdict import SATISFIED, UNKNOWN, VIOLATED, Verdict
from ..result import ApproachResult, FlightResult
from ..spec import Spec
from ..trace import Datum, Finding
from . import common as C
from .schema import SCHEMA_ID

_RUNWAY_FIELDS = ("name", "airport", "ident", "lat", "lon", "elevation_m", "heading_deg", "length_m",
                  "width_m", "displaced_m", "tch_m", "glidepath_deg", "source")


def clean(value: Any) -> Any:
    """JSON-safe: numpy scalars to Python, NaN/inf to None, containers recursively."""
    if isinstance(value, dict):
        return {str(k): clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return [clean(v) for v in value.tolist()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if value is None or isinstance(value, (int, str)):
        return value
    return str(value)


def verdict_json(v: Verdict) -> dict:
    fv = v.first_violation
    return {
        "id": v.id, "name": v.name, "formula": v.formula, "status": v.status,
        "robustness": v.robustness, "lower": v.lower, "upper": v.upper, "normalised": v.normalised,
        "unit": C.unit_of(v), "signal": v.signal or "",
        "first_violation": None if not fv else {k: fv.get(k) for k in ("t", "x", "h", "margin")},
        "intervals": [{"t_start": i.t_start, "t_end": i.t_end, "x_start": i.x_start, "x_end": i.x_end,
                       "worst": i.worst} for i in v.intervals],
        "reason": v.reason or "",
    }


def finding_json(f: Finding) -> dict:
    return {"kind": f.kind, "message": f.message, "t_start": f.t_start, "t_end": f.t_end, "severity": f.severity}


def approach_json(a: ApproachResult) -> dict:
    status = C.approach_status(a)
    d = a.datum if a.datum is not None else Datum("unresolved", 0.0, math.nan, "no datum given")
    return {
        "index": a.index,
        "runway": {k: getattr(a.runway, k) for k in _RUNWAY_FIELDS},
        "runway_source": a.runway_source,
        "outcome": a.outcome,
        "status": status,
        "window": a.window.to_dict(),
        "datum": {"method": d.method, "offset_m": d.offset_m, "uncertainty_m": d.uncertainty_m,
                  "detail": d.detail, "resolved": d.resolved},
        "velocity_basis": getattr(a.trace, "velocity_basis", "") or "",
        "airspeed_basis": getattr(a.trace, "airspeed_basis", "") or "",
        "parameters": dict(a.parameters),
        "verdicts": [verdict_json(v) for v in a.verdicts],
        "notes": list(a.notes),
        "quality": [finding_json(f) for f in a.quality],
    }


def flight_json(r: FlightResult) -> dict:
    error = r.error if r.error is not None else (None if r.approaches else "no approach found")
    return {
        "source": r.source, "label": r.label, "format": r.format or "",
        "aircraft": dict(r.aircraft or {}),
        "status": C.flight_status(r),
        "error": error,
        "quality": [finding_json(f) for f in r.quality],
        "approaches": [approach_json(a) for a in r.approaches],
    }


def spec_json(results: list[FlightResult], spec: Spec | None) -> dict:
    if spec is not None:
        params = {n: {"value": p.value, "unit": p.unit, "aviation": p.aviation, "description": p.description,
                      "source": p.source} for n, p in spec.parameters.items()}
        # values filled in per flight (V_so from the aircraft) are in each approach's parameters
        return {"name": spec.name, "title": spec.title, "version": spec.version, "path": spec.path,
                "parameters": params}
    name = next((r.spec_name for r in results if r.spec_name), "")
    # without the Spec object: the values every approach shared (V_so, from each aircraft,
    # stays in the approaches' own parameters)
    approaches = [a for r in results for a in r.approaches]
    common = dict(approaches[0].parameters) if approaches else {}
    for a in approaches[1:]:
        common = {k: v for k, v in common.items() if a.parameters.get(k) == v}
    params = {n: {"value": v} for n, v in common.items()}
    return {"name": name, "title": None, "version": None, "path": None, "parameters": params}


def summary_json(results: list[FlightResult]) -> dict:
    statuses = [C.flight_status(r) for r in results]
    return {"flights": len(results), "judged": sum(s != "error" for s in statuses),
            "errors": statuses.count("error"), "approaches": sum(len(r.approaches) for r in results),
            "satisfied": statuses.count(SATISFIED), "violated": statuses.count(VIOLATED),
            "unknown": statuses.count(UNKNOWN)}


def to_json(results: FlightResult | list[FlightResult], spec: Spec | None = None) -> dict:
    """The report as a JSON-ready dict (schema ``specmon-report/1``); ``spec`` adds the
    specification file's title, version and parameter units."""
    if isinstance(results, FlightResult):
        results = [results]
    version = next((r.tool_version for r in results if r.tool_version), "") or __version__
    doc = {
        "schema": SCHEMA_ID,
        "tool": {"name": "specmon", "version": version},
        "spec": spec_json(results, spec),
        "summary": summary_json(results),
        "flights": [flight_json(r) for r in results],
    }
    return clean(doc)


def write_json(results: FlightResult | list[FlightResult], path: str | Path, spec: Spec | None = None) -> None:
    text = json.dumps(to_json(results, spec), indent=1, ensure_ascii=False, allow_nan=False)
    Path(path).write_text(text + "\n", encoding="utf-8")
