"""The results table of a fleet run: one row per approach, written incrementally as Parquet.

A results directory holds::

    RESULTS/run.json                      what was run (specification, options, sources, version)
    RESULTS/approaches/part-000000.parquet   one row per judged approach (columns below)
    RESULTS/flights/part-000000.parquet      one row per flight cut from the stream (also the
                                             ones with no approach or an error): what is done

Parts are written whole and renamed into place, approaches before flights: a run stopped at
any moment leaves only complete parts, and a flight counts as done once its flights part is
there.  A run started again on the same directory, with the same specification and options,
skips the flights done; other options are refused rather than mixed in.

``pandas.read_parquet("RESULTS/approaches")`` reads the table; :func:`read_results` too, in
a stable order.
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .monitor import Verdict
from .report.common import approach_status
from .result import FlightResult
from .trace import Trace

RUN_FILE = "run.json"
PART_ROWS = 5000  # approaches per part: a part a minute or so at fleet speed

#: the columns of every approach row, then per specification ``{id}_{field}`` (SPEC_FIELDS)
COLUMNS = {
    "flight_id": "string", "file": "string", "icao24": "string", "callsign": "string",
    "operator": "string", "aircraft_type": "string", "approach": "int64",
    "runway": "string", "airport": "string", "runway_source": "string",
    "runway_lat": "float64", "runway_lon": "float64", "outcome": "string", "status": "string",
    "t_start": "float64", "t_end": "float64", "x_start": "float64", "x_end": "float64",
    "h_start": "float64", "h_end": "float64", "samples": "int64", "window": "string",
    "datum_method": "string", "datum_offset_m": "float64", "datum_uncertainty_m": "float64",
    "datum_detail": "string", "airspeed_basis": "string",
}
SPEC_FIELDS = {
    "status": "string", "robustness": "float64", "lower": "float64", "upper": "float64",
    "normalised": "float64", "first_t": "float64", "first_x": "float64", "first_h": "float64",
    "reason": "string",
}
FLIGHT_COLUMNS = {
    "flight_id": "string", "file": "string", "icao24": "string", "callsign": "string",
    "operator": "string", "aircraft_type": "string", "t_first": "float64", "t_last": "float64",
    "samples": "int64", "approaches": "int64", "not_judged": "int64", "no_approach": "bool",
    "error": "string", "notes": "string",
}

_OPERATOR = re.compile(r"([A-Z]{3})\d")


def operator_of(callsign: str | None) -> str | None:
    """The ICAO airline designator that opens an airline callsign (``AFR26TR`` → ``AFR``);
    None for a registration (``FHMAC``) or no callsign."""
    if not callsign:
        return None
    m = _OPERATOR.match(callsign.strip().upper())
    return m.group(1) if m else None


def spec_columns(spec_ids: list[str]) -> dict[str, str]:
    return {f"{sid}_{f}": t for sid in spec_ids for f, t in SPEC_FIELDS.items()}


def _num(v) -> float:
    return float(v) if v is not None and isinstance(v, (int, float, np.floating, np.integer)) else math.nan


def _verdict_fields(v: Verdict) -> dict:
    fv = v.first_violation or {}
    return {"status": v.status, "robustness": _num(v.robustness), "lower": _num(v.lower), "upper": _num(v.upper),
            "normalised": _num(v.normalised), "first_t": _num(fv.get("t")), "first_x": _num(fv.get("x")),
            "first_h": _num(fv.get("h")), "reason": v.reason or None}


def _aircraft(result: FlightResult, trace: Trace | None) -> dict:
    a = dict(trace.aircraft) if trace is not None else {}
    a.update(result.aircraft or {})
    callsign = a.get("callsign")
    return {"icao24": a.get("icao24"), "callsign": callsign, "operator": operator_of(callsign),
            "aircraft_type": a.get("type")}


def approach_rows(result: FlightResult, flight_id: str, trace: Trace | None = None,
                  aircraft_type: str | None = None) -> list[dict]:
    """One row per judged approach of ``result`` (see COLUMNS and SPEC_FIELDS)."""
    rows = []
    who = _aircraft(result, trace)
    if aircraft_type and not who["aircraft_type"]:
        who["aircraft_type"] = aircraft_type
    for a in result.approaches:
        w = a.window
        row = {"flight_id": flight_id, "file": result.source, **who, "approach": a.index,
               "runway": a.runway.name, "airport": a.runway.airport, "runway_source": a.runway_source,
               "runway_lat": a.runway.lat, "runway_lon": a.runway.lon, "outcome": a.outcome,
               "status": approach_status(a), "t_start": w.t_start, "t_end": w.t_end, "x_start": w.x_start,
               "x_end": w.x_end, "h_start": w.h_start, "h_end": w.h_end, "samples": w.samples,
               "window": f"{w.gate} → {w.end}", "datum_method": a.datum.method,
               "datum_offset_m": a.datum.offset_m, "datum_uncertainty_m": a.datum.uncertainty_m,
               "datum_detail": a.datum.detail, "airspeed_basis": a.trace.airspeed_basis}
        for v in a.verdicts:
            row.update({f"{v.id}_{k}": x for k, x in _verdict_fields(v).items()})
        rows.append(row)
    return rows


def flight_row(flight_id: str, trace: Trace, result: FlightResult, no_approach: bool = False) -> dict:
    t = trace.data["time"].to_numpy(dtype=float) if len(trace) else np.array([math.nan])
    not_judged = [f.message for f in result.quality if f.kind == "approach"]
    return {"flight_id": flight_id, "file": trace.source, **_aircraft(result, trace),
            "t_first": float(np.nanmin(t)), "t_last": float(np.nanmax(t)), "samples": len(trace),
            "approaches": len(result.approaches), "not_judged": len(not_judged) + (0 if result.judged or no_approach else 1),
            "no_approach": bool(no_approach), "error": result.error,
            "notes": "; ".join(not_judged) or None}


def _frame(rows: list[dict], columns: dict[str, str]) -> pd.DataFrame:
    frame = pd.DataFrame.from_records(rows, columns=list(columns)) if rows else pd.DataFrame(columns=list(columns))
    for name, dtype in columns.items():
        if dtype == "string":
            frame[name] = frame[name].astype(object).where(frame[name].notna(), None).astype("string")
        elif dtype == "int64":
            frame[name] = pd.to_numeric(frame[name]).astype("int64")
        elif dtype == "bool":
            frame[name] = frame[name].astype(bool)
        else:
            frame[name] = pd.to_numeric(frame[name], errors="coerce").astype("float64")
    return frame


@dataclass
class RunInfo:
    spec: str
    spec_ids: list[str]
    options: dict
    sources: list[str]
    version: str

    def key(self) -> dict:
        """What must match for a run to resume another: the judging, not the sources' list."""
        return {"spec": self.spec, "spec_ids": self.spec_ids, "options": self.options}


