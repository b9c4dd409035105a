"""The Trace: a table of signals (SI units, time in seconds) plus what is known about it.

Sources build a Trace with geodetic columns (:mod:`specmon.signals`); ``in_frame`` adds the
runway threshold frame.  Like ``traffic``'s ``Flight``, a Trace wraps a DataFrame and reads
as a sentence: ``trace.in_frame(runway, datum).between(t0, t1)``.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import frame
from . import signals as S
from .runways import Runway

TRACE_FORMAT = "specmon-trace/1"


@dataclass(frozen=True)
class Finding:
    """A data-quality finding: what, where (time span), how bad."""

    kind: str  # gap, stale, backwards, duplicate, spike, datum, velocity, ...
    message: str
    t_start: float | None = None
    t_end: float | None = None
    severity: str = "warning"  # info | warning | error

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Datum:
    """How altitudes were brought to height above the threshold."""

    method: str  # qnh | touchdown | geometric | msl | sim | unresolved
    offset_m: float  # added to the source altitude to get altitude MSL
    uncertainty_m: float
    detail: str = ""

    @property
    def resolved(self) -> bool:
        return self.method != "unresolved"

    def to_dict(self) -> dict:
        return asdict(self) | {"resolved": self.resolved}


@dataclass
class Trace:
    data: pd.DataFrame
    source: str = ""
    format: str = ""
    aircraft: dict[str, Any] = field(default_factory=dict)  # callsign, icao24, type, sysid
    alt_datum: str = "pressure"  # pressure | geometric | msl | threshold
    runway: Runway | None = None
    datum: Datum | None = None
    velocity_basis: str = "ground"  # ground | body
    airspeed_basis: str = "ground speed"  # what u stands for in Φ1
    quality: list[Finding] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)

    # --- reading -------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.data)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[name].to_numpy(dtype=float)

    def has(self, *names: str) -> bool:
        return all(n in self.data.columns and self.data[n].notna().any() for n in names)

    @property
    def t(self) -> np.ndarray:
        return self.data[S.TIME].to_numpy(dtype=float)

    @property
    def label(self) -> str:
        a = self.aircraft
        return str(a.get("callsign") or a.get("icao24") or a.get("sysid") or Path(self.source).stem or "trace")

    @property
    def in_runway_frame(self) -> bool:
        return self.has(S.X, S.Y, S.H)

    def with_(self, **changes) -> "Trace":
        return replace(self, **changes)

    def with_data(self, data: pd.DataFrame) -> "Trace":
        return replace(self, data=data.reset_index(drop=True))

    def between(self, t0: float, t1: float) -> "Trace":
        t = self.t
        return self.with_data(self.data[(t >= t0) & (t <= t1)])

    def rows(self, start: int, stop: int) -> "Trace":
        return replace(self, data=fresh_index(self.data.iloc[start:stop], self.data))

    # --- the runway frame ----------------------------------------------------------------
    def in_frame(self, runway: Runway, datum: Datum | None = None,
                 positions: frame.Positions | None = None) -> "Trace":
        """Add x, y, h, u, v, w for ``runway``; ``datum.offset_m`` corrects the altitude.

        Velocities come, in this order of preference, from body-frame velocities with
        attitude (paper's u, v, w), from ground speed, track and vertical rate, or from
        differentiating the positions.  ``positions``: the trace's, when the caller holds them.
        """
        columns, basis = self.frame_signals(runway, datum, positions)
        return replace(self, data=with_columns(self.data, columns), runway=runway, datum=datum or self.datum,
                       velocity_basis=basis)

    def frame_signals(self, runway: Runway, datum: Datum | None = None,
                      positions: frame.Positions | None = None) -> tuple[dict[str, Any], str]:
        """The columns :meth:`in_frame` adds (x, y, h, u, v, w), and the velocity basis."""
        d = self.data
        present = set(d.columns)  # one look at the column index (a pandas membership test costs µs)
        looked_up: dict[str, pd.Series] = {}

        def column(name: str) -> pd.Series:  # each looked up once (15-25 µs a lookup)
            if name not in looked_up:
                looked_up[name] = d[name]
            return looked_up[name]

        def has(*names: str) -> bool:
            return all(n in present and _any_value(column(n)) for n in names)

        offset = datum.offset_m if datum is not None else 0.0
        pos = positions if positions is not None else frame.Positions.of(d[S.LAT], d[S.LON])
        x, y = pos.xy(runway)
        h = (d[S.ALT].to_numpy(dtype=float, na_value=np.nan) + offset) - runway.elevation_m
        out: dict[str, Any] = {S.X: x, S.Y: y, S.H: h}
        basis = "ground"
        if has(S.BODY_U, S.BODY_V, S.BODY_W):
            out[S.U], out[S.V], out[S.W] = column(S.BODY_U).array, column(S.BODY_V).array, column(S.BODY_W).array
            basis = "body"
        else:
            def times() -> np.ndarray:  # only where a derivative is taken
                return column(S.TIME).to_numpy(dtype=float)

            if has(S.GROUNDSPEED, S.TRACK):
                if S.VERTICAL_RATE in present:  # the reported rate, the altitude's where it has none
                    climb = d[S.VERTICAL_RATE].to_numpy(dtype=float, na_value=np.nan)
                    unknown = np.isnan(climb)
                    if unknown.any():
                        climb = np.where(unknown, frame.derivative(times(), h), climb)
                else:
                    climb = frame.derivative(times(), h)
                out[S.U], out[S.V], out[S.W] = frame.ground_velocity(column(S.GROUNDSPEED), column(S.TRACK), climb,
                                                                     runway)
            else:
                t = times()
                out[S.U] = -frame.derivative(t, x)
                out[S.V] = frame.derivative(t, y)
                out[S.W] = -frame.derivative(t, h)
                basis = "position derivative"
        return out, basis

    # --- the native trace file -----------------------------------------------------------
    def to_csv(self, path: str | Path) -> None:
        """A CSV whose first line is ``# specmon-trace/1 {json metadata}``; lossless floats."""
        meta = {
            "format": TRACE_FORMAT, "source": self.source, "source_format": self.format,
            "aircraft": self.aircraft, "alt_datum": self.alt_datum,
            "runway": self.runway.to_dict() if self.runway else None,
            "datum": self.datum.to_dict() if self.datum else None,
            "velocity_basis": self.velocity_basis, "airspeed_basis": self.airspeed_basis,
            "quality": [f.to_dict() for f in self.quality], "meta": self.meta,
            "dtypes": {str(c): str(t) for c, t in self.data.dtypes.items()},
        }
        path = Path(path)
        with path.open("w", newline="") as fh:
            fh.write(f"# {TRACE_FORMAT} {json.dumps(meta, default=_json_default)}\n")
            self.data.to_csv(fh, index=False, float_format="%.17g")


def _any_value(column: pd.Series) -> bool:
    """Whether ``column`` holds a value (not NaN/NA anywhere): numpy's test on a float
    column (7 µs), pandas' on any other (90 µs)."""
    values = column.to_numpy()
    if values.dtype.kind == "f":
        return not np.isnan(values).all()
    return bool(column.notna().any())


def float_column(column: pd.Series, na_value: float = np.nan) -> np.ndarray:
    """``column.to_numpy(float, na_value=na_value)``; a plain bool column (every flag known)
    converted by numpy: pandas' NA handling costs 60 µs a call there (measured), and the
    on-ground flag is read so for every flight of a fleet."""
    if column.dtype == bool:
        return column.to_numpy().astype(float)
    return column.to_numpy(dtype=float, na_value=na_value)


def fresh_index(part: pd.DataFrame, source: pd.DataFrame) -> pd.DataFrame:
    """``part.reset_index(drop=True)`` for a frame just selected from ``source`` (a slice, a
    take): its index replaced in place, not the frame copied for it (half the cost: 160 -> 80
    µs a window's slice, measured; an approach takes three)."""
    if part is source:  # never the caller's frame itself
        part = part.copy(deep=False)
    part.index = pd.RangeIndex(len(part))
    return part


def signal_table(columns: dict[str, Any], index=None) -> pd.DataFrame:
    """A DataFrame of ``columns`` whose column labels are a plain (object) index: pandas 3
    makes them an Arrow string index, on which each ``data[name]`` costs about 25 µs against
    15 µs (measured), and judging a fleet's flight looks up some 55 columns."""
    out = pd.DataFrame(columns, index=index)
    out.columns = pd.Index(list(columns), dtype=object)  # the dict's keys: not read back from pandas' index
    return out


def with_columns(data: pd.DataFrame, columns: dict[str, Any]) -> pd.DataFrame:
    """``data`` with ``columns`` set as ``data[name] = values`` one by one would (a name
    already there replaced in its place, a new one appended), in one step: a column set
    into a DataFrame costs a hundred µs or more, a concatenation of the new ones once.
    The column labels come out a plain index (see :func:`signal_table`)."""
    if not set(columns).intersection(data.columns):
        values = list(columns.values())
        if all(isinstance(v, np.ndarray) and v.dtype == np.float64 and v.shape == (len(data),) for v in values):
            # the framed signals: one float block, as the dict would consolidate to, with its
            # labels given (pandas' inference of a string index cost 150 of the 450 µs)
            new = pd.DataFrame(np.vstack(values).T, index=data.index, columns=pd.Index(list(columns), dtype=object),
                               copy=False)
        else:
            new = pd.DataFrame(columns, index=data.index)
        out = pd.concat([data, new], axis=1)
        if out.columns.dtype != object:
            out.columns = pd.Index(list(out.columns), dtype=object)
        return out
    data = data.copy()
    for name, values in columns.items():
        data[name] = values
    return data


def _json_default(obj):
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, np.bool_):
        return bool(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