class ResultsTable:
    """The results directory being written (see the module docstring)."""

    def __init__(self, path: str | Path, info: RunInfo, part_rows: int = PART_ROWS):
        self.path = Path(path)
        self.info = info
        self.columns = {**COLUMNS, **spec_columns(info.spec_ids)}
        self.part_rows = part_rows
        self._approaches: list[dict] = []
        self._flights: list[dict] = []
        if self.path.exists() and not self.path.is_dir():
            from .errors import InputError

            raise InputError("a results table is a directory; this is a file", str(path))
        (self.path / "approaches").mkdir(parents=True, exist_ok=True)
        (self.path / "flights").mkdir(parents=True, exist_ok=True)
        self._check_run()
        self._drop_orphans()
        self._next = self._part_count()

    def _check_run(self) -> None:
        run = self.path / RUN_FILE
        if run.exists():
            old = json.loads(run.read_text())
            mine = self.info.key()
            if {k: old.get(k) for k in mine} != json.loads(json.dumps(mine)):
                from .errors import InputError

                changed = [k for k in mine if old.get(k) != json.loads(json.dumps(mine))[k]]
                raise InputError(f"holds the results of another run (its {', '.join(changed)} differ); "
                                 "give another --results directory, or the same options to resume", str(self.path))
        else:
            _atomic_write(run, json.dumps({**self.info.__dict__}, indent=1).encode())

    def _drop_orphans(self) -> None:
        """An approaches part without its flights part: the run stopped between the two."""
        flights = {p.name for p in (self.path / "flights").glob("part-*.parquet")}
        for p in (self.path / "approaches").glob("part-*.parquet"):
            if p.name not in flights:
                p.unlink()
        for p in self.path.rglob("*.tmp"):
            p.unlink()

    def _part_count(self) -> int:
        names = [p.stem for p in (self.path / "flights").glob("part-*.parquet")]
        return 1 + max((int(n.split("-")[1]) for n in names), default=-1)

    def done(self) -> set[str]:
        """Flight ids already in the table."""
        parts = sorted((self.path / "flights").glob("part-*.parquet"))
        if not parts:
            return set()
        return set(pd.concat([pd.read_parquet(p, columns=["flight_id"]) for p in parts])["flight_id"].astype(str))

    def lenders(self) -> list:
        """The datums of the approaches already in the table (for a resumed run's lending)."""
        from .fleet import DatumSample

        table = read_results(self.path, quiet=True)
        if table.empty:
            return []
        return [DatumSample(str(r.callsign or r.icao24 or r.flight_id), r.t_start, r.runway_lat, r.runway_lon,
                            str(r.datum_method), r.datum_offset_m, r.datum_uncertainty_m)
                for r in table.itertuples()]

    def write(self, judged) -> None:
        self._approaches.extend(judged.approaches)
        self._flights.append(judged.flight)
        if len(self._approaches) >= self.part_rows or len(self._flights) >= 4 * self.part_rows:
            self.flush()

    def flush(self) -> None:
        if not self._flights:
            return
        name = f"part-{self._next:06d}.parquet"
        _write_parquet(_frame(self._approaches, self.columns), self.path / "approaches" / name)
        _write_parquet(_frame(self._flights, FLIGHT_COLUMNS), self.path / "flights" / name)
        self._next += 1
        self._approaches, self._flights = [], []

    def close(self) -> None:
        self.flush()


class MemorySink:
    """The same rows, kept in memory (the Python API, a dataset checked without --results):
    as typed frames of ``chunk_rows`` rows, because a row held as a dict costs about four
    times its frame's share (measured: 5.4 MB of dicts, 1.3 MB of frames for 947 flights)."""

    def __init__(self, spec_ids: list[str], chunk_rows: int = 2048):
        self._columns = {"approaches": {**COLUMNS, **spec_columns(spec_ids)}, "flights": FLIGHT_COLUMNS}
        self._rows: dict[str, list[dict]] = {"approaches": [], "flights": []}
        self._frames: dict[str, list[pd.DataFrame]] = {"approaches": [], "flights": []}
        self.chunk_rows = chunk_rows

    def add(self, approaches: list[dict], flight: dict) -> None:
        self._rows["approaches"].extend(approaches)
        self._rows["flights"].append(flight)
        for table, rows in self._rows.items():
            if len(rows) >= self.chunk_rows:
                self._frames[table].append(_frame(rows, self._columns[table]))
                rows.clear()

    def write(self, judged) -> None:
        self.add(judged.approaches, judged.flight)

    def done(self) -> set[str]:
        return set()

    def lenders(self) -> list:
        return []

    def close(self) -> None:
        pass

    def tables(self) -> tuple[pd.DataFrame, pd.DataFrame]:
        """(approaches, flights), sorted by flight and approach."""
        out = []
        for table, rows in self._rows.items():
            frames = [*self._frames[table], _frame(rows, self._columns[table])]
            out.append(_sorted(pd.concat(frames, ignore_index=True) if len(frames) > 1 else frames[0]))
        return out[0], out[1]


def _write_parquet(frame: pd.DataFrame, path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    tmp = path.with_suffix(".tmp")
    pq.write_table(pa.Table.from_pandas(frame, preserve_index=False), tmp)
    os.replace(tmp, path)


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _sorted(frame: pd.DataFrame) -> pd.DataFrame:
    keys = [k for k in ("flight_id", "approach") if k in frame.columns]
    return frame.sort_values(keys, kind="stable").reset_index(drop=True) if keys else frame


def read_results(path: str | Path, table: str = "approaches", quiet: bool = False) -> pd.DataFrame:
    """A results directory's table (``approaches`` or ``flights``), sorted by flight and approach."""
    from .errors import InputError

    root = Path(path)
    if root.is_file() and root.suffix.lower() in (".parquet", ".pq"):
        return _sorted(pd.read_parquet(root))
    parts = sorted((root / table).glob("part-*.parquet"))
    if not parts:
        if quiet:
            return pd.DataFrame()
        if not root.exists():
            raise InputError("no such results directory", str(path))
        raise InputError(f"not a results directory (no {table}/part-*.parquet; write one with "
                         "`specmon check DATASET --results DIR`)", str(path))
    return _sorted(pd.concat([pd.read_parquet(p) for p in parts], ignore_index=True))


def run_info(path: str | Path) -> dict:
    run = Path(path) / RUN_FILE
    return json.loads(run.read_text()) if run.exists() else {}
